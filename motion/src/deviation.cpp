#include "ductus/motion/deviation.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <utility>

#include "ductus/motion/kinematics.hpp"
#include "ductus/planner/polyline_distance.hpp"

namespace ductus::motion {
namespace {

/// Directed distances from `from` (vertices and points every `spacing` along segments) to `grid`.
void measure(std::span<const Polyline> from, const PolylineDistance& grid, double spacing, std::vector<double>& out, double& max) {
    auto at = [&](Vec2 p) {
        const double d = grid.distance(p);
        out.push_back(d);
        max = std::max(max, d);
    };
    for (const Polyline& l : from) {
        if (l.empty()) continue;
        at(l.front());
        for (std::size_t i = 1; i < l.size(); ++i) {
            const double len = distance(l[i - 1], l[i]);
            const auto n = static_cast<std::size_t>(std::ceil(len / spacing));
            for (std::size_t k = 1; k <= n; ++k) at(l[i - 1] + (static_cast<double>(k) / static_cast<double>(n)) * (l[i] - l[i - 1]));
            if (n == 0) at(l[i]);
        }
    }
}

}  // namespace

std::optional<PathDeviation> path_deviation(std::span<const Polyline> input, std::span<const Polyline> drawn, double spacing_mm) {
    auto points = [](std::span<const Polyline> set) {
        std::size_t n = 0;
        for (const Polyline& l : set) n += l.size();
        return n;
    };
    if (points(input) == 0 || points(drawn) == 0) return std::nullopt;
    const double spacing = spacing_mm > 0.0 ? spacing_mm : 0.05;
    PathDeviation d;
    std::vector<double> all;
    {
        const PolylineDistance to_input(input);
        measure(drawn, to_input, spacing, all, d.drawn_to_input_mm);
    }
    {
        const PolylineDistance to_drawn(drawn);
        measure(input, to_drawn, spacing, all, d.input_to_drawn_mm);
    }
    d.points = all.size();
    d.max_mm = std::max(d.drawn_to_input_mm, d.input_to_drawn_mm);
    const auto k = static_cast<std::size_t>(std::floor(0.99 * static_cast<double>(all.size() - 1)));
    std::nth_element(all.begin(), all.begin() + static_cast<std::ptrdiff_t>(k), all.end());
    d.p99_mm = all[k];
    return d;
}

std::vector<Polyline> program_polylines(const Program& program, const MachineProfile& m) {
    std::vector<Polyline> out;
    const bool from_steps = program.dialect == Dialect::ebb;
    Vec2 at = m.home;
    bool drawing = false;
    for (const Command& c : program.commands) {
        const Vec2 end = from_steps ? forward(m.kinematics, c.joints) : c.end;
        const bool moves = c.kind == CommandKind::draw || c.kind == CommandKind::travel;
        if (c.kind == CommandKind::pen_down) {
            out.push_back({end});  // a dot, even when nothing moves before the pen lifts
            drawing = true;
        } else if (c.kind == CommandKind::pen_up) {
            drawing = false;
        } else if (drawing && moves && c.pen_down) {
            if (out.empty()) out.push_back({at});
            if (distance(out.back().back(), end) > 0.0) out.back().push_back(end);
        }
        if (moves || c.kind == CommandKind::pen_down) at = end;
    }
    return out;
}

}  // namespace ductus::motion
