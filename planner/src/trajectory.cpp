#include "ductus/planner/trajectory.hpp"

#include <algorithm>
#include <cmath>

#include "ductus/planner/errors.hpp"
#include "ductus/planner/sigma_lognormal.hpp"

namespace ductus {

std::vector<double> time_grid(double first, double last, double rate_hz) {
    if (!(rate_hz > 0.0) || !std::isfinite(rate_hz)) throw InputError("time grid: the rate must be positive and finite");
    std::vector<double> times;
    if (!(last >= first)) return times;
    const double steps = std::floor((last - first) * rate_hz + 1e-9 * rate_hz);
    if (!(steps < 5e8)) throw InputError("time grid: more than 5e8 times; lower the rate");
    const auto n = static_cast<std::size_t>(steps) + 1;
    times.reserve(n);
    for (std::size_t k = 0; k < n; ++k) times.push_back(first + static_cast<double>(k) / rate_hz);
    return times;
}

Trajectory sample_plan(const Plan& plan, double rate_hz) {
    if (!std::isfinite(rate_hz) || rate_hz <= 0.0)
        throw InputError("sample rate must be a positive number of Hz, got " + std::to_string(rate_hz));
    const PlanMotion motion(plan);
    Trajectory out;
    std::size_t total = 0;
    for (std::size_t g = 0; g < motion.gesture_count(); ++g)
        total += static_cast<std::size_t>(std::max(0.0, (motion.gesture_end(g) - motion.gesture_start(g)) * rate_hz + 2.0));
    if (total > 500'000'000) throw InputError("sampling would produce more than 5e8 samples; lower the rate");
    out.samples.reserve(total);
    std::vector<double> times;
    std::vector<Vec2> pos;
    std::vector<Vec2> vel;
    for (std::size_t g = 0; g < motion.gesture_count(); ++g) {
        const double begin = motion.gesture_start(g);
        const double end = motion.gesture_end(g);
        // Multiples of 1/rate on the plan clock; computed from the index so no error accumulates.
        const auto first = static_cast<long long>(std::ceil(begin * rate_hz - 1e-9));
        const auto last = static_cast<long long>(std::floor(end * rate_hz + 1e-9));
        times.clear();
        for (long long k = first; k <= last; ++k) times.push_back(static_cast<double>(k) / rate_hz - motion.offset(g));
        pos.resize(times.size());
        vel.resize(times.size());
        motion.gesture(g).evaluate(times, pos, vel);
        for (std::size_t j = 0; j < times.size(); ++j)
            out.samples.push_back({times[j] + motion.offset(g), pos[j], true, vel[j], static_cast<std::uint32_t>(g)});
    }
    return out;
}

Trajectory sample_plan_at(const Plan& plan, std::span<const double> times) {
    if (!std::is_sorted(times.begin(), times.end())) throw InputError("sample times must be in ascending order");
    const PlanMotion motion(plan);
    Trajectory out;
    out.samples.reserve(times.size());
    const std::size_t count = motion.gesture_count();
    std::size_t g = 0;
    for (const double t : times) {
        while (g + 1 < count && t > motion.gesture_end(g) && t >= motion.gesture_start(g + 1)) ++g;
        Sample s;
        s.t = t;
        s.segment = static_cast<std::uint32_t>(g);
        if (count == 0) {
            s.pen_down = false;
        } else if (t >= motion.gesture_start(g) && t <= motion.gesture_end(g)) {
            const MotionState state = motion.gesture(g).evaluate(t - motion.offset(g));
            s.position = state.position;
            s.velocity = state.velocity;
        } else {
            // Pen-up: before the plan, after it, or in the gap after gesture g.
            s.pen_down = false;
            const Vec2 from = motion.gesture(g).position(motion.gesture_end(g) - motion.offset(g));
            if (t < motion.gesture_start(g)) {
                s.position = motion.gesture(g).position(motion.gesture_start(g) - motion.offset(g));
            } else if (g + 1 < count) {
                const double t_next = motion.gesture_start(g + 1);
                const Vec2 to = motion.gesture(g + 1).position(t_next - motion.offset(g + 1));
                const double span = t_next - motion.gesture_end(g);
                const double f = span > 0.0 ? (t - motion.gesture_end(g)) / span : 1.0;
                s.position = from + f * (to - from);
                s.velocity = span > 0.0 ? (to - from) / span : Vec2{};
            } else {
                s.position = from;
            }
        }
        out.samples.push_back(s);
    }
    return out;
}

}  // namespace ductus
