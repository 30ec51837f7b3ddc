#include "plot_program.hpp"

#include <cstdio>

#include <cmath>
#include <cstdlib>
#include <sstream>

#include "ductus/drivers/setpoint_plot.hpp"
#include "ductus/firmware_link/gcode_state.hpp"
#include "ductus/motion/firmware_model.hpp"
#include "ductus/planner/errors.hpp"
#include "io.hpp"
#include "motion_cli.hpp"

namespace ductus::cli {

void estimate_gcode_times(PlotProgram& p, const motion::MachineProfile& m) {
    // Runs of motion lines between synchronising ones (G4, M codes, S changes) are timed with the
    // model of GRBL's planner the compiler picks feeds with.
    const motion::FirmwareLimits limits = motion::firmware_limits(m);
    link::GcodeState st;
    st.z = m.pen.kind == motion::PenKind::z_axis ? m.pen.up : 0.0;
    double t = 0;
    p.planned_end_s.assign(p.lines.size(), 0.0);
    std::vector<motion::FirmwareBlock> run;
    std::vector<std::size_t> run_lines;  // line index of each block
    std::size_t next_unset = 0;          // lines up to here have their end time
    auto flush = [&](std::size_t upto) {
        motion::plan_firmware_run(run, limits);
        for (std::size_t k = 0; k < run.size(); ++k) {
            while (next_unset < run_lines[k]) p.planned_end_s[next_unset++] = t;
            t += run[k].duration;
            p.planned_end_s[next_unset++] = t;
        }
        while (next_unset < upto) p.planned_end_s[next_unset++] = t;
        run.clear();
        run_lines.clear();
    };
    for (std::size_t i = 0; i < p.lines.size(); ++i) {
        const std::string& l = p.lines[i];
        const std::string c = link::grbl_canonical_length_text(l);
        link::GcodeState next = st;
        link::apply_gcode_line(next, l);
        const bool sync = c.find("G4") != std::string::npos || c.find('M') != std::string::npos || c.find('S') != std::string::npos;
        if (sync) flush(i);
        motion::FirmwareBlock b = motion::firmware_block({st.x, st.y, st.z}, {next.x, next.y, next.z}, limits);
        if (b.length > 0.0 && link::gcode_is_motion(l)) {
            const bool g0 = c.starts_with("G0") && !c.starts_with("G01") && (c.size() < 3 || !std::isdigit(static_cast<unsigned char>(c[2])));
            b.feed = g0 || next.feed <= 0 ? 1e300 : next.feed / 60.0;
            run.push_back(b);
            run_lines.push_back(i);
        }
        if (const auto g4 = c.find("G4P"); g4 != std::string::npos) {
            flush(i);
            t += std::atof(c.c_str() + g4 + 3);
        }
        st = next;
    }
    flush(p.lines.size());
    p.estimated_s = t;
}

PlotProgram load_plot_program(const std::string& path, const motion::MachineProfile& m,
                              const motion::CompileOptions& compile_options) {
    const std::string ext = extension_of(path);
    PlotProgram p;
    if (ext == "gcode" || ext == "nc" || ext == "ngc" || ext == "g" || ext == "txt" || ext == "ebb") {
        const std::string text = read_input(path);
        p.protocol = ext == "ebb" ? "ebb" : "grbl";
        std::string line;
        std::size_t lineno = 0;
        auto flush = [&] {
            ++lineno;
            while (!line.empty() && (line.back() == ' ' || line.back() == '\t')) line.pop_back();
            if (p.protocol == "grbl" && link::grbl_canonical_length_text(line).empty()) {
                line.clear();
                return;  // blank or comment-only: nothing for the device
            }
            if (p.protocol == "ebb" && line.empty()) return;
            if (p.protocol == "grbl" && link::grbl_canonical_length_text(line).size() > 79) {
                throw InputError(path + ":" + std::to_string(lineno) + ": line longer than GRBL's 79 characters");
            }
            p.lines.push_back(line);
            line.clear();
        };
        for (const char ch : text) {
            if (ch == '\n' || ch == '\r') {
                if (!line.empty() || ch == '\n') flush();
            } else {
                line.push_back(ch);
            }
        }
        if (!line.empty()) flush();
        if (p.lines.empty()) throw InputError(path + ": no commands");
        if (p.protocol == "grbl") estimate_gcode_times(p, m);
        return p;
    }
    // A drawing: compile it for the machine; every command then carries its planned time.
    const Trajectory input = load_timed_input(path, 1000.0);
    const motion::OutputFormat format = motion::native_format(m);
    const motion::Program program = motion::compile(input, m, format, compile_options);
    p.protocol = format == motion::OutputFormat::ebb ? "ebb" : format == motion::OutputFormat::setpoints ? "setpoints" : "grbl";
    for (const auto& c : program.commands) {
        const double end = c.start_s + c.duration_s;
        if (format == motion::OutputFormat::setpoints) {
            p.lines.push_back(drivers::format_setpoint_line(end, c.joints[0], c.joints[1], c.pen_down));
        } else if (!c.text.empty()) {
            p.lines.push_back(c.text);
        } else {
            continue;
        }
        p.planned_end_s.push_back(end);
    }
    p.estimated_s = program.duration();
    if (p.lines.empty()) throw InputError(path + ": nothing to plot");
    return p;
}

std::vector<std::string> grbl_stop_lines(const motion::MachineProfile& m) {
    std::vector<std::string> l;
    char buf[80];
    if (m.pen.kind == motion::PenKind::z_axis) {
        std::snprintf(buf, sizeof buf, "G0 Z%.3f", m.pen.up);
        l.emplace_back(buf);
    } else if (m.pen.up > 0) {
        std::snprintf(buf, sizeof buf, "M3 S%.0f", m.pen.up);
        l.emplace_back(buf);
    } else {
        l.emplace_back("M5");
    }
    std::snprintf(buf, sizeof buf, "G0 X%.3f Y%.3f", m.home.x, m.home.y);
    l.emplace_back(buf);
    return l;
}

}  // namespace ductus::cli
