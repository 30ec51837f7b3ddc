// ΣΛ reconstruction (DESIGN §4): resample, key points, arcs, EM sharpness, target refinement, SNR.
#include "ductus/planner/reconstruct.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numbers>
#include <sstream>

#include "ductus/planner/errors.hpp"
#include "ductus/planner/reconstruct_steps.hpp"
#include "ductus/planner/sigma_lognormal.hpp"
#include "ductus/planner/trajectory.hpp"

namespace ductus {
namespace {

constexpr double kMaxSnr = 200.0;
constexpr double kThetaLimit = std::numbers::pi - 1e-3;

struct Bounds {
    Vec2 lo{std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity()};
    Vec2 hi{-std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()};
    void add(Vec2 p) {
        lo = {std::min(lo.x, p.x), std::min(lo.y, p.y)};
        hi = {std::max(hi.x, p.x), std::max(hi.y, p.y)};
    }
    [[nodiscard]] double diagonal() const { return lo.x <= hi.x ? distance(lo, hi) : 0.0; }
};

double snr_db(double signal, double noise) {
    if (!(signal > 0.0)) return std::numeric_limits<double>::quiet_NaN();
    if (!(noise > 0.0)) return kMaxSnr;
    return std::min(kMaxSnr, 10.0 * std::log10(signal / noise));
}

/// The gesture's trajectory sampled densely in time, then at `count` equal arc-length fractions.
std::vector<Vec2> trajectory_by_arc_length(const GestureMotion& motion, std::size_t count) {
    const std::size_t dense = std::max<std::size_t>(2 * count, 32 * motion.stroke_count());
    std::vector<double> times(dense);
    const double t0 = motion.start_time();
    const double t1 = motion.end_time();
    for (std::size_t j = 0; j < dense; ++j) times[j] = t0 + (t1 - t0) * static_cast<double>(j) / static_cast<double>(dense - 1);
    std::vector<Vec2> pos(dense), vel(dense);
    motion.evaluate(times, pos, vel);
    return recon::resample_uniform(pos, count);
}

struct StrokeResult {
    Gesture gesture;
    GestureReconstruction report;
};

StrokeResult dot_gesture(Vec2 p, double length, const ReconstructOptions& o) {
    StrokeResult r;
    r.gesture.targets = {p, p + Vec2{length, 0.0}};
    r.gesture.strokes = {StrokeParams{0.0, 0.0, o.T, o.Ac}};
    r.report.snr_t_db = std::numeric_limits<double>::quiet_NaN();
    r.report.strokes = 1;
    r.report.key_points = {p};
    r.report.resampled = {p};
    r.report.reconstructed = {p};
    r.report.dot = true;
    return r;
}

/// Key-point indices into the resampled stroke and the arc angle of each segment between them.
struct Segmentation {
    std::vector<std::size_t> keys;
    std::vector<double> thetas;
};

Segmentation segment(const std::vector<Vec2>& p, const std::vector<double>& sharp, const std::vector<double>& fine,
                     double diagonal, const ReconstructOptions& o) {
    const std::size_t n = p.size();
    const std::size_t min_seg = std::max<std::size_t>(o.min_segment_samples, 2);
    std::vector<std::size_t> initial{0};
    for (const std::size_t k : recon::find_peaks(sharp, o.min_peak, o.min_prominence, min_seg)) initial.push_back(k);
    initial.push_back(n - 1);
    Segmentation out;
    out.keys.push_back(0);
    // Depth-first over segments, splitting those whose arc does not describe the samples.
    for (std::size_t s = 0; s + 1 < initial.size(); ++s) {
        std::vector<std::pair<std::size_t, std::size_t>> stack{{initial[s], initial[s + 1]}};
        while (!stack.empty()) {
            const auto [a, b] = stack.back();
            stack.pop_back();
            const recon::ArcFit fit = recon::fit_arc(std::span<const Vec2>(p).subspan(a, b - a + 1));
            const bool poor = fit.deviation > o.max_arc_deviation * diagonal || std::abs(fit.theta) > o.max_theta;
            if (poor && b - a >= 2 * min_seg) {
                std::size_t split = (a + b) / 2;
                double best = o.min_peak;
                for (std::size_t k = a + min_seg; k + min_seg <= b; ++k) {
                    if (fine[k] > best) {
                        best = fine[k];
                        split = k;
                    }
                }
                stack.emplace_back(split, b);  // the first half is processed first
                stack.emplace_back(a, split);
                continue;
            }
            out.thetas.push_back(std::clamp(fit.theta, -kThetaLimit, kThetaLimit));
            out.keys.push_back(b);
        }
    }
    return out;
}

/// One stroke's fit: key points (indices into the resampled input), each segment's input arc angle
/// and the gesture built from them.
struct Fit {
    std::vector<std::size_t> keys;
    std::vector<Vec2> wanted;  ///< where each key point should be: p[keys[i]], or an input vertex near it
    std::vector<double> thetas;
    Gesture gesture;
    std::size_t iterations = 0;  ///< refinement rounds of the last refinement
    double key_point_rms = 0.0;
};

/// (v) Moves the targets until the output key points sit on the input key points (and, optionally,
/// corrects each θ by how much the output's arc between them differs from the input's). Starts from
/// fit.gesture; keeps the best gesture seen. `threshold` is the key-point MSE that is good enough.
void refine_targets(Fit& fit, double threshold, const ReconstructOptions& o) {
    const std::size_t m = fit.thetas.size();
    Gesture& g = fit.gesture;
    const std::vector<Vec2>& wanted = fit.wanted;
    Gesture best = g;
    double best_score = std::numeric_limits<double>::infinity();
    std::size_t worse = 0;
    std::vector<Vec2> at(m + 1);
    constexpr std::size_t kArcSamples = 9;  // output samples per segment for its arc fit
    std::vector<double> arc_times(m * kArcSamples);
    std::vector<Vec2> arc_pos(arc_times.size()), arc_vel(arc_times.size());
    std::vector<double> theta_error(m, 0.0);
    for (std::size_t it = 0;; ++it) {
        const GestureMotion motion(g);
        const std::vector<double> times = motion.key_point_times();
        for (std::size_t i = 0; i <= m; ++i) at[i] = motion.position(times[i]);
        double mse = 0.0;
        for (std::size_t i = 0; i <= m; ++i) {
            const Vec2 e = wanted[i] - at[i];
            mse += dot(e, e);
        }
        mse /= static_cast<double>(m + 1);
        double worst_theta = 0.0;
        if (o.refine_theta) {
            for (std::size_t i = 0; i < m; ++i)
                for (std::size_t j = 0; j < kArcSamples; ++j)
                    arc_times[i * kArcSamples + j] = times[i] + (times[i + 1] - times[i]) * static_cast<double>(j) / (kArcSamples - 1);
            motion.evaluate(arc_times, arc_pos, arc_vel);
            for (std::size_t i = 0; i < m; ++i) {
                const recon::ArcFit out = recon::fit_arc(std::span<const Vec2>(arc_pos).subspan(i * kArcSamples, kArcSamples));
                theta_error[i] = fit.thetas[i] - out.theta;
                worst_theta = std::max(worst_theta, std::abs(theta_error[i]));
            }
        }
        // One score for both errors: key points in diagonals², angles in (tolerance units)² × threshold.
        const double angle_term = o.refine_theta ? std::pow(worst_theta / o.refine_theta_tolerance, 2) * threshold : 0.0;
        const double score = mse + angle_term;
        if (score < best_score) {
            best_score = score;
            best = g;
            fit.iterations = it;
            fit.key_point_rms = std::sqrt(mse);
            worse = 0;
        } else if (++worse >= 3) {
            break;  // diverging: keep the best plan seen
        }
        const bool done = mse < threshold && (!o.refine_theta || worst_theta < o.refine_theta_tolerance);
        if (done || it >= o.refine_iterations) break;
        for (std::size_t i = 0; i <= m; ++i) g.targets[i] += wanted[i] - at[i];
        if (o.refine_theta)
            for (std::size_t i = 0; i < m; ++i) {
                // Bounded around the fitted angle: on short, heavily overlapped strokes the output's
                // arc is ill-defined and an unbounded correction would curl the stroke into a loop.
                const double lo = fit.thetas[i] - o.refine_theta_range;
                const double hi = fit.thetas[i] + o.refine_theta_range;
                g.strokes[i].theta = std::clamp(std::clamp(g.strokes[i].theta + theta_error[i], lo, hi), -kThetaLimit, kThetaLimit);
            }
    }
    g = std::move(best);
}

/// The input of one stroke as the deviation sees it: the polyline densified to the resampling step
/// (every input point kept), with the arc length at each of its points.
struct DenseInput {
    std::vector<Vec2> points;
    std::vector<double> arc;  ///< arc length at points[i]
};

DenseInput dense_input(const std::vector<Vec2>& input, double step) {
    DenseInput d;
    d.points = recon::densify(input, step);
    d.arc.resize(d.points.size(), 0.0);
    for (std::size_t i = 1; i < d.points.size(); ++i) d.arc[i] = d.arc[i - 1] + distance(d.points[i - 1], d.points[i]);
    return d;
}

/// The input point of pooled distance j (path vertices first, then input points) and its arc length
/// along the input: the input point itself, or for a path vertex the input point nearest to it.
std::pair<double, Vec2> input_point_of(std::size_t j, std::size_t path_size, const DenseInput& in,
                                       const recon::PolylineDistance& to_input, const std::vector<Vec2>& path) {
    if (j >= path_size) return {in.arc[j - path_size], in.points[j - path_size]};
    const recon::PolylineDistance::Nearest hit = to_input.nearest(path[j]);
    const std::size_t next = std::min(hit.segment + 1, in.arc.size() - 1);
    return {in.arc[hit.segment] + hit.fraction * (in.arc[next] - in.arc[hit.segment]),
            in.points[hit.segment] + hit.fraction * (in.points[next] - in.points[hit.segment])};
}

using Clock = std::chrono::steady_clock;

// The ΣΛ path is measured at this many times the resampled input's samples: at the input's own
// spacing, the polyline cut the tip of a cusp by up to half a step, more than tight tolerances allow.
constexpr std::size_t kDeviationOversampling = 4;

/// One change to a fit, by sample index into the resampled input.
struct Edit {
    enum Kind {
        Split,  ///< a new key point at `sample`, wanted at `at`
        Raise,  ///< a larger Δt for the stroke starting at the key point `sample`
        Snap,   ///< the key point `sample` wanted at `at`: an input corner the resampling cut
    };
    Kind kind = Split;
    std::size_t sample = 0;
    Vec2 at{};
    friend bool operator==(const Edit&, const Edit&) = default;
};

/// What tolerance refinement works with for one stroke.
struct ToleranceContext {
    const std::vector<Vec2>& p;         ///< resampled input (what the key points index)
    const std::vector<Vec2>& resampled; ///< unsmoothed resampled input, for the SNR guard
    const DenseInput& in;
    std::size_t gap;                    ///< closest a new key point may come to another, in samples
    std::size_t max_strokes;
    double threshold;                   ///< key-point MSE for refine_targets
    bool tighter;                       ///< threshold is below the plain reconstruction's
    const ReconstructOptions& o;

