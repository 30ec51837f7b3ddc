// SVG reader: walks the document with the current transform (viewBox, units, nested transforms, the
// y flip), turns every visible shape into strokes in millimetres, y upward. Hidden content
// (display:none, visibility:hidden, <defs> unless <use>d, text, images, clip paths…) is ignored.
#include <algorithm>
#include <cmath>
#include <optional>
#include <unordered_map>
#include <vector>

#include <pugixml.hpp>

#include "drawing_detail.hpp"
#include "svg_path.hpp"

namespace ductus::detail {
namespace {

using svg::Affine;
using svg::PathError;

constexpr double kPxPerMm = 96.0 / 25.4;  // CSS: 1 in = 96 px
constexpr int kMaxDepth = 200;
constexpr int kMaxUseDepth = 32;
// The walk may visit kUseExpansion × (elements in the file) + kUseAllowance elements: generous reuse
// of symbols passes, exponential <use> fan-out does not.
constexpr std::size_t kUseExpansion = 8;
constexpr std::size_t kUseAllowance = 100'000;

struct ViewBox {
    double x = 0, y = 0, w = 0, h = 0;
};

struct Ctx {
    Affine m;            // user space → output millimetres (y up)
    bool visible = true;  // the inherited visibility property
    double ref_w = 100;  // the viewport in user units, for percentages
    double ref_h = 100;
    int depth = 0;
    int use_depth = 0;
};

std::string local_name(std::string_view qualified) {
    const auto colon = qualified.find(':');
    return std::string(colon == std::string_view::npos ? qualified : qualified.substr(colon + 1));
}

/// The value of a presentation property: the style attribute wins over the attribute.
std::optional<std::string> property(const pugi::xml_node& el, std::string_view name) {
    const std::string style = el.attribute("style").value();
    std::size_t pos = 0;
    std::optional<std::string> from_style;
    while (pos < style.size()) {
        const auto semi = style.find(';', pos);
        const std::string_view decl = std::string_view(style).substr(pos, semi == std::string::npos ? std::string::npos : semi - pos);
        pos = semi == std::string::npos ? style.size() : semi + 1;
        const auto colon = decl.find(':');
        if (colon == std::string_view::npos) continue;
        std::string key = lowercase(decl.substr(0, colon));
        std::string value = lowercase(decl.substr(colon + 1));
        auto strip = [](std::string& s) {
            s.erase(0, s.find_first_not_of(" \t\r\n"));
            s.erase(s.find_last_not_of(" \t\r\n") + 1);
        };
        strip(key);
        strip(value);
        if (key == name) from_style = value;
    }
    if (from_style) return from_style;
    const pugi::xml_attribute a = el.attribute(std::string(name).c_str());
    if (a) {
        std::string v = lowercase(a.value());
        v.erase(0, v.find_first_not_of(" \t\r\n"));
        v.erase(v.find_last_not_of(" \t\r\n") + 1);
        return v;
    }
    return std::nullopt;
}

class SvgReader {
public:
    SvgReader(std::string_view text, std::string_view source, const DrawingReadOptions& options)
        : text_(text), source_(source), options_(options), budget_(options.max_points) {
        for (std::size_t i = 0; i < text.size(); ++i)
            if (text[i] == '\n') newlines_.push_back(i);
    }

    Trace read() {
        pugi::xml_document doc;
        const auto result = doc.load_buffer(text_.data(), text_.size(), pugi::parse_default, pugi::encoding_auto);
        if (!result)
            input_error(source_, position_text(text_, static_cast<std::size_t>(std::max<std::ptrdiff_t>(result.offset, 0))),
                        std::string("XML error: ") + result.description());
        const pugi::xml_node root = doc.document_element();
        if (!root || local_name(root.name()) != "svg")
            input_error(source_, "root element", std::string("expected <svg>, found <") + root.name() + ">");
        index_ids(root, 0);
        root_ctx_ = root_context(root, "/svg");
        walk_children(root, root_ctx_, "/svg");
        return finish_trace(std::move(trace_), source_, options_);
    }

private:
    // ---- locations and errors ----

