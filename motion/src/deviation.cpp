#include "ductus/motion/deviation.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <utility>

#include "ductus/motion/kinematics.hpp"

namespace ductus::motion {
namespace {

double point_segment_distance2(Vec2 p, Vec2 a, Vec2 b) {
    const Vec2 ab = b - a;
    const double len2 = dot(ab, ab);
    const double f = len2 > 0.0 ? std::clamp(dot(p - a, ab) / len2, 0.0, 1.0) : 0.0;
    const Vec2 d = p - (a + f * ab);
    return dot(d, d);
}

/// Segments of a set of polylines binned on a uniform grid (compressed rows: cell → segment ids).
class SegmentGrid {
public:
    SegmentGrid(std::span<const Polyline> lines, Vec2 lo, Vec2 hi) : lo_(lo) {
        std::size_t total = 0;
        double length = 0.0;
        for (const Polyline& l : lines) {
            for (std::size_t i = 0; i < l.size(); ++i) {
                const Vec2 b = l[i];
                const Vec2 a = i > 0 ? l[i - 1] : l[i];
                if (i == 0 && l.size() > 1) continue;  // a lone point is a dot; otherwise segments only
                segs_.push_back({a, b});
                length += distance(a, b);
                ++total;
            }
        }
        const double w = std::max(hi.x - lo.x, 1e-9), h = std::max(hi.y - lo.y, 1e-9);
        // A cell crossed by a few segments on average: ≈ 3·area/length for dense hatching, no more
        // cells than segments for sparse drawings, at most 16M cells.
        const double sparse = std::sqrt(w * h / std::max<double>(1.0, static_cast<double>(total)));
        const double dense = length > 0.0 ? 3.0 * w * h / length : sparse;
        cell_ = std::max({std::min(sparse, dense), 0.01, std::sqrt(w * h / 16e6)});
        nx_ = static_cast<std::int64_t>(std::floor(w / cell_)) + 1;
        ny_ = static_cast<std::int64_t>(std::floor(h / cell_)) + 1;
        std::vector<std::pair<std::int64_t, std::uint32_t>> pairs;
        for (std::size_t s = 0; s < segs_.size(); ++s) {
            const auto [a, b] = segs_[s];
            const auto steps = static_cast<std::int64_t>(std::ceil(distance(a, b) / (0.5 * cell_))) + 1;
            std::int64_t last = -1;
            for (std::int64_t k = 0; k <= steps; ++k) {
                const Vec2 p = a + (static_cast<double>(k) / static_cast<double>(steps)) * (b - a);
                const std::int64_t c = cell_of(p);
                if (c != last) pairs.emplace_back(c, static_cast<std::uint32_t>(s));
                last = c;
            }
        }
        std::sort(pairs.begin(), pairs.end());
        pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
        start_.assign(static_cast<std::size_t>(nx_ * ny_) + 1, 0);
        for (const auto& pr : pairs) ++start_[static_cast<std::size_t>(pr.first) + 1];
        for (std::size_t i = 1; i < start_.size(); ++i) start_[i] += start_[i - 1];
        ids_.reserve(pairs.size());
        for (const auto& pr : pairs) ids_.push_back(pr.second);
    }

    [[nodiscard]] bool empty() const { return segs_.empty(); }

    /// Distance from p to the nearest segment: rings of cells outward until no closer one can exist.
    [[nodiscard]] double nearest(Vec2 p) const {
        const auto [cx, cy] = coords(p);
        double best2 = std::numeric_limits<double>::infinity();
        const std::int64_t max_ring = std::max(nx_, ny_) + 1;
        for (std::int64_t r = 0; r <= max_ring; ++r) {
            // Segments were binned by points every half cell, so one extra ring covers what they clip.
            const double reach = (static_cast<double>(r) - 1.0) * cell_;
            if (reach > 0.0 && best2 < reach * reach) break;
            for (std::int64_t y = cy - r; y <= cy + r; ++y) {
                if (y < 0 || y >= ny_) continue;
                const bool edge_row = y == cy - r || y == cy + r;
                for (std::int64_t x = cx - r; x <= cx + r; x += edge_row ? 1 : 2 * r) {
                    if (x >= 0 && x < nx_) {
                        const auto c = static_cast<std::size_t>(y * nx_ + x);
                        for (std::size_t i = start_[c]; i < start_[c + 1]; ++i)
                            best2 = std::min(best2, point_segment_distance2(p, segs_[ids_[i]].first, segs_[ids_[i]].second));
                    }
                    if (r == 0) break;
                }
            }
        }
        return std::sqrt(best2);
    }

private:
    [[nodiscard]] std::pair<std::int64_t, std::int64_t> coords(Vec2 p) const {
        const auto x = static_cast<std::int64_t>(std::floor((p.x - lo_.x) / cell_));
        const auto y = static_cast<std::int64_t>(std::floor((p.y - lo_.y) / cell_));
        return {std::clamp<std::int64_t>(x, 0, nx_ - 1), std::clamp<std::int64_t>(y, 0, ny_ - 1)};
    }
    [[nodiscard]] std::int64_t cell_of(Vec2 p) const {
        const auto [x, y] = coords(p);
        return y * nx_ + x;
    }

