#pragma once
// Exact distance from query points to a polyline or a set of polylines, through a uniform grid of
// their segments (each segment listed in every cell it passes through), so a query costs about the
// segments near it rather than all of them. Used to measure how far a reconstruction strays from
// its input and how far a plot strays from its drawing.
#include <cstddef>
#include <span>
#include <utility>
#include <vector>

#include "ductus/planner/vec2.hpp"

namespace ductus {

class PolylineDistance {
public:
    /// One polyline; a single point is a polyline of one degenerate segment. Throws
    /// std::invalid_argument for an empty polyline.
    explicit PolylineDistance(std::span<const Vec2> polyline);
    /// Several polylines (pen lifts between them are not segments); empty ones are skipped. Throws
    /// std::invalid_argument when there is no point at all.
    explicit PolylineDistance(std::span<const std::vector<Vec2>> polylines);

    struct Nearest {
        double distance = 0.0;
        std::size_t segment = 0;  ///< index of the nearest segment: for one polyline, i for points i, i + 1
        double fraction = 0.0;    ///< where on that segment, in [0, 1]
    };
    [[nodiscard]] Nearest nearest(Vec2 q) const;
    [[nodiscard]] double distance(Vec2 q) const { return nearest(q).distance; }
    /// Distance from q to one segment (as numbered by nearest()): an upper bound on distance(q).
    [[nodiscard]] double segment_distance(Vec2 q, std::size_t segment) const;

private:
    void build();

    std::vector<std::pair<Vec2, Vec2>> segments_;
    Vec2 origin_{};
    double cell_ = 1.0;
    std::ptrdiff_t columns_ = 1;
    std::ptrdiff_t rows_ = 1;
    std::vector<std::size_t> cell_start_;  ///< CSR layout: segments of cell c are entries [start[c], start[c + 1])
    std::vector<std::size_t> entries_;
};

}  // namespace ductus
