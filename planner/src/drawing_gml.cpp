// GML 1.0 readers. The XML and the 000000book JSON forms are first turned into the same small tree
// (lower-cased names, text leaves, a location for messages) so one interpreter handles both and
// their real-world variants (element case, <t>/<time>, s/ms, screenBounds, isdrawing, several drawings).
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <nlohmann/json.hpp>
#include <pugixml.hpp>

#include "drawing_detail.hpp"

namespace ductus::detail {
namespace {

constexpr int kMaxDepth = 200;  // deeper nesting is no GML; also keeps the recursion bounded

struct GNode {
    std::string name;  // lower case, namespace prefix removed
    std::string label;  // element name with [k] (XML) or key/index (JSON), for locations
    std::string text;
    bool has_text = false;
    bool is_container = false;  // JSON object/array or XML element with element children
    long line = -1;              // XML only
    const GNode* parent = nullptr;
    std::vector<GNode> children;

    [[nodiscard]] const GNode* child(std::string_view n) const {
        for (const GNode& c : children)
            if (c.name == n) return &c;
        return nullptr;
    }
    [[nodiscard]] const GNode* child_any(std::initializer_list<std::string_view> names) const {
        for (const GNode& c : children)
            for (std::string_view n : names)
                if (c.name == n) return &c;
        return nullptr;
    }
};

void link_parents(GNode& node) {
    for (GNode& c : node.children) {
        c.parent = &node;
        link_parents(c);
    }
}

struct Tree {
    GNode root;
    bool json = false;
    std::string_view source;

    [[nodiscard]] std::string where(const GNode& node) const {
        std::vector<const GNode*> chain;
        for (const GNode* n = &node; n != nullptr; n = n->parent) chain.push_back(n);
        std::string path;
        for (auto it = chain.rbegin(); it != chain.rend(); ++it) {
            if ((*it)->label.empty()) continue;
            path += '/';
            path += (*it)->label;
        }
        if (json) return "JSON pointer " + (path.empty() ? std::string("/") : path);
        std::string out = "element " + (path.empty() ? std::string("/") : path);
        if (node.line > 0) out = "line " + std::to_string(node.line) + ", " + out;
        return out;
    }

    [[noreturn]] void fail(const GNode& node, std::string_view what) const { input_error(source, where(node), what); }

