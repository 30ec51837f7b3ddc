// Exact geometry with ΣΛ timing: the path is kept point for point, the speed follows bells that rest at corners.
#include <catch2/catch.hpp>

#include <cmath>
#include <random>

#include "ductus/planner/errors.hpp"
#include "ductus/planner/path_timing.hpp"

using namespace ductus;

namespace {

double distance_to_polyline(Vec2 p, const std::vector<Vec2>& l) {
    double best = 1e300;
    for (std::size_t i = 1; i < l.size(); ++i) {
        const Vec2 d = l[i] - l[i - 1];
        const double f = std::clamp(dot(p - l[i - 1], d) / dot(d, d), 0.0, 1.0);
        best = std::min(best, distance(p, l[i - 1] + f * d));
    }
    return best;
}

Trace polyline_trace(std::vector<std::vector<Vec2>> lines) {
    Trace t;
    for (auto& l : lines) {
        TraceStroke s;
        for (Vec2 p : l) s.points.push_back({p});
        t.strokes.push_back(std::move(s));
    }
    return t;
}

}  // namespace

TEST_CASE("the speed bell rests at both ends and has unit area", "[path_timing]") {
    const SpeedBell b(0.1);
    CHECK(b.speed(0.0) == 0.0);
    CHECK(b.speed(1.0) == 0.0);
    CHECK(b.progress(1.0) == 1.0);
    double area = 0.0;
    const int n = 20000;
    for (int i = 0; i < n; ++i) area += b.speed((i + 0.5) / n) / n;
    CHECK(area == Approx(1.0).margin(1e-4));
    for (double u : {0.05, 0.2, 0.5, 0.8, 0.97}) CHECK(b.time_at(b.progress(u)) == Approx(u).margin(1e-6));
    // A lognormal leans forward: the peak comes before the middle.
    double peak_u = 0.0, peak = 0.0;
    for (int i = 0; i < 1000; ++i)
        if (b.speed(i / 1000.0) > peak) {
            peak = b.speed(i / 1000.0);
            peak_u = i / 1000.0;
        }
    CHECK(peak_u < 0.5);
    CHECK(peak == Approx(b.peak_speed()).epsilon(1e-3));
}

TEST_CASE("time_path keeps every vertex and stays on the path", "[path_timing]") {
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> coord(0.0, 100.0);
    for (int trial = 0; trial < 20; ++trial) {
        std::vector<std::vector<Vec2>> lines(3);
        for (auto& l : lines)
            for (int i = 0; i < 2 + trial % 9; ++i) l.push_back({coord(rng), coord(rng)});
        PathTimingOptions o;
        o.peak_speed = 60.0;
        o.acceleration = 800.0;
        PathTimingStats st;
        const Trajectory t = time_path(polyline_trace(lines), o, &st);
        CHECK(st.strokes == 3);
        REQUIRE(!t.samples.empty());
        for (std::size_t i = 1; i < t.samples.size(); ++i) CHECK(t.samples[i].t > t.samples[i - 1].t);
        for (const Sample& s : t.samples) {
            REQUIRE(s.segment < 3);
            CHECK(distance_to_polyline(s.position, lines[s.segment]) < 1e-9);
            CHECK(norm(s.velocity) <= o.peak_speed * 1.001);
        }
        // Every input vertex is a sample, in order.
        for (std::uint32_t g = 0; g < 3; ++g) {
            std::size_t next = 0;
            for (const Sample& s : t.samples)
                if (s.segment == g && next < lines[g].size() && s.position == lines[g][next]) ++next;
            CHECK(next == lines[g].size());
        }
    }
}

