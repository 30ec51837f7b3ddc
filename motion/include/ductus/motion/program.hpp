#pragma once
// A Program: what one machine executes, command by command, each with its planned start time and
// duration. Time estimates are exact by construction: the emitters choose every command's timing.
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "ductus/motion/machine.hpp"
#include "ductus/motion/page.hpp"
#include "ductus/motion/pens.hpp"
#include "ductus/planner/vec2.hpp"

namespace ductus::motion {

enum class CommandKind : std::uint8_t {
    setup,     ///< header: units, modes, motor enable, pen configuration (duration 0 unless stated)
    pen_up,    ///< lift, including its settle dwell
    pen_down,  ///< lower, including its settle dwell
    draw,      ///< pen-down motion (G1 / SM / pen-down set-point)
    travel,    ///< pen-up motion (G0 / SM / pen-up set-point)
    dwell,     ///< waiting only (G4 that is not a pen settle)
    pause,     ///< waiting for the user: a pen change or a pause (G-code M0; EBB/set-points: host side, no text)
    footer,    ///< end of program
};

struct Command {
    double start_s = 0.0;     ///< planned start on the program clock
    double duration_s = 0.0;  ///< planned duration; the next command starts at start_s + duration_s
    /// G-code line (no newline) or EBB command (no CR). Empty for set-points: see joints/pen_down.
    std::string text;
    Vec2 end;                  ///< machine x, y (mm) at the end of the command
    std::array<double, 2> joints{};        ///< actuator positions at the end (set-points; also filled elsewhere)
    std::array<std::int64_t, 2> steps{};   ///< EBB: signed steps of this move per motor (0 otherwise)
    double feed_mm_min = 0.0;  ///< G1/G0: the F the command runs at (0 otherwise)
    std::uint32_t gesture = 0; ///< index of the gesture (after ordering) this command belongs to
    // Small fields last: a big drawing holds millions of commands.
    CommandKind kind = CommandKind::setup;
    bool pen_down = false;     ///< pen state at the end of the command
};

struct Program {
    Dialect dialect = Dialect::grbl;
    std::string machine;              ///< profile name
    std::array<std::string, 2> actuator_names{};
    double setpoint_rate_hz = 0.0;    ///< set-points only
    std::vector<Command> commands;
    std::vector<ProgramPause> pauses;  ///< where the program waits for the user, in order

