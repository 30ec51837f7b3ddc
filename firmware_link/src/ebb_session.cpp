#include "ductus/firmware_link/ebb_session.hpp"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <charconv>
#include <cmath>
#include <cctype>

namespace ductus::link {

std::string ebb_pen_up(int delay_ms) { return "SP,1," + std::to_string(delay_ms); }
std::string ebb_pen_down(int delay_ms) { return "SP,0," + std::to_string(delay_ms); }

bool ebb_version_at_least(std::string_view have, std::string_view want) {
    auto next = [](std::string_view& s) {
        long v = 0;
        std::size_t i = 0;
        // Saturating: the version comes from the device, and a long digit run must not overflow.
        while (i < s.size() && s[i] >= '0' && s[i] <= '9') v = std::min(v * 10 + (s[i++] - '0'), 1'000'000'000L);
        s.remove_prefix(i < s.size() ? i + 1 : i);
        return v;
    };
    for (int part = 0; part < 3; ++part) {
        const long a = next(have), b = next(want);
        if (a != b) return a > b;
    }
    return true;
}

namespace {

bool parse_field(std::string_view s, std::int64_t& v) {
    while (!s.empty() && s.front() == ' ') s.remove_prefix(1);
    while (!s.empty() && s.back() == ' ') s.remove_suffix(1);
    if (!s.empty() && s.front() == '+') s.remove_prefix(1);
    if (s.empty()) return false;
    const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
    return r.ec == std::errc() && r.ptr == s.data() + s.size();
}

std::vector<std::int64_t> fields(std::string_view command, std::string& name) {
    std::vector<std::int64_t> out;
    const auto comma = command.find(',');
    name = std::string(command.substr(0, comma));
    for (char& c : name) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
    while (!name.empty() && name.back() == ' ') name.pop_back();
    if (comma == std::string_view::npos) return out;
    std::string_view rest = command.substr(comma + 1);
    for (;;) {
        const auto next = rest.find(',');
        std::int64_t v = 0;
        if (!parse_field(rest.substr(0, next), v)) v = 0;
        out.push_back(v);
        if (next == std::string_view::npos) break;
        rest.remove_prefix(next + 1);
    }
    return out;
}

}  // namespace

EbbEffect ebb_command_effect(std::string_view command) {
    EbbEffect e;
    std::string name;
    const std::vector<std::int64_t> a = fields(command, name);
    auto arg = [&](std::size_t i) { return i < a.size() ? a[i] : 0; };
    if (name == "SM") {
        e.steps = {arg(1), arg(2)};
    } else if (name == "LM") {
        e.steps = {arg(1), arg(4)};
    } else if (name == "XM") {  // XM,duration,A,B: m1 = A + B, m2 = A − B
        e.steps = {arg(1) + arg(2), arg(1) - arg(2)};
    } else if (name == "SP" && !a.empty()) {
        e.pen_up = a[0] != 0;
    } else if (name == "HM" || name == "LT" || name == "T3" || name == "L3") {
        e.counted = false;
    }
    return e;
}

std::vector<EbbState> ebb_end_states(const std::vector<std::string>& commands, EbbState start) {
    std::vector<EbbState> out;
    out.reserve(commands.size());
    EbbState s = start;
    for (const auto& c : commands) {
        const EbbEffect e = ebb_command_effect(c);
        s.steps[0] += e.steps[0];
        s.steps[1] += e.steps[1];
        if (e.pen_up) s.pen_up = e.pen_up;
        out.push_back(s);
    }
    return out;
}

std::optional<long> ebb_resume_point(const std::vector<EbbState>& end_states, long acked, long sent, const EbbState& board) {
    const long last = std::min(sent, static_cast<long>(end_states.size()) - 1);
    std::optional<long> by_steps, by_both;
    for (long k = std::max(-1L, acked); k <= last; ++k) {
        const EbbState s = k < 0 ? EbbState{} : end_states[static_cast<std::size_t>(k)];
        if (s.steps != board.steps) continue;
        if (!by_steps) by_steps = k;
        if (!by_both && s.matches(board)) by_both = k;
    }
    // The pen tells apart commands that differ only in the pen (an SP in doubt); a lone candidate
    // is taken on its steps (an interrupted resume may have left the pen lifted).
    return by_both ? by_both : by_steps;
}

std::optional<EbbCut> ebb_locate_cut(const std::vector<EbbState>& end_states, long lo, long hi, const std::array<std::int64_t, 2>& qs) {
    const long last = std::min(hi, static_cast<long>(end_states.size()) - 1);
    for (long k = std::max(0L, lo); k <= last; ++k) {
        const auto& a = k == 0 ? EbbState{}.steps : end_states[static_cast<std::size_t>(k - 1)].steps;
        const auto& b = end_states[static_cast<std::size_t>(k)].steps;
        if (qs == a) return EbbCut{static_cast<std::size_t>(k), false, 0.0};
        const double d0 = static_cast<double>(b[0] - a[0]), d1 = static_cast<double>(b[1] - a[1]);
        const double len2 = d0 * d0 + d1 * d1;
        if (len2 == 0) continue;
        const double f = (static_cast<double>(qs[0] - a[0]) * d0 + static_cast<double>(qs[1] - a[1]) * d1) / len2;
        if (f < 0 || f > 1) continue;
        // The board counts whole steps on each axis: within a step of the line.
        if (std::abs(static_cast<double>(a[0]) + f * d0 - static_cast<double>(qs[0])) > 1.0 + 1e-9 ||
            std::abs(static_cast<double>(a[1]) + f * d1 - static_cast<double>(qs[1])) > 1.0 + 1e-9)
            continue;
        if (qs == b) return EbbCut{static_cast<std::size_t>(k + 1), false, 0.0};
        return EbbCut{static_cast<std::size_t>(k), true, f};
    }
    return std::nullopt;
}

std::string ebb_finish_move(std::string_view command, double fraction, const std::array<std::int64_t, 2>& qs,
                            const std::array<std::int64_t, 2>& to) {
    const std::int64_t d0 = to[0] - qs[0], d1 = to[1] - qs[1];
    if (d0 == 0 && d1 == 0) return {};
    std::string name;
    const std::vector<std::int64_t> a = fields(command, name);
    // SM: its milliseconds; LM and XM are finished at constant speed over their share of a 25 k steps/s move.
    double ms = name == "SM" && !a.empty() ? static_cast<double>(a[0]) * (1.0 - fraction) : 0.0;
    const double floor_ms = static_cast<double>(std::max(std::llabs(d0), std::llabs(d1))) / 25.0;  // ≤ 25 000 steps/s
    ms = std::max({1.0, floor_ms, ms});
    return "SM," + std::to_string(static_cast<long long>(std::ceil(ms))) + "," + std::to_string(d0) + "," + std::to_string(d1);
}

std::optional<std::array<std::int64_t, 2>> parse_ebb_qs(std::string_view line) {
    const auto comma = line.find(',');
    if (comma == std::string_view::npos) return std::nullopt;
    std::array<std::int64_t, 2> v{};
    if (!parse_field(line.substr(0, comma), v[0]) || !parse_field(line.substr(comma + 1), v[1])) return std::nullopt;
    return v;
}

EbbSession::EbbSession(std::vector<StreamLine> commands, EbbOptions options, double now)
    : commands_(std::move(commands)), opt_(std::move(options)), started_(now), last_rx_(now) {
    std::vector<std::string> texts;
    for (auto& c : commands_) {
        while (!c.text.empty() && (c.text.back() == '\r' || c.text.back() == '\n')) c.text.pop_back();
        texts.push_back(c.text);
    }
    states_ = ebb_end_states(texts);
    for (std::size_t i = 0; i < states_.size(); ++i) {
        effect_.push_back(!states_[i].matches(i == 0 ? EbbState{} : states_[i - 1]));
    }
}

bool EbbSession::may_send(std::size_t slot) const {
    if (!opt_.unique_doubt || aborting_ || slot >= states_.size()) return true;
    bool in_flight = false;
    for (const Pending& p : pending_) {
        if (p.query || p.slot >= states_.size()) continue;
        in_flight = true;
        // A command that changes nothing is told apart from its neighbours only by its OK: nothing
        // follows it until that came (so a break leaves at most it in doubt, sent again on resume).
        if (!effect_[p.slot] || states_[slot].matches(states_[p.slot])) return false;
    }
    if (!effect_[slot]) return !in_flight;  // changes nothing: goes alone
    const EbbState before = acked_slot_ ? states_[*acked_slot_] : (slot == 0 ? EbbState{} : states_[slot - 1]);
    return !(acked_slot_ && states_[slot].matches(before));
}

void EbbSession::fail(std::string why) {
    if (phase_ == EbbPhase::Failed) return;
    phase_ = EbbPhase::Failed;
    failure_ = std::move(why);
}

void EbbSession::receive(std::string_view bytes, double now) {
    if (!bytes.empty()) last_rx_ = now;
    for (const char c : bytes) {
        if (c == '\n' || c == '\r') {
            if (!rx_.empty()) handle_line(rx_);
            rx_.clear();
        } else if (rx_.size() < 1024) {
            rx_.push_back(c);
        }
    }
}

void EbbSession::handle_line(std::string_view line) {
    if (phase_ == EbbPhase::Connecting) {
        const auto at = line.find("Version ");
        if (line.starts_with("EBB") && at != std::string_view::npos) {
            version_ = std::string(line.substr(at + 8));
            if (!ebb_version_at_least(version_, opt_.min_version)) {
                fail("EBB firmware " + version_ + " is older than the " + opt_.min_version + " this program needs");
            } else {
                phase_ = commands_.empty() ? EbbPhase::Draining : EbbPhase::Streaming;
            }
        }
        return;  // anything before the version line is discarded
    }
    if (pending_.empty()) return;
    if (line.starts_with("!")) {  // "!8 Err: Unknown command"
        const Pending p = pending_.front();
        pending_.pop_front();
        ++errors_;
        if (!opt_.continue_on_error && !aborting_) {
            fail((p.index >= 0 ? "program line " + std::to_string(p.index + 1) : std::string("command")) + ": '" +
                 p.text + "' answered " + std::string(line));
        }
        return;
    }
    if (pending_.front().query) {
        if (!line.starts_with("QM,")) return;
        pending_.pop_front();
        // QM,CommandStatus,Motor1,Motor2,FIFO: all zero once everything ran.
        if (phase_ == EbbPhase::Draining && line.substr(3).find_first_not_of("0,") == std::string_view::npos) {
            phase_ = EbbPhase::Done;
        }
        return;
    }
    if (line == "OK") {
        const Pending p = pending_.front();
        pending_.pop_front();
        ++acked_;
        if (p.index >= 0) last_acked_index_ = p.index;
        if (p.slot < states_.size()) acked_slot_ = p.slot;
        return;
    }
    // Other lines are query data (QS, QP, ES counts) preceding their OK.
    if (data_.size() < 64) data_.emplace_back(line);
}

std::string EbbSession::poll(double now) {
    std::string out;
    if (finished()) return out;
    if (phase_ == EbbPhase::Connecting) {
        if (now - started_ > opt_.connect_timeout_s) {
            throw LinkTimeout("no answer from the EiBotBoard within " + std::to_string(opt_.connect_timeout_s).substr(0, 4) +
                              " s to the version query 'V'");
        }
        if (opt_.flush_partial_line && !flushed_) {
            // ",X" ends any half-written command with a field no command accepts: the board answers
            // an error and executes nothing; the error comes before the version line and is dropped.
            out += ",X\r";
            flushed_ = true;
        }
        if (now - last_v_ >= 1.0) {
            out += "V\r";
            last_v_ = now;
        }
        return out;
    }
    if (!pending_.empty() && now - last_rx_ > opt_.reply_timeout_s) {
        char buf[160];
        std::snprintf(buf, sizeof buf, "the EiBotBoard stopped answering: nothing received for %.1f s (%zu command(s) awaiting OK)",
                      now - last_rx_, pending_.size());
        throw LinkTimeout(buf);
    }
    if (phase_ == EbbPhase::Streaming) {
        while (cursor_ < commands_.size() && pending_.size() < opt_.window && may_send(cursor_)) {
            const std::size_t slot = cursor_++;
            const StreamLine& c = commands_[slot];
            out += c.text;
            out += '\r';
            pending_.push_back({c.text, c.index, false, slot});
            if (c.index > last_sent_index_) last_sent_index_ = c.index;
            ++sent_;
        }
        if (cursor_ >= commands_.size()) phase_ = EbbPhase::Draining;
    }
    if (phase_ == EbbPhase::Draining && pending_.empty() && now - last_poll_ >= opt_.poll_interval_s) {
        out += "QM\r";
        pending_.push_back({"QM", -1, true, static_cast<std::size_t>(-1)});
        last_poll_ = now;
    }
    return out;
}

void EbbSession::abort() {
    commands_.resize(cursor_);
    aborting_ = true;
    commands_.push_back({"ES", -1});
    commands_.push_back({ebb_pen_up(), -1});
    if (phase_ == EbbPhase::Draining) phase_ = EbbPhase::Streaming;
}

}  // namespace ductus::link
