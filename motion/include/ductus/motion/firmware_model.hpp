#pragma once
// What a GRBL-style look-ahead planner does with a run of linear blocks that starts and ends at
// rest: junction speeds from the junction deviation, per-axis rate and acceleration limits along
// each block, the reverse and forward passes, and each block's trapezoid. The G-code emitter uses
// it to choose each block's cruise feed so that the firmware, accelerating the way it does, takes
// the planned time over it (the feed is not the mean speed L/T); the dry run uses it to recompute
// the plan from a G-code file.
#include <array>
#include <cstddef>
#include <span>

#include "ductus/motion/machine.hpp"

namespace ductus::motion {

struct MachineProfile;

struct FirmwareLimits {
    std::array<double, 3> acceleration{};  ///< mm/s² per axis ($120–$122)
    std::array<double, 3> max_rate{};      ///< mm/s per axis ($110–$112)
    double junction_deviation = 0.01;      ///< mm ($11)
    std::size_t lookahead_blocks = 15;     ///< the planner plans to rest after this many blocks
    std::array<double, 3> steps_per_mm{};  ///< targets are rounded to whole steps ($100–$102); 0: not
    double min_step_rate = 0.0;            ///< steps/s of the busiest axis, at least (GcodeSettings::min_step_rate)
};
/// The limits a G-code machine profile gives its firmware (x, y from the actuators and the G-code
/// acceleration; z from the Z pen's feed and acceleration).
FirmwareLimits firmware_limits(const MachineProfile& m);

/// How long after the start of `G4 P<seconds>` the firmware moves again: the dwell as it runs it
/// (GcodeSettings::dwell_step_s, dwell_overhead_s) and the start latency after it. Dwells in a
/// row with no motion between pay the latency once: `first_since_motion` false for the later ones.
double firmware_dwell_s(const GcodeSettings& g, double seconds, bool first_since_motion = true);

/// The slowest speed (mm/s) the firmware moves at along `unit`: its minimum step rate on the
/// busiest axis (0: no floor, or steps unknown).
double firmware_floor_speed(const FirmwareLimits& limits, const std::array<double, 3>& unit);

struct FirmwareBlock {
    std::array<double, 3> unit{};  ///< direction
    double length = 0.0;           ///< mm
    double target_s = 0.0;         ///< planned duration (match_firmware_feeds)
    double feed = 0.0;             ///< mm/s: the programmed (cruise) feed
    double min_speed = 0.0;        ///< mm/s: the firmware never steps slower (its step-rate floor)
    // Filled in by plan_firmware_run:
    double duration = 0.0;
    double entry_speed = 0.0, exit_speed = 0.0, nominal_speed = 0.0, acceleration = 0.0;
    double max_rate = 0.0;            ///< along the direction (0: not computed yet)
    double junction_speed_sqr = 0.0;  ///< limit at the junction with the block before
    /// Distance from the block's start t seconds into it, and the speed then.
    [[nodiscard]] double distance_at(double t, double* speed = nullptr) const;
};

/// The block from `from` to `to` (mm) as the firmware sees it: both ends rounded to whole steps,
/// direction and length from the step counts. Length 0: no steps, the firmware drops the line.
FirmwareBlock firmware_block(const std::array<double, 3>& from, const std::array<double, 3>& to, const FirmwareLimits& limits);

/// Plans the run as the firmware would with the blocks' feeds: entry, exit and nominal speeds,
/// acceleration and duration of every block. A block whose speeds all lie below its `min_speed`
/// runs at that speed throughout (ramps that cross it are timed without it: they last well under
/// a millisecond at these accelerations).
void plan_firmware_run(std::span<FirmwareBlock> run, const FirmwareLimits& limits);

/// Adjusts the feeds so that the firmware's durations match `target_s` (feeds start at L/T, stay
/// ≥ `min_feed` and the block's `min_speed`, within the axes' rates and ≤ `max_boost`·L/T), then
/// plans the run. Returns the
/// firmware's total time minus the planned total: what it still cannot follow (planned changes of
/// speed faster than its acceleration).
double match_firmware_feeds(std::span<FirmwareBlock> run, const FirmwareLimits& limits, double min_feed,
                            double max_boost = 2.0);

}  // namespace ductus::motion
