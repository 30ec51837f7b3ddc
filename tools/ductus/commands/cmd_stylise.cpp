// ductus stylise IN --model STYLE.dpp -o PLAN.json: the drawing's targets with dynamic parameters
// (Δt, θ) predicted in the model's style. Same seed, byte-identical output.
#include <cstdio>
#include <iostream>
#include <memory>

#include <nlohmann/json.hpp>

#include "command.hpp"
#include "ductus/planner/errors.hpp"
#include "ductus/planner/plan_json.hpp"
#include "ductus/planner/rmdn_dpp.hpp"
#include "ductus/planner/rmdn_model.hpp"
#include "ductus/planner/sigma_lognormal.hpp"
#include "ductus/planner/trajectory.hpp"
#include "inputs.hpp"
#include "io.hpp"
#include "preview.hpp"

namespace ductus::cli {
namespace {

struct StyliseOptions {
    std::string input;
    std::string model;
    std::string prime;
    std::string output = "-";
    std::string svg;
    std::uint64_t seed = 1;
    double bias = 0.0;
    bool most_likely = false;
    bool json = false;
};

void run_stylise(const StyliseOptions& o) {
    rmdn::Model model = rmdn::parse_model(read_input(o.model), o.model);
    if (model.kind != "dpp") throw InputError(o.model + ": a '" + model.kind + "' model cannot stylise; train one with 'ductus train dpp'");
    const Plan input = load_plan_input(o.input);
    std::optional<Plan> prime;
    if (!o.prime.empty()) prime = load_plan_input(o.prime);
    rmdn::PredictOptions p;
    p.seed = o.seed;
    p.bias = o.bias;
    p.prime = prime ? &*prime : nullptr;
    p.most_likely = o.most_likely;
    const Plan out = rmdn::stylise(model, input, p);
    write_output(o.output, serialize_plan(out) + "\n");
    if (!o.svg.empty()) {
        const Trajectory traj = sample_plan(out, 500.0);
        Preview preview = plan_preview(out, traj, "stylised: " + (o.input == "-" ? std::string("<stdin>") : o.input));
        preview.speed_plots.push_back(speed_series(sample_plan(input, 500.0), "input dynamics", "#999999"));
        char bias[32];
        std::snprintf(bias, sizeof bias, "%g", o.bias);
        preview.notes.push_back("model " + o.model + ", seed " + std::to_string(o.seed) + ", bias " + bias +
                                (o.prime.empty() ? std::string() : ", primed with " + o.prime));
        write_output(o.svg, render_svg(preview));
    }
    if (o.json && o.output != "-") {
        const PlanMotion before(input), after(out);
        std::cout << nlohmann::json{{"output", o.output},
                                    {"strokes", stroke_count(out)},
                                    {"gestures", out.gestures.size()},
                                    {"seed", o.seed},
                                    {"bias", o.bias},
                                    {"primed", !o.prime.empty()},
                                    {"duration_in_s", before.end_time() - before.start_time()},
                                    {"duration_out_s", after.end_time() - after.start_time()}}
                         .dump()
                  << "\n";
    }
}

void setup_stylise(CLI::App& root) {
    auto opts = std::make_shared<StyliseOptions>();
    CLI::App* cmd = root.add_subcommand("stylise", "New dynamics for a drawing: reconstruct it, discard its Δt and θ, predict them with a "
                                                   "style model (ductus train dpp). See docs/rmdn.md");
    cmd->add_option("input", opts->input, "Plan or drawing ('-' for stdin)")->required();
    cmd->add_option("--model", opts->model, "Style model (.dpp)")->required();
    cmd->add_option("--prime", opts->prime, "Example plan or drawing run first with its true parameters to set the style's state");
    cmd->add_option("--seed", opts->seed, "Random seed (same seed, byte-identical output)")->capture_default_str();
    cmd->add_option("--bias", opts->bias, "Sampling bias b ≥ 0: larger is tidier")->capture_default_str()->check(CLI::NonNegativeNumber);
    cmd->add_flag("--most-likely", opts->most_likely, "Use the most probable component's mean instead of sampling");
    cmd->add_option("-o,--output", opts->output, "Plan JSON to write ('-' for stdout)")->capture_default_str();
    cmd->add_option("--svg", opts->svg, "SVG preview with the speed profiles before and after");
    cmd->add_flag("--json", opts->json, "Print a JSON summary on stdout");
    cmd->callback([opts] { run_stylise(*opts); });
}

const CommandRegistration registration{70, &setup_stylise};

}  // namespace
}  // namespace ductus::cli
