// Reconstruction within a geometric tolerance: the deviation measure against hand-computed cases,
// tolerance 0 changing nothing, and the real tags and letters refined to 0.5 % of their diagonal.
#include <catch2/catch.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <numbers>
#include <random>

#include "ductus/planner/drawing_io.hpp"
#include "ductus/planner/errors.hpp"
#include "ductus/planner/reconstruct.hpp"
#include "ductus/planner/reconstruct_steps.hpp"
#include "ductus/planner/sigma_lognormal.hpp"
#include "synthetic_plans.hpp"

using namespace ductus;
namespace fs = std::filesystem;

namespace {

const fs::path kData = DUCTUS_SHARED_DATA_DIR;

double brute_distance(Vec2 q, const std::vector<Vec2>& line) {
    double best = distance(q, line.front());
    for (std::size_t i = 1; i < line.size(); ++i) {
        const Vec2 d = line[i] - line[i - 1];
        const double f = std::clamp(dot(q - line[i - 1], d) / dot(d, d), 0.0, 1.0);
        best = std::min(best, distance(q, line[i - 1] + f * d));
    }
    return best;
}

double diagonal_of(const Trace& trace) {
    Vec2 lo{1e300, 1e300};
    Vec2 hi{-1e300, -1e300};
    for (const TraceStroke& s : trace.strokes)
        for (const TracePoint& p : s.points) {
            lo = {std::min(lo.x, p.position.x), std::min(lo.y, p.position.y)};
            hi = {std::max(hi.x, p.position.x), std::max(hi.y, p.position.y)};
        }
    return distance(lo, hi);
}

std::size_t input_points(const Trace& trace) {
    std::size_t n = 0;
    for (const TraceStroke& s : trace.strokes) n += s.points.size();
    return n;
}

bool same_plan(const Plan& a, const Plan& b) {
    if (a.gestures.size() != b.gestures.size()) return false;
    for (std::size_t g = 0; g < a.gestures.size(); ++g) {
        const Gesture& x = a.gestures[g];
        const Gesture& y = b.gestures[g];
        if (x.targets != y.targets || x.strokes.size() != y.strokes.size()) return false;
        for (std::size_t i = 0; i < x.strokes.size(); ++i) {
            const StrokeParams& s = x.strokes[i];
            const StrokeParams& t = y.strokes[i];
            if (s.dt != t.dt || s.theta != t.theta || s.T != t.T || s.Ac != t.Ac) return false;
        }
    }
    return true;
}

}  // namespace

TEST_CASE("the grid's polyline distance equals brute force", "[reconstruct][tolerance]") {
    std::mt19937_64 rng(11);
    for (const std::size_t n : {1U, 2U, 7U, 300U}) {
        std::vector<Vec2> line;
        Vec2 at{0, 0};
        for (std::size_t i = 0; i < n; ++i) {
            line.push_back(at);
            // Mostly short steps with a few long jumps, as in sparse EyeWriter tags.
            const double len = rng() % 10 == 0 ? 40.0 : 1.0;
            const double a = test::uniform(rng, -std::numbers::pi, std::numbers::pi);
            at += len * Vec2{std::cos(a), std::sin(a)};
        }
        const recon::PolylineDistance grid(line);
        for (int q = 0; q < 500; ++q) {
            const Vec2 p{test::uniform(rng, -80, 80), test::uniform(rng, -80, 80)};
            INFO("n = " << n << ", query " << q);
            CHECK(grid.distance(p) == Approx(brute_distance(p, line)).margin(1e-12));
        }
    }
    CHECK_THROWS(recon::PolylineDistance(std::vector<Vec2>{}));
}

