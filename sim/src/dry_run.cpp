#include "ductus/sim/dry_run.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <optional>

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

// Samples every multiple of 1/rate_hz on the pieces' clock, from pieces given in time order
// (each sample from the first piece that ends after it, or the last): the plan streams from the
// program text to the samples without being held.
template <class F>
class PieceSampler {
public:
    PieceSampler(double rate_hz, F& emit) : rate_hz_(rate_hz), emit_(emit) {}
    void add(const Piece& pc) {
        for (;; ++i_) {
            const double t = static_cast<double>(i_) / rate_hz_;
            if (!(t < pc.t1)) break;
            sample(pc, t);
        }
        last_ = pc;
        any_ = true;
    }
    void finish() {
        if (!any_) return;
        const auto n = static_cast<std::size_t>(std::floor(last_.t1 * rate_hz_ + 1e-9));
        for (; i_ <= n; ++i_) sample(last_, static_cast<double>(i_) / rate_hz_);
    }

private:
    void sample(const Piece& pc, double t) {
        Vec2 p;
        double v = 0.0;
        piece_state(pc, t, p, v);
        const double L = dist(pc.p0, pc.p1);
        const Vec2 dir = L > 0.0 ? (pc.p1 - pc.p0) / L : Vec2{};
        if (pc.pen && !prev_pen_) ++segment_;
        prev_pen_ = pc.pen;
        emit_(Sample{t, p, pc.pen, dir * v, segment_});
    }

    double rate_hz_;
    F& emit_;
    std::size_t i_ = 0;
    Piece last_;
    bool any_ = false;
    std::uint32_t segment_ = 0;
    bool prev_pen_ = false;
};

// Calls f(line) for each line of `text` separated by any of `seps`, empty ones skipped.
template <class F>
void for_each_line(std::string_view text, std::string_view seps, F&& f) {
    std::size_t start = 0;
    while (start < text.size()) {
        std::size_t end = text.find_first_of(seps, start);
        if (end == std::string_view::npos) end = text.size();
        if (end > start) f(text.substr(start, end - start));
        start = end + 1;
    }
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
template <class Emit>
void gcode_pieces(std::string_view text, const motion::MachineProfile& m, Emit&& emit) {
    const SimGrblOptions g = grbl_options_for(m);
    motion::FirmwareLimits lim;
    const Axes rate = g.settings.max_rate_mm_min();
    lim.acceleration = g.settings.acceleration_mm_s2();
    for (std::size_t i = 0; i < 3; ++i) lim.max_rate[i] = rate[i] / 60.0;
    lim.junction_deviation = g.settings.junction_deviation();
    lim.lookahead_blocks = GrblPlanner::kCapacity;
    lim.steps_per_mm = g.settings.steps_per_mm();
    lim.min_step_rate = g.min_step_rate;
    std::vector<Piece> run;
    std::vector<motion::FirmwareBlock> blocks;
    double t = 0.0;
    auto flush = [&] {
        motion::plan_firmware_run(blocks, lim);
        for (std::size_t k = 0; k < run.size(); ++k) {
            run[k].block = blocks[k];
            run[k].t0 = t;
            run[k].t1 = t += blocks[k].duration;
            emit(run[k]);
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
            emit(Piece{t, t + d, {x, y}, {x, y}, pen(), false, {}});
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
}

template <class Emit>
void ebb_pieces(std::string_view text, const motion::MachineProfile& m, Emit&& emit) {
    const double spm = ebb_options_for(m).steps_per_mm;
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
            emit(Piece{t, t + d, a, xy(), pen, false, {}});
            t += d;
        } else if ((name == "SP" || name == "sp") && !f.empty()) {
            pen = f[0] == 0.0;
            const double d = f.size() > 1 ? f[1] / 1000.0 : 0.0;
            emit(Piece{t, t + d, xy(), xy(), pen, false, {}});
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
            emit(Piece{t, t + d, a, xy(), pen, false, {}});
            t += d;
        }
    }
}

// The program's planned timeline, sampled at rate_hz: emit(sample) for each, in order.
template <class F>
void sample_program(std::string_view text, ProgramKind kind, const motion::MachineProfile& m, double rate_hz, F&& emit) {
    PieceSampler<F> sampler(rate_hz, emit);
    auto add = [&](const Piece& pc) { sampler.add(pc); };
    if (kind == ProgramKind::gcode) gcode_pieces(text, m, add);
    else ebb_pieces(text, m, add);
    sampler.finish();
}

}  // namespace

