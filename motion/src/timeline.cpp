#include "timeline.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <functional>
#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include "ductus/motion/firmware_model.hpp"
#include "ductus/motion/kinematics.hpp"
#include "ductus/planner/errors.hpp"

namespace ductus::motion::detail {
namespace {

double quantise(double t, double quantum) {
    if (!(quantum > 0.0)) return t;
    return std::ceil(t / quantum - 1e-9) * quantum;
}

double polyline_length(const std::vector<Sample>& s) {
    double len = 0.0;
    for (std::size_t i = 1; i < s.size(); ++i) len += distance(s[i - 1].position, s[i].position);
    return len;
}

/// Pen-up travel is a straight line with a trapezoidal speed profile in x, y. For non-linear
/// kinematics the actuators' velocity and acceleration along it are checked and the profile is
/// slowed uniformly until they fit (jerk is not limited on travel: the pen is up).
Trapezoid plan_travel(const MachineProfile& m, Vec2 from, Vec2 to, Timing timing, std::uint32_t next_gesture) {
    const double length = distance(from, to);
    Trapezoid tr = make_trapezoid(length, m.travel.velocity, m.travel.acceleration, 0.0);
    if (length <= 0.0) return tr;
    if (m.dialect == Dialect::grbl && m.kinematics.kind == KinematicsKind::cartesian) {
        // The emitter writes travel as G1 at the travel feed; GRBL runs a block at
        // min(F, $11x/|u_i|) with acceleration min($12x/|u_i|) and stops around it (the pen
        // commands and dwells sync the planner). Plan exactly that so both timelines agree.
        double v = m.travel.velocity, a = 1e300;
        for (std::size_t i = 0; i < 2; ++i) {
            const double u = std::abs((i == 0 ? to.x - from.x : to.y - from.y) / length);
            if (u <= 1e-12) continue;
            const double ai = m.gcode.acceleration > 0.0 ? m.gcode.acceleration : m.actuators[i].acceleration;
            v = std::min(v, m.actuators[i].velocity / u);
            a = std::min(a, ai / u);
        }
        tr = make_trapezoid(length, v, a, 0.0);
        if (timing.quantum > 0.0 || timing.min_motion > 0.0)
            tr = make_trapezoid(length, tr.v_peak, tr.accel, timing.quantum, timing.min_motion);
        return tr;
    }
    constexpr int kChecks = 64;
    std::vector<Sample> probe(kChecks + 1);
    Joints q{};
    for (int i = 0; i <= kChecks; ++i) {
        const double t = tr.duration * i / kChecks;
        const double d = tr.distance_at(t);
        probe[i].t = t;
        probe[i].position = from + (d / length) * (to - from);
        if (!try_inverse(m.kinematics, probe[i].position, q))
            throw InputError("pen-up travel to gesture " + std::to_string(next_gesture) + " passes through an unreachable point: " +
                             unreachable_reason(m.kinematics, probe[i].position) + "; use --clip or another layout");
    }
    if (m.kinematics.kind != KinematicsKind::cartesian && m.kinematics.kind != KinematicsKind::corexy) {
        const auto peaks = actuator_peaks(m.kinematics, probe);
        double k = 1.0;
        for (std::size_t a = 0; a < 2; ++a) {
            k = std::max(k, peaks[a].velocity / m.actuators[a].velocity);
            k = std::max(k, std::sqrt(peaks[a].acceleration / m.actuators[a].acceleration));
        }
        if (k > 1.0) tr = make_trapezoid(length, tr.v_peak / k, tr.accel / (k * k), 0.0);
    } else {
        // Linear kinematics: the actuators' rates are fixed combinations of vx, vy.
        const double c = m.kinematics.kind == KinematicsKind::corexy ? (std::abs(to.x - from.x) + std::abs(to.y - from.y)) / length
                                                                     : 0.0;
        double k = 1.0;
        for (std::size_t a = 0; a < 2; ++a) {
            const double gain = m.kinematics.kind == KinematicsKind::corexy
                                    ? c
                                    : std::abs((a == 0 ? to.x - from.x : to.y - from.y) / length);
            k = std::max({k, tr.v_peak * gain / m.actuators[a].velocity, std::sqrt(tr.accel * gain / m.actuators[a].acceleration)});
        }
        if (k > 1.0) tr = make_trapezoid(length, tr.v_peak / k, tr.accel / (k * k), 0.0);
    }
    if (timing.quantum > 0.0 || timing.min_motion > 0.0)
        tr = make_trapezoid(length, tr.v_peak, tr.accel, timing.quantum, timing.min_motion);
    return tr;
}

}  // namespace

double Trapezoid::distance_at(double t, double* speed) const {
    if (length <= 0.0 || duration <= 0.0) {
        if (speed) *speed = 0.0;
        return t <= 0.0 ? 0.0 : length;
    }
    t = std::clamp(t, 0.0, duration);
    const double ta = v_peak / accel;
    if (t < ta) {
        if (speed) *speed = accel * t;
        return 0.5 * accel * t * t;
    }
    if (t <= duration - ta) {
        if (speed) *speed = v_peak;
        return 0.5 * accel * ta * ta + v_peak * (t - ta);
    }
    const double r = duration - t;
    if (speed) *speed = accel * r;
    return length - 0.5 * accel * r * r;
}

Trapezoid make_trapezoid(double length, double v_max, double a_max, double quantum, double min_duration) {
    Trapezoid tr;
    tr.length = length;
    tr.accel = a_max;
    if (length <= 0.0) return tr;
    if (length >= v_max * v_max / a_max) {
        tr.v_peak = v_max;
        tr.duration = length / v_max + v_max / a_max;
    } else {
        tr.v_peak = std::sqrt(a_max * length);
        tr.duration = 2.0 * tr.v_peak / a_max;
    }
    if (quantum > 0.0 || tr.duration < min_duration) {
        // Same acceleration, lower cruise speed, so the move lasts exactly a whole number of quanta:
        // L = v (T − v/a)  ⇒  v = (aT − √(a²T² − 4aL)) / 2.
        const double T = quantise(std::max(tr.duration, min_duration), quantum);
        const double disc = std::max(0.0, a_max * a_max * T * T - 4.0 * a_max * length);
        tr.v_peak = 0.5 * (a_max * T - std::sqrt(disc));
        tr.duration = T;
    }
    return tr;
}

Vec2 gesture_position(const PlacedGesture& g, double t, Vec2* velocity) {
    const auto& s = g.samples;
    if (t <= s.front().t || s.size() == 1) {
        if (velocity) *velocity = {};
        return s.front().position;
    }
    if (t >= s.back().t) {
        if (velocity) *velocity = {};
        return s.back().position;
    }
    const auto it = std::upper_bound(s.begin(), s.end(), t, [](double v, const Sample& x) { return v < x.t; });
    const Sample& b = *it;
    const Sample& a = *(it - 1);
    const double f = (t - a.t) / (b.t - a.t);
    if (velocity) *velocity = a.velocity + f * (b.velocity - a.velocity);
    return a.position + f * (b.position - a.position);
}

Vec2 phase_position(const Timeline& tl, const Phase& p, double t, Vec2* velocity) {
    switch (p.kind) {
        case PhaseKind::draw: return gesture_position(tl.gestures[p.gesture], t, velocity);
        case PhaseKind::travel: {
            double speed = 0.0;
            const double d = p.travel.distance_at(t, &speed);
            if (p.travel.length <= 0.0) {
                if (velocity) *velocity = {};
                return p.to;
            }
            const Vec2 u = (p.to - p.from) / p.travel.length;
            if (velocity) *velocity = speed * u;
            return p.from + d * u;
        }
        default:
            if (velocity) *velocity = {};
            return p.from;
    }
}

Timing timing_for(const MachineProfile& m, OutputFormat f) {
    switch (f) {
        case OutputFormat::ebb: return {1e-3, m.ebb.min_move_ms * 1e-3};
        case OutputFormat::setpoints: return {1.0 / m.setpoints.rate_hz, 0.0};
        default: return {0.0, 0.0, &m.gcode};
    }
}

Timeline build_timeline(LayoutResult placed, const MachineProfile& m, const CompileOptions& o, Timing timing) {
    const double quantum = timing.quantum;
    Timeline tl;
    tl.gestures = std::move(placed.gestures);
    tl.placement = std::move(placed.placement);
    tl.clipped = guard_envelope(tl.gestures, m, o.clip, o.layout.slack_mm);
    tl.sections = o.sections.empty() ? std::vector<Section>{Section{}} : o.sections;
    tl.pens = o.pens;
    for (const PlacedGesture& g : tl.gestures) tl.gesture_section.push_back(section_of(tl.sections, g.source));
    if (o.layout.reorder) {
        // Within each section only: the pens come in their order.
        std::vector<PlacedGesture> all;
        all.reserve(tl.gestures.size());
        Vec2 from = m.home;
        for (std::size_t b = 0; b < tl.gestures.size();) {
            std::size_t e = b;
            while (e < tl.gestures.size() && tl.gesture_section[e] == tl.gesture_section[b]) ++e;
            std::vector<PlacedGesture> part(std::make_move_iterator(tl.gestures.begin() + static_cast<std::ptrdiff_t>(b)),
                                            std::make_move_iterator(tl.gestures.begin() + static_cast<std::ptrdiff_t>(e)));
            order_gestures(part, tl.sections[tl.gesture_section[b]].pause != PauseKind::none ? m.park() : from);
            from = part.back().samples.back().position;
            for (PlacedGesture& g : part) all.push_back(std::move(g));
            b = e;
        }
        tl.gestures = std::move(all);
    }

    std::vector<std::span<const Sample>> runs;
    for (const PlacedGesture& g : tl.gestures) runs.emplace_back(g.samples);
    if (o.time_scale == TimeScaleMode::global) {
        tl.scaling = compute_time_scaling(m, runs, o.derivative_window_s, o.pen_path_measure);
        tl.gesture_k.assign(tl.gestures.size(), tl.scaling.k);
    } else {
        // Each gesture on its own clock: k_i from its own peaks. The report keeps the largest k and
        // the peaks over all gestures after their own scaling.
        tl.gesture_k.reserve(tl.gestures.size());
        for (std::size_t g = 0; g < runs.size(); ++g) {
            const TimeScaling s = compute_time_scaling(m, std::span(&runs[g], 1), o.derivative_window_s, o.pen_path_measure);
            tl.gesture_k.push_back(s.k);
            if (g == 0 || s.k > tl.scaling.k) {
                tl.scaling.k = s.k;
                tl.scaling.binding_limit = s.binding_limit;
            }
            for (std::size_t a = 0; a < 2; ++a) {
                auto& raw = tl.scaling.raw[a];
                auto& scaled = tl.scaling.scaled[a];
                raw = {std::max(raw.velocity, s.raw[a].velocity), std::max(raw.acceleration, s.raw[a].acceleration),
                       std::max(raw.jerk, s.raw[a].jerk)};
                scaled = {std::max(scaled.velocity, s.scaled[a].velocity), std::max(scaled.acceleration, s.scaled[a].acceleration),
                          std::max(scaled.jerk, s.scaled[a].jerk)};
            }
            auto& pen_raw = tl.scaling.pen_raw;
            auto& pen_scaled = tl.scaling.pen_scaled;
            pen_raw = {std::max(pen_raw.velocity, s.pen_raw.velocity), std::max(pen_raw.acceleration, s.pen_raw.acceleration),
                       std::max(pen_raw.jerk, s.pen_raw.jerk)};
            pen_scaled = {std::max(pen_scaled.velocity, s.pen_scaled.velocity),
                          std::max(pen_scaled.acceleration, s.pen_scaled.acceleration), std::max(pen_scaled.jerk, s.pen_scaled.jerk)};
        }
    }
    tl.bbox_min = tl.bbox_max = m.home;
    bool first = true;
    for (std::size_t gi = 0; gi < tl.gestures.size(); ++gi) {
        PlacedGesture& g = tl.gestures[gi];
        apply_time_scale(g.samples, tl.gesture_k[gi]);
        tl.pen_down_mm += polyline_length(g.samples);
        for (const Sample& s : g.samples) {
            if (first) tl.bbox_min = tl.bbox_max = s.position;
            first = false;
            tl.bbox_min = {std::min(tl.bbox_min.x, s.position.x), std::min(tl.bbox_min.y, s.position.y)};
            tl.bbox_max = {std::max(tl.bbox_max.x, s.position.x), std::max(tl.bbox_max.y, s.position.y)};
        }
    }

    const bool z_pen = m.pen.kind == PenKind::z_axis;
    // A Z pen move is a block of its own (the dwell after it synchronises): the firmware's trapezoid.
    const double z_time = z_pen ? make_trapezoid(std::abs(m.pen.up - m.pen.down), m.pen.z_feed / 60.0, m.pen.z_acceleration, 0.0).duration : 0.0;
    double t = 0.0;
    auto push = [&](Phase p) {
        p.start = t;
        t += p.duration;
        tl.phases.push_back(p);
    };
    Vec2 at = m.home;
    std::size_t section = 0;
    auto pen = [&](PhaseKind kind, std::uint32_t g) {
        Phase p;
        p.kind = kind;
        p.from = p.to = at;
        p.gesture = g;
        p.section = section;
        // Machines power on with the pen raised: the first lift is planned as no Z motion.
        p.z_time = tl.phases.empty() ? 0.0 : z_time;
        const double settle = kind == PhaseKind::pen_up ? m.pen.lift_s : m.pen.lower_s;
        // A Z move is preceded by a G4 P0 (the emitter's, so the XY move ends first): its overhead
        // and the start latency after it too.
        const double sync = timing.dwells && p.z_time > 0.0 ? firmware_dwell_s(*timing.dwells, 0.0) : 0.0;
        p.duration = quantise(sync + p.z_time + (timing.dwells ? firmware_dwell_s(*timing.dwells, settle) : settle), quantum);
        push(p);
    };
    auto travel = [&](Vec2 to, std::uint32_t g) {
        Phase p;
        p.kind = PhaseKind::travel;
        p.from = at;
        p.to = to;
        p.gesture = g;
        p.travel = plan_travel(m, at, to, timing, g);
        p.duration = p.travel.duration;
        p.section = section;
        tl.pen_up_mm += p.travel.length;
        push(p);
        at = to;
    };
    pen(PhaseKind::pen_up, 0);  // a known pen state before the first move
    for (std::uint32_t g = 0; g < tl.gestures.size(); ++g) {
        const PlacedGesture& gesture = tl.gestures[g];
        if (tl.gesture_section[g] != section || g == 0) {
            // A new layer or pen: park and wait for the user where the section asks for it (never
            // for the first pen, which is in the machine before the plot starts), then any delay.
            section = tl.gesture_section[g];
            const Section& sec = tl.sections[section];
            const bool wait_for_user = sec.pause == PauseKind::pause || (sec.pause != PauseKind::none && g > 0);
            if (wait_for_user) {
                travel(m.park(), g);
                Phase p;
                p.kind = PhaseKind::pause;
                p.from = p.to = at;
                p.gesture = g;
                p.section = section;
                push(p);
            }
            if (sec.delay_s > 0.0) {
                Phase p;
                p.kind = PhaseKind::wait;
                p.from = p.to = at;
                p.gesture = g;
                p.section = section;
                p.duration = quantise(timing.dwells ? firmware_dwell_s(*timing.dwells, sec.delay_s) : sec.delay_s, quantum);
                push(p);
            }
        }
        travel(gesture.samples.front().position, g);
        pen(PhaseKind::pen_down, g);
        Phase d;
        d.kind = PhaseKind::draw;
        d.from = gesture.samples.front().position;
        d.to = gesture.samples.back().position;
        d.gesture = g;
        d.section = section;
        d.duration = gesture.samples.back().t;
        if (d.duration > 0.0) d.duration = quantise(std::max(d.duration, timing.min_motion), quantum);
        push(d);
        at = d.to;
        pen(PhaseKind::pen_up, g);
    }
    travel(m.home, static_cast<std::uint32_t>(tl.gestures.size()));
    return tl;
}

void release_gesture(Timeline& tl, std::uint32_t gesture) {
    std::vector<Sample>& samples = tl.gestures[gesture].samples;
    tl.released_bytes += samples.capacity() * sizeof(Sample);
    std::vector<Sample>().swap(samples);
#if defined(__GLIBC__)
    constexpr std::size_t kTrimBytes = std::size_t{32} << 20;
    if (tl.released_bytes >= kTrimBytes) {
        malloc_trim(0);
        tl.released_bytes = 0;
    }
#endif
}

std::size_t command_capacity_hint(const Timeline& tl) {
    std::size_t samples = 0;
    for (const PlacedGesture& g : tl.gestures) samples += g.samples.size();
    return samples + 4 * tl.phases.size() + 16;
}

ProgramPause pause_record(const Timeline& tl, const Phase& ph, std::size_t command) {
    const Section& s = tl.sections[ph.section];
    return ProgramPause{command, s.pause, s.pen, s.layer, s.message};
}

}  // namespace ductus::motion::detail

