#include "ductus/motion/deviation.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <utility>

#include "ductus/motion/kinematics.hpp"
#include "ductus/planner/polyline_distance.hpp"

namespace ductus::motion {
namespace {

/// Distances in bins of 0.5 µm up to 20 mm (and a tail beyond): the 99th percentile without
/// keeping every sample (a big drawing is measured at millions of points).
class DistanceHistogram {
public:
    void add(double d) {
        ++count_;
        const double bin = d / kBin;
        if (bin < static_cast<double>(kBins)) ++bins_[static_cast<std::size_t>(bin)];
        else tail_.push_back(d);
    }
    [[nodiscard]] std::size_t count() const { return count_; }
    /// The value at rank floor(q (n − 1)), to the bin's upper edge.
    [[nodiscard]] double quantile(double q) {
        const auto rank = static_cast<std::size_t>(std::floor(q * static_cast<double>(count_ - 1)));
        std::size_t seen = 0;
        for (std::size_t b = 0; b < kBins; ++b) {
            seen += bins_[b];
            if (seen > rank) return static_cast<double>(b + 1) * kBin;
        }
        const auto k = static_cast<std::ptrdiff_t>(rank - seen);
        std::nth_element(tail_.begin(), tail_.begin() + k, tail_.end());
        return tail_[static_cast<std::size_t>(k)];
    }

private:
    static constexpr double kBin = 5e-4;
    static constexpr std::size_t kBins = 40'000;
    std::vector<std::size_t> bins_ = std::vector<std::size_t>(kBins, 0);
    std::vector<double> tail_;
    std::size_t count_ = 0;
};

/// Directed distances from `from` (vertices and points every `spacing` along segments) to `grid`.
/// Consecutive points lie near the same segment of `grid`: the distance to the last nearest
/// segment bounds the true one from above, so when that bound cannot raise the maximum it is
/// taken as the sample (the percentile is then an upper bound) and the grid search is skipped.
void measure(std::span<const Polyline> from, const PolylineDistance& grid, double spacing, DistanceHistogram& out, double& max) {
    constexpr std::size_t kNone = std::numeric_limits<std::size_t>::max();
    std::size_t hint = kNone;
    auto at = [&](Vec2 p) {
        if (hint != kNone) {
            const double bound = grid.segment_distance(p, hint);
            if (bound <= max) {
                out.add(bound);
                return;
            }
        }
        const auto n = grid.nearest(p);
        hint = n.segment;
        out.add(n.distance);
        max = std::max(max, n.distance);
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
    auto points = [](std::span<const Polyline> set) {
        std::size_t n = 0;
        for (const Polyline& l : set) n += l.size();
        return n;
    };
    if (points(input) == 0 || points(drawn) == 0) return std::nullopt;
    const double spacing = spacing_mm > 0.0 ? spacing_mm : 0.05;
    PathDeviation d;
    DistanceHistogram all;
    {
        const PolylineDistance to_input(input);
        measure(drawn, to_input, spacing, all, d.drawn_to_input_mm);
    }
    {
        const PolylineDistance to_drawn(drawn);
        measure(input, to_drawn, spacing, all, d.input_to_drawn_mm);
    }
    d.points = all.count();
    d.max_mm = std::max(d.drawn_to_input_mm, d.input_to_drawn_mm);
    d.p99_mm = std::min(all.quantile(0.99), d.max_mm);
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
