// EBB: steps add up to the exact positions, every move within rate and duration limits.
// Set-points: fixed rate, joint space that maps back to the planned positions, pen state.
#include <catch2/catch.hpp>

#include <sstream>

#include "ductus/motion/compile.hpp"
#include "ductus/motion/kinematics.hpp"
#include "motion_test_support.hpp"

using namespace ductus;
using namespace ductus::motion;

namespace {

std::vector<std::string> split(const std::string& s, char sep) {
    std::vector<std::string> out;
    std::string item;
    std::istringstream in(s);
    while (std::getline(in, item, sep)) out.push_back(item);
    return out;
}

}  // namespace

TEST_CASE("EBB: steps per motor add up to the exact positions, moves within the limits", "[motion][ebb]") {
    for (const std::string name : {"axidraw", "axidraw-a3"}) {
        INFO(name);
        const MachineProfile m = preset(name);
        const Trajectory input = sample_plan(test::example_plan(), 1000.0);
        CompileOptions o;
        ProgramReport report;
        const Program p = compile(input, m, OutputFormat::ebb, o, &report);
        // Where each gesture starts, in exact machine mm, from the same layout.
        const auto gestures = layout(input, m, o.layout);
        const std::string text = p.text();
        REQUIRE(text.find('\r') == std::string::npos);  // one command per LF-ended line
        const auto cmds = split(text, '\n');
        REQUIRE(cmds.size() == p.commands.size());
        CHECK(cmds[0].rfind("EM,", 0) == 0);
        auto steps_of = [&](Vec2 pos) {
            const Joints q = inverse(m.kinematics, pos);
            return std::array<long long, 2>{std::llround(q[0] * m.actuators[0].steps_per_unit),
                                            std::llround(q[1] * m.actuators[1].steps_per_unit)};
        };
        std::array<long long, 2> sum = steps_of(m.home);
        long long total_ms = 0;
        std::size_t pen_downs = 0;
        for (std::size_t i = 0; i < cmds.size(); ++i) {
            const auto f = split(cmds[i], ',');
            if (f[0] == "SM") {
                REQUIRE(f.size() == 4);
                const long long ms = std::stoll(f[1]);
                const long long s1 = std::stoll(f[2]), s2 = std::stoll(f[3]);
                CHECK(ms >= 2);
                for (const long long s : {s1, s2}) {
                    const double rate = std::abs(static_cast<double>(s)) / (static_cast<double>(ms) * 1e-3);
                    CHECK(rate <= 25000.0);
                    if (s != 0) CHECK(rate >= 1.2e-5);
                }
                sum[0] += s1;
                sum[1] += s2;
                total_ms += ms;
                // The running total is the exact position of the command's end, rounded once.
                CHECK(sum == steps_of(p.commands[i].end));
            } else if (f[0] == "SP") {
                total_ms += std::stoll(f[2]);
                if (f[1] == "0") {
                    // pen lowers exactly at the gesture's first point
                    REQUIRE(pen_downs < gestures.size());
                    CHECK(sum == steps_of(gestures[pen_downs].samples.front().position));
                    ++pen_downs;
                    CHECK(std::stoll(f[2]) == std::llround(m.pen.lower_s * 1000));
                }
            }
            CHECK(p.commands[i].start_s == Approx(static_cast<double>(total_ms) * 1e-3 - p.commands[i].duration_s).margin(1e-9));
        }
        CHECK(pen_downs == gestures.size());
        CHECK(sum == steps_of(m.home));  // back home, not a step lost
        CHECK(static_cast<double>(total_ms) * 1e-3 == Approx(report.duration_s).margin(1e-9));
        CHECK(report.chord_error_mm <= m.ebb.chord_tolerance + 1e-12);
        CHECK(report.time_scale >= 1.0);
    }
}

TEST_CASE("EBB fractional steps are carried: many tiny moves never drift", "[motion][ebb]") {
    const MachineProfile m = preset("axidraw");
    // A slow straight line of 1.234 mm drawn over 3 s: most 2 ms moves carry a fraction of a step.
    Trajectory t;
    for (int i = 0; i <= 3000; ++i) {
        const double f = i / 3000.0;
        t.samples.push_back({i * 1e-3, {50 + 1.234 * f, 60 + 0.777 * f}, true, {}, 0});
    }
    CompileOptions o;
    o.layout.fit = Fit::none;
    const Program p = compile(t, m, OutputFormat::ebb, o, nullptr);
    long long s1 = 0, s2 = 0;
    bool started = false;
    for (const Command& c : p.commands) {
        if (c.kind == CommandKind::pen_down) started = true;
        if (c.kind == CommandKind::pen_up && started) break;
        if (started && c.kind == CommandKind::draw) {
            s1 += c.steps[0];
            s2 += c.steps[1];
        }
    }
    // The AxiDraw's y runs down the page from its top edge (218 mm work area), the trace's up.
    const double y0 = 218.0 - 60.0, y1 = 218.0 - 60.777;
    CHECK(s1 == std::llround((51.234 + y1) * 80) - std::llround((50.0 + y0) * 80));
    CHECK(s2 == std::llround((51.234 - y1) * 80) - std::llround((50.0 - y0) * 80));
}

TEST_CASE("set-points: fixed rate, joints map back to the plan, pen state with every point", "[motion][setpoints]") {
    for (const std::string name : {"scara", "fivebar", "grbl-servo"}) {
        INFO(name);
        const MachineProfile m = preset(name);
        ProgramReport report;
        const Trajectory input = sample_plan(test::example_plan(), 1000.0);
        const Program p = compile(input, m, OutputFormat::setpoints, {}, &report);
        const double rate = m.setpoints.rate_hz;
        REQUIRE(p.commands.size() > 100);
        std::size_t downs = 0;
        bool prev_down = false;
        for (std::size_t i = 0; i < p.commands.size(); ++i) {
            const Command& c = p.commands[i];
            CHECK(c.start_s + c.duration_s == Approx(static_cast<double>(i) / rate).margin(1e-9));
            const Vec2 back = forward(m.kinematics, c.joints);
            CHECK(distance(back, c.end) < 1e-9);
            CHECK(m.work_area.contains(c.end));
            if (c.pen_down && !prev_down) ++downs;
            prev_down = c.pen_down;
        }
        CHECK(downs == 2);  // the example has two gestures
        CHECK_FALSE(p.commands.back().pen_down);
        CHECK(report.duration_s == Approx(p.duration()));
        const auto csv = split(p.text(), '\n');
        CHECK(csv[0] == "t," + m.actuators[0].name + "," + m.actuators[1].name + ",pen");
        CHECK(csv.size() == p.commands.size() + 1);
        const auto jsonl = split(p.setpoints_jsonl(), '\n');
        CHECK(jsonl.size() == p.commands.size());
        CHECK(nlohmann::json::parse(jsonl[5]).contains("q"));
    }
}
