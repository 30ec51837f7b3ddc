// Reconstruction of sampled ΣΛ plans and of hand-made edge cases.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>

#include "ductus/planner/errors.hpp"
#include "ductus/planner/reconstruct.hpp"
#include "ductus/planner/sigma_lognormal.hpp"
#include "planner/synthetic_plans.hpp"

using namespace ductus;
using Catch::Matchers::Contains;

namespace {

double quantile(std::vector<double> v, double q) {
    std::sort(v.begin(), v.end());
    return v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1))];
}

Trace trace_of(const std::vector<std::vector<Vec2>>& strokes) {
    Trace t;
    for (const auto& s : strokes) {
        TraceStroke st;
        for (const Vec2 p : s) st.points.push_back({p});
        t.strokes.push_back(st);
    }
    return t;
}

}  // namespace

TEST_CASE("synthetic round trip over 200 random plans: SNR_t >= 25 dB median, >= 18 dB for 95 %", "[reconstruct][synthetic]") {
    std::vector<double> snr_t, snr_v, snr_v_dtw, iterations;
    for (std::uint64_t seed = 0; seed < 200; ++seed) {
        const Plan truth = test::random_plan(7000 + seed);
        const Trace trace = trace_from_plan(truth, 200.0);
        const ReconstructionResult r = reconstruct(trace);
        REQUIRE(r.plan.gestures.size() == 1);
        REQUIRE_NOTHROW(validate(r.plan));
        CHECK(r.plan.gestures[0].targets.front() == trace.strokes[0].points.front().position);
        snr_t.push_back(r.snr_t_db);
        snr_v.push_back(snr_v_db(truth.gestures[0], r.plan.gestures[0]));
        if (seed % 4 == 0) snr_v_dtw.push_back(snr_v_db(truth.gestures[0], r.plan.gestures[0], 400, TimeAlignment::Dtw));
        iterations.push_back(static_cast<double>(r.max_iterations));
    }
    std::printf("[reconstruct] synthetic (200 plans): SNR_t median %.1f dB, p5 %.1f dB; SNR_v (linear time) median %.1f dB, "
                "p5 %.1f dB; SNR_v (DTW, 50 plans) median %.1f dB, p5 %.1f dB; iterations median %.0f\n",
                quantile(snr_t, 0.5), quantile(snr_t, 0.05), quantile(snr_v, 0.5), quantile(snr_v, 0.05), quantile(snr_v_dtw, 0.5),
                quantile(snr_v_dtw, 0.05), quantile(iterations, 0.5));
    CHECK(quantile(snr_t, 0.5) >= 25.0);
    CHECK(quantile(snr_t, 0.05) >= 18.0);
    CHECK(quantile(iterations, 0.5) <= 5.0);  // the paper reports fewer than five
}

TEST_CASE("a plan reconstructed from its own trajectory: SNR_t matches snr_t_db() on the trajectory", "[reconstruct][synthetic]") {
    const Plan truth = test::random_plan(3);
    const Trace trace = trace_from_plan(truth, 200.0);
    const ReconstructionResult r = reconstruct(trace);
    std::vector<Vec2> input;
    for (const TracePoint& p : trace.strokes[0].points) input.push_back(p.position);
    CHECK(snr_t_db(input, r.plan.gestures[0], r.gestures[0].resampled.size()) == Approx(r.gestures[0].snr_t_db).margin(1.0));
    CHECK(snr_t_db(input, truth.gestures[0]) > 40.0);  // the truth describes its own samples
    CHECK(snr_v_db(truth.gestures[0], truth.gestures[0]) >= 199.0);
    CHECK(snr_v_db(truth.gestures[0], truth.gestures[0], 300, TimeAlignment::Dtw) >= 199.0);
    // DTW can only lower the error of the linear alignment (its diagonal path is one of the candidates).
    CHECK(snr_v_db(truth.gestures[0], r.plan.gestures[0], 300, TimeAlignment::Dtw) >=
          snr_v_db(truth.gestures[0], r.plan.gestures[0], 300) - 1e-9);
}

TEST_CASE("straight lines become one straight stroke", "[reconstruct][edge]") {
    const ReconstructionResult r = reconstruct(trace_of({{{0, 0}, {5, 5}, {10, 10}, {100, 100}}}));
    REQUIRE(r.plan.gestures[0].strokes.size() == 1);
    CHECK(r.plan.gestures[0].strokes[0].theta == Approx(0.0).margin(1e-9));
    CHECK(r.snr_t_db > 40.0);
}

TEST_CASE("sparse polylines are densified: corners become key points", "[reconstruct][edge]") {
    const std::vector<Vec2> zigzag{{0, 0}, {10, 20}, {20, 0}, {30, 20}, {40, 0}};
    const ReconstructionResult r = reconstruct(trace_of({zigzag}));
    const auto& keys = r.gestures[0].key_points;
    for (const Vec2 corner : zigzag) {
        const auto nearest = std::min_element(keys.begin(), keys.end(), [&](Vec2 a, Vec2 b) {
                                   return distance(a, corner) < distance(b, corner);
                               }) - keys.begin();
        CHECK(distance(keys[static_cast<std::size_t>(nearest)], corner) < 0.5);
    }
    CHECK(r.gestures[0].resampled.size() > 100);
    CHECK(r.snr_t_db > 25.0);
    // Sharp corners get a larger Δt than the gentle junctions of a smooth curve.
    std::vector<Vec2> wave;
    for (int k = 0; k <= 400; ++k) wave.push_back({k * 0.1, 10.0 * std::sin(k * 0.1 * std::numbers::pi / 10.0)});
    const ReconstructionResult smooth = reconstruct(trace_of({wave}));
    double sharp_dt = 0.0;
    for (std::size_t i = 1; i < r.plan.gestures[0].strokes.size(); ++i) sharp_dt = std::max(sharp_dt, r.plan.gestures[0].strokes[i].dt);
    double smooth_dt = 1e9;
    for (std::size_t i = 1; i < smooth.plan.gestures[0].strokes.size(); ++i) smooth_dt = std::min(smooth_dt, smooth.plan.gestures[0].strokes[i].dt);
    CHECK(sharp_dt > smooth_dt);
    CHECK(smooth.snr_t_db > 25.0);
}

