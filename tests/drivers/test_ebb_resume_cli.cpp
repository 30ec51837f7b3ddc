// The whole EBB resume path through the CLI and the real termios transport: `ductus plot` to a
// simulated EiBotBoard on a pty is killed (SIGKILL: a crash, the USB link gone) in mid-plot while
// the board runs on; `ductus plot --resume JOURNAL` then finishes it. The board (served in-process
// by sim::PtyServer, not reset when the port is opened again, as a real EBB is not) must have run
// every command once, in order, and stand where the program ends.
#include <catch2/catch.hpp>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <fstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "ductus/drivers/journal.hpp"
#include "ductus/firmware_link/ebb_session.hpp"
#include "ductus/motion/machine.hpp"
#include "ductus/sim/machine_config.hpp"
#include "ductus/sim/pty_server.hpp"
#include "ductus/sim/sim_ebb.hpp"
#include "support/run_command.hpp"

using namespace ductus;

namespace {

/// Forwards to the board and records the command lines it receives.
class RecordingDevice final : public sim::Device {
public:
    explicit RecordingDevice(sim::Device& d) : d_(d) {}
    void receive(std::string_view bytes) override {
        d_.receive(bytes);
        for (const char c : bytes) {
            if (c == '\r' || c == '\n') {
                if (!partial_.empty()) lines.push_back(partial_);
                partial_.clear();
            } else {
                partial_ += c;
            }
        }
    }
    void advance_to(double t, bool stop_on_output) override { d_.advance_to(t, stop_on_output); }
    [[nodiscard]] double now() const override { return d_.now(); }
    std::string take_output() override { return d_.take_output(); }
    [[nodiscard]] bool busy() const override { return d_.busy(); }
    void power_cycle() override { d_.power_cycle(); }
    std::vector<std::string> lines;

private:
    sim::Device& d_;
    std::string partial_;
};

std::size_t journal_records(const std::string& path) {
    std::ifstream in(path);
    std::size_t n = 0;
    for (std::string l; std::getline(in, l);) n += l.starts_with("{\"a\":");
    return n;
}

}  // namespace

TEST_CASE("ductus plot --resume finishes an EBB plot killed in mid-plot, over a real pty", "[cli][plot][ebb][resume][pty]") {
    const auto m = motion::load_machine("axidraw");
    sim::SimEbbOptions eo = sim::ebb_options_for(m);
    eo.log = false;
    sim::SimEbb ebb(eo);
    RecordingDevice dev(ebb);
    sim::PtyServer server(dev, {"", 4.0, false});  // 4× real time; the board keeps its state across opens
    std::atomic<bool> stop{false};
    std::thread serving([&] { server.serve(stop); });
    struct Join {
        std::atomic<bool>& stop;
        std::thread& t;
        ~Join() {
            stop = true;
            t.join();
        }
    } join{stop, serving};

    test::TempDir dir;
    const std::string kLoops = std::string(DUCTUS_SOURCE_DATA_DIR) + "/examples/loops.plan.json";
    const std::string journal = dir.file("loops.journal");
    const pid_t pid = ::fork();
    REQUIRE(pid >= 0);
    if (pid == 0) {
        ::freopen("/dev/null", "w", stdout);
        ::freopen("/dev/null", "w", stderr);
        ::execl(DUCTUS_BINARY, DUCTUS_BINARY, "plot", kLoops.c_str(), "--machine", "axidraw", "--port", server.slave_path().c_str(),
                "--journal", journal.c_str(), "--no-progress", static_cast<char*>(nullptr));
        ::_exit(127);
    }
    // Kill it once a good part of the program is on its way (bounded wait).
    const auto t0 = std::chrono::steady_clock::now();
    while (journal_records(journal) < 400 && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(60)) {
        if (::waitpid(pid, nullptr, WNOHANG) == pid) FAIL("the plot ended before it could be killed");
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    ::kill(pid, SIGKILL);
    ::waitpid(pid, nullptr, 0);
    const drivers::Journal before = drivers::read_journal(journal);
    REQUIRE_FALSE(before.state.done);
    REQUIRE(before.state.sent >= 100);

    const auto r = test::run_ductus("plot --resume " + journal + " --port " + server.slave_path() + " --json --no-progress", 120);
    INFO(r.err);
    REQUIRE(r.exit_code == 0);
    const auto j = nlohmann::json::parse(r.out);
    CHECK(j["completed"] == true);
    const long resumed_at = j["resumed_at_line"].get<long>();  // 1-based
    CHECK(resumed_at >= before.state.acked + 2);
    CHECK(resumed_at <= before.state.sent + 2);
    stop = true;

    // On the board: the first connection's commands, then the resume's, tile the program.
    const auto& program = before.header.lines;
    std::vector<std::string> first, second;
    bool resumed = false;
    for (const auto& l : dev.lines) {
        if (l.find(",X") != std::string::npos) {
            resumed = true;  // the resume's flush line (with whatever half line the kill left)
            continue;
        }
        if (l == "V" || l == "QM" || l == "QS" || l == "QP" || l == "CS") continue;
        (resumed ? second : first).push_back(l);
    }
    REQUIRE(resumed);
    REQUIRE(first.size() <= program.size());
    for (std::size_t i = 0; i < first.size(); ++i) REQUIRE(first[i] == program[i]);
    const std::size_t k = static_cast<std::size_t>(resumed_at - 1);
    // Continues right after the last command the board received (or at it, when that one changes
    // nothing and its OK never came back: it is sent again rather than skipped).
    const bool at_next = k == first.size();
    const bool repeat_zero_effect = k + 1 == first.size() && !link::ebb_command_effect(program[k]).moves() &&
                                    !link::ebb_command_effect(program[k]).pen_up;
    CHECK((at_next || repeat_zero_effect));
    // The resume's own pen lines, then the rest of the program exactly.
    std::size_t pen_lines = 0;
    while (pen_lines < second.size() && second.size() - pen_lines > program.size() - k) ++pen_lines;
    for (std::size_t i = 0; i < pen_lines; ++i) CHECK(second[i].starts_with("SP,"));
    REQUIRE(second.size() - pen_lines == program.size() - k);
    for (std::size_t i = pen_lines; i < second.size(); ++i) REQUIRE(second[i] == program[k + i - pen_lines]);
    CHECK(ebb.steps() == link::ebb_end_states(program).back().steps);
    CHECK(ebb.errors() == 1);  // the flush line, and nothing else
    WARN("EBB crash at command " << first.size() << " of " << program.size() << " (journal: acked " << before.state.acked + 1
                                 << ", sent " << before.state.sent + 1 << "), resumed at " << resumed_at << " with " << pen_lines
                                 << " pen line(s)");
}
