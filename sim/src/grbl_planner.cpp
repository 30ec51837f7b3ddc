#include "ductus/sim/grbl_planner.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace ductus::sim {
namespace {

constexpr double kSomeLargeValue = 1.0e38;
constexpr double kMinimumFeedRate = 1.0 / 60.0;  // GRBL's MINIMUM_FEED_RATE: 1 mm/min
constexpr double kMinimumJunctionSpeed = 0.0;

// limit_value_by_axis_maximum: the largest scalar whose projection respects every axis maximum.
double limit_by_axis(const Axes& max_value, const Axes& unit) {
    double limit = kSomeLargeValue;
    for (int i = 0; i < 3; ++i)
        if (unit[i] != 0.0) limit = std::min(limit, std::fabs(max_value[i] / unit[i]));
    return limit;
}

double normalise(Axes& v) {
    const double n = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    if (n > 0.0)
        for (double& c : v) c /= n;
    return n;
}

}  // namespace

PlannerLimits PlannerLimits::from(const GrblSettings& s, double min_step_rate) {
    PlannerLimits l;
    l.min_step_rate = min_step_rate;
    const Axes rate = s.max_rate_mm_min();
    for (int i = 0; i < 3; ++i) l.max_rate[i] = rate[i] / 60.0;
    l.acceleration = s.acceleration_mm_s2();
    l.steps_per_mm = s.steps_per_mm();
    l.junction_deviation = s.junction_deviation();
    return l;
}

bool GrblPlanner::buffer_line(const Axes& target, double feed, bool rapid, const PlannerLimits& limits,
                              std::uint64_t line, bool tail_executing, double tail_speed_sqr, double tail_remaining) {
    PlannerBlock block;
    block.rapid = rapid;
    block.line = line;
    std::array<std::int64_t, 3> target_steps{};
    Axes unit{};
    std::int64_t step_events = 0;
    for (int i = 0; i < 3; ++i) {
        // Beyond ±2^62 steps llround overflows and negating the delta is UB (GRBL's int32 step
        // counters would have wrapped long before): such a target is refused like an empty block.
        if (!(std::abs(target[i] * limits.steps_per_mm[i]) < 4.6e18)) return false;
        target_steps[i] = std::llround(target[i] * limits.steps_per_mm[i]);
        const std::int64_t delta = target_steps[i] - position_steps_[i];
        step_events = std::max(step_events, delta < 0 ? -delta : delta);
        unit[i] = static_cast<double>(delta) / limits.steps_per_mm[i];
        block.start[i] = static_cast<double>(position_steps_[i]) / limits.steps_per_mm[i];
        block.end[i] = static_cast<double>(target_steps[i]) / limits.steps_per_mm[i];
    }
    if (step_events == 0) return false;  // PLAN_EMPTY_BLOCK
    block.length = block.millimeters = normalise(unit);
    block.unit = unit;
    // The stepper times the busiest axis' steps (step_event_count) and cannot space them wider.
    block.min_speed = limits.min_step_rate * block.length / static_cast<double>(step_events);
    block.acceleration = limit_by_axis(limits.acceleration, unit);
    const double rapid_rate = limit_by_axis(limits.max_rate, unit);
    const double programmed = rapid ? rapid_rate : feed;
    double nominal = rapid ? programmed : std::min(programmed, rapid_rate);
    nominal = std::max(nominal, kMinimumFeedRate);
    block.nominal_speed = nominal;

    if (blocks_.empty()) {
        block.entry_speed_sqr = 0.0;
        block.max_junction_speed_sqr = 0.0;  // start from rest
    } else {
        double junction_cos_theta = 0.0;
        Axes junction_unit{};
        for (int i = 0; i < 3; ++i) {
            junction_cos_theta -= previous_unit_[i] * unit[i];
            junction_unit[i] = unit[i] - previous_unit_[i];
        }
        if (junction_cos_theta > 0.999999) {
            block.max_junction_speed_sqr = kMinimumJunctionSpeed * kMinimumJunctionSpeed;  // reversal
        } else if (junction_cos_theta < -0.999999) {
            block.max_junction_speed_sqr = kSomeLargeValue;  // straight on
        } else {
            normalise(junction_unit);
            const double junction_acceleration = limit_by_axis(limits.acceleration, junction_unit);
            const double sin_theta_d2 = std::sqrt(0.5 * (1.0 - junction_cos_theta));
            block.max_junction_speed_sqr =
                std::max(kMinimumJunctionSpeed * kMinimumJunctionSpeed,
                         junction_acceleration * limits.junction_deviation * sin_theta_d2 / (1.0 - sin_theta_d2));
        }
    }
    // plan_compute_profile_parameters
    block.max_entry_speed_sqr = nominal > previous_nominal_speed_ ? previous_nominal_speed_ * previous_nominal_speed_
                                                                   : nominal * nominal;
    block.max_entry_speed_sqr = std::min(block.max_entry_speed_sqr, block.max_junction_speed_sqr);
    previous_nominal_speed_ = nominal;
    previous_unit_ = unit;
    position_steps_ = target_steps;
    blocks_.push_back(block);
    recalculate(tail_executing, tail_speed_sqr, tail_remaining);
    return true;
}

