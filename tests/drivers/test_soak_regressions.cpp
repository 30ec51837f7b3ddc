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
        if (frozen) return;
        if (reject.empty() && line.empty()) {
            grbl.receive(b);
            return;
        }
        // The line `reject` gets an unsupported word in front (error:20), once. Lines are passed on
        // whole (GRBL acts on a line only at its end anyway); real-time bytes at once.
        for (const char c : b) {
            if (c == '?' || c == '!' || c == '~' || c == '\x18') {
                if (c == '\x18') line.clear();  // a reset drops the half line
                grbl.receive(std::string(1, c));
                continue;
            }
            line += c;
            if (c != '\n') continue;
            if (!reject.empty() && line == reject + "\n") {
                line[0] = 'U';  // "U1 X… Y…": an unsupported word
                reject.clear();
            }
            grbl.receive(line);
            line.clear();
        }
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
    std::string reject, line;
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

/// Each G1's end reached exactly once with the pen down (the 1 kHz log): nothing lost, nothing twice.
void check_each_g1_end_reached_once(const std::vector<std::string>& program, const sim::SimGrbl& grbl) {
    const auto states = link::gcode_states(program);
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

double distance_to_segment(double px, double py, const link::GcodeState& a, const link::GcodeState& b) {
    const double dx = b.x - a.x, dy = b.y - a.y, len2 = dx * dx + dy * dy;
    const double u = len2 > 0 ? std::clamp(((px - a.x) * dx + (py - a.y) * dy) / len2, 0.0, 1.0) : 0.0;
    return std::hypot(a.x + u * dx - px, a.y + u * dy - py);
}

/// Every pen-down sample within 0.05 mm of a planned pen-down segment.
void check_pen_down_on_path(const std::vector<std::string>& program, const sim::SimGrbl& grbl) {
    const auto states = link::gcode_states(program);
    double worst = 0;
    for (const auto& s : grbl.log().samples) {
        if (!s.pen) continue;
        double best = 1e9;
        for (std::size_t k = 0; k < program.size(); ++k) {
            if (link::gcode_is_motion(program[k]) && states[k + 1].spindle > 0) {
                best = std::min(best, distance_to_segment(s.x, s.y, states[k], states[k + 1]));
            }
        }
        worst = std::max(worst, best);
    }
    CHECK(worst < 0.05);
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
        check_each_g1_end_reached_once(program, grbl);
    }
}

TEST_CASE("soak: a line rejected while character counting is caught by a hold before the machine reaches it", "[soak][resume]") {
    // With character counting, the lines after a rejected one are already in GRBL's buffer and would
    // run without it (the pen drawing a chord that is not in the drawing). The session holds as soon
    // as the error arrives: the planner runs behind the parser, so the machine stops before the
    // rejected line, the reset drops what follows, and the resume sends it all again, in order.
    // The hardest case is the first G1 after a pen-down dwell: the planner is empty there.
    const auto m = motion::load_machine("grbl-servo");
    const auto program = strokes_program();
    for (const std::size_t rejected : {5u, 10u, 16u, 22u}) {  // first, middle and last G1 of stroke 1; first of stroke 2
        REQUIRE(program[rejected].starts_with("G1"));
        sim::SimGrbl grbl(sim::grbl_options_for(m));
        Adapter dev(grbl);
        dev.reject = program[rejected];
        VirtualClock clock;
        test::TempDir dir;
        const std::string journal = dir.file("reject.journal");
        {
            LoopbackTransport t(dev, clock, {0.001, 115200.0, {}});
            const PlotResult r = plot_grbl(t, clock, job_for(program, journal));
            INFO("rejected line " << rejected + 1 << ": " << r.failure);
            REQUIRE_FALSE(r.completed);
            CHECK(r.aborted);
            CHECK(r.errors == 1);
            CHECK(r.failure.find("program line " + std::to_string(rejected + 1) + ": error:20") != std::string::npos);
            REQUIRE(r.stopped_at);
            CHECK(r.stopped_at->line <= rejected);
        }
        CHECK(dev.reject.empty());
        LoopbackTransport t(dev, clock, {0.001, 115200.0, {}});
        GrblPlotJob job = job_for(program, journal);
        job.resume = read_journal(journal);
        const PlotResult r = plot_grbl(t, clock, job);
        INFO("rejected line " << rejected + 1 << ": " << r.failure);
        REQUIRE(r.completed);
        check_each_g1_end_reached_once(program, grbl);
        check_pen_down_on_path(program, grbl);
    }
}

TEST_CASE("soak: a long dwell (GRBL reports Idle) is not taken for a lost answer", "[soak]") {
    // The streamer gives up when the device stays Idle with lines unanswered for the reply timeout
    // (an `ok` garbled on the line); SimGrbl, like GRBL, reports Idle during G4, so the dwells in
    // flight extend that time.
    const auto m = motion::load_machine("grbl-servo");
    sim::SimGrbl grbl(sim::grbl_options_for(m));
    Adapter dev(grbl);
    VirtualClock clock;
    test::TempDir dir;
    const std::vector<std::string> program = {"G21 G90", "M5", "G0 X10 Y10", "M3 S1000", "G4 P8", "G1 X12 Y10 F600", "M5", "G0 X0 Y0"};
    LoopbackTransport t(dev, clock, {0.001, 115200.0, {}});
    const PlotResult r = plot_grbl(t, clock, job_for(program, dir.file("dwell.journal")));
    INFO(r.failure);
    CHECK(r.completed);
    CHECK(r.duration_s > 8);
}
