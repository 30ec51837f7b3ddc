#include "ductus/motion/pens.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "ductus/planner/errors.hpp"

namespace ductus::motion {
namespace {

std::string lower(std::string_view s) {
    std::string out(s);
    for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return out;
}

[[noreturn]] void field_error(std::string_view source, const std::string& field, const std::string& what) {
    throw InputError(std::string(source) + ": " + field + ": " + what);
}

double number_field(const nlohmann::json& o, const char* key, const std::string& where, std::string_view source, double lo, double hi) {
    const auto& v = o.at(key);
    if (!v.is_number()) field_error(source, where + "." + key, "expected a number");
    const double x = v.get<double>();
    if (!std::isfinite(x) || x < lo || x > hi)
        field_error(source, where + "." + key, "must be between " + std::to_string(lo) + " and " + std::to_string(hi));
    return x;
}

}  // namespace

std::vector<Pen> parse_pens(const nlohmann::json& j, std::string_view source) {
    const nlohmann::json* list = &j;
    if (j.is_object()) {
        if (!j.contains("pens")) field_error(source, "pens", "missing (expected {\"pens\": [ … ]})");
        list = &j.at("pens");
    }
    if (!list->is_array()) field_error(source, "pens", "expected an array of pens");
    std::vector<Pen> pens;
    for (std::size_t i = 0; i < list->size(); ++i) {
        const nlohmann::json& o = (*list)[i];
        const std::string where = "pens[" + std::to_string(i) + "]";
        if (!o.is_object()) field_error(source, where, "expected an object");
        for (const auto& [key, value] : o.items()) {
            static const char* known[] = {"name", "colour", "color", "width_mm", "speed_mm_s", "down_percent", "layers"};
            if (std::find(std::begin(known), std::end(known), key) == std::end(known))
                field_error(source, where + "." + key, "unknown field (name, colour, width_mm, speed_mm_s, down_percent, layers)");
            (void)value;
        }
        Pen p;
        if (o.contains("name")) {
            if (!o["name"].is_string()) field_error(source, where + ".name", "expected a string");
            p.name = o["name"].get<std::string>();
        }
        for (const char* key : {"colour", "color"}) {
            if (!o.contains(key)) continue;
            if (!o[key].is_string()) field_error(source, where + "." + key, "expected a colour string such as \"#ff0000\" or \"red\"");
            const auto c = normalise_colour(o[key].get<std::string>());
            if (!c) field_error(source, where + "." + key, "not a colour: '" + o[key].get<std::string>() + "'");
            p.colour = *c;
        }
        if (o.contains("width_mm")) p.width_mm = number_field(o, "width_mm", where, source, 0.0, 50.0);
        if (o.contains("speed_mm_s")) p.speed_mm_s = number_field(o, "speed_mm_s", where, source, 1e-3, 1e5);
        if (o.contains("down_percent")) p.down_percent = number_field(o, "down_percent", where, source, 0.0, 100.0);
        if (o.contains("layers")) {
            const auto& l = o["layers"];
            if (!l.is_array()) field_error(source, where + ".layers", "expected an array of layer names or numbers");
            for (const auto& x : l) {
                if (x.is_string()) p.layers.push_back(x.get<std::string>());
                else if (x.is_number_integer()) p.layers.push_back(std::to_string(x.get<long>()));
                else field_error(source, where + ".layers", "expected layer names (strings) or numbers");
            }
        }
        if (p.name.empty()) p.name = p.colour.empty() ? "pen " + std::to_string(i + 1) : colour_name(p.colour);
        pens.push_back(std::move(p));
    }
    return pens;
}

std::vector<Pen> read_pen_file(const std::string& path) {
    std::ifstream in(path);
    if (!in) throw InputError("--pens " + path + ": cannot read the file");
    std::stringstream ss;
    ss << in.rdbuf();
    nlohmann::json j;
    try {
        j = nlohmann::json::parse(ss.str());
    } catch (const nlohmann::json::parse_error& e) {
        throw InputError("--pens " + path + ": not JSON (" + e.what() + ")");
    }
    return parse_pens(j, path);
}

PenAssignment assign_pens(const std::vector<LayerInfo>& layers, const std::vector<Pen>& table) {
    PenAssignment a;
    std::vector<std::size_t> table_slot(table.size(), SIZE_MAX);  // table pen → index in a.pens
    auto use_table = [&](std::size_t t) {
        if (table_slot[t] == SIZE_MAX) {
            table_slot[t] = a.pens.size();
            a.pens.push_back(table[t]);
        }
        return table_slot[t];
    };
    auto find_table = [&](const LayerInfo& l) -> std::optional<std::size_t> {
        const std::string name = lower(l.name);
        const std::string number = l.number ? std::to_string(*l.number) : std::string();
        for (std::size_t t = 0; t < table.size(); ++t)
            for (const std::string& want : table[t].layers)
                if (lower(want) == name || (!number.empty() && want == number)) return t;
        if (!l.colour.empty())
            for (std::size_t t = 0; t < table.size(); ++t)
                if (table[t].colour == l.colour) return t;
        for (std::size_t t = 0; t < table.size(); ++t)
            if (!name.empty() && lower(table[t].name) == name) return t;
        return std::nullopt;
    };
    for (const LayerInfo& l : layers) {
        if (const auto t = find_table(l)) {
            a.layer_pen.push_back(use_table(*t));
            continue;
        }
        // A pen of the layer's own: layers of one colour share it (a layer without a colour gets its own).
        std::optional<std::size_t> same;
        for (std::size_t p = 0; p < a.pens.size() && !l.colour.empty(); ++p)
            if (a.pens[p].colour == l.colour) same = p;
        if (same) {
            a.layer_pen.push_back(*same);
            continue;
        }
        Pen p;
        p.colour = l.colour;
        p.width_mm = l.stroke_width_mm;
        p.name = l.colour.empty() ? display_name(l) : colour_name(l.colour);
        a.layer_pen.push_back(a.pens.size());
        a.pens.push_back(std::move(p));
    }
    return a;
}

std::vector<Section> layer_sections(const std::vector<LayerInfo>& layers, const PenAssignment& pens) {
    std::vector<Section> out;
    for (std::size_t i = 0; i < layers.size(); ++i) {
        const LayerInfo& l = layers[i];
        Section s;
        s.layer = display_name(l);
        s.pen = pens.layer_pen.at(i);
        const Pen& pen = pens.pens.at(s.pen);
        s.pen_name = pen.name;
        if (!out.empty() && out.back().pen != s.pen) s.pause = PauseKind::pen_change;
        else if (l.pause_before) s.pause = PauseKind::pause;
        if (s.pause != PauseKind::none) s.message = pause_message(s.pause, s.pen, pen, s.layer);
        s.delay_s = l.delay_s.value_or(0.0);
        s.pen_down_percent = l.pen_down_percent ? l.pen_down_percent : pen.down_percent;
        out.push_back(std::move(s));
    }
    return out;
}

std::string_view to_string(PauseKind k) {
    switch (k) {
        case PauseKind::none: return "none";
        case PauseKind::pen_change: return "pen-change";
        case PauseKind::pause: return "pause";
        case PauseKind::copy: return "copy";
    }
    return "none";
}

std::string pause_message(PauseKind kind, std::size_t pen, const Pen& p, std::string_view layer) {
    const std::string what = "pen " + std::to_string(pen + 1) + " (" + p.name + ", layer '" + std::string(layer) + "')";
    switch (kind) {
        case PauseKind::pen_change: return "insert " + what + ", then continue";
        case PauseKind::copy: return "put in a new sheet for the next copy (" + what + "), then continue";
        default: return "paused before layer '" + std::string(layer) + "' (" + what + "); continue when ready";
    }
}

}  // namespace ductus::motion
