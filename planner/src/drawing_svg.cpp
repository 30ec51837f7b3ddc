// SVG reader: walks the document with the current transform (viewBox, units, nested transforms, the
// y flip), turns every visible shape into strokes in millimetres, y upward, cut into dashes where
// stroke-dasharray says. What a pen cannot draw as the file shows it (text, images, clip paths,
// fills, unresolved <use>, hidden layers) is counted into Trace::warnings, never dropped silently.
#include <algorithm>
#include <cstdint>
#include <map>
#include <cmath>
#include <optional>
#include <unordered_map>
#include <vector>

#include <pugixml.hpp>

#include "drawing_detail.hpp"
#include "ductus/planner/layers.hpp"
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
    Affine m;               // user space → output millimetres (y up)
    bool visible = true;    // the inherited visibility property
    bool filled = true;     // the inherited fill is a paint (SVG's initial fill is black)
    bool stroked = false;   // the inherited stroke is a paint (initial: none)
    bool dots = false;      // round or square caps: a zero-length dash draws a dot
    std::string dasharray;  // the inherited stroke-dasharray as written ("" or "none": solid)
    std::string dashoffset; // the inherited stroke-dashoffset as written
    std::string stroke_colour;  // the inherited stroke paint, "#rrggbb" ("" when none or not a colour)
    std::string fill_colour;    // the inherited fill paint, likewise (SVG's initial fill is black)
    std::string stroke_width;   // the inherited stroke-width as written ("" for the initial 1)
    bool in_layer = false;      // inside an Inkscape layer (sublayers belong to the outermost one)
    std::uint32_t layer = 0;    // index into the trace's layers, with in_layer
    double ref_w = 100;     // the viewport in user units, for percentages
    double ref_h = 100;
    int depth = 0;
    int use_depth = 0;
};

std::string local_name(std::string_view qualified) {
    const auto colon = qualified.find(':');
    return std::string(colon == std::string_view::npos ? qualified : qualified.substr(colon + 1));
}

void strip(std::string& s) {
    s.erase(0, s.find_first_not_of(" \t\r\n"));
    s.erase(s.find_last_not_of(" \t\r\n") + 1);
}

/// An element's presentation properties, lower case: the style attribute wins over the attribute.
/// The style is parsed once, since an element is asked for several properties.
class Properties {
public:
    explicit Properties(const pugi::xml_node& el) : el_(el) {
        const std::string style = el.attribute("style").value();
        std::size_t pos = 0;
        while (pos < style.size()) {
            const auto semi = style.find(';', pos);
            const std::string_view decl =
                std::string_view(style).substr(pos, semi == std::string::npos ? std::string::npos : semi - pos);
            pos = semi == std::string::npos ? style.size() : semi + 1;
            const auto colon = decl.find(':');
            if (colon == std::string_view::npos) continue;
            std::string key = lowercase(decl.substr(0, colon));
            std::string value = lowercase(decl.substr(colon + 1));
            strip(key);
            strip(value);
            style_.emplace_back(std::move(key), std::move(value));
        }
    }

    [[nodiscard]] std::optional<std::string> get(std::string_view name) const {
        // The last declaration of a property wins, as in CSS.
        for (auto it = style_.rbegin(); it != style_.rend(); ++it)
            if (it->first == name) return it->second;
        const pugi::xml_attribute a = el_.attribute(std::string(name).c_str());
        if (!a) return std::nullopt;
        std::string v = lowercase(a.value());
        strip(v);
        return v;
    }

private:
    pugi::xml_node el_;
    std::vector<std::pair<std::string, std::string>> style_;
};

bool is_shape(std::string_view name) {
    return name == "path" || name == "line" || name == "polyline" || name == "polygon" || name == "rect" ||
           name == "circle" || name == "ellipse";
}

bool is_container(std::string_view name) {
    return name == "g" || name == "a" || name == "switch" || name == "svg" || name == "use";
}

/// Whether the element or something inside it would draw (a shape, or a <use> of one). A symbol
/// draws only where a <use> instantiates it, which `instance` says.
bool draws_something(const pugi::xml_node& el, bool instance = false) {
    const std::string name = local_name(el.name());
    if (is_shape(name) || name == "use") return true;
    if (!is_container(name) && !(instance && name == "symbol")) return false;
    const auto children = el.children();
    return std::any_of(children.begin(), children.end(), [](const pugi::xml_node& c) {
        return c.type() == pugi::node_element && draws_something(c);
    });
}

