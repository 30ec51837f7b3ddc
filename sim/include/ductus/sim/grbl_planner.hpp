#pragma once
// GRBL 1.1's motion planner (planner.c) and an analytic stand-in for its stepper: a ring of 15
// usable blocks, junction speeds from the junction deviation, per-axis rate and acceleration
// limits, and the reverse/forward re-planning pass with GRBL's "planned" pointer, run every time
// a block arrives. The executor follows each block's trapezoid exactly in continuous time
// (GRBL approximates it with 10 ms segments; the difference is far below a step), except where
// the planned speed lies below the stepper's slowest step rate: there the steps come at that rate,
// so the block runs ahead of its plan (stepper.c: the timer period saturates at 0xFFFF).
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <deque>

#include "ductus/sim/grbl_settings.hpp"

namespace ductus::sim {

struct PlannerLimits {
    Axes max_rate{};     ///< mm/s per axis
    Axes acceleration{}; ///< mm/s² per axis
    Axes steps_per_mm{};
    double junction_deviation = 0.01;  ///< mm
    /// The stepper's slowest rate on a block's busiest axis, steps/s (0: none). GRBL 1.1 with
    /// AMASS on a 16 MHz AVR: 16e6 / (0xFFFF · 8) ≈ 30.5; not a $ setting but the chip's.
    double min_step_rate = 0.0;
    static PlannerLimits from(const GrblSettings& s, double min_step_rate = 0.0);
};

struct PlannerBlock {
    Axes start{};                ///< machine mm (quantised to steps, as GRBL does)
    Axes end{};
    Axes unit{};                 ///< unit direction
    double length = 0.0;         ///< full length, mm
    double millimeters = 0.0;    ///< GRBL's field: remaining length once the block executes
    double acceleration = 0.0;   ///< mm/s² along the path, limited per axis
    double nominal_speed = 0.0;  ///< mm/s
    double min_speed = 0.0;      ///< mm/s: the stepper never runs the block slower (its step-rate floor)
    double entry_speed_sqr = 0.0;
    double max_entry_speed_sqr = 0.0;
    double max_junction_speed_sqr = 0.0;
    bool rapid = false;
    std::uint64_t line = 0;      ///< input line that produced the block
};

class GrblPlanner {
public:
    static constexpr std::size_t kCapacity = 15;  ///< BLOCK_BUFFER_SIZE 16, one slot kept free

    [[nodiscard]] std::size_t size() const { return blocks_.size(); }
    [[nodiscard]] bool empty() const { return blocks_.empty(); }
    [[nodiscard]] bool full() const { return blocks_.size() >= kCapacity; }

    /// plan_buffer_line: `feed` in mm/s (ignored for rapids). Returns false for a block with no
    /// steps (GRBL drops it). `tail_speed_sqr`/`tail_remaining` describe the executing block.
    bool buffer_line(const Axes& target, double feed, bool rapid, const PlannerLimits& limits, std::uint64_t line,
                     bool tail_executing, double tail_speed_sqr, double tail_remaining);

    [[nodiscard]] PlannerBlock& tail() { return blocks_.front(); }
    [[nodiscard]] const PlannerBlock& tail() const { return blocks_.front(); }
    /// Entry speed² of the block after the tail (the tail's exit), 0 when there is none.
    [[nodiscard]] double tail_exit_speed_sqr() const { return blocks_.size() > 1 ? blocks_[1].entry_speed_sqr : 0.0; }
    void discard_tail();

    /// plan_cycle_reinitialize after a feed hold: the tail restarts from rest (speed² given) and
    /// the whole buffer is re-planned.
    void reinitialize(double tail_speed_sqr, double tail_remaining);

    /// plan_reset + plan_sync_position.
    void reset(const Axes& machine_position, const Axes& steps_per_mm);
    void sync_position(const Axes& machine_position, const Axes& steps_per_mm);

    [[nodiscard]] const std::deque<PlannerBlock>& blocks() const { return blocks_; }

private:
    void recalculate(bool tail_executing, double tail_speed_sqr, double tail_remaining);

    std::deque<PlannerBlock> blocks_;
    std::size_t planned_ = 0;  ///< index of GRBL's block_buffer_planned relative to the tail
    std::array<std::int64_t, 3> position_steps_{};
    Axes previous_unit_{};
    double previous_nominal_speed_ = 0.0;
};

/// Moves the machine along the planner's blocks in continuous virtual time.
class GrblExecutor {
public:
    struct StepResult {
        double elapsed = 0.0;       ///< time consumed (≤ dt)
        bool block_done = false;    ///< the tail block finished and was discarded
        bool stopped = false;       ///< a feed hold reached zero speed
    };

    /// Advances by at most `dt`, stopping early at the end of a block or when a hold completes.
    StepResult step(GrblPlanner& planner, double dt);

    void start_hold() { holding_ = true; }
    void end_hold() { holding_ = false; }
    [[nodiscard]] bool holding() const { return holding_; }
    /// The planned speed (what GRBL's planner and its FS: report use).
    [[nodiscard]] double speed() const { return v_; }
    /// The speed the steps come at: the planned one, or the step-rate floor where that is faster.
    [[nodiscard]] double executed_speed() const { return std::max(v_, floor_); }
    [[nodiscard]] double distance_in_block() const { return s_; }
    [[nodiscard]] double remaining(const GrblPlanner& planner) const;
    [[nodiscard]] Axes position(const GrblPlanner& planner) const;
    [[nodiscard]] const Axes& resting_position() const { return rest_; }
    /// Stop dead (soft reset) at the current position.
    void abort(const GrblPlanner& planner);
    void set_position(const Axes& p) {
        rest_ = p;
        s_ = 0.0;
        v_ = 0.0;
        floor_ = 0.0;
    }

private:
    double s_ = 0.0;
    double v_ = 0.0;
    double floor_ = 0.0;  ///< the floor the current phase runs at (0: above it)
    bool holding_ = false;
    Axes rest_{};  ///< position when no block executes
};

}  // namespace ductus::sim
