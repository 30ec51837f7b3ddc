#include "ductus/planner/path_order.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

namespace ductus {
namespace {

Vec2 first_point(const TraceStroke& s) { return s.points.front().position; }
Vec2 last_point(const TraceStroke& s) { return s.points.back().position; }

/// Appends `next` to `into` when it starts within `gap` of where `into` ends; true if it did.
bool try_join(TraceStroke& into, const TraceStroke& next, double gap) {
    if (into.points.empty() || next.points.empty() || distance(last_point(into), first_point(next)) > gap) return false;
    into.points.insert(into.points.end(), next.points.begin() + 1, next.points.end());
    return true;
}

/// Stroke ends on a uniform grid, for nearest-end queries with lazy removal.
class EndGrid {
public:
    explicit EndGrid(const std::vector<TraceStroke>& strokes) : strokes_(strokes), used_(strokes.size(), false) {
        Vec2 lo{std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity()};
        Vec2 hi = -lo;
        for (const TraceStroke& s : strokes)
            for (const Vec2 p : {first_point(s), last_point(s)}) {
                lo = {std::min(lo.x, p.x), std::min(lo.y, p.y)};
                hi = {std::max(hi.x, p.x), std::max(hi.y, p.y)};
            }
        lo_ = lo;
        const double w = std::max(hi.x - lo.x, 1e-9), h = std::max(hi.y - lo.y, 1e-9);
        cell_ = std::max({std::sqrt(w * h / static_cast<double>(std::max<std::size_t>(strokes.size(), 1))), w / 2048.0, h / 2048.0});
        nx_ = static_cast<std::int64_t>(w / cell_) + 1;
        ny_ = static_cast<std::int64_t>(h / cell_) + 1;
        cells_.resize(static_cast<std::size_t>(nx_ * ny_));
        for (std::size_t i = 0; i < strokes.size(); ++i) {
            cells_[index(first_point(strokes[i]))].push_back(static_cast<std::uint32_t>(2 * i));
            cells_[index(last_point(strokes[i]))].push_back(static_cast<std::uint32_t>(2 * i + 1));
        }
    }

    void remove(std::size_t stroke) { used_[stroke] = true; }

    /// The unused stroke end nearest to p: (stroke, entered at its last point?).
    std::pair<std::size_t, bool> nearest(Vec2 p) const {
        const auto cx = std::clamp<std::int64_t>(static_cast<std::int64_t>(std::floor((p.x - lo_.x) / cell_)), 0, nx_ - 1);
        const auto cy = std::clamp<std::int64_t>(static_cast<std::int64_t>(std::floor((p.y - lo_.y) / cell_)), 0, ny_ - 1);
        double best = std::numeric_limits<double>::infinity();
        std::uint32_t found = 0;
        const std::int64_t rings = std::max(nx_, ny_);
        for (std::int64_t r = 0; r <= rings; ++r) {
            if (best <= (static_cast<double>(r) - 1.0) * cell_) break;  // cells in ring r are at least (r − 1) cells away
            for (std::int64_t y = std::max<std::int64_t>(cy - r, 0); y <= std::min(cy + r, ny_ - 1); ++y) {
                const bool edge = y == cy - r || y == cy + r;
                for (std::int64_t x = cx - r; x <= cx + r; x += (edge || r == 0) ? 1 : 2 * r) {
                    if (x < 0 || x >= nx_) continue;
                    for (const std::uint32_t e : cells_[static_cast<std::size_t>(y * nx_ + x)]) {
                        if (used_[e / 2]) continue;
                        const TraceStroke& s = strokes_[e / 2];
                        const double d = distance(p, e % 2 ? last_point(s) : first_point(s));
                        if (d < best) {
                            best = d;
                            found = e;
                        }
                    }
                }
            }
        }
        return {found / 2, found % 2 == 1};
    }

private:
    std::size_t index(Vec2 p) const {
        const auto x = std::clamp<std::int64_t>(static_cast<std::int64_t>(std::floor((p.x - lo_.x) / cell_)), 0, nx_ - 1);
        const auto y = std::clamp<std::int64_t>(static_cast<std::int64_t>(std::floor((p.y - lo_.y) / cell_)), 0, ny_ - 1);
        return static_cast<std::size_t>(y * nx_ + x);
    }

    const std::vector<TraceStroke>& strokes_;
    std::vector<bool> used_;
    Vec2 lo_;
    double cell_ = 1.0;
    std::int64_t nx_ = 1, ny_ = 1;
    std::vector<std::vector<std::uint32_t>> cells_;
};

std::vector<TraceStroke> non_empty(const Trace& trace) {
    std::vector<TraceStroke> out;
    out.reserve(trace.strokes.size());
    for (const TraceStroke& s : trace.strokes)
        if (!s.points.empty()) out.push_back(s);
    return out;
}

}  // namespace

double travel_length(const Trace& trace, Vec2 start) {
    double total = 0.0;
    Vec2 at = start;
    for (const TraceStroke& s : trace.strokes) {
        if (s.points.empty()) continue;
        total += distance(at, first_point(s));
        at = last_point(s);
    }
    return total;
}

Trace join_adjoining(const Trace& trace, double gap, PathOrderStats* stats) {
    Trace out = trace;
    out.strokes.clear();
    for (TraceStroke& s : non_empty(trace))
        if (out.strokes.empty() || !try_join(out.strokes.back(), s, gap)) out.strokes.push_back(std::move(s));
    if (stats) {
        stats->strokes_in = trace.strokes.size();
        stats->strokes_out = out.strokes.size();
    }
    return out;
}

Trace order_paths(const Trace& trace, Vec2 start, double gap, PathOrderStats* stats) {
    const std::vector<TraceStroke> strokes = non_empty(trace);
    PathOrderStats st;
    st.strokes_in = trace.strokes.size();
    Trace in_order = trace;
    in_order.strokes = strokes;
    st.travel_before = travel_length(in_order, start);
    Trace ordered = trace;
    ordered.strokes.clear();
    if (!strokes.empty()) {
        EndGrid grid(strokes);
        Vec2 at = start;
        for (std::size_t n = 0; n < strokes.size(); ++n) {
            const auto [i, from_end] = grid.nearest(at);
            grid.remove(i);
            TraceStroke s = strokes[i];
            if (from_end) {
                std::reverse(s.points.begin(), s.points.end());
                ++st.reversed;
            }
            at = last_point(s);
            if (ordered.strokes.empty() || !try_join(ordered.strokes.back(), s, gap)) ordered.strokes.push_back(std::move(s));
        }
    }
    st.travel_after = travel_length(ordered, start);
    if (st.travel_after > st.travel_before) {  // greedy can lose to a well-ordered file: keep the file's order
        ordered = join_adjoining(in_order, gap);
        st.travel_after = st.travel_before;
        st.reversed = 0;
    }
    st.strokes_out = ordered.strokes.size();
    if (stats) *stats = st;
    return ordered;
}

}  // namespace ductus
