#pragma once
// GRBL 1.1 streaming as a transport-free state machine: feed received bytes to receive(), write what
// poll() returns, read what happened from take_events(). Character counting keeps the bytes of
// un-acknowledged lines within the 128-byte receive buffer (DESIGN §7).
#include <cstddef>
#include <deque>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "ductus/firmware_link/gcode_state.hpp"
#include "ductus/firmware_link/grbl_protocol.hpp"
#include "ductus/planner/errors.hpp"

namespace ductus::link {

/// The device did not answer in time (WorkError: exit code 1).
class LinkTimeout : public WorkError {
public:
    using WorkError::WorkError;
};

struct GrblStreamerOptions {
    std::size_t rx_buffer_size = 128;  ///< GRBL's serial receive buffer; at most size − 1 bytes in flight
    bool send_response = false;        ///< one line at a time, waiting for its answer
    /// With send_response: at most this many lines awaiting their answers (1: strictly one at a time),
    /// each still within the character count. Every line goes out the moment one is answered.
    std::size_t send_response_lines = 1;
    bool continue_on_error = false;    ///< keep streaming after `error:N`
    bool check_first = false;          ///< run everything in `$C` check mode first; stream only if clean
    bool read_settings = true;         ///< `$$` after connecting
    double status_interval_s = 0.2;    ///< `?` at 5 Hz
    bool wait_for_welcome = false;     ///< a real Arduino resets on open: wait for its welcome before probing
    double welcome_wait_s = 2.5;
    double connect_timeout_s = 10.0;   ///< no welcome and no status report by then → LinkTimeout
    /// After a welcome line, how long to wait for the status report that tells Idle from Alarm
    /// (a GRBL that boots locked prints its welcome like any other) before streaming anyway.
    double welcome_status_wait_s = 1.0;
    double reply_timeout_s = 5.0;      ///< nothing at all received this long while waiting → LinkTimeout
                                       ///< (also: Idle this long, plus dwells, with lines unanswered)
    /// Hold back a line whose end state equals that of a line still in flight, so that after a
    /// disconnect the device's position names exactly one line (0 disables).
    double distinct_tol_mm = 0.05;
    bool unlock_alarm = false;         ///< send `$X` when the device reports an alarm state at connect
    GcodeState initial;                ///< modal state before the first line
};

/// One line to stream; `index` ≥ 0 is the program line it comes from, −1 a line of ours.
struct StreamLine {
    std::string text;
    long index = -1;
};

enum class GrblPhase { Connecting, Settings, CheckEnter, Checking, CheckExit, Streaming, Draining, Done, Failed };
std::string_view phase_name(GrblPhase p);

struct GrblEvent {
    enum class Kind { Connected, Acked, Error, Alarm, Message, Status, Setting, Welcome, Other };
    Kind kind;
    long index = -1;  ///< program line for Acked/Error
    int code = 0;
    std::string text;  ///< the line sent (Error), the message, or the raw line
    GrblStatus status;
};

class GrblStreamer {
public:
    GrblStreamer(std::vector<StreamLine> lines, GrblStreamerOptions options, double now);

    void receive(std::string_view bytes, double now);
    /// Bytes to write now: real-time commands first, then lines that fit. Throws LinkTimeout.
    std::string poll(double now);
    std::vector<GrblEvent> take_events();

    void feed_hold();   ///< `!`
    void resume();      ///< `~`
    /// 0x18: the device discards everything buffered; lines in flight are forgotten.
    void soft_reset();
    /// Stop sending program lines (lines in flight still complete).
    void stop();
    /// Lines to send after the current ones (e.g. pen up and park after an abort).
    void append(std::vector<StreamLine> lines);

    [[nodiscard]] GrblPhase phase() const { return phase_; }
    [[nodiscard]] bool finished() const { return phase_ == GrblPhase::Done || phase_ == GrblPhase::Failed; }
    [[nodiscard]] const std::string& failure() const { return failure_; }
    [[nodiscard]] bool holding() const { return holding_; }
    [[nodiscard]] std::size_t in_flight_bytes() const { return in_flight_bytes_; }
    [[nodiscard]] std::size_t max_in_flight_bytes() const { return max_in_flight_bytes_; }
    [[nodiscard]] std::size_t lines_sent() const { return lines_sent_; }
    [[nodiscard]] std::size_t lines_acked() const { return lines_acked_; }
    [[nodiscard]] std::size_t errors() const { return errors_; }
    [[nodiscard]] std::size_t alarms() const { return alarms_; }
    [[nodiscard]] long last_acked_index() const { return last_acked_index_; }
    [[nodiscard]] long last_sent_index() const { return last_sent_index_; }
    [[nodiscard]] const GrblSettings& settings() const { return settings_; }
    [[nodiscard]] const std::optional<GrblStatus>& last_status() const { return last_status_; }
    [[nodiscard]] const std::string& version() const { return version_; }
    /// GRBL is emptying its planner on purpose: a line that makes it (grbl_empties_planner) awaits
    /// its answer, or every program line has been sent.
    [[nodiscard]] bool planner_draining() const;
    /// Idle reported for a status query sent after every line was acknowledged.
    [[nodiscard]] bool idle_confirmed() const { return idle_confirmed_; }

private:
    struct InFlight {
        std::size_t bytes;
        long index;
        bool internal;  // $$, $C: not part of the program
        bool check;     // sent during the check pass
        bool sync;      // must be answered before anything else goes out
        GcodeState after;
        std::string text;
    };
    void handle_line(std::string_view line, double now);
    void send_internal(std::string& out, const std::string& text);
    void fill(std::string& out);
    void fail(std::string why);
    void connected(double now);
    void after_settings();
    void finish_if_idle();
    bool distinct_from_window(const GcodeState& s) const;

    std::vector<StreamLine> lines_;
    GrblStreamerOptions opt_;
    GrblPhase phase_ = GrblPhase::Connecting;
    std::string failure_;
    std::string rx_;
    std::string realtime_;
    std::deque<InFlight> in_flight_;
    std::size_t in_flight_bytes_ = 0, max_in_flight_bytes_ = 0;
    std::size_t cursor_ = 0;
    bool holding_ = false, stop_after_drain_ = false;
    std::size_t lines_sent_ = 0, lines_acked_ = 0, errors_ = 0, alarms_ = 0, check_errors_ = 0;
    std::string check_report_;
    long last_acked_index_ = -1, last_sent_index_ = -1;
    GcodeState sent_state_, acked_state_;
    GrblSettings settings_;
    std::optional<GrblStatus> last_status_;
    std::string version_;
    double started_, last_rx_, last_probe_ = -1e9, status_sent_at_ = -1e9, last_ack_at_ = -1e9;
    bool status_outstanding_ = false, idle_confirmed_ = false, expecting_reset_ = false;
    bool unlock_requested_ = false;  ///< $X queued once for unlock_alarm
    std::optional<double> welcomed_at_;            ///< welcome seen while connecting; waiting for its status report
    std::optional<double> idle_with_lines_since_;  ///< Idle reported while lines await their answers
    [[nodiscard]] double dwell_in_flight_s() const;
    std::deque<std::string> internal_;  // $$, $C, $X waiting to go out
    std::vector<GrblEvent> events_;
};

}  // namespace ductus::link
