// ductus bench NAME: benchmarks that print one JSON object each. Benchmarks register in bench_*.cpp.
#include <iostream>
#include <memory>

#include "command.hpp"
#include "ductus/planner/errors.hpp"

namespace ductus::cli {
namespace {

struct BenchOptions {
    std::string name;
};

void setup_bench(CLI::App& root) {
    auto opts = std::make_shared<BenchOptions>();
    std::string names;
    for (const auto& b : bench_registry()) names += "\n  " + b.name + ": " + b.description;
    CLI::App* cmd = root.add_subcommand("bench", "Benchmarks; each prints one JSON object. Available:" + names);
    cmd->add_option("name", opts->name, "Benchmark to run")->required();
    // Everything after the name belongs to the benchmark, in order (`ductus bench rmdn --threads 2`).
    cmd->prefix_command();
    cmd->footer("Arguments after NAME are passed to the benchmark, e.g. ductus bench rmdn --threads 2");
    cmd->callback([opts, cmd] {
        const std::vector<std::string> args = cmd->remaining();
        for (const auto& b : bench_registry()) {
            if (b.name == opts->name) {
                b.run(args);
                return;
            }
        }
        throw InputError("unknown benchmark '" + opts->name + "'; see ductus bench --help");
    });
}

// After every bench_*.cpp has registered (static order across files is unspecified, but command
// setup runs from main, after all static initialisation).
const CommandRegistration registration{900, &setup_bench};

}  // namespace
}  // namespace ductus::cli