    /// Corners are sharpened up to tolerance_dt_max, or dt_max if that is larger (never below the detector).
    [[nodiscard]] double dt_cap() const { return std::max(o.tolerance_dt_max, o.dt_max); }
    [[nodiscard]] bool can_split(const Fit& fit, std::size_t k) const {
        if (fit.thetas.size() >= max_strokes) return false;
        const auto it = std::upper_bound(fit.keys.begin(), fit.keys.end(), k);
        if (it == fit.keys.begin() || it == fit.keys.end()) return false;
        return k >= *(it - 1) + gap && k + gap <= *it;
    }
    [[nodiscard]] bool can_raise(const Fit& fit, std::size_t key) const {
        const auto it = std::lower_bound(fit.keys.begin(), fit.keys.end(), key);
        if (it == fit.keys.end() || *it != key || it == fit.keys.begin() || it + 1 == fit.keys.end()) return false;
        return fit.gesture.strokes[static_cast<std::size_t>(it - fit.keys.begin())].dt < dt_cap();
    }
    [[nodiscard]] bool can_snap(const Fit& fit, std::size_t key, Vec2 at) const {
        const auto it = std::lower_bound(fit.keys.begin(), fit.keys.end(), key);
        if (it == fit.keys.end() || *it != key) return false;
        return distance(fit.wanted[static_cast<std::size_t>(it - fit.keys.begin())], at) > 0.25 * o.tolerance;
    }
    [[nodiscard]] bool valid(const Fit& fit, const Edit& e) const {
        switch (e.kind) {
            case Edit::Split: return can_split(fit, e.sample);
            case Edit::Raise: return can_raise(fit, e.sample);
            case Edit::Snap: return can_snap(fit, e.sample, e.at);
        }
        return false;
    }

