#include "ductus/drivers/grbl_plot.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <memory>

namespace ductus::drivers {
namespace {

using link::GrblStreamer;
using link::GrblStreamerOptions;
using link::StreamLine;

std::string fmt_pos(const link::GrblPosition& p) {
    char buf[96];
    std::snprintf(buf, sizeof buf, "(%.3f, %.3f, %.3f)", p.x, p.y, p.z);
    return buf;
}

/// Work position from a status report: WPos, or MPos − WCO, or MPos.
link::GrblPosition work_position(const link::GrblStatus& s, const std::optional<link::GrblPosition>& wco) {
    if (s.wpos) return *s.wpos;
    link::GrblPosition p = s.mpos.value_or(link::GrblPosition{});
    if (const auto& o = s.wco ? s.wco : wco) {
        p.x -= o->x;
        p.y -= o->y;
        p.z -= o->z;
    }
    return p;
}

}  // namespace

void PlannerOccupancyMeter::note_capacity(const link::GrblStatus& s) {
    if (s.planner_free) capacity_ = std::max(capacity_, *s.planner_free);
}

void PlannerOccupancyMeter::add(const link::GrblStatus& s, bool draining) {
    if (!s.planner_free) return;
    reported_ = true;
    note_capacity(s);
    // Only while moving and while the program lets the planner fill: Idle inside the drawing is a
    // dwell, Hold a pause or a feed hold, and before a pen command, a dwell or the end GRBL empties
    // its planner on purpose (the program's doing, not the link's).
    samples_.push_back({*s.planner_free, s.rx_free.value_or(0), s.base_state() == "Run" && !draining});
}

std::optional<PlannerOccupancy> PlannerOccupancyMeter::result() const {
    // The drawing: from the first report with a block queued to the last (the idle start and end
    // are left out, and so are the Idle and Hold reports inside it).
    auto used = [&](const Sample& x) { return capacity_ - x.free; };
    std::size_t first = samples_.size(), last = 0;
    for (std::size_t i = 0; i < samples_.size(); ++i) {
        if (used(samples_[i]) <= 0) continue;
        first = std::min(first, i);
        last = i;
    }
    if (first == samples_.size()) return std::nullopt;
    PlannerOccupancy o;
    o.capacity = capacity_;
    o.threshold = std::max(1, capacity_ - 3);
    o.min_used = capacity_;
    o.min_rx_free = std::numeric_limits<int>::max();
    double sum = 0;
    std::size_t full = 0;
    for (std::size_t i = first; i <= last; ++i) {
        const Sample& x = samples_[i];
        if (!x.counted) continue;
        ++o.samples;
        sum += used(x);
        o.min_used = std::min(o.min_used, used(x));
        o.min_rx_free = std::min(o.min_rx_free, x.rx_free);
        if (used(x) >= o.threshold) ++full;
    }
    if (o.samples == 0) return std::nullopt;
    o.mean_used = sum / static_cast<double>(o.samples);
    o.fraction_at_least_threshold = static_cast<double>(full) / static_cast<double>(o.samples);
    return o;
}

namespace {

class Session {
public:
    Session(Transport& t, const Clock& c, const GrblPlotJob& job, const PlotHooks& hooks)
        : t_(t), clock_(c), job_(job), hooks_(hooks) {}

    PlotResult run();

private:
    /// One cycle: interrupts are the caller's; here bytes out (journal first), bytes in.
    void cycle(GrblStreamer& s) {
        const std::string out = s.poll(clock_.now());
        record(s);
        if (!out.empty()) t_.write(out);
        const std::size_t n = t_.read(buf_, job_.poll_s);
        if (n > 0) s.receive({buf_.data(), n}, clock_.now());
        const bool draining = s.planner_draining();
        for (const auto& e : s.take_events()) handle(e, draining);
        if (s.last_status() && s.last_status()->wco) wco_ = s.last_status()->wco;
        record(s);
        if (hooks_.observe) hooks_.observe(s);
    }

