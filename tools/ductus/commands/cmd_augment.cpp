// ductus augment PLAN -n N --seed S -o OUT.jsonl: perturbed variations of a plan, one per line.
#include <iostream>
#include <memory>

#include <nlohmann/json.hpp>

#include "command.hpp"
#include "ductus/planner/augment.hpp"
#include "ductus/planner/plan_json.hpp"
#include "inputs.hpp"
#include "io.hpp"

namespace ductus::cli {
namespace {

struct AugmentCliOptions {
    std::string input;
    std::string output = "-";
    std::size_t count = 10;
    std::uint64_t seed = 1;
    bool json = false;
    double amplitude = 0.10;
    AugmentRanges ranges;
};

void run_augment(const AugmentCliOptions& o) {
    const Plan plan = load_plan_input(o.input);
    AugmentRanges ranges = o.ranges;
    ranges.amplitude_low = -o.amplitude;
    ranges.amplitude_high = o.amplitude;
    const std::vector<Plan> plans = augment(plan, o.count, o.seed, ranges);
    std::string out;
    for (const Plan& p : plans) out += plan_to_json(p).dump() + "\n";
    write_output(o.output, out);
    if (o.json && o.output != "-")
        std::cout << nlohmann::json{{"plans", plans.size()}, {"seed", o.seed}, {"output", o.output}}.dump() << "\n";
}

void setup_augment(CLI::App& root) {
    auto opts = std::make_shared<AugmentCliOptions>();
    AugmentRanges& r = opts->ranges;
    CLI::App* cmd = root.add_subcommand(
        "augment", "Plausible variations of a plan (or drawing): amplitude, onset, mu, sigma and angle perturbed per stroke; "
                   "writes JSON Lines, one plan per line. See docs/reconstruction.md");
    cmd->add_option("input", opts->input, "Plan or drawing ('-' for stdin)")->required();
    cmd->add_option("-o,--output", opts->output, "JSON Lines file ('-' for stdout)")->capture_default_str();
    cmd->add_option("-n,--count", opts->count, "Number of variations")->capture_default_str()->check(CLI::Range(0, 1000000));
    cmd->add_option("--seed", opts->seed, "Random seed (same seed, same output)")->capture_default_str();
    cmd->add_option("--amplitude", opts->amplitude, "Relative amplitude range ± (chord lengths)")->capture_default_str()
        ->check(CLI::Range(0.0, 0.99));
    cmd->add_option("--theta", r.theta, "Additive angle noise ± radians")->capture_default_str()->check(CLI::NonNegativeNumber);
    cmd->add_flag("--json", opts->json, "Print a JSON summary on stdout");
    cmd->callback([opts] { run_augment(*opts); });
}

const CommandRegistration registration{40, &setup_augment};

}  // namespace
}  // namespace ductus::cli
