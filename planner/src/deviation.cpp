// Geometric deviation between a drawing and its reconstruction: point-to-polyline distances through a
// uniform grid of segments, so 10k-point tags cost O(n) queries of a few segments each.
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "ductus/planner/reconstruct_steps.hpp"

namespace ductus::recon {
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

}  // namespace

PolylineDistance::PolylineDistance(std::span<const Vec2> polyline) : points_(polyline.begin(), polyline.end()) {
    if (points_.empty()) throw std::invalid_argument("PolylineDistance: no points");
    Vec2 lo = points_.front();
    Vec2 hi = points_.front();
    double length = 0.0;
    for (std::size_t i = 0; i < points_.size(); ++i) {
        lo = {std::min(lo.x, points_[i].x), std::min(lo.y, points_[i].y)};
        hi = {std::max(hi.x, points_[i].x), std::max(hi.y, points_[i].y)};
        if (i > 0) length += std::sqrt(dot(points_[i] - points_[i - 1], points_[i] - points_[i - 1]));
    }
    const std::size_t segments = std::max<std::size_t>(points_.size() - 1, 1);
    const double width = hi.x - lo.x;
    const double height = hi.y - lo.y;
    // About one segment per cell, but never more than ~4 cells per segment (a long straight line in a
    // square box would otherwise need n² cells). Since the length is at least the box's width and
    // height, the grid has at most about 6 cells per segment.
    cell_ = std::max(length / static_cast<double>(segments), std::sqrt(width * height / (4.0 * static_cast<double>(segments))));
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
            const Vec2 a = points_[s];
            const Vec2 b = points_[std::min(s + 1, points_.size() - 1)];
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
            const Closest hit = closest_on_segment(q, points_[s], points_[std::min(s + 1, points_.size() - 1)]);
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

double quantile_of(std::vector<double>& values, double q) {
    if (values.empty()) return 0.0;
    const auto n = static_cast<double>(values.size());
    const auto rank = static_cast<std::size_t>(std::clamp(std::ceil(std::clamp(q, 0.0, 1.0) * n) - 1.0, 0.0, n - 1.0));
    std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(rank), values.end());
    return values[rank];
}

PathDeviation path_deviation(std::span<const Vec2> input, std::span<const Vec2> path) {
    if (input.empty() || path.empty()) throw std::invalid_argument("path_deviation: a polyline without points");
    const PolylineDistance to_input(input);
    const PolylineDistance to_path(path);
    PathDeviation out;
    out.distances.reserve(input.size() + path.size());
    for (std::size_t j = 0; j < path.size(); ++j) {
        const PolylineDistance::Nearest hit = to_input.nearest(path[j]);
        out.distances.push_back(hit.distance);
        if (j == 0 || hit.distance > out.max) {
            out.max = hit.distance;
            out.worst_on_path = true;
            out.worst_vertex = j;
            out.worst_input_segment = hit.segment;
            out.worst_input_fraction = hit.fraction;
        }
    }
    for (std::size_t i = 0; i < input.size(); ++i) {
        const double d = to_path.distance(input[i]);
        out.distances.push_back(d);
        if (d > out.max) {
            out.max = d;
            out.worst_on_path = false;
            out.worst_vertex = i;
            const bool last = i + 1 == input.size() && i > 0;
            out.worst_input_segment = last ? i - 1 : i;
            out.worst_input_fraction = last ? 1.0 : 0.0;
        }
    }
    std::vector<double> pool = out.distances;
    out.p99 = quantile_of(pool, 0.99);
    return out;
}

std::vector<Vec2> densify(std::span<const Vec2> points, double spacing) {
    std::vector<Vec2> out;
    if (points.empty()) return out;
    out.push_back(points.front());
    for (std::size_t i = 1; i < points.size(); ++i) {
        const Vec2 a = points[i - 1];
        const Vec2 b = points[i];
        const double len = std::sqrt(dot(b - a, b - a));
        const double pieces = spacing > 0.0 ? std::min(std::ceil(len / spacing), 1e6) : 1.0;
        const auto n = static_cast<std::size_t>(std::max(pieces, 1.0));
        for (std::size_t k = 1; k < n; ++k) out.push_back(a + (static_cast<double>(k) / static_cast<double>(n)) * (b - a));
        out.push_back(b);
    }
    return out;
}

}  // namespace ductus::recon
