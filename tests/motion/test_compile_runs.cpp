// A drawing handed to compile as its gestures (one trajectory per pen-down run, as path timing
// writes them) gives the same program as the whole trajectory: the runs are moved in, not copied.
#include <catch2/catch.hpp>

#include <limits>

#include "ductus/motion/compile.hpp"
#include "motion_test_support.hpp"

using namespace ductus;
using namespace ductus::motion;

namespace {

/// The pen-down runs of a trajectory, each its own trajectory; pen-up samples dropped.
std::vector<Trajectory> split_into_runs(const Trajectory& whole) {
    std::vector<Trajectory> runs;
    bool open = false;
    for (const Sample& s : whole.samples) {
        if (!s.pen_down) {
            open = false;
            continue;
        }
        if (!open || runs.back().samples.back().segment != s.segment) runs.emplace_back();
        runs.back().samples.push_back(s);
        open = true;
    }
    return runs;
}

}  // namespace

TEST_CASE("compile of a drawing's runs equals compile of the whole trajectory, for every dialect", "[motion][compile]") {
    for (const std::string name : {"axidraw", "grbl-servo", "grbl-z", "scara"}) {
        INFO(name);
        const MachineProfile m = preset(name);
        const Trajectory whole = sample_plan(test::plan_inside(m), 1000.0);
        std::vector<Trajectory> runs = split_into_runs(whole);
        REQUIRE(runs.size() >= 2);
        // One element holding two runs with a pen lift between: split as a whole trajectory is.
        Trajectory two = runs[runs.size() - 2];
        Sample lift = two.samples.back();
        lift.pen_down = false;
        two.samples.push_back(lift);
        two.samples.insert(two.samples.end(), runs.back().samples.begin(), runs.back().samples.end());
        runs.pop_back();
        runs.back() = two;

        CompileOptions o;
        ProgramReport from_whole, from_runs;
        const Program a = compile(whole, m, native_format(m), o, &from_whole);
        const Program b = compile(std::move(runs), m, native_format(m), o, &from_runs);
        CHECK(b.text() == a.text());
        CHECK(b.commands.size() == a.commands.size());
        CHECK(from_runs.duration_s == from_whole.duration_s);
        CHECK(from_runs.gestures == from_whole.gestures);
        CHECK(from_runs.pen_down_mm == Approx(from_whole.pen_down_mm).epsilon(1e-12));
    }
}

TEST_CASE("compile of runs refuses a run with a sample that is not finite, naming its time", "[motion][compile]") {
    const MachineProfile m = preset("axidraw");
    std::vector<Trajectory> runs = split_into_runs(sample_plan(test::plan_inside(m), 1000.0));
    REQUIRE(runs.size() >= 2);
    runs[1].samples[3].position.x = std::numeric_limits<double>::quiet_NaN();
    CHECK_THROWS_WITH(compile(std::move(runs), m, OutputFormat::ebb, CompileOptions{}),
                      Catch::Matchers::Contains("is not finite"));
}
