#pragma once
// Decoding emitted programs by each machine's own documented conventions, written here from the
// protocol facts (DESIGN §7) and not from ductus' emitters or simulators, so a test can say where
// the pen really goes on a real machine.
//
// EBB/AxiDraw: EM,1 = 16× microstepping = 80 steps/mm (2032/in), EM,2 = 8× = 40 steps/mm;
// SM,ms,m1,m2 moves motor 1 by m1 and motor 2 by m2 steps with m1 = Δx + Δy, m2 = Δx − Δy;
// XM,ms,a,b moves Δx = a, Δy = b steps; SP,1 lifts the pen, SP,0 lowers it. Home is the page's
// top-left corner, +x to the right, +y down the page toward the front.
// G-code (GRBL/Marlin): absolute X/Y in mm (G90, G21); the pen by the machine profile
// (M3 S<down> lowers a servo pen, M5 or M3 S<up> lifts it; or a Z axis).
#include <cmath>
#include <cstdlib>
#include <sstream>
#include <optional>
#include <string>
#include <vector>

#include "ductus/planner/drawing_io.hpp"
#include "ductus/planner/vec2.hpp"

namespace ductus::testing {

using Polylines = std::vector<std::vector<Vec2>>;

inline std::vector<std::string> split_fields(const std::string& line, char sep) {
    std::vector<std::string> out;
    std::string cur;
    for (char c : line) {
        if (c == sep) {
            out.push_back(cur);
            cur.clear();
        } else {
            cur.push_back(c);
        }
    }
    out.push_back(cur);
    return out;
}

/// Pen-down polylines in page mm (origin the page's top-left, y down) of an EBB command file.
inline Polylines decode_ebb(const std::string& text) {
    Polylines out;
    double steps_per_mm = 80.0;
    long long x2 = 0, y2 = 0;  // twice the position in steps: m1 ± m2 may be odd
    bool down = false;
    std::string unix_text = text;  // the board reads CR-terminated commands; files may end lines with LF
    for (char& c : unix_text)
        if (c == '\r') c = '\n';
    std::istringstream in(unix_text);
    std::string line;
    auto here = [&] { return Vec2{static_cast<double>(x2) / (2.0 * steps_per_mm), static_cast<double>(y2) / (2.0 * steps_per_mm)}; };
    while (std::getline(in, line, '\n')) {
        const auto f = split_fields(line, ',');
        if (f.empty() || f[0].empty()) continue;
        if (f[0] == "EM" && f.size() >= 2) {
            steps_per_mm = std::atoi(f[1].c_str()) == 2 ? 40.0 : 80.0;
        } else if (f[0] == "SP" && f.size() >= 2) {
            down = std::atoi(f[1].c_str()) == 0;
            if (down) out.push_back({here()});
        } else if ((f[0] == "SM" || f[0] == "XM") && f.size() >= 4) {
            const long long a = std::atoll(f[2].c_str()), b = std::atoll(f[3].c_str());
            if (f[0] == "SM") {
                x2 += a + b;
                y2 += a - b;
            } else {
                x2 += 2 * a;
                y2 += 2 * b;
            }
            if (down) out.back().push_back(here());
        }
    }
    return out;
}

/// Pen-down polylines in machine mm of G-code whose pen state follows `pen(word, value, down)`: it
/// is called for every word that is not G, X or Y and sets `down`.
template <typename PenRule>
Polylines decode_gcode(const std::string& text, PenRule pen) {
    Polylines out;
    Vec2 at{};
    bool down = false;
    std::istringstream in(text);
    std::string line;
    while (std::getline(in, line)) {
        if (const auto semi = line.find(';'); semi != std::string::npos) line.resize(semi);
        std::istringstream words(line);
        std::string w;
        Vec2 to = at;
        while (words >> w) {
            const double v = w.size() > 1 ? std::atof(w.c_str() + 1) : 0.0;
            if (w[0] == 'X') to.x = v;
            else if (w[0] == 'Y') to.y = v;
            else if (w[0] != 'G') {
                const bool was = down;
                pen(w, v, down);
                if (down && !was) out.push_back({at});
            }
        }
        if (to != at && down) out.back().push_back(to);
        at = to;
    }
    return out;
}

/// A servo pen lowered by `M3 S<down_s>`, lifted by `M5` or another S value.
inline Polylines decode_gcode_servo(const std::string& text, double down_s) {
    return decode_gcode(text, [down_s](const std::string& w, double v, bool& down) {
        if (w == "M5" || w == "M05") down = false;
        else if (w[0] == 'S') down = std::abs(v - down_s) < 1e-9;
    });
}

/// A Z-axis pen that is down below `down_below` mm.
inline Polylines decode_gcode_z(const std::string& text, double down_below) {
    return decode_gcode(text, [down_below](const std::string& w, double v, bool& down) {
        if (w[0] == 'Z') down = v < down_below;
    });
}

/// The SVG's own geometry in page mm (origin top-left, y down), flattened finely by the reader;
/// with `layer`, only that layer's (index in the file's layers, as the reader numbers them).
inline Polylines svg_page_geometry(const std::string& path, std::optional<std::uint32_t> layer = std::nullopt) {
    DrawingReadOptions o;
    o.svg_tolerance_mm = 0.002;
    const Trace t = read_drawing_file(path, o);
    const double h = t.page ? t.page->height_mm : 0.0;
    Polylines out;
    for (const auto& s : t.strokes) {
        if (layer && s.layer != *layer) continue;
        std::vector<Vec2> l;
        for (const auto& p : s.points) l.push_back({p.position.x, h - p.position.y});
        out.push_back(std::move(l));
    }
    return out;
}

/// Largest distance from any point on `a` (vertices and every `step` mm along it) to the nearest
/// point of `b`'s segments, by binning b's segments in cells of `cell` mm.
inline double directed_distance(const Polylines& a, const Polylines& b, double step = 0.02, double cell = 0.5) {
    struct Seg {
        Vec2 p, q;
    };
    std::vector<Seg> segs;
    for (const auto& l : b) {
        if (l.size() == 1) segs.push_back({l[0], l[0]});
        for (std::size_t i = 1; i < l.size(); ++i) segs.push_back({l[i - 1], l[i]});
    }
    auto seg_dist = [](Vec2 p, const Seg& s) {
        const Vec2 d = s.q - s.p;
        const double l2 = dot(d, d);
        const double f = l2 > 0 ? std::fmax(0.0, std::fmin(1.0, dot(p - s.p, d) / l2)) : 0.0;
        return distance(p, s.p + f * d);
    };
    // Bin each segment into every cell its bounding box touches, grown by one cell.
    std::vector<std::vector<std::size_t>> grid;
    Vec2 lo{1e300, 1e300}, hi{-1e300, -1e300};
    for (const Seg& s : segs)
        for (Vec2 p : {s.p, s.q}) {
            lo = {std::fmin(lo.x, p.x), std::fmin(lo.y, p.y)};
            hi = {std::fmax(hi.x, p.x), std::fmax(hi.y, p.y)};
        }
    const long nx = static_cast<long>((hi.x - lo.x) / cell) + 3, ny = static_cast<long>((hi.y - lo.y) / cell) + 3;
    grid.resize(static_cast<std::size_t>(nx * ny));
    auto cx = [&](double x) { return std::max(0L, std::min(nx - 1, static_cast<long>((x - lo.x) / cell) + 1)); };
    auto cy = [&](double y) { return std::max(0L, std::min(ny - 1, static_cast<long>((y - lo.y) / cell) + 1)); };
    for (std::size_t i = 0; i < segs.size(); ++i) {
        const Seg& s = segs[i];
        for (long y = cy(std::fmin(s.p.y, s.q.y)) - 1; y <= cy(std::fmax(s.p.y, s.q.y)) + 1; ++y)
            for (long x = cx(std::fmin(s.p.x, s.q.x)) - 1; x <= cx(std::fmax(s.p.x, s.q.x)) + 1; ++x)
                if (x >= 0 && y >= 0 && x < nx && y < ny) grid[static_cast<std::size_t>(y * nx + x)].push_back(i);
    }
    double worst = 0.0;
    auto probe = [&](Vec2 p) {
        double best = 1e300;
        for (const std::size_t i : grid[static_cast<std::size_t>(cy(p.y) * nx + cx(p.x))]) best = std::fmin(best, seg_dist(p, segs[i]));
        if (best > cell)  // nothing near: every segment
            for (const Seg& s : segs) best = std::fmin(best, seg_dist(p, s));
        worst = std::fmax(worst, best);
    };
    for (const auto& l : a) {
        if (l.empty()) continue;
        probe(l[0]);
        for (std::size_t i = 1; i < l.size(); ++i) {
            const double len = distance(l[i - 1], l[i]);
            const int n = std::max(1, static_cast<int>(std::ceil(len / step)));
            for (int k = 1; k <= n; ++k) probe(l[i - 1] + (static_cast<double>(k) / n) * (l[i] - l[i - 1]));
        }
    }
    return worst;
}

}  // namespace ductus::testing