    [[nodiscard]] long line_of(const pugi::xml_node& n) const {
        const std::ptrdiff_t off = n.offset_debug();
        if (off < 0) return -1;
        return static_cast<long>(std::lower_bound(newlines_.begin(), newlines_.end(), static_cast<std::size_t>(off)) -
                                 newlines_.begin()) + 1;
    }

    [[nodiscard]] std::string where(const pugi::xml_node& el, const std::string& path) const {
        std::string out;
        if (const long line = line_of(el); line > 0) out = "line " + std::to_string(line) + ", ";
        out += "element " + path;
        if (const char* id = el.attribute("id").value(); *id) out += std::string(" (id '") + id + "')";
        return out;
    }

    [[noreturn]] void fail(const pugi::xml_node& el, const std::string& path, const std::string& what) const {
        input_error(source_, where(el, path), what);
    }

    [[noreturn]] void fail_attr(const pugi::xml_node& el, const std::string& path, const char* attr, const PathError& e) const {
        input_error(source_, where(el, path) + ", attribute " + attr + " at offset " + std::to_string(e.offset), e.what());
    }

    // ---- ids for <use> ----

    void index_ids(const pugi::xml_node& el, int depth) {
        if (depth > kMaxDepth) input_error(source_, "line " + std::to_string(line_of(el)), "elements nested too deeply");
        if (const char* id = el.attribute("id").value(); *id) ids_.emplace(id, el);
        ++elements_;
        for (const pugi::xml_node& c : el.children())
            if (c.type() == pugi::node_element) index_ids(c, depth + 1);
    }

    // ---- lengths and viewports ----

    enum class Axis { X, Y, Other };

    struct LengthValue {
        double value;
        std::string unit;  // lower case; empty for none
    };

    /// A <length> attribute split into number and unit; nullopt when absent.
    std::optional<LengthValue> length_value(const pugi::xml_node& el, const std::string& path, const char* attr) const {
        const pugi::xml_attribute a = el.attribute(attr);
        if (!a) return std::nullopt;
        std::string_view s = a.value();
        while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
        while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
        std::size_t unit_at = s.size();
        while (unit_at > 0 && (std::isalpha(static_cast<unsigned char>(s[unit_at - 1])) || s[unit_at - 1] == '%')) --unit_at;
        // An exponent never ends a length, so "1e5" keeps its digits and "5em" leaves the unit "em".
        const auto v = parse_number(s.substr(0, unit_at));
        if (!v) fail(el, path, std::string("attribute ") + attr + ": expected a length, found " + quote(a.value()));
        if (!std::isfinite(*v)) fail(el, path, std::string("attribute ") + attr + ": not a finite length " + quote(a.value()));
        LengthValue out{*v, lowercase(s.substr(unit_at))};
        if (out.unit != "" && out.unit != "px" && out.unit != "mm" && out.unit != "cm" && out.unit != "in" &&
            out.unit != "pt" && out.unit != "pc" && out.unit != "%")
            fail(el, path, std::string("attribute ") + attr + ": unsupported unit '" + out.unit +
                               "' (use px, mm, cm, in, pt, pc or %)");
        return out;
    }

    /// Millimetres per unit (CSS absolute units; user units and px are 1/96 in).
    static double mm_per(const std::string& unit) {
        if (unit == "mm") return 1.0;
        if (unit == "cm") return 10.0;
        if (unit == "in") return 25.4;
        if (unit == "pt") return 25.4 / 72.0;
        if (unit == "pc") return 25.4 / 6.0;
        return 1.0 / kPxPerMm;
    }

