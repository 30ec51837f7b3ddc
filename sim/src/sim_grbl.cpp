#include "ductus/sim/sim_grbl.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "gcode.hpp"

namespace ductus::sim {
namespace {

using detail::GrblOp;
using detail::OpKind;

constexpr const char* kWelcome = "\r\nGrbl 1.1h ['$' for help]\r\n";
constexpr const char* kUnlockHint = "[MSG:'$H'|'$X' to unlock]\r\n";
constexpr int kStatusOk = 0;
constexpr int kStatusBadNumber = 2;
constexpr int kStatusInvalidStatement = 3;
constexpr int kStatusNegative = 4;
constexpr int kStatusSettingDisabled = 5;
constexpr int kStatusStepPulseMin = 6;
constexpr int kStatusIdleError = 8;
constexpr int kStatusLocked = 9;
constexpr int kStatusSoftLimitError = 10;
constexpr int kStatusOverflow = 11;
constexpr int kStatusMaxStepRate = 12;
constexpr double kMaxStepRateHz = 30000.0;

std::string format_axes(const Axes& a) {
    char buf[96];
    std::snprintf(buf, sizeof buf, "%.3f,%.3f,%.3f", a[0], a[1], a[2]);
    return buf;
}

}  // namespace

SimGrbl::SimGrbl(SimGrblOptions options)
    : options_(std::move(options)), settings_(options_.settings), gc_(std::make_unique<detail::GcodeState>()) {
    log_.rate_hz = options_.log_rate_hz;
    log_.sink = options_.log_sink;
    executor_.set_position(options_.start_position);
    boot(settings_.homing());
}

SimGrbl::~SimGrbl() = default;

void SimGrbl::power_cycle() {
    planner_.reset(options_.start_position, settings_.steps_per_mm());
    executor_.set_position(options_.start_position);
    boot(settings_.homing());
}

// The part of GRBL's main() that runs after every reset: clear buffers and the parser, print the
// welcome line. Machine position survives a soft reset, as on the real controller.
void SimGrbl::boot(bool alarm_after) {
    const Axes position = executor_.position(planner_);
    planner_.reset(position, settings_.steps_per_mm());
    executor_.set_position(position);
    record_occupancy();
    *gc_ = detail::GcodeState{};
    gc_->position = position;
    ops_.clear();
    op_index_ = 0;
    pending_status_ = -1;
    rx_.clear();
    line_.clear();
    line_paren_ = line_semicolon_ = line_overflow_ = false;
    hold_complete_ = false;
    soft_limit_pending_ = false;
    critical_lock_ = false;
    dwell_until_ = -1.0;
    cycle_start_at_ = -1.0;
    spindle_ = 5;
    spindle_speed_ = 0.0;
    wco_counter_ = 0;
    ovr_counter_ = 0;
    state_ = alarm_after ? State::Alarm : State::Idle;
    send(kWelcome);
    if (state_ == State::Alarm) send(kUnlockHint);
}

void SimGrbl::receive(std::string_view bytes) {
    for (const char ch : bytes) {
        const auto c = static_cast<std::uint8_t>(ch);
        if (c == '?' || c == '!' || c == '~' || c == 0x18) {
            realtime(c);
            continue;
        }
        if (c > 0x7F) continue;  // extended real-time commands (overrides): not simulated, never buffered
        if (resetting_) continue;  // the controller is restarting; the buffer is cleared when it is up
        if (rx_.size() >= options_.rx_buffer_size) {
            ++bytes_lost_;  // the ring is full: the byte is lost, as on the chip
            continue;
        }
        rx_.push_back(ch);
    }
}

void SimGrbl::realtime(std::uint8_t c) {
    if (resetting_ && c != 0x18) return;
    switch (c) {
        case '?': status_report(); break;
        case '!': start_hold(); break;
        case '~': resume(); break;
        case 0x18: soft_reset(); break;
        default: break;
    }
}

std::string SimGrbl::state_name() const {
    switch (state_) {
        case State::Idle: return "Idle";
        case State::Run: return "Run";
        case State::Hold: return hold_complete_ ? "Hold:0" : "Hold:1";
        case State::Alarm: return "Alarm";
        case State::Check: return "Check";
        case State::Home: return "Home";
    }
    return "Idle";
}

Axes SimGrbl::machine_position() const { return executor_.position(planner_); }

bool SimGrbl::pen_down() const {
    if (options_.pen == PenSource::ZAxis) return machine_position()[2] < options_.pen_z_threshold;
    return spindle_ != 5 && spindle_speed_ >= options_.pen_spindle_threshold;
}

bool SimGrbl::moving() const {
    return !planner_.empty() && (state_ == State::Run || state_ == State::Home || (state_ == State::Hold && !hold_complete_));
}

bool SimGrbl::tail_executing() const { return moving() || (state_ == State::Hold && !planner_.empty()); }

bool SimGrbl::busy() const {
    if (resetting_) return true;
    if (critical_lock_) return false;
    if (state_ == State::Hold) return false;  // waiting for ~
    if (moving() || dwell_until_ >= 0.0 || op_index_ < ops_.size() || pending_status_ >= 0) return true;
    if (cycle_start_at_ > now_ && !planner_.empty()) return true;  // about to start the cycle
    return !rx_.empty();
}

std::string SimGrbl::take_output() {
    std::string out;
    out.swap(out_);
    return out;
}

void SimGrbl::send(std::string_view text) { out_ += text; }

void SimGrbl::clear_log() {
    log_.samples.clear();
    occupancy_.clear();
    lines_.clear();
    record_occupancy();
}

void SimGrbl::record_occupancy() {
    if (!options_.log) return;
    const int n = static_cast<int>(planner_.size());
    if (!occupancy_.empty() && occupancy_.back().blocks == n) return;
    if (!occupancy_.empty() && occupancy_.back().t == now_) {
        occupancy_.back().blocks = n;
        return;
    }
    occupancy_.push_back({now_, n});
}

void SimGrbl::record_sample() {
    const Axes p = machine_position();
    // Speed in the page's plane (a Z pen's own motion is not drawing speed).
    double speed = 0.0;
    if (moving()) {
        const Axes& u = planner_.tail().unit;
        speed = executor_.executed_speed() * std::sqrt(u[0] * u[0] + u[1] * u[1]);
    }
    log_.add({now_, p[0], p[1], p[2], pen_down(), speed});
}

// ---------------------------------------------------------------------------------------------
// Time

void SimGrbl::advance_to(double t, bool stop_on_output) {
    const double tick = 1.0 / options_.log_rate_hz;
    const std::size_t out_before = out_.size();
    int spins = 0;
    for (;;) {
        if (resetting_ && now_ >= reset_done_at_) {
            resetting_ = false;
            boot(alarm_after_reset_);
        }
        process();
        if (stop_on_output && out_.size() > out_before) return;
        const double next_tick = static_cast<double>(next_tick_) * tick;
        if (options_.log && now_ >= next_tick - 1e-12) {
            record_sample();
            ++next_tick_;
            continue;
        }
        if (now_ >= t) return;
        double target = t;
        if (options_.log) target = std::min(target, next_tick);
        if (resetting_) target = std::min(target, reset_done_at_);
        if (dwell_until_ >= 0.0) target = std::min(target, dwell_until_);
        if (cycle_start_at_ > now_ && !planner_.empty()) target = std::min(target, cycle_start_at_);
        if (busy_until_ > now_) target = std::min(target, busy_until_);
        const double before = now_;
        if (moving()) {
            motion_step(target - now_);
        } else {
            now_ = target;
        }
        if (now_ == before && ++spins > 1000) now_ = target;  // never stall the clock
    }
}

void SimGrbl::motion_step(double dt) {
    const GrblExecutor::StepResult r = executor_.step(planner_, dt);
    now_ += r.elapsed;
    if (r.block_done) record_occupancy();
    if (planner_.empty()) {
        // Cycle stop: the last block finished (a hold that ran out of blocks is complete too).
        if (state_ == State::Run || state_ == State::Home) state_ = State::Idle;
        if (state_ == State::Hold) hold_complete_ = true;
    }
    if (r.stopped && state_ == State::Hold && !hold_complete_) {
        hold_complete_ = true;
        planner_.reinitialize(0.0, executor_.remaining(planner_));
    }
    if (hold_complete_ && soft_limit_pending_) soft_limit_alarm();
}

// ---------------------------------------------------------------------------------------------
// Main loop: read characters, execute lines, run queued operations.

void SimGrbl::process() {
    if (resetting_ || critical_lock_) return;
    for (;;) {
        if (now_ < busy_until_) return;
        if (!run_ops()) return;  // blocked on the planner, a sync or a dwell
        if (rx_.empty()) {
            auto_cycle_start();
            return;
        }
        const char c = rx_.front();
        rx_.pop_front();
        if (c == '\n' || c == '\r') {
            std::string line;
            line.swap(line_);
            const bool overflow = line_overflow_;
            line_paren_ = line_semicolon_ = line_overflow_ = false;
            pending_record_ = LineRecord{now_, 0.0, line, 0};
            ++line_counter_;
            if (options_.line_time_s > 0.0 && !line.empty()) busy_until_ = now_ + options_.line_time_s;
            if (overflow) {
                respond(kStatusOverflow);
            } else if (line.empty()) {
                respond(kStatusOk);
            } else if (line[0] == '$') {
                const int status = execute_system_line(line);
                if (status >= 0) respond(status);
            } else if (state_ == State::Alarm) {
                respond(kStatusLocked);
            } else {
                execute_line(line);
            }
            if (resetting_ || critical_lock_) return;
            continue;
        }
        if (line_paren_ || line_semicolon_ || line_overflow_) {
            if (c == ')' && line_paren_) line_paren_ = false;
            continue;
        }
        if (static_cast<unsigned char>(c) <= ' ') continue;
        if (c == '/') continue;  // block delete is not supported: the character is ignored
        if (c == '(') {
            line_paren_ = true;
            continue;
        }
        if (c == ';') {
            line_semicolon_ = true;
            continue;
        }
        if (line_.size() >= 79) {
            line_overflow_ = true;
            continue;
        }
        line_ += (c >= 'a' && c <= 'z') ? static_cast<char>(c - 'a' + 'A') : c;
    }
}

void SimGrbl::respond(int status) {
    if (status == kStatusOk) {
        send("ok\r\n");
    } else {
        send("error:" + std::to_string(status) + "\r\n");
    }
    if (options_.log && !pending_record_.text.empty()) {
        pending_record_.status = status;
        pending_record_.t_answered = now_;
        lines_.push_back(std::move(pending_record_));
    }
    pending_record_ = {};
}

void SimGrbl::execute_line(const std::string& line) {
    ops_.clear();
    op_index_ = 0;
    const int status = detail::execute_gcode_line(line, *gc_, settings_, state_ == State::Check, ops_);
    if (status != kStatusOk) {
        ops_.clear();
        respond(status);
        return;
    }
    pending_status_ = kStatusOk;
    run_ops();
}

// Runs queued operations in order; false while one of them has to wait.
bool SimGrbl::run_ops() {
    while (op_index_ < ops_.size()) {
        const GrblOp& op = ops_[op_index_];
        switch (op.kind) {
            case OpKind::Line: {
                if (settings_.soft_limits()) {
                    const Axes travel = settings_.max_travel();
                    for (int i = 0; i < 3; ++i) {
                        const double lo = options_.envelope_min[i];
                        if (op.target[i] < lo - 1e-9 || op.target[i] > lo + travel[i] + 1e-9) {
                            // limits_soft_check: stop in a controlled way, then the critical alarm.
                            ops_.clear();
                            op_index_ = 0;
                            pending_status_ = -1;
                            pending_record_ = {};
                            if (moving()) {
                                soft_limit_pending_ = true;
                                start_hold();
                            } else {
                                soft_limit_alarm();
                            }
                            return false;
                        }
                    }
                }
                if (state_ == State::Check) break;
                if (planner_.full()) {
                    auto_cycle_start();
                    return false;
                }
                const bool executing = tail_executing();
                planner_.buffer_line(op.target, op.feed, op.rapid, PlannerLimits::from(settings_, options_.min_step_rate), line_counter_,
                                     executing, executor_.speed() * executor_.speed(), executor_.remaining(planner_));
                record_occupancy();
                break;
            }
            case OpKind::Sync:
                if (!planner_.empty() || moving()) {
                    auto_cycle_start();
                    return false;
                }
                break;
            case OpKind::Spindle:
                spindle_ = op.spindle;
                spindle_speed_ = op.spindle_speed;
                break;
            case OpKind::Dwell:
                if (dwell_until_ < 0.0) {
                    const double s = std::max(0.0, op.seconds);
                    const double q = options_.dwell_step_s;
                    dwell_until_ = now_ + (q > 0.0 ? std::ceil(s / q - 1e-9) * q : s) + options_.dwell_overhead_s;
                }
                if (now_ < dwell_until_ - 1e-12) return false;
                dwell_until_ = -1.0;
                cycle_start_at_ = now_ + options_.start_latency_s;
                break;
            case OpKind::ProgramEnd:
                send("[MSG:Pgm End]\r\n");
                break;
            case OpKind::Pause:
                // M0: GRBL holds (Hold:0) and answers the line only after cycle start '~'; the
                // lines behind it wait in the receive buffer meanwhile.
                if (state_ != State::Check) {
                    if (!program_paused_) {
                        start_hold();
                        program_paused_ = true;
                    }
                    if (state_ == State::Hold) return false;
                    program_paused_ = false;
                }
                break;
        }
        ++op_index_;
    }
    ops_.clear();
    op_index_ = 0;
    if (pending_status_ >= 0) {
        const int status = pending_status_;
        pending_status_ = -1;
        respond(status);
    }
    return true;
}

void SimGrbl::auto_cycle_start() {
    if (now_ < cycle_start_at_ - 1e-12) return;  // still parsing what arrived during a dwell
    if (state_ == State::Idle && !planner_.empty()) state_ = State::Run;
}

// ---------------------------------------------------------------------------------------------
// Real-time commands

void SimGrbl::start_hold() {
    if (state_ == State::Alarm || state_ == State::Check || state_ == State::Home) return;
    if (state_ == State::Run) {
        executor_.start_hold();
        state_ = State::Hold;
        hold_complete_ = false;
    } else if (state_ == State::Idle) {
        state_ = State::Hold;
        hold_complete_ = true;
    }
}

void SimGrbl::resume() {
    if (state_ == State::Hold && hold_complete_) {
        executor_.end_hold();
        hold_complete_ = false;
        state_ = planner_.empty() ? State::Idle : State::Run;
    }
}

void SimGrbl::soft_reset() {
    if (resetting_) return;
    const bool was_moving = moving() || state_ == State::Home;
    executor_.abort(planner_);
    planner_.reset(executor_.resting_position(), settings_.steps_per_mm());
    record_occupancy();
    bool alarm = state_ == State::Alarm;
    if (was_moving) {
        send("ALARM:3\r\n");
        alarm = true;
    }
    alarm_after_reset_ = alarm;
    spindle_ = 5;
    ops_.clear();
    op_index_ = 0;
    pending_status_ = -1;
    program_paused_ = false;
    rx_.clear();
    if (was_moving && options_.reset_delay_s > 0.0) {
        resetting_ = true;
        reset_done_at_ = now_ + options_.reset_delay_s;
        state_ = State::Alarm;
    } else {
        boot(alarm);
    }
}

void SimGrbl::soft_limit_alarm() {
    soft_limit_pending_ = false;
    executor_.abort(planner_);
    planner_.reset(executor_.resting_position(), settings_.steps_per_mm());
    record_occupancy();
    spindle_ = 5;
    ops_.clear();
    op_index_ = 0;
    pending_status_ = -1;
    state_ = State::Alarm;
    hold_complete_ = false;
    critical_lock_ = true;
    send("ALARM:2\r\n[MSG:Reset to continue]\r\n");
}

void SimGrbl::status_report() {
    std::string r = "<";
    r += state_name();
    Axes p = machine_position();
    Axes wco{};
    for (int i = 0; i < 3; ++i) wco[i] = gc_->coord_system[static_cast<std::size_t>(gc_->coord_select)][i] + gc_->g92_offset[i];
    const int mask = settings_.status_mask();
    if (mask & 1) {
        r += "|MPos:" + format_axes(p);
    } else {
        for (int i = 0; i < 3; ++i) p[i] -= wco[i];
        r += "|WPos:" + format_axes(p);
    }
    if (mask & 2) {
        r += "|Bf:" + std::to_string(GrblPlanner::kCapacity - planner_.size()) + "," +
             std::to_string(options_.rx_buffer_size - rx_.size());
    }
    char fs[64];
    std::snprintf(fs, sizeof fs, "|FS:%.0f,%.0f", executor_.speed() * 60.0, spindle_ == 5 ? 0.0 : spindle_speed_);
    r += fs;
    const bool busy_state = state_ == State::Run || state_ == State::Hold || state_ == State::Home;
    if (wco_counter_ > 0) {
        --wco_counter_;
    } else {
        wco_counter_ = busy_state ? 29 : 9;
        if (ovr_counter_ == 0) ovr_counter_ = 1;
        r += "|WCO:" + format_axes(wco);
    }
    if (ovr_counter_ > 0) {
        --ovr_counter_;
    } else {
        ovr_counter_ = busy_state ? 19 : 9;
        r += "|Ov:100,100,100";
        if (spindle_ != 5) r += spindle_ == 3 ? "|A:S" : "|A:C";
    }
    r += ">\r\n";
    send(r);
}

// ---------------------------------------------------------------------------------------------
// `$` commands (system_execute_line). Returns the status, or -1 when the answer was already sent.

int SimGrbl::execute_system_line(const std::string& line) {
    const bool idle_or_alarm = state_ == State::Idle || state_ == State::Alarm;
    if (line.size() == 1) {
        send("[HLP:$$ $# $G $I $N $x=val $Nx=line $J=line $SLP $C $X $H ~ ! ? ctrl-x]\r\n");
        return kStatusOk;
    }
    if (line.size() == 2) {
        switch (line[1]) {
            case '$':
                if (state_ == State::Run || state_ == State::Hold) return kStatusIdleError;
                send(settings_.listing());
                return kStatusOk;
            case 'G': {
                char buf[160];
                std::snprintf(buf, sizeof buf, "[GC:G%d G%d G%d G%d G%d G94 M%d M%d T%.0f F%.0f S%.0f]\r\n", gc_->motion,
                              54 + gc_->coord_select, gc_->plane, gc_->inches ? 20 : 21, gc_->incremental ? 91 : 90,
                              gc_->spindle, gc_->coolant, gc_->tool, gc_->feed_rate, gc_->spindle_speed);
                send(buf);
                return kStatusOk;
            }
            case 'C':
                if (state_ == State::Check) {
                    send("[MSG:Disabled]\r\n");
                    respond(kStatusOk);
                    soft_reset();  // GRBL leaves check mode through a reset: welcome line again
                    return -1;
                }
                if (state_ != State::Idle) return kStatusIdleError;
                state_ = State::Check;
                send("[MSG:Enabled]\r\n");
                return kStatusOk;
            case 'X':
                if (state_ == State::Alarm) {
                    send("[MSG:Caution: Unlocked]\r\n");
                    state_ = State::Idle;
                }
                return kStatusOk;
            case 'H': {
                if (!settings_.homing()) return kStatusSettingDisabled;
                if (!idle_or_alarm) return kStatusIdleError;
                // Homing cycle: travel to the envelope origin at the seek rate, then Idle.
                state_ = State::Home;
                Axes home = options_.envelope_min;
                home[2] = 0.0;
                planner_.buffer_line(home, settings_.get(25) / 60.0, false, PlannerLimits::from(settings_, options_.min_step_rate), line_counter_,
                                     false, 0.0, 0.0);
                record_occupancy();
                if (planner_.empty()) state_ = State::Idle;  // already home
                gc_->position = home;
                ops_.clear();
                op_index_ = 0;
                ops_.push_back({OpKind::Sync});
                pending_status_ = kStatusOk;
                return -1;
            }
            case 'I':
                send("[VER:1.1h.20190830:]\r\n[OPT:V,15,128]\r\n");
                return kStatusOk;
            case 'N':
                send("$N0=\r\n$N1=\r\n");
                return kStatusOk;
            case '#': {
                std::string r;
                for (int i = 0; i < 6; ++i) r += "[G" + std::to_string(54 + i) + ":" + format_axes(gc_->coord_system[static_cast<std::size_t>(i)]) + "]\r\n";
                r += "[G28:0.000,0.000,0.000]\r\n[G30:0.000,0.000,0.000]\r\n[G92:" + format_axes(gc_->g92_offset) +
                     "]\r\n[TLO:0.000]\r\n[PRB:0.000,0.000,0.000:0]\r\n";
                send(r);
                return kStatusOk;
            }
            default:
                break;
        }
    }
    if (line.rfind("$J=", 0) == 0) return kStatusInvalidStatement;  // jogging: not simulated
    if (!idle_or_alarm) return kStatusIdleError;
    // $x=value
    std::size_t pos = 1;
    double parameter = 0.0;
    if (!detail::read_float(line, pos, parameter)) return kStatusBadNumber;
    if (pos >= line.size() || line[pos] != '=') return kStatusInvalidStatement;
    ++pos;
    double value = 0.0;
    if (!detail::read_float(line, pos, value)) return kStatusBadNumber;
    if (pos != line.size() || parameter < 0 || parameter > 255 || parameter != std::trunc(parameter)) return kStatusInvalidStatement;
    const int n = static_cast<int>(parameter);
    if (value < 0.0) return kStatusNegative;
    if (!settings_.known(n)) return kStatusInvalidStatement;
    // GRBL keeps its integer settings in a byte (uint8_t int_value = trunc(value)): the low byte.
    if (GrblSettings::is_integer_setting(n)) value = std::fmod(std::trunc(value), 256.0);
    if (n == 0 && value < 3) return kStatusStepPulseMin;
    if (n == 20 && value != 0.0 && !settings_.homing()) return kStatusSoftLimitError;
    if (n >= 100 && n <= 102 && value * settings_.get(n + 10) > kMaxStepRateHz * 60.0) return kStatusMaxStepRate;
    if (n >= 110 && n <= 112 && value * settings_.get(n - 10) > kMaxStepRateHz * 60.0) return kStatusMaxStepRate;
    if (n == 22 && value == 0.0) settings_.values[20] = 0.0;  // GRBL drops soft limits with homing
    settings_.values[n] = value;
    return kStatusOk;
}

}  // namespace ductus::sim
