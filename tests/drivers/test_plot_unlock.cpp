// A GRBL that boots locked (homing enabled, not run): `ductus plot` refuses to stream into the alarm
// and says how to unlock; `--unlock` sends $X and the plot runs. Against `ductus sim serve grbl
// --homing` on a pty, started and stopped by PID, every wait bounded.
#include <catch2/catch.hpp>

#include <signal.h>

#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "support/child_process.hpp"
#include "support/link_programs.hpp"
#include "support/run_command.hpp"

using namespace ductus;

TEST_CASE("plot into a GRBL locked in Alarm: refused with a hint, then --unlock sends $X and draws everything") {
    test::TempDir dir;
    const std::string pty = dir.file("grbl.pty");
    test::Child serve({DUCTUS_BINARY, "sim", "serve", "grbl", "--homing", "--speed", "max", "--link", pty, "--json"},
                      dir.file("serve.out"), dir.file("serve.err"));
    REQUIRE(test::wait_for([&] { return std::filesystem::exists(pty); }, 10));
    const std::string gcode = dir.file("p.gcode");
    const auto program = test::random_plot_program(5, 3, 5);
    {
        std::ofstream out(gcode);
        for (const auto& l : program) out << l << "\n";
    }

    // Without consent nothing is sent: the welcome comes first, and the status report shows the lock.
    const auto locked = test::run_ductus("plot " + gcode + " --machine grbl-servo --port " + pty + " --json --no-progress", 30);
    INFO(locked.err);
    CHECK(locked.exit_code == 1);
    CHECK(locked.err.find("alarm state") != std::string::npos);
    CHECK(locked.err.find("--unlock") != std::string::npos);
    const auto lj = nlohmann::json::parse(locked.out);
    CHECK(lj["completed"] == false);
    CHECK(lj["lines_sent"] == 0);
    CHECK(lj["errors"] == 0);  // no error:9: no G-code went into the locked controller

    const auto unlocked = test::run_ductus("plot " + gcode + " --machine grbl-servo --port " + pty + " --unlock --json --no-progress", 60);
    INFO(unlocked.err);
    CHECK(unlocked.exit_code == 0);
    const auto uj = nlohmann::json::parse(unlocked.out);
    CHECK(uj["completed"] == true);
    CHECK(uj["errors"] == 0);
    CHECK(uj["lines_sent"].get<std::size_t>() >= program.size());

    // --unlock on a controller that is not locked changes nothing.
    const auto again = test::run_ductus("plot " + gcode + " --machine grbl-servo --port " + pty + " --unlock --json --no-progress", 60);
    INFO(again.err);
    CHECK(again.exit_code == 0);

    serve.signal(SIGTERM);
    CHECK(serve.wait(10) == 0);
    const std::string summary = test::slurp(dir.file("serve.out"));
    const auto last = summary.substr(summary.find('{'));
    CHECK(nlohmann::json::parse(last)["state"] == "Idle");
}