    /// A <length> attribute in user units; nullopt when absent.
    std::optional<double> length(const pugi::xml_node& el, const std::string& path, const char* attr, Axis axis,
                                 const Ctx& ctx) const {
        const auto lv = length_value(el, path, attr);
        if (!lv) return std::nullopt;
        if (lv->unit == "%") {
            const double ref = axis == Axis::X ? ctx.ref_w
                               : axis == Axis::Y ? ctx.ref_h
                                                 : std::sqrt((ctx.ref_w * ctx.ref_w + ctx.ref_h * ctx.ref_h) / 2.0);
            return lv->value * ref / 100.0;
        }
        if (lv->unit.empty() || lv->unit == "px") return lv->value;
        return lv->value * mm_per(lv->unit) * kPxPerMm;
    }

    double length_or(const pugi::xml_node& el, const std::string& path, const char* attr, Axis axis, const Ctx& ctx,
                     double fallback) const {
        return length(el, path, attr, axis, ctx).value_or(fallback);
    }

    std::optional<ViewBox> view_box(const pugi::xml_node& el, const std::string& path) const {
        const pugi::xml_attribute a = el.attribute("viewBox");
        if (!a) return std::nullopt;
        std::vector<double> v;
        try {
            v = svg::parse_number_list(a.value());
        } catch (const PathError& e) {
            fail_attr(el, path, "viewBox", e);
        }
        if (v.size() != 4) fail(el, path, "attribute viewBox: expected 4 numbers, found " + std::to_string(v.size()));
        for (double x : v)
            if (!std::isfinite(x)) fail(el, path, "attribute viewBox: not finite");
        if (!(v[2] > 0.0) || !(v[3] > 0.0)) fail(el, path, "attribute viewBox: width and height must be positive");
        return ViewBox{v[0], v[1], v[2], v[3]};
    }

    /// viewBox → viewport (x, y, w, h) per preserveAspectRatio.
    Affine fit_view_box(const pugi::xml_node& el, const std::string& path, const ViewBox& vb, double x, double y,
                        double w, double h) const {
        std::string par = lowercase(el.attribute("preserveAspectRatio").value());
        if (par.starts_with("defer")) par = par.substr(5);
        std::vector<std::string> words;
        for (std::size_t i = 0; i < par.size();) {
            while (i < par.size() && std::isspace(static_cast<unsigned char>(par[i]))) ++i;
            const std::size_t start = i;
            while (i < par.size() && !std::isspace(static_cast<unsigned char>(par[i]))) ++i;
            if (i > start) words.push_back(par.substr(start, i - start));
        }
        const std::string align = words.empty() ? "xmidymid" : words[0];
        const bool slice = words.size() > 1 && words[1] == "slice";
        double sx = w / vb.w, sy = h / vb.h;
        if (align == "none") return Affine::translate(x, y) * Affine::scale(sx, sy) * Affine::translate(-vb.x, -vb.y);
        if (align.size() != 8 || align[0] != 'x' || align[4] != 'y')
            fail(el, path, "attribute preserveAspectRatio: unknown value " + quote(el.attribute("preserveAspectRatio").value()));
        const double s = slice ? std::max(sx, sy) : std::min(sx, sy);
        auto offset = [&](std::string_view a, double room) {
            if (a == "min") return 0.0;
            if (a == "mid") return room / 2.0;
            if (a == "max") return room;
            fail(el, path, "attribute preserveAspectRatio: unknown alignment " + quote(align));
        };
        const double tx = x + offset(align.substr(1, 3), w - vb.w * s);
        const double ty = y + offset(align.substr(5, 3), h - vb.h * s);
        return Affine::translate(tx, ty) * Affine::scale(s, s) * Affine::translate(-vb.x, -vb.y);
    }

