// ductus sample IN --rate HZ -o TRAJ.csv|.json [--machine M --fit none|page]: timed samples of a plan,
// or, with --machine, of the planned program (layout, time scaling, pen-up travel) on the program clock.
#include <algorithm>
#include <iostream>
#include <memory>

#include <nlohmann/json.hpp>

#include "command.hpp"
#include "ductus/planner/trajectory.hpp"
#include "ductus/planner/trajectory_io.hpp"
#include "ductus/motion/machine.hpp"
#include "ductus/planner/errors.hpp"
#include "inputs.hpp"
#include "io.hpp"
#include "motion_cli.hpp"

namespace ductus::cli {
namespace {

struct SampleOptions {
    std::string input;
    std::string output = "-";
    double rate = 200.0;
    std::string format;  // csv | json; default from the extension
    bool json = false;
    std::string machine;
    LayoutFlags layout;
    GeometryFlags geometry;
    bool fit_given = false;
};

void run_sample(const SampleOptions& o) {
    std::string format = o.format.empty() ? extension_of(o.output) : o.format;
    if (format != "json") format = "csv";
    Trajectory trajectory;
    double time_scale = 1.0;
    if (o.machine.empty()) {
        // Without a machine there is no layout: the input's own coordinates (as --fit none).
        if (o.fit_given && o.layout.fit == "page") throw InputError("--fit page needs --machine (the work area to fit)");
        trajectory = load_timed_input(o.input, o.rate);
    } else {
        const motion::MachineProfile m = motion::load_machine(o.machine);
        // The plan is sampled densely for planning, then the timeline at --rate on the program clock.
        PreparedInput input = prepare_input(o.input, m, o.layout, o.geometry, std::max(o.rate, 1000.0));
        const motion::MachineTimeline timeline = motion::plan_timeline(std::move(input.runs), m, input.options, o.rate);
        trajectory = timeline.trajectory;
        time_scale = timeline.scaling.k;
    }
    write_output(o.output, format == "json" ? trajectory_to_json(trajectory).dump() + "\n" : trajectory_to_csv(trajectory));
    if (o.json && o.output != "-") {
        std::cout << nlohmann::json{{"samples", trajectory.samples.size()}, {"start_s", trajectory.start_time()},
                                    {"end_s", trajectory.end_time()}, {"time_scale", time_scale},
                                    {"output", o.output}}.dump()
                  << "\n";
    }
}

void setup_sample(CLI::App& root) {
    auto opts = std::make_shared<SampleOptions>();
    CLI::App* cmd = root.add_subcommand("sample", "Export timed samples t,x,y,pen,vx,vy of a plan (CSV or JSON)");
    cmd->add_option("input", opts->input, "Plan or drawing ('-' for stdin)")->required();
    cmd->add_option("-o,--output", opts->output, "Output file, .csv or .json ('-' for stdout)")->capture_default_str();
    cmd->add_option("--rate", opts->rate, "Samples per second")->capture_default_str()->check(CLI::PositiveNumber);
    cmd->add_option("--format", opts->format, "csv or json (default: from the output's extension, else csv)")
        ->check(CLI::IsMember({"csv", "json"}));
    cmd->add_flag("--json", opts->json, "Print a JSON summary on stdout");
    cmd->add_option("--machine", opts->machine,
                    "Sample the planned program for this machine (preset or JSON profile): machine mm, program clock, "
                    "pen-up travel included");
    add_layout_flags(cmd, opts->layout);
    add_geometry_flags(cmd, opts->geometry);
    cmd->callback([opts, cmd] {
        opts->fit_given = cmd->count("--fit") > 0;
        run_sample(*opts);
    });
}

const CommandRegistration registration{20, &setup_sample};

}  // namespace
}  // namespace ductus::cli
