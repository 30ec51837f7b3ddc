#pragma once
// From a Trajectory to a Program: layout on the work area, the envelope guard, pen-up travel, time
// scaling after IK, and the emitter for the machine's dialect. The functions below are also the
// building blocks the CLI (`ductus compile`, `ductus sample --machine`) uses.
#include <string>
#include <vector>

#include "ductus/motion/machine.hpp"
#include "ductus/motion/page.hpp"
#include "ductus/motion/pens.hpp"
#include "ductus/motion/program.hpp"
#include "ductus/motion/time_scaling.hpp"
#include "ductus/planner/trajectory.hpp"

namespace ductus::motion {

/// Page placement (page.hpp) plus what layout does to the gestures themselves.
struct LayoutOptions : PageOptions {
    bool reorder = false;  ///< greedy nearest-neighbour order of gestures (each keeps its direction)
    double slack_mm = 0.0; ///< samples at most this far outside the work area are moved onto its edge
    /// The bounds to place (drawing units, after rotation) instead of the trajectory's own: a
    /// selection of layers stays where it is in the whole drawing.
    std::optional<Box2> place_by;
};

enum class OutputFormat { gcode, ebb, setpoints };

/// How the time scale is chosen (time_scaling.hpp): each gesture its own k_i (its velocity profile
/// keeps its shape; one fast flourish does not slow the rest), or one k* for the whole drawing (one
/// clock, e.g. for animation or comparison).
enum class TimeScaleMode { per_gesture, global };
TimeScaleMode parse_time_scale(std::string_view s);  ///< per-gesture | global; InputError otherwise

struct CompileOptions {
    LayoutOptions layout;
    bool clip = false;  ///< drop samples outside the envelope instead of refusing the drawing
    /// > 0: actuator derivatives for the time scale over this window (compute_time_scaling), for
    /// exact-geometry paths whose vertices are corners in no time.
    double derivative_window_s = 0.0;
    /// How the pen's own limits are measured for the time scale: exact-geometry paths, whose
    /// corners and curves path timing bounds, are measured along the path (time_scaling.hpp).
    PenPathMeasure pen_path_measure = PenPathMeasure::vector;
    TimeScaleMode time_scale = TimeScaleMode::per_gesture;
    /// Layers and pens (pens.hpp), in drawing order; empty: one section, no pauses. Gestures are
    /// reordered (LayoutOptions::reorder) only within a section.
    std::vector<Section> sections;
    std::vector<Pen> pens;
};

/// One pen-down run in machine mm on its own clock (samples[0].t = 0), after layout.
struct PlacedGesture {
    std::uint32_t source = 0;  ///< index of the gesture in the input
    std::vector<Sample> samples;
};

/// Splits a trajectory into pen-down gestures (by `segment` and pen state) and places them:
/// every sample's position and velocity in machine mm, times relative to each gesture's start.
/// Never refuses a drawing that does not fit (guard_envelope does).
std::vector<PlacedGesture> layout(const Trajectory& input, const MachineProfile& m, const LayoutOptions& o);

struct LayoutResult {
    std::vector<PlacedGesture> gestures;
    Placement placement;
};
/// layout() with the placement it used; `clip` lets a drawing that does not fit through (the
/// envelope guard then drops what lies outside) instead of refusing it.
LayoutResult layout_placed(const Trajectory& input, const MachineProfile& m, const LayoutOptions& o, bool clip = false);
/// The same for a drawing already split into gestures, in drawing order (planner's time_path_runs):
/// each trajectory that is one pen-down run becomes a gesture with its own samples, moved, not copied;
/// any other is split as above.
LayoutResult layout_placed(std::vector<Trajectory>&& runs, const MachineProfile& m, const LayoutOptions& o, bool clip = false);

/// The envelope guard: throws InputError naming gesture, time and position of the first sample
/// outside the work area or out of reach. Samples within `slack_mm` outside the work area are moved
/// onto its edge. With `clip`, removes samples outside instead (splitting gestures) and returns how
/// many were dropped.
std::size_t guard_envelope(std::vector<PlacedGesture>& gestures, const MachineProfile& m, bool clip, double slack_mm = 0.0);

/// Greedy nearest-neighbour order starting from the machine's home.
void order_gestures(std::vector<PlacedGesture>& gestures, Vec2 home);

/// The section (index into `sections`) of the pen-down run `gesture` of the input; 0 without sections.
std::size_t section_of(const std::vector<Section>& sections, std::uint32_t gesture);

/// Pen-down runs of a trajectory (what layout() turns into gestures).
std::size_t pen_down_runs(const Trajectory& t);

/// The whole program as a trajectory on the program clock: pen-down samples (time-scaled), pen-up
/// travel and pen settle waits. This is what `ductus sample --machine` writes.
struct MachineTimeline {
    Trajectory trajectory;       ///< machine mm, program clock
    TimeScaling scaling;
};

/// Everything `ductus compile` does, for a trajectory already in the input's own units.
Program compile(const Trajectory& input, const MachineProfile& m, OutputFormat format, const CompileOptions& o,
                ProgramReport* report = nullptr);

/// The same, freeing the input's samples as soon as they are laid out (big drawings: the
/// trajectory and its placed copy are not held at once).
Program compile(Trajectory&& input, const MachineProfile& m, OutputFormat format, const CompileOptions& o,
                ProgramReport* report = nullptr);

/// The same for a drawing already split into gestures (layout_placed above): a big drawing's samples
/// are held once, from path timing to the emitter.
Program compile(std::vector<Trajectory>&& runs, const MachineProfile& m, OutputFormat format, const CompileOptions& o,
                ProgramReport* report = nullptr);

/// CPU time (this thread) of compile()'s two halves, for `ductus bench motion`.
struct StageTimes {
    double prepare_s = 0.0;  ///< layout, guard, ordering, IK, time scaling, timeline
    double emit_s = 0.0;     ///< the dialect's emitter (segmentation and formatting)
};
Program compile(const Trajectory& input, const MachineProfile& m, OutputFormat format, const CompileOptions& o,
                ProgramReport* report, StageTimes* times);

/// The planned machine-time trajectory (same layout, guard, order and scaling as compile()).
MachineTimeline plan_timeline(const Trajectory& input, const MachineProfile& m, const CompileOptions& o,
                              double rate_hz);
MachineTimeline plan_timeline(std::vector<Trajectory>&& runs, const MachineProfile& m, const CompileOptions& o,
                              double rate_hz);

OutputFormat parse_format(std::string_view s);   ///< InputError for anything but gcode|ebb|setpoints
Fit parse_fit(std::string_view s);               ///< InputError for anything but none|page (also "as-drawn" = none)
/// The format the machine's dialect speaks (grbl/marlin → gcode, ebb → ebb, setpoints → setpoints).
OutputFormat native_format(const MachineProfile& m);

}  // namespace ductus::motion
