#pragma once
// Uniform, profile-preserving time scaling (DESIGN §6): t' = k t divides velocity by k, acceleration
// by k², jerk by k³; k* = max(1, max|v|/v_max, √(max|a|/a_max), ∛(max|j|/j_max)) over all actuators (and
// over the pen's own speed and acceleration where the machine bounds them: MachineProfile::pen_path),
// with derivatives taken by finite differences of the IK'd samples.
#include <array>
#include <span>
#include <string>
#include <vector>

#include "ductus/motion/machine.hpp"
#include "ductus/planner/trajectory.hpp"

namespace ductus::motion {

struct ActuatorDerivativePeaks {
    double velocity = 0.0, acceleration = 0.0, jerk = 0.0;
};

struct TimeScaling {
    double k = 1.0;
    std::string binding_limit = "none";  ///< "velocity of x", "acceleration of m1", …, or "none" when k = 1
    std::array<ActuatorDerivativePeaks, 2> raw{};     ///< before scaling
    std::array<ActuatorDerivativePeaks, 2> scaled{};  ///< after scaling (raw ÷ k, k², k³)
    ActuatorDerivativePeaks pen_raw{}, pen_scaled{};  ///< the pen's own |v|, |a| in the page plane (machines with pen_path limits)
};

/// Peaks of |q'|, |q''|, |q'''| of each actuator over one run of samples (finite differences on
/// the samples' own, possibly non-uniform, times). Samples must be reachable.
std::array<ActuatorDerivativePeaks, 2> actuator_peaks(const Kinematics& k, std::span<const Sample> samples);

/// Peaks of the pen's own speed |p'|, acceleration |p''| and jerk |p'''| in the page plane (the same
/// divided differences, on positions): what pen_path limits bound.
ActuatorDerivativePeaks pen_path_peaks(std::span<const Sample> samples);

/// The same peaks along the path: of the arc length's derivatives (the speed, its rate of change
/// and that one's), which leave out the velocity's turning.
ActuatorDerivativePeaks pen_path_peaks_along(std::span<const Sample> samples);

/// How the pen's own limits (MachineProfile::pen_path) are measured. `vector`: the velocity's
/// change, turning included (ΣΛ strokes, whose curves are their own). `along_path`: the speed's
/// change along the path, for exact-geometry paths whose corners and curves path timing already
/// holds to the junction model and their radius: axicli's planner likewise bounds the speed's
/// change by its acceleration and each corner by its cornering, apart.
enum class PenPathMeasure { vector, along_path };

/// k* over several runs (each run is differentiated on its own; runs do not connect). With
/// window_s > 0 the derivatives are taken on the run resampled every window_s seconds: a polyline's
/// vertex is a change of direction in no time, which machines round over their own time constant
/// (GRBL's junction deviation, the EBB's millisecond moves), not an infinite acceleration.
TimeScaling compute_time_scaling(const MachineProfile& m, std::span<const std::span<const Sample>> runs, double window_s = 0.0,
                                 PenPathMeasure pen_measure = PenPathMeasure::vector);

/// Stretches a run's time axis by k about its first sample; velocities ÷ k.
void apply_time_scale(std::span<Sample> samples, double k);

}  // namespace ductus::motion