TEST_CASE("deviation of a straight input from a ΣΛ arc is the arc's sagitta", "[reconstruct][tolerance]") {
    // One ΣΛ stroke is an exact circular arc (its direction turns linearly with its arc length) with
    // half central angle θ over the chord L: sagitta L/2 · tan(θ/2).
    const double L = 10.0;
    const double theta = 0.6;
    Gesture g;
    g.targets = {{0, 0}, {L, 0}};
    g.strokes = {StrokeParams{0.0, theta, kDefaultStrokeDuration, kDefaultAsymmetry}};
    const GestureMotion motion(g);
    std::vector<double> times(20000);
    for (std::size_t j = 0; j < times.size(); ++j)
        times[j] = motion.start_time() + (motion.end_time() - motion.start_time()) * static_cast<double>(j) / static_cast<double>(times.size() - 1);
    std::vector<Vec2> pos(times.size()), vel(times.size());
    motion.evaluate(times, pos, vel);
    const std::size_t n = 2001;
    const std::vector<Vec2> path = recon::resample_uniform(pos, n);
    const std::vector<Vec2> chord = recon::resample_uniform(std::vector<Vec2>{{0, 0}, {L, 0}}, n);
    const recon::PathDeviation dev = recon::path_deviation(chord, path);
    const double r = L / 2.0 / std::sin(theta);
    const double sagitta = L / 2.0 * std::tan(theta / 2.0);
    CHECK(dev.max == Approx(sagitta).epsilon(1e-4));
    CHECK(dev.distances.size() == 2 * n);

    // The 99th percentile, by hand: arc points at angle α from the apex (α uniform in [−θ, θ] along
    // the arc) lie r(cos α − cos θ) from the chord; chord points u from its middle lie
    // r − √(u² + r²cos²θ) inside the arc. Equal counts on both sides: find D with 1 % above it.
    auto above = [&](double D) {
        const double arc_side = std::acos(std::min(1.0, D / r + std::cos(theta))) / theta;
        const double reach = (r - D) * (r - D) - r * r * std::cos(theta) * std::cos(theta);
        const double chord_side = reach > 0.0 ? 2.0 * std::sqrt(reach) / L : 0.0;
        return 0.5 * (arc_side + chord_side);
    };
    double lo = 0.0;
    double hi = sagitta;
    for (int it = 0; it < 100; ++it) (above(0.5 * (lo + hi)) > 0.01 ? lo : hi) = 0.5 * (lo + hi);
    // The ΣΛ stroke ends 0.135 % of its arc short of the target, which shifts the arc side a little.
    CHECK(dev.p99 == Approx(lo).epsilon(2e-3));
    CHECK(dev.p99 < dev.max);

    // Through reconstruct(): a straight two-point stroke reconstructs straight, ending 0.135 % of its
    // length short (the lognormal's asymptotic end, which the default key-point threshold accepts)...
    Trace trace;
    trace.strokes.push_back({});
    trace.strokes[0].points = {TracePoint{{0, 0}}, TracePoint{{L, 0}}};
    const ReconstructionResult result = reconstruct(trace);
    CHECK(result.max_deviation == Approx(0.00135 * L).epsilon(0.01));
    CHECK(result.gestures[0].max_deviation == result.max_deviation);
    CHECK(result.tolerance_met);
    // ...and a tolerance below that moves the last target until the end lands within it.
    ReconstructOptions tight;
    tight.tolerance = 1e-4 * L;
    const ReconstructionResult refined = reconstruct(trace, tight);
    CHECK(refined.tolerance_met);
    CHECK(refined.max_deviation <= 1e-4 * L);
}

