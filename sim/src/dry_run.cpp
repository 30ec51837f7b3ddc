#include "ductus/sim/dry_run.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <optional>
#include <unordered_map>

#include "ductus/firmware_link/gcode_state.hpp"
#include "ductus/motion/firmware_model.hpp"
#include "ductus/planner/errors.hpp"
#include "ductus/sim/grbl_planner.hpp"
#include "ductus/sim/loopback.hpp"
#include "ductus/sim/machine_config.hpp"

namespace ductus::sim {
namespace {

// hypot() is exact but slow; these lengths need no protection from overflow.
inline double len(Vec2 v) { return std::sqrt(v.x * v.x + v.y * v.y); }
inline double dist(Vec2 a, Vec2 b) { return len(a - b); }

// One planned piece of motion on the program clock.
struct Piece {
    double t0 = 0.0, t1 = 0.0;
    Vec2 p0, p1;
    bool pen = false;
    bool firmware = false;         ///< a G-code block: follows `block`'s trapezoid (3-D length)
    motion::FirmwareBlock block;
};

// Position along a piece at time t (trapezoid or constant speed) and speed there.
void piece_state(const Piece& pc, double t, Vec2& p, double& v) {
    const double L = dist(pc.p0, pc.p1);
    const double T = pc.t1 - pc.t0;
    if (L <= 0.0 || T <= 0.0) {
        p = pc.p0;
        v = 0.0;
        return;
    }
    const double tau = std::clamp(t - pc.t0, 0.0, T);
    double s = 0.0;
    if (pc.firmware) {
        s = pc.block.distance_at(tau, &v) * L / pc.block.length;  // the block's length may include Z
        v *= L / pc.block.length;
    } else {
        v = L / T;
        s = v * tau;
    }
    const Vec2 u = (pc.p1 - pc.p0) / L;
    p = pc.p0 + u * std::min(s, L);
}

Trajectory sample_pieces(const std::vector<Piece>& pieces, double rate_hz) {
    Trajectory out;
    if (pieces.empty()) return out;
    const double end = pieces.back().t1;
    std::size_t k = 0;
    std::uint32_t segment = 0;
    bool prev_pen = false;
    const auto n = static_cast<std::size_t>(std::floor(end * rate_hz + 1e-9));
    for (std::size_t i = 0; i <= n; ++i) {
        const double t = static_cast<double>(i) / rate_hz;
        while (k + 1 < pieces.size() && pieces[k].t1 <= t) ++k;
        const Piece& pc = pieces[k];
        Vec2 p;
        double v = 0.0;
        piece_state(pc, t, p, v);
        const double L = dist(pc.p0, pc.p1);
        const Vec2 dir = L > 0.0 ? (pc.p1 - pc.p0) / L : Vec2{};
        if (pc.pen && !prev_pen) ++segment;
        prev_pen = pc.pen;
        out.samples.push_back({t, p, pc.pen, dir * v, segment});
    }
    return out;
}

// What one G-code line asks for, as far as the timing of a run goes.
struct GcodeLine {
    std::optional<double> x, y, z, feed, s_word;
    double dwell_s = 0.0;
    std::optional<int> motion_mode;  ///< 0 (G0) or 1 (G1)
    std::optional<bool> absolute, inches, spindle_on;
    bool dwell = false;
    bool other_code = false;  ///< a G or M code not modelled here: the firmware synchronises on it
    [[nodiscard]] bool has_axis() const { return x || y || z; }
};

GcodeLine read_gcode_line(std::string_view text) {
    GcodeLine l;
    for (const link::GcodeWord& w : link::gcode_words(text)) {
        switch (w.letter) {
        case 'G':
            if (w.value == 0 || w.value == 1) l.motion_mode = static_cast<int>(w.value);
            else if (w.value == 4) l.dwell = true;
            else if (w.value == 90 || w.value == 91) l.absolute = w.value == 90;
            else if (w.value == 20 || w.value == 21) l.inches = w.value == 20;
            else l.other_code = true;
            break;
        case 'M':
            if (w.value == 3 || w.value == 4 || w.value == 5) l.spindle_on = w.value != 5;
            else l.other_code = true;
            break;
        case 'X': l.x = w.value; break;
        case 'Y': l.y = w.value; break;
        case 'Z': l.z = w.value; break;
        case 'F': l.feed = w.value; break;
        case 'S': l.s_word = w.value; break;
        case 'P': l.dwell_s = w.value; break;
        default: break;
        }
    }
    return l;
}

// The firmware plans every run of moves between synchronising commands (dwells, pen/spindle
// changes, program end) from rest to rest: recompute it with the same model the compiler uses.
std::vector<Piece> gcode_pieces(std::string_view text, const motion::MachineProfile& m) {
    const SimGrblOptions g = grbl_options_for(m);
    motion::FirmwareLimits lim;
    const Axes rate = g.settings.max_rate_mm_min();
    lim.acceleration = g.settings.acceleration_mm_s2();
    for (std::size_t i = 0; i < 3; ++i) lim.max_rate[i] = rate[i] / 60.0;
    lim.junction_deviation = g.settings.junction_deviation();
    lim.lookahead_blocks = GrblPlanner::kCapacity;
    lim.steps_per_mm = g.settings.steps_per_mm();
    lim.min_step_rate = g.min_step_rate;
    std::vector<Piece> pieces;
    std::vector<Piece> run;
    std::vector<motion::FirmwareBlock> blocks;
    double t = 0.0;
    auto flush = [&] {
        motion::plan_firmware_run(blocks, lim);
        for (std::size_t k = 0; k < run.size(); ++k) {
            run[k].block = blocks[k];
            run[k].t0 = t;
            run[k].t1 = t += blocks[k].duration;
            pieces.push_back(run[k]);
        }
        run.clear();
        blocks.clear();
    };
    double x = g.start_position[0], y = g.start_position[1], z = g.start_position[2], feed = 0.0, spindle_s = 0.0;
    bool spindle_on = false, absolute = true, inches = false;
    int motion = 0;
    auto pen = [&] {
        if (g.pen == PenSource::ZAxis) return z < g.pen_z_threshold;
        return spindle_on && spindle_s >= g.pen_spindle_threshold;
    };
    bool moved = true;  // since the last dwell (which pays the start latency)
    std::size_t start = 0;
    while (start < text.size()) {
        std::size_t end = text.find('\n', start);
        if (end == std::string_view::npos) end = text.size();
        const GcodeLine l = read_gcode_line(text.substr(start, end - start));
        start = end + 1;
        if (l.inches) inches = *l.inches;
        if (l.absolute) absolute = *l.absolute;
        const double unit = inches ? 25.4 : 1.0;
        if (l.feed) feed = *l.feed * unit;
        // Spindle (pen) changes synchronise: the planner runs empty first.
        if (l.s_word || l.spindle_on || l.dwell || l.other_code) flush();
        if (l.s_word) spindle_s = *l.s_word;
        if (l.spindle_on) spindle_on = *l.spindle_on;
        if (l.motion_mode) motion = *l.motion_mode;
        if (l.dwell) {
            const double d = motion::firmware_dwell_s(m.gcode, l.dwell_s, moved);  // as the firmware runs it
            moved = false;
            pieces.push_back({t, t + d, {x, y}, {x, y}, pen(), false, {}});
            t += d;
            continue;
        }
        if (!l.has_axis()) continue;
        auto target = [&](const std::optional<double>& word, double now) {
            if (!word) return now;
            return absolute ? *word * unit : now + *word * unit;
        };
        const double nx = target(l.x, x), ny = target(l.y, y), nz = target(l.z, z);
        motion::FirmwareBlock b = motion::firmware_block({x, y, z}, {nx, ny, nz}, lim);
        if (b.length > 0.0) {  // a line of no steps is dropped by the firmware
            b.feed = motion == 0 ? 1e300 : feed / 60.0;  // G0 runs at the axes' rates
            if (b.feed <= 0.0) continue;                  // GRBL refuses G1 without a feed (error:22)
            Piece pc{t, t, {x, y}, {nx, ny}, false, true, {}};
            moved = true;
            x = nx, y = ny, z = nz;
            pc.pen = pen();
            run.push_back(pc);
            blocks.push_back(b);
        }
    }
    flush();
    return pieces;
}

std::vector<Piece> ebb_pieces(std::string_view text, const motion::MachineProfile& m) {
    const double spm = ebb_options_for(m).steps_per_mm;
    std::vector<Piece> pieces;
    double t = 0.0;
    double m1 = 0.0, m2 = 0.0;
    bool pen = false;
    auto xy = [&] { return Vec2{(m1 + m2) / 2.0 / spm, (m1 - m2) / 2.0 / spm}; };
    std::size_t start = 0;
    while (start < text.size()) {
        std::size_t end = text.find_first_of("\r\n", start);
        if (end == std::string_view::npos) end = text.size();
        const std::string line(text.substr(start, end - start));
        start = end + 1;
        if (line.empty()) continue;
        std::vector<double> f;
        std::size_t p = line.find(',');
        const std::string name = line.substr(0, p);
        while (p != std::string::npos) {
            const std::size_t q = line.find(',', p + 1);
            f.push_back(std::strtod(line.substr(p + 1, q == std::string::npos ? std::string::npos : q - p - 1).c_str(), nullptr));
            p = q;
        }
        if ((name == "SM" || name == "sm") && f.size() >= 2) {
            const double d = f[0] / 1000.0;
            const Vec2 a = xy();
            m1 += f[1];
            m2 += f.size() > 2 ? f[2] : 0.0;
            pieces.push_back({t, t + d, a, xy(), pen, false, {}});
            t += d;
        } else if ((name == "SP" || name == "sp") && !f.empty()) {
            pen = f[0] == 0.0;
            const double d = f.size() > 1 ? f[1] / 1000.0 : 0.0;
            pieces.push_back({t, t + d, xy(), xy(), pen, false, {}});
            t += d;
        } else if ((name == "LM" || name == "lm") && f.size() >= 6) {
            // Duration from the same tick integration the board does (constant-acceleration chord).
            SimEbb probe;
            probe.receive(line + "\r");
            probe.run_until_idle(1e6);
            double d = 0.0;
            for (const auto& o : probe.fifo_occupancy())
                if (o.blocks == 0) d = o.t;
            const Vec2 a = xy();
            m1 += f[1];
            m2 += f[4];
            pieces.push_back({t, t + d, a, xy(), pen, false, {}});
            t += d;
        }
    }
    return pieces;
}

// Speed of a trajectory at time t by linear interpolation (0 outside).
class SpeedLookup {
public:
    explicit SpeedLookup(const Trajectory& tr) : tr_(tr) {
        speed_.reserve(tr.samples.size());
        for (const Sample& s : tr.samples) speed_.push_back(len(s.velocity));
    }
    double at(double t) {
        const auto& s = tr_.samples;
        if (s.empty() || t < s.front().t || t > s.back().t) return 0.0;
        while (i_ + 1 < s.size() && s[i_ + 1].t < t) ++i_;
        while (i_ > 0 && s[i_].t > t) --i_;
        if (i_ + 1 >= s.size()) return speed_[i_];
        const double a = speed_[i_], b = speed_[i_ + 1];
        const double span = s[i_ + 1].t - s[i_].t;
        const double w = span > 0.0 ? (t - s[i_].t) / span : 0.0;
        return a + (b - a) * std::clamp(w, 0.0, 1.0);
    }

private:
    const Trajectory& tr_;
    std::vector<double> speed_;
    std::size_t i_ = 0;
};

double point_segment_distance(Vec2 p, Vec2 a, Vec2 b) {
    const Vec2 ab = b - a;
    const double L2 = dot(ab, ab);
    const double w = L2 > 0.0 ? std::clamp(dot(p - a, ab) / L2, 0.0, 1.0) : 0.0;
    return dist(p, a + ab * w);
}

}  // namespace

Trajectory planned_from_program(std::string_view text, ProgramKind kind, const motion::MachineProfile& m, double rate_hz) {
    const std::vector<Piece> pieces = kind == ProgramKind::gcode ? gcode_pieces(text, m) : ebb_pieces(text, m);
    return sample_pieces(pieces, rate_hz);
}

Fidelity compare(const Trajectory& planned, const Trajectory& executed, double grid_hz) {
    Fidelity f;
    if (planned.empty() || executed.empty()) return f;
    f.planned_duration_s = planned.end_time() - planned.start_time();
    f.duration_s = executed.end_time() - executed.start_time();
    f.duration_ratio = f.planned_duration_s > 0.0 ? f.duration_s / f.planned_duration_s : 0.0;
    const double t0 = std::min(planned.start_time(), executed.start_time());
    const double t1 = std::max(planned.end_time(), executed.end_time());
    {
        SpeedLookup vp(planned), ve(executed);
        double num = 0.0, den = 0.0;
        for (const double t : time_grid(t0, t1, grid_hz)) {
            const double a = vp.at(t), b = ve.at(t);
            num += (b - a) * (b - a);
            den += a * a;
        }
        f.speed_error = den > 0.0 ? std::sqrt(num / den) : 0.0;
    }
    {
        const double k = f.duration_ratio > 0.0 ? f.duration_ratio : 1.0;
        SpeedLookup vp(planned), ve(executed);
        double num = 0.0, den = 0.0;
        for (const double t : time_grid(planned.start_time(), planned.end_time(), grid_hz)) {
            const double a = vp.at(t);
            const double b = k * ve.at(executed.start_time() + k * (t - planned.start_time()));
            num += (b - a) * (b - a);
            den += a * a;
        }
        f.shape_error = den > 0.0 ? std::sqrt(num / den) : 0.0;
    }
    // Path deviation: executed pen-down points against the planned pen-down polylines, through a
    // uniform grid of segments (cell 1 mm; a point looks in its cell and the 8 around it, and
    // falls back to every segment when nothing is that close).
    struct Seg { Vec2 a, b; };
    std::vector<Seg> segs;
    const auto& ps = planned.samples;
    for (std::size_t i = 1; i < ps.size(); ++i)
        if (ps[i].pen_down && ps[i - 1].pen_down && ps[i].segment == ps[i - 1].segment)
            segs.push_back({ps[i - 1].position, ps[i].position});
    if (segs.empty()) return f;
    constexpr double kCell = 1.0;
    auto key = [](long long cx, long long cy) { return (cx << 32) ^ (cy & 0xffffffffLL); };
    std::unordered_map<long long, std::vector<std::size_t>> grid;
    for (std::size_t i = 0; i < segs.size(); ++i) {
        const auto x0 = static_cast<long long>(std::floor(std::min(segs[i].a.x, segs[i].b.x) / kCell));
        const auto x1 = static_cast<long long>(std::floor(std::max(segs[i].a.x, segs[i].b.x) / kCell));
        const auto y0 = static_cast<long long>(std::floor(std::min(segs[i].a.y, segs[i].b.y) / kCell));
        const auto y1 = static_cast<long long>(std::floor(std::max(segs[i].a.y, segs[i].b.y) / kCell));
        for (long long cx = x0; cx <= x1; ++cx)
            for (long long cy = y0; cy <= y1; ++cy) grid[key(cx, cy)].push_back(i);
    }
    double worst = 0.0, sum2 = 0.0;
    std::size_t count = 0;
    for (const Sample& s : executed.samples) {
        if (!s.pen_down) continue;
        const auto cx = static_cast<long long>(std::floor(s.position.x / kCell));
        const auto cy = static_cast<long long>(std::floor(s.position.y / kCell));
        double best = 1e300;
        for (long long dx = -1; dx <= 1; ++dx)
            for (long long dy = -1; dy <= 1; ++dy) {
                const auto it = grid.find(key(cx + dx, cy + dy));
                if (it == grid.end()) continue;
                for (std::size_t i : it->second) best = std::min(best, point_segment_distance(s.position, segs[i].a, segs[i].b));
            }
        if (best > kCell)
            for (const Seg& sg : segs) best = std::min(best, point_segment_distance(s.position, sg.a, sg.b));
        worst = std::max(worst, best);
        sum2 += best * best;
        ++count;
    }
    f.path_deviation_mm = worst;
    f.path_deviation_rms_mm = count > 0 ? std::sqrt(sum2 / static_cast<double>(count)) : 0.0;
    return f;
}

namespace {

Trajectory executed_from_log(const MotionLog& log, double t0, double t_end) {
    Trajectory tr;
    std::uint32_t segment = 0;
    bool prev_pen = false;
    const auto& s = log.samples;
    for (std::size_t i = 0; i < s.size(); ++i) {
        if (s[i].t < t0 - 1e-9 || s[i].t > t_end + 1e-9) continue;
        Vec2 dir{};
        const std::size_t a = i > 0 ? i - 1 : i, b = i + 1 < s.size() ? i + 1 : i;
        const Vec2 d{s[b].x - s[a].x, s[b].y - s[a].y};
        if (len(d) > 0.0) dir = d / len(d);
        if (s[i].pen && !prev_pen) ++segment;
        prev_pen = s[i].pen;
        tr.samples.push_back({s[i].t - t0, {s[i].x, s[i].y}, s[i].pen, dir * s[i].speed, segment});
    }
    return tr;
}

std::vector<std::string> split_lines(std::string_view text, const char* seps) {
    std::vector<std::string> out;
    std::size_t start = 0;
    while (start < text.size()) {
        std::size_t end = text.find_first_of(seps, start);
        if (end == std::string_view::npos) end = text.size();
        std::string l(text.substr(start, end - start));
        if (!l.empty()) out.push_back(std::move(l));
        start = end + 1;
    }
    return out;
}

}  // namespace

DryRunResult dry_run(std::string_view program_text, ProgramKind kind, const motion::MachineProfile& m,
                     const DryRunOptions& options, Trajectory planned) {
    const auto wall0 = std::chrono::steady_clock::now();
    DryRunResult r;
    // EBB programs carry their pauses as "; pause …" comment lines, which the board must not see:
    // the host waits there (here: goes on at once).
    std::string ebb_text;
    if (kind != ProgramKind::gcode) {
        for (const std::string& l : split_lines(program_text, "\r\n")) {
            if (l.front() == ';') {
                if (l.starts_with("; pause")) ++r.pauses;
                continue;
            }
            ebb_text += l + "\n";
        }
    }
    const std::string_view text = kind == ProgramKind::gcode ? program_text : std::string_view(ebb_text);
    if (planned.empty()) planned = planned_from_program(text, kind, m, options.grid_hz);
    double t0 = 0.0, t_end = 0.0;
    const auto sim0 = std::chrono::steady_clock::now();
    if (kind == ProgramKind::gcode) {
        SimGrblOptions go = grbl_options_for(m);
        go.log_rate_hz = options.grid_hz;
        SimGrbl grbl(go);
        Loopback link(grbl, {options.baud});
        while (link.read_line(1.0).find("Grbl") == std::string::npos && link.now() < 5.0) {}
        const std::vector<std::string> lines = split_lines(text, "\n");
        std::deque<std::size_t> in_flight;
        std::size_t used = 0, next = 0, answered = 0;
        const double deadline = link.now() + options.timeout_s;
        while (answered < lines.size() && link.now() < deadline) {
            while (next < lines.size() && used + lines[next].size() + 1 <= 127) {
                link.write(lines[next] + "\n");
                in_flight.push_back(lines[next].size() + 1);
                used += lines[next].size() + 1;
                ++next;
            }
            // Short reads, so that a hold at an M0 is seen at once and gone on from, as a user at
            // the machine would (the pause takes no time on the program clock).
            std::string reply;
            for (const double silent_since = link.now(); reply.empty() && link.now() - silent_since < 60.0;) {
                reply = link.read_line(0.001);
                if (reply.empty() && grbl.state_name() == "Hold:0") {
                    link.write("~");
                    ++r.pauses;
                }
            }
            if (reply.empty()) throw WorkError("dry run: the simulated GRBL stopped answering at line " + std::to_string(answered + 1));
            if (reply == "ok" || reply.rfind("error:", 0) == 0) {
                if (reply != "ok") ++r.errors;
                if (options.progress && answered % 1024 == 0) options.progress(static_cast<double>(answered) / static_cast<double>(lines.size()));
                used -= in_flight.front();
                in_flight.pop_front();
                ++answered;
            } else if (reply.rfind("ALARM:", 0) == 0) {
                ++r.alarms;
                break;
            }
        }
        while (grbl.busy() && link.now() < deadline) link.advance(1.0 / options.grid_hz);
        t_end = link.now();
        if (!grbl.lines().empty()) t0 = grbl.lines().front().t_received;
        r.lines = grbl.lines().size();
        r.bytes_lost = grbl.bytes_lost();
        r.planner_full_fraction = occupancy_fraction_at_least(grbl.planner_occupancy(), 12, t0, t_end);
        r.log = grbl.log();
    } else {
        SimEbbOptions eo = ebb_options_for(m);
        eo.log_rate_hz = options.grid_hz;
        SimEbb ebb(eo);
        Loopback link(ebb, {options.baud});
        const std::vector<std::string> lines = split_lines(text, "\r\n");
        std::size_t next = 0, answered = 0, pending = 0;
        const double deadline = options.timeout_s;
        bool first = true;
        while (answered < lines.size() && link.now() < deadline) {
            while (next < lines.size() && pending < 2) {
                if (first) {
                    t0 = link.now() + (options.baud > 0 ? 10.0 * static_cast<double>(lines[next].size() + 1) / options.baud : 0.0);
                    first = false;
                }
                link.write(lines[next] + "\r");
                ++pending;
                ++next;
            }
            const std::string reply = link.read_line(60.0);
            if (reply.empty()) throw WorkError("dry run: the simulated EBB stopped answering at command " + std::to_string(answered + 1));
            if (reply == "OK" || reply.rfind("!", 0) == 0) {
                if (reply != "OK") ++r.errors;
                if (options.progress && answered % 1024 == 0) options.progress(static_cast<double>(answered) / static_cast<double>(lines.size()));
                --pending;
                ++answered;
            }
        }
        while (ebb.busy() && link.now() < deadline) link.advance(1.0 / options.grid_hz);
        t_end = link.now();
        r.lines = static_cast<std::size_t>(ebb.commands_executed());
        r.log = ebb.log();
    }
    r.sim_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - sim0).count();
    r.executed = executed_from_log(r.log, t0, t_end);
    r.planned = std::move(planned);
    r.fidelity = compare(r.planned, r.executed, options.grid_hz);
    r.real_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
    return r;
}

}  // namespace ductus::sim
