#include "ductus/planner/layers.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>

#include "ductus/planner/errors.hpp"
#include "ductus/planner/trace.hpp"

namespace ductus {
namespace {

std::string lower(std::string_view s) {
    std::string out(s);
    for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return out;
}

/// Reads a non-negative integer at s[i…]; advances i past it.
std::optional<long> read_integer(std::string_view s, std::size_t& i) {
    const std::size_t start = i;
    while (i < s.size() && std::isdigit(static_cast<unsigned char>(s[i]))) ++i;
    if (i == start) return std::nullopt;
    long v = 0;
    const auto r = std::from_chars(s.data() + start, s.data() + i, v);
    if (r.ec != std::errc()) return std::nullopt;
    return v;
}

struct NamedColour {
    const char* name;
    const char* hex;
};
// The CSS keywords plotter files use for pens (vpype's `color`, Inkscape's palette), and a few more.
constexpr std::array<NamedColour, 22> kColours{{
    {"black", "#000000"}, {"white", "#ffffff"}, {"red", "#ff0000"},     {"lime", "#00ff00"},   {"blue", "#0000ff"},
    {"cyan", "#00ffff"},  {"magenta", "#ff00ff"}, {"yellow", "#ffff00"}, {"green", "#008000"}, {"navy", "#000080"},
    {"purple", "#800080"}, {"teal", "#008080"},  {"olive", "#808000"},  {"maroon", "#800000"}, {"gray", "#808080"},
    {"silver", "#c0c0c0"}, {"orange", "#ffa500"}, {"brown", "#a52a2a"}, {"pink", "#ffc0cb"},   {"gold", "#ffd700"},
    {"aqua", "#00ffff"},  {"fuchsia", "#ff00ff"},
}};

}  // namespace

LayerInfo parse_layer_name(std::string_view name) {
    LayerInfo info;
    info.name = std::string(name);
    std::size_t i = 0;
    while (i < name.size() && std::isspace(static_cast<unsigned char>(name[i]))) ++i;
    if (i < name.size() && name[i] == '%') {
        info.documentation = true;
        return info;
    }
    if (i < name.size() && name[i] == '!') {
        info.pause_before = true;
        ++i;
        while (i < name.size() && std::isspace(static_cast<unsigned char>(name[i]))) ++i;
    }
    if (const auto n = read_integer(name, i); n && *n <= 1000) info.number = static_cast<int>(*n);
    // Escape codes follow the number (or each other) directly: +H40 +S25 +D500.
    while (i + 1 < name.size() && name[i] == '+') {
        const char code = static_cast<char>(std::toupper(static_cast<unsigned char>(name[i + 1])));
        std::size_t j = i + 2;
        const auto v = read_integer(name, j);
        if (!v || (code != 'H' && code != 'S' && code != 'D')) break;
        if (code == 'H' && *v <= 100) info.pen_down_percent = static_cast<double>(*v);
        if (code == 'S' && *v >= 1 && *v <= 100) info.speed_percent = static_cast<double>(*v);
        if (code == 'D' && *v > 0) info.delay_s = static_cast<double>(*v) / 1000.0;
        i = j;
        while (i < name.size() && name[i] == ' ') ++i;
    }
    return info;
}

GroupBy parse_group_by(std::string_view s) {
    const std::string v = lower(s);
    if (v == "layer" || v == "layers") return GroupBy::layer;
    if (v == "colour" || v == "color") return GroupBy::colour;
    if (v == "none") return GroupBy::none;
    throw InputError("--group-by: expected layer, colour or none, got '" + std::string(s) + "'");
}

LayerOrder parse_layer_order(std::string_view s) {
    const std::string v = lower(s);
    if (v == "document") return LayerOrder::document;
    if (v == "number") return LayerOrder::number;
    throw InputError("--layer-order: expected document or number, got '" + std::string(s) + "'");
}

std::optional<std::string> normalise_colour(std::string_view css) {
    std::string v = lower(css);
    v.erase(std::remove_if(v.begin(), v.end(), [](unsigned char c) { return std::isspace(c); }), v.end());
    if (v.empty() || v == "none" || v == "transparent" || v == "currentcolor" || v == "inherit") return std::nullopt;
    for (const NamedColour& c : kColours)
        if (v == c.name) return std::string(c.hex);
    if (v == "grey") return std::string("#808080");
    auto hex_ok = [&](std::size_t n) {
        return v.size() == n + 1 && std::all_of(v.begin() + 1, v.end(), [](unsigned char c) { return std::isxdigit(c); });
    };
    if (v[0] == '#' && hex_ok(6)) return v;
    if (v[0] == '#' && hex_ok(3)) return std::string{'#', v[1], v[1], v[2], v[2], v[3], v[3]};
    if (v.starts_with("rgb(") && v.back() == ')') {
        std::array<double, 3> ch{};
        std::size_t k = 0, at = 4;
        while (k < 3 && at < v.size() - 1) {
            const std::size_t end = std::min(v.find(',', at), v.size() - 1);
            std::string item = v.substr(at, end - at);
            const bool percent = !item.empty() && item.back() == '%';
            if (percent) item.pop_back();
            double x = 0;
            const auto r = std::from_chars(item.data(), item.data() + item.size(), x);
            if (r.ec != std::errc() || r.ptr != item.data() + item.size()) return std::nullopt;
            ch[k++] = std::clamp(percent ? x * 2.55 : x, 0.0, 255.0);
            at = end + 1;
        }
        if (k != 3) return std::nullopt;
        char buf[8];
        std::snprintf(buf, sizeof buf, "#%02x%02x%02x", static_cast<int>(std::lround(ch[0])), static_cast<int>(std::lround(ch[1])),
                      static_cast<int>(std::lround(ch[2])));
        return std::string(buf);
    }
    return std::nullopt;
}

std::string colour_name(std::string_view hex) {
    for (const NamedColour& c : kColours)
        if (hex == c.hex) return c.name;
    return std::string(hex);
}

std::string display_name(const LayerInfo& layer) {
    if (!layer.name.empty()) return layer.name;
    if (!layer.colour.empty()) return colour_name(layer.colour);
    return "(no layer)";
}

Trace select_layers(const Trace& trace, const std::vector<std::string>& wanted, LayerOrder order, std::string_view source) {
    const std::size_t n = std::max<std::size_t>(trace.layers.size(), 1);
    std::vector<std::size_t> strokes_in(n, 0);
    for (const TraceStroke& s : trace.strokes) ++strokes_in[std::min<std::size_t>(s.layer, n - 1)];
    auto info = [&](std::size_t k) { return k < trace.layers.size() ? trace.layers[k] : LayerInfo{}; };
    std::vector<bool> keep(n, false);
    for (std::size_t k = 0; k < n; ++k) keep[k] = !info(k).documentation && strokes_in[k] > 0;
    if (!wanted.empty()) {
        std::vector<bool> chosen(n, false);
        for (const std::string& w : wanted) {
            std::size_t at = 0;
            const auto number = read_integer(w, at);
            const bool numeric = number && at == w.size();
            bool matched = false;
            for (std::size_t k = 0; k < n; ++k) {
                const LayerInfo l = info(k);
                const bool hit = numeric && l.number ? *l.number == *number : lower(l.name) == lower(w) || lower(display_name(l)) == lower(w);
                if (hit && !l.documentation) {
                    chosen[k] = true;
                    matched = true;
                }
            }
            if (!matched) {
                std::string there;
                for (std::size_t k = 0; k < n; ++k) {
                    if (!keep[k]) continue;
                    const LayerInfo l = info(k);
                    if (!there.empty()) there += ", ";
                    there.append("'").append(display_name(l)).append("'");
                    if (l.number && std::to_string(*l.number) != l.name) there += " (number " + std::to_string(*l.number) + ")";
                }
                throw InputError(std::string(source) + ": --layer " + w + ": no layer of that name or number; the layers are " +
                                 (there.empty() ? std::string("none") : there));
            }
        }
        for (std::size_t k = 0; k < n; ++k) keep[k] = keep[k] && chosen[k];
    }
    std::vector<std::size_t> kept;
    for (std::size_t k = 0; k < n; ++k)
        if (keep[k]) kept.push_back(k);
    if (order == LayerOrder::number) {
        std::stable_sort(kept.begin(), kept.end(), [&](std::size_t a, std::size_t b) {
            const auto na = info(a).number, nb = info(b).number;
            if (na && nb) return *na < *nb;
            return na.has_value() && !nb.has_value();
        });
    }
    Trace out;
    out.page = trace.page;
    out.warnings = trace.warnings;
    std::vector<std::uint32_t> new_index(n, UINT32_MAX);
    for (std::size_t k = 0; k < kept.size(); ++k) {
        new_index[kept[k]] = static_cast<std::uint32_t>(k);
        out.layers.push_back(info(kept[k]));
    }
    for (std::size_t k : kept)
        for (const TraceStroke& s : trace.strokes)
            if (std::min<std::size_t>(s.layer, n - 1) == k) {
                out.strokes.push_back(s);
                out.strokes.back().layer = new_index[k];
            }
    return out;
}

std::vector<Trace> split_layers(const Trace& trace) {
    Trace copy = trace;
    return split_layers(std::move(copy));
}

std::vector<Trace> split_layers(Trace&& trace) {
    const std::size_t n = std::max<std::size_t>(trace.layers.size(), 1);
    std::vector<Trace> out(n);
    for (std::size_t k = 0; k < n; ++k) out[k].layers.push_back(k < trace.layers.size() ? trace.layers[k] : LayerInfo{});
    for (TraceStroke& s : trace.strokes) {
        Trace& t = out[std::min<std::size_t>(s.layer, n - 1)];
        t.strokes.push_back(std::move(s));
        t.strokes.back().layer = 0;
    }
    std::vector<TraceStroke>().swap(trace.strokes);
    std::erase_if(out, [](const Trace& t) { return t.strokes.empty(); });
    if (!out.empty()) {
        out.front().page = trace.page;
        out.front().warnings = std::move(trace.warnings);
    }
    return out;
}

}  // namespace ductus
