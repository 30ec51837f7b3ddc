#pragma once
// Dry run: a compiled program executed on a simulator in virtual time, and how faithfully the
// executed motion follows the plan (DESIGN §6): duration ratio, speed-profile error e_v, shape error
// (e_v after removing the uniform time scale) and path deviation.
#include <cstddef>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "ductus/motion/machine.hpp"
#include "ductus/planner/trajectory.hpp"
#include "ductus/sim/motion_log.hpp"

namespace ductus::sim {

enum class ProgramKind { gcode, ebb };

struct DryRunOptions {
    double baud = 115200.0;      ///< serial line modelled between streamer and device (0 = instant)
    double timeout_s = 36000.0;  ///< virtual-time bound
    double grid_hz = 1000.0;     ///< comparison grid and log rate
    std::function<void(double fraction)> progress;  ///< share of the program streamed (optional)
};

struct Fidelity {
    double duration_s = 0.0;          ///< executed, from the first command received to the last motion or dwell
    double planned_duration_s = 0.0;
    double duration_ratio = 0.0;      ///< executed / planned
    double speed_error = 0.0;         ///< ‖v_exec − v_plan‖₂ / ‖v_plan‖₂ on a common grid
    double shape_error = 0.0;         ///< the same with v_exec time-scaled by the duration ratio
    double path_deviation_mm = 0.0;   ///< largest distance of an executed pen-down point from the planned pen-down path
    double path_deviation_rms_mm = 0.0;
};

struct DryRunResult {
    Fidelity fidelity;
    std::size_t lines = 0;            ///< commands executed (answered)
    std::size_t errors = 0;           ///< error:N / !Err answers
    std::size_t alarms = 0;
    std::size_t pauses = 0;           ///< program pauses (G-code M0, EBB "; pause" lines), gone on from at once
    std::uint64_t bytes_lost = 0;
    double planner_full_fraction = 0.0;  ///< GRBL: share of the executed time with ≥ 12 of 15 blocks queued
    double real_s = 0.0;              ///< wall-clock time of the whole dry run (plan, simulation, comparison)
    double sim_s = 0.0;               ///< wall-clock time of the streaming and simulation alone
    Trajectory planned;               ///< the plan, on the program clock (machine mm)
    Trajectory executed;              ///< what the simulator did, same clock
    MotionLog log;                    ///< raw simulator log (device clock)
};

/// The planned timeline of a program, recomputed from its text: G1 at its F, G0 on a trapezoid
/// with the machine's rate and acceleration, G4 dwells; EBB SM/LM/SP durations and steps.
/// Sampled at `rate_hz` on the program clock.
Trajectory planned_from_program(std::string_view text, ProgramKind kind, const motion::MachineProfile& m,
                                double rate_hz);

/// Fidelity of `executed` against `planned` (both on the program clock, machine mm).
Fidelity compare(const Trajectory& planned, const Trajectory& executed, double grid_hz);

/// Streams the program into the machine's simulator (character counting for G-code, a window
/// of two un-acknowledged commands for EBB) and compares with `planned` (recomputed from the
/// program when empty).
DryRunResult dry_run(std::string_view text, ProgramKind kind, const motion::MachineProfile& m,
                     const DryRunOptions& options = {}, Trajectory planned = {});

}  // namespace ductus::sim