TEST_CASE("corners are passed no faster than the junction model allows, gentle turns flow", "[path_timing]") {
    // A square (four right-angle corners) and a 64-gon circle of radius 30 (5.6° turns).
    std::vector<Vec2> square{{0, 0}, {40, 0}, {40, 40}, {0, 40}, {0, 0}};
    std::vector<Vec2> circle;
    for (int i = 0; i <= 64; ++i) circle.push_back({100 + 30 * std::cos(i * 2 * M_PI / 64), 30 * std::sin(i * 2 * M_PI / 64)});
    PathTimingOptions o;
    o.peak_speed = 80.0;
    o.acceleration = 750.0;
    PathTimingStats st;
    const Trajectory t = time_path(polyline_trace({square, circle}), o, &st);
    CHECK(st.bells >= 5);   // one per side of the square; the circle's bells where its vertices would slow one long bell
    CHECK(st.corners == 0); // the bells overlap through the square's corners: the pen never rests
    // GRBL's junction speed for a right angle: v² = a·δ·sin(45°)/(1 − sin(45°)).
    const double s45 = std::sqrt(0.5);
    const double v_corner = std::sqrt(o.acceleration * o.junction_deviation * s45 / (1.0 - s45));
    int corners_seen = 0;
    for (const Sample& s : t.samples) {
        if (s.segment != 0) continue;
        for (std::size_t c = 1; c + 1 < square.size(); ++c)
            if (s.position == square[c]) {
                ++corners_seen;
                CHECK(norm(s.velocity) <= v_corner * 1.001);
                CHECK(norm(s.velocity) > 0.5 * v_corner);  // and not needlessly slower
            }
    }
    CHECK(corners_seen == 3);
    // A corner with no speed to spare (a reversal) is a rest.
    const Trajectory back = time_path(polyline_trace({{{0, 0}, {10, 0}, {0, 0}}}), o, &st);
    CHECK(st.corners == 1);
    for (const Sample& s : back.samples)
        if (s.position == Vec2{10, 0}) CHECK(norm(s.velocity) < 1e-6);
    // The circle flows: its speed at the half-way vertex is high.
    double mid_speed = 0.0;
    for (const Sample& s : t.samples)
        if (s.segment == 1 && distance(s.position, circle[32]) < 1e-9) mid_speed = norm(s.velocity);
    CHECK(mid_speed > 0.3 * o.peak_speed);
}

TEST_CASE("a fine polyline of a small circle is drawn no faster than its radius allows", "[path_timing]") {
    // 256 vertices on a 3 mm circle turn 1.4° each: the junction model alone would grant each one
    // √(8aδ)/φ ≈ 250 mm/s, but the pen going round at v needs v²/R of acceleration.
    const double radius = 3.0;
    std::vector<Vec2> circle;
    for (int i = 0; i <= 256; ++i) circle.push_back({radius * std::cos(i * 2 * M_PI / 256), radius * std::sin(i * 2 * M_PI / 256)});
    PathTimingOptions o;
    o.peak_speed = 200.0;
    o.acceleration = 1000.0;
    o.junction_deviation = 0.05;
    const Trajectory t = time_path(polyline_trace({circle}), o);
    double fastest = 0.0;
    for (const Sample& s : t.samples) fastest = std::max(fastest, norm(s.velocity));
    const double round_limit = std::sqrt(o.acceleration * radius);
    CHECK(fastest <= round_limit * 1.01);
    CHECK(fastest >= round_limit * 0.8);  // and close to it: the bells are not needlessly slow
}

TEST_CASE("short pieces between corners flow: many bells overlap, each corner within its speed", "[path_timing]") {
    // A zig-zag of 1 mm legs turning 40° each way: every vertex is a corner, each alone a short
    // bell; overlapping, the pen keeps moving at about the corners' speed instead of resting at each.
    std::vector<Vec2> zigzag{{0, 0}};
    const double turn = 40.0 * M_PI / 180.0;
    for (int i = 0; i < 60; ++i) {
        const double heading = (i % 2 == 0 ? 0.5 : -0.5) * turn;
        zigzag.push_back(zigzag.back() + Vec2{std::cos(heading), std::sin(heading)});
    }
    PathTimingOptions o;
    o.peak_speed = 150.0;
    o.acceleration = 1000.0;
    o.junction_deviation = 0.05;
    PathTimingStats st;
    const Trajectory t = time_path(polyline_trace({zigzag}), o, &st);
    CHECK(st.corners == 0);
    CHECK(st.bells >= 30);
    // The junction speed of a 40° turn (and the circle through both legs' halves).
    const double s_half = std::cos(turn / 2.0);  // sin(θ/2), θ = 180° − 40°
    const double v_junction = std::min(std::sqrt(o.acceleration * o.junction_deviation * s_half / (1.0 - s_half)),
                                       std::sqrt(o.acceleration * 0.5 * 1.0 * s_half / std::sin(turn / 2.0)));
    std::size_t corner = 1;
    for (const Sample& s : t.samples)
        if (corner + 1 < zigzag.size() && s.position == zigzag[corner]) {
            CHECK(norm(s.velocity) <= v_junction * 1.001);
            ++corner;
        }
    CHECK(corner == zigzag.size() - 1);
    // Resting at every corner, each 1 mm leg would take a whole bell: √(11.5·L/a) ≈ 0.107 s.
    const double drawing = t.samples.back().t - t.samples.front().t;
    CHECK(drawing < 0.6 * 60 * std::sqrt(11.5 * 1.0 / o.acceleration));
    // The summed bells keep to the acceleration along the path.
    for (std::size_t i = 2; i < t.samples.size(); ++i) {
        const double dt = t.samples[i].t - t.samples[i - 1].t;
        if (dt < 1e-3) continue;
        CHECK(std::abs(norm(t.samples[i].velocity) - norm(t.samples[i - 1].velocity)) / dt <= o.acceleration * 1.05);
    }
}

