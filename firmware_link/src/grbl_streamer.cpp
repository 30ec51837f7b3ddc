#include "ductus/firmware_link/grbl_streamer.hpp"

#include <algorithm>
#include <cstdio>
#include <cstdlib>

namespace ductus::link {

std::string_view phase_name(GrblPhase p) {
    switch (p) {
    case GrblPhase::Connecting: return "connecting";
    case GrblPhase::Settings: return "reading settings";
    case GrblPhase::CheckEnter:
    case GrblPhase::Checking:
    case GrblPhase::CheckExit: return "checking";
    case GrblPhase::Streaming: return "streaming";
    case GrblPhase::Draining: return "finishing";
    case GrblPhase::Done: return "done";
    case GrblPhase::Failed: return "failed";
    }
    return "?";
}

GrblStreamer::GrblStreamer(std::vector<StreamLine> lines, GrblStreamerOptions options, double now)
    : lines_(std::move(lines)), opt_(std::move(options)), started_(now), last_rx_(now) {
    if (opt_.rx_buffer_size < 8) throw InputError("GRBL receive buffer must hold at least 8 bytes");
    for (auto& l : lines_) {
        while (!l.text.empty() && (l.text.back() == '\n' || l.text.back() == '\r' || l.text.back() == ' ')) l.text.pop_back();
        const std::string where = l.index >= 0 ? "program line " + std::to_string(l.index + 1) : "line '" + l.text + "'";
        if (l.text.find_first_of("\n\r") != std::string::npos) throw InputError(where + ": contains a line break");
        const std::size_t n = grbl_canonical_length_text(l.text).size();
        if (n > 79) {
            throw InputError(where + ": " + std::to_string(n) +
                             " characters after removing spaces and comments (GRBL accepts at most 79, error:11)");
        }
        if (l.text.size() + 1 > opt_.rx_buffer_size - 1) {
            throw InputError(where + ": " + std::to_string(l.text.size() + 1) + " bytes do not fit the device's " +
                             std::to_string(opt_.rx_buffer_size) + "-byte receive buffer");
        }
    }
    sent_state_ = acked_state_ = opt_.initial;
}

void GrblStreamer::fail(std::string why) {
    if (phase_ == GrblPhase::Failed) return;
    phase_ = GrblPhase::Failed;
    failure_ = std::move(why);
}

void GrblStreamer::connected(double now) {
    events_.push_back({GrblEvent::Kind::Connected, -1, 0, version_, last_status_.value_or(GrblStatus{})});
    status_sent_at_ = now;  // the probe that got us here counts as the first status query
    if (last_status_ && last_status_->base_state() == "Alarm") {
        if (!opt_.unlock_alarm) {
            fail("the device is in alarm state (unlock with $X or home with $H)");
            return;
        }
        internal_.push_back("$X");
        unlock_requested_ = true;
    }
    if (opt_.read_settings) {
        phase_ = GrblPhase::Settings;
        internal_.push_back("$$");
    } else {
        after_settings();
    }
}

void GrblStreamer::after_settings() {
    if (opt_.check_first) {
        phase_ = GrblPhase::CheckEnter;
        internal_.push_back("$C");
    } else {
        phase_ = GrblPhase::Streaming;
    }
}

void GrblStreamer::receive(std::string_view bytes, double now) {
    if (!bytes.empty()) last_rx_ = now;
    for (const char c : bytes) {
        if (c == '\n') {
            handle_line(rx_, now);
            rx_.clear();
        } else if (c != '\r') {
            if (rx_.size() < 4096) rx_.push_back(c);  // a line that long is noise; keep memory bounded
        }
    }
}

void GrblStreamer::finish_if_idle() {
    if (phase_ == GrblPhase::Draining && idle_confirmed_) phase_ = GrblPhase::Done;
}

void GrblStreamer::handle_line(std::string_view raw, double now) {
    // Before the welcome line, bootloader noise may run into it without a line break.
    if (phase_ == GrblPhase::Connecting) {
        const auto at = raw.find("Grbl ");
        if (at != std::string_view::npos && at > 0) raw.remove_prefix(at);
    }
    const GrblLine g = parse_grbl_line(raw);
    if (g.kind == GrblLineKind::Empty) return;
    if (phase_ == GrblPhase::Connecting) {
        // Whatever came before the welcome line (bootloader noise, a half line) is discarded.
        if (g.kind == GrblLineKind::Welcome) {
            // Streaming at once would send G-code into a locked controller (error:9 for every
            // line): ask for its state first, and connect on the answer.
            version_ = g.version;
            events_.push_back({GrblEvent::Kind::Welcome, -1, 0, g.text, {}});
            welcomed_at_ = now;
            last_probe_ = -1e9;
        } else if (g.kind == GrblLineKind::Status) {
            last_status_ = g.status;
            connected(now);
        }
        return;
    }
    switch (g.kind) {
    case GrblLineKind::Ok:
    case GrblLineKind::Error: {
        if (in_flight_.empty()) {
            events_.push_back({GrblEvent::Kind::Other, -1, g.code, "unexpected reply: " + g.text, {}});
            return;
        }
        const InFlight f = in_flight_.front();
        in_flight_.pop_front();
        idle_with_lines_since_.reset();
        in_flight_bytes_ -= f.bytes;
        const bool error = g.kind == GrblLineKind::Error;
        if (f.internal) {
            if (f.text == "$$") {
                if (error) events_.push_back({GrblEvent::Kind::Message, -1, g.code, "settings could not be read ($$: " + g.text + ")", {}});
                if (phase_ == GrblPhase::Settings) after_settings();
            } else if (f.text == "$C") {
                if (error) {
                    fail("the device refused check mode ($C): " + g.text + " " + std::string(grbl_error_message(g.code)));
                } else if (phase_ == GrblPhase::CheckEnter) {
                    phase_ = GrblPhase::Checking;
                    cursor_ = 0;
                } else if (phase_ == GrblPhase::CheckExit) {
                    expecting_reset_ = true;  // leaving check mode resets GRBL: a welcome line follows
                }
            } else if (f.text == "$X" && error) {
                fail("the device would not unlock ($X): " + g.text);
            }
            return;
        }
        if (f.check) {
            if (error) {
                ++check_errors_;
                if (check_errors_ <= 10) {
                    check_report_ += "\n  program line " + std::to_string(f.index + 1) + ": " + g.text + " (" +
                                     std::string(grbl_error_message(g.code)) + "): " + f.text;
                }
            }
            if (phase_ == GrblPhase::Checking && cursor_ >= lines_.size() && in_flight_.empty()) {
                phase_ = GrblPhase::CheckExit;
                internal_.push_back("$C");
            }
            return;
        }
        ++lines_acked_;
        last_ack_at_ = now;
        idle_confirmed_ = false;
        acked_state_ = f.after;
        if (f.index >= 0) last_acked_index_ = std::max(last_acked_index_, f.index);
        if (error) {
            ++errors_;
            events_.push_back({GrblEvent::Kind::Error, f.index, g.code, f.text, {}});
            if (!opt_.continue_on_error && !stop_after_drain_) {
                stop_after_drain_ = true;
                lines_.resize(cursor_);
                char buf[64];
                std::snprintf(buf, sizeof buf, "error:%d", g.code);
                failure_ = (f.index >= 0 ? "program line " + std::to_string(f.index + 1) : std::string("line")) + ": " +
                           buf + " (" + std::string(grbl_error_message(g.code)) + ") for '" + f.text + "'";
            }
        } else {
            events_.push_back({GrblEvent::Kind::Acked, f.index, 0, f.text, {}});
        }
        if (stop_after_drain_ && in_flight_.empty()) {
            const std::string why = failure_;
            failure_.clear();
            fail(why);
        } else if (phase_ == GrblPhase::Streaming && cursor_ >= lines_.size() && in_flight_.empty()) {
            phase_ = GrblPhase::Draining;
        }
        return;
    }
    case GrblLineKind::Alarm: {
        ++alarms_;
        events_.push_back({GrblEvent::Kind::Alarm, -1, g.code, g.text, {}});
        if (expecting_reset_) return;  // a reset while moving raises ALARM:3 on purpose
        // In alarm GRBL drops its buffers and locks out G-code: nothing in flight will run.
        in_flight_.clear();
        in_flight_bytes_ = 0;
        char buf[32];
        std::snprintf(buf, sizeof buf, "ALARM:%d", g.code);
        fail(std::string(buf) + " (" + std::string(grbl_alarm_message(g.code)) + ")");
        return;
    }
    case GrblLineKind::Status: {
        last_status_ = g.status;
        const bool answered_recent = status_outstanding_;
        status_outstanding_ = false;
        events_.push_back({GrblEvent::Kind::Status, -1, 0, g.text, g.status});
        const std::string st = g.status.base_state();
        if (st != "Idle" || in_flight_.empty()) {
            idle_with_lines_since_.reset();
        } else if (!idle_with_lines_since_) {
            idle_with_lines_since_ = now;
        }
        const bool unlocking = std::find(internal_.begin(), internal_.end(), "$X") != internal_.end() ||
                               (!in_flight_.empty() && in_flight_.front().text == "$X");
        if (st == "Alarm" && !expecting_reset_ && !unlocking && phase_ != GrblPhase::Failed && opt_.unlock_alarm &&
            !unlock_requested_ && cursor_ == 0) {
            // The alarm showed only after connecting (e.g. the welcome came first, after a reset):
            // unlock once, as at connect, before any line is sent.
            unlock_requested_ = true;
            internal_.push_back("$X");
            return;
        }
        if (st == "Alarm" && !expecting_reset_ && !unlocking && phase_ != GrblPhase::Failed) {
            fail("the device is in alarm state (unlock with $X or home with $H)");
            return;
        }
        if (st == "Idle" && answered_recent && status_sent_at_ > last_ack_at_ && in_flight_.empty() &&
            cursor_ >= lines_.size()) {
            idle_confirmed_ = true;
            finish_if_idle();
        }
        return;
    }
    case GrblLineKind::Welcome:
        version_ = g.version;
        events_.push_back({GrblEvent::Kind::Welcome, -1, 0, g.text, {}});
        if (expecting_reset_) {
            expecting_reset_ = false;
            if (phase_ == GrblPhase::CheckExit) {
                if (check_errors_ > 0) {
                    fail("check mode ($C) found " + std::to_string(check_errors_) + " error(s); nothing was drawn:" +
                         check_report_);
                } else {
                    phase_ = GrblPhase::Streaming;
                    cursor_ = 0;
                }
            }
            return;
        }
        in_flight_.clear();
        in_flight_bytes_ = 0;
        fail("the device reset itself (welcome line in the middle of the stream); what it had buffered is lost");
        return;
    case GrblLineKind::Setting:
        settings_[g.setting] = g.value;
        events_.push_back({GrblEvent::Kind::Setting, -1, g.setting, g.text, {}});
        return;
    case GrblLineKind::Message:
        events_.push_back({GrblEvent::Kind::Message, -1, 0, g.text, {}});
        return;
    default:
        events_.push_back({GrblEvent::Kind::Other, -1, 0, g.text, {}});
        return;
    }
}

void GrblStreamer::send_internal(std::string& out, const std::string& text) {
    out += text;
    out += '\n';
    in_flight_.push_back({text.size() + 1, -1, true, false, true, sent_state_, text});
    in_flight_bytes_ += text.size() + 1;
    max_in_flight_bytes_ = std::max(max_in_flight_bytes_, in_flight_bytes_);
}

bool GrblStreamer::distinct_from_window(const GcodeState& s) const {
    if (s.same_place(acked_state_, opt_.distinct_tol_mm)) return false;
    for (const auto& f : in_flight_) {
        if (s.same_place(f.after, opt_.distinct_tol_mm)) return false;
    }
    return true;
}

void GrblStreamer::fill(std::string& out) {
    // Internal commands ($$, $C, $X) go alone, answered before anything else.
    if (!internal_.empty()) {
        if (in_flight_.empty()) {
            send_internal(out, internal_.front());
            internal_.pop_front();
        }
        return;
    }
    const bool checking = phase_ == GrblPhase::Checking;
    if (!checking && phase_ != GrblPhase::Streaming) return;
    if (expecting_reset_) return;
    while (cursor_ < lines_.size() && !holding_ && !stop_after_drain_) {
        const StreamLine& l = lines_[cursor_];
        const std::size_t bytes = l.text.size() + 1;
        const bool sync = grbl_is_synchronous(l.text);
        if (!in_flight_.empty()) {
            if (sync || in_flight_.back().sync) break;
            // Send-response never has more lines awaiting an answer than the user allowed (one by default).
            if (opt_.send_response && in_flight_.size() >= std::max<std::size_t>(1, opt_.send_response_lines)) break;
            if (in_flight_bytes_ + bytes > opt_.rx_buffer_size - 1) break;
        }
        GcodeState after = sent_state_;
        apply_gcode_line(after, l.text);
        if (!checking && opt_.distinct_tol_mm > 0 && !in_flight_.empty() && !distinct_from_window(after)) break;
        out += l.text;
        out += '\n';
        in_flight_.push_back({bytes, l.index, false, checking, sync, after, l.text});
        in_flight_bytes_ += bytes;
        max_in_flight_bytes_ = std::max(max_in_flight_bytes_, in_flight_bytes_);
        sent_state_ = after;
        ++cursor_;
        if (!checking) {
            ++lines_sent_;
            if (l.index >= 0) last_sent_index_ = std::max(last_sent_index_, l.index);
        }
    }
    if (phase_ == GrblPhase::Streaming && cursor_ >= lines_.size() && in_flight_.empty()) phase_ = GrblPhase::Draining;
    if (phase_ == GrblPhase::Checking && cursor_ >= lines_.size() && in_flight_.empty()) {
        phase_ = GrblPhase::CheckExit;
        internal_.push_back("$C");
    }
}

std::string GrblStreamer::poll(double now) {
    std::string out;
    out.swap(realtime_);
    if (finished()) return out;
    if (phase_ == GrblPhase::Connecting) {
        if (now - started_ > opt_.connect_timeout_s) {
            char buf[160];
            std::snprintf(buf, sizeof buf,
                          "no answer from the device within %.1f s: no GRBL welcome line and no status report "
                          "(is it a GRBL 1.1 device, at the right baud rate?)",
                          opt_.connect_timeout_s);
            throw LinkTimeout(buf);
        }
        if (welcomed_at_ && now - *welcomed_at_ >= opt_.welcome_status_wait_s) {
            connected(now);  // a welcome but no status report: stream, as a device without `?` would need
            return out;
        }
        if ((welcomed_at_ || !opt_.wait_for_welcome || now - started_ >= opt_.welcome_wait_s) && now - last_probe_ >= 0.5) {
            out += '?';
            last_probe_ = now;
        }
        return out;
    }
    const bool expecting = !in_flight_.empty() || status_outstanding_;
    if (expecting && now - last_rx_ > opt_.reply_timeout_s) {
        char buf[200];
        std::snprintf(buf, sizeof buf, "the device stopped answering: nothing received for %.1f s (%zu line(s) awaiting a reply)",
                      now - last_rx_, in_flight_.size());
        throw LinkTimeout(buf);
    }
    if (idle_with_lines_since_ && !in_flight_.empty() && now - *idle_with_lines_since_ > opt_.reply_timeout_s + dwell_in_flight_s()) {
        // Status reports keep coming, so the silence check above never fires: an `ok` lost or
        // garbled on the line (or a line the device never got) would otherwise wait forever.
        char buf[220];
        std::snprintf(buf, sizeof buf, "the device has been Idle for %.1f s with %zu line(s) unanswered: an answer was lost or "
                      "garbled on the line (or the device never got the line)", now - *idle_with_lines_since_, in_flight_.size());
        throw LinkTimeout(buf);
    }
    if (now - status_sent_at_ >= opt_.status_interval_s && (!status_outstanding_ || now - status_sent_at_ > 1.0)) {
        out += '?';
        status_outstanding_ = true;
        status_sent_at_ = now;
    }
    fill(out);
    return out;
}

bool GrblStreamer::planner_draining() const {
    if (cursor_ >= lines_.size()) return true;
    return std::any_of(in_flight_.begin(), in_flight_.end(), [](const InFlight& f) { return grbl_empties_planner(f.text); });
}

double GrblStreamer::dwell_in_flight_s() const {
    double total = 0;
    for (const auto& f : in_flight_) {
        const std::string c = grbl_canonical_length_text(f.text);
        if (!c.starts_with("G4")) continue;
        if (const auto p = c.find('P'); p != std::string::npos) total += std::max(0.0, std::atof(c.c_str() + p + 1));
    }
    return total;
}

std::vector<GrblEvent> GrblStreamer::take_events() {
    std::vector<GrblEvent> e;
    e.swap(events_);
    return e;
}

void GrblStreamer::feed_hold() {
    realtime_ += '!';
    holding_ = true;
}

void GrblStreamer::resume() {
    realtime_ += '~';
    holding_ = false;
}

void GrblStreamer::soft_reset() {
    realtime_ += '\x18';
    in_flight_.clear();
    in_flight_bytes_ = 0;
    internal_.clear();
    holding_ = false;
    expecting_reset_ = true;
    lines_.resize(cursor_);
}

void GrblStreamer::stop() { lines_.resize(cursor_); }

void GrblStreamer::append(std::vector<StreamLine> lines) {
    for (auto& l : lines) lines_.push_back(std::move(l));
    if (phase_ == GrblPhase::Draining) phase_ = GrblPhase::Streaming;
}

}  // namespace ductus::link