    void record(const GrblStreamer& s) {
        acked_ = std::max(acked_, s.last_acked_index());
        sent_ = std::max(sent_, s.last_sent_index());
        if (journal_) journal_->progress(acked_, sent_);
    }

    void handle(const link::GrblEvent& e, bool draining) {
        using K = link::GrblEvent::Kind;
        // GRBL's check mode ($C) says "Enabled" and "Disabled": information, not a warning.
        if (e.kind == K::Message && (e.text == "Enabled" || e.text == "Disabled")) {
            if (hooks_.info) hooks_.info("device: check mode " + std::string(e.text == "Enabled" ? "on" : "off"));
        } else if (e.kind == K::Message && e.text != "Pgm End") {
            warn("device: " + e.text);
        }
        if (e.kind == K::Error) {
            char buf[64];
            std::snprintf(buf, sizeof buf, "error:%d", e.code);
            warn("program line " + std::to_string(e.index + 1) + ": " + buf + " (" +
                 std::string(link::grbl_error_message(e.code)) + ") for '" + e.text + "'");
        }
        if (e.kind == K::Status) {
            state_ = e.status.state;
            last_status_at_ = clock_.now();
            if (metering_) meter_.add(e.status, draining);
        }
    }

    void warn(const std::string& w) {
        result_.warnings.push_back(w);
        if (hooks_.warn) hooks_.warn(w);
    }

    void progress(const GrblStreamer& s) {
        if (!hooks_.progress) return;
        const double now = clock_.now();
        if (now - last_progress_ < 0.1 && !s.finished()) return;
        last_progress_ = now;
        PlotProgress p;
        p.total = job_.lines.size();
        p.acked = acked_ < 0 ? 0 : static_cast<std::size_t>(acked_ + 1);
        if (!job_.planned_end_s.empty() && job_.estimated_s > 0 && acked_ >= 0) {
            p.fraction = std::clamp(job_.planned_end_s[static_cast<std::size_t>(acked_)] / job_.estimated_s, 0.0, 1.0);
            p.eta_s = std::max(0.0, job_.estimated_s - job_.planned_end_s[static_cast<std::size_t>(acked_)]);
        } else if (p.total > 0) {
            p.fraction = static_cast<double>(p.acked) / static_cast<double>(p.total);
        }
        p.state = s.holding() ? "Hold" : (state_.empty() ? std::string(link::phase_name(s.phase())) : state_);
        hooks_.progress(p);
    }

    GrblStreamerOptions base_options() const {
        GrblStreamerOptions o = job_.options;
        o.wait_for_welcome = o.wait_for_welcome || t_.resets_on_open();
        return o;
    }

    /// Waits until the device has run everything it holds and reports Idle; returns its status.
    link::GrblStatus settle(bool after_reset) {
        GrblStreamerOptions o = base_options();
        o.read_settings = false;
        o.check_first = false;
        o.unlock_alarm = o.unlock_alarm || after_reset;  // the caller may allow $X (after an alarm, on resume)
        if (after_reset) o.wait_for_welcome = true;
        GrblStreamer s({}, o, clock_.now());
        // A device held at rest (at an M0 of a plot that was cut off, or a feed hold) runs nothing
        // more until cycle start: it is as settled as it gets, and the reset that follows clears it.
        auto held = [&] { return s.last_status() && s.last_status()->state == "Hold:0"; };
        while (!s.finished() && !held()) cycle(s);
        if (s.phase() == link::GrblPhase::Failed) throw WorkError(s.failure());
        if (held()) return *s.last_status();
        link::GrblStatus st = s.last_status().value_or(link::GrblStatus{});
        // GRBL reports Idle during a G4 dwell and while an M3/M5 waits for its planner to empty,
        // with program lines still unread in its receive buffer: one Idle report does not mean it
        // is done (the soak found a resume that restarted three lines the device then ran too).
        // Idle counts once it lasts, at rest, longer than the program's longest dwell.
        const double window = max_dwell_s() + 0.3;
        GrblStreamerOptions again = base_options();
        again.read_settings = false;
        again.check_first = false;
        again.wait_for_welcome = false;
        double since = clock_.now();
        while (clock_.now() - since < window) {
            GrblStreamer probe({}, again, clock_.now());
            while (!probe.finished()) cycle(probe);
            if (probe.phase() == link::GrblPhase::Failed) throw WorkError(probe.failure());
            const link::GrblStatus now = probe.last_status().value_or(link::GrblStatus{});
            const auto a = work_position(st, wco_), b = work_position(now, wco_);
            if (now.base_state() != "Idle" || std::abs(a.x - b.x) > 1e-4 || std::abs(a.y - b.y) > 1e-4 || std::abs(a.z - b.z) > 1e-4) {
                since = clock_.now();
            }
            st = now;
        }
        return st;
    }

