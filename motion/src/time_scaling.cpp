#include "ductus/motion/time_scaling.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include "ductus/motion/kinematics.hpp"
#include "ductus/planner/errors.hpp"

namespace ductus::motion {

namespace {

/// Peaks of |v|, |a|, |j| of value_at(i) (a number or a Vec2) by divided differences on the samples'
/// own times: v at interval midpoints, a at interior samples, j between them. Repeated times
/// (dt = 0) carry no information and are skipped.
template <class ValueAt, class Magnitude>
ActuatorDerivativePeaks derivative_peaks(std::span<const Sample> samples, ValueAt value_at, Magnitude magnitude) {
    using Value = decltype(value_at(std::size_t{}));
    ActuatorDerivativePeaks p;
    Value v_prev{}, a_prev{};
    double tm_prev = 0.0, ta_prev = 0.0;
    bool have_v = false, have_a = false;
    for (std::size_t i = 0; i + 1 < samples.size(); ++i) {
        const double dt = samples[i + 1].t - samples[i].t;
        if (!(dt > 0.0)) continue;
        const Value v = (value_at(i + 1) - value_at(i)) / dt;
        const double tm = 0.5 * (samples[i + 1].t + samples[i].t);
        p.velocity = std::max(p.velocity, magnitude(v));
        if (have_v) {
            const Value a = (v - v_prev) / (tm - tm_prev);
            const double ta = 0.5 * (tm + tm_prev);
            p.acceleration = std::max(p.acceleration, magnitude(a));
            if (have_a) p.jerk = std::max(p.jerk, magnitude((a - a_prev) / (ta - ta_prev)));
            a_prev = a;
            ta_prev = ta;
            have_a = true;
        }
        v_prev = v;
        tm_prev = tm;
        have_v = true;
    }
    return p;
}

/// The arc length of a run at each of its samples, measured along the samples themselves.
std::vector<double> arc_lengths(std::span<const Sample> run) {
    std::vector<double> arc(run.size(), 0.0);
    for (std::size_t i = 1; i < run.size(); ++i) arc[i] = arc[i - 1] + distance(run[i - 1].position, run[i].position);
    return arc;
}

}  // namespace

std::array<ActuatorDerivativePeaks, 2> actuator_peaks(const Kinematics& k, std::span<const Sample> samples) {
    std::array<ActuatorDerivativePeaks, 2> peaks{};
    const std::size_t n = samples.size();
    if (n < 2) return peaks;
    std::vector<Joints> q(n);
    for (std::size_t i = 0; i < n; ++i)
        if (!try_inverse(k, samples[i].position, q[i])) throw InputError(unreachable_reason(k, samples[i].position));
    for (std::size_t axis = 0; axis < 2; ++axis)
        peaks[axis] = derivative_peaks(samples, [&](std::size_t i) { return q[i][axis]; }, [](double x) { return std::abs(x); });
    return peaks;
}

ActuatorDerivativePeaks pen_path_peaks(std::span<const Sample> samples) {
    return derivative_peaks(samples, [&](std::size_t i) { return samples[i].position; }, [](Vec2 v) { return norm(v); });
}

ActuatorDerivativePeaks pen_path_peaks_along(std::span<const Sample> samples) {
    const std::vector<double> arc = arc_lengths(samples);
    return derivative_peaks(samples, [&](std::size_t i) { return arc[i]; }, [](double x) { return std::abs(x); });
}

namespace {

/// The run at every multiple of h from its start (and its end), positions interpolated linearly;
/// with `along` the positions are (arc length so far, 0), the arc measured on the run itself.
std::vector<Sample> resample_every(std::span<const Sample> run, double h, bool along = false) {
    std::vector<Sample> out;
    const std::vector<double> arc = along ? arc_lengths(run) : std::vector<double>{};
    if (run.empty()) return out;
    const double t0 = run.front().t, t1 = run.back().t;
    std::size_t i = 0;
    for (std::size_t k = 0;; ++k) {
        double t = t0 + static_cast<double>(k) * h;
        const bool last = t >= t1;
        if (last) t = t1;
        while (i + 1 < run.size() && run[i + 1].t <= t) ++i;
        Sample s = run[i];
        if (along) s.position = {arc[i], 0.0};
        if (i + 1 < run.size() && run[i + 1].t > run[i].t) {
            const double f = (t - run[i].t) / (run[i + 1].t - run[i].t);
            s.position = along ? Vec2{arc[i] + f * (arc[i + 1] - arc[i]), 0.0}
                               : run[i].position + f * (run[i + 1].position - run[i].position);
        }
        s.t = t;
        out.push_back(s);
        if (last) break;
    }
    return out;
}

}  // namespace

TimeScaling compute_time_scaling(const MachineProfile& m, std::span<const std::span<const Sample>> runs, double window_s,
                                 PenPathMeasure pen_measure) {
    TimeScaling s;
    std::vector<Sample> coarse, coarse_arc;
    for (const auto& run : runs) {
        std::span<const Sample> use = run;
        if (window_s > 0.0) {
            coarse = resample_every(run, window_s);
            use = coarse;
        }
        const auto p = actuator_peaks(m.kinematics, use);
        for (std::size_t a = 0; a < 2; ++a) {
            s.raw[a].velocity = std::max(s.raw[a].velocity, p[a].velocity);
            s.raw[a].acceleration = std::max(s.raw[a].acceleration, p[a].acceleration);
            s.raw[a].jerk = std::max(s.raw[a].jerk, p[a].jerk);
        }
        if (m.pen_path.any()) {
            ActuatorDerivativePeaks pen;
            if (pen_measure == PenPathMeasure::vector) {
                pen = pen_path_peaks(use);
            } else if (window_s > 0.0) {
                coarse_arc = resample_every(run, window_s, true);
                pen = pen_path_peaks(coarse_arc);  // on (arc, 0): the arc's derivatives
            } else {
                pen = pen_path_peaks_along(run);
            }
            s.pen_raw.velocity = std::max(s.pen_raw.velocity, pen.velocity);
            s.pen_raw.acceleration = std::max(s.pen_raw.acceleration, pen.acceleration);
            s.pen_raw.jerk = std::max(s.pen_raw.jerk, pen.jerk);
        }
    }
    for (std::size_t a = 0; a < 2; ++a) {
        const ActuatorLimits& l = m.actuators[a];
        const double kv = s.raw[a].velocity / l.velocity;
        const double ka = std::sqrt(s.raw[a].acceleration / l.acceleration);
        const double kj = std::cbrt(s.raw[a].jerk / l.jerk);
        if (kv > s.k) { s.k = kv; s.binding_limit = "velocity of " + l.name; }
        if (ka > s.k) { s.k = ka; s.binding_limit = "acceleration of " + l.name; }
        if (kj > s.k) { s.k = kj; s.binding_limit = "jerk of " + l.name; }
    }
    if (m.pen_path.velocity > 0.0)
        if (const double kv = s.pen_raw.velocity / m.pen_path.velocity; kv > s.k) {
            s.k = kv;
            s.binding_limit = "pen speed along the path";
        }
    if (m.pen_path.acceleration > 0.0)
        if (const double ka = std::sqrt(s.pen_raw.acceleration / m.pen_path.acceleration); ka > s.k) {
            s.k = ka;
            s.binding_limit = pen_measure == PenPathMeasure::along_path ? "pen acceleration along the path" : "pen acceleration";
        }
    const double k = s.k;
    s.pen_scaled = {s.pen_raw.velocity / k, s.pen_raw.acceleration / (k * k), s.pen_raw.jerk / (k * k * k)};
    for (std::size_t a = 0; a < 2; ++a)
        s.scaled[a] = {s.raw[a].velocity / k, s.raw[a].acceleration / (k * k), s.raw[a].jerk / (k * k * k)};
    return s;
}

void apply_time_scale(std::span<Sample> samples, double k) {
    if (samples.empty()) return;
    const double t0 = samples.front().t;
    for (Sample& s : samples) {
        s.t = t0 + (s.t - t0) * k;
        s.velocity = s.velocity / k;
    }
}

}  // namespace ductus::motion
