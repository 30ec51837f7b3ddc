// ductus compile IN --machine M [--format gcode|ebb|setpoints] -o OUT [--encoding csv|jsonl|frames]
//                [--report R.json] [--svg P.svg]:
// a drawing or trajectory → the program one machine executes, with exact planned timing.
#include <iostream>
#include <memory>

#include <nlohmann/json.hpp>

#include "command.hpp"
#include "ductus/motion/compile.hpp"
#include "ductus/motion/machine.hpp"
#include "ductus/planner/errors.hpp"
#include "io.hpp"
#include "motion_cli.hpp"
#include "setpoint_frames.hpp"

namespace ductus::cli {
namespace {

struct CompileCliOptions {
    std::string input;
    std::string machine;
    std::string format;  // default: the machine's own
    std::string output = "-";
    std::string report;
    std::string svg;
    std::string encoding;  // set-points: csv | jsonl | frames (default: from the output's extension)
    double rate = 1000.0;
    LayoutFlags layout;
    GeometryFlags geometry;
    bool json = false;
    std::string colour = "auto";
    bool no_progress = false;
};

void run_compile(const CompileCliOptions& o) {
    const motion::MachineProfile m = motion::load_machine(o.machine);
    const motion::OutputFormat format = o.format.empty() ? motion::native_format(m) : motion::parse_format(o.format);
    // Everything is computed (and the envelope guard passed) before any file is written.
    ProgressBar bar("compile", !o.no_progress);
    const CompiledInput compiled =
        compile_input(o.input, m, format, o.layout, o.geometry, o.rate, false, [&](double f, std::string_view stage) { bar.update(f, stage); });
    bar.finish();
    const motion::Program& program = compiled.program;
    const motion::ProgramReport& report = compiled.report;
    const nlohmann::json report_json = motion::report_to_json(report);
    std::string text;
    if (format == motion::OutputFormat::setpoints) {
        const std::string ext = extension_of(o.output);
        std::string encoding = o.encoding;
        if (encoding.empty()) encoding = ext == "jsonl" || ext == "json" ? "jsonl" : ext == "frames" || ext == "bin" ? "frames" : "csv";
        text = encoding == "jsonl"    ? program.setpoints_jsonl()
               : encoding == "frames" ? encode_setpoint_frames(program_setpoints(program))
                                      : program.text();
    } else {
        if (!o.encoding.empty()) throw InputError("--encoding applies to --format setpoints only");
        text = program.text();
    }
    std::string svg;
    const bool by_pen = o.colour == "pen" || (o.colour == "auto" && report.pens.size() > 1);
    if (!o.svg.empty()) svg = render_svg(program_preview(program, m, report, o.input == "-" ? "program" : o.input, by_pen));
    write_output(o.output, text);
    if (!o.report.empty()) write_output(o.report, report_json.dump(2) + "\n");
    if (!o.svg.empty()) write_output(o.svg, svg);
    if (o.json && o.output != "-") std::cout << report_json.dump() << "\n";
    if (!o.json) std::cerr << "ductus: " << summary_line(report) << "\n";
}

void setup_compile(CLI::App& root) {
    auto opts = std::make_shared<CompileCliOptions>();
    CLI::App* cmd = root.add_subcommand(
        "compile", "Turn a drawing or trajectory into a machine program (G-code, EBB commands or set-points) with exact timing");
    cmd->add_option("input", opts->input, "Plan, drawing, or trajectory CSV ('-' for stdin)")->required();
    cmd->add_option("--machine", opts->machine, "Machine preset name (see `ductus machines`) or JSON profile")->required();
    cmd->add_option("--format", opts->format, "gcode, ebb or setpoints (default: the machine's own dialect)")
        ->check(CLI::IsMember({"gcode", "ebb", "setpoints"}));
    cmd->add_option("-o,--output", opts->output,
                    "Program file ('-' for stdout); set-points: .csv, .jsonl for JSON lines, .frames for the framed binary protocol")
        ->capture_default_str();
    cmd->add_option("--encoding", opts->encoding, "Set-points: csv, jsonl or frames (default: from the output's extension)")
        ->check(CLI::IsMember({"csv", "jsonl", "frames"}));
    cmd->add_option("--report", opts->report,
                    "Write the report (duration_s, time_scale, input_deviation_mm, input_deviation_p99_mm, page, warnings, …) as JSON");
    cmd->add_option("--svg", opts->svg, "Write an SVG preview of the program");
    cmd->add_flag("--no-progress", opts->no_progress, "No progress bar (it shows only when standard error is a terminal)");
    cmd->add_option("--colour-by,--color-by", opts->colour,
                    "Preview colours: speed (slow blue to fast red), pen (each pen's ink), auto (pen when there are several pens)")
        ->capture_default_str()
        ->check(CLI::IsMember({"auto", "speed", "pen"}));
    cmd->add_option("--rate", opts->rate, "Sampling rate of plans before compiling, Hz")->capture_default_str()->check(CLI::Range(10.0, 20000.0));
    add_layout_flags(cmd, opts->layout);
    add_geometry_flags(cmd, opts->geometry);
    cmd->add_flag("--json", opts->json, "Print the report on stdout as one JSON line (when -o is a file)");
    cmd->callback([opts] { run_compile(*opts); });
}

const CommandRegistration registration{50, &setup_compile};

}  // namespace
}  // namespace ductus::cli
