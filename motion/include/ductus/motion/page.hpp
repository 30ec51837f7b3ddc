#pragma once
// Paper and page: where a drawing lands on the machine. A drawing's own page (an SVG's width and
// height) is laid on a sheet of paper, the paper on the machine by the machine's page frame (its
// own documentation: the AxiDraw's home is the page's top-left corner with +y toward the front, a
// GRBL plotter's origin is the page's front-left corner with +Y away from the operator).
//
// Page coordinates, everywhere below: millimetres, origin at the paper's top-left corner as the
// user sees it from the front, x to the right, y down the page (the SVG convention).
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "ductus/planner/trace.hpp"
#include "ductus/planner/vec2.hpp"

namespace ductus::motion {

struct MachineProfile;

/// x' = a x + c y + e, y' = b x + d y + f (the SVG matrix order).
struct Affine2 {
    double a = 1, b = 0, c = 0, d = 1, e = 0, f = 0;
    [[nodiscard]] Vec2 apply(Vec2 p) const { return {a * p.x + c * p.y + e, b * p.x + d * p.y + f}; }
    [[nodiscard]] Vec2 apply_vector(Vec2 v) const { return {a * v.x + c * v.y, b * v.x + d * v.y}; }
    /// this ∘ o: o first, then this.
    [[nodiscard]] Affine2 after(const Affine2& o) const;
    /// The length scale (√|det|).
    [[nodiscard]] double scale() const;
    /// The inverse map (identity for a singular one).
    [[nodiscard]] Affine2 inverse() const;
};

struct Box2 {
    Vec2 min;
    Vec2 max;
    [[nodiscard]] double width() const { return max.x - min.x; }
    [[nodiscard]] double height() const { return max.y - min.y; }
};

/// A sheet of paper, portrait or landscape as given.
struct PaperSize {
    std::string name;  ///< "a4", "letter", "210x297mm", …
    double width_mm = 0.0;
    double height_mm = 0.0;
    bool is_work_area = false;  ///< no paper given: the work area itself is the sheet (it lies on the work area, not at the page origin)
};

/// "a6".."a0", "b6".."b4", "letter", "legal", "tabloid" (= "ledger" turned), "a4-landscape" style
/// suffixes are not accepted (use --landscape); or "WxH" with an optional unit mm (default), cm or in:
/// "300x218", "11x8.5in". Named sizes are portrait. InputError listing the names otherwise.
PaperSize parse_paper(std::string_view text);
std::vector<std::string> paper_names();

enum class Orientation { as_given, landscape, portrait };

/// Where the drawing sits on the paper when it is not at its own place (--align). Horizontal and
/// vertical parts: "left|centre|right" and "top|middle|bottom", e.g. "centre", "top-left", "bottom-right".
struct Alignment {
    double h = 0.5;  ///< 0 left, 0.5 centre, 1 right
    double v = 0.5;  ///< 0 top, 0.5 middle, 1 bottom
};
Alignment parse_alignment(std::string_view text);

enum class Fit {
    none,  ///< as drawn: the drawing's own size and its place on its own page
    page,  ///< scaled to the largest size that fits the paper inside the margins
};

struct PageOptions {
    Fit fit = Fit::page;
    std::optional<PageSize> document;   ///< the drawing's own page, when its format has one (SVG)
    std::optional<PaperSize> paper;     ///< default: as drawn, the document's page; else the machine's work area
    Orientation orientation = Orientation::as_given;
    std::optional<Alignment> align;     ///< move the drawing (never scale) to this place inside the margins
    std::optional<Vec2> position;       ///< put the drawing's top-left at this page position (mm)
    double margin_mm = 10.0;            ///< with fit page and align
    double scale = 0.0;                 ///< fit page: 0 = as large as fits, else mm per drawing unit
    double rotation_deg = 0.0;          ///< counter-clockwise, applied to the drawing first
    bool auto_rotate = true;            ///< turn the paper 90° when only then the drawing fits the machine
};

/// How one drawing was placed: drawing units (the trace frame: y up, origin the document page's
/// bottom-left) → page coordinates → machine millimetres.
struct Placement {
    Affine2 to_page;      ///< drawing → page coordinates (y down)
    Affine2 to_machine;   ///< drawing → machine coordinates
    PaperSize paper;      ///< as laid on the machine (after orientation and any auto-rotation)
    bool rotated = false; ///< the paper was turned 90° to fit (auto-rotate)
    double scale = 1.0;   ///< mm on paper per drawing unit
    Box2 drawing_page;    ///< the drawing's bounds in page coordinates
    Box2 drawing_machine; ///< the drawing's bounds in machine coordinates
    std::vector<std::string> notes;  ///< what the placement did that the user may not expect
};

/// The page frame's map page → machine for this paper (the work area as paper lies on the work area).
Affine2 page_to_machine(const MachineProfile& m, const PaperSize& paper);

/// Bounds of the points after rotation by rotation_deg about the origin; nullopt without points.
std::optional<Box2> rotated_bounds(std::span<const Vec2> points, double rotation_deg);

/// Places a drawing whose (rotated) bounds are `bounds`. Refuses (InputError) a drawing that does not
/// fit the machine's work area (within `slack_mm`), naming its size, the work area and the options
/// that would make it fit, unless `clip` (the envelope guard then drops what lies outside); nothing
/// is rescaled unless fit is page.
Placement place_drawing(const Box2& bounds, const MachineProfile& m, const PageOptions& o, double slack_mm, bool clip);

}  // namespace ductus::motion