void GrblPlanner::recalculate(bool tail_executing, double tail_speed_sqr, double tail_remaining) {
    if (blocks_.empty()) return;
    if (tail_executing) blocks_.front().millimeters = tail_remaining;
    auto update_tail = [&] {
        if (tail_executing) blocks_.front().entry_speed_sqr = tail_speed_sqr;  // st_update_plan_block_parameters
    };
    std::size_t index = blocks_.size() - 1;
    if (index == planned_) return;  // only one plannable block
    // Reverse pass: the last block ends at rest.
    PlannerBlock* current = &blocks_[index];
    current->entry_speed_sqr = std::min(current->max_entry_speed_sqr, 2.0 * current->acceleration * current->millimeters);
    --index;
    if (index == planned_) {
        if (index == 0) update_tail();
    } else {
        while (index != planned_) {
            PlannerBlock* next = current;
            current = &blocks_[index];
            --index;
            if (index == 0) update_tail();
            if (current->entry_speed_sqr != current->max_entry_speed_sqr) {
                const double entry = next->entry_speed_sqr + 2.0 * current->acceleration * current->millimeters;
                current->entry_speed_sqr = std::min(entry, current->max_entry_speed_sqr);
            }
        }
    }
    // Forward pass from the planned pointer; moves the pointer past blocks that cannot improve.
    PlannerBlock* next = &blocks_[planned_];
    for (std::size_t i = planned_ + 1; i < blocks_.size(); ++i) {
        current = next;
        next = &blocks_[i];
        if (current->entry_speed_sqr < next->entry_speed_sqr) {
            const double entry = current->entry_speed_sqr + 2.0 * current->acceleration * current->millimeters;
            if (entry < next->entry_speed_sqr) {
                next->entry_speed_sqr = entry;
                planned_ = i;
            }
        }
        if (next->entry_speed_sqr == next->max_entry_speed_sqr) planned_ = i;
    }
}

void GrblPlanner::discard_tail() {
    if (blocks_.empty()) return;
    blocks_.pop_front();
    if (planned_ > 0) --planned_;
}

void GrblPlanner::reinitialize(double tail_speed_sqr, double tail_remaining) {
    if (blocks_.empty()) return;
    blocks_.front().entry_speed_sqr = tail_speed_sqr;
    planned_ = 0;
    recalculate(true, tail_speed_sqr, tail_remaining);
}

void GrblPlanner::reset(const Axes& machine_position, const Axes& steps_per_mm) {
    blocks_.clear();
    planned_ = 0;
    previous_unit_ = {};
    previous_nominal_speed_ = 0.0;
    sync_position(machine_position, steps_per_mm);
}

void GrblPlanner::sync_position(const Axes& machine_position, const Axes& steps_per_mm) {
    for (int i = 0; i < 3; ++i) position_steps_[i] = std::llround(machine_position[i] * steps_per_mm[i]);
}

// ---------------------------------------------------------------------------------------------
// Executor

double GrblExecutor::remaining(const GrblPlanner& planner) const {
    return planner.empty() ? 0.0 : std::max(0.0, planner.tail().length - s_);
}

Axes GrblExecutor::position(const GrblPlanner& planner) const {
    if (planner.empty()) return rest_;
    const PlannerBlock& b = planner.tail();
    const double s = std::min(s_, b.length);
    return {b.start[0] + b.unit[0] * s, b.start[1] + b.unit[1] * s, b.start[2] + b.unit[2] * s};
}

void GrblExecutor::abort(const GrblPlanner& planner) {
    rest_ = position(planner);
    s_ = 0.0;
    v_ = 0.0;
    floor_ = 0.0;
    holding_ = false;
}