    /// Applies the valid edits (the others are skipped); false when none was valid.
    bool apply(Fit& fit, std::vector<Edit> edits) const {
        // From the end backwards, so applying one edit does not move the samples of the others.
        std::sort(edits.begin(), edits.end(), [](const Edit& x, const Edit& y) { return x.sample > y.sample; });
        bool changed = false;
        for (const Edit& e : edits) {
            if (!valid(fit, e)) continue;
            changed = true;
            if (e.kind != Edit::Split) {
                const auto i = static_cast<std::size_t>(std::lower_bound(fit.keys.begin(), fit.keys.end(), e.sample) - fit.keys.begin());
                if (e.kind == Edit::Raise) fit.gesture.strokes[i].dt = std::min(dt_cap(), fit.gesture.strokes[i].dt + 0.25);
                if (e.kind == Edit::Snap) fit.wanted[i] = e.at;
                continue;
            }
            // Two arcs, a new target at the input point, Δt from how much the input turns there.
            const std::size_t k = e.sample;
            const auto i = static_cast<std::size_t>(std::upper_bound(fit.keys.begin(), fit.keys.end(), k) - fit.keys.begin()) - 1;
            const std::size_t a = fit.keys[i];
            const std::size_t b = fit.keys[i + 1];
            const auto span = std::span<const Vec2>(p);
            // Short pieces fit ill-defined arcs: bounded like the detector bounds its segments.
            const double first = std::clamp(recon::fit_arc(span.subspan(a, k - a + 1)).theta, -o.max_theta, o.max_theta);
            const double second = std::clamp(recon::fit_arc(span.subspan(k, b - k + 1)).theta, -o.max_theta, o.max_theta);
            const Vec2 in_dir = p[k] - p[k - gap];
            const Vec2 out_dir = p[k + gap] - p[k];
            const double turn = std::abs(std::atan2(cross(in_dir, out_dir), dot(in_dir, out_dir)));
            const double lambda = std::clamp(turn / (std::numbers::pi / 2.0), 0.0, 1.0);
            const auto at = static_cast<std::ptrdiff_t>(i) + 1;
            fit.thetas[i] = first;
            fit.thetas.insert(fit.thetas.begin() + at, second);
            fit.keys.insert(fit.keys.begin() + at, k);
            fit.wanted.insert(fit.wanted.begin() + at, e.at);
            fit.gesture.strokes[i].theta = first;
            fit.gesture.strokes.insert(fit.gesture.strokes.begin() + at,
                                       StrokeParams{o.dt_min + (o.dt_max - o.dt_min) * lambda, second, o.T, o.Ac});
            fit.gesture.targets.insert(fit.gesture.targets.begin() + at, e.at);
            // A piece much shorter than the one before it must not run mostly inside it: its key point
            // (a speed-curve crossing) would be ill-defined and refinement diverged on the letters.
            for (std::size_t j = std::max<std::size_t>(i, 1); j <= i + 1; ++j) {
                const std::size_t length = fit.keys[j + 1] - fit.keys[j];
                const std::size_t before = fit.keys[j] - fit.keys[j - 1];
                if (4 * length < before) fit.gesture.strokes[j].dt = std::max(fit.gesture.strokes[j].dt, o.dt_max);
            }
        }
        return changed;
    }
};

/// Per segment of `fit`, its worst out-of-tolerance distance (0 if none) and where, as a sample index.
struct SegmentWorst {
    std::vector<double> distance;
    std::vector<std::size_t> sample;
    std::vector<Vec2> at;  ///< the input point itself (an input vertex, or the input nearest a path sample)
};

SegmentWorst worst_by_segment(const Fit& fit, const recon::PathDeviation& dev, const std::vector<Vec2>& path,
                              const ToleranceContext& c) {
    const std::size_t m = fit.thetas.size();
    const std::size_t n = c.p.size();
    const double step = c.in.arc.back() / static_cast<double>(n - 1);
    SegmentWorst w{std::vector<double>(m, 0.0), std::vector<std::size_t>(m, 0), std::vector<Vec2>(m)};
    const recon::PolylineDistance to_input(c.in.points);
    for (std::size_t j = 0; j < dev.distances.size(); ++j) {
        if (dev.distances[j] <= c.o.tolerance) continue;
        const auto [s, at] = input_point_of(j, path.size(), c.in, to_input, path);
        const auto k = static_cast<std::size_t>(std::clamp(std::round(s / step), 0.0, static_cast<double>(n - 1)));
        const auto seg = static_cast<std::size_t>(std::upper_bound(fit.keys.begin(), fit.keys.end(), k) - fit.keys.begin());
        const std::size_t i = std::clamp<std::size_t>(seg, 1, m) - 1;  // segment keys[i]..keys[i+1]
        if (dev.distances[j] > w.distance[i]) {
            w.distance[i] = dev.distances[j];
            w.sample[i] = k;
            w.at[i] = at;
        }
    }
    return w;
}

/// Tolerance refinement (docs/reconstruction.md, step 6). Rounds of edits from the best fit so far:
/// first one edit per out-of-tolerance segment at once; when such a round does not lower the largest
/// deviation, alternatives for the worst segment alone, one at a time; it stops when none helps.
/// A fit only counts as better if its SNR is at most kSnrGuardDb below the plain reconstruction's.
void meet_tolerance(Fit& fit, std::vector<Vec2>& path, recon::PathDeviation& dev, const ToleranceContext& c,
                    Clock::time_point deadline, GestureReconstruction& report) {
    constexpr double kSnrGuardDb = 0.3;
    const std::size_t n = c.p.size();
    auto error_of = [&c](const std::vector<Vec2>& q) {
        double e = 0.0;
        for (std::size_t k = 0; k < q.size(); ++k) e += dot(c.resampled[k] - q[k], c.resampled[k] - q[k]);
        return e;
    };
    const double error_limit = error_of(trajectory_by_arc_length(GestureMotion(fit.gesture), n)) * std::pow(10.0, kSnrGuardDb / 10.0);
    // Refines an edited fit, measures it and, if better, makes it the current one.
    auto attempt = [&](Fit next) {
        ++report.tolerance_rounds;
        refine_targets(next, c.threshold, c.o);
        const GestureMotion motion(next.gesture);
        std::vector<Vec2> q = trajectory_by_arc_length(motion, kDeviationOversampling * n);
        recon::PathDeviation d = recon::path_deviation(c.in.points, q);
        if (!(d.max < dev.max) || error_of(trajectory_by_arc_length(motion, n)) > error_limit) return false;
        fit = std::move(next);
        path = std::move(q);
        dev = std::move(d);
        return true;
    };
    // First the same key points, refined to the tighter threshold: that alone fixes ends that fall short.
    if (c.tighter) attempt(fit);
    bool batch = true;
    while (dev.max > c.o.tolerance && report.tolerance_rounds < c.o.tolerance_rounds) {
        if (Clock::now() > deadline) {
            report.tolerance_timed_out = true;
            break;
        }
        const SegmentWorst w = worst_by_segment(fit, dev, path, c);
        const std::size_t m = fit.thetas.size();
        // The natural edit for a segment: a key point at its worst sample, or, when that sits on a key
        // point (a corner the overlap rounds off), a larger Δt there, or else a key point beside it.
        // The natural edit for a segment: near a key point (a corner) a larger Δt there (less overlap,
        // a sharper corner); elsewhere, or when that cannot go higher, a new key point.
        auto primary = [&](std::size_t i) {
            const std::size_t a = fit.keys[i];
            const std::size_t b = fit.keys[i + 1];
            const std::size_t k = w.sample[i];
            const std::size_t near = std::max(c.gap, c.o.min_segment_samples);
            const bool near_start = k < a + near && k - a <= b - k;
            const bool near_end = k + near > b && k - a > b - k;
            for (const std::size_t key : {near_start ? a : b}) {
                if (!near_start && !near_end) break;
                if (c.can_raise(fit, key)) return Edit{Edit::Raise, key, {}};
            }
            if (c.can_split(fit, k)) return Edit{Edit::Split, k, w.at[i]};
            const std::size_t beside = k - a < b - k ? a + c.gap : b - c.gap;
            return Edit{Edit::Split, beside, c.p[beside]};
        };
        if (batch) {
            std::vector<Edit> edits;
            for (std::size_t i = 0; i < m; ++i)
                if (w.distance[i] > 0.0) edits.push_back(primary(i));
            Fit next = fit;
            if (c.apply(next, edits) && attempt(std::move(next))) continue;
            batch = false;
            continue;
        }
        const auto worst = static_cast<std::size_t>(std::max_element(w.distance.begin(), w.distance.end()) - w.distance.begin());
        const std::size_t a = fit.keys[worst];
        const std::size_t b = fit.keys[worst + 1];
        const std::size_t k = w.sample[worst];
        const Vec2 at = w.at[worst];
        const std::vector<Edit> candidates{primary(worst),
                                           Edit{Edit::Split, k, at},
                                           // the key point onto the input point: the resampling cuts corners of sparse polylines
                                           Edit{Edit::Snap, k - a < b - k ? a : b, at},
                                           Edit{Edit::Raise, a, {}},
                                           Edit{Edit::Raise, b, {}},
                                           Edit{Edit::Split, (a + k) / 2, c.p[(a + k) / 2]},
                                           Edit{Edit::Split, (k + b) / 2, c.p[(k + b) / 2]},
                                           Edit{Edit::Split, (a + b) / 2, c.p[(a + b) / 2]}};
        bool improved = false;
        for (std::size_t e = 0; e < candidates.size() && !improved; ++e) {
            if (std::find(candidates.begin(), candidates.begin() + static_cast<std::ptrdiff_t>(e), candidates[e]) !=
                candidates.begin() + static_cast<std::ptrdiff_t>(e))
                continue;  // tried already
            Fit next = fit;
            if (c.apply(next, {candidates[e]})) improved = attempt(std::move(next));
            if (report.tolerance_rounds >= c.o.tolerance_rounds) break;
        }
        if (!improved) break;  // nothing helps the worst point: the tolerance cannot be met this way
        batch = true;
    }
}

StrokeResult reconstruct_stroke(const std::vector<Vec2>& input, double spacing, const std::vector<double>& kernel,
                                const std::vector<double>& fine_kernel, double dot_length, Clock::time_point deadline,
                                const ReconstructOptions& o, std::vector<double>& distances) {
    const double length = recon::polyline_length(input);
    if (!(length > 0.0)) {
        StrokeResult r = dot_gesture(input.front(), dot_length, o);
        const std::vector<Vec2> path = trajectory_by_arc_length(GestureMotion(r.gesture), 16);
        recon::PathDeviation dev = recon::path_deviation(input, path);
        r.report.max_deviation = dev.max;
        r.report.p99_deviation = dev.p99;
        r.report.tolerance_met = o.tolerance <= 0.0 || dev.max <= o.tolerance;
        distances.insert(distances.end(), dev.distances.begin(), dev.distances.end());
        return r;
    }
    Bounds box;
    for (const Vec2 q : input) box.add(q);
    const double diagonal = std::max(box.diagonal(), 1e-300);

    // (i) Uniform resampling; a scribble far longer than its box is capped so cost stays bounded.
    double count_f = std::round(length / spacing) + 1.0;
    count_f = std::min(count_f, 20.0 * static_cast<double>(input.size()) + 400.0);
    const auto count = static_cast<std::size_t>(std::max(2.0, count_f));
    StrokeResult r;
    r.report.resampled = recon::resample_uniform(input, count);
    const std::vector<Vec2> p = o.position_smoothing > 1 && count > 2 * o.position_smoothing
                                    ? recon::resample_uniform(recon::smooth_positions(r.report.resampled, o.position_smoothing), count)
                                    : r.report.resampled;

    // (ii) Sharpness and key points.
    const std::vector<double> raw = recon::turning_sharpness(p);
    const std::vector<double> sharp = recon::smooth(raw, kernel);
    const std::vector<double> fine = recon::smooth(raw, fine_kernel);
    // (iii) Arcs between key points (segments split where one arc does not fit).
    const Segmentation seg = segment(p, sharp, fine, diagonal, o);
    const std::size_t m = seg.thetas.size();

    // (iv) Sharpness of each interior key point → Δt of the stroke that starts there.
    const std::vector<std::size_t> interior(seg.keys.begin() + 1, seg.keys.end() - 1);
    const double spread0 = recon::kernel_spread(kernel);
    const double spread_max = o.sharp_spread_ratio * spread0;
    const std::vector<double> spreads =
        recon::em_peak_spreads(sharp, interior, spread0, 2.0 * spread_max, o.em_iterations, o.em_tolerance);
    Fit fit;
    fit.keys = seg.keys;
    for (const std::size_t k : seg.keys) fit.wanted.push_back(p[k]);
    fit.thetas = seg.thetas;
    Gesture& g = fit.gesture;
    g.targets.reserve(m + 1);
    for (const std::size_t k : seg.keys) g.targets.push_back(p[k]);
    for (std::size_t i = 0; i < m; ++i) {
        double dt = 0.0;
        if (i > 0) {
            const double lambda = spread_max > spread0 ? std::clamp((spread_max - spreads[i - 1]) / (spread_max - spread0), 0.0, 1.0) : 1.0;
            dt = o.dt_min + (o.dt_max - o.dt_min) * lambda;
        }
        g.strokes.push_back({dt, seg.thetas[i], o.T, o.Ac});
    }

    // (v) Target (and θ) refinement.
    refine_targets(fit, o.refine_mse * diagonal * diagonal, o);
    std::vector<Vec2> path = trajectory_by_arc_length(GestureMotion(fit.gesture), kDeviationOversampling * p.size());

    // Deviation from the input (always), then refinement towards the tolerance (when one is set).
    const DenseInput in = dense_input(input, length / static_cast<double>(count - 1));
    recon::PathDeviation dev = recon::path_deviation(in.points, path);
    r.report.initial_max_deviation = dev.max;
    if (o.tolerance > 0.0 && dev.max > o.tolerance) {
        const auto by_factor = static_cast<std::size_t>(o.tolerance_stroke_factor * static_cast<double>(m));
        const ToleranceContext context{
            p, r.report.resampled, in,
            // Tolerance splits may come closer than the detector's min_segment_samples: that is their point.
            std::max<std::size_t>(2, o.min_segment_samples / 4),
            std::max({m, by_factor, input.size() / 2}),
            // Key points must land well within the tolerance too (the default threshold allows 1e-3 ×
            // the diagonal, which is how far a straight stroke's asymptotic end falls short).
            std::min(o.refine_mse * diagonal * diagonal, std::pow(0.25 * o.tolerance, 2)),
            std::pow(0.25 * o.tolerance, 2) < o.refine_mse * diagonal * diagonal, o};
        meet_tolerance(fit, path, dev, context, deadline, r.report);
    }

    r.report.key_points = fit.wanted;
    r.report.iterations = fit.iterations;
    r.report.key_point_rms = fit.key_point_rms;
    r.report.strokes = fit.thetas.size();
    r.report.added_strokes = fit.thetas.size() - m;
    r.report.max_deviation = dev.max;
    r.report.p99_deviation = dev.p99;
    r.report.tolerance_met = o.tolerance <= 0.0 || dev.max <= o.tolerance;
    r.report.reconstructed = trajectory_by_arc_length(GestureMotion(fit.gesture), p.size());
    r.gesture = std::move(fit.gesture);
    distances.insert(distances.end(), dev.distances.begin(), dev.distances.end());
    return r;
}

std::string where(std::size_t stroke, std::size_t point) {
    return "stroke " + std::to_string(stroke) + ", point " + std::to_string(point);
}

}  // namespace

void validate(const ReconstructOptions& o) {
    auto positive = [](double v, const char* field) {
        if (!std::isfinite(v) || v <= 0.0) {
            std::ostringstream msg;
            msg << "reconstruction option '" << field << "' = " << v << " must be a finite number > 0";
            throw InputError(msg.str());
        }
    };
    positive(o.samples_per_diagonal, "samples_per_diagonal");
    positive(o.max_samples_per_trace_diagonal, "max_samples_per_trace_diagonal");
    if (!std::isfinite(o.spacing) || o.spacing < 0.0) throw InputError("reconstruction option 'spacing' must be >= 0");
    if (o.hann_window < 1) throw InputError("reconstruction option 'hann_window' must be at least 1 sample");
    if (!std::isfinite(o.min_peak) || o.min_peak < 0.0) throw InputError("reconstruction option 'min_peak' must be >= 0");
    if (!(o.min_prominence >= 0.0 && o.min_prominence <= 1.0)) throw InputError("reconstruction option 'min_prominence' must lie in [0, 1]");
    positive(o.max_arc_deviation, "max_arc_deviation");
    if (!(o.max_theta > 0.0 && o.max_theta < std::numbers::pi)) throw InputError("reconstruction option 'max_theta' must lie in (0, pi)");
    if (o.min_segment_samples < 2) throw InputError("reconstruction option 'min_segment_samples' must be at least 2");
    positive(o.em_tolerance, "em_tolerance");
    if (!(o.sharp_spread_ratio > 1.0) || !std::isfinite(o.sharp_spread_ratio))
        throw InputError("reconstruction option 'sharp_spread_ratio' must be > 1");
    if (!std::isfinite(o.dt_min) || !std::isfinite(o.dt_max) || o.dt_min < 0.0 || o.dt_max < o.dt_min)
        throw InputError("reconstruction options must satisfy 0 <= dt_min <= dt_max");
    positive(o.refine_mse, "refine_mse");
    positive(o.refine_theta_tolerance, "refine_theta_tolerance");
    positive(o.refine_theta_range, "refine_theta_range");
    positive(o.T, "T");
    if (!(o.Ac > 0.0 && o.Ac < 1.0)) throw InputError("reconstruction option 'Ac' must lie in (0, 1)");
    positive(o.dot_length, "dot_length");
    if (!std::isfinite(o.tolerance) || o.tolerance < 0.0)
        throw InputError("reconstruction option 'tolerance' must be a finite number >= 0 (0: no tolerance)");
    positive(o.tolerance_stroke_factor, "tolerance_stroke_factor");
    positive(o.tolerance_time_limit, "tolerance_time_limit");
    if (!std::isfinite(o.tolerance_dt_max) || o.tolerance_dt_max < 0.0)
        throw InputError("reconstruction option 'tolerance_dt_max' must be a finite number >= 0");
}

ReconstructionResult reconstruct(const Trace& trace, const ReconstructOptions& o) {
    validate(o);
    if (trace.strokes.empty()) throw InputError("nothing to reconstruct: the drawing has no pen-down strokes");
    Bounds all;
    std::vector<std::vector<Vec2>> strokes(trace.strokes.size());
    for (std::size_t s = 0; s < trace.strokes.size(); ++s) {
        const auto& pts = trace.strokes[s].points;
        if (pts.empty()) throw InputError("stroke " + std::to_string(s) + " has no points");
        for (std::size_t i = 0; i < pts.size(); ++i) {
            const Vec2 q = pts[i].position;
            if (!std::isfinite(q.x) || !std::isfinite(q.y)) throw InputError(where(s, i) + ": coordinate is not a finite number");
            all.add(q);
            // Consecutive duplicates carry no geometry (and would make turning angles undefined).
            if (strokes[s].empty() || !(strokes[s].back() == q)) strokes[s].push_back(q);
        }
    }
    const double trace_diag = all.diagonal();
    const double dot_length = trace_diag > 0.0 ? o.dot_length * trace_diag : o.dot_length;
    const std::vector<double> kernel = recon::hann_kernel(o.hann_window);
    const std::vector<double> fine_kernel = recon::hann_kernel(std::max<std::size_t>(o.hann_window / 4, 1));

    ReconstructionResult result;
    result.tolerance = o.tolerance;
    std::vector<double> distances;  // every gesture's pooled deviations, for the overall 99th percentile
    const auto deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(o.tolerance_time_limit));
    double signal = 0.0;
    double noise = 0.0;
    Vec2 mean{};
    std::size_t mean_count = 0;
    for (std::size_t s = 0; s < strokes.size(); ++s) {
        Bounds box;
        for (const Vec2 q : strokes[s]) box.add(q);
        double spacing = o.spacing;
        if (spacing <= 0.0) spacing = std::max(box.diagonal() / o.samples_per_diagonal, trace_diag / o.max_samples_per_trace_diagonal);
        StrokeResult r = reconstruct_stroke(strokes[s], spacing, kernel, fine_kernel, dot_length, deadline, o, distances);
        GestureReconstruction& rep = r.report;
        if (!rep.dot) {
            Vec2 m{};
            for (const Vec2 q : rep.resampled) m += q;
            m = m / static_cast<double>(rep.resampled.size());
            double sig = 0.0;
            double err = 0.0;
            for (std::size_t k = 0; k < rep.resampled.size(); ++k) {
                const Vec2 d = rep.resampled[k] - m;
                const Vec2 e = rep.resampled[k] - rep.reconstructed[k];
                sig += dot(d, d);
                err += dot(e, e);
                mean += rep.resampled[k];
                ++mean_count;
            }
            rep.snr_t_db = snr_db(sig, err);
            noise += err;
        }
        result.iterations += rep.iterations;
        result.max_iterations = std::max(result.max_iterations, rep.iterations);
        result.strokes += rep.strokes;
        result.added_strokes += rep.added_strokes;
        result.max_deviation = std::max(result.max_deviation, rep.max_deviation);
        result.initial_max_deviation = std::max(result.initial_max_deviation, rep.initial_max_deviation);
        result.tolerance_met = result.tolerance_met && rep.tolerance_met;
        result.plan.gestures.push_back(std::move(r.gesture));
        result.gestures.push_back(std::move(rep));
    }
    if (mean_count > 0) {
        mean = mean / static_cast<double>(mean_count);
        for (const GestureReconstruction& rep : result.gestures) {
            if (rep.dot) continue;
            for (const Vec2 q : rep.resampled) signal += dot(q - mean, q - mean);
        }
    }
    result.snr_t_db = snr_db(signal, noise);
    result.p99_deviation = recon::quantile_of(distances, 0.99);
    validate(result.plan);
    return result;
}