TEST_CASE("the deviation is reported in the trace's units and tolerance 0 changes nothing", "[reconstruct][tolerance]") {
    const Trace trace = read_drawing_file((kData / "gml" / "temptTag-2010_6_7_14_52_1.gml").string());
    const ReconstructionResult plain = reconstruct(trace);
    ReconstructOptions zero;
    zero.tolerance = 0.0;
    zero.tolerance_rounds = 1;  // the tolerance knobs do nothing while the tolerance is 0
    zero.tolerance_stroke_factor = 100.0;
    zero.tolerance_dt_max = 2.0;
    const ReconstructionResult again = reconstruct(trace, zero);
    CHECK(same_plan(plain.plan, again.plan));
    CHECK(plain.snr_t_db == again.snr_t_db);
    CHECK(plain.added_strokes == 0);
    CHECK(plain.tolerance_met);
    CHECK(plain.max_deviation > 0.0);
    CHECK(plain.p99_deviation <= plain.max_deviation);
    CHECK(plain.initial_max_deviation == plain.max_deviation);

    // Scaling the drawing scales the deviation (it is in the drawing's units, not normalised).
    Trace big = trace;
    for (TraceStroke& s : big.strokes)
        for (TracePoint& p : s.points) p.position = 8.0 * p.position;
    const ReconstructionResult scaled = reconstruct(big);
    CHECK(scaled.max_deviation == Approx(8.0 * plain.max_deviation).epsilon(0.05));

    ReconstructOptions bad;
    bad.tolerance = -1.0;
    CHECK_THROWS_WITH(reconstruct(trace, bad), Catch::Matchers::Contains("'tolerance'"));
}

namespace {

std::vector<fs::path> tolerance_inputs() {
    std::vector<fs::path> files;
    for (const auto& e : fs::directory_iterator(kData / "gml"))
        if (e.path().extension() == ".gml" || e.path().extension() == ".json") files.push_back(e.path());
    std::sort(files.begin(), files.end());
    for (const char* letter : {"jules/A.gml", "jules/S.gml", "max/B.gml", "max/R.gml"}) files.push_back(kData / "handwriting" / letter);
    return files;
}

/// Reconstructs every input without and with a tolerance of `fraction` × its bounding-box diagonal,
/// prints one line each, checks what must always hold; returns how many met the tolerance.
std::size_t refine_all(const std::vector<fs::path>& files, double fraction, std::size_t& tested) {
    std::size_t met = 0;
    tested = 0;
    for (const fs::path& file : files) {
        INFO(file.string());
        Trace trace;
        try {
            trace = read_drawing_file(file.string());
        } catch (const InputError&) {
            continue;  // the deliberately empty tag (checked in test_reconstruct_data.cpp)
        }
        const double diag = diagonal_of(trace);
        const ReconstructionResult before = reconstruct(trace);
        ReconstructOptions o;
        o.tolerance = fraction * diag;
        const auto t0 = std::chrono::steady_clock::now();
        const ReconstructionResult after = reconstruct(trace, o);
        const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        ++tested;
        std::printf("[reconstruct][tolerance] %-32s %5zu pts  max %6.3f%% -> %6.3f%%  p99 %6.3f%% -> %6.3f%%  strokes %4zu -> %4zu"
                    "  SNR %5.1f -> %5.1f dB  %5.2f s%s\n",
                    file.filename().string().c_str(), input_points(trace), 100.0 * before.max_deviation / diag,
                    100.0 * after.max_deviation / diag, 100.0 * before.p99_deviation / diag, 100.0 * after.p99_deviation / diag,
                    before.strokes, after.strokes, before.snr_t_db, after.snr_t_db, seconds, after.tolerance_met ? "" : "  NOT MET");
        CHECK(after.initial_max_deviation == before.max_deviation);
        CHECK(after.max_deviation <= before.max_deviation);
        CHECK(after.tolerance_met == (after.max_deviation <= o.tolerance));
        CHECK(after.snr_t_db >= before.snr_t_db - 0.5);
        CHECK(after.strokes == before.strokes + after.added_strokes);
        REQUIRE_NOTHROW(validate(after.plan));
        if (after.tolerance_met) ++met;
    }
    std::printf("[reconstruct][tolerance] %zu of %zu drawings within %.2f %% of their diagonal\n", met, tested, 100.0 * fraction);
    return met;
}

}  // namespace

