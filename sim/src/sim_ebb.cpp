#include "ductus/sim/sim_ebb.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>

namespace ductus::sim {
namespace {

constexpr double kTick = 40e-6;             // the EBB's 25 kHz motion interrupt
constexpr double kTwo31 = 2147483648.0;     // LM rates are steps per tick × 2^31
constexpr double kMaxStepRate = 25000.0;    // steps/s

std::vector<std::string> split_fields(const std::string& line) {
    std::vector<std::string> out;
    std::size_t start = 0;
    for (;;) {
        const std::size_t comma = line.find(',', start);
        out.push_back(line.substr(start, comma == std::string::npos ? std::string::npos : comma - start));
        if (comma == std::string::npos) break;
        start = comma + 1;
    }
    return out;
}

bool parse_int(const std::string& s, std::int64_t& v) {
    std::size_t b = 0;
    while (b < s.size() && s[b] == ' ') ++b;
    std::size_t e = s.size();
    while (e > b && s[e - 1] == ' ') --e;
    if (b < e && s[b] == '+') ++b;
    const auto r = std::from_chars(s.data() + b, s.data() + e, v);
    return r.ec == std::errc() && r.ptr == s.data() + e && e > b;
}

// Ticks after which an LM axis has taken `steps` steps (fractional), or the stall point.
double lm_axis_ticks(double rate, double accel, double steps, double& reached) {
    reached = steps;
    if (steps <= 0.0) return 0.0;
    const double need = steps * kTwo31;
    if (accel == 0.0) {
        if (rate <= 0.0) {
            reached = 0.0;
            return 0.0;
        }
        return need / rate;
    }
    // accumulated(n) = n·rate + accel·n(n−1)/2 = need
    const double qa = 0.5 * accel;
    const double qb = rate - 0.5 * accel;
    const double disc = qb * qb + 4.0 * qa * need;
    if (disc < 0.0) {
        // Decelerates to a stop first: the axis ends where its rate reaches zero.
        const double n0 = std::max(0.0, -rate / accel);
        reached = std::floor((n0 * rate + accel * n0 * (n0 - 1.0) / 2.0) / kTwo31);
        return n0;
    }
    return (-qb + std::sqrt(disc)) / (2.0 * qa);
}

}  // namespace

SimEbb::SimEbb(SimEbbOptions options) : options_(std::move(options)) {
    log_.rate_hz = options_.log_rate_hz;
    log_.sink = options_.log_sink;
    record_occupancy();
}

void SimEbb::power_cycle() {
    const double t = now_;
    const std::uint64_t tick = next_tick_;
    MotionLog log = std::move(log_);
    auto steps = std::move(step_log_);
    auto occ = std::move(occupancy_);
    *this = SimEbb(options_);
    now_ = t;
    next_tick_ = tick;
    log_ = std::move(log);
    step_log_ = std::move(steps);
    occupancy_ = std::move(occ);
}

void SimEbb::receive(std::string_view bytes) {
    for (const char c : bytes) {
        if (c == '\r' || c == '\n') {
            if (!input_.empty()) lines_.push_back(input_);
            input_.clear();
        } else if (input_.size() < 256) {
            input_ += c;
        }
    }
}

std::string SimEbb::take_output() {
    std::string out;
    out.swap(out_);
    return out;
}

bool SimEbb::busy() const { return executing_ || !fifo_.empty() || !lines_.empty(); }

void SimEbb::ok() {
    if (ok_responses_) out_ += "OK\r\n";
}

void SimEbb::error(const std::string& message) {
    ++errors_;
    out_ += "!8 Err: " + message + "\r\n";
}

void SimEbb::record_occupancy() {
    if (!options_.log || !log_.holds()) return;
    const int n = static_cast<int>(fifo_.size()) + (executing_ ? 1 : 0);
    if (!occupancy_.empty() && occupancy_.back().blocks == n) return;
    occupancy_.push_back({now_, n});
}

std::array<double, 2> SimEbb::current_steps() const {
    std::array<double, 2> p{static_cast<double>(position_[0]), static_cast<double>(position_[1])};
    if (!executing_ || current_.kind == Move::Pen) return p;
    const double tau = std::clamp(now_ - move_start_, 0.0, current_.duration);
    for (int i = 0; i < 2; ++i) {
        const double s = static_cast<double>(current_.steps[i]);
        if (s == 0.0) continue;
        double done = 0.0;
        if (current_.kind == Move::SM) {
            done = current_.duration > 0.0 ? std::fabs(s) * tau / current_.duration : std::fabs(s);
        } else {
            const double n = tau / kTick;
            done = (n * current_.rate[i] + current_.accel[i] * n * (n - 1.0) / 2.0) / kTwo31;
        }
        done = std::clamp(done, 0.0, std::fabs(s));
        p[i] += s < 0 ? -done : done;
    }
    return p;
}

std::array<std::int64_t, 2> SimEbb::steps() const {
    const auto p = current_steps();
    // Whole steps taken; the epsilon keeps 399.9999999 (clock rounding) from reading as 399.
    auto whole = [](double v) { return static_cast<std::int64_t>(v < 0 ? -std::floor(-v + 1e-6) : std::floor(v + 1e-6)); };
    return {whole(p[0]), whole(p[1])};
}

std::array<double, 2> SimEbb::position_mm() const {
    const auto p = current_steps();
    return {(p[0] + p[1]) / 2.0 / options_.steps_per_mm, (p[0] - p[1]) / 2.0 / options_.steps_per_mm};
}

void SimEbb::record_sample() {
    const auto p = current_steps();
    const auto mm = position_mm();
    double speed = 0.0;
    if (executing_ && current_.kind != Move::Pen && current_.duration > 0.0) {
        std::array<double, 2> v{};
        for (int i = 0; i < 2; ++i) {
            const double s = static_cast<double>(current_.steps[i]);
            if (current_.kind == Move::SM) {
                v[i] = s / current_.duration;
            } else {
                const double n = (now_ - move_start_) / kTick;
                const double rate = current_.rate[i] + current_.accel[i] * n;
                const double done = (n * current_.rate[i] + current_.accel[i] * n * (n - 1.0) / 2.0) / kTwo31;
                v[i] = done >= std::fabs(s) ? 0.0 : std::copysign(rate / kTwo31 / kTick, s);
            }
        }
        speed = std::hypot((v[0] + v[1]) / 2.0, (v[0] - v[1]) / 2.0) / options_.steps_per_mm;
    }
    log_.add({now_, mm[0], mm[1], 0.0, !pen_up_, speed});
    if (log_.holds()) step_log_.push_back({now_, p[0], p[1], !pen_up_});
}

double SimEbb::lm_duration(const Move& m) {
    double ticks = 0.0;
    for (int i = 0; i < 2; ++i) {
        double reached = 0.0;
        ticks = std::max(ticks, lm_axis_ticks(m.rate[i], m.accel[i], std::fabs(static_cast<double>(m.steps[i])), reached));
    }
    return std::ceil(ticks - 1e-9) * kTick;
}

void SimEbb::start_next_move() {
    if (executing_ || fifo_.empty()) return;
    current_ = fifo_.front();
    fifo_.pop_front();
    executing_ = true;
    if (last_motion_end_ >= 0.0 && now_ > last_motion_end_ + 1e-12) starved_s_ += now_ - last_motion_end_;
    move_start_ = now_;
    if (current_.kind == Move::Pen) pen_up_ = current_.pen_value != 0;
    record_occupancy();
}

void SimEbb::finish_move() {
    if (current_.kind != Move::Pen) {
        position_[0] += current_.steps[0];
        position_[1] += current_.steps[1];
    }
    executing_ = false;
    last_motion_end_ = now_;
    record_occupancy();
}

void SimEbb::advance_to(double t, bool stop_on_output) {
    const double tick = 1.0 / options_.log_rate_hz;
    const std::size_t before = out_.size();
    for (;;) {
        process();
        if (stop_on_output && out_.size() > before) return;
        const double next_tick = static_cast<double>(next_tick_) * tick;
        if (options_.log && now_ >= next_tick - 1e-12) {
            record_sample();
            ++next_tick_;
            continue;
        }
        if (now_ >= t) return;
        double target = t;
        if (options_.log) target = std::min(target, next_tick);
        if (executing_) {
            const double end = move_start_ + current_.duration;
            if (end <= target) {
                now_ = std::max(now_, end);
                finish_move();
                start_next_move();
                continue;
            }
        }
        now_ = target;
    }
}

// The command parser: one line at a time, in order; a motion command waits for FIFO room.
void SimEbb::process() {
    while (!lines_.empty()) {
        const std::string& line = lines_.front();
        const std::string name = line.substr(0, line.find(','));
        const bool motion = name == "SM" || name == "sm" || name == "LM" || name == "lm" || name == "SP" || name == "sp";
        if (motion && fifo_.size() >= options_.fifo_depth && executing_) return;  // wait for room
        const std::string l = line;
        lines_.pop_front();
        execute(l);
        start_next_move();
    }
}

void SimEbb::execute(const std::string& line) {
    std::vector<std::string> f = split_fields(line);
    std::string name = f[0];
    for (char& c : name) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
    while (!name.empty() && name.back() == ' ') name.pop_back();
    ++commands_;
    std::vector<std::int64_t> args;
    for (std::size_t i = 1; i < f.size(); ++i) {
        std::int64_t v = 0;
        if (!parse_int(f[i], v)) {
            error("Invalid parameter '" + f[i] + "' in " + name);
            return;
        }
        args.push_back(v);
    }
    auto need = [&](std::size_t n) {
        if (args.size() < n) {
            error(name + " needs " + std::to_string(n) + " parameter(s)");
            return false;
        }
        return true;
    };
    if (name == "V") {
        out_ += options_.version + "\r\n";
    } else if (name == "EM") {
        if (!need(1)) return;
        if (args[0] < 0 || args[0] > 5) return error("EM mode must be 0 to 5");
        em_mode_ = static_cast<int>(args[0]);
        ok();
    } else if (name == "SM") {
        if (!need(2)) return;
        Move m;
        m.kind = Move::SM;
        if (args[0] < 1 || args[0] > 16777215) return error("SM duration must be 1 to 16777215 ms");
        m.duration = static_cast<double>(args[0]) / 1000.0;
        m.steps = {args[1], args.size() > 2 ? args[2] : 0};
        for (int i = 0; i < 2; ++i) {
            if (std::llabs(m.steps[i]) > 16777215) return error("SM step count out of range");
            if (std::fabs(static_cast<double>(m.steps[i])) / m.duration > kMaxStepRate + 1e-9)
                return error("SM axis " + std::to_string(i + 1) + " step rate > 25K steps/second");
        }
        fifo_.push_back(m);
        ok();
    } else if (name == "LM") {
        if (!need(6)) return;
        Move m;
        m.kind = Move::LM;
        m.rate = {static_cast<double>(args[0]), static_cast<double>(args[3])};
        m.steps = {args[1], args[4]};
        m.accel = {static_cast<double>(args[2]), static_cast<double>(args[5])};
        for (int i = 0; i < 2; ++i) {
            if (m.rate[i] < 0 || m.rate[i] > kTwo31) return error("LM rate out of range");
            double reached = 0.0;
            lm_axis_ticks(m.rate[i], m.accel[i], std::fabs(static_cast<double>(m.steps[i])), reached);
            if (reached < std::fabs(static_cast<double>(m.steps[i]))) {
                m.steps[i] = m.steps[i] < 0 ? -static_cast<std::int64_t>(reached) : static_cast<std::int64_t>(reached);
            }
        }
        m.duration = lm_duration(m);
        if (m.duration > 0.0) fifo_.push_back(m);
        ok();
    } else if (name == "SP") {
        if (!need(1)) return;
        Move m;
        m.kind = Move::Pen;
        m.pen_value = args[0] != 0 ? 1 : 0;
        m.duration = args.size() > 1 ? static_cast<double>(args[1]) / 1000.0 : 0.0;
        fifo_.push_back(m);
        ok();
    } else if (name == "SC") {
        if (!need(2)) return;
        if (args[0] == 4) servo_[0] = static_cast<int>(args[1]);
        if (args[0] == 5) servo_[1] = static_cast<int>(args[1]);
        ok();
    } else if (name == "CU") {
        if (!need(2)) return;
        if (args[0] == 1) ok_responses_ = args[1] != 0;
        ok();
    } else if (name == "QM") {
        const bool m1 = executing_ && current_.kind != Move::Pen && current_.steps[0] != 0;
        const bool m2 = executing_ && current_.kind != Move::Pen && current_.steps[1] != 0;
        char buf[64];
        std::snprintf(buf, sizeof buf, "QM,%d,%d,%d,%d\r\n", (executing_ || !fifo_.empty()) ? 1 : 0, m1 ? 1 : 0,
                      m2 ? 1 : 0, fifo_.empty() ? 0 : 1);
        out_ += buf;
    } else if (name == "QS") {
        const auto s = steps();
        out_ += std::to_string(s[0]) + "," + std::to_string(s[1]) + "\r\n";
        ok();
    } else if (name == "QP") {
        out_ += pen_up_ ? "1\r\n" : "0\r\n";
        ok();
    } else if (name == "ES") {
        // Abort the move in progress where it is and drop the FIFO.
        const bool interrupted = executing_ && current_.kind != Move::Pen;
        std::array<std::int64_t, 2> fifo_steps{};
        for (const Move& m : fifo_)
            if (m.kind != Move::Pen)
                for (int i = 0; i < 2; ++i) fifo_steps[i] += m.steps[i];
        std::array<std::int64_t, 2> remaining{};
        if (executing_) {
            const auto now_steps = steps();
            if (current_.kind != Move::Pen)
                for (int i = 0; i < 2; ++i) remaining[i] = position_[i] + current_.steps[i] - now_steps[i];
            position_ = now_steps;
            executing_ = false;
        }
        fifo_.clear();
        record_occupancy();
        char buf[128];
        std::snprintf(buf, sizeof buf, "%d,%lld,%lld,%lld,%lld\r\n", interrupted ? 1 : 0,
                      static_cast<long long>(fifo_steps[0]), static_cast<long long>(fifo_steps[1]),
                      static_cast<long long>(std::llabs(remaining[0])), static_cast<long long>(std::llabs(remaining[1])));
        out_ += buf;
        ok();
    } else if (name == "CS") {
        position_ = {};
        ok();
    } else {
        error("Unknown command '" + name + "'");
    }
}

}  // namespace ductus::sim