double snr_t_db(const std::vector<Vec2>& input, const Gesture& gesture, std::size_t samples) {
    if (input.empty()) return std::numeric_limits<double>::quiet_NaN();
    samples = std::max<std::size_t>(samples, 2);
    const std::vector<Vec2> p = recon::resample_uniform(input, samples);
    const std::vector<Vec2> q = trajectory_by_arc_length(GestureMotion(gesture), samples);
    Vec2 mean{};
    for (const Vec2 v : p) mean += v;
    mean = mean / static_cast<double>(p.size());
    double sig = 0.0;
    double err = 0.0;
    for (std::size_t k = 0; k < p.size(); ++k) {
        sig += dot(p[k] - mean, p[k] - mean);
        err += dot(p[k] - q[k], p[k] - q[k]);
    }
    return snr_db(sig, err);
}

double snr_v_db(const Gesture& truth, const Gesture& estimate, std::size_t samples, TimeAlignment alignment) {
    samples = std::max<std::size_t>(samples, 2);
    auto profile = [samples](const Gesture& g) {
        const GestureMotion motion(g);
        const double t0 = motion.start_time();
        const double duration = motion.end_time() - t0;
        std::vector<double> times(samples);
        for (std::size_t j = 0; j < samples; ++j) times[j] = t0 + duration * static_cast<double>(j) / static_cast<double>(samples - 1);
        std::vector<Vec2> pos(samples), vel(samples);
        motion.evaluate(times, pos, vel);
        std::vector<double> speed(samples);
        for (std::size_t j = 0; j < samples; ++j) speed[j] = norm(vel[j]) * duration;
        return speed;
    };
    const std::vector<double> a = profile(truth);
    const std::vector<double> b = profile(estimate);
    double mean = 0.0;
    for (const double v : a) mean += v;
    mean /= static_cast<double>(a.size());
    double sig = 0.0;
    for (const double v : a) sig += (v - mean) * (v - mean);
    double err = 0.0;
    if (alignment == TimeAlignment::Linear) {
        for (std::size_t j = 0; j < a.size(); ++j) err += (a[j] - b[j]) * (a[j] - b[j]);
        return snr_db(sig, err);
    }
    // DTW inside a Sakoe–Chiba band; the error is summed along the optimal path and rescaled to the
    // number of samples so it compares with the signal energy.
    const std::size_t n = samples;
    const std::size_t band = std::max<std::size_t>(n / 10, 2);
    constexpr double inf = std::numeric_limits<double>::infinity();
    std::vector<double> cost((n + 1) * (n + 1), inf);
    std::vector<std::uint32_t> steps((n + 1) * (n + 1), 0);
    auto at = [n](std::size_t i, std::size_t j) { return i * (n + 1) + j; };
    cost[at(0, 0)] = 0.0;
    for (std::size_t i = 1; i <= n; ++i) {
        const std::size_t lo = i > band ? i - band : 1;
        const std::size_t hi = std::min(n, i + band);
        for (std::size_t j = lo; j <= hi; ++j) {
            const double d = (a[i - 1] - b[j - 1]) * (a[i - 1] - b[j - 1]);
            std::size_t from = at(i - 1, j - 1);
            if (cost[at(i - 1, j)] < cost[from]) from = at(i - 1, j);
            if (cost[at(i, j - 1)] < cost[from]) from = at(i, j - 1);
            cost[at(i, j)] = cost[from] + d;
            steps[at(i, j)] = steps[from] + 1;
        }
    }
    err = cost[at(n, n)] * static_cast<double>(n) / static_cast<double>(std::max<std::uint32_t>(steps[at(n, n)], 1));
    return snr_db(sig, err);
}

Trace trace_from_plan(const Plan& plan, double rate_hz) {
    const Trajectory trajectory = sample_plan(plan, rate_hz);
    Trace trace;
    std::uint32_t current = std::numeric_limits<std::uint32_t>::max();
    for (const Sample& s : trajectory.samples) {
        if (!s.pen_down) continue;
        if (trace.strokes.empty() || s.segment != current) {
            trace.strokes.emplace_back();
            current = s.segment;
        }
        TracePoint tp;
        tp.position = s.position;
        tp.t = s.t;
        trace.strokes.back().points.push_back(tp);
    }
    return trace;
}

}  // namespace ductus
