#pragma once
// EiBotBoard (AxiDraw) session as a transport-free state machine: version check (`V`), commands
// streamed with a small window so the motion FIFO never runs dry, completion by `QM`, `ES` on abort
// (DESIGN §7). Commands end in CR; the board answers `OK` (queries answer their data first).
#include <array>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "ductus/firmware_link/grbl_streamer.hpp"  // StreamLine, LinkTimeout

namespace ductus::link {

struct EbbOptions {
    std::size_t window = 2;           ///< commands awaiting OK (the board blocks on a full FIFO, so this keeps it fed)
    std::string min_version = "2.5.0";
    double poll_interval_s = 0.05;    ///< QM while finishing
    double connect_timeout_s = 5.0;
    double reply_timeout_s = 5.0;
    bool continue_on_error = false;
    /// Keep the commands in doubt after a disconnect (the last acknowledged one and those awaiting
    /// OK) distinguishable by the board's step counters and pen (QS, QP): a command whose end state
    /// equals one of theirs waits until they are acknowledged, and a command that changes neither
    /// (configuration, a dwell) goes alone: sent with nothing in flight, and nothing sent until its
    /// OK. See ebb_resume_point().
    bool unique_doubt = true;
    /// Before the first `V`, send a line that turns whatever a broken link left half-written in the
    /// board's line buffer into a rejected command (for resuming after a disconnect).
    bool flush_partial_line = false;
};

/// What a command does to the board's state: motor steps (m1, m2) and the pen.
struct EbbEffect {
    std::array<std::int64_t, 2> steps{};
    std::optional<bool> pen_up;  ///< SP sets it
    bool counted = true;         ///< false for moves whose steps the command does not state (HM, LT, T3, L3)
    [[nodiscard]] bool moves() const { return steps[0] != 0 || steps[1] != 0; }
};
/// SM, LM, XM (A/B → m1 = A + B, m2 = A − B) and SP; HM, LT, T3 and L3 move by amounts ductus does
/// not count (counted = false); anything else has no effect.
EbbEffect ebb_command_effect(std::string_view command);

/// The board's state after a command: step counters since the program start and the pen (nullopt
/// until the program's first SP).
struct EbbState {
    std::array<std::int64_t, 2> steps{};
    std::optional<bool> pen_up;
    [[nodiscard]] bool matches(const EbbState& o) const {
        return steps == o.steps && (!pen_up || !o.pen_up || *pen_up == *o.pen_up);
    }
};
/// State after each command of `commands`, starting from `start`.
std::vector<EbbState> ebb_end_states(const std::vector<std::string>& commands, EbbState start = {});

/// Where to continue after a disconnect: the board executed a prefix of the program (its FIFO runs
/// on without the host) ending at a command in [acked, sent]: the one whose step counters equal the
/// board's QS, the pen (QP) deciding between commands that differ only in the pen. Among equal
/// states (a run of commands that change nothing) the first is taken, so at most such a command is
/// sent again, never a move. Returns the index of the last executed
/// command (−1: none), or nullopt when no command in doubt matches (the board was reset or moved).
std::optional<long> ebb_resume_point(const std::vector<EbbState>& end_states, long acked, long sent, const EbbState& board);

/// Where an emergency stop (ES) left the board: `line` is the first command not completed; `mid`
/// when the board stopped inside that move, `fraction` of it done. Searched among commands [lo, hi]
/// (ES drops the FIFO, so acknowledged commands may not have run); the board's QS must lie on the
/// move's straight line to within a step. nullopt when it lies on none.
struct EbbCut {
    std::size_t line = 0;
    bool mid = false;
    double fraction = 0;
};
std::optional<EbbCut> ebb_locate_cut(const std::vector<EbbState>& end_states, long lo, long hi, const std::array<std::int64_t, 2>& qs);
/// The rest of move `command` from the board's position `qs` to its end `to`, at the move's own
/// speed: "SM,ms,d1,d2" (ms ≥ 1). Empty when nothing is left.
std::string ebb_finish_move(std::string_view command, double fraction, const std::array<std::int64_t, 2>& qs,
                            const std::array<std::int64_t, 2>& to);

/// "QS" data line "m1,m2" → steps; nullopt when it is not one.
std::optional<std::array<std::int64_t, 2>> parse_ebb_qs(std::string_view line);

enum class EbbPhase { Connecting, Streaming, Draining, Done, Failed };

/// "SP,1,<ms>" and "SP,0,<ms>": pen up and down with the time the servo needs.
std::string ebb_pen_up(int delay_ms = 0);
std::string ebb_pen_down(int delay_ms = 0);
/// Compares dotted versions ("2.8.1" ≥ "2.5.0").
bool ebb_version_at_least(std::string_view have, std::string_view want);

class EbbSession {
public:
    EbbSession(std::vector<StreamLine> commands, EbbOptions options, double now);
    void receive(std::string_view bytes, double now);
    std::string poll(double now);
    /// Emergency stop: `ES` now (clears the FIFO), then pen up; no more program commands.
    void abort();

    [[nodiscard]] EbbPhase phase() const { return phase_; }
    [[nodiscard]] bool finished() const { return phase_ == EbbPhase::Done || phase_ == EbbPhase::Failed; }
    [[nodiscard]] const std::string& failure() const { return failure_; }
    [[nodiscard]] const std::string& version() const { return version_; }
    [[nodiscard]] std::size_t lines_sent() const { return sent_; }
    [[nodiscard]] std::size_t lines_acked() const { return acked_; }
    [[nodiscard]] std::size_t errors() const { return errors_; }
    [[nodiscard]] long last_acked_index() const { return last_acked_index_; }
    /// Highest program index written so far (−1: none).
    [[nodiscard]] long last_sent_index() const { return last_sent_index_; }
    /// Data lines (not OK, not errors) that answered queries among the commands, e.g. QS, QP.
    [[nodiscard]] const std::vector<std::string>& query_data() const { return data_; }

private:
    void handle_line(std::string_view line);
    void fail(std::string why);

    std::vector<StreamLine> commands_;
    EbbOptions opt_;
    EbbPhase phase_ = EbbPhase::Connecting;
    std::string failure_, version_, rx_;
    struct Pending {
        std::string text;
        long index;
        bool query;  // QM: answered with data only
        std::size_t slot;  // position in commands_ (for the end state)
    };
    [[nodiscard]] bool may_send(std::size_t slot) const;
    std::deque<Pending> pending_;
    std::size_t cursor_ = 0, sent_ = 0, acked_ = 0, errors_ = 0;
    long last_acked_index_ = -1, last_sent_index_ = -1;
    std::vector<EbbState> states_;     // end state per command
    std::vector<bool> effect_;         // command changes steps or pen
    std::optional<std::size_t> acked_slot_;
    std::vector<std::string> data_;
    bool flushed_ = false;
    double started_, last_rx_, last_poll_ = -1e9, last_v_ = -1e9;
    bool aborting_ = false;
};

}  // namespace ductus::link
