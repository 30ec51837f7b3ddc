#include "ductus/motion/firmware_model.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include "ductus/motion/machine.hpp"

namespace ductus::motion {
namespace {

using Axes = std::array<double, 3>;

/// GRBL's limit_value_by_axis_maximum: the largest value along `u` that keeps every axis within its limit.
double limit_along(const Axes& per_axis, const Axes& u) {
    double v = 1e300;
    for (std::size_t i = 0; i < 3; ++i)
        if (std::abs(u[i]) > 1e-12) v = std::min(v, per_axis[i] / std::abs(u[i]));
    return v;
}

double junction_speed_sqr(const Axes& u_prev, const Axes& u, const FirmwareLimits& lim) {
    double cos_theta = 0.0;
    Axes j{};
    for (std::size_t i = 0; i < 3; ++i) {
        cos_theta -= u_prev[i] * u[i];
        j[i] = u[i] - u_prev[i];
    }
    if (cos_theta > 0.999999) return 0.0;     // reversal: GRBL's MINIMUM_JUNCTION_SPEED
    if (cos_theta < -0.999999) return 1e300;  // straight on
    const double norm = std::sqrt(j[0] * j[0] + j[1] * j[1] + j[2] * j[2]);
    for (double& c : j) c /= norm;
    const double sin_half = std::sqrt(0.5 * (1.0 - cos_theta));
    return std::max(0.0, limit_along(lim.acceleration, j) * lim.junction_deviation * sin_half / (1.0 - sin_half));
}

/// Peak speed of a block: the nominal speed, or less when it cannot get there and back in time.
double peak_speed(const FirmwareBlock& b) {
    const double v0 = b.entry_speed, v1 = b.exit_speed, a = b.acceleration, f = b.nominal_speed;
    const double up = (f * f - v0 * v0) / (2.0 * a), down = (f * f - v1 * v1) / (2.0 * a);
    if (up + down <= b.length) return f;
    return std::sqrt(std::max({0.5 * (2.0 * a * b.length + v0 * v0 + v1 * v1), v0 * v0, v1 * v1}));
}

/// The whole block below the step-rate floor: the firmware runs it at the floor.
bool floored(const FirmwareBlock& b, double peak) { return b.min_speed > 0.0 && peak <= b.min_speed; }

double block_duration(const FirmwareBlock& b) {
    const double v0 = b.entry_speed, v1 = b.exit_speed, a = b.acceleration;
    const double peak = peak_speed(b);
    if (floored(b, peak)) return b.length / b.min_speed;
    const double up = (peak * peak - v0 * v0) / (2.0 * a), down = (peak * peak - v1 * v1) / (2.0 * a);
    const double cruise = std::max(0.0, b.length - up - down);
    return (peak - v0) / a + (peak - v1) / a + (peak > 0.0 ? cruise / peak : 0.0);
}

}  // namespace

double firmware_dwell_s(const GcodeSettings& g, double seconds, bool first_since_motion) {
    seconds = std::max(0.0, seconds);
    const double fixed = g.dwell_overhead_s + (first_since_motion ? g.start_latency_s : 0.0);
    if (!(g.dwell_step_s > 0.0)) return seconds + fixed;
    return std::ceil(seconds / g.dwell_step_s - 1e-9) * g.dwell_step_s + fixed;
}

double firmware_floor_speed(const FirmwareLimits& lim, const Axes& unit) {
    if (!(lim.min_step_rate > 0.0)) return 0.0;
    double busiest = 0.0;  // steps per mm along the path on the busiest axis
    for (std::size_t i = 0; i < 3; ++i) {
        if (std::abs(unit[i]) > 1e-12 && !(lim.steps_per_mm[i] > 0.0)) return 0.0;
        busiest = std::max(busiest, std::abs(unit[i]) * lim.steps_per_mm[i]);
    }
    return busiest > 0.0 ? lim.min_step_rate / busiest : 0.0;
}

FirmwareLimits firmware_limits(const MachineProfile& m) {
    FirmwareLimits f;
    const double accel = m.firmware_acceleration();
    f.acceleration = {accel, accel, m.pen.z_acceleration};
    f.max_rate = {m.actuators[0].velocity, m.actuators[1].velocity, m.pen.z_feed / 60.0};
    f.junction_deviation = m.gcode.junction_deviation;
    f.lookahead_blocks = static_cast<std::size_t>(std::max(1, m.gcode.planner_blocks));
    if (m.kinematics.kind == KinematicsKind::cartesian)
        f.steps_per_mm = {m.actuators[0].steps_per_unit, m.actuators[1].steps_per_unit,
                          m.pen.kind == PenKind::z_axis ? m.pen.z_steps_per_mm : 0.0};
    f.min_step_rate = m.gcode.min_step_rate;
    return f;
}

FirmwareBlock firmware_block(const Axes& from, const Axes& to, const FirmwareLimits& lim) {
    FirmwareBlock b;
    Axes d{};
    double length2 = 0.0;
    for (std::size_t i = 0; i < 3; ++i) {
        const double spm = lim.steps_per_mm[i];
        d[i] = spm > 0.0 ? (std::round(to[i] * spm) - std::round(from[i] * spm)) / spm : to[i] - from[i];
        length2 += d[i] * d[i];
    }
    b.length = std::sqrt(length2);
    if (b.length > 0.0) {
        for (std::size_t i = 0; i < 3; ++i) b.unit[i] = d[i] / b.length;
        b.min_speed = firmware_floor_speed(lim, b.unit);
    }
    return b;
}

double FirmwareBlock::distance_at(double t, double* speed) const {
    const double a = acceleration, v0 = entry_speed, v1 = exit_speed;
    const double peak = peak_speed(*this);
    if (floored(*this, peak)) {
        if (speed) *speed = min_speed;
        return std::clamp(min_speed * t, 0.0, length);
    }
    const double t_up = (peak - v0) / a, t_down = (peak - v1) / a;
    const double up = (peak * peak - v0 * v0) / (2.0 * a);
    const double cruise_s = std::max(0.0, duration - t_up - t_down);
    t = std::clamp(t, 0.0, duration);
    double v = 0.0, s = 0.0;
    if (t < t_up) {
        v = v0 + a * t;
        s = (v0 + v) * 0.5 * t;
    } else if (t < t_up + cruise_s) {
        v = peak;
        s = up + peak * (t - t_up);
    } else {
        const double r = std::max(0.0, duration - t);  // time left
        v = v1 + a * r;
        s = length - (v1 + v) * 0.5 * r;
    }
    if (speed) *speed = v;
    return std::clamp(s, 0.0, length);
}

void plan_firmware_run(std::span<FirmwareBlock> run, const FirmwareLimits& lim) {
    const std::size_t n = run.size();
    if (n == 0) return;
    thread_local std::vector<double> entry2;  // reused: the emitter plans thousands of runs
    entry2.assign(n + 1, 0.0);
    // What depends on the directions only is computed once per run (the feed matching re-plans it).
    if (run.front().max_rate <= 0.0)
        for (std::size_t k = 0; k < n; ++k) {
            FirmwareBlock& b = run[k];
            b.acceleration = limit_along(lim.acceleration, b.unit);
            b.max_rate = limit_along(lim.max_rate, b.unit);
            b.junction_speed_sqr = k > 0 ? junction_speed_sqr(run[k - 1].unit, b.unit, lim) : 0.0;
        }
    for (FirmwareBlock& b : run) b.nominal_speed = std::min(b.feed, b.max_rate);
    // Largest entry speed² allowed by the junction, both nominal speeds and the look-ahead (the
    // planner must be able to stop within the blocks it holds).
    const std::size_t blocks = std::max<std::size_t>(1, lim.lookahead_blocks);
    double window = 0.0;  // Σ 2·a·L over blocks k … k+B−1
    for (std::size_t j = 0; j < std::min(n, blocks); ++j) window += 2.0 * run[j].acceleration * run[j].length;
    for (std::size_t k = 0; k < n; ++k) {
        if (k > 0) {
            const double vj2 = run[k].junction_speed_sqr;
            const double v_prev = run[k - 1].nominal_speed, v = run[k].nominal_speed;
            entry2[k] = std::min({vj2, v_prev * v_prev, v * v, window});
        }
        window -= 2.0 * run[k].acceleration * run[k].length;
        if (k + blocks < n) window += 2.0 * run[k + blocks].acceleration * run[k + blocks].length;
    }
    // Reverse pass from rest at the end, forward pass from rest at the start.
    for (std::size_t k = n; k-- > 0;) entry2[k] = std::min(entry2[k], entry2[k + 1] + 2.0 * run[k].acceleration * run[k].length);
    entry2[0] = 0.0;
    for (std::size_t k = 0; k < n; ++k)
        entry2[k + 1] = std::min(entry2[k + 1], entry2[k] + 2.0 * run[k].acceleration * run[k].length);
    for (std::size_t k = 0; k < n; ++k) {
        FirmwareBlock& b = run[k];
        b.entry_speed = std::sqrt(entry2[k]);
        b.exit_speed = std::sqrt(entry2[k + 1]);
        b.duration = block_duration(b);
    }
}

double match_firmware_feeds(std::span<FirmwareBlock> run, const FirmwareLimits& lim, double min_feed, double max_boost) {
    for (FirmwareBlock& b : run)
        b.feed = std::max({min_feed, b.min_speed, std::min(b.length / b.target_s, limit_along(lim.max_rate, b.unit))});
    // D = L/F + (time lost below F): each round solves for F with the loss of the last one. A
    // few rounds get the feeds within a fraction of a percent; more do not improve the executed
    // profile measurably (bench sim) but cost emitter speed.
    auto converge = [&](std::span<const double> aim, int rounds) {
        for (int round = 0; round < rounds; ++round) {
            plan_firmware_run(run, lim);
            double worst = 0.0;
            for (std::size_t k = 0; k < run.size(); ++k) {
                FirmwareBlock& b = run[k];
                const double cap = std::min(max_boost * b.length / aim[k], b.max_rate);
                // D = L/F + lost, with `lost` (time spent below F) taken as fixed: F = L/(T − lost).
                const double lost = b.duration - b.length / b.nominal_speed;
                const double room = aim[k] - lost;
                const double wanted = room > 0.1 * aim[k] ? b.length / room : b.feed * b.duration / aim[k];
                const double lowest = std::max(min_feed, b.min_speed);
                const double feed = std::clamp(wanted, lowest, std::max(lowest, cap));
                worst = std::max(worst, std::abs(feed - b.feed) / b.feed);
                b.feed = feed;
            }
            if (worst < 1e-6) break;
        }
        plan_firmware_run(run, lim);
    };
    std::vector<double> aim(run.size());
    for (std::size_t k = 0; k < run.size(); ++k) aim[k] = run[k].target_s;
    converge(aim, 5);
    // Where the firmware cannot follow (a planned change of speed beyond its acceleration), the
    // blocks after it aim a share of the time behind earlier, so the error decays instead of
    // accumulating along the run. Blocks that were late stay as late.
    constexpr double kRecovery = 0.2;
    double behind = 0.0;
    bool any_late = false;
    for (std::size_t k = 0; k < run.size(); ++k) {
        const double late = run[k].duration - run[k].target_s;
        if (late > 1e-6 * run[k].target_s) {
            any_late = true;
            behind += late;
        } else {
            const double catch_up = std::min(kRecovery * behind, 0.3 * run[k].target_s);
            aim[k] = run[k].target_s - catch_up;
            behind -= catch_up;
        }
    }
    if (any_late) converge(aim, 3);
    double late = 0.0;
    for (const FirmwareBlock& b : run) late += b.duration - b.target_s;
    return late;
}

}  // namespace ductus::motion
