#include "ductus/firmware_link/grbl_protocol.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <vector>

namespace ductus::link {
namespace {

// GRBL 1.1 doc/csv/error_codes_en_US.csv (short name: description).
constexpr std::array<std::string_view, 39> kErrors = {
    "",
    "Expected command letter: G-code words consist of a letter and a value. Letter was not found.",
    "Bad number format: Missing the expected G-code word value or numeric value format is not valid.",
    "Invalid statement: Grbl '$' system command was not recognized or supported.",
    "Value < 0: Negative value received for an expected positive value.",
    "Setting disabled: Homing cycle failure. Homing is not enabled via settings.",
    "Value < 3 usec: Minimum step pulse time must be greater than 3usec.",
    "EEPROM read fail. Using defaults: An EEPROM read failed. Auto-restoring affected EEPROM to default values.",
    "Not idle: Grbl '$' command cannot be used unless Grbl is IDLE. Ensures smooth operation during a job.",
    "G-code lock: G-code commands are locked out during alarm or jog state.",
    "Homing not enabled: Soft limits cannot be enabled without homing also enabled.",
    "Line overflow: Max characters per line exceeded. Received command line was not executed.",
    "Step rate > 30kHz: Grbl '$' setting value cause the step rate to exceed the maximum supported.",
    "Check Door: Safety door detected as opened and door state initiated.",
    "Line length exceeded: Build info or startup line exceeded EEPROM line length limit. Line not stored.",
    "Travel exceeded: Jog target exceeds machine travel. Jog command has been ignored.",
    "Invalid jog command: Jog command has no '=' or contains prohibited g-code.",
    "Setting disabled: Laser mode requires PWM output.",
    "",
    "",
    "Unsupported command: Unsupported or invalid g-code command found in block.",
    "Modal group violation: More than one g-code command from same modal group found in block.",
    "Undefined feed rate: Feed rate has not yet been set or is undefined.",
    "Invalid gcode ID:23: G-code command in block requires an integer value.",
    "Invalid gcode ID:24: More than one g-code command that requires axis words found in block.",
    "Invalid gcode ID:25: Repeated g-code word found in block.",
    "Invalid gcode ID:26: No axis words found in block for g-code command or current modal state which requires them.",
    "Invalid gcode ID:27: Line number value is invalid.",
    "Invalid gcode ID:28: G-code command is missing a required value word.",
    "Invalid gcode ID:29: G59.x work coordinate systems are not supported.",
    "Invalid gcode ID:30: G53 only allowed with G0 and G1 motion modes.",
    "Invalid gcode ID:31: Axis words found in block when no command or current modal state uses them.",
    "Invalid gcode ID:32: G2 and G3 arcs require at least one in-plane axis word.",
    "Invalid gcode ID:33: Motion command target is invalid.",
    "Invalid gcode ID:34: Arc radius value is invalid.",
    "Invalid gcode ID:35: G2 and G3 arcs require at least one in-plane offset word.",
    "Invalid gcode ID:36: Unused value words found in block.",
    "Invalid gcode ID:37: G43.1 dynamic tool length offset is not assigned to configured tool length axis.",
    "Invalid gcode ID:38: Tool number greater than max supported value.",
};

// GRBL 1.1 doc/csv/alarm_codes_en_US.csv.
constexpr std::array<std::string_view, 10> kAlarms = {
    "",
    "Hard limit: Hard limit has been triggered. Machine position is likely lost due to sudden halt. Re-homing is highly recommended.",
    "Soft limit: G-code motion target exceeds machine travel. Machine position retained. Alarm may be safely unlocked.",
    "Abort during cycle: Reset while in motion. Machine position is likely lost due to sudden halt. Re-homing is highly recommended.",
    "Probe fail: Probe is not in the expected initial state before starting probe cycle.",
    "Probe fail: Probe did not contact the workpiece within the programmed travel.",
    "Homing fail: The active homing cycle was reset.",
    "Homing fail: Safety door was opened during homing cycle.",
    "Homing fail: Pull off travel failed to clear limit switch. Try increasing pull-off setting or check wiring.",
    "Homing fail: Could not find limit switch within search distances. Try increasing max travel, decreasing pull-off distance, or check wiring.",
};

std::string_view trim(std::string_view s) {
    while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
    while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
    return s;
}

bool parse_int(std::string_view s, int& out) {
    const auto r = std::from_chars(s.data(), s.data() + s.size(), out);
    return r.ec == std::errc{} && r.ptr == s.data() + s.size();
}

bool parse_double(std::string_view s, double& out) {
    const std::string tmp(s);
    char* end = nullptr;
    const double v = std::strtod(tmp.c_str(), &end);
    // strtod also reads "nan", "inf" and overflows to ±HUGE_VAL; GRBL never sends those, and a
    // non-finite position would reach the resume logic.
    if (end == tmp.c_str() || *end != '\0' || !std::isfinite(v)) return false;
    out = v;
    return true;
}

std::vector<std::string_view> split(std::string_view s, char sep) {
    std::vector<std::string_view> parts;
    std::size_t start = 0;
    while (true) {
        const std::size_t p = s.find(sep, start);
        parts.push_back(s.substr(start, p == std::string_view::npos ? std::string_view::npos : p - start));
        if (p == std::string_view::npos) break;
        start = p + 1;
    }
    return parts;
}

std::optional<GrblPosition> parse_position(std::string_view s) {
    const auto parts = split(s, ',');
    if (parts.size() < 2) return std::nullopt;
    GrblPosition p;
    double* fields[3] = {&p.x, &p.y, &p.z};
    for (std::size_t i = 0; i < parts.size() && i < 3; ++i) {
        if (!parse_double(parts[i], *fields[i])) return std::nullopt;
    }
    return p;
}

}  // namespace

std::string_view grbl_error_message(int code) {
    if (code >= 1 && code < static_cast<int>(kErrors.size()) && !kErrors[code].empty()) return kErrors[code];
    return "unknown error";
}

std::string_view grbl_alarm_message(int code) {
    if (code >= 1 && code < static_cast<int>(kAlarms.size())) return kAlarms[code];
    return "unknown alarm";
}

std::optional<GrblStatus> parse_grbl_status(std::string_view report) {
    const auto fields = split(report, '|');
    if (fields.empty() || fields[0].empty()) return std::nullopt;
    GrblStatus st;
    st.state = std::string(fields[0]);
    for (std::size_t i = 1; i < fields.size(); ++i) {
        const auto f = fields[i];
        const std::size_t colon = f.find(':');
        if (colon == std::string_view::npos) continue;
        const auto key = f.substr(0, colon);
        const auto val = f.substr(colon + 1);
        if (key == "MPos") {
            st.mpos = parse_position(val);
            if (!st.mpos) return std::nullopt;
        } else if (key == "WPos") {
            st.wpos = parse_position(val);
            if (!st.wpos) return std::nullopt;
        } else if (key == "WCO") {
            st.wco = parse_position(val);
        } else if (key == "FS" || key == "F") {
            const auto parts = split(val, ',');
            if (!parts.empty()) parse_double(parts[0], st.feed);
            if (parts.size() > 1) parse_double(parts[1], st.spindle);
        } else if (key == "Bf") {
            const auto parts = split(val, ',');
            int a = 0, b = 0;
            if (parts.size() == 2 && parse_int(parts[0], a) && parse_int(parts[1], b)) {
                st.planner_free = a;
                st.rx_free = b;
            }
        } else if (key == "Ln") {
            int n = 0;
            if (parse_int(val, n)) st.line_number = n;
        }
    }
    // GRBL 1.1 reports one of its states and always a position: a report without them was garbled
    // on the line, and a default (0, 0, 0) would be taken for where the machine is.
    static constexpr std::array<std::string_view, 9> kStates = {"Idle", "Run", "Hold", "Jog", "Alarm", "Door", "Check", "Home", "Sleep"};
    if (std::find(kStates.begin(), kStates.end(), st.base_state()) == kStates.end()) return std::nullopt;
    if (!st.mpos && !st.wpos) return std::nullopt;
    return st;
}

GrblLine parse_grbl_line(std::string_view raw) {
    GrblLine out;
    const std::string_view line = trim(raw);
    out.text = std::string(line);
    if (line.empty()) return out;
    if (line == "ok") {
        out.kind = GrblLineKind::Ok;
        return out;
    }
    if (line.starts_with("error:")) {
        out.kind = GrblLineKind::Error;
        if (!parse_int(trim(line.substr(6)), out.code)) out.code = 0;
        return out;
    }
    if (line.starts_with("ALARM:")) {
        out.kind = GrblLineKind::Alarm;
        if (!parse_int(trim(line.substr(6)), out.code)) out.code = 0;
        return out;
    }
    if (line.front() == '<' && line.back() == '>') {
        if (auto st = parse_grbl_status(line.substr(1, line.size() - 2))) {
            out.kind = GrblLineKind::Status;
            out.status = std::move(*st);
        } else {
            out.kind = GrblLineKind::Other;
        }
        return out;
    }
    if (line.starts_with("Grbl ")) {
        out.kind = GrblLineKind::Welcome;
        const auto rest = line.substr(5);
        out.version = std::string(rest.substr(0, rest.find(' ')));
        return out;
    }
    if (line.starts_with("[MSG:") && line.back() == ']') {
        out.kind = GrblLineKind::Message;
        out.text = std::string(line.substr(5, line.size() - 6));
        return out;
    }
    if (line.front() == '$') {
        const std::size_t eq = line.find('=');
        int n = 0;
        double v = 0;
        if (eq != std::string_view::npos && parse_int(line.substr(1, eq - 1), n)) {
            auto val = line.substr(eq + 1);
            val = val.substr(0, val.find(' '));  // some builds append "(description)"
            if (parse_double(val, v)) {
                out.kind = GrblLineKind::Setting;
                out.setting = n;
                out.value = v;
                return out;
            }
        }
    }
    out.kind = GrblLineKind::Other;  // [GC:…], [VER:…], [echo:…], startup-line feedback, …
    return out;
}

std::string grbl_canonical_length_text(std::string_view line) {
    std::string out;
    int paren = 0;
    for (const char c : line) {
        if (paren > 0) {
            if (c == ')') --paren;
            continue;
        }
        if (c == '(') {
            ++paren;
            continue;
        }
        if (c == ';') break;
        if (c == ' ' || c == '\t' || c == '\r' || c == '\n') continue;
        out.push_back(static_cast<char>(std::toupper(static_cast<unsigned char>(c))));
    }
    return out;
}

bool grbl_is_synchronous(std::string_view line) {
    const std::string s = grbl_canonical_length_text(line);
    if (s.starts_with("$")) return true;
    if (s.find("G10L2") != std::string::npos || s.find("G10L20") != std::string::npos) return true;
    if (s.find("G28.1") != std::string::npos || s.find("G30.1") != std::string::npos) return true;
    return false;
}

bool grbl_empties_planner(std::string_view line) {
    const std::string s = grbl_canonical_length_text(line);
    if (s.starts_with("$")) return false;
    // Word by word: a letter and its number (G4 is a dwell, G40 is not; M3 a spindle start, M30 an end).
    for (std::size_t i = 0; i < s.size();) {
        const char letter = static_cast<char>(std::toupper(static_cast<unsigned char>(s[i++])));
        const std::size_t from = i;
        while (i < s.size() && (std::isdigit(static_cast<unsigned char>(s[i])) || s[i] == '.' || s[i] == '-' || s[i] == '+')) ++i;
        if (letter != 'G' && letter != 'M') continue;
        const double v = std::atof(s.substr(from, i - from).c_str());
        if (i == from || v != std::floor(v)) continue;
        const int n = static_cast<int>(v);
        if (letter == 'G' && n == 4) return true;
        if (letter == 'M' && ((n >= 0 && n <= 5) || (n >= 7 && n <= 9) || n == 30)) return true;
    }
    return false;
}

}  // namespace ductus::link
