// ductus bench NAME: benchmarks that print one JSON object each. Benchmarks register in bench_*.cpp.
#include <iostream>
#include <memory>

#include "command.hpp"
#include "ductus/planner/errors.hpp"

namespace ductus::cli {
namespace {

struct BenchOptions {
    std::string name;
    std::vector<std::string> args;
};

void setup_bench(CLI::App& root) {
    auto opts = std::make_shared<BenchOptions>();
    std::string names;
    for (const auto& b : bench_registry()) names += "\n  " + b.name + ": " + b.description;
    CLI::App* cmd = root.add_subcommand("bench", "Benchmarks; each prints one JSON object. Available:" + names);
    cmd->add_option("name", opts->name, "Benchmark to run")->required();
    cmd->add_option("args", opts->args, "Extra arguments for the benchmark");
    // `ductus bench rmdn --threads 2`: options after the name belong to the benchmark.
    cmd->prefix_command();
    cmd->callback([opts, cmd] {
        std::vector<std::string> args = opts->args;
        for (const std::string& a : cmd->remaining()) args.push_back(a);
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
