#pragma once
// ΣΛ reconstruction of a drawing (paper §3.2, DESIGN §4): geometry in, plan out. The input's own
// timing is ignored. One gesture per input stroke, in order, in the input's own coordinates.
// docs/reconstruction.md describes every step and parameter.
#include <cstddef>
#include <vector>

#include "ductus/planner/plan.hpp"
#include "ductus/planner/trace.hpp"
#include "ductus/planner/vec2.hpp"

namespace ductus {

struct ReconstructOptions {
    // (i) Uniform resampling. The spacing is the stroke's bounding-box diagonal divided by
    // `samples_per_diagonal`, but never finer than the whole trace's diagonal divided by
    // `max_samples_per_trace_diagonal` (tiny strokes in a big drawing do not cost more than they matter).
    // `spacing` > 0 overrides both with an absolute value in input units.
    double samples_per_diagonal = 400.0;
    double max_samples_per_trace_diagonal = 4000.0;
    double spacing = 0.0;
    // Optional low-pass before the geometry is analysed: the resampled positions are smoothed with a
    // Hann window of `position_smoothing` samples (ends kept) and resampled again. 0 or 1 (the default)
    // turns it off: on the reference data it costs more at corners than it gains on jitter.
    // SNR_t is always measured against the unsmoothed input.
    std::size_t position_smoothing = 0;

    // (ii) Sharpness signal s[k] = 1 − cos θ[k] smoothed by a Hann window of `hann_window` samples;
    // key points are its local maxima at least `min_peak` high with a prominence of at least
    // `min_prominence` × their height.
    std::size_t hann_window = 40;
    double min_peak = 1e-4;
    double min_prominence = 0.5;

    // (iii) Arc fit per segment between key points. A segment is split (at its sharpest sample, or at
    // its middle) while its arc deviates from the samples by more than `max_arc_deviation` × the
    // stroke's diagonal or its half-angle exceeds `max_theta`, as long as both halves keep at least
    // `min_segment_samples` samples.
    double max_arc_deviation = 0.006;
    double max_theta = 1.9;
    std::size_t min_segment_samples = 12;

    // (iv) Sharpness: EM fit of a Gaussian mixture (one component per key point, plus a uniform
    // background) to s[k] as a density, at most `em_iterations` rounds (stops earlier when the spreads
    // move by less than `em_tolerance`, relative). A peak as narrow as the Hann window's own spread
    // (a perfect corner) maps to λ = 1, one `sharp_spread_ratio` times wider or more to λ = 0.
    // Δt_i = dt_min + (dt_max − dt_min)·λ_i.
    std::size_t em_iterations = 30;
    double em_tolerance = 1e-3;
    double sharp_spread_ratio = 3.0;
    double dt_min = 0.3;
    double dt_max = 0.9;

    // (v) Refinement of the targets: v_i ← v_i + p[ẑ_i] − ξ(z_i) until the mean squared key-point error
    // is below `refine_mse` × (stroke diagonal)² or after `refine_iterations` rounds.
    double refine_mse = 1e-6;
    std::size_t refine_iterations = 20;
    // Extension beyond the paper: in the same rounds, θ_i ← θ_i + θ̂_i − θ(ξ between z_{i−1} and z_i), the
    // input arc's angle minus the angle of an arc fitted to the output between its key points, so
    // overlapping strokes do not flatten the arcs. Refinement then also waits for every angle to be
    // within `refine_theta_tolerance` radians.
    bool refine_theta = true;
    double refine_theta_tolerance = 0.01;
    double refine_theta_range = 0.5;  ///< corrected θ stays within this many radians of the fitted θ

    // Fixed shape of every stroke (the paper's values).
    double T = kDefaultStrokeDuration;
    double Ac = kDefaultAsymmetry;

    // A stroke whose points all coincide becomes a tiny straight gesture of this length × the trace's
    // diagonal (or this length in input units when the whole trace is a single point).
    double dot_length = 1e-4;