TEST_CASE("tags and letters refined to 0.5 % of their diagonal", "[reconstruct][tolerance][data]") {
    const std::vector<fs::path> files = tolerance_inputs();
    std::size_t tested = 0;
    const std::size_t met = refine_all(files, 0.005, tested);
    CHECK(tested == files.size() - 1);
    CHECK(met == tested);
}

// Tighter tolerances, for the record (not run by default): build/tests/test_planner "[.tolerance-survey]"
TEST_CASE("tolerance survey at 0.2 % and 0.1 % of the diagonal", "[.tolerance-survey]") {
    const std::vector<fs::path> files = tolerance_inputs();
    for (const double fraction : {0.002, 0.001}) {
        std::size_t tested = 0;
        refine_all(files, fraction, tested);
    }
}

TEST_CASE("a tag of more than 10k points refines within seconds", "[reconstruct][tolerance][speed]") {
    // One long scribble (a few hundred ΣΛ strokes) plus a grid of shorter gestures, sampled at 200 Hz,
    // with hand jitter: about 17k input points.
    std::mt19937_64 rng(3);
    Plan plan;
    Gesture scribble;
    scribble.targets.push_back({0, 0});
    double heading = 0.0;
    for (int i = 0; i < 160; ++i) {
        heading += test::uniform(rng, -2.4, 2.4);
        const double len = test::uniform(rng, 10.0, 60.0);
        const Vec2 next = scribble.targets.back() + Vec2{len * std::cos(heading), len * std::sin(heading)};
        scribble.targets.push_back({std::clamp(next.x, -300.0, 300.0), std::clamp(next.y, -200.0, 200.0)});
        scribble.strokes.push_back({i == 0 ? 0.0 : test::uniform(rng, 0.3, 0.9), test::uniform(rng, -1.0, 1.0),
                                    kDefaultStrokeDuration, kDefaultAsymmetry});
    }
    plan.gestures.push_back(scribble);
    for (std::uint64_t seed = 0; seed < 24; ++seed) {
        Gesture g = test::random_plan(seed).gestures.front();
        const Vec2 offset{-300.0 + 120.0 * static_cast<double>(seed % 6), 260.0 + 120.0 * static_cast<double>(seed / 6)};
        for (Vec2& v : g.targets) v = 0.4 * v + offset;
        plan.gestures.push_back(g);
    }
    Trace trace = trace_from_plan(plan, 200.0);
    for (TraceStroke& s : trace.strokes)
        for (TracePoint& p : s.points) p.position += Vec2{test::uniform(rng, -0.05, 0.05), test::uniform(rng, -0.05, 0.05)};
    const std::size_t points = input_points(trace);
    CHECK(points > 9000);
    const double diag = diagonal_of(trace);
    const auto t0 = std::chrono::steady_clock::now();
    const ReconstructionResult before = reconstruct(trace);
    const auto t1 = std::chrono::steady_clock::now();
    ReconstructOptions o;
    o.tolerance = 0.001 * diag;
    const ReconstructionResult after = reconstruct(trace, o);
    const auto t2 = std::chrono::steady_clock::now();
    const double plain_s = std::chrono::duration<double>(t1 - t0).count();
    const double refined_s = std::chrono::duration<double>(t2 - t1).count();
    std::printf("[reconstruct][tolerance] 10k-point tag: %zu pts, max %.3f%% -> %.3f%% of the diagonal, strokes %zu -> %zu, "
                "%.2f s plain, %.2f s with tolerance 0.1%%%s\n",
                points, 100.0 * before.max_deviation / diag, 100.0 * after.max_deviation / diag, before.strokes, after.strokes,
                plain_s, refined_s, after.tolerance_met ? "" : " (NOT MET)");
    CHECK(after.max_deviation <= before.max_deviation);
    CHECK(refined_s < 10.0);  // "a few seconds" on the shared 2-core machine, with room for load
}