    /// The longest G4 dwell of the program, in seconds (GRBL 1.1: P in seconds).
    double max_dwell_s() const {
        double longest = 0;
        for (const auto& l : job_.lines) {
            const std::string c = link::grbl_canonical_length_text(l);
            if (!c.starts_with("G4")) continue;
            if (const auto p = c.find('P'); p != std::string::npos) longest = std::max(longest, std::atof(c.c_str() + p + 1));
        }
        return std::min(longest, 60.0);
    }

    /// `hi` lowered to the first program pause after line `acked` before it: an M0 is answered only
    /// once the user went on, so one without its answer was not passed (the device stands at the
    /// same place before and after it, and a resume must stop there again).
    std::size_t cap_at_pause(long acked, std::size_t hi) const {
        for (const PlotPause& p : job_.pauses)
            if (static_cast<long>(p.line) > acked && p.line < hi) return p.line;
        return hi;
    }
    /// The pause at `line`, if the program has one.
    const PlotPause* pause_at(long line) const {
        for (const PlotPause& p : job_.pauses)
            if (static_cast<long>(p.line) == line) return &p;
        return nullptr;
    }
    std::size_t pause_number(const PlotPause& p) const { return static_cast<std::size_t>(&p - job_.pauses.data()) + 1; }

    link::ResumePoint locate(const Journal& j, const link::GrblStatus& st);
    void stop_safely(GrblStreamer& s, const std::string& why);
    std::size_t lower_bound_executed() const;

