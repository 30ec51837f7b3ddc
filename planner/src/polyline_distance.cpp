#include "ductus/planner/polyline_distance.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace ductus {
namespace {

struct Closest {
    double distance2 = 0.0;
    double fraction = 0.0;
};

Closest closest_on_segment(Vec2 q, Vec2 a, Vec2 b) {
    const Vec2 d = b - a;
    const double len2 = dot(d, d);
    const double f = len2 > 0.0 ? std::clamp(dot(q - a, d) / len2, 0.0, 1.0) : 0.0;
    const Vec2 e = q - (a + f * d);
    return {dot(e, e), f};
}

void add_polyline(std::vector<std::pair<Vec2, Vec2>>& segments, std::span<const Vec2> l) {
    if (l.size() == 1) segments.emplace_back(l[0], l[0]);
    for (std::size_t i = 1; i < l.size(); ++i) segments.emplace_back(l[i - 1], l[i]);
}

}  // namespace

PolylineDistance::PolylineDistance(std::span<const Vec2> polyline) {
    if (polyline.empty()) throw std::invalid_argument("PolylineDistance: no points");
    add_polyline(segments_, polyline);
    build();
}

PolylineDistance::PolylineDistance(std::span<const std::vector<Vec2>> polylines) {
    for (const auto& l : polylines) add_polyline(segments_, l);
    if (segments_.empty()) throw std::invalid_argument("PolylineDistance: no points");
    build();
}

void PolylineDistance::build() {
    Vec2 lo = segments_.front().first;
    Vec2 hi = lo;
    double length = 0.0;
    for (const auto& [a, b] : segments_) {
        for (const Vec2 p : {a, b}) {
            lo = {std::min(lo.x, p.x), std::min(lo.y, p.y)};
            hi = {std::max(hi.x, p.x), std::max(hi.y, p.y)};
        }
        length += std::sqrt(dot(b - a, b - a));
    }
    const std::size_t segments = segments_.size();
    const double width = hi.x - lo.x;
    const double height = hi.y - lo.y;
    // About one segment per cell, but never more than ~4 cells per segment (a long straight line in a
    // square box would otherwise need n² cells). Since the length is at least the box's width and
    // height, the grid has at most about 6 cells per segment. Dense hatching (many long lines over a
    // small area) gets cells crossed by a few segments each instead, within 4000 × 4000 cells.
    cell_ = std::max(length / static_cast<double>(segments), std::sqrt(width * height / (4.0 * static_cast<double>(segments))));
    const double area = width * height;
    if (area > 0.0 && length > 0.0)
        cell_ = std::max({std::min(cell_, 3.0 * area / length), std::sqrt(area / 16e6), std::max(width, height) / 4000.0});
    if (!(cell_ > 0.0) || !std::isfinite(cell_)) cell_ = 1.0;
    origin_ = lo;
    columns_ = static_cast<std::ptrdiff_t>(std::floor(width / cell_)) + 1;
    rows_ = static_cast<std::ptrdiff_t>(std::floor(height / cell_)) + 1;
    const auto cells = static_cast<std::size_t>(columns_ * rows_);

    // Every cell a segment passes through: the segment cut into pieces no longer than a cell, each
    // piece's bounding box covering at most 2 × 2 cells. Two passes (count, then fill) for CSR.
    std::vector<std::size_t> last(cells, std::numeric_limits<std::size_t>::max());
    cell_start_.assign(cells + 1, 0);
    auto visit = [&](auto&& add) {
        for (std::size_t s = 0; s < segments; ++s) {
            const auto [a, b] = segments_[s];
            const double len = std::sqrt(dot(b - a, b - a));
            const auto pieces = static_cast<std::size_t>(std::max(1.0, std::ceil(len / cell_)));
            for (std::size_t k = 0; k < pieces; ++k) {
                const Vec2 u = a + (static_cast<double>(k) / static_cast<double>(pieces)) * (b - a);
                const Vec2 v = a + (static_cast<double>(k + 1) / static_cast<double>(pieces)) * (b - a);
                auto index = [this](double value, double base, std::ptrdiff_t count) {
                    return std::clamp(static_cast<std::ptrdiff_t>(std::floor((value - base) / cell_)), std::ptrdiff_t{0}, count - 1);
                };
                const std::ptrdiff_t i0 = index(std::min(u.x, v.x), origin_.x, columns_);
                const std::ptrdiff_t i1 = index(std::max(u.x, v.x), origin_.x, columns_);
                const std::ptrdiff_t j0 = index(std::min(u.y, v.y), origin_.y, rows_);
                const std::ptrdiff_t j1 = index(std::max(u.y, v.y), origin_.y, rows_);
                for (std::ptrdiff_t j = j0; j <= j1; ++j)
                    for (std::ptrdiff_t i = i0; i <= i1; ++i) {
                        const auto c = static_cast<std::size_t>(j * columns_ + i);
                        if (last[c] == s) continue;  // already listed through an earlier piece
                        last[c] = s;
                        add(c, s);
                    }
            }
        }
    };
    visit([this](std::size_t c, std::size_t) { ++cell_start_[c + 1]; });
    for (std::size_t c = 0; c < cells; ++c) cell_start_[c + 1] += cell_start_[c];
    entries_.resize(cell_start_[cells]);
    std::vector<std::size_t> fill(cell_start_.begin(), cell_start_.end() - 1);
    std::fill(last.begin(), last.end(), std::numeric_limits<std::size_t>::max());
    visit([this, &fill](std::size_t c, std::size_t s) { entries_[fill[c]++] = s; });
}