/// An attribute by local name whatever its namespace prefix (inkscape:groupmode, inkscape:label).
pugi::xml_attribute attribute_local(const pugi::xml_node& el, std::string_view name) {
    for (const pugi::xml_attribute& a : el.attributes())
        if (local_name(a.name()) == name) return a;
    return {};
}

/// "1 thing" / "3 things".
std::string counted(std::size_t n, std::string_view one, std::string_view many) {
    return std::to_string(n) + " " + std::string(n == 1 ? one : many);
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
        {
            // The root's own style (paints, dashes, visibility) is inherited by everything.
            const Properties props(root);
            if (props.get("display") == "none") {
                note_hidden(root);
            } else {
                inherit_style(props, root_ctx_);
                walk_children(root, root_ctx_, "/svg");
            }
        }
        trace_.warnings = warnings();
        trace_.layers = std::move(layers_);
        // Say why a drawing came out empty when the reader knows (only text, say), naming what to do.
        const bool drew = std::any_of(trace_.strokes.begin(), trace_.strokes.end(),
                                      [](const TraceStroke& s) { return !s.points.empty(); });
        if (!drew && !trace_.warnings.empty()) {
            std::string why;
            for (const DrawingWarning& w : trace_.warnings) why += "; " + w.message;
            input_error(source_, "", "the drawing has no strokes (nothing to draw)" + why);
        }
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
        return parse_length(el, path, std::string("attribute ") + attr, a.value());
    }

    /// A <length> split into number and unit; `what` names it in errors ("attribute width").
    LengthValue parse_length(const pugi::xml_node& el, const std::string& path, const std::string& what,
                             std::string_view text) const {
        std::string_view s = text;
        while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
        while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
        std::size_t unit_at = s.size();
        while (unit_at > 0 && (std::isalpha(static_cast<unsigned char>(s[unit_at - 1])) || s[unit_at - 1] == '%')) --unit_at;
        // An exponent never ends a length, so "1e5" keeps its digits and "5em" leaves the unit "em".
        const auto v = parse_number(s.substr(0, unit_at));
        if (!v) fail(el, path, what + ": expected a length, found " + quote(text));
        if (!std::isfinite(*v)) fail(el, path, what + ": not a finite length " + quote(text));
        LengthValue out{*v, lowercase(s.substr(unit_at))};
        if (!out.unit.empty() && out.unit != "px" && out.unit != "mm" && out.unit != "cm" && out.unit != "in" &&
            out.unit != "pt" && out.unit != "pc" && out.unit != "%")
            fail(el, path, what + ": unsupported unit '" + out.unit + "' (use px, mm, cm, in, pt, pc or %)");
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
        return user_units(*lv, axis, ctx);
    }

    static double user_units(const LengthValue& lv, Axis axis, const Ctx& ctx) {
        if (lv.unit == "%") {
            const double ref = axis == Axis::X ? ctx.ref_w
                               : axis == Axis::Y ? ctx.ref_h
                                                 : std::sqrt((ctx.ref_w * ctx.ref_w + ctx.ref_h * ctx.ref_h) / 2.0);
            return lv.value * ref / 100.0;
        }
        if (lv.unit.empty() || lv.unit == "px") return lv.value;
        return lv.value * mm_per(lv.unit) * kPxPerMm;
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
        ctx.fill_colour = "#000000";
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
        const Properties props(el);
        if (props.get("display") == "none") {
            note_hidden(el);
            return;
        }
        Ctx ctx = parent;
        ++ctx.depth;
        inherit_style(props, ctx);
        ctx.m = parent.m * element_transform(el, path);
        // Neither property is inherited: each element that sets one is one thing not drawn as shown.
        const auto clip = props.get("clip-path");
        const auto mask = props.get("mask");
        if ((clip && !clip->empty() && *clip != "none") || (mask && !mask->empty() && *mask != "none")) ++clipped_;

        if (name == "g" && !ctx.in_layer && std::string_view(attribute_local(el, "groupmode").value()) == "layer") {
            if (!enter_layer(el, ctx)) return;  // a documentation layer: nothing in it is plotted
            walk_children(el, ctx, path);
        } else if (name == "g" || name == "a" || name == "switch") {
            walk_children(el, ctx, path);
        } else if (name == "svg") {
            nested_svg(el, ctx, path, nullptr);
        } else if (name == "use") {
            use(el, ctx, path);
        } else if (is_shape(name)) {
            if (ctx.visible) shape(el, name, ctx, path);
            else ++hidden_elements_;
        } else if (name == "text") {
            // Its tspan and textPath children are part of it, not counted again.
            if (ctx.visible) ++texts_;
        } else if (name == "image") {
            if (ctx.visible) ++images_;
        }
        // Everything else (defs, symbol, clipPath, mask, marker, pattern, style, metadata, editor
        // namespaces…) draws nothing by itself.
    }

    /// Applies the inherited properties an element sets to the context its content is drawn in.
    static void inherit_style(const Properties& props, Ctx& ctx) {
        auto with = [&](std::string_view name, auto&& apply) {
            // "inherit" (and an empty value) leaves the parent's value, which the context already holds.
            if (const auto v = props.get(name); v && !v->empty() && *v != "inherit") apply(*v);
        };
        // "transparent" paints nothing, as "none" does.
        auto is_paint = [](const std::string& v) { return v != "none" && v != "transparent"; };
        with("visibility", [&](const std::string& v) {
            if (v == "visible") ctx.visible = true;
            else if (v == "hidden" || v == "collapse") ctx.visible = false;
        });
        with("fill", [&](const std::string& v) {
            ctx.filled = is_paint(v);
            ctx.fill_colour = normalise_colour(v).value_or("");
        });
        with("stroke", [&](const std::string& v) {
            ctx.stroked = is_paint(v);
            ctx.stroke_colour = normalise_colour(v).value_or("");
        });
        with("stroke-width", [&](const std::string& v) { ctx.stroke_width = v; });
        with("stroke-linecap", [&](const std::string& v) { ctx.dots = v == "round" || v == "square"; });
        with("stroke-dasharray", [&](const std::string& v) { ctx.dasharray = v; });
        with("stroke-dashoffset", [&](const std::string& v) { ctx.dashoffset = v; });
    }

    /// Counts content skipped by display:none, if it would have drawn something; layers by name.
    void note_hidden(const pugi::xml_node& el, bool instance = false) {
        if (!draws_something(el, instance)) return;
        if (std::string_view(attribute_local(el, "groupmode").value()) == "layer") {
            std::string label = attribute_local(el, "label").value();
            if (label.empty()) label = el.attribute("id").value();
            hidden_layers_.push_back(std::move(label));
        } else {
            ++hidden_elements_;
        }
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
        if (href.empty()) return;  // no reference at all: nothing was meant to be drawn
        // External references are not followed: like a dangling one, the <use> draws nothing.
        const auto it = href[0] == '#' ? ids_.find(href.substr(1)) : ids_.end();
        if (it == ids_.end()) {
            if (unresolved_++ == 0) first_unresolved_ = href;
            return;
        }
        if (++ctx.use_depth > kMaxUseDepth) fail(el, path, "<use> references nested too deeply (a cycle?)");
        ctx.m = ctx.m * Affine::translate(length_or(el, path, "x", Axis::X, ctx, 0), length_or(el, path, "y", Axis::Y, ctx, 0));
        const pugi::xml_node target = it->second;
        const std::string tname = local_name(target.name());
        const std::string tpath = path + " -> #" + href.substr(1);
        if (tname == "symbol" || tname == "svg") {
            // walk() is skipped for these, so their own display and style are read here.
            const Properties props(target);
            if (props.get("display") == "none") {
                note_hidden(target, true);
                return;
            }
            Ctx inner = ctx;
            inherit_style(props, inner);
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
        std::vector<TraceStroke> strokes = f.take();
        if (strokes.empty()) return;
        if (ctx.filled && !ctx.stroked) ++fill_only_;
        if (const auto pattern = dash_pattern(el, path, ctx)) strokes = dashed(strokes, *pattern, ctx.dots, el, path);
        const std::uint32_t layer = layer_of(ctx);
        for (TraceStroke& s : strokes) {
            s.layer = layer;
            trace_.strokes.push_back(std::move(s));
        }
    }

    // ---- layers ----

    /// Starts an Inkscape layer (AxiDraw's naming conventions, planner/layers.hpp); false for a
    /// documentation layer, which is listed but not walked.
    bool enter_layer(const pugi::xml_node& el, Ctx& ctx) {
        std::string label = attribute_local(el, "label").value();
        LayerInfo info = parse_layer_name(label.empty() ? std::string(el.attribute("id").value()) : label);
        info.id = el.attribute("id").value();
        if (options_.group_by != GroupBy::layer && !info.documentation) {
            ctx.in_layer = true;  // its sublayers are not layers of their own either
            return true;
        }
        layers_.push_back(std::move(info));
        layer_colours_.emplace_back();
        ctx.in_layer = true;
        ctx.layer = static_cast<std::uint32_t>(layers_.size() - 1);
        return !layers_.back().documentation;
    }

    /// The layer a shape drawn in `ctx` belongs to, noting its colour and width on the layer.
    std::uint32_t layer_of(const Ctx& ctx) {
        // A filled shape without a stroke is drawn as its outline in the fill's colour.
        const std::string& colour = ctx.stroked ? ctx.stroke_colour : ctx.filled ? ctx.fill_colour : ctx.stroke_colour;
        std::uint32_t k = 0;
        if (options_.group_by == GroupBy::colour) {
            const auto [it, added] = colour_layers_.try_emplace(colour, static_cast<std::uint32_t>(layers_.size()));
            if (added) {
                LayerInfo info;
                info.name = colour.empty() ? std::string() : colour_name(colour);
                layers_.push_back(std::move(info));
                layer_colours_.emplace_back();
            }
            k = it->second;
        } else if (options_.group_by == GroupBy::layer && ctx.in_layer) {
            k = ctx.layer;
        } else {
            // Outside every layer (or group-by none): one layer, created where its first shape is.
            if (!outside_layer_) {
                outside_layer_ = static_cast<std::uint32_t>(layers_.size());
                layers_.emplace_back();
                layer_colours_.emplace_back();
            }
            k = *outside_layer_;
        }
        LayerInfo& l = layers_[k];
        LayerColours& seen = layer_colours_[k];
        if (!seen.first_seen) {
            seen.first_seen = true;
            l.colour = colour;
            l.stroke_width_mm = stroke_width_mm(ctx);
        }
        if (!colour.empty() && std::find(seen.colours.begin(), seen.colours.end(), colour) == seen.colours.end()) {
            seen.colours.push_back(colour);
            l.colours = seen.colours.size();
        }
        return k;
    }

    /// The stroke width in output millimetres (the mean stretch of the transform); 0 when unreadable.
    static double stroke_width_mm(const Ctx& ctx) {
        double w = 1.0;  // SVG's initial stroke-width, in user units
        if (!ctx.stroke_width.empty()) {
            std::string_view v = ctx.stroke_width;
            double unit = 1.0;
            for (const char* u : {"px", "mm", "cm", "in", "pt", "pc"})
                if (v.ends_with(u)) {
                    unit = mm_per(u) * kPxPerMm;
                    v.remove_suffix(2);
                    break;
                }
            const auto n = parse_number(v);
            if (!n || !std::isfinite(*n) || *n < 0) return 0.0;
            w = *n * unit;
        }
        const double smax = ctx.m.max_scale();
        const double smin = smax > 0.0 ? std::abs(ctx.m.a * ctx.m.d - ctx.m.b * ctx.m.c) / smax : 0.0;
        return w * (smax + smin) / 2.0;
    }

    // ---- dashes ----

    struct DashPattern {
        std::vector<double> mm;  ///< dash, gap, dash, gap… in output millimetres (an even count)
        double offset_mm = 0.0;
    };

    /// The shape's stroke-dasharray in output millimetres; nullopt for a solid stroke.
    std::optional<DashPattern> dash_pattern(const pugi::xml_node& el, const std::string& path, const Ctx& ctx) const {
        if (ctx.dasharray.empty() || ctx.dasharray == "none") return std::nullopt;
        DashPattern d;
        double sum = 0.0;
        const std::string& list = ctx.dasharray;
        for (std::size_t i = 0; i < list.size();) {
            const std::size_t start = list.find_first_not_of(", \t\r\n", i);
            if (start == std::string::npos) break;
            i = std::min(list.find_first_of(", \t\r\n", start), list.size());
            const std::string_view item = std::string_view(list).substr(start, i - start);
            const double v = user_units(parse_length(el, path, "stroke-dasharray", item), Axis::Other, ctx);
            if (v < 0.0) fail(el, path, "stroke-dasharray: negative length " + quote(item));
            d.mm.push_back(v);
            sum += v;
        }
        if (!(sum > 0.0)) return std::nullopt;  // all zeros (or no numbers) is a solid stroke, as SVG says
        // An odd list is repeated to make dash and gap alternate.
        if (d.mm.size() % 2 != 0) d.mm.insert(d.mm.end(), d.mm.begin(), d.mm.end());
        // Lengths are in user units: scaled by the transform, by its mean stretch when non-uniform.
        const double smax = ctx.m.max_scale();
        const double smin = smax > 0.0 ? std::abs(ctx.m.a * ctx.m.d - ctx.m.b * ctx.m.c) / smax : 0.0;
        const double scale = (smax + smin) / 2.0;
        // A collapsed or overflowing transform leaves no pattern to follow: the stroke stays whole.
        if (!(sum * scale > 0.0) || !std::isfinite(sum * scale)) return std::nullopt;
        for (double& v : d.mm) v *= scale;
        if (!ctx.dashoffset.empty())
            d.offset_mm = user_units(parse_length(el, path, "stroke-dashoffset", ctx.dashoffset), Axis::Other, ctx) * scale;
        if (!std::isfinite(d.offset_mm)) d.offset_mm = 0.0;
        return d;
    }

    /// Cuts every stroke along the pattern; each subpath starts the pattern afresh, as SVG does.
    std::vector<TraceStroke> dashed(const std::vector<TraceStroke>& strokes, const DashPattern& d, bool dots,
                                    const pugi::xml_node& el, const std::string& path) {
        const std::size_t n = d.mm.size();
        double period = 0.0;
        for (double v : d.mm) period += v;
        // Dashes much shorter than the coordinates' rounding are crumbs of the arithmetic, not marks.
        constexpr double kCrumbMm = 1e-9;
        std::size_t points_in = 0;
        for (const TraceStroke& s : strokes) points_in += s.points.size();
        // The flattened points were paid for already; the cuts are paid from what is left. Every
        // step of the loop below adds a point, so this also bounds the work.
        const std::size_t limit = points_in + budget_;
        std::size_t points_out = 0;
        std::vector<TraceStroke> out;
        TraceStroke cur;
        auto add = [&](Vec2 p) {
            if (++points_out > limit)
                fail(el, path, "stroke-dasharray: the dashes need more points than the point limit allows");
            cur.points.push_back(TracePoint{p});
        };
        bool dot = false;  // the open dash comes from a zero-length entry: a dot with round caps
        auto finish = [&] {
            double len = 0.0;
            for (std::size_t k = 1; k < cur.points.size(); ++k)
                len += distance(cur.points[k - 1].position, cur.points[k].position);
            if (len > kCrumbMm) out.push_back(std::move(cur));
            else if (dot && dots && !cur.points.empty()) out.push_back(TraceStroke{{cur.points.front()}});
            cur = TraceStroke{};
        };
        for (const TraceStroke& s : strokes) {
            if (s.points.empty()) continue;
            // The offset moves the start into the pattern: entry i, `left` millimetres of it to go.
            double phase = std::fmod(d.offset_mm, period);
            if (phase < 0.0) phase += period;
            std::size_t i = 0;
            for (std::size_t k = 0; k < n && (phase > d.mm[i] || (phase == d.mm[i] && d.mm[i] > 0.0)); ++k) {
                phase -= d.mm[i];
                i = (i + 1) % n;
            }
            double left = std::max(0.0, d.mm[i] - phase);
            bool on = i % 2 == 0;
            dot = on && d.mm[i] == 0.0;
            if (on) add(s.points.front().position);
            for (std::size_t p = 1; p < s.points.size(); ++p) {
                const Vec2 a = s.points[p - 1].position;
                const Vec2 b = s.points[p].position;
                const double len = distance(a, b);
                double pos = 0.0;
                while (len - pos > left) {  // the current entry ends inside this segment
                    pos += left;
                    add(a + (b - a) * (pos / len));  // ends a dash, or starts one after a gap
                    if (on) finish();
                    on = !on;
                    i = (i + 1) % n;
                    left = d.mm[i];
                    dot = on && left == 0.0;
                }
                left -= len - pos;
                if (on) add(b);
            }
            if (on) finish();
        }
        budget_ -= std::min(budget_, points_out > points_in ? points_out - points_in : 0);
        return out;
    }

    // ---- warnings ----

    /// One warning per kind that occurred, in a fixed order, each saying what to do.
    [[nodiscard]] std::vector<DrawingWarning> warnings() const {
        std::vector<DrawingWarning> out;
        auto add = [&](const char* kind, std::size_t count, std::string message) {
            if (count > 0) out.push_back(DrawingWarning{kind, count, std::move(message)});
        };
        add("text", texts_,
            counted(texts_, "<text> element is", "<text> elements are") +
                " not plotted: use `ductus text` for lettering, or convert text to paths in your editor"
                " (Inkscape: Path > Object to Path)");
        add("image", images_,
            counted(images_, "<image> element is", "<image> elements are") +
                " not plotted (a pen cannot draw raster images): convert images to paths in your editor"
                " (Inkscape: Path > Trace Bitmap)");
        add("unresolved-reference", unresolved_,
            unresolved_ == 1 ? "1 <use> draws nothing: its reference " + quote(first_unresolved_) +
                                   " names no element in this file (external files are not read)"
                             : std::to_string(unresolved_) + " <use> elements draw nothing: their references (the first " +
                                   quote(first_unresolved_) +
                                   ") name no element in this file (external files are not read)");
        add("fill-only", fill_only_,
            (fill_only_ == 1 ? std::string("1 filled shape without a stroke is drawn as its outline")
                             : std::to_string(fill_only_) + " filled shapes without a stroke are drawn as their outlines") +
                " (fills are not hatched): hatch fills in your editor, or give the shapes a stroke");
        add("clip-path", clipped_,
            counted(clipped_, "element has a clip path or mask, which is", "elements have clip paths or masks, which are") +
                " not applied: the whole shape is drawn (cut the paths in your editor if the clipped parts must"
                " not be plotted)");
        const std::size_t hidden = hidden_layers_.size() + hidden_elements_;
        if (hidden > 0) {
            std::string m;
            if (!hidden_layers_.empty()) {
                m = hidden_layers_.size() == 1 ? "hidden layer " : "hidden layers ";
                constexpr std::size_t kNamed = 5;
                for (std::size_t k = 0; k < hidden_layers_.size() && k < kNamed; ++k)
                    m += (k > 0 ? ", " : "") + quote(hidden_layers_[k]);
                if (hidden_layers_.size() > kNamed) m += ", …";
                if (hidden_elements_ > 0) m += " and";
            }
            if (hidden_elements_ > 0)
                m += (m.empty() ? "" : " ") +
                     counted(hidden_elements_, "hidden element", "hidden elements") + " (display:none or visibility:hidden)";
            m += std::string(" skipped: make ") + (hidden == 1 ? "it" : "them") + " visible in your editor to plot " +
                 (hidden == 1 ? "it" : "them");
            add("hidden", hidden, std::move(m));
        }
        return out;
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
    // What is not drawn as shown, for warnings().
    std::size_t texts_ = 0;
    std::size_t images_ = 0;
    std::size_t unresolved_ = 0;
    std::string first_unresolved_;
    std::size_t fill_only_ = 0;
    std::size_t clipped_ = 0;
    std::size_t hidden_elements_ = 0;
    std::vector<std::string> hidden_layers_;
    // Layers as read (documentation layers included, without strokes).
    std::vector<LayerInfo> layers_;
    struct LayerColours {
        bool first_seen = false;           ///< the layer has a shape (its colour and width are the first's)
        std::vector<std::string> colours;  ///< distinct colours so far
    };
    std::vector<LayerColours> layer_colours_;
    std::map<std::string, std::uint32_t> colour_layers_;   ///< group-by colour: colour → layer
    std::optional<std::uint32_t> outside_layer_;
};

}  // namespace

Trace read_svg(std::string_view text, std::string_view source, const DrawingReadOptions& options) {
    if (!(options.svg_tolerance_mm > 0.0) || !std::isfinite(options.svg_tolerance_mm))
        input_error(source, "", "the SVG flattening tolerance must be a positive number of millimetres");
    return SvgReader(text, source, options).read();
}

}  // namespace ductus::detail