namespace ductus::motion {

Program compile(const Trajectory& input, const MachineProfile& m, OutputFormat format, const CompileOptions& o,
                ProgramReport* report) {
    return compile(input, m, format, o, report, nullptr);
}

namespace {

/// `lay_out` gives the gestures placed (layout_placed of the input, which it may free): called once
/// the format is known to suit the machine.
Program compile_impl(const std::function<LayoutResult()>& lay_out, const MachineProfile& m, OutputFormat format,
                     const CompileOptions& o, ProgramReport* report, StageTimes* times);

}  // namespace

Program compile(Trajectory&& input, const MachineProfile& m, OutputFormat format, const CompileOptions& o, ProgramReport* report) {
    auto lay_out = [&] {
        LayoutResult placed = layout_placed(input, m, o.layout, o.clip);
        std::vector<Sample>().swap(input.samples);  // the gestures hold the samples now
        return placed;
    };
    return compile_impl(lay_out, m, format, o, report, nullptr);
}

Program compile(std::vector<Trajectory>&& runs, const MachineProfile& m, OutputFormat format, const CompileOptions& o,
                ProgramReport* report) {
    return compile_impl([&] { return layout_placed(std::move(runs), m, o.layout, o.clip); }, m, format, o, report, nullptr);
}

Program compile(const Trajectory& input, const MachineProfile& m, OutputFormat format, const CompileOptions& o,
                ProgramReport* report, StageTimes* times) {
    return compile_impl([&] { return layout_placed(input, m, o.layout, o.clip); }, m, format, o, report, times);
}

namespace {

Program compile_impl(const std::function<LayoutResult()>& lay_out, const MachineProfile& m, OutputFormat format,
                     const CompileOptions& o, ProgramReport* report, StageTimes* times) {
    // CPU time of this thread: on a shared machine, wall time would count time spent preempted.
    auto cpu_now = [] {
        timespec ts{};
        clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
        return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
    };
    const double clock_begin = times ? cpu_now() : 0.0;
    const bool gcode_machine = m.dialect == Dialect::grbl || m.dialect == Dialect::marlin;
    if (format == OutputFormat::gcode && !gcode_machine)
        throw InputError("machine '" + m.name + "' speaks " + std::string(to_string(m.dialect)) +
                         "; --format gcode needs a grbl or marlin machine");
    if (format == OutputFormat::ebb && m.dialect != Dialect::ebb)
        throw InputError("machine '" + m.name + "' speaks " + std::string(to_string(m.dialect)) +
                         "; --format ebb needs an EiBotBoard machine (dialect ebb)");
    detail::Timeline tl = detail::build_timeline(lay_out(), m, o, detail::timing_for(m, format));
    ProgramReport r;
    r.machine = m.name;
    r.time_scale = tl.scaling.k;
    r.binding_limit = tl.scaling.binding_limit;
    r.time_scale_mode = o.time_scale == TimeScaleMode::global ? "global" : "per-gesture";
    if (!tl.gesture_k.empty()) {
        std::vector<double> k = tl.gesture_k;
        std::sort(k.begin(), k.end());
        r.gesture_time_scale = {k.front(), k[k.size() / 2], k.back()};
    }
    r.pen_down_mm = tl.pen_down_mm;
    r.pen_up_mm = tl.pen_up_mm;
    r.gestures = tl.gestures.size();
    r.clipped_samples = tl.clipped;
    r.bbox_min = tl.bbox_min;
    r.bbox_max = tl.bbox_max;
    r.warnings = tl.placement.notes;
    r.placement = tl.placement;
    for (std::size_t a = 0; a < 2; ++a) {
        const ActuatorLimits& l = m.actuators[a];
        r.peaks.push_back({l.name, l.unit, tl.scaling.scaled[a].velocity, tl.scaling.scaled[a].acceleration,
                           tl.scaling.scaled[a].jerk, l.velocity, l.acceleration, l.jerk, tl.scaling.raw[a].velocity,
                           tl.scaling.raw[a].acceleration, tl.scaling.raw[a].jerk});
    }
    if (m.pen_path.any()) {
        const ActuatorDerivativePeaks& raw = tl.scaling.pen_raw;
        const ActuatorDerivativePeaks& scaled = tl.scaling.pen_scaled;
        r.pen_path = ActuatorPeak{"pen", "mm", scaled.velocity, scaled.acceleration, scaled.jerk, m.pen_path.velocity,
                                  m.pen_path.acceleration, 0.0, raw.velocity, raw.acceleration, raw.jerk};
    }
    for (const detail::Phase& p : tl.phases)
        if (p.kind == detail::PhaseKind::draw) r.drawing_s += p.duration;
    // Per layer (section): its pen, pen-downs and pen-down length, in drawing order.
    r.pens = tl.pens;
    for (const Section& s : tl.sections) r.layers.push_back({s.layer, s.pen, s.pen_name, 0, 0.0});
    for (std::size_t g = 0; g < tl.gestures.size(); ++g) {
        auto& l = r.layers[tl.gesture_section[g]];
        ++l.pen_downs;
        const auto& s = tl.gestures[g].samples;
        for (std::size_t i = 1; i < s.size(); ++i) l.pen_down_mm += distance(s[i - 1].position, s[i].position);
    }
    std::erase_if(r.layers, [](const ProgramReport::Layer& l) { return l.pen_downs == 0; });
    for (const detail::Phase& p : tl.phases) {
        if (p.kind != detail::PhaseKind::pause) continue;
        ++r.pauses;
        if (tl.sections[p.section].pause == PauseKind::pen_change) ++r.pen_changes;
    }
    const double clock_mid = times ? cpu_now() : 0.0;
    Program program;
    switch (format) {
        case OutputFormat::gcode: r.format = "gcode"; program = detail::emit_gcode(tl, m, r); break;
        case OutputFormat::ebb: r.format = "ebb"; program = detail::emit_ebb(tl, m, r); break;
        case OutputFormat::setpoints: r.format = "setpoints"; program = detail::emit_setpoints(tl, m, r); break;
    }
    if (times) {
        const double clock_end = cpu_now();
        times->prepare_s += clock_mid - clock_begin;
        times->emit_s += clock_end - clock_mid;
    }
    program.machine = m.name;
    program.actuator_names = {m.actuators[0].name, m.actuators[1].name};
    r.duration_s = program.duration();
    r.commands = program.commands.size();
    if (report) *report = std::move(r);
    return program;
}

MachineTimeline timeline_samples(LayoutResult placed, const MachineProfile& m, const CompileOptions& o, double rate_hz) {
    const detail::Timeline tl = detail::build_timeline(std::move(placed), m, o, detail::timing_for(m, native_format(m)));
    MachineTimeline out;
    out.scaling = tl.scaling;
    const double end = tl.duration();
    const auto n = static_cast<long long>(std::floor(end * rate_hz + 1e-9));
    out.trajectory.samples.reserve(static_cast<std::size_t>(n + 1));
    std::size_t phase = 0;
    for (long long i = 0; i <= n; ++i) {
        const double t = static_cast<double>(i) / rate_hz;
        while (phase + 1 < tl.phases.size() && t >= tl.phases[phase].start + tl.phases[phase].duration) ++phase;
        if (tl.phases.empty()) break;
        const detail::Phase& p = tl.phases[phase];
        Sample s;
        s.t = t;
        s.position = detail::phase_position(tl, p, t - p.start, &s.velocity);
        s.pen_down = p.kind == detail::PhaseKind::draw || p.kind == detail::PhaseKind::pen_down;
        s.segment = p.gesture;
        out.trajectory.samples.push_back(s);
    }
    return out;
}

}  // namespace

MachineTimeline plan_timeline(const Trajectory& input, const MachineProfile& m, const CompileOptions& o, double rate_hz) {
    if (!(rate_hz > 0.0)) throw InputError("sample rate must be > 0");
    return timeline_samples(layout_placed(input, m, o.layout, o.clip), m, o, rate_hz);
}

MachineTimeline plan_timeline(std::vector<Trajectory>&& runs, const MachineProfile& m, const CompileOptions& o, double rate_hz) {
    if (!(rate_hz > 0.0)) throw InputError("sample rate must be > 0");
    return timeline_samples(layout_placed(std::move(runs), m, o.layout, o.clip), m, o, rate_hz);
}

}  // namespace ductus::motion
