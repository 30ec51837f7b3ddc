// Properties of the ΣΛ closed form over seeded random plans.
#include <catch2/catch.hpp>

#include <cmath>
#include <random>

#include "ductus/planner/errors.hpp"
#include "ductus/planner/plan_json.hpp"
#include "ductus/planner/sigma_lognormal.hpp"
#include "ductus/planner/trajectory.hpp"

using namespace ductus;

namespace {

Gesture random_gesture(std::mt19937_64& rng) {
    std::uniform_int_distribution<int> count(1, 12);
    std::uniform_real_distribution<double> step(-80.0, 80.0);
    std::uniform_real_distribution<double> theta(-2.5, 2.5);
    std::uniform_real_distribution<double> dt(0.05, 1.0);
    std::uniform_real_distribution<double> T(0.1, 0.8);
    std::uniform_real_distribution<double> Ac(0.02, 0.6);
    Gesture g;
    g.targets.push_back({step(rng), step(rng)});
    const int m = count(rng);
    for (int i = 0; i < m; ++i) {
        g.targets.push_back(g.targets.back() + Vec2{step(rng), step(rng)});
        const double th = (rng() % 5 == 0) ? 0.0 : theta(rng);
        g.strokes.push_back({i == 0 ? 0.0 : dt(rng), th, T(rng), Ac(rng)});
    }
    return g;
}

}  // namespace

TEST_CASE("derivatives match central differences over 1000 random plans", "[sigma][property]") {
    std::mt19937_64 rng(20261212);
    for (int trial = 0; trial < 1000; ++trial) {
        const Gesture g = random_gesture(rng);
        const GestureMotion motion(g);
        std::uniform_real_distribution<double> when(motion.start_time() + 0.02, motion.end_time());
        double scale = 0.0;
        for (std::size_t i = 0; i + 1 < g.targets.size(); ++i) scale = std::max(scale, norm(g.targets[i + 1] - g.targets[i]));
        for (int k = 0; k < 5; ++k) {
            const double t = when(rng);
            const double h = 1e-6;
            const MotionState s = motion.evaluate(t);
            const Vec2 dp = (motion.position(t + h) - motion.position(t - h)) / (2 * h);
            const Vec2 dv = (motion.velocity(t + h) - motion.velocity(t - h)) / (2 * h);
            INFO("trial " << trial << " t " << t);
            const double vtol = 1e-5 * std::max(1.0, norm(s.velocity)) + 1e-6 * scale;
            CHECK(distance(dp, s.velocity) <= vtol * 10);
            CHECK(distance(dv, s.acceleration) <= 1e-5 * std::max(1.0, norm(s.acceleration)) * 10 + 1e-3 * scale);
        }
    }
}

TEST_CASE("a plan with the paper's T and Ac ends within 0.2 % of the last chord from the final target", "[sigma][property]") {
    // Paper defaults (T = 0.3, Ac = 0.1) and handwriting-like curvature: the last stroke is the last to
    // finish and stands at Φ(3) of its chord at the end time (0.135 %, times h(θ) for an arc).
    std::mt19937_64 rng(77);
    std::uniform_real_distribution<double> step(-80.0, 80.0);
    std::uniform_real_distribution<double> theta(-1.2, 1.2);
    std::uniform_real_distribution<double> dt(0.3, 1.0);
    for (int trial = 0; trial < 1000; ++trial) {
        Gesture g;
        g.targets.push_back({0, 0});
        const int m = 1 + static_cast<int>(rng() % 10);
        for (int i = 0; i < m; ++i) {
            g.targets.push_back(g.targets.back() + Vec2{step(rng), step(rng)});
            g.strokes.push_back({dt(rng), theta(rng)});
        }
        const GestureMotion motion(g);
        const double t_end = motion.end_time();
        const double miss = distance(motion.position(t_end), g.targets.back());
        // Every stroke's unfinished arc is (1 − w_i)·h_i·|Δ_i| long; the miss cannot exceed their sum.
        double bound = 0.0;
        double longest = 0.0;
        for (std::size_t i = 0; i < g.strokes.size(); ++i) {
            const StrokeTiming& s = motion.timings()[i];
            const double chord = norm(g.targets[i + 1] - g.targets[i]);
            const double w = 0.5 * std::erfc(-(std::log(t_end - s.t0) - s.mu) / (s.sigma * std::sqrt(2.0)));
            const double th = g.strokes[i].theta;
            bound += (1.0 - w) * (th == 0.0 ? 1.0 : th / std::sin(th)) * chord;
            longest = std::max(longest, chord);
        }
        const double last_chord = norm(g.targets.back() - g.targets[g.targets.size() - 2]);
        INFO("trial " << trial);
        CHECK(miss <= bound + 1e-9);
        if (last_chord >= 0.5 * longest) CHECK(miss <= 0.002 * last_chord + 1e-9);
    }
}

