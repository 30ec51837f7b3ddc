// ductus render IN -o OUT.svg: the planned trajectory with speed as colour, targets, speed plot.
#include <iostream>
#include <memory>

#include <nlohmann/json.hpp>

#include "command.hpp"
#include "ductus/planner/sigma_lognormal.hpp"
#include "ductus/planner/trajectory.hpp"
#include "inputs.hpp"
#include "io.hpp"
#include "preview.hpp"

namespace ductus::cli {
namespace {

struct RenderOptions {
    std::string input;
    std::string output;
    double rate = 500.0;
    bool json = false;
};

void run_render(const RenderOptions& o) {
    const Plan plan = load_plan_input(o.input);
    const Trajectory trajectory = sample_plan(plan, o.rate);
    const PlanMotion motion(plan);
    Preview preview = plan_preview(plan, trajectory, o.input == "-" ? "plan" : o.input);
    double peak = 0.0;
    for (const Sample& s : trajectory.samples) peak = std::max(peak, norm(s.velocity));
    char line[160];
    std::snprintf(line, sizeof line, "%zu gestures, %zu strokes, %.3f s, peak speed %.1f units/s", plan.gestures.size(),
                  stroke_count(plan), motion.end_time() - motion.start_time(), peak);
    preview.notes.emplace_back(line);
    write_output(o.output, render_svg(preview));
    if (o.json) {
        std::cout << nlohmann::json{{"gestures", plan.gestures.size()}, {"strokes", stroke_count(plan)},
                                    {"start_s", motion.start_time()}, {"end_s", motion.end_time()},
                                    {"peak_speed", peak}, {"output", o.output}}.dump()
                  << "\n";
    }
}

void setup_render(CLI::App& root) {
    auto opts = std::make_shared<RenderOptions>();
    CLI::App* cmd = root.add_subcommand("render", "Draw a plan as SVG: trajectory coloured by speed, virtual targets, speed-versus-time plot");
    cmd->add_option("input", opts->input, "Plan or drawing ('-' for stdin)")->required();
    cmd->add_option("-o,--output", opts->output, "SVG file to write ('-' for stdout)")->required();
    cmd->add_option("--rate", opts->rate, "Sampling rate of the drawn trajectory, Hz")->capture_default_str()->check(CLI::PositiveNumber);
    cmd->add_flag("--json", opts->json, "Print a JSON summary on stdout");
    cmd->callback([opts] { run_render(*opts); });
}

const CommandRegistration registration{10, &setup_render};

}  // namespace
}  // namespace ductus::cli
