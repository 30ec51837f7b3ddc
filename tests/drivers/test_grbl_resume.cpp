// Sessions over the loopback: seeded disconnects at random points, each followed by --resume, must
// run every program line exactly once and in order on the device; abort and resume; stalls time out.
#include <catch2/catch.hpp>

#include <cstdio>

#include <random>

#include "ductus/drivers/grbl_plot.hpp"
#include "ductus/drivers/loopback.hpp"
#include "support/fake_grbl.hpp"
#include "support/link_programs.hpp"
#include "support/run_command.hpp"

using namespace ductus;
using namespace ductus::drivers;

namespace {

GrblPlotJob make_job(const std::vector<std::string>& program, const std::string& journal) {
    GrblPlotJob job;
    job.lines = program;
    job.journal_path = journal;
    job.header.lines = program;
    job.stop_lines = {"M5", "G0 X0 Y0"};
    return job;
}

// Device-side check: motion lines of the program ran once each, in order, each with the pen as planned.
void check_exactly_once(const test::FakeGrbl& dev, const std::vector<std::string>& program) {
    const auto states = link::gcode_states(program);
    std::vector<long> expected;
    for (std::size_t i = 0; i < program.size(); ++i) {
        if (link::gcode_is_motion(program[i])) expected.push_back(static_cast<long>(i));
    }
    std::vector<long> ran;
    for (const auto& e : dev.executed) {
        const long tag = test::line_tag(e.line);
        if (tag < 0 || !link::gcode_is_motion(e.line)) continue;
        ran.push_back(tag);
        INFO("line " << tag << ": " << e.line);
        CHECK(e.spindle == states[static_cast<std::size_t>(tag) + 1].spindle);
    }
    REQUIRE(ran == expected);
}

}  // namespace

TEST_CASE("50 seeded disconnects at random points, each resumed from the journal: every line runs exactly once, in order") {
    test::TempDir dir;
    int disconnects = 0;
    for (unsigned seed = 1; disconnects < 50; ++seed) {
        const auto program = test::random_plot_program(seed, 6, 10);
        std::size_t total_bytes = 0;
        for (const auto& l : program) total_bytes += l.size() + 1;
        test::FakeGrbl dev(seed, 0.003);
        VirtualClock clock;
        std::mt19937 rng(seed * 7919);
        char name[32];  // not "j" + std::to_string(seed) + …: a GCC 12 -Wrestrict false positive
        std::snprintf(name, sizeof name, "j%u.journal", seed);
        const std::string journal = dir.file(name);
        std::optional<Journal> resume;
        bool done = false;
        int runs = 0;
        while (!done) {
            REQUIRE(++runs < 10);
            LoopbackOptions lo;
            lo.baud = seed % 2 ? 115200.0 : 0.0;
            // One or two breaks per program, at a random byte.
            if (runs <= 1 + static_cast<int>(seed % 2)) lo.break_after_bytes = 1 + rng() % total_bytes;
            LoopbackTransport t(dev, clock, lo);
            GrblPlotJob job = make_job(program, journal);
            job.resume = resume;
            try {
                const PlotResult r = plot_grbl(t, clock, job);
                INFO(r.failure);
                REQUIRE(r.completed);
                done = true;
            } catch (const TransportClosed& e) {
                ++disconnects;
                CHECK(std::string(e.what()).find("--resume " + journal) != std::string::npos);
                dev.reconnect();
                resume = read_journal(journal);
                CHECK(resume->header.lines == program);
            }
        }
        INFO("seed " << seed);
        check_exactly_once(dev, program);
        CHECK(dev.overflows == 0);
        CHECK(read_journal(journal).state.done);
    }
}

TEST_CASE("a hold followed by abort parks with the pen up, and resume continues mid-line without a repeat") {
    test::TempDir dir;
    const auto program = test::random_plot_program(42, 8, 10);
    test::FakeGrbl dev(42);
    VirtualClock clock;
    const std::string journal = dir.file("abort.journal");
    {
        LoopbackTransport t(dev, clock);
        GrblPlotJob job = make_job(program, journal);
        PlotHooks hooks;
        bool asked = false;
        hooks.interrupt = [&] { return dev.executed.size() > 25 ? Interrupt::hold : Interrupt::none; };
        hooks.on_hold = [&] { asked = true; };
        hooks.hold_choice = [&] { return HoldChoice::abort; };
        const PlotResult r = plot_grbl(t, clock, job, hooks);
        CHECK(asked);
        CHECK(r.aborted);
        CHECK_FALSE(r.completed);
        REQUIRE(r.stopped_at);
        CHECK(dev.spindle() == 0);  // pen up
        CHECK(dev.position().x == Approx(0).margin(1e-6));
        CHECK(dev.position().y == Approx(0).margin(1e-6));
    }
    const Journal j = read_journal(journal);
    REQUIRE(j.state.stopped);
    LoopbackTransport t(dev, clock);
    GrblPlotJob job = make_job(program, journal);
    job.resume = j;
    const PlotResult r = plot_grbl(t, clock, job);
    REQUIRE(r.completed);
    check_exactly_once(dev, program);
}

TEST_CASE("resuming a finished journal does nothing") {
    test::TempDir dir;
    const auto program = test::random_plot_program(3, 2);
    test::FakeGrbl dev(3);
    VirtualClock clock;
    const std::string journal = dir.file("ok.journal");
    LoopbackTransport t(dev, clock);
    REQUIRE(plot_grbl(t, clock, make_job(program, journal)).completed);
    const auto ran = dev.executed.size();
    GrblPlotJob job = make_job(program, journal);
    job.resume = read_journal(journal);
    REQUIRE(plot_grbl(t, clock, job).completed);
    CHECK(dev.executed.size() == ran);
}

TEST_CASE("a device that stops answering mid-plot gives a timeout naming the journal") {
    struct Freezing : test::FakeGrbl {
        std::string advance(double dt) override {
            std::string out = test::FakeGrbl::advance(dt);
            return executed.size() > 10 ? std::string() : out;
        }
    } dev;
    test::TempDir dir;
    VirtualClock clock;
    LoopbackTransport t(dev, clock);
    const std::string journal = dir.file("stall.journal");
    try {
        plot_grbl(t, clock, make_job(test::random_plot_program(9, 5), journal));
        FAIL("no timeout");
    } catch (const link::LinkTimeout& e) {
        CHECK(std::string(e.what()).find("stopped answering") != std::string::npos);
        CHECK(std::string(e.what()).find(journal) != std::string::npos);
    }
    CHECK(clock.now() < 60);
    CHECK(read_journal(journal).state.acked >= 0);
}
