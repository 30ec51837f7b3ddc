#pragma once
// SimGrbl: a GRBL 1.1h pen plotter controller as a byte-in/byte-out object in virtual time.
// What it reproduces (see docs/sim.md for the full list and what it leaves out):
//  - the 128-byte receive ring; bytes that arrive while it is full are lost;
//  - real-time bytes ? ! ~ 0x18 bypass the buffer; status reports `<Idle|MPos:…|FS:…>`;
//  - the line rules: spaces, (comments) and ;comments stripped, upper-cased, 79 characters at most
//    (error:11), `ok` / `error:N` with GRBL 1.1's codes, an empty line answers `ok`;
//  - `$$`, `$N=v`, `$C`, `$X`, `$H`, `$G`, `$I`, `$#`; alarm lock (error:9), soft limits (ALARM:2),
//    reset while moving (ALARM:3, then the welcome line after `reset_delay_s`);
//  - the planner (grbl_planner.hpp): a line is answered only once its blocks are in the planner,
//    M3/M5/G4/M2 wait for the planner to empty first, as in GRBL.
#include <cstdint>
#include <deque>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "ductus/sim/device.hpp"
#include "ductus/sim/grbl_planner.hpp"
#include "ductus/sim/grbl_settings.hpp"
#include "ductus/sim/motion_log.hpp"

namespace ductus::sim {

namespace detail {
struct GcodeState;
struct GrblOp;
}  // namespace detail

enum class PenSource {
    Spindle,  ///< pen down while M3/M4 is on with S ≥ pen_spindle_threshold (servo on the spindle PWM)
    ZAxis,    ///< pen down while Z < pen_z_threshold
};

struct SimGrblOptions {
    GrblSettings settings = GrblSettings::defaults();
    /// Soft limits ($20=1) keep every target inside [envelope_min, envelope_min + $130..$132].
    /// (GRBL homes to a corner and works in negative machine space; the simulator's envelope is
    /// placed where the machine profile's work area is.)
    Axes envelope_min{0.0, 0.0, -200.0};
    /// Machine position at power-on (e.g. a Z pen starts raised).
    Axes start_position{0.0, 0.0, 0.0};
    PenSource pen = PenSource::Spindle;
    double pen_spindle_threshold = 1.0;
    double pen_z_threshold = 0.0;
    bool log = true;               ///< keep the 1 kHz motion log and the per-line records
    double log_rate_hz = 1000.0;
    MotionLog::Sink log_sink;      ///< when set, motion log samples go here instead of being held
    double reset_delay_s = 0.5;    ///< welcome line this long after a reset while moving
    double line_time_s = 0.0;      ///< parsing/planning time per line (an AVR needs ~1-2 ms)
    /// G4 runs in steps of this, rounded up (GRBL's DWELL_TIME_STEP, 50 ms), plus the overhead
    /// (≈ 1 ms measured on a 16 MHz AVR); 0, 0 dwell exactly.
    double dwell_step_s = 0.05;
    double dwell_overhead_s = 0.001;
    /// After a dwell the cycle starts this late (GRBL parses the lines buffered meanwhile before
    /// it starts moving: 10–14 ms measured on a 16 MHz AVR).
    double start_latency_s = 0.012;
    /// The stepper's slowest step rate on a block's busiest axis (PlannerLimits::min_step_rate).
    double min_step_rate = 16e6 / (65535.0 * 8.0);
    std::size_t rx_buffer_size = 128;
};

/// One executed line, as GRBL saw it (stripped) and what it answered.
struct LineRecord {
    double t_received = 0.0;  ///< when the end of line was read from the buffer
    double t_answered = 0.0;  ///< when `ok`/`error:N` was sent
    std::string text;
    int status = 0;           ///< 0 = ok
};

class SimGrbl final : public Device {
public:
    explicit SimGrbl(SimGrblOptions options = {});
    ~SimGrbl() override;
    SimGrbl(const SimGrbl&) = delete;
    SimGrbl& operator=(const SimGrbl&) = delete;

    void receive(std::string_view bytes) override;
    void advance_to(double t, bool stop_on_output = false) override;
    [[nodiscard]] double now() const override { return now_; }
    std::string take_output() override;
    [[nodiscard]] bool busy() const override;
    void power_cycle() override;

    // Introspection for tests, the dry run and the link's measurements.
    [[nodiscard]] std::string state_name() const;  ///< "Idle", "Run", "Hold:0", "Hold:1", "Alarm", "Check", "Home"
    [[nodiscard]] Axes machine_position() const;
    [[nodiscard]] double speed() const { return executor_.speed(); }  ///< mm/s
    [[nodiscard]] bool pen_down() const;
    [[nodiscard]] std::size_t planner_blocks() const { return planner_.size(); }
    [[nodiscard]] std::size_t rx_used() const { return rx_.size(); }
    [[nodiscard]] std::uint64_t bytes_lost() const { return bytes_lost_; }
    [[nodiscard]] const GrblSettings& settings() const { return settings_; }
    [[nodiscard]] const MotionLog& log() const { return log_; }
    [[nodiscard]] const std::vector<OccupancySample>& planner_occupancy() const { return occupancy_; }
    [[nodiscard]] const std::vector<LineRecord>& lines() const { return lines_; }
    [[nodiscard]] const GrblPlanner& planner() const { return planner_; }
    void clear_log();

private:
    enum class State { Idle, Run, Hold, Alarm, Check, Home };

    void boot(bool alarm_after);
    void realtime(std::uint8_t c);
    void process();
    bool run_ops();
    void execute_line(const std::string& line);
    int execute_system_line(const std::string& line);
    void respond(int status);
    void send(std::string_view text);
    void status_report();
    void start_hold();
    void resume();
    void soft_reset();
    void soft_limit_alarm();
    void auto_cycle_start();
    void motion_step(double dt);
    void record_occupancy();
    void record_sample();
    [[nodiscard]] bool moving() const;
    [[nodiscard]] bool tail_executing() const;

    SimGrblOptions options_;
    GrblSettings settings_;
    GrblPlanner planner_;
    GrblExecutor executor_;
    std::unique_ptr<detail::GcodeState> gc_;
    std::vector<detail::GrblOp> ops_;
    std::size_t op_index_ = 0;
    int pending_status_ = -1;      ///< the answer to send once ops_ are done
    LineRecord pending_record_;

    double now_ = 0.0;
    State state_ = State::Idle;
    bool hold_complete_ = false;
    bool program_paused_ = false;  ///< at an M0, holding until '~
    bool soft_limit_pending_ = false;
    bool critical_lock_ = false;   ///< after ALARM:2: nothing but ? and 0x18 until reset
    bool resetting_ = false;
    double reset_done_at_ = 0.0;
    bool alarm_after_reset_ = false;
    double dwell_until_ = -1.0;
    double cycle_start_at_ = -1.0;  ///< no cycle starts before this (the latency after a dwell)
    double busy_until_ = 0.0;
    int spindle_ = 5;
    double spindle_speed_ = 0.0;

    std::deque<char> rx_;          ///< receive ring (front = oldest)
    std::string line_;
    bool line_paren_ = false;
    bool line_semicolon_ = false;
    bool line_overflow_ = false;
    std::uint64_t bytes_lost_ = 0;
    std::uint64_t line_counter_ = 0;
    std::string out_;
    int wco_counter_ = 0;
    int ovr_counter_ = 0;

    MotionLog log_;
    std::uint64_t next_tick_ = 0;
    std::vector<OccupancySample> occupancy_;
    std::vector<LineRecord> lines_;
};

}  // namespace ductus::sim
