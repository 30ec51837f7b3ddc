// EiBotBoard (AxiDraw) commands: SM moves on a 1 ms grid, each at least the minimum duration,
// chosen so the position at every millisecond stays within tolerance of the planned one; motor
// targets are rounded from exact absolute positions, so fractional steps carry and never drift.
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "ductus/motion/kinematics.hpp"
#include "ductus/planner/errors.hpp"
#include "timeline.hpp"

namespace ductus::motion::detail {
namespace {

constexpr double kMaxStepRate = 25000.0;  // steps/s
constexpr double kMinStepRate = 1.2e-5;   // steps/s for a moving axis
constexpr long long kMaxTravelMoveMs = 10;  // pen-up moves: short, so the speed ramps stay close to the trapezoid

class EbbWriter {
public:
    EbbWriter(const MachineProfile& m, Program& p) : m_(m), p_(p) {}
    double clock = 0.0;
    long long clock_ms = 0;
    std::array<std::int64_t, 2> steps{};  // commanded motor positions
    Vec2 at;
    bool pen_down = false;
    std::uint32_t gesture = 0;

    void command(CommandKind kind, std::string text, long long ms, std::array<std::int64_t, 2> move = {}) {
        Command c;
        c.kind = kind;
        c.start_s = static_cast<double>(clock_ms) * 1e-3;
        c.duration_s = static_cast<double>(ms) * 1e-3;
        c.text = std::move(text);
        c.end = at;
        c.pen_down = pen_down;
        c.steps = move;
        c.gesture = gesture;
        c.joints = {static_cast<double>(steps[0]) / m_.actuators[0].steps_per_unit,
                    static_cast<double>(steps[1]) / m_.actuators[1].steps_per_unit};
        clock_ms += ms;
        p_.commands.push_back(std::move(c));
    }
    std::array<std::int64_t, 2> target(Vec2 p) const {
        const Joints q = inverse(m_.kinematics, p);
        return {std::llround(q[0] * m_.actuators[0].steps_per_unit), std::llround(q[1] * m_.actuators[1].steps_per_unit)};
    }
    void move(CommandKind kind, Vec2 to, long long ms) {
        const auto t = target(to);
        const std::array<std::int64_t, 2> d{t[0] - steps[0], t[1] - steps[1]};
        for (std::size_t a = 0; a < 2; ++a) {
            const double rate = static_cast<double>(std::llabs(d[a])) / (static_cast<double>(ms) * 1e-3);
            if (rate > kMaxStepRate || (d[a] != 0 && rate < kMinStepRate))
                throw WorkError("EBB move at t = " + std::to_string(static_cast<double>(clock_ms) * 1e-3) + " s needs " +
                                std::to_string(rate) + " steps/s on " + m_.actuators[a].name + ", outside 1.2e-5…25000");
        }
        steps = t;
        at = to;
        char buf[80];
        std::snprintf(buf, sizeof buf, "SM,%lld,%lld,%lld", ms, static_cast<long long>(d[0]), static_cast<long long>(d[1]));
        command(kind, buf, ms, d);
    }

private:
    const MachineProfile& m_;
    Program& p_;
};

/// Moves for one motion phase: positions at each millisecond, then greedy moves as long as the
/// linear-in-time interpolation of the move stays within tolerance at every millisecond.
void emit_phase(EbbWriter& w, const Timeline& tl, const Phase& ph, const MachineProfile& m, ProgramReport& r) {
    const auto total = static_cast<long long>(std::llround(ph.duration * 1000.0));
    if (total <= 0) return;
    std::vector<Vec2> pos(static_cast<std::size_t>(total) + 1);
    if (ph.kind == PhaseKind::draw) {
        // Walk the samples once (linear interpolation), holding at the end.
        const auto& s = tl.gestures[ph.gesture].samples;
        std::size_t i = 0;
        for (long long k = 0; k <= total; ++k) {
            const double t = static_cast<double>(k) * 1e-3;
            while (i + 1 < s.size() && s[i + 1].t <= t) ++i;
            if (i + 1 >= s.size() || t <= s[i].t) {
                pos[k] = s[i].position;
            } else {
                const double f = (t - s[i].t) / (s[i + 1].t - s[i].t);
                pos[k] = s[i].position + f * (s[i + 1].position - s[i].position);
            }
        }
    } else {
        for (long long k = 0; k <= total; ++k) pos[k] = phase_position(tl, ph, static_cast<double>(k) * 1e-3);
    }
    pos.back() = ph.kind == PhaseKind::draw ? tl.gestures[ph.gesture].samples.back().position : ph.to;
    const auto min_ms = static_cast<long long>(std::ceil(m.ebb.min_move_ms - 1e-9));
    const long long max_ms = ph.kind == PhaseKind::travel ? std::max(min_ms, kMaxTravelMoveMs)
                                                          : static_cast<long long>(std::floor(m.ebb.max_move_ms + 1e-9));
    const double tol2 = m.ebb.chord_tolerance * m.ebb.chord_tolerance;
    const CommandKind kind = ph.kind == PhaseKind::draw ? CommandKind::draw : CommandKind::travel;
    long long b = 0;
    while (b < total) {
        long long best = std::min(total, b + min_ms);
        if (total - best < min_ms) best = total;  // never leave a remainder shorter than the minimum
        double best_dev = 0.0;
        for (long long e = best; e <= std::min(total, b + max_ms); ++e) {
            if (e != total && total - e < min_ms) continue;
            double dev2 = 0.0;
            const Vec2 pb = pos[b], step = (pos[e] - pb) / static_cast<double>(e - b);
            for (long long k = b + 1; k < e; ++k) {
                const Vec2 d = pos[k] - (pb + static_cast<double>(k - b) * step);
                dev2 = std::max(dev2, dot(d, d));
                if (dev2 > tol2) break;
            }
            if (dev2 > tol2 && e > best) break;
            best = e;
            best_dev = std::sqrt(dev2);
            if (dev2 > tol2) break;
        }
        if (kind == CommandKind::draw) {
            r.chord_error_mm = std::max(r.chord_error_mm, best_dev);
            ++r.motion_segments;
        }
        w.move(kind, pos[best], best - b);
        b = best;
    }
}

}  // namespace

Program emit_ebb(Timeline& tl, const MachineProfile& m, ProgramReport& r) {
    Program p;
    p.commands.reserve(command_capacity_hint(tl));
    p.dialect = Dialect::ebb;
    EbbWriter w(m, p);
    w.at = m.home;
    w.steps = w.target(m.home);
    r.chord_tolerance_mm = m.ebb.chord_tolerance;
    char buf[80];
    std::snprintf(buf, sizeof buf, "EM,%d,%d", m.ebb.microstepping, m.ebb.microstepping);
    w.command(CommandKind::setup, buf, 0);
    std::snprintf(buf, sizeof buf, "SC,4,%d", static_cast<int>(m.pen.up));
    w.command(CommandKind::setup, buf, 0);
    std::snprintf(buf, sizeof buf, "SC,5,%d", static_cast<int>(m.pen.down));
    w.command(CommandKind::setup, buf, 0);
    if (m.pen.servo_rate > 0.0) {
        std::snprintf(buf, sizeof buf, "SC,11,%d", static_cast<int>(m.pen.servo_rate));
        w.command(CommandKind::setup, buf, 0);
        std::snprintf(buf, sizeof buf, "SC,12,%d", static_cast<int>(m.pen.servo_rate));
        w.command(CommandKind::setup, buf, 0);
    }
    int down_position = static_cast<int>(m.pen.down);
    for (const Phase& ph : tl.phases) {
        w.gesture = ph.gesture;
        const auto ms = static_cast<long long>(std::llround(ph.duration * 1000.0));
        switch (ph.kind) {
            case PhaseKind::pen_up:
                w.pen_down = false;
                std::snprintf(buf, sizeof buf, "SP,1,%lld", ms);
                w.command(CommandKind::pen_up, buf, ms);
                break;
            case PhaseKind::pen_down:
                if (const auto& h = tl.sections[ph.section].pen_down_percent) {
                    // A pen or layer with its own pen-down height (AxiDraw's +H): set it before lowering.
                    const int position = static_cast<int>(std::lround(ebb_servo_from_percent(*h)));
                    if (position != down_position) {
                        std::snprintf(buf, sizeof buf, "SC,5,%d", position);
                        w.command(CommandKind::setup, buf, 0);
                        down_position = position;
                    }
                } else if (down_position != static_cast<int>(m.pen.down)) {
                    std::snprintf(buf, sizeof buf, "SC,5,%d", static_cast<int>(m.pen.down));
                    w.command(CommandKind::setup, buf, 0);
                    down_position = static_cast<int>(m.pen.down);
                }
                w.pen_down = true;
                std::snprintf(buf, sizeof buf, "SP,0,%lld", ms);
                w.command(CommandKind::pen_down, buf, ms);
                break;
            case PhaseKind::travel: emit_phase(w, tl, ph, m, r); break;
            case PhaseKind::draw:
                emit_phase(w, tl, ph, m, r);
                release_gesture(tl, ph.gesture);
                break;
            case PhaseKind::pause:
                // The board has no pause of its own: the host waits here (`ductus plot`) once the FIFO has run out.
                p.pauses.push_back(pause_record(tl, ph, p.commands.size()));
                w.command(CommandKind::pause, "", 0);
                break;
            case PhaseKind::wait:
                if (ms > 0) w.move(CommandKind::dwell, w.at, ms);
                break;
        }
    }
    return p;
}

}  // namespace ductus::motion::detail
