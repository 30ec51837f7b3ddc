#pragma once
// SVG previews: the drawing (speed as colour), overlays (input, targets, key points, work area),
// and speed-versus-time plots. Shared by render, reconstruct, compile and sim.
#include <optional>
#include <string>
#include <vector>

#include "ductus/planner/plan.hpp"
#include "ductus/planner/trajectory.hpp"
#include "ductus/planner/vec2.hpp"

namespace ductus::cli {

struct PathLayer {
    std::string label;
    std::string color = "#888888";
    std::vector<std::vector<Vec2>> polylines;
    double width = 1.0;  ///< px
    bool dashed = false;
    double opacity = 1.0;
};

struct PointLayer {
    std::string label;
    std::string color = "#d62728";
    std::vector<Vec2> points;
    double radius = 3.0;  ///< px
    bool hollow = false;
};

struct SpeedSeries {
    std::string label;
    std::string color = "#1f77b4";
    std::vector<double> t;
    std::vector<double> speed;
};

struct Box {
    Vec2 min;
    Vec2 max;
};

struct Preview {
    std::string title;
    std::vector<PathLayer> paths;          ///< drawn first
    std::optional<Trajectory> speed_coloured;  ///< pen-down samples, coloured slow (blue) to fast (red)
    std::vector<PointLayer> points;        ///< drawn last
    std::vector<SpeedSeries> speed_plots;  ///< speed vs time panel below the drawing
    std::optional<Box> frame;              ///< e.g. the machine's work area, drawn and included in the view
    std::vector<std::string> notes;        ///< lines of text under the title
    bool y_down = false;                   ///< coordinates have y down the page (drawn as they are, not flipped)
    std::string speed_unit = "units/s";    ///< of the speed panel's axis
};

std::string render_svg(const Preview& preview);
/// The same for a preview that is no longer needed: a y-down preview is mirrored in place, not copied.
std::string render_svg(Preview&& preview);

/// Pen-down polylines of a trajectory, split at segment changes and pen lifts.
std::vector<std::vector<Vec2>> pen_down_polylines(const Trajectory& trajectory);
/// Speed series from a trajectory's velocities (pen-down and pen-up samples).
SpeedSeries speed_series(const Trajectory& trajectory, std::string label, std::string color);
/// The standard picture of a plan: speed-coloured trajectory, target polygons and points, speed plot.
Preview plan_preview(const Plan& plan, const Trajectory& trajectory, std::string title);

}  // namespace ductus::cli
