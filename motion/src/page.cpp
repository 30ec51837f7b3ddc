#include "ductus/motion/page.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>

#include "ductus/motion/machine.hpp"
#include "ductus/planner/errors.hpp"

namespace ductus::motion {
namespace {

struct NamedPaper {
    const char* name;
    double w, h;
};
// ISO 216 and the North American sizes, portrait, in mm.
constexpr std::array kPapers{
    NamedPaper{"a0", 841, 1189}, NamedPaper{"a1", 594, 841}, NamedPaper{"a2", 420, 594}, NamedPaper{"a3", 297, 420},
    NamedPaper{"a4", 210, 297},  NamedPaper{"a5", 148, 210}, NamedPaper{"a6", 105, 148}, NamedPaper{"b4", 250, 353},
    NamedPaper{"b5", 176, 250},  NamedPaper{"b6", 125, 176}, NamedPaper{"letter", 215.9, 279.4},
    NamedPaper{"legal", 215.9, 355.6}, NamedPaper{"tabloid", 279.4, 431.8}, NamedPaper{"ledger", 431.8, 279.4},
};

std::string lower(std::string_view s) {
    std::string out(s);
    for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return out;
}

std::string mm(double v) {
    char buf[48];
    std::snprintf(buf, sizeof buf, "%.1f", v);
    return buf;
}

Affine2 translate(double x, double y) { return {1, 0, 0, 1, x, y}; }
Affine2 scale_xy(double sx, double sy) { return {sx, 0, 0, sy, 0, 0}; }

Box2 bounds_of(const Affine2& t, const Box2& b) {
    Box2 out{{std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity()},
             {-std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()}};
    for (const Vec2 c : {b.min, b.max, Vec2{b.min.x, b.max.y}, Vec2{b.max.x, b.min.y}}) {
        const Vec2 p = t.apply(c);
        out.min = {std::min(out.min.x, p.x), std::min(out.min.y, p.y)};
        out.max = {std::max(out.max.x, p.x), std::max(out.max.y, p.y)};
    }
    return out;
}

bool inside(const Box2& b, const WorkArea& w, double slack) {
    return b.min.x >= w.min.x - slack && b.min.y >= w.min.y - slack && b.max.x <= w.max.x + slack && b.max.y <= w.max.y + slack;
}

struct Attempt {
    Placement p;
    bool fits = false;
};

/// One placement on a paper as given (no auto-rotation).
Attempt place_on(const Box2& bounds, const MachineProfile& m, const PageOptions& o, const PaperSize& paper, double slack) {
    Attempt at;
    Placement& p = at.p;
    p.paper = paper;
    const double ref_h = o.document ? o.document->height_mm : paper.height_mm;
    const double bw = bounds.width(), bh = bounds.height();
    if (o.fit == Fit::none) {
        // The drawing's frame is its page's, y up from the bottom edge: flip about the page height.
        p.scale = 1.0;
        p.to_page = translate(0, ref_h).after(scale_xy(1, -1));
    } else {
        const double aw = paper.width_mm - 2.0 * o.margin_mm;
        const double ah = paper.height_mm - 2.0 * o.margin_mm;
        if (!(aw > 0.0 && ah > 0.0))
            throw InputError("margin " + mm(o.margin_mm) + " mm leaves no room on the " + mm(paper.width_mm) + " × " +
                             mm(paper.height_mm) + " mm paper");
        double s = o.scale;
        if (!(s > 0.0)) {
            s = std::numeric_limits<double>::infinity();
            if (bw > 1e-12) s = std::min(s, aw / bw);
            if (bh > 1e-12) s = std::min(s, ah / bh);
            if (!std::isfinite(s)) s = 1.0;  // a single dot
        }
        p.scale = s;
        // Scaled, y flipped, centred on the paper; align/position below may move it.
        const Vec2 c = 0.5 * (bounds.min + bounds.max);
        p.to_page = translate(0.5 * paper.width_mm, 0.5 * paper.height_mm).after(scale_xy(s, -s)).after(translate(-c.x, -c.y));
    }
    Box2 b = bounds_of(p.to_page, bounds);
    Vec2 shift{};
    if (o.position) {
        shift = *o.position - b.min;
    } else if (o.align) {
        const double room_x = paper.width_mm - 2.0 * o.margin_mm - b.width();
        const double room_y = paper.height_mm - 2.0 * o.margin_mm - b.height();
        shift = Vec2{o.margin_mm + o.align->h * room_x, o.margin_mm + o.align->v * room_y} - b.min;
    }
    p.to_page = translate(shift.x, shift.y).after(p.to_page);
    p.drawing_page = bounds_of(p.to_page, bounds);
    p.to_machine = page_to_machine(m, paper).after(p.to_page);
    p.drawing_machine = bounds_of(p.to_machine, bounds);
    at.fits = inside(p.drawing_machine, m.work_area, slack);
    return at;
}

}  // namespace

Affine2 Affine2::after(const Affine2& o) const {
    return {a * o.a + c * o.b, b * o.a + d * o.b, a * o.c + c * o.d, b * o.c + d * o.d, a * o.e + c * o.f + e, b * o.e + d * o.f + f};
}

double Affine2::scale() const { return std::sqrt(std::abs(a * d - b * c)); }

Affine2 Affine2::inverse() const {
    const double det = a * d - b * c;
    if (det == 0.0 || !std::isfinite(det)) return {};
    const double ia = d / det, ib = -b / det, ic = -c / det, id = a / det;
    return {ia, ib, ic, id, -(ia * e + ic * f), -(ib * e + id * f)};
}

PaperSize parse_paper(std::string_view text) {
    const std::string s = lower(text);
    for (const NamedPaper& n : kPapers)
        if (s == n.name) return {n.name, n.w, n.h};
    const auto x = s.find('x');
    if (x != std::string::npos && x > 0) {
        std::string rest = s.substr(x + 1);
        double unit = 1.0;
        for (const auto& [suffix, factor] : {std::pair{"mm", 1.0}, std::pair{"cm", 10.0}, std::pair{"in", 25.4}}) {
            const std::string_view suf(suffix);
            if (rest.size() > suf.size() && rest.ends_with(suf)) {
                rest.resize(rest.size() - suf.size());
                unit = factor;
                break;
            }
        }
        try {
            std::size_t used_w = 0, used_h = 0;
            const double w = std::stod(s.substr(0, x), &used_w);
            const double h = std::stod(rest, &used_h);
            if (used_w == x && used_h == rest.size() && w > 0.0 && h > 0.0 && std::isfinite(w) && std::isfinite(h) &&
                w * unit < 1e5 && h * unit < 1e5)
                return {std::string(text), w * unit, h * unit};
        } catch (const std::exception&) {
            // falls through to the message below
        }
    }
    std::string names;
    for (const NamedPaper& n : kPapers) names += (names.empty() ? "" : ", ") + std::string(n.name);
    throw InputError("--page: unknown paper '" + std::string(text) + "'; use " + names +
                     ", or WIDTHxHEIGHT with mm (default), cm or in, e.g. 300x218 or 11x8.5in");
}

std::vector<std::string> paper_names() {
    std::vector<std::string> out;
    for (const NamedPaper& n : kPapers) out.emplace_back(n.name);
    return out;
}

Alignment parse_alignment(std::string_view text) {
    Alignment a;
    bool any = false;
    std::string s = lower(text);
    std::size_t i = 0;
    while (i <= s.size()) {
        const std::size_t j = std::min(s.find_first_of("-, ", i), s.size());
        const std::string w = s.substr(i, j - i);
        i = j + 1;
        if (w.empty()) continue;
        any = true;
        if (w == "left") a.h = 0.0;
        else if (w == "right") a.h = 1.0;
        else if (w == "top") a.v = 0.0;
        else if (w == "bottom") a.v = 1.0;
        else if (w == "centre" || w == "center" || w == "middle") {
            // both stay centred unless the other word moves one
        } else {
            throw InputError("--align: unknown word '" + w +
                             "'; use left|centre|right and top|middle|bottom, e.g. centre, top-left, bottom-right");
        }
    }
    if (!any) throw InputError("--align: empty; use e.g. centre, top-left, bottom-right");
    return a;
}

Affine2 page_to_machine(const MachineProfile& m, const PaperSize& paper) {
    const Vec2 o = paper.is_work_area ? m.work_area.min : m.page.origin;
    if (m.page.y_down) return translate(o.x, o.y);
    return translate(o.x, o.y + paper.height_mm).after(scale_xy(1, -1));
}

std::optional<Box2> rotated_bounds(std::span<const Vec2> points, double rotation_deg) {
    if (points.empty()) return std::nullopt;
    const double angle = rotation_deg * std::numbers::pi / 180.0;
    Box2 b{{std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity()},
           {-std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()}};
    for (Vec2 p : points) {
        if (angle != 0.0) p = rotate(p, angle);
        b.min = {std::min(b.min.x, p.x), std::min(b.min.y, p.y)};
        b.max = {std::max(b.max.x, p.x), std::max(b.max.y, p.y)};
    }
    return b;
}

namespace {

Placement place_rotated(const Box2& bounds, const MachineProfile& m, const PageOptions& o, double slack_mm, bool clip) {
    // No paper given: as drawn, the drawing's own page (a drawing without one keeps its coordinates:
    // a work-area-sized sheet at the page origin); fitted, the work area itself.
    PaperSize paper = o.paper ? *o.paper
                      : o.fit == Fit::none && o.document
                          ? PaperSize{"the drawing's own page", o.document->width_mm, o.document->height_mm, false}
                          : PaperSize{"the work area", m.work_area.width(), m.work_area.height(), o.fit == Fit::page};
    const bool wide = paper.width_mm >= paper.height_mm;
    if ((o.orientation == Orientation::landscape && !wide) || (o.orientation == Orientation::portrait && wide))
        std::swap(paper.width_mm, paper.height_mm);
    Attempt first = place_on(bounds, m, o, paper, slack_mm);
    if (first.fits) return first.p;
    // Only a real sheet turns: the work area standing in for paper has no orientation to get wrong.
    if (o.auto_rotate && o.orientation == Orientation::as_given && !o.position && !paper.is_work_area &&
        (o.paper || o.document)) {
        // As axicli does by default (auto_rotate_ccw): a page that only fits turned is plotted turned
        // 90° counter-clockwise seen from the front (its top edge along the machine's left side), and
        // the user is told.
        const PaperSize rp{paper.name, paper.height_mm, paper.width_mm, paper.is_work_area};
        Attempt second = place_on(bounds, m, o, paper, slack_mm);  // the same placement on the paper, then turned
        const Affine2 turn = translate(0, paper.width_mm).after(Affine2{0, -1, 1, 0, 0, 0});  // (x, y) → (y, W − x)
        Placement& p = second.p;
        p.paper = rp;
        p.to_page = turn.after(p.to_page);
        p.drawing_page = bounds_of(p.to_page, bounds);
        p.to_machine = page_to_machine(m, rp).after(p.to_page);
        p.drawing_machine = bounds_of(p.to_machine, bounds);
        p.rotated = true;
        if (inside(p.drawing_machine, m.work_area, slack_mm)) {
            p.notes.push_back("the " + mm(paper.width_mm) + " × " + mm(paper.height_mm) +
                              " mm page is turned 90° counter-clockwise to fit the machine, as axicli does (--portrait or --landscape to choose)");
            return p;
        }
    }
    if (clip) return first.p;
    const Placement& p = first.p;
    const WorkArea& w = m.work_area;
    std::string larger;
    for (const std::string& name : preset_names()) {
        const MachineProfile other = preset(name);
        if (other.name != m.name && other.dialect == m.dialect && place_on(bounds, other, o, paper, slack_mm).fits)
            larger += (larger.empty() ? "" : ", ") + name;
    }
    throw InputError("the drawing (" + mm(p.drawing_page.width()) + " × " + mm(p.drawing_page.height()) + " mm at " +
                     mm(p.drawing_page.min.x) + ", " + mm(p.drawing_page.min.y) + " mm on " + paper.name + ", " +
                     mm(paper.width_mm) + " × " + mm(paper.height_mm) + " mm) does not fit machine '" + m.name +
                     "' (work area " + mm(w.width()) + " × " + mm(w.height()) + " mm): it spans x " + mm(p.drawing_machine.min.x) +
                     "…" + mm(p.drawing_machine.max.x) + ", y " + mm(p.drawing_machine.min.y) + "…" +
                     mm(p.drawing_machine.max.y) + " mm on the machine; scale it with --fit page (or --scale), move it with " +
                     "--position/--align, turn it with --rotate 90, drop what lies outside with --clip, or use a larger machine" +
                     (larger.empty() ? std::string() : " (as drawn it fits: " + larger + ")"));
}

}  // namespace

Placement place_drawing(const Box2& bounds, const MachineProfile& m, const PageOptions& o, double slack_mm, bool clip) {
    Placement p = place_rotated(bounds, m, o, slack_mm, clip);
    if (o.rotation_deg != 0.0) {
        // The bounds were taken after the rotation; the transforms start from the drawing's own frame.
        const double r = o.rotation_deg * std::numbers::pi / 180.0;
        const Affine2 rot{std::cos(r), std::sin(r), -std::sin(r), std::cos(r), 0, 0};
        p.to_page = p.to_page.after(rot);
        p.to_machine = p.to_machine.after(rot);
    }
    return p;
}

}  // namespace ductus::motion
