// What the fault soak (test_fault_soak.cpp) found in the GRBL session, one regression test each,
// against the GRBL simulator over the loopback.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "ductus/drivers/grbl_plot.hpp"
#include "ductus/drivers/loopback.hpp"
#include "ductus/firmware_link/gcode_state.hpp"
#include "ductus/firmware_link/grbl_protocol.hpp"
#include "ductus/motion/machine.hpp"
#include "ductus/sim/machine_config.hpp"
#include "ductus/sim/sim_grbl.hpp"
#include "support/run_command.hpp"

using namespace ductus;
using namespace ductus::drivers;

namespace {

/// SimGrbl as a loopback device that can go silent (a stall) or be reset while moving (ALARM:3).
struct Adapter : LoopbackDevice {
    explicit Adapter(sim::SimGrbl& g) : grbl(g) {}
    void receive(std::string_view b) override {
        if (!frozen) grbl.receive(b);
    }
    std::string advance(double dt) override {
        if (frozen) return {};
        grbl.advance_to(grbl.now() + dt);
        if (reset_after_g1 > 0 && grbl.state_name() == "Run" &&
            std::count_if(grbl.lines().begin(), grbl.lines().end(), [](const sim::LineRecord& r) { return r.text.starts_with("G1"); }) >= reset_after_g1) {
            reset_after_g1 = 0;
            reset_at = grbl.now();
            grbl.receive(std::string(1, '\x18'));
        }
        return grbl.take_output();
    }
    sim::SimGrbl& grbl;
    bool frozen = false;
    int reset_after_g1 = 0;
    double reset_at = -1;
};

std::vector<std::string> strokes_program() {
    std::vector<std::string> l = {"G21 G90", "M5"};
    char buf[64];
    for (int s = 0; s < 3; ++s) {
        std::snprintf(buf, sizeof buf, "G0 X%d Y%d", 20 + 40 * s, 30);
        l.emplace_back(buf);
        l.emplace_back("M3 S1000");
        l.emplace_back("G4 P0.05");
        for (int i = 1; i <= 12; ++i) {
            std::snprintf(buf, sizeof buf, "G1 X%.3f Y%.3f F1200", 20 + 40 * s + 2.0 * i, 30 + 3.0 * std::sin(i));
            l.emplace_back(buf);
        }
        l.emplace_back("M5");
    }
    l.emplace_back("G0 X0 Y0");
    return l;
}

GrblPlotJob job_for(const std::vector<std::string>& program, const std::string& journal) {
    GrblPlotJob job;
    job.lines = program;
    job.journal_path = journal;
    job.header.lines = program;
    job.stop_lines = {"M5", "G0 X0 Y0"};
    return job;
}

}  // namespace

TEST_CASE("soak: a resume cut off while it settles leaves the journal as it was", "[soak][resume]") {
    // The soak's seed 12: a resume that timed out in its settle phase had already appended the
    // settle's empty progress ({"a":-1,"s":-1}) to the journal, so the next resume started again at
    // line 1 and drew 48 lines twice. The journal is now opened only once the resume point is known.
    const auto m = motion::load_machine("grbl-servo");
    sim::SimGrbl grbl(sim::grbl_options_for(m));
    Adapter dev(grbl);
    VirtualClock clock;
    test::TempDir dir;
    const auto program = strokes_program();
    const std::string journal = dir.file("cut.journal");
    {
        LoopbackTransport t(dev, clock, {0.001, 115200.0, 600});
        CHECK_THROWS_AS(plot_grbl(t, clock, job_for(program, journal)), TransportClosed);
    }
    const Journal before = read_journal(journal);
    REQUIRE(before.state.acked > 5);
    {
        dev.frozen = true;  // the device says nothing: the resume times out while settling
        LoopbackTransport t(dev, clock, {0.001, 115200.0, {}});
        GrblPlotJob job = job_for(program, journal);
        job.resume = before;
        CHECK_THROWS_AS(plot_grbl(t, clock, job), link::LinkTimeout);
        dev.frozen = false;
    }
    const Journal after = read_journal(journal);
    CHECK(after.state.acked == before.state.acked);
    CHECK(after.state.sent == before.state.sent);
    LoopbackTransport t(dev, clock, {0.001, 115200.0, {}});
    GrblPlotJob job = job_for(program, journal);
    job.resume = after;
    REQUIRE(plot_grbl(t, clock, job).completed);
    std::vector<std::string> want, got;
    for (const auto& l : program) {
        if (const auto c = link::grbl_canonical_length_text(l); c.starts_with("G1")) want.push_back(c);
    }
    for (const auto& r : grbl.lines()) {
        if (r.text.starts_with("G1")) got.push_back(r.text);
    }
    CHECK(got == want);
}

TEST_CASE("soak: after a reset while drawing (ALARM:3), an unlocking resume finds the line and finishes it once", "[soak][resume]") {
    // Found by the soak's alarms: (1) the alarm showed only after the welcome line, so unlock_alarm
    // never sent $X and the resume failed "in alarm state"; (2) the reset flushed lines GRBL had
    // acknowledged, and stopped the machine mid-segment with the servo pen off, so no line in the
    // journal's window matched: "cannot tell how far the device got".
    const auto m = motion::load_machine("grbl-servo");
    const auto program = strokes_program();
    const auto states = link::gcode_states(program);
    for (const int after : {4, 9, 20, 30}) {
        sim::SimGrbl grbl(sim::grbl_options_for(m));
        Adapter dev(grbl);
        dev.reset_after_g1 = after;
        VirtualClock clock;
        test::TempDir dir;
        const std::string journal = dir.file("alarm.journal");
        {
            LoopbackTransport t(dev, clock, {0.001, 115200.0, {}});
            const PlotResult r = plot_grbl(t, clock, job_for(program, journal));
            REQUIRE_FALSE(r.completed);
            REQUIRE(r.alarms > 0);
        }
        REQUIRE(dev.reset_at > 0);
        {
            // Without the operator's consent the resume does not unlock.
            LoopbackTransport t(dev, clock, {0.001, 115200.0, {}});
            GrblPlotJob job = job_for(program, journal);
            job.resume = read_journal(journal);
            CHECK_THROWS_WITH(plot_grbl(t, clock, job), Catch::Matchers::Contains("$X"));
        }
        LoopbackTransport t(dev, clock, {0.001, 115200.0, {}});
        GrblPlotJob job = job_for(program, journal);
        job.resume = read_journal(journal);
        job.options.unlock_alarm = true;
        const PlotResult r = plot_grbl(t, clock, job);
        INFO("reset after " << after << " G1 lines: " << r.failure);
        REQUIRE(r.completed);
        // Every G1 line's end was reached exactly once after the reset or before it, never both.
        const auto& samples = grbl.log().samples;
        for (std::size_t k = 0; k < program.size(); ++k) {
            if (!program[k].starts_with("G1")) continue;
            int visits = 0;
            bool near = false;
            for (const auto& s : samples) {
                const bool now_near = std::hypot(s.x - states[k + 1].x, s.y - states[k + 1].y) < 0.06 && s.pen;
                if (now_near && !near) ++visits;
                near = now_near;
            }
            INFO("line " << k + 1 << ": " << program[k]);
            CHECK(visits == 1);
        }
    }
}
