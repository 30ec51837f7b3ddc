// End to end: the bundled ΣΛ drawing compiled by motion for grbl-servo and axidraw, executed on the
// simulators, compared with the planned machine timeline.
#include <catch2/catch.hpp>

#include <array>
#include <cmath>
#include <sstream>
#include <string>

#include "ductus/motion/compile.hpp"
#include "ductus/motion/firmware_model.hpp"
#include "ductus/planner/plan_json.hpp"
#include "ductus/planner/trajectory.hpp"
#include "ductus/sim/dry_run.hpp"
#include "ductus/sim/loopback.hpp"
#include "ductus/sim/machine_config.hpp"
#include "ductus/sim/sim_ebb.hpp"
#include "support/run_command.hpp"

using namespace ductus;

namespace {

struct Compiled {
    motion::MachineProfile machine;
    motion::Program program;
    motion::ProgramReport report;
    Trajectory planned;
};

Compiled compile_loops(const std::string& machine) {
    const Plan plan = parse_plan(test::slurp(std::string(DUCTUS_SOURCE_DATA_DIR) + "/examples/loops.plan.json"), "loops");
    const Trajectory input = sample_plan(plan, 1000.0);
    Compiled c;
    c.machine = motion::preset(machine);
    const motion::CompileOptions options;
    c.program = motion::compile(input, c.machine, motion::native_format(c.machine), options, &c.report);
    c.planned = motion::plan_timeline(input, c.machine, options, 1000.0).trajectory;
    return c;
}

}  // namespace

TEST_CASE("A ΣΛ drawing compiled for axidraw runs on SimEbb as planned", "[sim][e2e]") {
    const Compiled c = compile_loops("axidraw");
    const sim::DryRunResult r =
        sim::dry_run(c.program.text(), sim::ProgramKind::ebb, c.machine, {}, c.planned);
    CHECK(r.errors == 0);
    CHECK(r.fidelity.duration_s == Approx(c.report.duration_s).epsilon(0.02));
    CHECK(r.fidelity.shape_error <= 0.05);
    CHECK(r.fidelity.path_deviation_mm <= 0.05);
}

TEST_CASE("A compiled EBB program ends on its planned end point, in steps", "[sim][e2e][ebb]") {
    const Compiled c = compile_loops("axidraw");
    sim::SimEbb ebb(sim::ebb_options_for(c.machine));
    sim::Loopback link(ebb);
    std::int64_t m1 = 0, m2 = 0;
    double planned_motion_s = 0.0;
    for (const motion::Command& cmd : c.program.commands) {
        m1 += cmd.steps[0];
        m2 += cmd.steps[1];
        planned_motion_s += cmd.duration_s;
        link.write(cmd.text + "\r");
        // Keep the FIFO fed: wait for the OK of each command before sending the next.
        while (link.read_line(10.0) != "OK") {}
    }
    ebb.run_until_idle(1e4);
    const auto steps = ebb.steps();
    CHECK(steps[0] == m1);
    CHECK(steps[1] == m2);
    const double spm = c.machine.actuators[0].steps_per_unit;
    const motion::Command& last = c.program.commands.back();
    CHECK(ebb.position_mm()[0] == Approx(last.end.x).margin(1.0 / spm));
    CHECK(ebb.position_mm()[1] == Approx(last.end.y).margin(1.0 / spm));
    // Durations add up: the FIFO never ran dry, so the device clock matches the planned sum.
    double end = 0.0;
    for (const auto& o : ebb.fifo_occupancy())
        if (o.blocks == 0) end = o.t;
    CHECK(end == Approx(planned_motion_s).epsilon(1e-3));
    CHECK(ebb.starved_s() < 1e-3);
}

TEST_CASE("A ΣΛ drawing compiled for GRBL runs on SimGrbl along the planned path, on the planned time", "[sim][e2e]") {
    for (const char* machine : {"grbl-servo", "grbl-z"}) {
        INFO(machine);
        const Compiled c = compile_loops(machine);
        const sim::DryRunResult r =
            sim::dry_run(c.program.text(), sim::ProgramKind::gcode, c.machine, {}, c.planned);
        CHECK(r.errors == 0);
        CHECK(r.alarms == 0);
        CHECK(r.bytes_lost == 0);
        CHECK(r.fidelity.path_deviation_mm <= 0.05);
        std::size_t executable = 0;  // comment-only lines are answered but carry no command
        for (const auto& cmd : c.program.commands) executable += !cmd.text.empty() && cmd.text[0] != ';' && cmd.text[0] != '(';
        CHECK(r.lines == executable);
        // Against the ΣΛ timeline itself (not the program): the feeds are chosen for GRBL's own
        // acceleration and junctions, so the executed speed profile keeps the planned one.
        CHECK(r.fidelity.duration_s == Approx(c.report.duration_s).epsilon(0.01));
        CHECK(r.fidelity.shape_error <= 0.03);
        CHECK(r.fidelity.speed_error <= 0.08);
        // Against the firmware model of the program (the dry run's default plan).
        const sim::DryRunResult m = sim::dry_run(c.program.text(), sim::ProgramKind::gcode, c.machine, {});
        CHECK(m.fidelity.duration_ratio == Approx(1.0).epsilon(0.005));
        CHECK(m.fidelity.shape_error <= 0.03);
    }
}