    double number(const GNode& node) const {
        if (!node.has_text || node.is_container)
            fail(node, node.is_container ? "expected a number, found an element/object" : "expected a number, found nothing");
        const auto v = parse_number(node.text);
        if (!v) fail(node, "expected a number, found " + quote(node.text));
        if (!std::isfinite(*v)) fail(node, "not a finite number: " + quote(node.text));
        return *v;
    }
};

// ---- XML → tree ----

class LineIndex {
public:
    explicit LineIndex(std::string_view text) {
        for (std::size_t i = 0; i < text.size(); ++i)
            if (text[i] == '\n') newlines_.push_back(i);
    }
    [[nodiscard]] long line_of(std::ptrdiff_t offset) const {
        if (offset < 0) return -1;
        const auto it = std::lower_bound(newlines_.begin(), newlines_.end(), static_cast<std::size_t>(offset));
        return static_cast<long>(it - newlines_.begin()) + 1;
    }

private:
    std::vector<std::size_t> newlines_;
};

std::string local_name(std::string_view qualified) {
    const auto colon = qualified.find(':');
    return lowercase(colon == std::string_view::npos ? qualified : qualified.substr(colon + 1));
}

void build_xml(const pugi::xml_node& el, GNode& out, const LineIndex& lines, const Tree& tree, int depth) {
    if (depth > kMaxDepth) tree.fail(out, "elements nested too deeply");
    out.line = lines.line_of(el.offset_debug());
    for (const pugi::xml_attribute& a : el.attributes()) {
        GNode& c = out.children.emplace_back();
        c.name = local_name(a.name());
        c.label = std::string("@") + a.name();
        c.text = a.value();
        c.has_text = true;
        c.line = out.line;
    }
    std::vector<std::pair<std::string, int>> seen;  // same-named siblings get [k] labels
    for (const pugi::xml_node& ch : el.children()) {
        if (ch.type() == pugi::node_pcdata || ch.type() == pugi::node_cdata) {
            out.text += ch.value();
            out.has_text = true;
        } else if (ch.type() == pugi::node_element) {
            out.is_container = true;
            GNode& c = out.children.emplace_back();
            c.name = local_name(ch.name());
            int k = 1;
            auto it = std::find_if(seen.begin(), seen.end(), [&](const auto& s) { return s.first == c.name; });
            if (it == seen.end()) seen.emplace_back(c.name, 1);
            else k = ++it->second;
            c.label = std::string(ch.name()) + "[" + std::to_string(k) + "]";
            build_xml(ch, c, lines, tree, depth + 1);
        }
    }
}

// ---- JSON → tree ----

void check_json_depth(std::string_view text, std::string_view source) {
    int depth = 0;
    bool in_string = false;
    for (std::size_t i = 0; i < text.size(); ++i) {
        const char c = text[i];
        if (in_string) {
            if (c == '\\') ++i;
            else if (c == '"') in_string = false;
        } else if (c == '"') {
            in_string = true;
        } else if (c == '{' || c == '[') {
            if (++depth > kMaxDepth) input_error(source, position_text(text, i), "JSON nested too deeply");
        } else if (c == '}' || c == ']') {
            --depth;
        }
    }
}

std::string escape_pointer(const std::string& key) {
    std::string out;
    for (char c : key) {
        if (c == '~') out += "~0";
        else if (c == '/') out += "~1";
        else out += c;
    }
    return out;
}

void build_json(const nlohmann::json& value, GNode& out) {
    using nlohmann::json;
    switch (value.type()) {
        case json::value_t::object:
            out.is_container = true;
            for (const auto& [key, v] : value.items()) {
                if (v.is_array()) {
                    for (std::size_t i = 0; i < v.size(); ++i) {
                        GNode& c = out.children.emplace_back();
                        c.name = lowercase(key);
                        c.label = escape_pointer(key) + "/" + std::to_string(i);
                        build_json(v[i], c);
                    }
                } else {
                    GNode& c = out.children.emplace_back();
                    c.name = lowercase(key);
                    c.label = escape_pointer(key);
                    build_json(v, c);
                }
            }
            break;
        case json::value_t::array:
            out.is_container = true;  // an array inside an array: no GML meaning
            break;
        case json::value_t::string:
            out.text = value.get<std::string>();
            out.has_text = true;
            break;
        case json::value_t::null:
            break;
        default:  // numbers and booleans: their JSON spelling
            out.text = value.dump();
            out.has_text = true;
            break;
    }
}

// ---- the GML interpreter ----

struct RawPoint {
    Vec2 position;
    double t;
    double pressure;
};

struct Screen {
    double sx = 1.0;
    double sy = 1.0;
    bool y_up = false;
};

Screen read_screen(const GNode& tag, const Tree& tree) {
    Screen screen;
    const GNode* header = tag.child("header");
    const GNode* env = header ? header->child("environment") : nullptr;
    if (env == nullptr) env = tag.child("environment");  // some clients put it beside the header
    if (env == nullptr) return screen;
    if (const GNode* sb = env->child("screenbounds")) {
        const GNode* x = sb->child("x");
        const GNode* y = sb->child("y");
        if (x == nullptr || y == nullptr) tree.fail(*sb, "screenBounds needs <x> and <y>");
        const double w = tree.number(*x);
        const double h = tree.number(*y);
        // Zero or negative bounds carry no aspect: the unit square is kept.
        if (w > 0.0 && h > 0.0) {
            screen.sx = w;
            screen.sy = h;
        }
    }
    if (const GNode* up = env->child("up")) {
        if (const GNode* uy = up->child("y")) screen.y_up = tree.number(*uy) > 0.0;
    }
    return screen;
}

bool is_false(const GNode* n) {
    if (n == nullptr || !n->has_text) return false;
    const std::string v = lowercase(n->text);
    return v == "false" || v == "0" || v == "no";
}

Trace interpret(const Tree& tree, const GNode& gml, const DrawingReadOptions& options) {
    std::vector<std::vector<RawPoint>> strokes;
    std::size_t total = 0;
    bool all_time = true;
    bool all_pressure = true;
    bool any_tag = false;
    bool written_by_ductus = false;  // our own writer: <t> is known to be seconds
    for (const GNode& tag : gml.children) {
        if (tag.name != "tag") continue;
        any_tag = true;
        if (const GNode* header = tag.child("header"))
            if (const GNode* client = header->child("client"))
                if (const GNode* name = client->child("name"))
                    written_by_ductus = written_by_ductus || (name->has_text && name->text == "ductus");
        const Screen screen = read_screen(tag, tree);
        for (const GNode& drawing : tag.children) {
            if (drawing.name != "drawing") continue;
            for (const GNode& stroke : drawing.children) {
                if (stroke.name != "stroke") continue;
                if (is_false(stroke.child("isdrawing"))) continue;  // a pen-up move, not ink
                std::vector<RawPoint>& out = strokes.emplace_back();
                for (const GNode& pt : stroke.children) {
                    if (pt.name != "pt") continue;
                    if (++total > options.max_points)
                        tree.fail(pt, "too many points (limit " + std::to_string(options.max_points) + ")");
                    const GNode* x = pt.child("x");
                    const GNode* y = pt.child("y");
                    if (x == nullptr) tree.fail(pt, "point without <x>");
                    if (y == nullptr) tree.fail(pt, "point without <y>");
                    RawPoint p{};
                    const double yr = tree.number(*y);
                    p.position = {tree.number(*x) * screen.sx, (screen.y_up ? yr : 1.0 - yr) * screen.sy};
                    const GNode* t = pt.child_any({"t", "time"});
                    p.t = t ? tree.number(*t) : std::numeric_limits<double>::quiet_NaN();
                    all_time = all_time && t != nullptr;
                    const GNode* pres = pt.child_any({"pres", "pressure"});
                    p.pressure = pres ? tree.number(*pres) : std::numeric_limits<double>::quiet_NaN();
                    if (pres && p.pressure < 0.0) tree.fail(*pres, "negative pressure");
                    all_pressure = all_pressure && pres != nullptr;
                    out.push_back(p);
                }
            }
        }
    }
    if (!any_tag) tree.fail(gml, "no <tag> in the GML document");

    // Time: seconds unless the typical sample interval is over a second, which only milliseconds
    // explain (EyeWriter files store ms in <time>). Clocks that restart per drawing or stroke are
    // chained, with a 0.25 s pen-up gap, so time never runs backwards between strokes.
    double time_scale = 1.0;
    if (all_time && total > 0 && !written_by_ductus) {
        std::vector<double> steps;
        for (const auto& s : strokes)
            for (std::size_t i = 1; i < s.size(); ++i)
                if (s[i].t > s[i - 1].t) steps.push_back(s[i].t - s[i - 1].t);
        if (!steps.empty()) {
            auto mid = steps.begin() + static_cast<std::ptrdiff_t>(steps.size() / 2);
            std::nth_element(steps.begin(), mid, steps.end());
            if (*mid > 1.0) time_scale = 1e-3;
        }
    }
    double pressure_scale = 1.0;
    if (all_pressure && total > 0) {
        // Some clients write 0…255 or 0…1023; bring those to 0…1.
        double max_p = 0.0;
        for (const auto& s : strokes)
            for (const RawPoint& p : s) max_p = std::max(max_p, p.pressure);
        if (max_p > 1.0) pressure_scale = 1.0 / max_p;
    }

    constexpr double kRestartGap = 0.25;
    Trace trace;
    double offset = 0.0;
    double last_end = -std::numeric_limits<double>::infinity();
    bool first = true;
    for (const auto& s : strokes) {
        TraceStroke& ts = trace.strokes.emplace_back();
        ts.points.reserve(s.size());
        if (all_time && !s.empty()) {
            const double start = s.front().t * time_scale;
            if (first) {
                offset = -start;  // the drawing starts at t = 0
                first = false;
            } else if (start + offset < last_end) {
                offset = last_end + kRestartGap - start;
            }
        }
        for (const RawPoint& p : s) {
            TracePoint tp;
            tp.position = p.position;
            if (all_time) {
                tp.t = p.t * time_scale + offset;
                last_end = std::max(last_end, tp.t);
            }
            if (all_pressure) tp.pressure = p.pressure * pressure_scale;
            ts.points.push_back(tp);
        }
    }
    return finish_trace(std::move(trace), tree.source, options);
}

}  // namespace

Trace read_gml_xml(std::string_view text, std::string_view source, const DrawingReadOptions& options) {
    pugi::xml_document doc;
    const pugi::xml_parse_result result = doc.load_buffer(text.data(), text.size(), pugi::parse_default, pugi::encoding_auto);
    if (!result)
        input_error(source, position_text(text, static_cast<std::size_t>(std::max<std::ptrdiff_t>(result.offset, 0))),
                    std::string("XML error: ") + result.description());
    const pugi::xml_node root = doc.document_element();
    Tree tree;
    tree.source = source;
    if (!root) input_error(source, "", "no XML root element");
    if (local_name(root.name()) != "gml")
        input_error(source, "root element", std::string("expected <gml>, found <") + root.name() + ">");
    const LineIndex lines(text);
    tree.root.name = "gml";
    tree.root.label = root.name();
    build_xml(root, tree.root, lines, tree, 0);
    link_parents(tree.root);
    return interpret(tree, tree.root, options);
}

Trace read_gml_json(std::string_view text, std::string_view source, const DrawingReadOptions& options) {
    check_json_depth(text, source);
    nlohmann::json doc;
    try {
        doc = nlohmann::json::parse(text.begin(), text.end());
    } catch (const nlohmann::json::parse_error& e) {
        const std::size_t at = e.byte > 0 ? e.byte - 1 : 0;
        input_error(source, position_text(text, at) + " (byte " + std::to_string(e.byte) + ")",
                    std::string("JSON error: ") + e.what());
    } catch (const nlohmann::json::exception& e) {
        // out_of_range 406: a number literal beyond double (1e999) is not a parse_error.
        input_error(source, "JSON", std::string("JSON error: ") + e.what());
    }
    if (!doc.is_object()) input_error(source, "JSON pointer /", "expected an object with \"gml\"");
    Tree tree;
    tree.json = true;
    tree.source = source;
    const nlohmann::json* gml = &doc;
    std::string label;
    if (const auto it = doc.find("gml"); it != doc.end()) {
        gml = &*it;
        label = "gml";
    } else if (!doc.contains("tag")) {
        input_error(source, "JSON pointer /", "no \"gml\" object");
    }
    if (!gml->is_object()) input_error(source, "JSON pointer /" + label, "expected an object");
    tree.root.name = "gml";
    tree.root.label = label;
    build_json(*gml, tree.root);
    link_parents(tree.root);
    return interpret(tree, tree.root, options);
}

}  // namespace ductus::detail