TEST_CASE("batch evaluation equals scalar evaluation", "[sigma][property]") {
    std::mt19937_64 rng(99);
    for (int trial = 0; trial < 200; ++trial) {
        const Gesture g = random_gesture(rng);
        const GestureMotion motion(g);
        const std::vector<double> times = time_grid(motion.start_time() - 0.05, motion.end_time() + 2.0, 1.0 / 0.0037);
        std::vector<Vec2> pos(times.size());
        std::vector<Vec2> vel(times.size());
        motion.evaluate(times, pos, vel);
        double worst = 0.0;
        double worst_v = 0.0;
        for (std::size_t j = 0; j < times.size(); ++j) {
            const MotionState s = motion.evaluate(times[j]);
            worst = std::max(worst, distance(pos[j], s.position));
            worst_v = std::max(worst_v, distance(vel[j], s.velocity) / std::max(1.0, norm(s.velocity)));
        }
        CHECK(worst <= 1e-8);
        CHECK(worst_v <= 1e-9);
    }
}

TEST_CASE("theta -> 0 is continuous", "[sigma][property]") {
    Gesture g = make_gesture({{0, 0}, {50, 10}, {80, -30}});
    g.strokes[1].dt = 0.4;
    const GestureMotion straight(g);
    for (double theta : {1e-3, 1e-6, 1e-9, 1e-12, -1e-12, -1e-6}) {
        Gesture bent = g;
        for (auto& s : bent.strokes) s.theta = theta;
        const GestureMotion motion(bent);
        for (const double t : time_grid(straight.start_time(), straight.end_time(), 100.0)) {
            INFO("theta " << theta << " t " << t);
            CHECK(distance(motion.position(t), straight.position(t)) <= 100.0 * std::abs(theta) + 1e-9);
            CHECK(distance(motion.velocity(t), straight.velocity(t)) <= 1000.0 * std::abs(theta) + 1e-9);
        }
    }
}

TEST_CASE("plan JSON round trip is exact over random plans", "[plan][json][property]") {
    std::mt19937_64 rng(5);
    for (int trial = 0; trial < 1000; ++trial) {
        Plan plan;
        const int gestures = 1 + static_cast<int>(rng() % 4);
        for (int k = 0; k < gestures; ++k) plan.gestures.push_back(random_gesture(rng));
        plan.pen_up_gap = std::uniform_real_distribution<double>(0.0, 1.0)(rng);
        const Plan back = parse_plan(serialize_plan(plan));
        REQUIRE(back == plan);
        REQUIRE(serialize_plan(back) == serialize_plan(plan));
    }
}

TEST_CASE("sampling lands on multiples of 1/rate inside each gesture, on the plan clock", "[trajectory]") {
    Plan plan;
    plan.gestures.push_back(make_gesture({{0, 0}, {10, 0}, {10, 10}}));
    plan.gestures.push_back(make_gesture({{20, 0}, {30, 5}}));
    plan.gestures[0].strokes[1].dt = 0.5;
    const PlanMotion motion(plan);
    const Trajectory traj = sample_plan(plan, 200.0);
    REQUIRE(!traj.empty());
    CHECK(motion.offset(0) == 0.0);
    CHECK(motion.gesture_start(1) == Approx(motion.gesture_end(0) + plan.pen_up_gap));
    std::size_t expected = 0;
    for (std::size_t g = 0; g < 2; ++g)
        expected += static_cast<std::size_t>(std::floor(motion.gesture_end(g) * 200.0 + 1e-9) -
                                             std::ceil(motion.gesture_start(g) * 200.0 - 1e-9) + 1);
    CHECK(traj.samples.size() == expected);
    for (const Sample& s : traj.samples) {
        const double k = s.t * 200.0;
        CHECK(std::abs(k - std::round(k)) < 1e-9);
        CHECK(s.t >= motion.gesture_start(s.segment) - 1e-12);
        CHECK(s.t <= motion.gesture_end(s.segment) + 1e-12);
        const Vec2 p = motion.gesture(s.segment).position(s.t - motion.offset(s.segment));
        CHECK(distance(p, s.position) < 1e-9);
    }
    // Pen-up between gestures when sampling at arbitrary times.
    const std::vector<double> times{motion.gesture_end(0) + 0.5 * plan.pen_up_gap};
    const Trajectory gap = sample_plan_at(plan, times);
    CHECK_FALSE(gap.samples[0].pen_down);
}

TEST_CASE("time_grid steps from the index: no drift, the last time included, bad rates refused", "[trajectory]") {
    const std::vector<double> g = time_grid(0.25, 10.25, 1000.0);
    REQUIRE(g.size() == 10001);
    CHECK(g.front() == 0.25);
    CHECK(g.back() == Approx(10.25).margin(1e-12));
    // Summing 1/1000 ten thousand times drifts by ~1e-13 s; the grid stays within rounding.
    for (std::size_t k = 0; k < g.size(); k += 997) CHECK(std::abs(g[k] - (0.25 + static_cast<double>(k) * 1e-3)) < 1e-13);
    CHECK(time_grid(1.0, 1.0, 50.0) == std::vector<double>{1.0});
    CHECK(time_grid(2.0, 1.0, 50.0).empty());
    CHECK(time_grid(0.0, 0.0999999999999, 10.0).size() == 2);  // 0.1 within 1e-9 s counts
    CHECK_THROWS_AS(time_grid(0.0, 1.0, 0.0), InputError);
    CHECK_THROWS_AS(time_grid(0.0, 1.0, std::nan("")), InputError);
    CHECK_THROWS_AS(time_grid(0.0, 1e9, 1e3), InputError);
}
