#pragma once
// Exact geometry, ΣΛ timing: a drawing without timing of its own (SVG, Hershey text, CSV without
// times) keeps its path point for point, and only the speed along it is made human. The path is
// cut at its corners (vertices where a firmware's junction model would nearly stop the pen, and
// vertices that would hold a whole long piece to their speed) and moves between corners with one
// lognormal speed bell each (the ΣΛ stroke profile, DESIGN §3, with the paper's Ac = 0.1). As ΣΛ
// strokes do, the bells overlap and their displacements add, as far as the vertices they pass
// allow: the pen crosses each at no more than its junction speed (at rest where that is nothing)
// and the speed its curve's radius allows, so corners stay sharp and curves flow.
#include <cstddef>
#include <vector>

#include "ductus/planner/trace.hpp"
#include "ductus/planner/trajectory.hpp"

namespace ductus {

/// bell: the ΣΛ speed bells below. constant: the honest baseline plotter drivers use (axicli,
/// saxi, GRBL): cruise at peak_speed, accelerate and decelerate at `acceleration`, through each
/// vertex at no more than its junction speed (a forward and a backward pass, as GRBL's planner).
enum class TimingProfile { bell, constant };

struct PathTimingOptions {
    TimingProfile profile = TimingProfile::bell;
    double peak_speed = 80.0;         ///< units/s: the fastest any bell may reach
    double acceleration = 1000.0;     ///< units/s²: bound on the bells' acceleration; the junction model's
    double jerk = 0.0;                ///< units/s³: bound on the bells' jerk (0 = none)
    double junction_deviation = 0.01; ///< units: GRBL's junction model, v² = a·δ·sin(φ/2)/(1 − sin(φ/2))
    double corner_speed_ratio = 0.3;  ///< vertices whose junction speed is below this × peak speed are corners
    /// The bell's Ac (σ = √(−ln(1 − Ac))). Near-symmetric by default (the lognormal's Gaussian
    /// limit): within a given acceleration the paper's 0.1 (a steep rise, a long tail) needs
    /// D² = 10.7·L/a from rest to rest, Ac = 0.001 needs 5.0·L/a (a bang-bang ramp 4·L/a) and
    /// carries a chain of short pieces about 1.3× faster.
    double asymmetry = 0.001;
    double rate_hz = 1000.0;          ///< samples per second at most (every vertex is a sample as well)
    /// Adaptive sampling: each stroke is sampled at samples_per_bell over its shortest bell, between
    /// min_rate_hz and rate_hz, so that long slow drawings do not take memory by the hour (the
    /// machine's emitters interpolate between samples; vertices are always exact samples).
    double samples_per_bell = 10.0;
    double min_rate_hz = 100.0;
    double min_bell_s = 0.01;         ///< shortest bell
    double pen_up_gap_s = 0.1;        ///< time between strokes on the trajectory's clock
};

/// What time_path did, for reports.
struct PathTimingStats {
    std::size_t strokes = 0;
    std::size_t bells = 0;    ///< corner-to-corner pieces
    std::size_t corners = 0;  ///< interior vertices where the pen comes to rest (the bells cannot overlap)
    double drawing_s = 0.0;   ///< total pen-down time
};

/// Every stroke of the trace becomes one pen-down segment of samples on the path itself: every
/// vertex of the input at its own time, and samples at rate_hz between. Velocities are the bells'
/// speeds along the path. InputError for options that are not positive and finite.
Trajectory time_path(const Trace& trace, const PathTimingOptions& options, PathTimingStats* stats = nullptr);

/// The same samples, one trajectory per stroke that draws (a pen-down run each, exactly sized): a
/// big drawing is never held in one growing buffer, and motion::compile takes the runs as they are.
std::vector<Trajectory> time_path_runs(const Trace& trace, const PathTimingOptions& options, PathTimingStats* stats = nullptr);

/// The normalised bell on [0, 1]: the lognormal of the given Ac over its ±2σ window, minus the
/// straight line through its end values (so it starts and ends at rest), scaled to unit area.
/// b(u) and its integral B(u); shape constants for sizing.
class SpeedBell {
public:
    explicit SpeedBell(double asymmetry);
    [[nodiscard]] double speed(double u) const;     ///< b(u)
    [[nodiscard]] double acceleration(double u) const;  ///< b′(u)
    [[nodiscard]] double progress(double u) const;  ///< B(u) = ∫₀ᵘ b
    [[nodiscard]] double time_at(double progress) const;  ///< B⁻¹
    [[nodiscard]] double peak_speed() const { return peak_; }
    [[nodiscard]] double peak_acceleration() const { return peak_accel_; }
    [[nodiscard]] double peak_jerk() const { return peak_jerk_; }

private:
    static constexpr std::size_t kTable = 4096;
    static double lookup(const std::vector<double>& table, double u);  ///< linear in u ∈ [0, 1)
    std::vector<double> b_, db_, cum_;
    double peak_ = 0.0, peak_accel_ = 0.0, peak_jerk_ = 0.0;
};

}  // namespace ductus
