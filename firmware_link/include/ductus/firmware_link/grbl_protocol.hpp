#pragma once
// GRBL 1.1 responses: classification of one received line, status reports, settings, and the
// message tables for error and alarm codes (DESIGN §7).
#include <map>
#include <optional>
#include <string>
#include <string_view>

namespace ductus::link {

/// GRBL 1.1's short and long description of `error:N` (1…38); "unknown error" otherwise.
std::string_view grbl_error_message(int code);
/// GRBL 1.1's description of `ALARM:N` (1…9).
std::string_view grbl_alarm_message(int code);

struct GrblPosition {
    double x = 0, y = 0, z = 0;
};

/// `<Idle|MPos:1.000,2.000,0.000|FS:500,0|Bf:15,128|WCO:…>`
struct GrblStatus {
    std::string state;  ///< Idle, Run, Hold:0, Hold:1, Jog, Alarm, Door:N, Check, Home, Sleep
    std::optional<GrblPosition> mpos, wpos, wco;
    double feed = 0, spindle = 0;
    std::optional<int> planner_free, rx_free;  ///< Bf: blocks and bytes available
    std::optional<long> line_number;           ///< Ln:
    [[nodiscard]] std::string base_state() const { return state.substr(0, state.find(':')); }
};

enum class GrblLineKind { Empty, Ok, Error, Alarm, Status, Welcome, Message, Setting, Other };

struct GrblLine {
    GrblLineKind kind = GrblLineKind::Empty;
    int code = 0;             ///< error or alarm number
    std::string text;         ///< the line itself (without CR/LF); for Message the text inside [MSG:…]
    GrblStatus status;        ///< for Status
    int setting = -1;         ///< for Setting ($N=V)
    double value = 0;         ///< for Setting
    std::string version;      ///< for Welcome ("1.1h")
};

/// Classifies one line received from a GRBL device (trailing CR/LF ignored).
GrblLine parse_grbl_line(std::string_view line);

/// Parses the inside of `<…>`; nullopt if malformed.
std::optional<GrblStatus> parse_grbl_status(std::string_view report);

/// Strips spaces and comments the way GRBL counts a line (for the 79-character limit).
std::string grbl_canonical_length_text(std::string_view line);

/// True for lines that must be sent alone and answered before anything else goes out:
/// `$` system commands (EEPROM writes `$N=v`, `$RST=`, `$C`, `$X`, `$H`), G10 L2/L20, G28.1, G30.1.
bool grbl_is_synchronous(std::string_view line);

/// Whether GRBL 1.1 empties its planner before it answers this line: spindle (M3/M4/M5) and coolant
/// (M7/M8/M9) changes, G4 dwells, program pauses and ends (M0/M1/M2/M30). While such a line awaits
/// its answer, the planner drains on purpose, whatever the link does.
bool grbl_empties_planner(std::string_view line);

using GrblSettings = std::map<int, double>;

}  // namespace ductus::link