double PolylineDistance::segment_distance(Vec2 q, std::size_t segment) const {
    const auto& [a, b] = segments_.at(segment);
    return std::sqrt(closest_on_segment(q, a, b).distance2);
}

PolylineDistance::Nearest PolylineDistance::nearest(Vec2 q) const {
    // Cell of q, unclamped (q may lie outside the grid); limited so far points cannot overflow.
    constexpr double kFar = 1e12;
    const auto ci = static_cast<std::ptrdiff_t>(std::clamp(std::floor((q.x - origin_.x) / cell_), -kFar, kFar));
    const auto cj = static_cast<std::ptrdiff_t>(std::clamp(std::floor((q.y - origin_.y) / cell_), -kFar, kFar));
    const std::ptrdiff_t dx = ci < 0 ? -ci : (ci >= columns_ ? ci - columns_ + 1 : 0);
    const std::ptrdiff_t dy = cj < 0 ? -cj : (cj >= rows_ ? cj - rows_ + 1 : 0);
    double best2 = std::numeric_limits<double>::infinity();
    Nearest out;
    auto scan = [&](std::ptrdiff_t i, std::ptrdiff_t j) {
        const auto c = static_cast<std::size_t>(j * columns_ + i);
        for (std::size_t e = cell_start_[c]; e < cell_start_[c + 1]; ++e) {
            const std::size_t s = entries_[e];
            const Closest hit = closest_on_segment(q, segments_[s].first, segments_[s].second);
            if (hit.distance2 < best2) {
                best2 = hit.distance2;
                out.segment = s;
                out.fraction = hit.fraction;
            }
        }
    };
    // Rings of cells at Chebyshev distance r from q's cell: every cell beyond ring r is at least
    // r cells away, so the search stops once the best distance is within that.
    for (std::ptrdiff_t r = std::max(dx, dy);; ++r) {
        const std::ptrdiff_t i0 = std::max<std::ptrdiff_t>(ci - r, 0);
        const std::ptrdiff_t i1 = std::min<std::ptrdiff_t>(ci + r, columns_ - 1);
        if (cj - r >= 0)
            for (std::ptrdiff_t i = i0; i <= i1; ++i) scan(i, cj - r);
        if (r > 0 && cj + r < rows_)
            for (std::ptrdiff_t i = i0; i <= i1; ++i) scan(i, cj + r);
        const std::ptrdiff_t inner0 = std::max<std::ptrdiff_t>(cj - r + 1, 0);
        const std::ptrdiff_t inner1 = std::min<std::ptrdiff_t>(cj + r - 1, rows_ - 1);
        if (ci - r >= 0)
            for (std::ptrdiff_t j = inner0; j <= inner1; ++j) scan(ci - r, j);
        if (r > 0 && ci + r < columns_)
            for (std::ptrdiff_t j = inner0; j <= inner1; ++j) scan(ci + r, j);
        const double reach = static_cast<double>(r) * cell_;
        const bool whole_grid = ci - r <= 0 && cj - r <= 0 && ci + r >= columns_ - 1 && cj + r >= rows_ - 1;
        if (best2 <= reach * reach || whole_grid) break;
    }
    out.distance = std::sqrt(best2);
    return out;
}


}  // namespace ductus
