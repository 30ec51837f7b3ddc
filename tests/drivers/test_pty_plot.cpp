// The real termios path: `ductus plot --port /dev/pts/N` against a GRBL-like process on the pty's
// master side (started by fork, stopped by PID, every wait bounded), and the end-to-end CLI contract.
#include <catch2/catch.hpp>

#include <fcntl.h>
#include <poll.h>
#include <pty.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "support/fake_grbl.hpp"
#include "support/link_programs.hpp"
#include "support/run_command.hpp"

using namespace ductus;

namespace {

/// A fake GRBL serving the master side of a pty in real time, in a child process.
class PtyDevice {
public:
    explicit PtyDevice(bool mute_after_start = false) {
        int master = -1, slave = -1;
        char name[128] = {};
        REQUIRE(::openpty(&master, &slave, name, nullptr, nullptr) == 0);
        path_ = name;
        pid_ = ::fork();
        REQUIRE(pid_ >= 0);
        if (pid_ == 0) {
            // The child is not a test: default signal handling, no Catch reporting.
            ::signal(SIGTERM, SIG_DFL);
            ::signal(SIGINT, SIG_DFL);
            ::close(slave);
            serve(master, mute_after_start);
            ::_exit(0);
        }
        ::close(master);
        // Keep our slave fd until the plot has opened the port, so the child never sees a hang-up early.
        slave_ = slave;
    }
    ~PtyDevice() {
        if (slave_ >= 0) ::close(slave_);
        ::kill(pid_, SIGTERM);
        for (int i = 0; i < 500; ++i) {
            if (::waitpid(pid_, nullptr, WNOHANG) == pid_) return;
            ::usleep(10000);
        }
        ::kill(pid_, SIGKILL);
        ::waitpid(pid_, nullptr, 0);
    }
    [[nodiscard]] const std::string& path() const { return path_; }

private:
    static void serve(int fd, bool mute) {
        test::FakeGrbl dev(1, 0.0);
        const auto t0 = std::chrono::steady_clock::now();
        double last = 0;
        char buf[512];
        while (true) {
            const double now = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
            if (now > 60) return;  // bounded even if nobody stops us
            pollfd p{fd, POLLIN, 0};
            if (::poll(&p, 1, 1) > 0) {
                const ssize_t n = ::read(fd, buf, sizeof buf);
                if (n > 0) dev.receive({buf, static_cast<std::size_t>(n)});
            }
            std::string out = dev.advance(now - last);
            last = now;
            if (mute && dev.executed.size() > 5) out.clear();
            if (!out.empty() && ::write(fd, out.data(), out.size()) < 0) return;
        }
    }
    std::string path_;
    pid_t pid_ = -1;
    int slave_ = -1;
};

std::string write_program(const test::TempDir& dir, const std::vector<std::string>& lines) {
    const std::string path = dir.file("prog.gcode");
    std::ofstream out(path);
    for (const auto& l : lines) out << l << "\n";
    return path;
}

}  // namespace

TEST_CASE("ductus plot streams a whole program over a real pty to a GRBL process") {
    PtyDevice dev;
    test::TempDir dir;
    const auto program = test::random_plot_program(11, 3, 6);
    const std::string gcode = write_program(dir, program);
    const auto r = test::run_ductus("plot " + gcode + " --machine grbl-servo --port " + dev.path() + " --json --no-progress", 60);
    INFO(r.err);
    REQUIRE(r.exit_code == 0);
    const auto j = nlohmann::json::parse(r.out);
    CHECK(j["lines_sent"] == program.size());
    CHECK(j["ok"] == program.size());
    CHECK(j["errors"] == 0);
    CHECK(j["alarms"] == 0);
    CHECK(j["completed"] == true);
    CHECK(j["duration_s"].get<double>() > 0);
    CHECK(j["estimated_s"].get<double>() > 0);
    CHECK(j["max_in_flight_bytes"].get<int>() <= 127);
    CHECK(j["port"] == dev.path());
}

TEST_CASE("a device that stops answering on a pty ends with a timeout error, exit 1, journal kept") {
    PtyDevice dev(true);
    test::TempDir dir;
    const std::string gcode = write_program(dir, test::random_plot_program(12, 4, 8));
    const auto r = test::run_ductus("plot " + gcode + " --machine grbl-servo --port " + dev.path() + " --timeout 1 --no-progress", 60);
    CHECK(r.exit_code == 1);
    CHECK(r.err.find("stopped answering") != std::string::npos);
    CHECK(r.err.find("--resume " + gcode + ".journal") != std::string::npos);
    CHECK(std::filesystem::exists(gcode + ".journal"));
}

TEST_CASE("ductus plot on the in-process simulator reports the JSON summary, errors exit 1") {
    test::TempDir dir;
    auto program = test::random_plot_program(13, 3, 6);
    std::string gcode = write_program(dir, program);
    auto r = test::run_ductus("plot " + gcode + " --machine grbl-servo --port sim:grbl --json --no-progress", 60);
    INFO(r.err);
    REQUIRE(r.exit_code == 0);
    auto j = nlohmann::json::parse(r.out);
    for (const char* k : {"lines_sent", "ok", "errors", "alarms", "duration_s", "estimated_s"}) CHECK(j.contains(k));
    CHECK(j["ok"] == program.size());
    CHECK(j["sim"]["bytes_lost"] == 0);
    // An unsupported command: stop safely, name the line and the error, exit 1, journal kept.
    program[6] = "G5 X1";
    gcode = write_program(dir, program);
    r = test::run_ductus("plot " + gcode + " --machine grbl-servo --port sim:grbl --json --no-progress", 60);
    CHECK(r.exit_code == 1);
    CHECK(r.err.find("program line 7: error:20") != std::string::npos);
    j = nlohmann::json::parse(r.out);
    CHECK(j["errors"] == 1);
    CHECK(j["completed"] == false);
    // Bad usage: exit 2.
    r = test::run_ductus("plot " + dir.file("missing.gcode") + " --port sim:grbl", 30);
    CHECK(r.exit_code == 2);
    r = test::run_ductus("plot " + gcode + " --machine grbl-servo --port sim:plotter", 30);
    CHECK(r.exit_code == 2);
}

TEST_CASE("ductus plot --wait-for-device waits for the port to appear, and gives up at the bound", "[cli][plot][ports]") {
    PtyDevice dev;
    test::TempDir dir;
    const auto program = test::random_plot_program(14, 2, 4);
    const std::string gcode = write_program(dir, program);
    const std::string link = dir.file("plotter");
    // The port appears 0.7 s after the plot started waiting for it.
    std::thread plug([&] {
        std::this_thread::sleep_for(std::chrono::milliseconds(700));
        std::filesystem::create_symlink(dev.path(), link);
    });
    const auto r = test::run_ductus("plot " + gcode + " --machine grbl-servo --port " + link + " --wait-for-device 20 --json --no-progress", 60);
    plug.join();
    INFO(r.err);
    REQUIRE(r.exit_code == 0);
    CHECK(nlohmann::json::parse(r.out)["ok"] == program.size());
    const auto gone = test::run_ductus("plot " + gcode + " --machine grbl-servo --port " + dir.file("absent") + " --wait-for-device 0.5 --no-progress", 30);
    CHECK(gone.exit_code == 1);
    CHECK(gone.err.find("did not appear within 0.5 s") != std::string::npos);
}
