#pragma once
// SimEbb: the EiBotBoard (AxiDraw's controller) as a byte-in/byte-out object in virtual time.
// Commands are ASCII lines ending in CR; the board answers "OK\r\n", queries answer their data
// first (QS, ES, QP: data then OK; V and QM: data only, as the firmware does). Motion commands
// (SM, LM, SP) go through a small FIFO; when it is full the parser waits, so the OK of a motion
// command comes only once the command is queued. Durations are real: SM lasts its milliseconds,
// LM is integrated on the board's 25 kHz tick, SP holds the FIFO for its delay.
#include <array>
#include <cstdint>
#include <deque>
#include <string>
#include <string_view>
#include <vector>

#include "ductus/sim/device.hpp"
#include "ductus/sim/motion_log.hpp"

namespace ductus::sim {

struct SimEbbOptions {
    std::size_t fifo_depth = 1;     ///< queued motion commands besides the executing one (EBB 2.x: 1)
    double steps_per_mm = 80.0;     ///< motor steps per mm of m1 = x + y and m2 = x − y
    bool log = true;
    double log_rate_hz = 1000.0;
    /// When set, motion log samples go here, and nothing that grows with the run is held (no
    /// samples, step log or FIFO occupancy).
    MotionLog::Sink log_sink;
    std::string version = "EBBv13_and_above EB Firmware Version 2.8.1";
};

/// Motor positions over time (fractional steps inside a move) and the pen.
struct EbbStepSample {
    double t = 0.0;
    double m1 = 0.0;
    double m2 = 0.0;
    bool pen = false;
};

class SimEbb final : public Device {
public:
    explicit SimEbb(SimEbbOptions options = {});

    void receive(std::string_view bytes) override;
    void advance_to(double t, bool stop_on_output = false) override;
    [[nodiscard]] double now() const override { return now_; }
    std::string take_output() override;
    [[nodiscard]] bool busy() const override;
    void power_cycle() override;

    /// Global step counters (what QS reports), whole steps taken so far.
    [[nodiscard]] std::array<std::int64_t, 2> steps() const;
    /// Mixed-axis forward kinematics of the motor positions: x = (m1+m2)/2, y = (m1−m2)/2, in mm.
    [[nodiscard]] std::array<double, 2> position_mm() const;
    [[nodiscard]] bool pen_down() const { return !pen_up_; }
    [[nodiscard]] int microstep_mode() const { return em_mode_; }
    [[nodiscard]] bool motors_enabled() const { return em_mode_ != 0; }
    [[nodiscard]] std::size_t fifo_used() const { return fifo_.size(); }
    [[nodiscard]] std::uint64_t commands_executed() const { return commands_; }
    [[nodiscard]] std::uint64_t errors() const { return errors_; }
    /// Motion time the FIFO ran dry between two motion commands (a starved stream).
    [[nodiscard]] double starved_s() const { return starved_s_; }
    [[nodiscard]] const MotionLog& log() const { return log_; }
    [[nodiscard]] const std::vector<EbbStepSample>& step_log() const { return step_log_; }
    [[nodiscard]] const std::vector<OccupancySample>& fifo_occupancy() const { return occupancy_; }

private:
    struct Move {
        enum Kind { SM, LM, Pen } kind = SM;
        double duration = 0.0;                   ///< s (LM: computed from the tick integration)
        std::array<std::int64_t, 2> steps{};
        // LM: per-axis rate and accel in the board's units, for the exact position inside the move
        std::array<double, 2> rate{};
        std::array<double, 2> accel{};
        int pen_value = 1;                       ///< SP: 1 up, 0 down
    };

    void process();
    void execute(const std::string& line);
    void start_next_move();
    void finish_move();
    void ok();
    void error(const std::string& message);
    void record_sample();
    void record_occupancy();
    [[nodiscard]] std::array<double, 2> current_steps() const;  ///< fractional
    static double lm_duration(const Move& m);

    SimEbbOptions options_;
    double now_ = 0.0;
    std::string input_;
    std::deque<std::string> lines_;
    std::deque<Move> fifo_;
    bool executing_ = false;
    Move current_;
    double move_start_ = 0.0;
    double last_motion_end_ = -1.0;
    std::array<std::int64_t, 2> position_{};  ///< steps at the start of the current move
    bool pen_up_ = true;
    int em_mode_ = 0;
    bool ok_responses_ = true;
    std::array<int, 2> servo_{16000, 12000};
    std::string out_;
    std::uint64_t commands_ = 0;
    std::uint64_t errors_ = 0;
    double starved_s_ = 0.0;
    MotionLog log_;
    std::vector<EbbStepSample> step_log_;
    std::vector<OccupancySample> occupancy_;
    std::uint64_t next_tick_ = 0;
};

}  // namespace ductus::sim
