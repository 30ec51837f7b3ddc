// G-code: parsed back and walked, the path stays within the chord tolerance of the trajectory,
// the planned durations add up to the reported duration, and the feeds follow the planned timing.
#include <catch2/catch.hpp>

#include <sstream>

#include "ductus/motion/compile.hpp"
#include "ductus/motion/firmware_model.hpp"
#include "ductus/motion/kinematics.hpp"
#include "motion_test_support.hpp"

using namespace ductus;
using namespace ductus::motion;

namespace {

struct Word {
    bool has = false;
    double value = 0.0;
};

struct ParsedLine {
    std::string code;  // "G0", "G1", "G4", "M3", "M5", …
    Word x, y, z, f, p, s;
};

ParsedLine parse_line(const std::string& line) {
    ParsedLine out;
    std::string text = line.substr(0, line.find(';'));
    std::istringstream in(text);
    std::string word;
    while (in >> word) {
        const char letter = word[0];
        const double v = std::stod(word.substr(1));
        switch (letter) {
            case 'G':
            case 'M': out.code = word; break;
            case 'X': out.x = {true, v}; break;
            case 'Y': out.y = {true, v}; break;
            case 'Z': out.z = {true, v}; break;
            case 'F': out.f = {true, v}; break;
            case 'P': out.p = {true, v}; break;
            case 'S': out.s = {true, v}; break;
            default: FAIL("unexpected word " << word);
        }
    }
    return out;
}

/// Position on a densely sampled trajectory at time t (linear interpolation).
Vec2 at_time(const Trajectory& tr, double t) {
    const auto& s = tr.samples;
    const auto it = std::lower_bound(s.begin(), s.end(), t, [](const Sample& a, double v) { return a.t < v; });
    if (it == s.begin()) return s.front().position;
    if (it == s.end()) return s.back().position;
    const Sample& b = *it;
    const Sample& a = *(it - 1);
    return a.position + ((t - a.t) / (b.t - a.t)) * (b.position - a.position);
}

}  // namespace