TEST_CASE("closed loops split into arcs shorter than a full turn", "[reconstruct][edge]") {
    std::vector<Vec2> circle;
    for (int k = 0; k <= 360; ++k) circle.push_back({20 * std::cos(k * std::numbers::pi / 180), 20 * std::sin(k * std::numbers::pi / 180)});
    const ReconstructionResult r = reconstruct(trace_of({circle}));
    CHECK(r.plan.gestures[0].strokes.size() >= 2);
    for (const StrokeParams& s : r.plan.gestures[0].strokes) CHECK(std::abs(s.theta) < std::numbers::pi);
    CHECK(r.snr_t_db > 25.0);
}

TEST_CASE("dense noisy traces reconstruct to their underlying shape", "[reconstruct][edge]") {
    std::mt19937_64 rng(5);
    std::vector<Vec2> noisy;
    std::vector<Vec2> clean;
    for (int k = 0; k <= 2000; ++k) {
        const double a = k * 1.5 * std::numbers::pi / 2000;
        clean.push_back({30 * std::cos(a), 30 * std::sin(a)});
        noisy.push_back(clean.back() + Vec2{test::uniform(rng, -0.3, 0.3), test::uniform(rng, -0.3, 0.3)});
    }
    const ReconstructionResult r = reconstruct(trace_of({noisy}));
    // Jitter of ±1 % of the radius, four times the point spacing: "good" (≥ 20 dB) against both the
    // noisy input and the clean curve underneath.
    CHECK(r.snr_t_db > 20.0);
    CHECK(snr_t_db(clean, r.plan.gestures[0]) > 20.0);
    CHECK(r.plan.gestures[0].strokes.size() < 30);  // noise does not become hundreds of strokes
}

TEST_CASE("single points become tiny valid gestures, short strokes work", "[reconstruct][edge]") {
    const ReconstructionResult r = reconstruct(trace_of({{{0, 0}, {50, 0}}, {{10, 10}}, {{20, 20}, {20, 20}}, {{30, 30}, {30, 30.000001}}}));
    REQUIRE(r.plan.gestures.size() == 4);
    REQUIRE_NOTHROW(validate(r.plan));
    CHECK(r.gestures[1].dot);
    CHECK(r.gestures[2].dot);
    CHECK_FALSE(r.gestures[3].dot);
    CHECK(std::isnan(r.gestures[1].snr_t_db));
    CHECK(r.plan.gestures[1].targets[0] == Vec2{10, 10});
    CHECK(distance(r.plan.gestures[1].targets[0], r.plan.gestures[1].targets[1]) < 0.01);
    CHECK(std::isfinite(r.snr_t_db));
    // A trace that is one point in total.
    const ReconstructionResult one = reconstruct(trace_of({{{1, 2}}}));
    REQUIRE(one.plan.gestures.size() == 1);
    CHECK(std::isnan(one.snr_t_db));
    CHECK_NOTHROW(validate(one.plan));
}

TEST_CASE("one gesture per input stroke, in order, in the input's coordinates", "[reconstruct]") {
    const ReconstructionResult r = reconstruct(trace_of({{{0, 0}, {1000, 0}}, {{-5, -5}, {-5, 7}, {3, 7}}, {{0.001, 0.002}, {0.003, 0.001}}}));
    REQUIRE(r.plan.gestures.size() == 3);
    CHECK(r.plan.gestures[0].targets.front() == Vec2{0, 0});
    CHECK(r.plan.gestures[1].targets.front() == Vec2{-5, -5});
    CHECK(r.plan.gestures[2].targets.front() == Vec2{0.001, 0.002});
    CHECK(r.gestures.size() == 3);
    CHECK(r.strokes == stroke_count(r.plan));
}

TEST_CASE("bad traces and options give clear errors", "[reconstruct][errors]") {
    CHECK_THROWS_WITH(reconstruct(Trace{}), Contains("no pen-down strokes"));
    Trace empty_stroke = trace_of({{{0, 0}, {1, 1}}});
    empty_stroke.strokes.emplace_back();
    CHECK_THROWS_WITH(reconstruct(empty_stroke), Contains("stroke 1 has no points"));
    CHECK_THROWS_AS(reconstruct(empty_stroke), InputError);
    Trace nan = trace_of({{{0, 0}, {1, 1}, {std::nan(""), 2}}});
    CHECK_THROWS_WITH(reconstruct(nan), Contains("stroke 0, point 2"));
    ReconstructOptions o;
    o.dt_min = 1.0;
    o.dt_max = 0.5;
    CHECK_THROWS_WITH(reconstruct(trace_of({{{0, 0}, {1, 1}}}), o), Contains("dt_min"));
    o = {};
    o.Ac = 1.5;
    CHECK_THROWS_WITH(reconstruct(trace_of({{{0, 0}, {1, 1}}}), o), Contains("Ac"));
}