    Transport& t_;
    const Clock& clock_;
    const GrblPlotJob& job_;
    const PlotHooks& hooks_;
    PlotResult result_;
    std::unique_ptr<JournalWriter> journal_;
    std::vector<link::GcodeState> states_;
    std::optional<link::GrblPosition> wco_;
    std::array<char, 4096> buf_{};
    long acked_ = -1, sent_ = -1;
    std::string state_;
    double last_progress_ = -1e9, last_status_at_ = -1e9;
    PlannerOccupancyMeter meter_;
    bool metering_ = false;  ///< status reports count for the occupancy (the program streaming, no stop under way)
};

}  // namespace

namespace {

std::size_t Session::lower_bound_executed() const {
    // GRBL's planner holds at most 16 motion blocks; everything acknowledged before them has run.
    long k = acked_;
    int motion = 0;
    while (k >= 0 && motion < 17) {
        if (link::gcode_is_motion(job_.lines[static_cast<std::size_t>(k)])) ++motion;
        --k;
    }
    return static_cast<std::size_t>(std::max(0L, k + 1));
}

link::ResumePoint Session::locate(const Journal& j, const link::GrblStatus& st) {
    const link::GrblPosition p = work_position(st, wco_);
    if (j.state.stopped) {
        const auto& at = *j.state.stopped;
        const link::GrblPosition want = at.mid_line ? at.position : link::GrblPosition{states_[at.line].x, states_[at.line].y, states_[at.line].z};
        // After a stop the machine was parked on purpose; anywhere else is worth a word.
        const auto park = link::gcode_states(job_.stop_lines).back();
        const bool parked = std::abs(park.x - p.x) <= 0.05 && std::abs(park.y - p.y) <= 0.05;
        if (!parked && (std::abs(want.x - p.x) > 0.05 || std::abs(want.y - p.y) > 0.05)) {
            warn("the device is at " + fmt_pos(p) + ", not where the plot was stopped " + fmt_pos(want) +
                 "; it travels there first");
        }
        return at;
    }
    const std::size_t lo = static_cast<std::size_t>(j.state.acked + 1);
    const std::size_t hi = cap_at_pause(j.state.acked, static_cast<std::size_t>(j.state.sent + 1));
    // Lines up to the last acknowledged one are in the device; lines written after it may or may not
    // have arrived. The position (and the spindle, i.e. the servo pen) says how far it got.
    const auto found = link::locate_resume_point(job_.lines, states_, lo, hi, p, st.spindle);
    if (found && !found->mid_line) return *found;
    // A reset while moving (an alarm, a glitch) throws away what the planner held: lines acknowledged
    // but not yet run, up to its 16 blocks before the journal's last ack, and it leaves the spindle
    // (a servo pen) off and maybe the machine part-way along a segment. Look there, by position alone:
    // the latest line end, else a point on a motion line (resumed from that point). Not when the
    // machine sits at the park position: a stop parked it there on purpose, and a match by position
    // alone would take the park for some early line end (and repeat everything after it).
    const auto park = link::gcode_states(job_.stop_lines).back();
    const bool parked = !job_.stop_lines.empty() && std::abs(park.x - p.x) <= 0.05 && std::abs(park.y - p.y) <= 0.05;
    if (!parked) {
        std::size_t wide = lo;
        for (int motion = 0; wide > 0 && motion < 17;) {
            --wide;
            if (link::gcode_is_motion(job_.lines[wide])) ++motion;
        }
        for (std::size_t k = std::min(hi, job_.lines.size()) + 1; k-- > wide;) {
            if (std::abs(states_[k].x - p.x) <= 0.02 && std::abs(states_[k].y - p.y) <= 0.02 && std::abs(states_[k].z - p.z) <= 0.02) {
                if (k < lo) warn("the device is at the end of program line " + std::to_string(k) + ", before the journal's last acknowledged line " +
                                 std::to_string(lo) + " (it was reset with lines in its planner); resuming from there");
                // Near an end is not at it: a reset can stop the machine a step or two short (or step
                // rounding put the end there). Finish the motion line that ends there from where the
                // machine is; a move of no whole step costs nothing.
                if (states_[k].same_place(link::GcodeState{.x = p.x, .y = p.y, .z = p.z, .spindle = states_[k].spindle}, 0.0015)) {
                    return link::ResumePoint{k, false, p};
                }
                std::size_t last_motion = k;
                while (last_motion > 0 && !link::gcode_is_motion(job_.lines[last_motion - 1])) --last_motion;
                if (last_motion == 0) return link::ResumePoint{k, false, p};
                return link::ResumePoint{last_motion - 1, true, p};
            }
        }
        if (auto mid = link::locate_resume_point(job_.lines, states_, wide, hi, p, 0.0); mid && mid->mid_line) {
            warn("the device stopped part-way along program line " + std::to_string(mid->line + 1) + " at " + fmt_pos(p) +
                 " (a reset while moving); resuming from that point");
            return *mid;
        }
    }
    if (lo == hi) {
        warn("the device is at " + fmt_pos(p) + ", not at the end of program line " + std::to_string(lo) +
             " where the journal stops; it travels there first");
        return link::ResumePoint{lo, false, p};
    }
    throw WorkError("cannot tell how far the device got: its position " + fmt_pos(p) + " is the end of none of program lines " +
                    std::to_string(lo + 1) + "…" + std::to_string(hi) +
                    " that were in flight. Was it reset or moved? Put it back at a known line end and resume again.");
}

void Session::stop_safely(GrblStreamer& s, const std::string& why) {
    metering_ = false;  // the hold, the reset and the park are no part of the drawing
    // 1. Feed hold: decelerate on the path, position kept. A streamer that already failed (error:N)
    //    no longer talks, so a bare monitor watches the machine come to rest.
    const double t0 = clock_.now();
    GrblStreamerOptions mo = base_options();
    mo.read_settings = false;
    mo.check_first = false;
    mo.wait_for_welcome = false;
    GrblStreamer monitor({}, mo, t0);
    const bool use_monitor = s.finished();
    if (use_monitor) {
        t_.write("!");
    } else {
        if (!s.holding()) s.feed_hold();
        s.stop();
    }
    while (true) {
        // The streamer may fail while the machine slows down (the last lines behind an error are
        // answered): from then on the monitor asks for the reports.
        GrblStreamer& w = s.finished() ? monitor : s;
        cycle(w);
        const auto& st = w.last_status();
        // A report to a query sent after the hold: at rest when it says Hold:0 (or Idle).
        if (st && last_status_at_ > t0 + job_.options.status_interval_s * 1.5 && (st->state == "Hold:0" || st->state == "Idle")) break;
        if (s.alarms() > 0 || w.alarms() > 0) break;
        if (clock_.now() - t0 > job_.hold_timeout_s) throw link::LinkTimeout("the machine did not come to a stop within the hold timeout");
    }
    // 2. Where did it stop? Record it so --resume continues from exactly there.
    const GrblStreamer& w = s.finished() ? monitor : s;
    if (w.last_status() && s.alarms() == 0) {
        const auto pos = work_position(*w.last_status(), wco_);
        const std::size_t lo = lower_bound_executed();
        const std::size_t hi = cap_at_pause(acked_, static_cast<std::size_t>(sent_ + 1));
        // Prefer a line end; else the segment it stopped on.
        auto at = link::locate_resume_point(job_.lines, states_, lo, std::min(hi, job_.lines.size()), pos, w.last_status()->spindle, 0.02);
        if (!at) at = link::locate_resume_point(job_.lines, states_, lo, std::min(hi, job_.lines.size()), pos, 0.0, 0.02);
        if (!at) {
            // Servo pens: the spindle may read differently while held; match on position only.
            for (std::size_t k = lo; k <= std::min(hi, job_.lines.size()) && !at; ++k) {
                if (std::abs(states_[k].x - pos.x) <= 0.02 && std::abs(states_[k].y - pos.y) <= 0.02) at = link::ResumePoint{k, false, pos};
            }
        }
        if (at) {
            result_.stopped_at = *at;
            if (journal_) journal_->stopped(*at);
        } else {
            warn("could not place the stop position " + fmt_pos(pos) + " on the program; resume will reconcile by position");
        }
    }
    // 3. Reset (clears the buffers; after a hold GRBL keeps the position), unlock, pen up, park.
    if (use_monitor) {
        t_.write(std::string(1, '\x18'));
    } else {
        s.soft_reset();
        cycle(s);
    }
    GrblStreamerOptions o = base_options();
    o.read_settings = false;
    o.check_first = false;
    o.unlock_alarm = true;
    o.wait_for_welcome = true;
    o.distinct_tol_mm = 0;
    std::vector<StreamLine> lines;
    for (const auto& l : job_.stop_lines) lines.push_back({l, -1});
    GrblStreamer park(std::move(lines), o, clock_.now());
    while (!park.finished()) cycle(park);
    if (park.phase() == link::GrblPhase::Failed) warn("pen up and park failed: " + park.failure());
    result_.aborted = true;
    result_.failure = why;
}

PlotResult Session::run() {
    const double started = clock_.now();
    result_.estimated_s = job_.estimated_s;
    states_ = link::gcode_states(job_.lines);
    std::size_t first = 0;
    link::GcodeState initial;
    std::vector<StreamLine> lines;
    if (job_.resume) {
        const Journal& j = *job_.resume;
        if (j.state.done) {
            result_.completed = true;
            return result_;
        }
        // Let the device finish what it holds, see where it is, then clear any half line with a reset.
        // The journal is opened only once the resume point is known: a resume that is itself cut off
        // while settling must leave the journal as it was (recording the settle's empty progress
        // would send the next resume back to line 1, repeating everything).
        const link::GrblStatus st = settle(false);
        const link::ResumePoint at = locate(j, st);
        if (!job_.journal_path.empty()) journal_ = std::make_unique<JournalWriter>(job_.journal_path);
        first = at.line;
        acked_ = sent_ = static_cast<long>(first) - 1;
        if (journal_) journal_->progress(acked_, sent_);
        t_.write(std::string(1, '\x18'));
        const auto pos = work_position(st, wco_);
        initial = states_[first];
        initial.x = pos.x;
        initial.y = pos.y;
        initial.z = pos.z;
        initial.spindle = 0;  // a reset stops the spindle
        for (const auto& l : link::resume_preamble(job_.lines, states_, at)) lines.push_back({l, -1});
    } else if (!job_.journal_path.empty()) {
        journal_ = std::make_unique<JournalWriter>(job_.journal_path, job_.header);
    }
    result_.resumed_at = first;
    for (std::size_t k = first; k < job_.lines.size(); ++k) lines.push_back({job_.lines[k], static_cast<long>(k)});

    GrblStreamerOptions o = base_options();
    o.initial = initial;
    if (job_.resume) {
        o.wait_for_welcome = true;  // after our reset
        o.unlock_alarm = true;
    }
    GrblStreamer s(std::move(lines), o, clock_.now());
    bool settings_checked = false, on_hold = false;
    const PlotPause* pausing = nullptr;  // the program pause the device holds at
    long passed_pause = -1;              // the last pause line the user went on from
    const double stream_started = clock_.now();
    metering_ = true;
    try {
        while (!s.finished()) {
            const Interrupt in = hooks_.interrupt ? hooks_.interrupt() : Interrupt::none;
            if (in == Interrupt::terminate) {
                stop_safely(s, "stopped by a termination signal");
                break;
            }
            if (in == Interrupt::hold && !on_hold) {
                s.feed_hold();
                on_hold = true;
                if (hooks_.on_hold) hooks_.on_hold();
            }
            // A program pause: the device holds (Hold:0) at an M0 with everything before it done.
            if (!on_hold && !pausing && state_ == "Hold:0" && sent_ > acked_) {
                if (const PlotPause* p = pause_at(acked_ + 1); p && static_cast<long>(p->line) != passed_pause) {
                    pausing = p;
                    if (hooks_.on_pause) hooks_.on_pause(*p, pause_number(*p), job_.pauses.size());
                }
            }
            if (pausing) {
                const HoldChoice c = hooks_.pause_choice ? hooks_.pause_choice() : HoldChoice::resume;
                if (c == HoldChoice::resume) {
                    s.resume();
                    passed_pause = static_cast<long>(pausing->line);
                    ++result_.pauses;
                    if (pausing->kind == "pen-change") ++result_.pen_changes;
                    pausing = nullptr;
                } else if (c == HoldChoice::abort) {
                    stop_safely(s, "stopped at pause " + std::to_string(pause_number(*pausing)) + " (" + pausing->message + ")");
                    break;
                }
            }
            if (on_hold) {
                const HoldChoice c = hooks_.hold_choice ? hooks_.hold_choice() : HoldChoice::abort;
                if (c == HoldChoice::resume) {
                    s.resume();
                    on_hold = false;
                } else if (c == HoldChoice::abort) {
                    stop_safely(s, "aborted by the user");
                    break;
                }
            }
            cycle(s);
            progress(s);
            if (!settings_checked && s.phase() != link::GrblPhase::Connecting && s.phase() != link::GrblPhase::Settings) {
                settings_checked = true;
                // Before any program line: the connect report shows the planner empty, i.e. its capacity.
                if (s.last_status()) meter_.note_capacity(*s.last_status());
                result_.settings = s.settings();
                if (hooks_.check_settings && !s.settings().empty()) {
                    for (const auto& w : hooks_.check_settings(s.settings())) warn(w);
                }
                if (hooks_.refuse_settings && !s.settings().empty()) {
                    if (std::string why = hooks_.refuse_settings(s.settings()); !why.empty()) {
                        // Nothing of the program has gone out yet: stop here.
                        s.stop();
                        result_.failure = std::move(why);
                        result_.aborted = true;
                        break;
                    }
                }
            }
            if (s.alarms() == 0 && s.errors() > 0 && !job_.options.continue_on_error && !result_.aborted) {
                // Stop on error: the pen must not stay down; keep the journal for a resume. At once, not
                // after the lines behind the rejected one are answered: GRBL's planner runs behind its
                // parser, so a hold now usually stops the machine before it reaches the rejected line,
                // and the reset then drops everything after it (the resume sends it all again, in order).
                const std::string why = s.failure();
                stop_safely(s, why);
                break;
            }
        }
    } catch (const TransportClosed& e) {
        throw TransportClosed(std::string(e.what()) + (journal_ ? "; progress is kept in " + journal_->path() +
                                                                      ": continue with ductus plot --resume " + journal_->path()
                                                                : ""));
    } catch (const link::LinkTimeout& e) {
        throw link::LinkTimeout(std::string(e.what()) + (journal_ ? "; progress is kept in " + journal_->path() +
                                                                        ": continue with ductus plot --resume " + journal_->path()
                                                                  : ""));
    }
    result_.lines_sent = s.lines_sent();
    result_.ok = s.lines_acked() - s.errors();
    result_.errors = s.errors();
    result_.alarms = s.alarms();
    result_.max_in_flight = s.max_in_flight_bytes();
    result_.duration_s = clock_.now() - stream_started;
    metering_ = false;
    result_.planner = meter_.result();
    result_.buffer_reported = meter_.reported();
    (void)started;
    if (s.phase() == link::GrblPhase::Done && !result_.aborted) {
        result_.completed = true;
        if (journal_) journal_->done();
    } else if (!result_.aborted) {
        result_.failure = s.failure();
    }
    progress(s);
    return result_;
}

}  // namespace

namespace {

/// A connection with no program lines: connects (and reads `$$` when asked), until the device is idle.
GrblStreamer probe(Transport& t, const Clock& clock, link::GrblStreamerOptions o, bool settings, double poll_s) {
    o.read_settings = settings;
    o.check_first = false;
    o.wait_for_welcome = o.wait_for_welcome || t.resets_on_open();
    GrblStreamer s({}, o, clock.now());
    std::array<char, 4096> buf{};
    while (!s.finished()) {
        const std::string out = s.poll(clock.now());
        if (!out.empty()) t.write(out);
        const std::size_t n = t.read(buf, poll_s);
        if (n) s.receive({buf.data(), n}, clock.now());
        s.take_events();
    }
    if (s.phase() == link::GrblPhase::Failed) throw WorkError(s.failure());
    return s;
}

}  // namespace

link::GrblStatus read_grbl_status(Transport& t, const Clock& clock, link::GrblStreamerOptions o, double poll_s) {
    const GrblStreamer s = probe(t, clock, o, false, poll_s);
    if (!s.last_status()) throw WorkError("the device sent no status report");
    return *s.last_status();
}

link::GrblSettings read_grbl_settings(Transport& t, const Clock& clock, link::GrblStreamerOptions o, double poll_s) {
    const GrblStreamer s = probe(t, clock, o, true, poll_s);
    if (s.settings().empty()) throw WorkError("the device did not list its settings ($$)");
    return s.settings();
}

PlotResult plot_grbl(Transport& transport, const Clock& clock, const GrblPlotJob& job, const PlotHooks& hooks) {
    Session s(transport, clock, job, hooks);
    return s.run();
}

}  // namespace ductus::drivers
