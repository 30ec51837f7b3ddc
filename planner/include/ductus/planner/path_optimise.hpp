#pragma once
// Path optimisation for plotter drawings, in one call: what vpype's linemerge, linesort, reloop,
// linesimplify and filter and axicli's reordering do. Callers pass the strokes of one pen (one
// layer) at a time; every output stroke keeps the layer of the strokes it was made from.
//
// Steps, in order: drop duplicates → join file-adjacent paths (as join_adjoining) → join paths
// whose ends meet anywhere in the drawing (either end, reversing as needed) → drop short paths →
// simplify → order (greedy nearest end with reversal and reloop, then 2-opt / Or-opt) → join what
// now meets. The result is the best in pen-up travel of that order, the merged paths in file order,
// and the kept paths in file order joined as join_adjoining would: so it never travels further than
// the file order of what it keeps, and never has more pen-downs than join_adjoining of the input.
// Details and figures: docs/drawings.md, "Path optimisation".
#include <cstddef>

#include "ductus/planner/trace.hpp"
#include "ductus/planner/vec2.hpp"

namespace ductus {

struct PathOptimiseOptions {
    Vec2 start;                     ///< where the pen is before the first path (machine home in drawing units)
    double merge_tolerance = 0.05;  ///< ends this close (drawing units) meet: joins, duplicates, closed paths
    bool merge = true;              ///< join paths whose ends meet, reversing where needed
    /// Drop a path when an earlier kept one is the same or reversed: both ends and every point of
    /// each within merge_tolerance of the other path. A duplicate the drawing passes through (the
    /// paths before and after it in the file continue into and out of it) is kept, since dropping it
    /// would lift the pen there.
    bool dedupe = true;
    bool reorder = true;   ///< greedy nearest end with reversal, then 2-opt and Or-opt with reversal
    bool reloop = true;    ///< a closed path (first and last point within merge_tolerance) may start at any vertex
    double min_length = 0.0;     ///< drop paths (after joining) drawn shorter than this; 0 keeps all, >0 drops dots
    double simplify = 0.0;       ///< Douglas–Peucker: every point stays within this of the original (0: none)
    double time_budget_s = 1.0;  ///< thread CPU time for the improvement pass; 0 skips it
};

struct PathOptimiseStats {
    std::size_t paths_in = 0;    ///< input strokes, empty ones included
    std::size_t paths_out = 0;   ///< output strokes (pen-downs)
    std::size_t merged = 0;      ///< input strokes appended to another: paths_in = out + merged + duplicates + filtered
    std::size_t duplicates = 0;  ///< input strokes dropped as duplicates
    std::size_t filtered = 0;    ///< input strokes dropped as empty or in a path shorter than min_length
    std::size_t reversed = 0;    ///< input strokes drawn against their file direction
    std::size_t reloops = 0;     ///< closed output paths that start elsewhere than their first point
    /// Pen-up distance from `start` to the first path and between paths; neither counts a return to
    /// `start`. Before: every non-empty input stroke in file order, without joining.
    double travel_before = 0.0;
    double travel_after = 0.0;
    std::size_t points_in = 0;
    std::size_t points_out = 0;
    /// Which order won: "optimised", "merged file order" or "file order" (join_adjoining of the kept paths).
    const char* chosen = "file order";
    std::size_t improve_moves = 0;  ///< 2-opt and Or-opt moves applied
    /// The improvement pass stopped on time_budget_s rather than at a local optimum or its work
    /// limit (which grows with the input); only then can the result differ between machines.
    bool budget_exhausted = false;
};

/// Throws InputError for negative or non-finite options or a non-finite coordinate.
Trace optimise_paths(const Trace& trace, const PathOptimiseOptions& options, PathOptimiseStats* stats = nullptr);

}  // namespace ductus
