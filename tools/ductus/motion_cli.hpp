#pragma once
// Shared by compile, plot, sample --machine and the motion bench: timed input from any drawing
// format or a trajectory CSV, the page and geometry options every motion command accepts, and the
// fidelity of the result against the input drawing.
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include <CLI/CLI.hpp>

#include "ductus/motion/compile.hpp"
#include "ductus/motion/deviation.hpp"
#include "ductus/motion/program.hpp"
#include "ductus/planner/path_timing.hpp"
#include "ductus/planner/trajectory.hpp"
#include "preview.hpp"

namespace ductus::cli {

/// A trajectory CSV (.csv whose header starts t,x,y,pen) as-is, or anything load_plan_input()
/// accepts, sampled at rate_hz (no machine: ΣΛ reconstruction of drawings).
Trajectory load_timed_input(const std::string& path, double rate_hz);

struct LayoutFlags {
    std::string fit = "auto";  ///< auto: as drawn for drawings with a physical page (SVG), else page
    double margin = 10.0;
    double scale = 0.0;
    double rotate = 0.0;
    bool order = false;
    bool clip = false;
    std::string page;          ///< paper: a4, letter, …, WxH
    bool landscape = false;
    bool portrait = false;
    std::string align;
    std::string position;      ///< "X,Y" mm on the paper
    bool no_rotate = false;
    std::string time_scale = "per-gesture";
    /// The compile options for an input with (or without) a physical page of its own.
    [[nodiscard]] motion::CompileOptions options(const std::optional<PageSize>& document = std::nullopt) const;
};
/// Adds --fit, --page, --landscape/--portrait, --align, --position, --margin, --scale, --rotate,
/// --no-auto-rotate, --order and --clip to a subcommand.
void add_layout_flags(CLI::App* cmd, LayoutFlags& flags);

/// Layers, pens and path optimisation (planner/layers.hpp, planner/path_order.hpp, motion/pens.hpp).
struct LayerFlags {
    std::vector<std::string> layers;   ///< --layer: only these (names or numbers)
    std::string layer_order = "document";
    std::string group_by = "layer";
    std::string pens;                  ///< --pens FILE (replaces the machine profile's pen table)
    int copies = 1;
    double copy_delay = 0.0;           ///< > 0: wait this long between copies instead of pausing
    bool optimise = true;              ///< exact geometry: join, dedupe and reorder paths per layer
    double merge_tolerance = 0.05;     ///< mm at plotted size: path ends this close are joined
    double min_length = 0.0;           ///< mm at plotted size: shorter paths are dropped
};

struct GeometryFlags {
    std::string geometry = "auto";  ///< exact | sigma | auto (exact for drawings without timing)
    double tolerance = 0.1;         ///< mm at plotted size
    double speed = 0.0;             ///< exact geometry: peak pen-down speed, mm/s (0 = from the machine)
    std::string timing = "bell";    ///< exact geometry: bell (ΣΛ speed bells) | constant (cruise and ramps)
    double bell_asymmetry = ductus::PathTimingOptions{}.asymmetry;  ///< exact geometry: the bells' lognormal Ac
    double travel_speed = 0.0;      ///< pen-up speed, mm/s (0 = the machine's)
    double accel_percent = 100.0;   ///< of the machine's accelerations
    double pen_up = -1.0;           ///< ≥ 0: pen-up height (EBB: %, or servo units above 100; else the profile's unit)
    double pen_down = -1.0;         ///< ≥ 0: pen-down height, likewise
    bool strict = false;            ///< warnings are errors (exit 2)
    bool no_join = false;           ///< exact geometry: keep every pen lift of the file
    LayerFlags paths;
};
/// Adds --geometry, --tolerance, --speed, --no-join, --strict and the layer, pen and path flags
/// (--layer, --layer-order, --group-by, --pens, --copies, --copy-delay, --no-optimise,
/// --merge-tolerance, --min-length).
void add_geometry_flags(CLI::App* cmd, GeometryFlags& flags);

/// An input made ready for a machine: its trajectory in drawing units, the options that place it,
/// and the drawing it must stay faithful to.
struct PreparedInput {
    /// The drawing in drawing order: one trajectory per pen-down run where the path was timed here,
    /// else a whole trajectory (a ΣΛ plan's samples, a trajectory CSV) that layout splits.
    std::vector<Trajectory> runs;
    motion::CompileOptions options;
    std::vector<motion::Polyline> reference;  ///< the input's own path, drawing units
    std::string geometry;                     ///< exact | sigma | timed (a trajectory CSV)
    std::vector<std::string> warnings;        ///< from the reader
    std::vector<std::pair<std::string, std::size_t>> not_drawn;  ///< the reader's counts by kind
    std::string path_order;                   ///< what joining/ordering did, for the report's notes
    std::vector<std::string> notes;           ///< layers skipped, colours in one layer, pen heights
    std::optional<motion::ProgramReport::Unoptimised> unoptimised;  ///< pen-downs and pen-up travel in file order
};
/// `progress` (optional) sees the fraction done and the stage.
using StageProgress = std::function<void(double fraction, std::string_view stage)>;

PreparedInput prepare_input(const std::string& path, const motion::MachineProfile& m, const LayoutFlags& layout,
                            const GeometryFlags& geometry, double rate_hz, const StageProgress& progress = {});

/// prepare_input → motion::compile → fidelity against the input, with warnings collected in the
/// report (and printed to stderr unless `quiet`); --strict turns any warning into an InputError.
struct CompiledInput {
    motion::Program program;
    motion::ProgramReport report;
};
/// The machine as these flags run it: --travel-speed and --accel applied (InputError beyond its limits).
motion::MachineProfile adjusted_machine(const motion::MachineProfile& m, const GeometryFlags& geometry);

CompiledInput compile_input(const std::string& path, const motion::MachineProfile& m, motion::OutputFormat format,
                            const LayoutFlags& layout, const GeometryFlags& geometry, double rate_hz, bool quiet = false,
                            const StageProgress& progress = {});

/// One line for the terminal: duration, pen-downs and pen-up travel (and before optimisation),
/// layers, pens and pen changes.
std::string summary_line(const motion::ProgramReport& r);

/// The executed picture of a program as the user sees the page from the front: pen-down paths
/// coloured by commanded speed (or drawn in each pen's colour, `by_pen`), pen-up travel dashed,
/// the pauses where the user changes pens, the work area, and the commanded speed over time.
Preview program_preview(const motion::Program& program, const motion::MachineProfile& m, const motion::ProgramReport& r,
                        const std::string& title, bool by_pen = false);

}  // namespace ductus::cli