TEST_CASE("G-code parses back into a path within the chord tolerance, with exact timing", "[motion][gcode]") {
    for (const std::string name : {"grbl-servo", "grbl-z", "marlin-polargraph"}) {
        INFO(name);
        const MachineProfile m = preset(name);
        const Plan plan = test::plan_inside(m, 1.5);
        CompileOptions o;
        o.layout.fit = Fit::none;
        ProgramReport report;
        const Program program = compile(sample_plan(plan, 1000.0), m, OutputFormat::gcode, o, &report);
        const std::string text = program.text();

        // Walk the text: pen-down G1 runs form one polyline per gesture.
        std::istringstream lines(text);
        std::string line;
        std::vector<std::vector<Vec2>> drawn;
        Vec2 at = m.home;
        bool down = false, in_run = false, saw_g21 = false, saw_g90 = false;
        double dwell_seconds = 0.0;
        // The firmware's time for the text: runs of G1 blocks between synchronising commands.
        const FirmwareLimits limits = firmware_limits(m);
        std::vector<FirmwareBlock> run;
        double firmware_seconds = 0.0;
        std::array<double, 3> pos{m.home.x, m.home.y, m.pen.kind == PenKind::z_axis ? m.pen.up : 0.0};
        auto flush = [&] {
            plan_firmware_run(run, limits);
            for (const FirmwareBlock& b : run) firmware_seconds += b.duration;
            run.clear();
        };
        auto block = [&](std::array<double, 3> to, double feed_mm_min) {
            FirmwareBlock b = firmware_block(pos, to, limits);
            b.feed = feed_mm_min / 60.0;
            if (b.length > 0.0) run.push_back(b);
            pos = to;
        };
        std::size_t count = 0;
        while (std::getline(lines, line)) {
            ++count;
            REQUIRE(line.size() <= 79);
            const ParsedLine pl = parse_line(line);
            if (pl.code == "G21") saw_g21 = true;
            if (pl.code == "G90") saw_g90 = true;
            if (pl.code[0] == 'M' || pl.code == "G4") flush();
            if (m.pen.kind == PenKind::servo) {
                if (pl.code == "M3") down = pl.s.value == m.pen.down;
                if (pl.code == "M5") down = false;
            } else if (pl.z.has) {
                down = pl.z.value == m.pen.down;
                REQUIRE(pl.f.has);
                block({pos[0], pos[1], pl.z.value}, pl.f.value);
            }
            // Dwells as the firmware runs them (GRBL: 50 ms steps rounded up, plus ≈ 1 ms).
            if (pl.code == "G4") dwell_seconds += firmware_dwell_s(m.gcode, m.dialect == Dialect::marlin ? pl.p.value / 1000.0 : pl.p.value);
            if ((pl.code == "G0" || pl.code == "G1") && (pl.x.has || pl.y.has)) {
                const Vec2 to{pl.x.has ? pl.x.value : at.x, pl.y.has ? pl.y.value : at.y};
                if (pl.code == "G0") block({to.x, to.y, pos[2]}, 1e300);
                if (pl.code == "G1" && !down) {
                    // Pen-up travel is a G1 at the planned travel feed (GRBL would run G0 at $11x).
                    REQUIRE((m.dialect == Dialect::grbl || m.dialect == Dialect::marlin));
                    REQUIRE(pl.f.has);
                    REQUIRE(pl.f.value >= 1.0);
                    block({to.x, to.y, pos[2]}, pl.f.value);
                    in_run = false;
                } else if (pl.code == "G1") {
                    REQUIRE(down);
                    REQUIRE(pl.f.has);
                    REQUIRE(pl.f.value >= 1.0);
                    block({to.x, to.y, pos[2]}, pl.f.value);
                    if (!in_run) drawn.push_back({at});
                    drawn.back().push_back(to);
                    in_run = true;
                } else {
                    REQUIRE_FALSE(down);
                    in_run = false;
                }
                at = to;
            }
            if (pl.code == "M5" || (pl.z.has && !down)) in_run = false;
        }
        CHECK(saw_g21);
        CHECK(saw_g90);
        CHECK(count == program.commands.size());
        REQUIRE(drawn.size() == plan.gestures.size());

        // Every sample of the true trajectory (denser than the compiler's) lies within the tolerance.
        const Trajectory truth = sample_plan(plan, 4000.0);
        double worst = 0.0;
        for (const Sample& s : truth.samples) {
            const auto& poly = drawn[s.segment];
            double best = 1e300;
            for (std::size_t i = 1; i < poly.size(); ++i) best = std::min(best, segment_distance(s.position, poly[i - 1], poly[i]));
            worst = std::max(worst, best);
        }
        CHECK(worst <= m.gcode.chord_tolerance + 2e-4);
        CHECK(report.chord_error_mm <= m.gcode.chord_tolerance + 1e-12);
        CHECK(report.chord_error_mm > 0.0);

        // Planned durations: the commands add up to the reported duration, and the text's own G1
        // lengths/feeds and dwells agree with the commands.
        double sum = 0.0;
        for (const Command& c : program.commands) {
            CHECK(c.start_s == Approx(sum).margin(1e-9));
            sum += c.duration_s;
        }
        CHECK(sum == Approx(report.duration_s).margin(1e-9));
        // The feeds are chosen so that the firmware, with its own acceleration and junctions, takes
        // the planned time: the text walked through that model lasts what the report says. (The
        // polargraph's travel is planned for its joints, not as one Cartesian block.)
        flush();
        const bool cartesian = m.kinematics.kind == KinematicsKind::cartesian;
        CHECK(firmware_seconds + dwell_seconds == Approx(report.duration_s).epsilon(cartesian ? 1e-3 : 3e-2));
        CHECK(std::abs(report.firmware_lag_s) < 2e-3 * report.duration_s);

        // Feeds follow the planned profile: the program reaches each G1's end when the planned
        // trajectory (same layout, scaling, travel) is there.
        const MachineTimeline tl = plan_timeline(sample_plan(plan, 1000.0), m, o, 4000.0);
        CHECK(tl.trajectory.end_time() == Approx(report.duration_s).margin(1e-3));
        double worst_timing = 0.0;
        for (const Command& c : program.commands) {
            if (c.kind != CommandKind::draw || c.feed_mm_min <= 0.0) continue;
            worst_timing = std::max(worst_timing, distance(c.end, at_time(tl.trajectory, c.start_s + c.duration_s)));
        }
        // Lines of less than one step take no time (the firmware drops them): within a step.
        CHECK(worst_timing < 0.002 + (m.actuators[0].steps_per_unit > 0 ? 1.0 / m.actuators[0].steps_per_unit : 0.0));
        CHECK(report.time_scale >= 1.0);
        CHECK(report.pen_down_mm > 100.0);
        CHECK(report.pen_up_mm > 0.0);
    }
}

