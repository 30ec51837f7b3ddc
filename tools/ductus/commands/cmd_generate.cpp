// ductus generate --vtp SHAPES.vtp --dpp STYLE.dpp --targets N -o PLAN.json: a new, never-drawn
// tag — targets sampled from the VTP, split into gestures at its pen-ups, dynamics from the DPP.
// Priming the two models with different examples mixes one writer's shapes with another's motion.
#include <cstdio>
#include <iostream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "command.hpp"
#include "ductus/planner/errors.hpp"
#include "ductus/planner/plan_json.hpp"
#include "ductus/planner/rmdn_model.hpp"
#include "ductus/planner/rmdn_vtp.hpp"
#include "ductus/planner/sigma_lognormal.hpp"
#include "ductus/planner/trajectory.hpp"
#include "inputs.hpp"
#include "io.hpp"
#include "preview.hpp"

namespace ductus::cli {
namespace {

struct GenerateCliOptions {
    std::string vtp, dpp, prime_dpp;
    std::vector<std::string> prime_vtp;
    std::size_t targets = 40;
    std::uint64_t seed = 1;
    double bias = 0.0;
    double size = 100.0;
    std::string output = "-";
    std::string svg;
    bool json = false;
};

void run_generate(const GenerateCliOptions& o) {
    rmdn::Model vtp = rmdn::parse_model(read_input(o.vtp), o.vtp, "vtp");
    rmdn::Model dpp = rmdn::parse_model(read_input(o.dpp), o.dpp, "dpp");
    std::vector<Plan> prime_vtp;
    for (const std::string& f : o.prime_vtp) prime_vtp.push_back(load_plan_input(f));
    std::optional<Plan> prime_dpp;
    if (!o.prime_dpp.empty()) prime_dpp = load_plan_input(o.prime_dpp);
    rmdn::GenerateOptions g;
    g.targets.targets = o.targets;
    g.targets.seed = o.seed;
    g.targets.bias = o.bias;
    g.targets.primes = prime_vtp;
    g.dynamics.seed = o.seed ^ 0x9e3779b97f4a7c15ULL;  // independent of the target draws
    g.dynamics.bias = o.bias;
    g.dynamics.prime = prime_dpp ? &*prime_dpp : nullptr;
    g.size = o.size;
    const Plan out = rmdn::generate(vtp, dpp, g);
    write_output(o.output, serialize_plan(out) + "\n");
    if (!o.svg.empty()) {
        const Trajectory traj = sample_plan(out, 500.0);
        Preview preview = plan_preview(out, traj, "generated: " + o.vtp + " + " + o.dpp);
        char bias[32];
        std::snprintf(bias, sizeof bias, "%g", o.bias);
        std::string shapes_prime;
        for (const std::string& f : o.prime_vtp) shapes_prime += (shapes_prime.empty() ? ", shapes primed with " : " ") + f;
        preview.notes.push_back(std::to_string(o.targets) + " targets, seed " + std::to_string(o.seed) + ", bias " + bias + shapes_prime +
                                (o.prime_dpp.empty() ? std::string() : ", dynamics primed with " + o.prime_dpp));
        write_output(o.svg, render_svg(preview));
    }
    if (o.json && o.output != "-") {
        const PlanMotion motion(out);
        std::cout << nlohmann::json{{"output", o.output},
                                    {"targets_sampled", o.targets},
                                    {"gestures", out.gestures.size()},
                                    {"strokes", stroke_count(out)},
                                    {"seed", o.seed},
                                    {"bias", o.bias},
                                    {"primed_vtp", !o.prime_vtp.empty()},
                                    {"primed_vtp_examples", o.prime_vtp.size()},
                                    {"primed_dpp", !o.prime_dpp.empty()},
                                    {"duration_s", motion.end_time() - motion.start_time()}}
                         .dump()
                  << "\n";
    }
}

void setup_generate(CLI::App& root) {
    auto opts = std::make_shared<GenerateCliOptions>();
    CLI::App* cmd = root.add_subcommand("generate", "A new tag: targets from a shape model (ductus train vtp), dynamics from a style "
                                                    "model (ductus train dpp); prime each with an example to mix styles. See docs/rmdn.md");
    cmd->add_option("--vtp", opts->vtp, "Shape model (.vtp)")->required();
    cmd->add_option("--dpp", opts->dpp, "Style model (.dpp)")->required();
    cmd->add_option("--prime-vtp", opts->prime_vtp,
                    "Example plans or drawings (one or more, e.g. several letters of one writer) whose targets prime the shape "
                    "model, chained as in training (train vtp --chain); with a style code (the default of train vtp) their "
                    "statistics condition every sampled step")
        ->expected(1, -1);
    cmd->add_option("--prime-dpp", opts->prime_dpp, "Example plan or drawing whose dynamics prime the style model");
    cmd->add_option("--targets", opts->targets, "Targets to sample (gestures of one target are dropped)")->capture_default_str()
        ->check(CLI::Range(2, 100000));
    cmd->add_option("--seed", opts->seed, "Random seed (same seed, byte-identical output)")->capture_default_str();
    cmd->add_option("--bias", opts->bias, "Sampling bias b ≥ 0: larger is tidier")->capture_default_str()->check(CLI::NonNegativeNumber);
    cmd->add_option("--size", opts->size, "Bounding-box diagonal of the result (mm)")->capture_default_str()->check(CLI::PositiveNumber);
    cmd->add_option("-o,--output", opts->output, "Plan JSON to write ('-' for stdout)")->capture_default_str();
    cmd->add_option("--svg", opts->svg, "SVG preview with the speed profile");
    cmd->add_flag("--json", opts->json, "Print a JSON summary on stdout");
    cmd->callback([opts] { run_generate(*opts); });
}

const CommandRegistration registration{72, &setup_generate};

}  // namespace
}  // namespace ductus::cli