    // Geometric tolerance, in the trace's own units: the largest distance allowed between the ΣΛ path
    // and the input polyline, both ways. 0 (the default) turns tolerance refinement off; the
    // deviation is measured either way. While a stroke exceeds it, key points are added where it is
    // worst, and Δt is raised at corners the overlap rounds off (up to `tolerance_dt_max` or `dt_max`,
    // the larger; a larger Δt is less overlap). Limits: `tolerance_rounds` re-fits per stroke, at most
    // max(`tolerance_stroke_factor` × the stroke's original ΣΛ strokes, its input points / 2) strokes,
    // and `tolerance_time_limit` seconds of wall time for the whole trace (strokes reached after that
    // keep the plain reconstruction). A re-fit is kept only if it lowers the largest deviation and
    // costs at most 0.3 dB of the stroke's SNR_t.
    double tolerance = 0.0;
    std::size_t tolerance_rounds = 40;
    double tolerance_stroke_factor = 4.0;
    double tolerance_dt_max = 1.0;
    double tolerance_time_limit = 30.0;
};

/// What reconstruction measured for one input stroke / output gesture.
struct GestureReconstruction {
    double snr_t_db = 0.0;            ///< NaN for a single-point stroke (no signal to measure)
    std::size_t iterations = 0;       ///< refinement rounds run
    std::size_t strokes = 0;          ///< ΣΛ strokes in the gesture
    double key_point_rms = 0.0;       ///< RMS distance between output and input key points at the end
    std::vector<Vec2> key_points;     ///< input key points p[ẑ_i], first and last included
    std::vector<Vec2> resampled;      ///< the uniformly resampled input stroke
    std::vector<Vec2> reconstructed;  ///< the gesture's trajectory at the same arc-length fractions
    bool dot = false;                 ///< the stroke was a single point
    // Deviation in the trace's units: distances of the ΣΛ path's samples (`reconstructed`) to the
    // input polyline and of the input's points (every original point, plus points every resampling
    // step) to the ΣΛ path, pooled.
    double max_deviation = 0.0;          ///< the largest of them (two-sided, Hausdorff-like)
    double p99_deviation = 0.0;          ///< their 99th percentile
    double initial_max_deviation = 0.0;  ///< max_deviation before tolerance refinement
    bool tolerance_met = true;           ///< max_deviation <= tolerance (always true without a tolerance)
    std::size_t added_strokes = 0;       ///< strokes added by tolerance refinement
    std::size_t tolerance_rounds = 0;    ///< tolerance refinement rounds run
    bool tolerance_timed_out = false;    ///< refinement stopped at tolerance_time_limit
};

struct ReconstructionResult {
    Plan plan;                                   ///< one gesture per input stroke, in order
    std::vector<GestureReconstruction> gestures;
    double snr_t_db = 0.0;                       ///< over all gestures' samples (global mean as p̄)
    std::size_t iterations = 0;                  ///< total refinement rounds
    std::size_t max_iterations = 0;              ///< the most any gesture needed
    std::size_t strokes = 0;                     ///< total ΣΛ strokes
    double max_deviation = 0.0;                  ///< the largest gesture max_deviation (trace units)
    double p99_deviation = 0.0;                  ///< 99th percentile of every gesture's pooled distances
    double initial_max_deviation = 0.0;          ///< max_deviation before tolerance refinement
    double tolerance = 0.0;                      ///< the tolerance asked for (options.tolerance)
    bool tolerance_met = true;                   ///< every gesture met the tolerance
    std::size_t added_strokes = 0;               ///< strokes added by tolerance refinement
};

/// Reconstructs every stroke. Throws InputError for an empty trace, a stroke without points, or a
/// non-finite coordinate (naming stroke and point), and for options out of range.
ReconstructionResult reconstruct(const Trace& trace, const ReconstructOptions& options = {});

/// Checks the options (InputError naming the field).
void validate(const ReconstructOptions& options);

/// SNR_t in dB between an input polyline and a gesture: both resampled at `samples` equal arc-length
/// fractions; 10·log10(Σ‖p − p̄‖² / Σ‖p − p̂‖²). Capped at 200 dB; NaN when the input has no extent.
double snr_t_db(const std::vector<Vec2>& input, const Gesture& gesture, std::size_t samples = 1000);

/// How snr_v_db() aligns the two speed profiles in time.
enum class TimeAlignment {
    Linear,  ///< each gesture's [start, end] mapped onto [0, 1]
    Dtw,     ///< dynamic time warping of the linearly aligned profiles (band of 10 % of the samples)
};

/// SNR_v in dB between two gestures' speed profiles after time alignment; speeds are multiplied by
/// each gesture's duration (speed in normalised time) so only the shape of the profile counts.
double snr_v_db(const Gesture& truth, const Gesture& estimate, std::size_t samples = 1000,
                TimeAlignment alignment = TimeAlignment::Linear);

/// A trace from a plan: each gesture sampled at `rate_hz` becomes one stroke (positions and times).
Trace trace_from_plan(const Plan& plan, double rate_hz = 200.0);

}  // namespace ductus
