#pragma once
// Fidelity of a plot to the drawing it came from: how far the plotted pen-down path strays from
// the input, both ways (every plotted point from the input, every input point from the plot), in
// millimetres at plotted size. This, not the distance from ductus' own smoothed path, is what a
// user sees on paper.
#include <cstddef>
#include <optional>
#include <span>
#include <vector>

#include "ductus/motion/machine.hpp"
#include "ductus/motion/program.hpp"
#include "ductus/planner/vec2.hpp"

namespace ductus::motion {

using Polyline = std::vector<Vec2>;

struct PathDeviation {
    double max_mm = 0.0;               ///< the larger of the two directed maxima
    double p99_mm = 0.0;               ///< 99th percentile of all measured distances, both directions
    double drawn_to_input_mm = 0.0;    ///< max over plotted points of the distance to the input
    double input_to_drawn_mm = 0.0;    ///< max over input points of the distance to the plot
    std::size_t points = 0;            ///< distances measured
};

/// Distances from points on `from` (every vertex, and points every `spacing` along its segments)
/// to the nearest segment (or dot) of `to`, pooled with the reverse direction. nullopt when either
/// side has no points. A uniform grid keeps it near linear in the number of points.
std::optional<PathDeviation> path_deviation(std::span<const Polyline> input, std::span<const Polyline> drawn, double spacing_mm);

/// The pen-down path a program draws, in machine mm: from the motor steps for EBB programs (as the
/// board executes them), from the commanded end points otherwise; one polyline per pen-down run.
std::vector<Polyline> program_polylines(const Program& program, const MachineProfile& m);

}  // namespace ductus::motion
