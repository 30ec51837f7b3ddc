// G-code for GRBL and Marlin: G1 per segment with the local feed, segments chosen by chord
// tolerance and reachable speed change, pen commands with dwell, G0 travel, header and footer.
#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <limits>

#include "ductus/motion/kinematics.hpp"
#include "ductus/planner/errors.hpp"
#include "ductus/motion/firmware_model.hpp"
#include "timeline.hpp"

namespace ductus::motion::detail {
namespace {

constexpr double kCoordStep = 1e-3;  // coordinates are written with 3 decimals (µm)
constexpr double kMinFeed = 1.0;     // mm/min: GRBL's MINIMUM_FEED_RATE
constexpr std::size_t kMaxSpan = 160;  // samples per G1 at most (bounds the chord check's cost)

double round_to(double v, double step) { return std::round(v / step) * step; }
Vec2 rounded(Vec2 p) { return {round_to(p.x, kCoordStep), round_to(p.y, kCoordStep)}; }

void put(std::string& s, double v, int precision) {
    char buf[48];
    if (v == 0.0) v = 0.0;  // no "-0.000"
    const auto r = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::fixed, precision);
    s.append(buf, r.ptr);
}

class GcodeWriter {
public:
    GcodeWriter(const MachineProfile& m, Program& p) : m_(m), p_(p), marlin_(m.dialect == Dialect::marlin) {}

    double clock = 0.0;
    Vec2 at;
    bool pen_down = false;
    std::uint32_t gesture = 0;