TEST_CASE("time_path refuses nonsense options and draws dots", "[path_timing]") {
    PathTimingOptions o;
    o.peak_speed = 0.0;
    CHECK_THROWS_AS(time_path(polyline_trace({{{0, 0}, {1, 1}}}), o), InputError);
    const Trajectory dot = time_path(polyline_trace({{{5, 5}}}), PathTimingOptions{});
    REQUIRE(dot.samples.size() == 1);
    CHECK(dot.samples[0].position == Vec2{5, 5});
}

TEST_CASE("time_path_runs gives time_path's samples, one exactly sized run per stroke that draws", "[path_timing]") {
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> coord(0.0, 80.0);
    for (int trial = 0; trial < 10; ++trial) {
        std::vector<std::vector<Vec2>> lines(4);
        for (std::size_t k = 0; k < lines.size(); ++k)
            for (int i = 0; i < (k == 2 ? 1 : 3 + trial % 7); ++i) lines[k].push_back({coord(rng), coord(rng)});  // stroke 2: a dot
        PathTimingOptions o;
        o.peak_speed = 50.0;
        o.acceleration = 600.0;
        o.profile = trial % 3 == 0 ? TimingProfile::constant : TimingProfile::bell;
        Trace trace = polyline_trace(lines);
        trace.strokes.insert(trace.strokes.begin() + 1, TraceStroke{});  // draws nothing: no run
        PathTimingStats whole_stats, runs_stats;
        const Trajectory whole = time_path(trace, o, &whole_stats);
        const std::vector<Trajectory> runs = time_path_runs(trace, o, &runs_stats);
        REQUIRE(runs.size() == 4);
        std::vector<Sample> joined;
        for (const Trajectory& r : runs) {
            REQUIRE(!r.samples.empty());
            CHECK(r.samples.capacity() == r.samples.size());
            for (const Sample& s : r.samples) CHECK(s.segment == r.samples.front().segment);
            joined.insert(joined.end(), r.samples.begin(), r.samples.end());
        }
        CHECK(joined == whole.samples);
        CHECK(runs_stats.drawing_s == whole_stats.drawing_s);
        CHECK(runs_stats.bells == whole_stats.bells);
    }
}

TEST_CASE("the default bell is near-symmetric: the quickest within the acceleration, from rest and in a chain",
          "[path_timing]") {
    // D²·a/L from rest to rest, as computed independently from the ±1.75σ lognormal less its chord.
    CHECK(SpeedBell(PathTimingOptions{}.asymmetry).peak_acceleration() == Approx(5.02).epsilon(0.01));
    CHECK(SpeedBell(0.1).peak_acceleration() == Approx(10.71).epsilon(0.01));
    PathTimingOptions o;
    o.peak_speed = 500.0;  // acceleration binds
    o.acceleration = 1000.0;
    auto duration = [](const Trajectory& t) { return t.samples.back().t - t.samples.front().t; };
    auto peak_accel = [](const Trajectory& t) {
        double worst = 0.0;
        for (std::size_t i = 2; i < t.samples.size(); ++i) {
            const double dt = t.samples[i].t - t.samples[i - 1].t;
            if (dt > 1e-4) worst = std::max(worst, norm(t.samples[i].velocity - t.samples[i - 1].velocity) / dt);
        }
        return worst;
    };
    const Trace line = polyline_trace({{{0, 0}, {10, 0}}});
    const Trajectory symmetric = time_path(line, o);
    CHECK(duration(symmetric) == Approx(std::sqrt(5.02 * 10 / 1000.0)).epsilon(0.01));
    CHECK(peak_accel(symmetric) <= 1000.0 * 1.01);
    PathTimingOptions paper = o;
    paper.asymmetry = 0.1;
    CHECK(duration(time_path(line, paper)) == Approx(std::sqrt(10.71 * 10 / 1000.0)).epsilon(0.01));
    // A chain of 3.5 mm legs turning 54° (a line drawing's typical vertex): the bells overlap at
    // every vertex, and the near-symmetric ones carry the pen at least 20 % faster.
    std::vector<Vec2> zigzag{{0, 0}};
    for (int i = 1; i <= 40; ++i) {
        const double heading = (i % 2 ? 27.0 : -27.0) * M_PI / 180.0;
        zigzag.push_back(zigzag.back() + 3.5 * Vec2{std::cos(heading), std::sin(heading)});
    }
    PathTimingStats st;
    const Trajectory chain = time_path(polyline_trace({zigzag}), o, &st);
    CHECK(st.corners == 0);
    CHECK(duration(chain) < 0.8 * duration(time_path(polyline_trace({zigzag}), paper)));
    for (const Sample& s : chain.samples) CHECK(norm(s.velocity) <= o.peak_speed);
}