    Ctx root_context(const pugi::xml_node& root, const std::string& path) {
        // Percentages on the root's width/height have no reference here: treated as absent.
        auto absolute_mm = [&](const char* attr) -> std::optional<double> {
            const auto lv = length_value(root, path, attr);
            if (!lv || lv->unit == "%") return std::nullopt;
            if (!(lv->value > 0.0)) fail(root, path, std::string("attribute ") + attr + " must be positive");
            return lv->value * mm_per(lv->unit);
        };
        std::optional<double> w = absolute_mm("width");
        std::optional<double> h = absolute_mm("height");
        const auto vb = view_box(root, path);
        Ctx ctx;
        Affine to_mm;
        if (vb) {
            if (!w && !h) {
                w = vb->w / kPxPerMm;
                h = vb->h / kPxPerMm;
            } else if (!w) {
                w = *h * vb->w / vb->h;
            } else if (!h) {
                h = *w * vb->h / vb->w;
            }
            to_mm = fit_view_box(root, path, *vb, 0, 0, *w, *h);
            ctx.ref_w = vb->w;
            ctx.ref_h = vb->h;
        } else {
            to_mm = Affine::scale(1.0 / kPxPerMm, 1.0 / kPxPerMm);
            if (w) ctx.ref_w = *w * kPxPerMm;
            if (h) ctx.ref_h = *h * kPxPerMm;
        }
        // y grows upward from the bottom edge of the page (or from the origin with no known height).
        const Affine flip{1, 0, 0, -1, 0, h.value_or(0.0)};
        ctx.m = flip * to_mm;
        if (w && h) trace_.page = PageSize{*w, *h};
        return ctx;
    }

    // ---- the walk ----

    Affine element_transform(const pugi::xml_node& el, const std::string& path) const {
        const pugi::xml_attribute a = el.attribute("transform");
        if (!a) return {};
        try {
            return svg::parse_transform(a.value());
        } catch (const PathError& e) {
            fail_attr(el, path, "transform", e);
        }
    }

    void walk_children(const pugi::xml_node& el, const Ctx& ctx, const std::string& path) {
        std::vector<std::pair<std::string, int>> seen;
        for (const pugi::xml_node& c : el.children()) {
            if (c.type() != pugi::node_element) continue;
            const std::string name = local_name(c.name());
            int k = 1;
            auto it = std::find_if(seen.begin(), seen.end(), [&](const auto& s) { return s.first == name; });
            if (it == seen.end()) seen.emplace_back(name, 1);
            else k = ++it->second;
            walk(c, ctx, path + "/" + name + "[" + std::to_string(k) + "]");
            if (local_name(el.name()) == "switch") break;  // a switch renders its first child only
        }
    }

    void walk(const pugi::xml_node& el, const Ctx& parent, const std::string& path) {
        if (parent.depth > kMaxDepth) fail(el, path, "elements nested too deeply");
        // <use> of groups that use groups multiplies the walk (10 levels × 10 uses = 10^10 visits),
        // and elements that draw nothing never touch the point budget: bound the visits instead.
        if (++visits_ > kUseExpansion * elements_ + kUseAllowance)
            fail(el, path, "<use> references expand the document to more than " + std::to_string(visits_ - 1) + " elements");
        const std::string name = local_name(el.name());
        if (property(el, "display") == "none") return;
        Ctx ctx = parent;
        ++ctx.depth;
        if (const auto vis = property(el, "visibility")) {
            if (*vis == "visible") ctx.visible = true;
            else if (*vis == "hidden" || *vis == "collapse") ctx.visible = false;
        }
        ctx.m = parent.m * element_transform(el, path);

        if (name == "g" || name == "a" || name == "switch") {
            walk_children(el, ctx, path);
        } else if (name == "svg") {
            nested_svg(el, ctx, path, nullptr);
        } else if (name == "use") {
            use(el, ctx, path);
        } else if (name == "path" || name == "line" || name == "polyline" || name == "polygon" || name == "rect" ||
                   name == "circle" || name == "ellipse") {
            if (ctx.visible) shape(el, name, ctx, path);
        }
        // Everything else (defs, symbol, clipPath, mask, marker, pattern, text, image, style,
        // metadata, editor namespaces…) draws nothing by itself.
    }

