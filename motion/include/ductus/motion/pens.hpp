#pragma once
// Pens and the stops between them: every layer of a drawing is drawn with a pen (from a pen table,
// the machine profile, or made up from the layer's colour); where the pen changes, or a layer asks
// for a pause (AxiDraw's '!'), the program lifts the pen, parks and waits for the user. G-code says
// so with M0 (GRBL holds until cycle start '~'); EBB and set-point programs leave the wait to the host.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "ductus/planner/layers.hpp"

namespace ductus::motion {

struct Pen {
    std::string name;                     ///< what the user calls it ("red", "0.3 fineliner")
    std::string colour;                   ///< "#rrggbb" ("" when unknown)
    double width_mm = 0.0;                ///< 0 when unknown
    std::optional<double> speed_mm_s;     ///< peak pen-down speed with this pen
    std::optional<double> down_percent;   ///< pen-down height, 0…100 % (servo pens; AxiDraw's scale)
    std::vector<std::string> layers;      ///< layer names or numbers this pen draws (pen tables)
    friend bool operator==(const Pen&, const Pen&) = default;
};

/// A pen table: {"pens": [{"name": "red", "colour": "#ff0000", "width_mm": 0.3, "speed_mm_s": 40,
/// "down_percent": 35, "layers": ["1", "cyan"]}, …]} (or the bare array). InputError naming the
/// field (`source`: pens[2].colour: …).
std::vector<Pen> parse_pens(const nlohmann::json& j, std::string_view source);
std::vector<Pen> read_pen_file(const std::string& path);

/// The pen of every layer: a table pen that lists the layer (by name or number), else one of the
/// same colour, else one named like the layer; otherwise a pen made from the layer (its colour and
/// width), shared by layers of the same colour. `pens` holds the table's pens that are used and the
/// made-up ones, numbered in order of first use.
struct PenAssignment {
    std::vector<Pen> pens;
    std::vector<std::size_t> layer_pen;  ///< per layer: index into pens
};
PenAssignment assign_pens(const std::vector<LayerInfo>& layers, const std::vector<Pen>& table);

enum class PauseKind {
    none,
    pen_change,  ///< the next layer needs another pen
    pause,       ///< the layer asks for one (AxiDraw's '!'), same pen
    copy,        ///< between copies (--copies)
};
std::string_view to_string(PauseKind k);

/// A run of gestures drawn with one pen: one layer (or one copy of it), and what comes before it.
struct Section {
    std::uint32_t first_gesture = 0;     ///< its first pen-down run, counted in the input trajectory
    std::string layer;                   ///< layer name for messages and reports
    std::size_t pen = 0;                 ///< index into the pens (users count from 1)
    std::string pen_name;                ///< for messages
    PauseKind pause = PauseKind::none;   ///< what happens before the section
    std::string message;                 ///< the prompt of that pause
    double delay_s = 0.0;                ///< a wait before the section (AxiDraw's +D, --copy-delay)
    std::optional<double> pen_down_percent;  ///< this section's pen-down height, % (servo pens)
    friend bool operator==(const Section&, const Section&) = default;
};

/// One section per layer, in order: its pen (and that pen's or the layer's pen-down height), a pen
/// change where the pen differs from the previous layer's, else a pause where the layer asks for one
/// ('!'), and the layer's delay (+D). first_gesture is left for the caller to fill.
std::vector<Section> layer_sections(const std::vector<LayerInfo>& layers, const PenAssignment& pens);

/// "insert pen 2 (red, layer 'magenta'), then continue" and the like.
std::string pause_message(PauseKind kind, std::size_t pen, const Pen& p, std::string_view layer);

/// Where a program waits for the user (Program::pauses).
struct ProgramPause {
    std::size_t command = 0;  ///< index of the pause command (the wait happens before what follows)
    PauseKind kind = PauseKind::pen_change;
    std::size_t pen = 0;      ///< the pen to use after it (index; users count from 1)
    std::string layer;
    std::string message;
    friend bool operator==(const ProgramPause&, const ProgramPause&) = default;
};

}  // namespace ductus::motion