    [[nodiscard]] double duration() const {
        return commands.empty() ? 0.0 : commands.back().start_s + commands.back().duration_s;
    }
    /// The program as a file: G-code lines and EBB commands ending in "\n" (the EBB link sends each
    /// command with the CR the board wants), set-points as CSV "t,<a>,<b>,pen" with a header. Each
    /// pause is preceded by a comment line "; pause (KIND): MESSAGE" (G-code, EBB; "# pause …" in CSV)
    /// that `ductus plot` reads back as the prompt.
    [[nodiscard]] std::string text() const;
    /// Set-points as JSON lines: {"t":…,"q":[a,b],"pen":0|1,"x":…,"y":…} (one object per line).
    [[nodiscard]] std::string setpoints_jsonl() const;
};

/// Peak magnitudes of one actuator's derivatives over the pen-down trajectory, before and after time scaling.
struct ActuatorPeak {
    std::string name;
    std::string unit;
    double velocity = 0.0, acceleration = 0.0, jerk = 0.0;          ///< after scaling
    double velocity_limit = 0.0, acceleration_limit = 0.0, jerk_limit = 0.0;
    double raw_velocity = 0.0, raw_acceleration = 0.0, raw_jerk = 0.0;  ///< before scaling
};

struct ProgramReport {
    std::string machine;
    std::string format;           ///< gcode | ebb | setpoints
    double duration_s = 0.0;      ///< = Program::duration()
    double drawing_s = 0.0;       ///< pen-down time
    double time_scale = 1.0;      ///< k* (≥ 1): the largest gesture's k with per-gesture scaling
    std::string binding_limit;    ///< "none" or e.g. "acceleration of y" (of that gesture)
    std::string time_scale_mode = "per-gesture";  ///< or "global"
    std::array<double, 3> gesture_time_scale{1.0, 1.0, 1.0};  ///< min, median, max of the gestures' k
    double chord_error_mm = 0.0;  ///< largest distance of the trajectory samples from the emitted path
    double chord_tolerance_mm = 0.0;
    double pen_down_mm = 0.0;
    double pen_up_mm = 0.0;
    std::size_t gestures = 0;
    std::size_t commands = 0;
    std::size_t motion_segments = 0;   ///< G1 lines / SM moves / set-points while drawing
    std::size_t junction_limited = 0;  ///< G-code junctions where the firmware's junction speed is below the planned feed
    std::size_t accel_limited = 0;     ///< G-code segments whose speed change exceeds 2aL
    std::size_t lookahead_limited = 0; ///< G-code segments faster than √(2a·Σ L) over the planner's look-ahead
    double firmware_lag_s = 0.0;       ///< G-code: how much longer the firmware's planner takes than planned (planned changes of speed it cannot follow)
    /// G-code: pen-down chords slower than the firmware moves (its step-rate floor), each written
    /// as a dwell and one G1 at or above the floor, and how far the clock is off the plan after one.
    std::size_t firmware_floor_lines = 0;
    double firmware_timing_error_s = 0.0;
    std::size_t clipped_samples = 0;   ///< samples dropped by --clip
    Vec2 bbox_min, bbox_max;           ///< placed drawing, machine mm
    std::vector<ActuatorPeak> peaks;
    std::optional<ActuatorPeak> pen_path;  ///< the pen's own speed and acceleration, on machines that bound them
    /// The page (motion/page.hpp): drawing units → page → machine, the paper as laid on the machine
    /// (after any auto-rotation) and the drawing's bounds on it.
    Placement placement;
    double placement_scale = 1.0;      ///< mm on paper per drawing unit
    Vec2 page_bbox_min, page_bbox_max; ///< the drawing on the paper, page mm (origin top-left, y down)
    // Fidelity against the input drawing at plotted size (measured by the caller, fidelity.hpp).
    std::string geometry;                         ///< "exact" (the input's path, ΣΛ timing) or "sigma" (ΣΛ strokes)
    std::string timing;                           ///< exact geometry: "bell" (ΣΛ speed bells) or "constant"; else empty
    std::optional<double> bell_asymmetry;         ///< exact geometry with bells: their lognormal Ac
    std::optional<double> input_deviation_mm;     ///< max distance between plotted path and input, both ways
    std::optional<double> input_deviation_p99_mm;
    double tolerance_mm = 0.0;
    std::vector<std::string> warnings;            ///< what the user should know: content not drawn, tolerance missed, …
    std::vector<std::pair<std::string, std::size_t>> not_drawn;  ///< the reader's counts by kind (text, image, clip-path, …)
    std::vector<std::string> notes;               ///< what was done that is worth knowing (paths joined, reordered)
    // Layers and pens (pens.hpp).
    struct Layer {
        std::string name;
        std::size_t pen = 0;        ///< users count from 1
        std::string pen_name;
        std::size_t pen_downs = 0;
        double pen_down_mm = 0.0;
    };
    std::vector<Layer> layers;         ///< per section, in drawing order
    std::vector<Pen> pens;
    std::size_t pen_changes = 0;       ///< pauses for another pen
    std::size_t pauses = 0;            ///< all pauses (pen changes, layer pauses, copies)
    /// The same measures before path optimisation (file order, every path its own pen-down).
    struct Unoptimised {
        std::size_t pen_downs = 0;
        double pen_up_mm = 0.0;
    };
    std::optional<Unoptimised> unoptimised;
};

nlohmann::json report_to_json(const ProgramReport& r);
std::string_view to_string(CommandKind k);

}  // namespace ductus::motion