    Vec2 lo_;
    double cell_ = 1.0;
    std::int64_t nx_ = 1, ny_ = 1;
    std::vector<std::pair<Vec2, Vec2>> segs_;
    std::vector<std::size_t> start_;
    std::vector<std::uint32_t> ids_;
};

/// Directed distances from `from` (vertices and points every `spacing` along segments) to `grid`.
void measure(std::span<const Polyline> from, const SegmentGrid& grid, double spacing, std::vector<double>& out, double& max) {
    auto at = [&](Vec2 p) {
        const double d = grid.nearest(p);
        out.push_back(d);
        max = std::max(max, d);
    };
    for (const Polyline& l : from) {
        if (l.empty()) continue;
        at(l.front());
        for (std::size_t i = 1; i < l.size(); ++i) {
            const double len = distance(l[i - 1], l[i]);
            const auto n = static_cast<std::size_t>(std::ceil(len / spacing));
            for (std::size_t k = 1; k <= n; ++k) at(l[i - 1] + (static_cast<double>(k) / static_cast<double>(n)) * (l[i] - l[i - 1]));
            if (n == 0) at(l[i]);
        }
    }
}

}  // namespace

std::optional<PathDeviation> path_deviation(std::span<const Polyline> input, std::span<const Polyline> drawn, double spacing_mm) {
    Vec2 lo{std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity()};
    Vec2 hi = -lo;
    std::size_t n_in = 0, n_drawn = 0;
    for (const auto* set : {&input, &drawn})
        for (const Polyline& l : *set)
            for (const Vec2 p : l) {
                lo = {std::min(lo.x, p.x), std::min(lo.y, p.y)};
                hi = {std::max(hi.x, p.x), std::max(hi.y, p.y)};
                ++(set == &input ? n_in : n_drawn);
            }
    if (n_in == 0 || n_drawn == 0) return std::nullopt;
    const double spacing = spacing_mm > 0.0 ? spacing_mm : 0.05;
    PathDeviation d;
    std::vector<double> all;
    {
        const SegmentGrid to_input(input, lo, hi);
        measure(drawn, to_input, spacing, all, d.drawn_to_input_mm);
    }
    {
        const SegmentGrid to_drawn(drawn, lo, hi);
        measure(input, to_drawn, spacing, all, d.input_to_drawn_mm);
    }
    d.points = all.size();
    d.max_mm = std::max(d.drawn_to_input_mm, d.input_to_drawn_mm);
    const auto k = static_cast<std::size_t>(std::floor(0.99 * static_cast<double>(all.size() - 1)));
    std::nth_element(all.begin(), all.begin() + static_cast<std::ptrdiff_t>(k), all.end());
    d.p99_mm = all[k];
    return d;
}

std::vector<Polyline> program_polylines(const Program& program, const MachineProfile& m) {
    std::vector<Polyline> out;
    const bool from_steps = program.dialect == Dialect::ebb;
    Vec2 at = m.home;
    bool drawing = false;
    for (const Command& c : program.commands) {
        const Vec2 end = from_steps ? forward(m.kinematics, c.joints) : c.end;
        const bool moves = c.kind == CommandKind::draw || c.kind == CommandKind::travel;
        if (c.kind == CommandKind::pen_down) {
            out.push_back({end});  // a dot, even when nothing moves before the pen lifts
            drawing = true;
        } else if (c.kind == CommandKind::pen_up) {
            drawing = false;
        } else if (drawing && moves && c.pen_down) {
            if (out.empty()) out.push_back({at});
            if (distance(out.back().back(), end) > 0.0) out.back().push_back(end);
        }
        if (moves || c.kind == CommandKind::pen_down) at = end;
    }
    return out;
}

}  // namespace ductus::motion
