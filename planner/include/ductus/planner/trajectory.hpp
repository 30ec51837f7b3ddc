#pragma once
// Dense timed samples: the hand-off from the planner to motion. Anything timed can become one.
#include <cstdint>
#include <span>
#include <vector>

#include "ductus/planner/plan.hpp"
#include "ductus/planner/vec2.hpp"

namespace ductus {

struct Sample {
    double t = 0.0;           ///< seconds
    Vec2 position;            ///< mm (or the plan's units)
    bool pen_down = true;
    Vec2 velocity;            ///< units per second
    std::uint32_t segment = 0;  ///< index of the pen-down run (gesture) this sample belongs to
    friend bool operator==(const Sample&, const Sample&) = default;
};

/// Samples in time order. Consecutive samples with the same `segment` and pen down form one drawn
/// stroke; the machine lifts the pen between segments.
struct Trajectory {
    std::vector<Sample> samples;
    [[nodiscard]] bool empty() const { return samples.empty(); }
    [[nodiscard]] double start_time() const { return samples.empty() ? 0.0 : samples.front().t; }
    [[nodiscard]] double end_time() const { return samples.empty() ? 0.0 : samples.back().t; }
};

/// first, first + 1/rate, first + 2/rate, … up to last (within 1e-9 s), each computed from its
/// index so no rounding error accumulates. Empty when last < first. Throws InputError for a rate
/// that is not positive and finite, or a grid of more than 5e8 times.
std::vector<double> time_grid(double first, double last, double rate_hz);

/// Samples at every multiple of 1/rate inside [start, end] of each gesture, on the plan clock,
/// pen down, `segment` = gesture index. Throws InputError for a rate ≤ 0 or an invalid plan.
Trajectory sample_plan(const Plan& plan, double rate_hz);

/// Samples at the given ascending plan times. Inside a gesture the pen is down; in the pen-up gaps
/// (and before or after the plan) the pen is up and the position moves linearly between gestures.
Trajectory sample_plan_at(const Plan& plan, std::span<const double> times);

}  // namespace ductus
