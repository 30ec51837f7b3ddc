#pragma once
// Drawings in and out: GML 1.0 (XML), 000000book JSON, SVG and CSV traces become a Trace; a Trace can
// be placed on a page and written back as GML or SVG. Formats and accepted variants: docs/drawings.md.
#include <cstddef>
#include <optional>
#include <string>
#include <string_view>

#include "ductus/planner/layers.hpp"
#include "ductus/planner/trace.hpp"
#include "ductus/planner/vec2.hpp"

namespace ductus {

enum class DrawingFormat { Gml, Json000000book, Svg, Csv, PlanJson, Unknown };

/// "gml", "000000book-json", "svg", "csv", "plan-json", "unknown".
std::string_view to_string(DrawingFormat format);

/// By file extension first (.gml .xml .json .svg .csv .txt), then by sniffing the text (an XML root
/// named svg or gml, a JSON object with "gml" or a ductus plan, numbers separated by commas).
DrawingFormat detect_drawing_format(std::string_view path, std::string_view text);

struct DrawingReadOptions {
    double svg_tolerance_mm = 0.05;          ///< maximum distance of the flattened polyline from SVG curves
    std::size_t max_points = 20'000'000;     ///< more points than this is refused as an absurd input
    double max_abs_coordinate = 1e9;         ///< larger coordinates (after units and transforms) are refused
    GroupBy group_by = GroupBy::layer;       ///< SVG: what makes a layer (Trace::layers)
};

/// Reads a drawing from `text`; `source` names it in error messages. With DrawingFormat::Unknown the
/// format is sniffed from the text. Throws InputError naming the source, the position (line, element
/// path, JSON pointer or path-data offset) and the field; a drawing without strokes is an InputError.
/// After reading, y grows upward. Units: GML/JSON in screen units when the header has screenBounds
/// (else the 0…1 square), SVG in millimetres, CSV as written.
Trace read_drawing(std::string_view text, std::string_view source, DrawingFormat format,
                   const DrawingReadOptions& options = {});

/// Reads the file at `path` (format by extension, then content). I/O failures are InputErrors.
Trace read_drawing_file(const std::string& path, const DrawingReadOptions& options = {});

struct TraceBounds {
    Vec2 min;
    Vec2 max;
    [[nodiscard]] double width() const { return max.x - min.x; }
    [[nodiscard]] double height() const { return max.y - min.y; }
};

/// Bounding box of every point; nullopt for a trace without points.
std::optional<TraceBounds> trace_bounds(const Trace& trace);
std::size_t point_count(const Trace& trace);

/// A page in millimetres; the drawing goes inside the margins.
struct PageBox {
    double width = 210.0;
    double height = 297.0;
    double margin = 10.0;
};

/// Scales and translates the trace to fit inside the page's margins, keeping its aspect, centred;
/// times and pressures are kept. A single point lands in the centre. InputError for a box with no room.
Trace place_on_page(const Trace& trace, const PageBox& box);

/// GML 1.0: x, y normalised to 0…1 of a screen whose screenBounds are the drawing's extent from the
/// origin (so a trace with non-negative coordinates reads back unchanged), y downward, <t> in seconds
/// when the trace has times, <pres> when it has pressures.
std::string write_gml(const Trace& trace);

/// An SVG whose user unit is 1 mm (width/height in mm, matching viewBox) with one polyline per
/// stroke; a trace with non-negative coordinates reads back unchanged.
std::string write_trace_svg(const Trace& trace);

}  // namespace ductus
