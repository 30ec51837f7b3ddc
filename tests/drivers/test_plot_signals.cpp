// Ctrl-C and SIGTERM on a real plot: `ductus plot` against `ductus sim serve grbl` on a pty, both
// started by fork/exec and stopped by PID, every wait bounded.
#include <catch2/catch.hpp>

#include <signal.h>

#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "support/child_process.hpp"
#include "support/link_programs.hpp"
#include "support/run_command.hpp"

using namespace ductus;

namespace {

using test::Child;
using test::wait_for;

long acked_in(const std::string& journal) {
    std::ifstream in(journal);
    std::string line;
    long a = -1;
    while (std::getline(in, line)) {
        const auto p = line.find("{\"a\":");
        if (p == 0) a = std::atol(line.c_str() + 5);
    }
    return a;
}

void run_interrupted(int sig, const std::string& expect) {
    test::TempDir dir;
    const std::string pty = dir.file("grbl.pty");
    Child serve({DUCTUS_BINARY, "sim", "serve", "grbl", "--machine", "grbl-servo", "--speed", "5", "--link", pty}, dir.file("serve.out"), dir.file("serve.err"));
    REQUIRE(wait_for([&] { return std::filesystem::exists(pty); }, 10));
    const std::string gcode = dir.file("p.gcode");
    {
        std::ofstream out(gcode);
        for (const auto& l : test::random_plot_program(21, 6, 10)) out << l << "\n";
    }
    const std::string journal = gcode + ".journal";
    Child plot({DUCTUS_BINARY, "plot", gcode, "--machine", "grbl-servo", "--port", pty, "--json", "--no-progress"},
               dir.file("plot.out"), dir.file("plot.err"));
    REQUIRE(wait_for([&] { return acked_in(journal) >= 12; }, 20));
    plot.signal(sig);
    if (sig == SIGINT) {
        REQUIRE(wait_for([&] { return test::slurp(dir.file("plot.err")).find("[r]esume or [a]bort") != std::string::npos; }, 10));
        plot.say("a\n");
    }
    const int rc = plot.wait(30);
    INFO(test::slurp(dir.file("plot.err")));
    CHECK(rc == 1);
    CHECK(test::slurp(dir.file("plot.err")).find(expect) != std::string::npos);
    const auto j = nlohmann::json::parse(test::slurp(dir.file("plot.out")));
    CHECK(j["aborted"] == true);
    CHECK(test::slurp(journal).find("\"stop\"") != std::string::npos);
    // And the plot continues from the journal to the end.
    const auto r = test::run_ductus("plot --resume " + journal + " --json --no-progress", 60);
    INFO(r.err);
    CHECK(r.exit_code == 0);
    CHECK(nlohmann::json::parse(r.out)["completed"] == true);
    serve.signal(SIGTERM);
    CHECK(serve.wait(10) >= 0);
}

}  // namespace

TEST_CASE("Ctrl-C pauses with a prompt, abort stops safely and the journal resumes the plot") {
    run_interrupted(SIGINT, "aborted by the user");
}

TEST_CASE("SIGTERM stops the plot safely and the journal resumes it") {
    run_interrupted(SIGTERM, "stopped by a termination signal");
}
