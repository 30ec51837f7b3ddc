#pragma once
// The individual steps of reconstruction (DESIGN §4), exposed for tests and tools. reconstruct()
// chains them; see reconstruct.hpp for the options.
#include <cstddef>
#include <span>
#include <vector>

#include "ductus/planner/polyline_distance.hpp"
#include "ductus/planner/vec2.hpp"

namespace ductus::recon {

/// Arc length of a polyline.
double polyline_length(std::span<const Vec2> points);

/// (i) `count` points at equal arc-length steps along the polyline, first and last included (count ≥ 2).
/// A polyline of zero length repeats its first point.
std::vector<Vec2> resample_uniform(std::span<const Vec2> points, std::size_t count);

/// Low-pass of positions with a Hann window of about `window` taps, renormalised near the ends;
/// the first and last points are kept exactly.
std::vector<Vec2> smooth_positions(std::span<const Vec2> points, std::size_t window);

/// (ii) s[k] = 1 − cos θ[k] with θ[k] the turning angle at sample k (0 at both ends).
std::vector<double> turning_sharpness(std::span<const Vec2> points);

/// Symmetric Hann window of about `window` taps (2⌊window/2⌋ + 1, all positive), weights summing to 1.
std::vector<double> hann_kernel(std::size_t window);
/// Standard deviation of the kernel, in samples: the spread a perfect corner has after smoothing.
double kernel_spread(std::span<const double> kernel);
/// Convolution with zero padding beyond both ends.
std::vector<double> smooth(std::span<const double> signal, std::span<const double> kernel);

/// Local maxima of `s` at least `min_peak` high with prominence ≥ `min_prominence` × height, at least
/// `min_gap` samples from each other and from both ends. Sorted; the ends are not included.
std::vector<std::size_t> find_peaks(std::span<const double> s, double min_peak, double min_prominence,
                                    std::size_t min_gap);

/// (iii) Least-squares arc from points.front() to points.back() (its ends fixed) through the points.
struct ArcFit {
    double theta = 0.0;      ///< half the central angle, planner convention (positive turns clockwise)
    double deviation = 0.0;  ///< largest distance from a point to the arc
};
/// The candidate closest to the points wins: the algebraic least-squares circle through both ends, the
/// straight line, or the arc whose tangent turns as much as the samples' do.
ArcFit fit_arc(std::span<const Vec2> points);
/// Largest distance from the points to the arc with half-angle `theta` joining points.front() and points.back().
double arc_deviation(std::span<const Vec2> points, double theta);

/// (iv) EM fit of a Gaussian mixture (components initialised at `peaks` with spread `initial_spread`,
/// plus a uniform background) to the density `s` over the sample index. Returns each component's
/// spread in samples, clamped to [initial_spread / 2, max_spread].
std::vector<double> em_peak_spreads(std::span<const double> s, std::span<const std::size_t> peaks,
                                    double initial_spread, double max_spread, std::size_t iterations,
                                    double tolerance);

/// The point-to-polyline distance grid (polyline_distance.hpp), under its reconstruction name.
using ductus::PolylineDistance;

/// Two-sided deviation between two polylines: the distance of every vertex of `path` to the polyline
/// `input` and of every vertex of `input` to the polyline `path`, pooled.
struct PathDeviation {
    double max = 0.0;  ///< the largest pooled distance (a discrete symmetric Hausdorff distance)
    double p99 = 0.0;  ///< 99th percentile (nearest rank) of the pooled distances
    bool worst_on_path = false;  ///< the largest distance is that of a vertex of `path` (else of `input`)
    std::size_t worst_vertex = 0;  ///< index of that vertex
    std::size_t worst_input_segment = 0;  ///< the input segment nearest to it (or the vertex's own, on `input`)
    double worst_input_fraction = 0.0;    ///< where on that segment
    std::vector<double> distances;        ///< path vertices first, then input vertices
};
PathDeviation path_deviation(std::span<const Vec2> input, std::span<const Vec2> path);

/// Nearest-rank quantile q ∈ [0, 1] of the values (0 when there are none); reorders them.
double quantile_of(std::vector<double>& values, double q);

/// The same polyline with points inserted so that no piece is longer than `spacing`; the original
/// vertices are all kept.
std::vector<Vec2> densify(std::span<const Vec2> points, double spacing);

}  // namespace ductus::recon