namespace {

// A ΣΛ gesture whose lognormals have long, slow onsets and tails: stretched to the machine's
// limits, much of it moves slower than GRBL's AVR can step (≈ 30.5 steps/s on the busiest axis).
constexpr const char* kSlowTails = R"({"format": "ductus-plan", "version": 1, "gestures": [
  {"targets": [[10, 10], [30, 18], [18, 30]],
   "strokes": [{"dt": 0, "theta": 0.3, "T": 0.8, "Ac": 0.85}, {"dt": 0.4, "theta": -0.4, "T": 0.8, "Ac": 0.85}]}]})";

/// Pen-down G1 lines whose feed lies below the firmware's step-rate floor for their direction.
std::size_t lines_below_floor(const std::string& text, const motion::MachineProfile& m) {
    const motion::FirmwareLimits lim = motion::firmware_limits(m);
    std::array<double, 3> at{m.home.x, m.home.y, m.pen.kind == motion::PenKind::z_axis ? m.pen.up : 0.0};
    bool down = false;
    double feed = 0.0;
    std::size_t below = 0;
    std::istringstream lines(text);
    std::string line;
    while (std::getline(lines, line)) {
        if (line.rfind("M3 S", 0) == 0) down = std::stod(line.substr(4)) == m.pen.down;
        if (line.rfind("M5", 0) == 0) down = false;
        if (line.rfind("G1 ", 0) != 0) continue;
        std::array<double, 3> to = at;
        std::istringstream words(line.substr(3));
        std::string w;
        while (words >> w) {
            const double v = std::stod(w.substr(1));
            if (w[0] == 'X') to[0] = v;
            if (w[0] == 'Y') to[1] = v;
            if (w[0] == 'Z') to[2] = v;
            if (w[0] == 'F') feed = v / 60.0;
        }
        if (m.pen.kind == motion::PenKind::z_axis && to[2] != at[2]) down = to[2] == m.pen.down;
        const motion::FirmwareBlock b = motion::firmware_block(at, to, lim);
        if (down && b.length > 0.0 && to[2] == at[2] && feed < b.min_speed * (1.0 - 1e-9)) ++below;
        at = to;
    }
    return below;
}

}  // namespace

TEST_CASE("A ΣΛ plan with long, slow tails keeps the plan's clock on SimGrbl, though GRBL cannot step that slowly", "[sim][e2e][grbl]") {
    const Trajectory input = sample_plan(parse_plan(kSlowTails, "tails"), 1000.0);
    sim::DryRunOptions grid;
    grid.grid_hz = 200.0;  // the gesture lasts over a minute on the machine clock
    for (const char* machine : {"grbl-servo", "grbl-z"}) {
        INFO(machine);
        const motion::MachineProfile m = motion::preset(machine);
        REQUIRE(m.gcode.min_step_rate == Approx(16e6 / 524280.0));
        const motion::CompileOptions options;
        motion::ProgramReport report;
        const motion::Program program = motion::compile(input, m, motion::OutputFormat::gcode, options, &report);
        const Trajectory planned = motion::plan_timeline(input, m, options, grid.grid_hz).trajectory;
        const std::string text = program.text();
        // Chords slower than the floor became a dwell and one G1 at or above it.
        CHECK(report.firmware_floor_lines > 0);
        CHECK(report.firmware_timing_error_s < 0.015);
        CHECK(lines_below_floor(text, m) == 0);
        const sim::DryRunResult r = sim::dry_run(text, sim::ProgramKind::gcode, m, grid, planned);
        CHECK(r.errors == 0);
        CHECK(r.fidelity.duration_s == Approx(report.duration_s).epsilon(0.01));
        // On one clock fitted to the plan (the first line's time on the wire alone shifts the
        // start by ~10 ms, which the fast pen-up travel makes count).
        CHECK(r.fidelity.shape_error <= 0.1);
        CHECK(r.fidelity.shape_error_fitted <= 0.065);
        CHECK(r.fidelity.clock_scale == Approx(1.0).margin(1e-3));
        CHECK(r.fidelity.path_deviation_mm <= 0.05);

        // Emitted as if the firmware could step that slowly, the same plan runs ahead of its clock.
        motion::MachineProfile unaware = m;
        unaware.gcode.min_step_rate = 0.0;
        const std::string naive = motion::compile(input, unaware, motion::OutputFormat::gcode, options, nullptr).text();
        CHECK(lines_below_floor(naive, m) > 5);
        const sim::DryRunResult n = sim::dry_run(naive, sim::ProgramKind::gcode, m, grid, planned);
        CHECK(n.fidelity.duration_s < 0.97 * report.duration_s);
        CHECK(n.fidelity.speed_error > 2.0 * r.fidelity.speed_error);
        CHECK(n.fidelity.shape_error_fitted > 4.0 * r.fidelity.shape_error_fitted);
    }
}

