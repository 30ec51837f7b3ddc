#pragma once
// What `ductus plot` streams: program lines with planned end times, from a compiled file or from a
// drawing compiled on the spot.
#include <string>
#include <vector>

#include "ductus/motion/compile.hpp"
#include "ductus/motion/machine.hpp"

namespace ductus::cli {

struct PlotProgram {
    std::string protocol = "grbl";  ///< grbl | ebb | setpoints (lines "t,q1,q2,pen", drivers::format_setpoint_line)
    std::vector<std::string> lines;
    std::vector<double> planned_end_s;  ///< per line, on the program clock
    double estimated_s = 0;
};

/// G-code (.gcode .nc .ngc .g .txt) or EBB (.ebb) as written by `ductus compile`, or any drawing
/// (compiled for the machine first; set-points for arms).
PlotProgram load_plot_program(const std::string& path, const motion::MachineProfile& m,
                              const motion::CompileOptions& compile_options = {});

/// Planned end times for a G-code file that carries none: feed-rate time per line plus dwells
/// (no acceleration, so a lower bound).
void estimate_gcode_times(PlotProgram& p, const motion::MachineProfile& m);

/// What a safe stop sends after the feed hold and reset: pen up (Z, servo M3 S… or M5), then park at home.
std::vector<std::string> grbl_stop_lines(const motion::MachineProfile& m);

}  // namespace ductus::cli
