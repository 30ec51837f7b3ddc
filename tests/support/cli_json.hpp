#pragma once
// `ductus compile ARGS --json` for CLI tests: the report, with the command's stderr shown on failure.
#include <catch2/catch.hpp>

#include <string>

#include <nlohmann/json.hpp>

#include "support/run_command.hpp"

namespace ductus::test {

inline nlohmann::json compile_json(const std::string& args) {
    const auto r = run_ductus("compile " + args + " --json");
    INFO(r.err);
    REQUIRE(r.exit_code == 0);
    return nlohmann::json::parse(r.out);
}

}  // namespace ductus::test
