// The work-area guard refuses out-of-area drawings for every machine kind, naming where; --clip opts out.
#include <catch2/catch.hpp>

#include "ductus/motion/compile.hpp"
#include "ductus/motion/kinematics.hpp"
#include "ductus/planner/errors.hpp"
#include "motion_test_support.hpp"

using namespace ductus;
using namespace ductus::motion;
using Catch::Matchers::Contains;

TEST_CASE("the envelope guard refuses out-of-area drawings for every machine", "[motion][envelope]") {
    for (const std::string& name : preset_names()) {
        INFO(name);
        const MachineProfile m = preset(name);
        // In its own coordinates, far larger than the work area.
        const Plan plan = test::plan_inside(m, 40.0);
        const Trajectory input = sample_plan(plan, 500.0);
        CompileOptions o;
        o.layout.fit = Fit::none;
        const OutputFormat f = native_format(m);
        CHECK_THROWS_AS(compile(input, m, f, o), InputError);
        // Refused by its bounds (placement: sizes and options) or, for arms whose reach is not the
        // rectangle, by the first sample out of reach.
        CHECK_THROWS_WITH(compile(input, m, f, o),
                          ((Contains("does not fit machine '" + name + "'") && Contains("spans x")) ||
                           (Contains("gesture 0") && Contains("t = ") && Contains("outside the work area"))) &&
                              Contains(" mm") && Contains("--clip"));
        // --fit page places the same drawing inside
        CompileOptions page;
        CHECK_NOTHROW(compile(input, m, f, page));
        // --clip drops what lies outside and keeps the rest inside the envelope
        o.clip = true;
        ProgramReport r;
        const Program p = compile(input, m, f, o, &r);
        CHECK(r.clipped_samples > 0);
        for (const Command& c : p.commands) CHECK(m.work_area.contains(c.end, 1e-3));
    }
}

TEST_CASE("points inside the rectangle but out of an arm's reach are refused by name", "[motion][envelope]") {
    MachineProfile m = preset("scara");
    m.work_area = {{-300, -300}, {300, 300}};  // includes the unreachable shoulder and beyond the reach
    Trajectory t;
    for (int i = 0; i <= 200; ++i) t.samples.push_back({i * 0.01, {-250.0 + 2.5 * i, 200.0}, true, {}, 0});
    CompileOptions o;
    o.layout.fit = Fit::none;
    CHECK_THROWS_WITH(compile(t, m, OutputFormat::setpoints, o), Contains("out of reach") && Contains("SCARA") && Contains("gesture 0"));
    o.clip = true;
    ProgramReport r;
    CHECK_NOTHROW(compile(t, m, OutputFormat::setpoints, o, &r));
    CHECK(r.clipped_samples > 0);
}

TEST_CASE("pen-up travel through an unreachable region is refused", "[motion][envelope]") {
    MachineProfile m = preset("scara");
    m.kinematics.link2 = 100;  // a hole of radius 50 mm around the shoulder
    m.work_area = {{-200, -200}, {200, 200}};
    m.home = {0, 150};
    Trajectory t;
    for (int i = 0; i <= 10; ++i) t.samples.push_back({i * 0.01, {-150.0 + i * 0.1, 10.0}, true, {}, 0});
    for (int i = 0; i <= 10; ++i) t.samples.push_back({1 + i * 0.01, {150.0 + i * 0.1, 10.0}, true, {}, 1});
    CompileOptions o;
    o.layout.fit = Fit::none;
    CHECK_THROWS_WITH(compile(t, m, OutputFormat::setpoints, o), Contains("pen-up travel to gesture 1"));
}