    void nested_svg(const pugi::xml_node& el, Ctx ctx, const std::string& path, const pugi::xml_node* use_el) {
        // A <use> referencing an <svg> or <symbol> overrides its width and height.
        auto dim = [&](const char* attr, Axis axis) {
            if (use_el)
                if (const auto v = length(*use_el, path, attr, axis, ctx)) return *v;
            return length_or(el, path, attr, axis, ctx, axis == Axis::X ? ctx.ref_w : ctx.ref_h);
        };
        const double x = local_name(el.name()) == "svg" ? length_or(el, path, "x", Axis::X, ctx, 0) : 0.0;
        const double y = local_name(el.name()) == "svg" ? length_or(el, path, "y", Axis::Y, ctx, 0) : 0.0;
        const double w = dim("width", Axis::X);
        const double h = dim("height", Axis::Y);
        if (!(w > 0.0) || !(h > 0.0)) return;  // a zero-sized viewport renders nothing
        if (const auto vb = view_box(el, path)) {
            ctx.m = ctx.m * fit_view_box(el, path, *vb, x, y, w, h);
            ctx.ref_w = vb->w;
            ctx.ref_h = vb->h;
        } else {
            ctx.m = ctx.m * Affine::translate(x, y);
            ctx.ref_w = w;
            ctx.ref_h = h;
        }
        walk_children(el, ctx, path);
    }

    void use(const pugi::xml_node& el, Ctx ctx, const std::string& path) {
        std::string href = el.attribute("href").value();
        if (href.empty()) href = el.attribute("xlink:href").value();
        if (href.empty() || href[0] != '#') return;  // external references are not followed
        const auto it = ids_.find(href.substr(1));
        if (it == ids_.end()) fail(el, path, "reference " + quote(href) + " names no element");
        if (++ctx.use_depth > kMaxUseDepth) fail(el, path, "<use> references nested too deeply (a cycle?)");
        ctx.m = ctx.m * Affine::translate(length_or(el, path, "x", Axis::X, ctx, 0), length_or(el, path, "y", Axis::Y, ctx, 0));
        const pugi::xml_node target = it->second;
        const std::string tname = local_name(target.name());
        const std::string tpath = path + " -> #" + href.substr(1);
        if (property(target, "display") == "none") return;
        if (tname == "symbol" || tname == "svg") {
            Ctx inner = ctx;
            inner.m = ctx.m * element_transform(target, tpath);
            if (tname == "symbol" && !target.attribute("viewBox")) walk_children(target, inner, tpath);
            else nested_svg(target, inner, tpath, &el);
        } else {
            walk(target, ctx, tpath);
        }
    }

    // ---- shapes ----

    void shape(const pugi::xml_node& el, const std::string& name, const Ctx& ctx, const std::string& path) {
        svg::Flattener f(ctx.m, options_.svg_tolerance_mm, &budget_, options_.max_abs_coordinate);
        const char* attr = "d";
        try {
            if (name == "path") {
                svg::parse_path_data(el.attribute("d").value(), f);
            } else if (name == "polyline" || name == "polygon") {
                attr = "points";
                const std::vector<double> v = svg::parse_number_list(el.attribute("points").value());
                if (v.size() % 2 != 0) fail(el, path, "attribute points: an odd number of coordinates");
                if (v.size() >= 4) {
                    f.move_to({v[0], v[1]});
                    for (std::size_t i = 2; i < v.size(); i += 2) f.line_to({v[i], v[i + 1]});
                    if (name == "polygon") f.close();
                }
            } else {
                attr = nullptr;
                basic_shape(el, name, ctx, path, f);
            }
        } catch (const PathError& e) {
            if (attr) fail_attr(el, path, attr, e);
            fail(el, path, e.what());
        }
        for (TraceStroke& s : f.take()) trace_.strokes.push_back(std::move(s));
    }

