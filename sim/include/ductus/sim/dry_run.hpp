#pragma once
// Dry run: a compiled program executed on a simulator in virtual time, and how faithfully the
// executed motion follows the plan (DESIGN §6): duration ratio, speed-profile error e_v, shape error
// (e_v after removing the uniform time scale) and path deviation.
#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "ductus/motion/machine.hpp"
#include "ductus/planner/trajectory.hpp"
#include "ductus/sim/fidelity.hpp"
#include "ductus/sim/motion_log.hpp"

namespace ductus::sim {

enum class ProgramKind { gcode, ebb };

struct DryRunOptions {
    double baud = 115200.0;      ///< serial line modelled between streamer and device (0 = instant)
    double timeout_s = 36000.0;  ///< virtual-time bound
    double grid_hz = 1000.0;     ///< comparison grid and log rate
    std::function<void(double fraction)> progress;  ///< share of the program streamed (optional)
    /// Each raw simulator log sample (device clock) as it is taken, e.g. to write the log out:
    /// the dry run itself holds none of them.
    MotionLog::Sink on_log_sample;
    /// Each sample of the plan compared against (program clock), in order.
    std::function<void(const Sample&)> on_planned_sample;
    bool keep_executed_paths = false;  ///< also reduce the executed pen-down paths (DryRunResult::executed), for a preview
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
    double start_s = 0.0;             ///< device clock at the program's start (its first line read): program clock 0
    double virtual_s = 0.0;           ///< device clock at the last log sample
    std::size_t log_samples = 0;      ///< simulator log samples taken (none held)
    MotionTrace planned;              ///< the plan, reduced (program clock, machine mm)
    MotionTrace executed;             ///< what the simulator did, reduced, same clock (paths if asked)
};

/// The planned timeline of a program, recomputed from its text: G1 at its F, G0 on a trapezoid
/// with the machine's rate and acceleration, G4 dwells; EBB SM/LM/SP durations and steps.
/// Sampled at `rate_hz` on the program clock.
Trajectory planned_from_program(std::string_view text, ProgramKind kind, const motion::MachineProfile& m,
                                double rate_hz);

/// Streams the program into the machine's simulator (character counting for G-code, a window
/// of two un-acknowledged commands for EBB) and compares with `planned` (recomputed from the
/// program when empty).
DryRunResult dry_run(std::string_view text, ProgramKind kind, const motion::MachineProfile& m,
                     const DryRunOptions& options = {}, Trajectory planned = {});

}  // namespace ductus::sim
