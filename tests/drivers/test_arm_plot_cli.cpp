// `ductus plot … --machine scara|fivebar`: the drawing compiled to set-points and streamed over the
// framed protocol to the in-process arm simulator (virtual time), and over a real pty to a
// `ductus sim serve arm` process (started by fork/exec, stopped by PID, every wait bounded).
#include <catch2/catch.hpp>

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>

#include <nlohmann/json.hpp>

#include "support/run_command.hpp"

using namespace ductus;

namespace {

const std::string kLoops = std::string(DUCTUS_SOURCE_DATA_DIR) + "/examples/loops.plan.json";

/// `ductus sim serve arm` in a child process; the pty path is the first line it prints.
class ArmServer {
public:
    ArmServer() {
        int out[2];
        REQUIRE(::pipe(out) == 0);
        pid_ = ::fork();
        REQUIRE(pid_ >= 0);
        if (pid_ == 0) {
            ::dup2(out[1], STDOUT_FILENO);
            ::close(out[0]);
            ::close(out[1]);
            const int null = ::open("/dev/null", O_WRONLY);
            if (null >= 0) ::dup2(null, STDERR_FILENO);
            ::execl(DUCTUS_BINARY, DUCTUS_BINARY, "sim", "serve", "arm", "--speed", "1", "--json", static_cast<char*>(nullptr));
            ::_exit(127);
        }
        ::close(out[1]);
        fd_ = out[0];
        path_ = read_line(10.0);
    }
    ~ArmServer() { stop(); }
    /// SIGTERM, then the summary line it prints on the way out.
    std::string stop() {
        if (pid_ <= 0) return {};
        ::kill(pid_, SIGTERM);
        std::string summary = read_line(10.0);
        for (int i = 0; i < 500; ++i) {
            if (::waitpid(pid_, nullptr, WNOHANG) == pid_) {
                pid_ = -1;
                break;
            }
            ::usleep(10000);
        }
        if (pid_ > 0) {
            ::kill(pid_, SIGKILL);
            ::waitpid(pid_, nullptr, 0);
            pid_ = -1;
        }
        ::close(fd_);
        return summary;
    }
    [[nodiscard]] const std::string& path() const { return path_; }

private:
    std::string read_line(double timeout_s) {
        std::string line;
        const auto t0 = std::chrono::steady_clock::now();
        while (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() < timeout_s) {
            pollfd p{fd_, POLLIN, 0};
            if (::poll(&p, 1, 50) <= 0) continue;
            char c = 0;
            if (::read(fd_, &c, 1) != 1) break;
            if (c == '\n') return line;
            line += c;
        }
        return line;
    }
    pid_t pid_ = -1;
    int fd_ = -1;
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
