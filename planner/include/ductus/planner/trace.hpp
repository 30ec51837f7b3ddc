#pragma once
// What a person drew: pen-down strokes of points with optional time and pressure.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "ductus/planner/layers.hpp"
#include "ductus/planner/vec2.hpp"

namespace ductus {

struct TracePoint {
    Vec2 position;
    double t = std::numeric_limits<double>::quiet_NaN();         ///< seconds; NaN when the format has no time
    double pressure = std::numeric_limits<double>::quiet_NaN();  ///< 0…1; NaN when unknown
    [[nodiscard]] bool has_time() const { return !std::isnan(t); }
    [[nodiscard]] bool has_pressure() const { return !std::isnan(pressure); }
};

/// One pen-down stroke, in drawing order.
struct TraceStroke {
    std::vector<TracePoint> points;
    std::uint32_t layer = 0;  ///< index into Trace::layers (0 when the drawing has none)
};

/// The physical page a drawing was made on, when its format says (an SVG's width and height).
/// The trace's coordinates are then millimetres on it: origin at the page's bottom-left corner,
/// y up, so the page's top edge is y = height_mm.
struct PageSize {
    double width_mm = 0.0;
    double height_mm = 0.0;
    friend bool operator==(const PageSize&, const PageSize&) = default;
};

/// Something in the input that the trace does not draw as the file shows it (text, images, clip
/// paths, dashes, fills drawn as outlines, hidden layers…): the reader counts it instead of
/// dropping it silently. `kind` is a stable key for --json ("text", "image", "clip-path", …).
struct DrawingWarning {
    std::string kind;
    std::size_t count = 0;
    std::string message;  ///< one line for stderr, with the count and what to do about it
    friend bool operator==(const DrawingWarning&, const DrawingWarning&) = default;
};

/// Coordinates are in the format's own units until placed on a page; after reading, y grows
/// upward (readers flip formats whose y grows downward).
struct Trace {
    std::vector<TraceStroke> strokes;
    /// The drawing's layers in document order (Inkscape layers, or stroke colours with
    /// group-by colour); empty: one unnamed layer holds every stroke.
    std::vector<LayerInfo> layers;
    std::optional<PageSize> page;          ///< set by formats with physical units (SVG)
    std::vector<DrawingWarning> warnings;  ///< what was not drawn as the file shows it
    [[nodiscard]] bool empty() const { return strokes.empty(); }
};

}  // namespace ductus
