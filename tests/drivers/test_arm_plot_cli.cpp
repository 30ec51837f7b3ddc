// `ductus plot … --machine scara|fivebar`: the drawing compiled to set-points and streamed over the
// framed protocol to the in-process arm simulator (virtual time), and over a real pty to a
// `ductus sim serve arm` process (started by fork/exec, stopped by PID, every wait bounded).
#include <catch2/catch.hpp>

#include <nlohmann/json.hpp>

#include "support/child_process.hpp"
#include "support/run_command.hpp"

using namespace ductus;

namespace {

const std::string kLoops = std::string(DUCTUS_SOURCE_DATA_DIR) + "/examples/loops.plan.json";

/// `ductus sim serve arm` in a child process; the pty path is the first line it prints.
class ArmServer {
public:
    ArmServer() : child_({DUCTUS_BINARY, "sim", "serve", "arm", "--speed", "1", "--json"}) { path_ = child_.read_line(10.0); }
    /// SIGTERM, then the summary line it prints on the way out.
    std::string stop() { return child_.stop(); }
    [[nodiscard]] const std::string& path() const { return path_; }

private:
    test::PipedChild child_;
    std::string path_;
};

void check_summary(const nlohmann::json& j) {
    for (const char* k : {"lines_sent", "ok", "errors", "alarms", "duration_s", "estimated_s"}) CHECK(j.contains(k));
    CHECK(j["completed"] == true);
    CHECK(j["errors"] == 0);
    CHECK(j["alarms"] == 0);
    CHECK(j["lines_sent"].get<int>() > 100);
    CHECK(j["ok"] == j["lines_sent"]);
    CHECK(j["duration_s"].get<double>() >= j["estimated_s"].get<double>());
}

}  // namespace

TEST_CASE("ductus plot streams set-points to the arm simulator: every one executed once, in order", "[cli][plot][arm]") {
    test::TempDir dir;  // the journals (an arm plot keeps one, like every plot)
    for (const char* machine : {"scara", "fivebar"}) {
        INFO(machine);
        const auto r = test::run_ductus("plot " + kLoops + " --machine " + machine + " --port sim:arm --json --no-progress --journal " +
                                            dir.file(std::string(machine) + ".journal"),
                                        120);
        INFO(r.err);
        REQUIRE(r.exit_code == 0);
        const auto j = nlohmann::json::parse(r.out);
        check_summary(j);
        CHECK(j["sim"]["executed"] == j["lines_sent"]);
        CHECK(j["sim"]["in_order"] == true);
        CHECK(j["sim"]["refused"] == 0);
        // Executed over the planned time: first to last set-point exactly as planned.
        CHECK(j["sim"]["executed_s"].get<double>() == Approx(j["estimated_s"].get<double>()).margin(1e-3));
        CHECK(j["link"]["frames_sent"].get<int>() >= j["lines_sent"].get<int>());
    }
    // The arm simulator only takes set-point machines, and arms take no G-code simulator.
    auto r = test::run_ductus("plot " + kLoops + " --machine grbl-servo --port sim:arm --no-progress", 60);
    CHECK(r.exit_code == 2);
    CHECK(r.err.find("sim:grbl") != std::string::npos);
    r = test::run_ductus("plot " + kLoops + " --machine scara --port sim:grbl --no-progress", 60);
    CHECK(r.exit_code == 2);
    CHECK(r.err.find("sim:arm") != std::string::npos);
}

TEST_CASE("ductus plot streams set-points over a real pty to `ductus sim serve arm`", "[cli][plot][arm][pty]") {
    ArmServer server;
    REQUIRE(server.path().starts_with("/dev/pts/"));
    test::TempDir dir;
    // A short drawing: the server runs in real time.
    const auto r = test::run_ductus("plot " + kLoops + " --machine scara --scale 0.3 --port " + server.path() + " --json --no-progress --journal " +
                                        dir.file("pty.journal"),
                                    120);
    INFO(r.err);
    REQUIRE(r.exit_code == 0);
    const auto j = nlohmann::json::parse(r.out);
    check_summary(j);
    CHECK(j["port"] == server.path());
    const std::string summary = server.stop();
    INFO(summary);
    const auto s = nlohmann::json::parse(summary);
    // The frames crossed the pty intact (retransmissions are left out: a loaded machine may delay
    // an acknowledgement past the timeout, which costs time, not correctness).
    CHECK(s["bytes_in"].get<long>() > 20 * j["lines_sent"].get<long>());
    CHECK(j["link"]["bad_frames"] == 0);
}