Trajectory planned_from_program(std::string_view text, ProgramKind kind, const motion::MachineProfile& m, double rate_hz) {
    Trajectory out;
    sample_program(text, kind, m, rate_hz, [&](const Sample& s) { out.samples.push_back(s); });
    return out;
}

namespace {

// The simulator's log as executed samples on the program clock, as it streams: samples before
// the program's start t0 (known once the device has read the first line) are held until then, and
// each sample's direction needs the next one, so it is passed on when that arrives. (Every sample
// is taken before the run's end, so none is cut there.)
class ExecutedStream {
public:
    explicit ExecutedStream(FidelityMeter& meter) : meter_(meter) {}

    void add(const LogSample& s) {
        ++count_;
        last_t_ = s.t;
        if (!t0_) {
            early_.push_back(s);
            return;
        }
        step(s);
    }
    /// The program's start; the samples held so far go through.
    void start(double t0) {
        if (t0_) return;
        t0_ = t0;
        for (const LogSample& s : early_) step(s);
        early_.clear();
        early_.shrink_to_fit();
    }
    void finish() {
        start(0.0);
        if (cur_) emit(*cur_, *cur_);
        cur_.reset();
    }
    [[nodiscard]] std::size_t count() const { return count_; }
    [[nodiscard]] double last_t() const { return last_t_; }

private:
    void step(const LogSample& next) {
        if (cur_) emit(*cur_, next);
        prev_ = cur_;
        cur_ = next;
    }
    void emit(const LogSample& s, const LogSample& next) {
        if (s.t < *t0_ - 1e-9) return;
        const LogSample& before = prev_ ? *prev_ : s;
        Vec2 dir{};
        const Vec2 d{next.x - before.x, next.y - before.y};
        if (len(d) > 0.0) dir = d / len(d);
        if (s.pen && !prev_pen_) ++segment_;
        prev_pen_ = s.pen;
        meter_.add({s.t - *t0_, {s.x, s.y}, s.pen, dir * s.speed, segment_});
    }

