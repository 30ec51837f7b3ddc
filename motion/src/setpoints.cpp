// Fixed-rate set-points in joint space with the pen state, for arms (and any machine).
#include <algorithm>
#include <cmath>

#include "ductus/motion/kinematics.hpp"
#include "ductus/planner/errors.hpp"
#include "timeline.hpp"

namespace ductus::motion::detail {

Program emit_setpoints(const Timeline& tl, const MachineProfile& m, ProgramReport& r) {
    Program p;
    p.dialect = Dialect::setpoints;
    p.setpoint_rate_hz = m.setpoints.rate_hz;
    r.chord_tolerance_mm = 0.0;
    const double rate = m.setpoints.rate_hz;
    const auto n = static_cast<long long>(std::llround(tl.duration() * rate));
    p.commands.reserve(static_cast<std::size_t>(n + 1));
    std::size_t phase = 0;
    for (long long i = 0; i <= n; ++i) {
        const double t = static_cast<double>(i) / rate;
        // The set-point at t ends interval ((i−1)/rate, i/rate]: it belongs to the phase that interval lies in.
        const double probe = i == 0 ? 0.0 : t - 0.5 / rate;
        while (phase + 1 < tl.phases.size() && probe >= tl.phases[phase].start + tl.phases[phase].duration) ++phase;
        Command c;
        c.start_s = i == 0 ? 0.0 : static_cast<double>(i - 1) / rate;
        c.duration_s = i == 0 ? 0.0 : 1.0 / rate;
        if (tl.phases.empty()) {
            c.end = m.home;
            c.kind = CommandKind::setup;
        } else {
            const Phase& ph = tl.phases[phase];
            c.end = phase_position(tl, ph, std::min(t - ph.start, ph.duration));
            c.gesture = ph.gesture;
            c.pen_down = ph.kind == PhaseKind::draw || ph.kind == PhaseKind::pen_down;
            c.kind = i == 0                            ? CommandKind::setup
                     : ph.kind == PhaseKind::draw      ? CommandKind::draw
                     : ph.kind == PhaseKind::travel    ? CommandKind::travel
                     : ph.kind == PhaseKind::pen_down  ? CommandKind::pen_down
                                                       : CommandKind::pen_up;
        }
        Joints q{};
        if (!try_inverse(m.kinematics, c.end, q))
            throw WorkError("set-point at t = " + std::to_string(t) + " s: " + unreachable_reason(m.kinematics, c.end));
        c.joints = q;
        if (c.kind == CommandKind::draw) ++r.motion_segments;
        p.commands.push_back(std::move(c));
    }
    // Pauses: the host waits before the first set-point after the pause's place on the clock.
    for (const Phase& ph : tl.phases)
        if (ph.kind == PhaseKind::pause)
            p.pauses.push_back(pause_record(tl, ph, static_cast<std::size_t>(std::min<long long>(n, std::llround(std::ceil(ph.start * rate - 1e-9))))));
    // Chord error: the trajectory's samples against the set-point polyline at the same time.
    for (const Phase& ph : tl.phases) {
        if (ph.kind != PhaseKind::draw) continue;
        for (const Sample& s : tl.gestures[ph.gesture].samples) {
            const double t = ph.start + s.t;
            const double x = t * rate;
            const auto i0 = std::clamp<long long>(static_cast<long long>(std::floor(x)), 0, n);
            const auto i1 = std::min<long long>(i0 + 1, n);
            const double f = std::clamp(x - static_cast<double>(i0), 0.0, 1.0);
            const Vec2 a = p.commands[static_cast<std::size_t>(i0)].end;
            const Vec2 b = p.commands[static_cast<std::size_t>(i1)].end;
            r.chord_error_mm = std::max(r.chord_error_mm, distance(s.position, a + f * (b - a)));
        }
    }
    return p;
}

}  // namespace ductus::motion::detail