    void basic_shape(const pugi::xml_node& el, const std::string& name, const Ctx& ctx, const std::string& path,
                     svg::Flattener& f) {
        auto len = [&](const char* a, Axis axis) { return length_or(el, path, a, axis, ctx, 0.0); };
        if (name == "line") {
            f.move_to({len("x1", Axis::X), len("y1", Axis::Y)});
            f.line_to({len("x2", Axis::X), len("y2", Axis::Y)});
        } else if (name == "circle") {
            const double cx = len("cx", Axis::X), cy = len("cy", Axis::Y), r = len("r", Axis::Other);
            if (r < 0.0) fail(el, path, "attribute r: negative radius");
            if (r == 0.0) return;
            ellipse(f, cx, cy, r, r);
        } else if (name == "ellipse") {
            const double cx = len("cx", Axis::X), cy = len("cy", Axis::Y);
            const double rx = len("rx", Axis::X), ry = len("ry", Axis::Y);
            if (rx < 0.0 || ry < 0.0) fail(el, path, "attributes rx/ry: negative radius");
            if (rx == 0.0 || ry == 0.0) return;
            ellipse(f, cx, cy, rx, ry);
        } else if (name == "rect") {
            const double x = len("x", Axis::X), y = len("y", Axis::Y);
            const double w = len("width", Axis::X), h = len("height", Axis::Y);
            if (w < 0.0 || h < 0.0) fail(el, path, "attributes width/height: negative size");
            if (w == 0.0 || h == 0.0) return;
            auto rx = length(el, path, "rx", Axis::X, ctx);
            auto ry = length(el, path, "ry", Axis::Y, ctx);
            if ((rx && *rx < 0.0) || (ry && *ry < 0.0)) fail(el, path, "attributes rx/ry: negative radius");
            if (!rx) rx = ry;  // one radius given: both corners' radii equal it
            if (!ry) ry = rx;
            const double r_x = std::min(rx.value_or(0.0), w / 2.0);
            const double r_y = std::min(ry.value_or(0.0), h / 2.0);
            if (r_x > 0.0 && r_y > 0.0) {
                f.move_to({x + r_x, y});
                f.line_to({x + w - r_x, y});
                f.arc_to(r_x, r_y, 0, false, true, {x + w, y + r_y});
                f.line_to({x + w, y + h - r_y});
                f.arc_to(r_x, r_y, 0, false, true, {x + w - r_x, y + h});
                f.line_to({x + r_x, y + h});
                f.arc_to(r_x, r_y, 0, false, true, {x, y + h - r_y});
                f.line_to({x, y + r_y});
                f.arc_to(r_x, r_y, 0, false, true, {x + r_x, y});
                f.close();
            } else {
                f.move_to({x, y});
                f.line_to({x + w, y});
                f.line_to({x + w, y + h});
                f.line_to({x, y + h});
                f.close();
            }
        }
    }

    static void ellipse(svg::Flattener& f, double cx, double cy, double rx, double ry) {
        // From the rightmost point, clockwise on screen as SVG draws circles.
        f.move_to({cx + rx, cy});
        f.arc_to(rx, ry, 0, false, true, {cx, cy + ry});
        f.arc_to(rx, ry, 0, false, true, {cx - rx, cy});
        f.arc_to(rx, ry, 0, false, true, {cx, cy - ry});
        f.arc_to(rx, ry, 0, false, true, {cx + rx, cy});
        f.close();
    }

    std::string_view text_;
    std::string_view source_;
    const DrawingReadOptions& options_;
    std::size_t budget_;
    std::size_t elements_ = 0;  ///< in the document
    std::size_t visits_ = 0;    ///< by the walk, counting every <use> expansion
    std::vector<std::size_t> newlines_;
    std::unordered_map<std::string, pugi::xml_node> ids_;
    Ctx root_ctx_;
    Trace trace_;
};

}  // namespace

Trace read_svg(std::string_view text, std::string_view source, const DrawingReadOptions& options) {
    if (!(options.svg_tolerance_mm > 0.0) || !std::isfinite(options.svg_tolerance_mm))
        input_error(source, "", "the SVG flattening tolerance must be a positive number of millimetres");
    return SvgReader(text, source, options).read();
}

}  // namespace ductus::detail