    FidelityMeter& meter_;
    std::optional<double> t0_;
    std::vector<LogSample> early_;
    std::optional<LogSample> prev_, cur_;
    std::uint32_t segment_ = 0;
    bool prev_pen_ = false;
    std::size_t count_ = 0;
    double last_t_ = 0.0;
};

// The non-empty lines of a text one after another, without a list of them.
class LineCursor {
public:
    LineCursor(std::string_view text, std::string_view seps) : text_(text), seps_(seps) { skip(); }
    [[nodiscard]] bool done() const { return pos_ >= text_.size(); }
    /// The current line (call only when !done()).
    [[nodiscard]] std::string_view line() const {
        const std::size_t end = text_.find_first_of(seps_, pos_);
        return text_.substr(pos_, end == std::string_view::npos ? std::string_view::npos : end - pos_);
    }
    void next() {
        pos_ += line().size();
        skip();
    }

private:
    void skip() {
        while (pos_ < text_.size() && seps_.find(text_[pos_]) != std::string_view::npos) ++pos_;
    }
    std::string_view text_, seps_;
    std::size_t pos_ = 0;
};

std::size_t count_lines(std::string_view text, std::string_view seps) {
    std::size_t n = 0;
    for_each_line(text, seps, [&](std::string_view) { ++n; });
    return n;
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
        for_each_line(program_text, "\r\n", [&](std::string_view l) {
            if (l.front() == ';') {
                if (l.starts_with("; pause")) ++r.pauses;
                return;
            }
            ebb_text += l;
            ebb_text += '\n';
        });
    }
    const std::string_view text = kind == ProgramKind::gcode ? program_text : std::string_view(ebb_text);
    // The plan, reduced as it is sampled (recomputed from the program unless given).
    MotionTrace plan;
    auto take_planned = [&](const Sample& s) {
        plan.add(s);
        if (options.on_planned_sample) options.on_planned_sample(s);
    };
    if (planned.empty()) sample_program(text, kind, m, options.grid_hz, take_planned);
    for (const Sample& s : planned.samples) take_planned(s);
    planned = {};
    FidelityMeter meter(std::move(plan), options.grid_hz, options.keep_executed_paths);
    // The simulator's log goes through the meter as it is taken; none of it is held.
    ExecutedStream executed(meter);
    const MotionLog::Sink sink = [&](const LogSample& s) {
        executed.add(s);
        if (options.on_log_sample) options.on_log_sample(s);
    };
    double t0 = 0.0;
    const auto sim0 = std::chrono::steady_clock::now();
    if (kind == ProgramKind::gcode) {
        SimGrblOptions go = grbl_options_for(m);
        go.log_rate_hz = options.grid_hz;
        go.log_sink = sink;
        SimGrbl grbl(go);
        Loopback link(grbl, {options.baud});
        while (link.read_line(1.0).find("Grbl") == std::string::npos && link.now() < 5.0) {}
        const std::size_t total = count_lines(text, "\n");
        LineCursor next(text, "\n");
        std::deque<std::size_t> in_flight;
        std::size_t used = 0, answered = 0;
        // The device's records of the lines it read and of its planner's occupancy grow with the
        // program: they are taken in and cleared every so many lines.
        bool started = false;
        double chunk_from = 0.0, full_s = 0.0;
        auto take_records = [&](double until) {
            if (!started && !grbl.lines().empty()) {
                started = true;
                t0 = grbl.lines().front().t_received;
                executed.start(t0);  // the program's clock starts
            }
            if (!started) return;
            const double from = std::max(chunk_from, t0);
            if (until > from) full_s += occupancy_fraction_at_least(grbl.planner_occupancy(), 12, from, until) * (until - from);
            r.lines += grbl.lines().size();
            grbl.clear_log();  // records the current occupancy again, at `until`
            chunk_from = until;
        };
        const double deadline = link.now() + options.timeout_s;
        while (answered < total && link.now() < deadline) {
            while (!next.done() && used + next.line().size() + 1 <= 127) {
                std::string line(next.line());
                line += '\n';
                link.write(line);
                in_flight.push_back(line.size());
                used += line.size();
                next.next();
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
            if (!started || grbl.lines().size() >= 4096) take_records(grbl.now());
            if (reply == "ok" || reply.rfind("error:", 0) == 0) {
                if (reply != "ok") ++r.errors;
                if (options.progress && answered % 1024 == 0) options.progress(static_cast<double>(answered) / static_cast<double>(total));
                used -= in_flight.front();
                in_flight.pop_front();
                ++answered;
            } else if (reply.rfind("ALARM:", 0) == 0) {
                ++r.alarms;
                break;
            }
        }
        while (grbl.busy() && link.now() < deadline) link.advance(1.0 / options.grid_hz);
        const double t_end = link.now();
        take_records(t_end);
        r.bytes_lost = grbl.bytes_lost();
        r.planner_full_fraction = started && t_end > t0 ? full_s / (t_end - t0) : 0.0;
        executed.start(t0);
    } else {
        SimEbbOptions eo = ebb_options_for(m);
        eo.log_rate_hz = options.grid_hz;
        eo.log_sink = sink;
        SimEbb ebb(eo);
        Loopback link(ebb, {options.baud});
        const std::size_t total = count_lines(text, "\r\n");
        LineCursor next(text, "\r\n");
        std::size_t answered = 0, pending = 0;
        const double deadline = options.timeout_s;
        bool first = true;
        while (answered < total && link.now() < deadline) {
            while (!next.done() && pending < 2) {
                std::string line(next.line());
                line += '\r';
                if (first) {
                    t0 = link.now() + (options.baud > 0 ? 10.0 * static_cast<double>(line.size()) / options.baud : 0.0);
                    first = false;
                    executed.start(t0);
                }
                link.write(line);
                ++pending;
                next.next();
            }
            const std::string reply = link.read_line(60.0);
            if (reply.empty()) throw WorkError("dry run: the simulated EBB stopped answering at command " + std::to_string(answered + 1));
            if (reply == "OK" || reply.rfind("!", 0) == 0) {
                if (reply != "OK") ++r.errors;
                if (options.progress && answered % 1024 == 0) options.progress(static_cast<double>(answered) / static_cast<double>(total));
                --pending;
                ++answered;
            }
        }
        while (ebb.busy() && link.now() < deadline) link.advance(1.0 / options.grid_hz);
        r.lines = static_cast<std::size_t>(ebb.commands_executed());
        executed.start(t0);
    }
    r.sim_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - sim0).count();
    executed.finish();
    r.log_samples = executed.count();
    r.virtual_s = executed.last_t();
    r.start_s = t0;
    r.fidelity = meter.finish();
    r.planned = meter.take_planned();
    r.executed = meter.take_executed();
    r.real_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
    return r;
}

}  // namespace ductus::sim