    void line(CommandKind kind, std::string text, double duration, double feed = 0.0) {
        if (text.size() > 79) throw WorkError("internal: G-code line longer than 79 characters: " + text);
        Command c;
        c.kind = kind;
        c.start_s = clock;
        c.duration_s = duration;
        c.text = std::move(text);
        c.end = at;
        c.pen_down = pen_down;
        c.feed_mm_min = feed;
        c.gesture = gesture;
        Joints q{};
        if (try_inverse(m_.kinematics, at, q)) c.joints = q;
        clock += duration;
        p_.commands.push_back(std::move(c));
    }
    /// G4 for `seconds`, in the firmware's whole milliseconds; the rounding is carried into the
    /// next dwell or run so that the program clock does not drift from the plan.
    /// `stop`: the plan stops here, so a dwell that rounds to nothing is still written (G4 P0
    /// makes the firmware come to rest).
    /// The firmware's own dwell grid is kept (GcodeSettings::dwell_step_s: GRBL runs G4 in 50 ms
    /// steps rounded up, plus about 1 ms, and starts moving again some 12 ms later): P is chosen
    /// so that what it runs is what was planned, to the nearest step, and the command lasts that.
    /// A pen's settle time is never cut short by time owed from before.
    void dwell(CommandKind kind, double seconds, bool stop = false) {
        const GcodeSettings& g = m_.gcode;
        // A pen's settle time comes from the timeline, on the firmware's grid: its P is the one
        // planned, never shorter for time owed from before (that stays for the next run).
        const bool pen_settle = kind == CommandKind::pen_down || kind == CommandKind::pen_up;
        const double want = seconds + (pen_settle ? 0.0 : dwell_carry_);
        if (want <= 0.0 && !stop) {
            if (!pen_settle) dwell_carry_ = want;
            return;
        }
        const double fixed = g.dwell_overhead_s + (moved_since_dwell_ || pen_settle ? g.start_latency_s : 0.0);
        double ms = 0.0;
        if (g.dwell_step_s > 0.0) {
            const double exact = (want - fixed) / g.dwell_step_s;
            const double steps = std::max(0.0, pen_settle ? std::ceil(exact - 1e-6) : std::round(exact));
            ms = std::round(steps * g.dwell_step_s * 1000.0);
        } else {
            ms = std::max(0.0, std::round((want - fixed) * 1000.0));
        }
        if (ms <= 0.0 && !stop) {
            dwell_carry_ = pen_settle ? dwell_carry_ + want : want;
            return;
        }
        // Dwells in a row pay the start latency once (firmware_dwell_s).
        const double runs = firmware_dwell_s(g, ms / 1000.0, moved_since_dwell_);
        moved_since_dwell_ = false;
        dwell_carry_ = pen_settle ? dwell_carry_ + want - runs : want - runs;
        std::string s = "G4 P";
        // GRBL reads P in seconds, Marlin in milliseconds.
        if (marlin_) put(s, ms, 0);
        else put(s, ms / 1000.0, 3);
        line(kind, std::move(s), runs);
    }
    void pen(bool down, double z_seconds, double settle) {
        pen_down = down;
        const CommandKind kind = down ? CommandKind::pen_down : CommandKind::pen_up;
        const PenMechanism& p = m_.pen;
        if (p.kind == PenKind::z_axis) {
            // A zero dwell makes the firmware finish the XY move first: otherwise it blends the
            // corner and the pen touches down (or lifts) while still moving sideways.
            if (!p_.commands.empty() && p_.commands.back().kind != CommandKind::setup) {
                const double sync = firmware_dwell_s(m_.gcode, 0.0, moved_since_dwell_);
                moved_since_dwell_ = false;
                line(kind, "G4 P0", sync);
                settle -= sync;  // the timeline's pen phase holds it (build_timeline)
            }
            std::string s = "G1 Z";
            put(s, down ? p.down : p.up, 3);
            s += " F";
            put(s, p.z_feed, 1);
            line(kind, std::move(s), z_seconds, p.z_feed);
            moved_since_dwell_ = true;
        } else if (down) {
            std::string s = "M3 S";
            put(s, p.down, 0);
            line(kind, std::move(s), 0.0);
        } else if (p.up > 0.0) {
            std::string s = "M3 S";
            put(s, p.up, 0);
            line(kind, std::move(s), 0.0);
        } else {
            line(kind, "M5", 0.0);
        }
        dwell(kind, settle);
    }
    void rapid(Vec2 to, double duration, double feed) {
        to = rounded(to);
        if (to == at) {
            if (duration > 0.0) dwell(CommandKind::travel, duration);
            return;
        }
        // G1 at the planned travel feed rather than G0: GRBL runs G0 at the axes' maximum rate,
        // which the timeline does not plan.
        g1(CommandKind::travel, to, feed, duration);
    }
    /// "G1 X… Y… F…" (feed in mm/min) lasting `duration` on the program clock.
    void g1(CommandKind kind, Vec2 to, double feed_mm_min, double duration) {
        at = to;
        if (duration > 0.0) moved_since_dwell_ = true;
        std::string s = "G1 X";
        put(s, to.x, 3);
        s += " Y";
        put(s, to.y, 3);
        s += " F";
        put(s, feed_mm_min, 2);
        line(kind, std::move(s), duration, feed_mm_min);
    }
    /// A G1 of no whole step: the firmware drops it, so it takes no time and its planned time
    /// goes to the next dwell or run.
    void dropped_move(Vec2 to, double seconds, double feed) {
        g1(CommandKind::draw, to, std::max(kMinFeed, round_to(feed * 60.0, 0.01)), 0.0);
        dwell_carry_ += seconds;
    }
    /// Planned dwell time the G4s have not spent (±0.5 ms): the next motion takes it up.
    double take_dwell_carry() {
        const double c = dwell_carry_;
        dwell_carry_ = 0.0;
        return c;
    }
    /// One G1 to `to` lasting `seconds` on the plan at the cruise feed `feed` (mm/s) the firmware
    /// needs to take that long.
    void feed_move(Vec2 to, double seconds, double feed) {
        g1(CommandKind::draw, to, std::max(kMinFeed, round_to(feed * 60.0, 0.01)), seconds);
    }
    /// A chord slower than the firmware moves (its step-rate floor or minimum feed, `floor_feed`
    /// mm/s, over the `moved_mm` it steps): a dwell for as long as the plan lingers, then one G1
    /// at or above the floor for the rest, so that both end when the plan does. The dwell comes
    /// first where the plan speeds up (an onset), after the G1 where it slows down (a tail).
    /// Returns how far the program's clock is then from the plan (only when even P0 is too long).
    double creep(Vec2 to, double seconds, double moved_mm, double floor_feed, bool dwell_first) {
        const GcodeSettings& g = m_.gcode;
        const double total = seconds + take_dwell_carry();
        const double at_floor = moved_mm / floor_feed;  // the longest the G1 can take
        // The G1 takes at least what the firmware needs to start and stop over it (or the axes'
        // rate allow): the dwell is the rest, on the firmware's grid.
        const double accel = m_.firmware_acceleration();
        const double fastest = std::min(m_.actuators[0].velocity, m_.actuators[1].velocity);
        const double shortest = std::min(at_floor, std::max(2.0 * std::sqrt(moved_mm / accel), moved_mm / fastest));
        double dwell_ms = 0.0, runs = 0.0, move_s = at_floor;
        bool with_dwell = false;
        double best = std::abs(total - at_floor);  // no dwell: the G1 at the floor
        // The dwell pays the start latency unless it follows another with no motion between.
        const bool pays = !dwell_first || moved_since_dwell_;
        const double latency = pays ? g.start_latency_s : 0.0;
        const double slack = total - at_floor - g.dwell_overhead_s - latency;
        if (slack > -g.dwell_step_s) {
            const double step = g.dwell_step_s > 0.0 ? g.dwell_step_s : 0.001;
            const double first = std::max(0.0, std::ceil(slack / step - 1e-9));
            // The shortest dwell that leaves the G1 no longer than at the floor, or one step less.
            for (const double steps : {first, first - 1.0}) {
                if (steps < 0.0) continue;
                const double ms = std::round(steps * step * 1000.0);
                const double r = firmware_dwell_s(g, ms / 1000.0, pays);
                const double m = std::clamp(total - r, shortest, at_floor);
                if (std::abs(total - r - m) < best - 1e-9) {
                    best = std::abs(total - r - m);
                    dwell_ms = ms;
                    runs = r;
                    move_s = m;
                    with_dwell = true;
                }
            }
        }
        // Feeds are written in 0.01 mm/min, rounded up so the floor holds.
        const double feed_mm_min = std::max(kMinFeed, std::ceil(moved_mm / move_s * 6000.0 - 1e-6) / 100.0);
        const double f = feed_mm_min / 60.0;  // from rest to rest: a trapezoid, or a triangle
        move_s = moved_mm >= f * f / accel ? moved_mm / f + f / accel : 2.0 * std::sqrt(moved_mm / accel);
        auto write_dwell = [&] {
            if (!with_dwell) return;
            std::string s = "G4 P";
            if (marlin_) put(s, dwell_ms, 0);
            else put(s, dwell_ms / 1000.0, 3);
            line(CommandKind::draw, std::move(s), runs);
            moved_since_dwell_ = false;
        };
        if (dwell_first) write_dwell();
        g1(CommandKind::draw, to, feed_mm_min, move_s);
        if (!dwell_first) write_dwell();
        dwell_carry_ = total - runs - move_s;
        return std::abs(dwell_carry_);
    }

private:
    const MachineProfile& m_;
    Program& p_;
    bool marlin_;
    double dwell_carry_ = 0.0;  ///< planned dwell time not yet written (s)
    bool moved_since_dwell_ = true;  ///< the next G4 pays the firmware's start latency
};

struct Segment {
    Vec2 from, to;
    double length;
    double speed;  // mm/s
};

inline double fast_distance(Vec2 a, Vec2 b) {
    const double dx = a.x - b.x, dy = a.y - b.y;
    return std::sqrt(dx * dx + dy * dy);
}

/// Largest squared distance of s[from+1 … to−1] from the chord a→b, stopping early above limit².
inline double chord_deviation2(const std::vector<Sample>& s, std::size_t from, std::size_t to, Vec2 a, Vec2 b, double limit2) {
    const Vec2 d = b - a;
    const double l2 = dot(d, d);
    const double inv = l2 > 0.0 ? 1.0 / l2 : 0.0;
    double worst = 0.0;
    for (std::size_t k = from + 1; k < to; ++k) {
        const Vec2 r = s[k].position - a;
        const double f = std::clamp(dot(r, d) * inv, 0.0, 1.0);
        const Vec2 e = r - f * d;
        const double d2 = dot(e, e);
        if (d2 > worst) {
            worst = d2;
            if (worst > limit2) return worst;
        }
    }
    return worst;
}

/// A chord of the drawing with its planned duration (length 0: a pause).
struct Piece {
    Vec2 from, to;
    double length;
    double seconds;
    bool speeding_up = false;  ///< the plan is faster at the end than at the start
};

/// Writes the pieces: each run of G1s between stops (pauses, and chords slower than the firmware
/// moves, which become a dwell and a G1 at its step-rate floor) gets feeds the firmware follows in
/// the planned time.
void emit_pieces(GcodeWriter& w, const std::vector<Piece>& pieces, const FirmwareLimits& lim, ProgramReport& r,
                 std::vector<Segment>& segments) {
    const double min_feed = kMinFeed / 60.0;
    // Each chord as the firmware sees it (whole steps), computed once.
    std::vector<FirmwareBlock> blocks(pieces.size());
    for (std::size_t k = 0; k < pieces.size(); ++k)
        blocks[k] = firmware_block({pieces[k].from.x, pieces[k].from.y, 0.0}, {pieces[k].to.x, pieces[k].to.y, 0.0}, lim);
    auto floor_feed = [&](std::size_t k) { return std::max(min_feed, blocks[k].min_speed); };
    // Slower than the firmware moves over the steps it will actually move.
    auto slow = [&](std::size_t k) {
        if (pieces[k].length <= 0.0) return true;
        return blocks[k].length > 0.0 && blocks[k].length / pieces[k].seconds < floor_feed(k);
    };
    std::vector<FirmwareBlock> run;
    std::vector<std::size_t> block_of;  // piece → its block in `run`
    std::size_t i = 0;
    while (i < pieces.size()) {
        const Piece& p = pieces[i];
        const double moved = blocks[i].length;
        const bool moves = moved > 0.0;
        if (slow(i) || !moves) {
            if (p.length <= 0.0) w.dwell(CommandKind::draw, p.seconds, true);
            else if (!moves) {
                w.dropped_move(p.to, p.seconds, p.length / p.seconds);
                segments.push_back({p.from, p.to, p.length, p.length / p.seconds});
                ++r.motion_segments;
            } else {
                const double off = w.creep(p.to, p.seconds, moved, floor_feed(i), p.speeding_up);
                ++r.firmware_floor_lines;
                r.firmware_timing_error_s = std::max(r.firmware_timing_error_s, off);
                segments.push_back({p.from, p.to, p.length, floor_feed(i)});
                ++r.motion_segments;
            }
            ++i;
            continue;
        }
        std::size_t end = i;
        run.clear();
        block_of.clear();
        // The run starts with a chord that moves. A later chord of no whole step is dropped by the
        // firmware: its time goes to the next block that moves (at the end, to the one before).
        double pending_s = 0.0;
        while (end < pieces.size() && !slow(end)) {
            const Piece& q = pieces[end];
            FirmwareBlock b = blocks[end++];
            if (b.length > 0.0) {
                b.target_s = q.seconds + pending_s;
                pending_s = 0.0;
                run.push_back(b);
            } else {
                pending_s += q.seconds;
            }
            block_of.push_back(run.size() - 1);
        }
        run.back().target_s += pending_s;
        // Time the G4s before did not spend (whole milliseconds) or lines the firmware dropped:
        // the run's first block takes it up.
        const double carry = std::max(w.take_dwell_carry(), -0.5 * run.front().target_s);
        run.front().target_s += carry;
        r.firmware_lag_s += match_firmware_feeds(run, lim, min_feed);
        for (std::size_t k = 0; i + k < end; ++k) {
            const Piece& q = pieces[i + k];
            // Lines the firmware drops still carry a feed: the one of the block they belong to.
            w.feed_move(q.to, q.seconds + (k == 0 ? carry : 0.0), run[block_of[k]].feed);
            segments.push_back({q.from, q.to, q.length, q.length / q.seconds});
            ++r.motion_segments;
        }
        i = end;
    }
}

void emit_draw(GcodeWriter& w, const PlacedGesture& g, const MachineProfile& m, double phase_duration, ProgramReport& r,
               std::vector<Segment>& segments) {
    const auto& s = g.samples;
    std::vector<Piece> pieces;
    pieces.reserve(s.size() / 4 + 4);
    // The written endpoints are rounded to µm: keep that rounding inside the tolerance.
    const double tol = std::max(m.gcode.chord_tolerance - 0.75 * kCoordStep, 0.25 * m.gcode.chord_tolerance);
    const double tol2 = tol * tol;
    const double accel = m.firmware_acceleration();
    const double max_len = m.gcode.max_segment;
    const double speed_tol = m.gcode.speed_tolerance;
    const double min_span_s = m.gcode.min_segment_s;
    const double step_mm = m.actuators[0].steps_per_unit > 0.0 ? 1.0 / m.actuators[0].steps_per_unit : 0.0125;
    const double min_speed_split_len = 2.0 * step_mm;
    std::vector<double> speed(s.size());
    for (std::size_t k = 0; k < s.size(); ++k) speed[k] = std::sqrt(dot(s[k].velocity, s[k].velocity));
    const FirmwareLimits lim = firmware_limits(m);
    std::size_t cur = 0;
    double v_prev = 0.0;  // the pen comes down at rest
    double t_cur = 0.0;
    Vec2 p_cur = w.at;
    // A candidate end j is feasible when the samples in between lie within tol of the chord and the
    // chord is not longer than max_segment (a single step is always feasible).
    Vec2 u_prev{};  // direction of the previous G1 (zero after a stop)
    const double jd = m.gcode.junction_deviation;
    // A candidate end j is feasible when the samples in between lie within tol of the chord, the
    // chord is not longer than max_segment, and the firmware's junction speed with the previous G1
    // (v_j² = a·δ·sin(θ/2)/(1 − sin(θ/2))) does not force it below the feeds on either side.
    // A single step is always feasible.
    auto feasible = [&](std::size_t j) {
        if (j == cur + 1) return true;
        const Vec2 pj = rounded(s[j].position);
        const double len = fast_distance(p_cur, pj);
        if (len > max_len) return false;
        if (chord_deviation2(s, cur, j, p_cur, pj, tol2) > tol2) return false;
        const double span_s = s[j].t - t_cur;
        // Creeping slower than the firmware's step-rate floor: it will be one dwell and one G1 at
        // the floor anyway (GcodeWriter::creep), so the speed within is not split further.
        const double floor_v = len > 0.0 ? firmware_floor_speed(lim, {(pj.x - p_cur.x) / len, (pj.y - p_cur.y) / len, 0.0}) : 0.0;
        const bool creeping = floor_v > 0.0 && std::all_of(speed.begin() + static_cast<std::ptrdiff_t>(cur) + 1,
                                                           speed.begin() + static_cast<std::ptrdiff_t>(j) + 1,
                                                           [&](double v) { return v < floor_v; });
        if (!creeping && span_s > min_span_s && len > min_speed_split_len) {
            // The planned speed stays within the tolerance of the chord's mean speed. (Creeping
            // over less than two steps is not split: the firmware would drop such lines or run
            // out of lines to plan.)
            const double mean = len / span_s, allowed = speed_tol * mean;
            for (std::size_t k = cur + 1; k <= j; ++k)
                if (std::abs(speed[k] - mean) > allowed) return false;
        }
        if (len > 0.0 && (u_prev.x != 0.0 || u_prev.y != 0.0)) {
            const double dt = s[j].t - t_cur;
            const double v = dt > 0.0 ? len / dt : 0.0;
            const double cos_theta = -dot(u_prev, (pj - p_cur) / len);
            if (cos_theta > -0.999999) {
                const double sn = std::sqrt(std::max(0.0, 0.5 * (1.0 - cos_theta)));
                const double vj2 = sn < 1.0 ? accel * jd * sn / (1.0 - sn) : 1e300;
                const double vmin = std::min(v, v_prev);
                if (vj2 < vmin * vmin) return false;
            }
        }
        return true;
    };
    while (cur + 1 < s.size()) {
        const std::size_t last = std::min(s.size() - 1, cur + kMaxSpan);
        // Galloping search for the longest feasible chord: double the span, then bisect.
        std::size_t lo = cur + 1, step = 1;
        while (lo < last) {
            const std::size_t probe = std::min(last, lo + step);
            if (!feasible(probe)) {
                std::size_t hi = probe;  // infeasible
                while (hi - lo > 1) {
                    const std::size_t mid = lo + (hi - lo) / 2;
                    (feasible(mid) ? lo : hi) = mid;
                }
                break;
            }
            lo = probe;
            step *= 2;
        }
        // Reachable speed change |v² − v_prev²| ≤ 2aL: the longest chord that satisfies it.
        std::size_t j = lo;
        for (std::size_t c = lo; c > cur; --c) {
            const double len = fast_distance(p_cur, rounded(s[c].position));
            const double dt = s[c].t - t_cur;
            const double v = dt > 0.0 ? len / dt : 0.0;
            if (std::abs(v * v - v_prev * v_prev) <= 2.0 * accel * len + 1e-12) {
                j = c;
                break;
            }
            if (c == cur + 1) ++r.accel_limited;
        }
        const Vec2 pj = rounded(s[j].position);
        const double dev = std::max(std::sqrt(chord_deviation2(s, cur, j, p_cur, pj, 1e300)), fast_distance(pj, s[j].position));
        const double len = fast_distance(p_cur, pj);
        const double dt = s[j].t - t_cur;
        if (dt > 0.0) {
            pieces.push_back({p_cur, pj, len, dt, speed[j] > speed[cur]});
            if (len <= 0.0) {
                v_prev = 0.0;
                u_prev = {};
            } else {
                v_prev = len / dt;
                u_prev = (pj - p_cur) / len;
            }
        }
        r.chord_error_mm = std::max(r.chord_error_mm, dev);
        p_cur = pj;
        t_cur = s[j].t;
        cur = j;
    }
    emit_pieces(w, pieces, lim, r, segments);
    // What the plan still holds, and time owed from lines the firmware drops or ran faster, is
    // spent here, before the pen lifts (the pen's own dwells never take it).
    w.dwell(CommandKind::draw, std::max(0.0, phase_duration - t_cur));
}

/// Counts where the firmware would not run the planned feeds: junction speed below the feeds on
/// both sides, and speeds it could not stop from within its look-ahead.
void check_firmware_limits(const std::vector<Segment>& seg, const MachineProfile& m, ProgramReport& r) {
    const double accel = m.firmware_acceleration();
    for (std::size_t i = 1; i < seg.size(); ++i) {
        if (seg[i].from != seg[i - 1].to) continue;  // a dwell or pen lift in between: a stop anyway
        const Vec2 u1 = (seg[i - 1].to - seg[i - 1].from) / seg[i - 1].length;
        const Vec2 u2 = (seg[i].to - seg[i].from) / seg[i].length;
        const double cos_theta = -dot(u1, u2);
        const double v = std::min(seg[i - 1].speed, seg[i].speed);
        if (cos_theta < -0.999999) continue;  // straight on: no junction limit
        double vj = 0.0;
        if (cos_theta <= 0.999999) {
            const double s = std::sqrt(0.5 * (1.0 - cos_theta));
            vj = std::sqrt(accel * m.gcode.junction_deviation * s / (1.0 - s));
        }
        if (vj < v * (1.0 - 1e-9)) ++r.junction_limited;
    }
    // Look-ahead: from each block's speed the firmware must be able to stop within the blocks it holds.
    const std::size_t blocks = static_cast<std::size_t>(m.gcode.planner_blocks);
    double window = 0.0;
    for (std::size_t i = 0, j = 0; i < seg.size(); ++i) {
        while (j < seg.size() && j < i + blocks) window += seg[j++].length;
        if (seg[i].speed * seg[i].speed > 2.0 * accel * window * (1.0 + 1e-9)) ++r.lookahead_limited;
        window -= seg[i].length;
    }
}

}  // namespace

