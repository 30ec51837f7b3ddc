// Uniform time scaling: every actuator within its limits, the binding one at its limit, the
// normalised speed profile unchanged.
#include <catch2/catch.hpp>

#include "ductus/motion/compile.hpp"
#include "ductus/motion/kinematics.hpp"
#include "ductus/motion/time_scaling.hpp"
#include "motion_test_support.hpp"

using namespace ductus;
using namespace ductus::motion;

TEST_CASE("after scaling every actuator is within its limits and the binding one is at it", "[motion][scaling]") {
    for (const std::string& name : preset_names()) {
        INFO(name);
        const MachineProfile m = preset(name);
        for (const double size : {0.3, 1.0}) {
            INFO("size " << size);
            LayoutOptions lo;
            lo.fit = Fit::page;
            lo.margin_mm = 5.0 + (1.0 - size) * 0.4 * std::min(m.work_area.width(), m.work_area.height());
            const auto gestures = layout(sample_plan(test::example_plan(), 1000.0), m, lo);
            std::vector<std::span<const Sample>> runs;
            for (const auto& g : gestures) runs.emplace_back(g.samples);
            const TimeScaling ts = compute_time_scaling(m, runs);
            REQUIRE(ts.k >= 1.0);
            // Scale copies and measure again, independently of the factors the scaler reports.
            std::array<ActuatorDerivativePeaks, 2> after{};
            ActuatorDerivativePeaks pen_after{};
            for (const auto& g : gestures) {
                std::vector<Sample> s = g.samples;
                apply_time_scale(s, ts.k);
                const ActuatorDerivativePeaks pen = pen_path_peaks(s);
                pen_after.velocity = std::max(pen_after.velocity, pen.velocity);
                pen_after.acceleration = std::max(pen_after.acceleration, pen.acceleration);
                const auto p = actuator_peaks(m.kinematics, s);
                for (std::size_t a = 0; a < 2; ++a) {
                    after[a].velocity = std::max(after[a].velocity, p[a].velocity);
                    after[a].acceleration = std::max(after[a].acceleration, p[a].acceleration);
                    after[a].jerk = std::max(after[a].jerk, p[a].jerk);
                }
            }
            double closest = 0.0;  // the largest used fraction of any limit
            for (std::size_t a = 0; a < 2; ++a) {
                const ActuatorLimits& l = m.actuators[a];
                CHECK(after[a].velocity <= l.velocity * (1 + 1e-9));
                CHECK(after[a].acceleration <= l.acceleration * (1 + 1e-9));
                CHECK(after[a].jerk <= l.jerk * (1 + 1e-9));
                closest = std::max({closest, after[a].velocity / l.velocity, after[a].acceleration / l.acceleration,
                                    after[a].jerk / l.jerk});
                CHECK(after[a].velocity == Approx(ts.scaled[a].velocity).epsilon(1e-9));
            }
            // Machines that bound the pen's own motion (AxiDraw: axicli's limits along the path).
            if (m.pen_path.velocity > 0.0) {
                CHECK(pen_after.velocity <= m.pen_path.velocity * (1 + 1e-9));
                closest = std::max(closest, pen_after.velocity / m.pen_path.velocity);
            }
            if (m.pen_path.acceleration > 0.0) {
                CHECK(pen_after.acceleration <= m.pen_path.acceleration * (1 + 1e-9));
                closest = std::max(closest, pen_after.acceleration / m.pen_path.acceleration);
            }
            if (ts.k > 1.0) {
                CHECK(closest == Approx(1.0).epsilon(1e-6));
                CHECK(ts.binding_limit != "none");
                CHECK((ts.binding_limit.find(m.actuators[0].name) != std::string::npos ||
                       ts.binding_limit.find(m.actuators[1].name) != std::string::npos ||
                       (m.pen_path.any() && ts.binding_limit.find("pen") != std::string::npos)));
            } else {
                CHECK(ts.binding_limit == "none");
                CHECK(closest <= 1.0);
            }
        }
    }
}