TEST_CASE("ductus sim run writes the report fields and the files", "[sim][e2e][cli]") {
    test::TempDir dir;
    const std::string plan = std::string(DUCTUS_SOURCE_DATA_DIR) + "/examples/loops.plan.json";
    const auto compiled = test::run_ductus("compile " + plan + " --machine axidraw --format ebb -o " + dir.file("loops.ebb"));
    REQUIRE(compiled.exit_code == 0);
    const auto run = test::run_ductus("sim run " + dir.file("loops.ebb") + " --machine axidraw --log " + dir.file("t.csv") +
                                      " --svg " + dir.file("x.svg") + " --report " + dir.file("r.json"));
    REQUIRE(run.exit_code == 0);
    const auto report = nlohmann::json::parse(test::slurp(dir.file("r.json")));
    for (const char* key : {"duration_s", "planned_duration_s", "speed_error", "shape_error", "path_deviation_mm", "lines"})
        CHECK(report.contains(key));
    CHECK(report["lines"].get<int>() > 100);
    CHECK(report["duration_s"].get<double>() == Approx(report["planned_duration_s"].get<double>()).epsilon(0.02));
    CHECK(test::slurp(dir.file("t.csv")).rfind("t,x,y,z,pen,speed\n", 0) == 0);
    CHECK(test::slurp(dir.file("x.svg")).find("<svg") != std::string::npos);
    // Bad input: exit 2, no output file.
    const auto bad = test::run_ductus("sim run " + dir.file("missing.gcode") + " --machine grbl-servo --report " + dir.file("bad.json"));
    CHECK(bad.exit_code == 2);
    CHECK(!std::filesystem::exists(dir.file("bad.json")));
    const auto mismatch = test::run_ductus("sim run " + dir.file("loops.ebb") + " --machine grbl-servo");
    CHECK(mismatch.exit_code == 2);
}

TEST_CASE("the planned timeline reads inches, comments, lower case and words without spaces as GRBL does", "[sim][gcode]") {
    const motion::MachineProfile m = motion::preset("grbl-servo");
    const std::string mm = "G21 G90\nG0 X10 Y5\nM3 S1000\nG1 X30 Y5 F1200\nG4 P0.25\nG1 X30 Y20\nM5\n";
    // 10 mm = 0.3937007874 in; 1200 mm/min = 47.244094488 in/min.
    const std::string in = "g20 (inches from here) g90\nG0X0.3937007874Y0.1968503937\nm3s1000\n"
                           "g1 x1.181102362 y0.1968503937 f47.244094488 ; draw\nG4P0.25\nG1X1.181102362Y0.787401575\nM5\n";
    const Trajectory a = sim::planned_from_program(mm, sim::ProgramKind::gcode, m, 500.0);
    const Trajectory b = sim::planned_from_program(in, sim::ProgramKind::gcode, m, 500.0);
    REQUIRE(a.samples.size() > 100);
    REQUIRE(b.samples.size() == a.samples.size());
    for (std::size_t k = 0; k < a.samples.size(); ++k) {
        INFO("sample " << k << " t " << a.samples[k].t);
        CHECK(distance(a.samples[k].position, b.samples[k].position) < 1e-6);
        CHECK(a.samples[k].pen_down == b.samples[k].pen_down);
    }
    // Pen down for the 20 mm line, the dwell and the 15 mm line: about (20 + 15) / 20 mm/s + 0.25 s.
    double down_s = 0.0;
    for (std::size_t k = 1; k < a.samples.size(); ++k)
        if (a.samples[k].pen_down) down_s += a.samples[k].t - a.samples[k - 1].t;
    CHECK(down_s > 1.75 + 0.25);
    CHECK(down_s < 1.75 + 0.25 + 0.5);
}
