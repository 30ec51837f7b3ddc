#pragma once
// Modal state of a G-code program line by line (position, pen as spindle or Z, feed, units), so a
// stream can be resumed anywhere: where the device must be, and how to put the pen back (DESIGN §7).
#include <cstddef>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "ductus/firmware_link/grbl_protocol.hpp"

namespace ductus::link {

struct GcodeState {
    double x = 0, y = 0, z = 0;  ///< millimetres, absolute
    double spindle = 0;          ///< 0 after M5, S after M3/M4 (servo pens)
    double s_word = 0;           ///< last S programmed
    double feed = 0;             ///< mm/min
    bool absolute = true;
    bool inches = false;
    bool tracked = true;         ///< false after something we cannot follow (G91 moves, G92, G2/G3 without end)
    [[nodiscard]] bool same_place(const GcodeState& o, double tol_mm) const;
};

/// One letter/number word of a G-code line, such as G1 or X-2.5 (letter upper-case).
struct GcodeWord {
    char letter;
    double value;
};

/// The words of a line in order, without comments and spaces. A letter without a number is skipped;
/// numbers are read as decimals only, so "X0X1" is two words (strtod would read hexadecimal).
std::vector<GcodeWord> gcode_words(std::string_view line);

/// Applies one line to the state (unknown words are ignored; the device judges validity).
void apply_gcode_line(GcodeState& state, std::string_view line);

/// True when the line has an X, Y or Z word (one planner block in GRBL).
bool gcode_is_motion(std::string_view line);

/// states[k] is the state before line k; states.size() == lines.size() + 1.
std::vector<GcodeState> gcode_states(std::span<const std::string> lines, GcodeState initial = {});

/// Where a stream stopped, to continue from: lines before `line` are done; when `mid_line`, the
/// device stopped at `position` on line `line` (which is then sent again, from there).
struct ResumePoint {
    std::size_t line = 0;
    bool mid_line = false;
    GrblPosition position;
};

/// The device's position (and spindle) after it stopped, matched against lines [lo, hi]: an end of
/// a line (exact) or a point on a motion line (mid_line). nullopt when nothing matches.
std::optional<ResumePoint> locate_resume_point(std::span<const std::string> lines, std::span<const GcodeState> states,
                                               std::size_t lo, std::size_t hi, const GrblPosition& device,
                                               double spindle, double tol_mm = 0.02);

/// Lines that put the machine at the resume point ready to go on: units and absolute mode, pen up,
/// travel, the program's own pen-down (with its dwell) when the pen was down there, the feed rate.
std::vector<std::string> resume_preamble(std::span<const std::string> lines, std::span<const GcodeState> states,
                                         const ResumePoint& at);

}  // namespace ductus::link
