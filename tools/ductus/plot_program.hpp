#pragma once
// What `ductus plot` streams: program lines with planned end times, from a compiled file or from a
// drawing compiled on the spot.
#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "ductus/drivers/journal.hpp"
#include "ductus/motion/compile.hpp"
#include "ductus/motion/machine.hpp"
#include "motion_cli.hpp"

namespace ductus::cli {

struct PlotProgram {
    std::string protocol = "grbl";  ///< grbl | ebb | setpoints (lines "t,q1,q2,pen", drivers::format_setpoint_line)
    std::vector<std::string> lines;
    std::vector<double> planned_end_s;  ///< per line, on the program clock
    double estimated_s = 0;
    std::size_t untimed = 0;  ///< EBB commands the estimate leaves out (HM, L3)
    /// Where the plot waits for the user: G-code at each M0 (the prompt from the "; pause: …"
    /// comment before it), EBB where a "; pause: …" line stands, set-points from the compiled program.
    std::vector<drivers::PlotPause> pauses;
};

/// What a program file speaks, from its extension: "grbl" (G-code: .gcode .nc .ngc .g .txt), "ebb"
/// (.ebb), or "" for anything else (a drawing, compiled for the machine).
std::string file_protocol(const std::string& path);

/// What the machine is streamed: "grbl" (G-code machines), "ebb" or "setpoints" (arms).
std::string machine_protocol(const motion::MachineProfile& m);

/// The machine named in the first line `ductus compile` writes to G-code ("; ductus NAME (DIALECT): …").
std::optional<std::string> gcode_compiled_for(std::string_view gcode);

/// G-code (.gcode .nc .ngc .g .txt) or EBB (.ebb) as written by `ductus compile`, or any drawing
/// (compiled for the machine first; set-points for arms).
PlotProgram load_plot_program(const std::string& path, const motion::MachineProfile& m, const LayoutFlags& layout = {},
                              const GeometryFlags& geometry = {});

/// Planned end times for an EBB command file: each command's own duration (SM/XM ms, SP delay or
/// the profile's lift/lower time, LM/LT/T3 ticks); HM and L3 are counted in `untimed`.
void estimate_ebb_times(PlotProgram& p, const motion::MachineProfile& m, const std::string& source);

/// Planned end times for a G-code file that carries none: feed-rate time per line plus dwells
/// (no acceleration, so a lower bound).
void estimate_gcode_times(PlotProgram& p, const motion::MachineProfile& m);

/// What a safe stop sends after the feed hold and reset: pen up (Z, servo M3 S… or M5), then park at home.
std::vector<std::string> grbl_stop_lines(const motion::MachineProfile& m);

}  // namespace ductus::cli