TEST_CASE("the large example binds on the A4 plotters and the binding limit is named", "[motion][scaling]") {
    const MachineProfile m = preset("grbl-servo");
    const auto gestures = layout(sample_plan(test::example_plan(), 1000.0), m, {});
    std::vector<std::span<const Sample>> runs;
    for (const auto& g : gestures) runs.emplace_back(g.samples);
    const TimeScaling ts = compute_time_scaling(m, runs);
    CHECK(ts.k > 1.0);
    CHECK((ts.binding_limit.rfind("velocity of ", 0) == 0 || ts.binding_limit.rfind("acceleration of ", 0) == 0 ||
           ts.binding_limit.rfind("jerk of ", 0) == 0));
}

TEST_CASE("uniform scaling keeps the normalised speed profile exactly", "[motion][scaling]") {
    const Trajectory t = sample_plan(test::example_plan(), 500.0);
    const MachineProfile m = preset("grbl-servo");
    auto gestures = layout(t, m, {});
    const std::vector<Sample> before = gestures[0].samples;
    const double k = 2.75;
    apply_time_scale(gestures[0].samples, k);
    const auto& after = gestures[0].samples;
    REQUIRE(after.size() == before.size());
    double peak_before = 0, peak_after = 0;
    for (std::size_t i = 0; i < before.size(); ++i) {
        peak_before = std::max(peak_before, norm(before[i].velocity));
        peak_after = std::max(peak_after, norm(after[i].velocity));
    }
    CHECK(peak_after == Approx(peak_before / k).epsilon(1e-12));
    for (std::size_t i = 0; i < before.size(); ++i) {
        CHECK(after[i].t == Approx(before[i].t * k).margin(1e-12));
        CHECK(after[i].position == before[i].position);
        CHECK(norm(after[i].velocity) / peak_after == Approx(norm(before[i].velocity) / peak_before).margin(1e-12));
    }
}

TEST_CASE("the pen measured along its path leaves out the turn at a corner and keeps the speed's change", "[motion][scaling]") {
    // A right angle at a steady 10 mm/s, then a ramp from 10 to 0 mm/s over 0.1 s (100 mm/s²), 1 ms apart.
    std::vector<Sample> run;
    auto at = [](double arc) { return arc <= 5.0 ? Vec2{arc, 0.0} : Vec2{5.0, arc - 5.0}; };
    for (int i = 0; i < 1000; ++i) run.push_back({0.001 * i, at(0.01 * i), true, {}, 0});
    for (int i = 0; i <= 100; ++i) {
        const double u = 0.001 * i;
        run.push_back({1.0 + u, at(10.0 + 10.0 * u - 50.0 * u * u), true, {}, 0});
    }
    const ActuatorDerivativePeaks vector = pen_path_peaks(run), along = pen_path_peaks_along(run);
    CHECK(vector.acceleration > 5000.0);  // 10 mm/s turned through 90° in 1 ms
    CHECK(along.acceleration == Approx(100.0).epsilon(0.02));
    CHECK(along.velocity == Approx(10.0).epsilon(0.01));
    MachineProfile m = preset("axidraw");
    m.pen_path.acceleration = 500.0;
    const std::span<const Sample> runs[] = {run};
    // Over a 20 ms window the turn alone is 10·√2/0.02 ≈ 710 mm/s² (the motors' 1000 is within
    // their 2155): only the vector measure binds.
    const TimeScaling turned = compute_time_scaling(m, runs, 0.02, PenPathMeasure::vector);
    const TimeScaling on_path = compute_time_scaling(m, runs, 0.02, PenPathMeasure::along_path);
    CHECK(turned.k > 1.1);
    CHECK(turned.binding_limit == "pen acceleration");
    CHECK(compute_time_scaling(m, runs, 0.0, PenPathMeasure::along_path).pen_raw.acceleration == Approx(100.0).epsilon(0.02));
    CHECK(on_path.k == 1.0);
    CHECK(on_path.pen_raw.acceleration == Approx(100.0).epsilon(0.05));
}
