// Geometric deviation between a drawing and its reconstruction: point-to-polyline distances through
// the segment grid of polyline_distance.hpp, so 10k-point tags cost O(n) queries of a few segments each.
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "ductus/planner/reconstruct_steps.hpp"

namespace ductus::recon {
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