GrblExecutor::StepResult GrblExecutor::step(GrblPlanner& planner, double dt) {
    StepResult r;
    constexpr double kTol = 1e-9;  // mm, mm/s
    int guard = 0;
    while (r.elapsed < dt && !planner.empty()) {
        PlannerBlock& b = planner.tail();
        const double a = b.acceleration;
        const double d = b.length - s_;
        if (d <= kTol) {
            rest_ = b.end;
            s_ = 0.0;
            floor_ = 0.0;
            planner.discard_tail();
            r.block_done = true;
            return r;
        }
        double acc = 0.0;
        double dist = d;
        if (holding_) {
            if (v_ <= kTol) {
                v_ = 0.0;
                floor_ = 0.0;
                r.stopped = true;
                return r;
            }
            acc = -a;
            dist = std::min(d, v_ * v_ / (2.0 * a));
        } else {
            const double ve2 = planner.tail_exit_speed_sqr();
            const double vn = b.nominal_speed;
            const double vmax2 = ve2 + 2.0 * a * d;  // fastest speed² from which ve is still reachable
            if (v_ * v_ > vmax2 * (1.0 + 1e-12) + kTol) {
                acc = -a;  // over the decel curve (after a replan or rounding): brake
            } else if (v_ < vn - kTol) {
                const double x_int = (ve2 - v_ * v_ + 2.0 * a * d) / (4.0 * a);
                const double x_vn = (vn * vn - v_ * v_) / (2.0 * a);
                acc = a;
                dist = std::clamp(std::min(x_int, x_vn), 0.0, d);
                if (dist <= kTol) {
                    if (v_ <= kTol) {
                        // At rest a hair (≤ 2 nm) short of the block's end, too little to accelerate
                        // into: the block is done. (Braking from 0 made no progress, and the guard's
                        // nudge below was smaller than one ulp of s_ far along a long block, so the
                        // loop never ended: found by the fault soak, a resume after a hold.)
                        rest_ = b.end;
                        s_ = 0.0;
                        v_ = 0.0;
                        floor_ = 0.0;
                        planner.discard_tail();
                        r.block_done = true;
                        return r;
                    }
                    acc = -a;
                    dist = d;
                }
            } else {
                const double cruise = d - (vn * vn - ve2) / (2.0 * a);
                if (cruise > kTol) {
                    v_ = std::min(v_, vn);
                    dist = cruise;
                } else {
                    acc = -a;
                }
            }
        }
        // Duration of this phase.
        double v_end = v_;
        double tau = 0.0;
        if (acc == 0.0) {
            tau = v_ > 0.0 ? dist / v_ : std::numeric_limits<double>::infinity();
        } else {
            v_end = std::sqrt(std::max(0.0, v_ * v_ + 2.0 * acc * dist));
            tau = (v_end - v_) / acc;
            if (acc < 0.0 && v_ * v_ + 2.0 * acc * dist < 0.0) {
                // Would stop before the end of the phase (only when braking hard from overspeed).
                dist = v_ * v_ / (2.0 * a);
                v_end = 0.0;
                tau = v_ / a;
            }
        }
        // Below the step-rate floor the planned speed still evolves with the distance, but the
        // steps come at the floor: split the phase where it crosses the floor, run the part
        // below at the floor.
        const double vf = b.min_speed;
        bool at_floor = false;
        if (vf > 0.0 && std::min(v_, v_end) < vf) {
            if (std::max(v_, v_end) <= vf) {
                at_floor = true;
            } else if (v_ < vf) {  // accelerating through the floor
                dist = (vf * vf - v_ * v_) / (2.0 * acc);
                v_end = vf;
                at_floor = true;
            } else {  // braking through the floor: the part above it first
                dist = (v_ * v_ - vf * vf) / (2.0 * a);
                v_end = vf;
                tau = (v_ - vf) / a;
            }
            if (at_floor) tau = dist / vf;
        }
        floor_ = at_floor ? vf : 0.0;
        const double left = dt - r.elapsed;
        if (tau <= left) {
            s_ += dist;
            v_ = v_end;
            r.elapsed += tau;
            if (b.length - s_ <= kTol) {
                rest_ = b.end;
                s_ = 0.0;
                floor_ = 0.0;
                planner.discard_tail();
                r.block_done = true;
                return r;
            }
            if (v_ <= kTol && acc < 0.0 && holding_) {
                v_ = 0.0;
                floor_ = 0.0;
                r.stopped = true;
                return r;
            }
            if (++guard > 64) {
                // Degenerate phases (rounding): nudge forward so time always advances.
                s_ = std::min(b.length, std::max(s_ + std::max(v_, 1e-6) * 1e-9, std::nextafter(s_, b.length)));
                r.elapsed += 1e-9;
                guard = 0;
            }
        } else if (at_floor) {
            const double moved = vf * left;
            s_ += moved;
            v_ = std::sqrt(std::max(0.0, v_ * v_ + 2.0 * acc * moved));
            r.elapsed = dt;
        } else {
            s_ += v_ * left + 0.5 * acc * left * left;
            v_ = std::max(0.0, v_ + acc * left);
            r.elapsed = dt;
        }
    }
    if (planner.empty()) r.elapsed = dt;  // idle: time just passes
    return r;
}

}  // namespace ductus::sim
