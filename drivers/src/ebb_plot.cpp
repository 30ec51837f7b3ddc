#include "ductus/drivers/ebb_plot.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <memory>

namespace ductus::drivers {
namespace {

/// The program's own pen command (its servo delay included), else a bare one.
std::string program_pen_line(const std::vector<std::string>& program, bool up) {
    for (const auto& l : program) {
        const link::EbbEffect e = link::ebb_command_effect(l);
        if (e.pen_up && *e.pen_up == up && !e.moves()) return l;
    }
    return up ? link::ebb_pen_up() : link::ebb_pen_down();
}

std::string with_journal(const std::string& what, const JournalWriter* journal) {
    return journal ? what + "; progress is kept in " + journal->path() + ": continue with ductus plot --resume " + journal->path() : what;
}

/// Runs one EbbSession to its end over the transport; the callbacks see it every cycle.
class Runner {
public:
    Runner(Transport& t, const Clock& clock, const EbbPlotJob& job, const PlotHooks& hooks)
        : t_(t), clock_(clock), job_(job), hooks_(hooks) {}

    /// `before_write(s)` runs after poll() and before its bytes go out (the journal records "sent" then).
    template <class BeforeWrite, class Cycle>
    void run(link::EbbSession& s, BeforeWrite before_write, Cycle cycle) {
        std::array<char, 2048> buf{};
        while (!s.finished()) {
            const std::string out = s.poll(clock_.now());
            before_write(s);
            if (!out.empty()) t_.write(out);
            const std::size_t n = t_.read(buf, job_.poll_s);
            if (n) s.receive({buf.data(), n}, clock_.now());
            cycle(s);
        }
    }
    /// A short exchange (connect, idle, queries) with no program commands in it.
    link::EbbSession query(std::vector<link::StreamLine> commands, bool flush) {
        link::EbbOptions o = job_.options;
        o.flush_partial_line = flush;
        link::EbbSession s(std::move(commands), o, clock_.now());
        run(s, [](const link::EbbSession&) {}, [&](const link::EbbSession& x) { progress(x, "connecting", -1); });
        if (s.phase() == link::EbbPhase::Failed) throw WorkError(s.failure());
        return s;
    }
    void progress(const link::EbbSession& s, const std::string& state, long base) {
        if (!hooks_.progress || clock_.now() - last_progress_ < 0.1) return;
        last_progress_ = clock_.now();
        PlotProgress p;
        p.total = job_.lines.size();
        const long k = std::max(base, s.last_acked_index());
        p.acked = static_cast<std::size_t>(k + 1);
        if (k >= 0 && static_cast<std::size_t>(k) < job_.planned_end_s.size() && job_.estimated_s > 0) {
            p.fraction = std::min(1.0, job_.planned_end_s[static_cast<std::size_t>(k)] / job_.estimated_s);
            p.eta_s = std::max(0.0, job_.estimated_s - job_.planned_end_s[static_cast<std::size_t>(k)]);
        } else if (p.total) {
            p.fraction = static_cast<double>(p.acked) / static_cast<double>(p.total);
        }
        p.state = state;
        hooks_.progress(p);
    }

private:
    Transport& t_;
    const Clock& clock_;
    const EbbPlotJob& job_;
    const PlotHooks& hooks_;
    double last_progress_ = -1e9;
};

}  // namespace

std::vector<std::string> ebb_resume_preamble(const std::vector<std::string>& program, const link::EbbState& at,
                                             std::optional<bool> board_pen_up) {
    std::vector<std::string> out;
    if (!board_pen_up || !*board_pen_up) out.push_back(program_pen_line(program, true));
    if (at.pen_up && !*at.pen_up) out.push_back(program_pen_line(program, false));
    return out;
}

std::vector<std::string> ebb_exchange(Transport& t, const Clock& clock, const std::vector<std::string>& commands,
                                      const link::EbbOptions& options, double poll_s) {
    EbbPlotJob job;
    job.options = options;
    job.poll_s = poll_s;
    const PlotHooks hooks;
    Runner runner(t, clock, job, hooks);
    std::vector<link::StreamLine> lines;
    for (const auto& c : commands) lines.push_back({c, -1});
    return runner.query(std::move(lines), false).query_data();
}

PlotResult plot_ebb(Transport& t, const Clock& clock, const EbbPlotJob& job, const PlotHooks& hooks) {
    PlotResult result;
    result.estimated_s = job.estimated_s;
    std::unique_ptr<JournalWriter> journal;
    Runner runner(t, clock, job, hooks);
    const double started = clock.now();
    long first = 0;  // first program command of this run
    std::vector<link::StreamLine> lines;
    try {
        const bool resuming = job.resume && job.resume->state.sent >= 0;
        if (job.resume && job.resume->state.done) {
            result.completed = true;
            return result;
        }
        if (resuming) {
            for (std::size_t i = 0; i < job.lines.size(); ++i) {
                if (!link::ebb_command_effect(job.lines[i]).counted) {
                    throw WorkError("cannot resume: program command " + std::to_string(i + 1) + " '" + job.lines[i] +
                                    "' moves by an amount the command does not state, so the step position cannot be matched "
                                    "to the program (the journal is kept)");
                }
            }
            // The board runs its FIFO to the end without us: wait until it is idle, then ask where it is.
            if (!job.journal_path.empty()) journal = std::make_unique<JournalWriter>(job.journal_path);
            runner.query({}, true);
            const link::EbbSession q = runner.query({{"QS", -1}, {"QP", -1}}, false);
            std::optional<std::array<std::int64_t, 2>> qs;
            std::optional<bool> pen_up;
            for (const auto& d : q.query_data()) {
                if (auto v = link::parse_ebb_qs(d)) qs = v;
                else if (d == "0" || d == "1") pen_up = d == "1";
            }
            if (!qs) throw WorkError("the EiBotBoard did not report its step position (QS)");
            const auto states = link::ebb_end_states(job.lines);
            const Journal& j = *job.resume;
            if (j.state.stopped) {
                // After an emergency stop: the board stands where ES left it, maybe inside a move.
                const auto& stop = *j.state.stopped;
                const std::array<std::int64_t, 2> at_stop{std::llround(stop.position.x), std::llround(stop.position.y)};
                if (*qs != at_stop) {
                    throw WorkError("the EiBotBoard's step position " + std::to_string((*qs)[0]) + "," + std::to_string((*qs)[1]) +
                                    " is not where the stop left it (" + std::to_string(at_stop[0]) + "," + std::to_string(at_stop[1]) +
                                    "): were its motors moved by hand or was it power-cycled? The journal is kept.");
                }
                const long line = static_cast<long>(stop.line);
                const link::EbbState before = line > 0 ? states[static_cast<std::size_t>(line - 1)] : link::EbbState{};
                first = stop.mid_line ? line + 1 : line;
                if (journal) journal->progress(first - 1, first - 1);
                if (static_cast<std::size_t>(line) < job.lines.size()) {
                    for (auto& l : ebb_resume_preamble(job.lines, before, pen_up)) lines.push_back({std::move(l), -1});
                    if (stop.mid_line) {
                        // Finish the move ES cut, at its own speed, rather than redraw or skip it.
                        const auto cut = link::ebb_locate_cut(states, line, line, *qs);
                        const std::string rest = link::ebb_finish_move(job.lines[static_cast<std::size_t>(line)], cut ? cut->fraction : 0.0, *qs,
                                                                       states[static_cast<std::size_t>(line)].steps);
                        if (!rest.empty()) lines.push_back({rest, -1});
                    }
                }
            } else {
                const auto k = link::ebb_resume_point(states, j.state.acked, j.state.sent, {*qs, pen_up});
                if (!k) {
                    throw WorkError("cannot tell how far the EiBotBoard got: its step position " + std::to_string((*qs)[0]) + "," +
                                    std::to_string((*qs)[1]) + " is the end of none of program commands " +
                                    std::to_string(j.state.acked + 2) + "…" + std::to_string(j.state.sent + 1) +
                                    " that were in flight. Was it power-cycled, or its motors moved by hand? The journal is kept.");
                }
                first = *k + 1;
                // From here the resume point is certain: record it, so an interrupted resume starts from it.
                if (journal) journal->progress(*k, *k);
                const link::EbbState at = *k >= 0 ? states[static_cast<std::size_t>(*k)] : link::EbbState{};
                if (static_cast<std::size_t>(first) < job.lines.size()) {
                    for (auto& l : ebb_resume_preamble(job.lines, at, pen_up)) lines.push_back({std::move(l), -1});
                }
            }
        } else {
            if (!job.journal_path.empty()) journal = std::make_unique<JournalWriter>(job.journal_path, job.header);
            // Count steps from the program's start: QS after a disconnect is then the program's own position.
            // (A resume of a plot that never got past its start flushes what the break may have left.)
            runner.query({{"CS", -1}}, job.resume.has_value());
        }
    } catch (const TransportClosed& e) {
        throw TransportClosed(with_journal(e.what(), journal.get()));
    } catch (const link::LinkTimeout& e) {
        throw link::LinkTimeout(with_journal(e.what(), journal.get()));
    }
    result.resumed_at = static_cast<std::size_t>(first);
    // The program runs in parts split at its pauses: the board has no pause command, so the host
    // sends up to a pause, lets the FIFO run out, waits for the user, and goes on. A resume that
    // starts at a pause waits there again (the journal records no progress past an unanswered pause).
    std::vector<std::size_t> ends;  // where each part ends (exclusive)
    for (const PlotPause& p : job.pauses)
        if (static_cast<long>(p.line) >= first && p.line < job.lines.size()) ends.push_back(p.line);
    ends.push_back(job.lines.size());
    std::size_t start = static_cast<std::size_t>(first);
    bool aborted = false;
    std::optional<link::EbbSession> last;
    long base = first - 1;  // of the last part streamed
    for (const std::size_t end : ends) {
        for (std::size_t i = start; i < end; ++i) lines.push_back({job.lines[i], static_cast<long>(i)});
        base = static_cast<long>(start) - 1;
        if (!lines.empty()) {
            last.emplace(std::move(lines), job.options, clock.now());
            lines.clear();
            link::EbbSession& s = *last;
            try {
                runner.run(
                    s,
                    [&](const link::EbbSession& x) {
                        if (journal) journal->progress(std::max(base, x.last_acked_index()), std::max(base, x.last_sent_index()));
                    },
                    [&](link::EbbSession& x) {
                        const Interrupt in = hooks.interrupt ? hooks.interrupt() : Interrupt::none;
                        if (in != Interrupt::none && !aborted) {
                            // The EBB has no feed hold that keeps the FIFO: stop now, pen up.
                            x.abort();
                            aborted = true;
                        }
                        if (journal) journal->progress(std::max(base, x.last_acked_index()), std::max(base, x.last_sent_index()));
                        runner.progress(x, aborted ? "stopping" : (x.phase() == link::EbbPhase::Connecting ? "connecting" : "run"), base);
                    });
            } catch (const TransportClosed& e) {
                throw TransportClosed(with_journal(e.what(), journal.get()));
            } catch (const link::LinkTimeout& e) {
                throw link::LinkTimeout(with_journal(e.what(), journal.get()));
            }
            result.lines_sent += s.lines_sent();
            result.ok += s.lines_acked();
            result.errors += s.errors();
            if (aborted || s.phase() != link::EbbPhase::Done) break;
        }
        if (end >= job.lines.size()) break;
        // The pause before line `end`: wait until the board has run its FIFO out, then ask.
        const auto pause = std::find_if(job.pauses.begin(), job.pauses.end(), [&](const PlotPause& p) { return p.line == end; });
        try {
            runner.query({}, true);
        } catch (const TransportClosed& e) {
            throw TransportClosed(with_journal(e.what(), journal.get()));
        } catch (const link::LinkTimeout& e) {
            throw link::LinkTimeout(with_journal(e.what(), journal.get()));
        }
        if (hooks.on_pause) hooks.on_pause(*pause, static_cast<std::size_t>(pause - job.pauses.begin()) + 1, job.pauses.size());
        HoldChoice c = HoldChoice::resume;
        while (hooks.pause_choice) {
            c = hooks.pause_choice();
            if (hooks.interrupt && hooks.interrupt() != Interrupt::none) c = HoldChoice::abort;
            if (c != HoldChoice::pending) break;
            std::array<char, 256> drain{};
            (void)t.read(drain, job.poll_s);  // nothing is expected; keeps the wait from spinning
        }
        if (c == HoldChoice::abort) {
            // The board stands parked with the pen up; the journal ends before the pause, so a resume asks again.
            result.failure = "stopped at pause " + std::to_string(pause - job.pauses.begin() + 1) + " (" + pause->message + ")";
            result.duration_s = clock.now() - started;
            result.aborted = true;
            return result;
        }
        ++result.pauses;
        if (pause->kind == "pen-change") ++result.pen_changes;
        start = end;
    }
    if (!last) {  // nothing left to send (a resume at the very end)
        result.completed = true;
        if (journal) journal->done();
        result.duration_s = clock.now() - started;
        return result;
    }
    const link::EbbSession& s = *last;
    if (aborted && s.phase() == link::EbbPhase::Done) {
        // Where ES left the board, so that --resume can finish the cut move and go on.
        try {
            const link::EbbSession q = runner.query({{"QS", -1}}, false);
            for (const auto& d : q.query_data()) {
                const auto qs = link::parse_ebb_qs(d);
                if (!qs) continue;
                const auto states = link::ebb_end_states(job.lines);
                const long hi = std::max(base, s.last_sent_index());
                const long lo = std::max(std::max(0L, base + 1), std::max(base, s.last_acked_index()) - 8);
                if (const auto cut = link::ebb_locate_cut(states, lo, hi, *qs); cut && journal) {
                    journal->stopped({cut->line, cut->mid, {static_cast<double>((*qs)[0]), static_cast<double>((*qs)[1]), 0.0}});
                }
                break;
            }
        } catch (const WorkError&) {
            // The board went away after the stop: the journal keeps the last progress.
        }
    }
    result.duration_s = clock.now() - started;
    result.aborted = aborted;
    if (s.phase() == link::EbbPhase::Done && !aborted) {
        result.completed = true;
        if (journal) journal->done();
    } else {
        result.failure = aborted ? "stopped (ES, pen up)" : s.failure();
    }
    return result;
}

}  // namespace ductus::drivers
