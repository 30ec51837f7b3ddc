#pragma once
// Path optimisation for drawings whose strokes have no timing of their own (SVG, text): join
// strokes that continue one another, so the pen does not lift where the drawing does not, and
// order strokes nearest-first, reversing them where that shortens pen-up travel. Timing is given
// afterwards (path_timing.hpp), so a reversed stroke is drawn with its own ΣΛ profile.
#include <cstddef>

#include "ductus/planner/trace.hpp"
#include "ductus/planner/vec2.hpp"

namespace ductus {

struct PathOrderStats {
    std::size_t strokes_in = 0;
    std::size_t strokes_out = 0;
    std::size_t reversed = 0;
    double travel_before = 0.0;  ///< pen-up distance in drawing order from `start` (drawing units)
    double travel_after = 0.0;
};

/// Joins each stroke to the next when the next starts within `gap` of where it ends (as axicli's
/// "connect adjoining paths" and vpype's linemerge without reordering); the shared point is kept once.
Trace join_adjoining(const Trace& trace, double gap, PathOrderStats* stats = nullptr);

/// Greedy nearest-neighbour order from `start`, each stroke entered at whichever end is nearer
/// (a uniform grid of stroke ends keeps it near linear); strokes are then joined where they meet
/// within `gap`. Never longer in pen-up travel than the input order: if it were, the input order is kept.
Trace order_paths(const Trace& trace, Vec2 start, double gap, PathOrderStats* stats = nullptr);

/// Pen-up distance of drawing the strokes in order, starting from `start`.
double travel_length(const Trace& trace, Vec2 start);

}  // namespace ductus
