// ductus: plan, stylise and plot drawings with human-like motion. See README.md.
#include <cstdio>
#include <exception>
#include <iostream>
#include <string>

#include <CLI/CLI.hpp>

#include "command.hpp"
#include "data_dir.hpp"
#include "ductus/planner/errors.hpp"

int main(int argc, char** argv) {
    CLI::App app{"ductus: drawings planned with the Sigma-Lognormal model of handwriting and plotted with human-like motion"};
    // The version, the commit built from and the data folder in use (computed only when asked).
    app.set_version_flag("--version", [] { return ductus::cli::version_text(); });
    app.require_subcommand(1);
    app.fallthrough(false);
    ductus::cli::setup_all_commands(app);
    // CLI11 reports an unknown first word as an unexpected argument without naming the command.
    if (argc > 1 && argv[1][0] != '-') {
        const std::string word = argv[1];
        try {
            (void)app.get_subcommand(word);
        } catch (const CLI::OptionNotFound&) {
            std::cerr << "ductus: error: unknown command '" << word << "'; see `ductus --help`\n";
            return 2;
        }
    }
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        const int code = app.exit(e);
        return code == 0 ? 0 : 2;
    } catch (const ductus::InputError& e) {
        std::cerr << "ductus: error: " << e.what() << "\n";
        return 2;
    } catch (const std::exception& e) {
        std::cerr << "ductus: error: " << e.what() << "\n";
        return 1;
    }
    return 0;
}