TEST_CASE("feeds rise and fall with the ΣΛ speed and respect the machine's limits", "[motion][gcode]") {
    const MachineProfile m = preset("grbl-servo");
    ProgramReport report;
    const Program p = compile(sample_plan(test::example_plan(), 1000.0), m, OutputFormat::gcode, {}, &report);
    double peak = 0.0;
    for (const Command& c : p.commands)
        if (c.kind == CommandKind::draw && c.feed_mm_min > 0) {
            peak = std::max(peak, c.feed_mm_min / 60.0);
            // a chord never runs faster than the fastest axis allows along the diagonal
            CHECK(c.feed_mm_min / 60.0 <= std::sqrt(2.0) * m.actuators[0].velocity * (1 + 1e-6));
        }
    CHECK(peak > 0.5 * m.actuators[0].velocity);  // k* binds: the drawing runs near the limit
    CHECK(report.binding_limit != "none");
    // pen up before any travel, pen down before drawing
    bool down = false;
    for (const Command& c : p.commands) {
        if (c.kind == CommandKind::pen_down) down = true;
        if (c.kind == CommandKind::pen_up) down = false;
        if (c.kind == CommandKind::travel) CHECK_FALSE(down);
        if (c.kind == CommandKind::draw) CHECK(down);
    }
    CHECK(p.commands.back().text == "M2");
}

TEST_CASE("the firmware model runs a block slower than GRBL's step-rate floor at the floor", "[motion][gcode][firmware]") {
    const MachineProfile m = preset("grbl-servo");
    const FirmwareLimits lim = firmware_limits(m);
    const double rate = 16e6 / 524280.0;  // AMASS on a 16 MHz AVR: steps/s on the busiest axis
    REQUIRE(lim.min_step_rate == Approx(rate));
    CHECK(firmware_floor_speed(lim, {1.0, 0.0, 0.0}) == Approx(rate / 80.0));
    const double d = std::sqrt(0.5);
    CHECK(firmware_floor_speed(lim, {d, d, 0.0}) == Approx(rate / (80.0 * d)));  // both axes step: the path is faster
    // The line: one step at 2.16 mm/min, planned 0.35 s, runs one step's time at the floor.
    std::vector<FirmwareBlock> run{firmware_block({0.0, 0.0, 0.0}, {0.0125, 0.0, 0.0}, lim)};
    run[0].feed = 2.16 / 60.0;
    plan_firmware_run(run, lim);
    CHECK(run[0].min_speed == Approx(rate / 80.0));
    CHECK(run[0].duration == Approx(1.0 / rate));
    double v = 0.0;
    CHECK(run[0].distance_at(0.5 / rate, &v) == Approx(0.00625));
    CHECK(v == Approx(rate / 80.0));
    // Above the floor the trapezoid is untouched.
    std::vector<FirmwareBlock> fast{firmware_block({0.0, 0.0, 0.0}, {2.0, 0.0, 0.0}, lim)};
    fast[0].feed = 1.0;
    plan_firmware_run(fast, lim);
    CHECK(fast[0].duration == Approx(2.0 + 1.0 / lim.acceleration[0]).epsilon(1e-9));
    // A firmware without the floor (0) runs it as programmed.
    FirmwareLimits exact = lim;
    exact.min_step_rate = 0.0;
    std::vector<FirmwareBlock> slow{firmware_block({0.0, 0.0, 0.0}, {0.0125, 0.0, 0.0}, exact)};
    slow[0].feed = 2.16 / 60.0;
    plan_firmware_run(slow, exact);
    CHECK(slow[0].duration == Approx(0.0125 / (2.16 / 60.0)).epsilon(1e-3));
    // Dwells: 50 ms steps rounded up, ≈ 1 ms, and the 12 ms start latency once per run of dwells.
    CHECK(firmware_dwell_s(m.gcode, 0.051) == Approx(0.101 + 0.012));
    CHECK(firmware_dwell_s(m.gcode, 0.023, false) == Approx(0.051));
}