Program emit_gcode(Timeline& tl, const MachineProfile& m, ProgramReport& r) {
    Program p;
    p.dialect = m.dialect;
    std::size_t samples = 0;
    for (const PlacedGesture& g : tl.gestures) samples += g.samples.size();
    p.commands.reserve(64 + tl.phases.size() * 2 + samples / 4);
    GcodeWriter w(m, p);
    w.at = rounded(m.home);
    r.chord_tolerance_mm = m.gcode.chord_tolerance;
    {
        char head[80];
        std::snprintf(head, sizeof head, "; ductus %s (%s): %zu gestures, k*=%.4g", m.name.substr(0, 24).c_str(),
                      std::string(to_string(m.dialect)).c_str(), tl.gestures.size(), tl.scaling.k);
        w.line(CommandKind::setup, head, 0.0);
        w.line(CommandKind::setup, "G21", 0.0);
        w.line(CommandKind::setup, "G90", 0.0);
        if (m.dialect == Dialect::grbl) w.line(CommandKind::setup, "G94", 0.0);
    }
    std::vector<Segment> segments;
    segments.reserve(tl.phases.size() * 16);
    for (const Phase& ph : tl.phases) {
        w.gesture = ph.gesture;
        const double settle_up = ph.duration - ph.z_time;
        switch (ph.kind) {
            case PhaseKind::pen_up: w.pen(false, ph.z_time, settle_up); break;
            case PhaseKind::pen_down: w.pen(true, ph.z_time, settle_up); break;
            case PhaseKind::travel: w.rapid(ph.to, ph.duration, std::max(kMinFeed, round_to(ph.travel.v_peak * 60.0, 0.01))); break;
            case PhaseKind::draw:
                emit_draw(w, tl.gestures[ph.gesture], m, ph.duration, r, segments);
                release_gesture(tl, ph.gesture);
                break;
            case PhaseKind::pause:
                // GRBL finishes what it holds, then holds (Hold:0) until cycle start '~'; Marlin waits for the user.
                p.pauses.push_back(pause_record(tl, ph, p.commands.size()));
                w.line(CommandKind::pause, "M0", 0.0);
                break;
            case PhaseKind::wait: w.dwell(CommandKind::dwell, ph.duration, true); break;
        }
    }
    w.line(CommandKind::footer, m.dialect == Dialect::marlin ? "M400" : "M2", 0.0);
    check_firmware_limits(segments, m, r);
    return p;
}

}  // namespace ductus::motion::detail
