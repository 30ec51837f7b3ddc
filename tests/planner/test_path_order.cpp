// Path optimisation: joining strokes that continue one another, nearest-first order with reversal.
#include <catch2/catch.hpp>

#include <algorithm>
#include <random>

#include "ductus/planner/path_order.hpp"

using namespace ductus;

namespace {

Trace from_lines(const std::vector<std::vector<Vec2>>& lines) {
    Trace t;
    for (const auto& l : lines) {
        TraceStroke s;
        for (Vec2 p : l) s.points.push_back({p});
        t.strokes.push_back(std::move(s));
    }
    return t;
}

std::vector<Vec2> points_of(const TraceStroke& s) {
    std::vector<Vec2> out;
    for (const auto& p : s.points) out.push_back(p.position);
    return out;
}

}  // namespace

TEST_CASE("a chain of two-point paths is joined into one stroke, and only where it continues", "[path_order]") {
    // Woolf-like: one line stored as many two-point paths, then a separate one.
    std::vector<std::vector<Vec2>> lines;
    for (int i = 0; i < 50; ++i) lines.push_back({{1.0 * i, 0.5 * (i % 2)}, {1.0 * (i + 1), 0.5 * ((i + 1) % 2)}});
    lines.push_back({{10, 10}, {20, 10}});
    PathOrderStats st;
    const Trace joined = join_adjoining(from_lines(lines), 1e-6, &st);
    REQUIRE(joined.strokes.size() == 2);
    CHECK(st.strokes_in == 51);
    CHECK(st.strokes_out == 2);
    const auto first = points_of(joined.strokes[0]);
    REQUIRE(first.size() == 51);  // the shared points once each
    for (int i = 0; i <= 50; ++i) CHECK(first[static_cast<std::size_t>(i)] == Vec2{1.0 * i, 0.5 * (i % 2)});
    // A gap wider than allowed keeps the pen lift.
    const Trace apart = join_adjoining(from_lines({{{0, 0}, {1, 0}}, {{1.01, 0}, {2, 0}}}), 0.001);
    CHECK(apart.strokes.size() == 2);
}

TEST_CASE("nearest-first order with reversal never travels further and keeps every stroke", "[path_order]") {
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> u(0.0, 200.0);
    for (int trial = 0; trial < 10; ++trial) {
        std::vector<std::vector<Vec2>> lines;
        for (int i = 0; i < 300; ++i) lines.push_back({{u(rng), u(rng)}, {u(rng), u(rng)}, {u(rng), u(rng)}});
        const Trace in = from_lines(lines);
        PathOrderStats st;
        const Trace out = order_paths(in, {0, 0}, 1e-9, &st);
        CHECK(st.travel_after <= st.travel_before);
        CHECK(st.travel_after == Approx(travel_length(out, {0, 0})));
        CHECK(st.travel_after < 0.5 * st.travel_before);  // random order is far from nearest-first
        REQUIRE(out.strokes.size() == lines.size());
        // Every input stroke appears once, forwards or reversed.
        std::vector<bool> seen(lines.size(), false);
        for (const TraceStroke& s : out.strokes) {
            auto p = points_of(s);
            bool matched = false;
            for (std::size_t i = 0; i < lines.size() && !matched; ++i) {
                if (seen[i]) continue;
                auto r = lines[i];
                if (p == r) matched = true;
                std::reverse(r.begin(), r.end());
                if (p == r) matched = true;
                if (matched) seen[i] = true;
            }
            CHECK(matched);
        }
    }
}

TEST_CASE("order_paths keeps a file already in a good order", "[path_order]") {
    // Left to right along a row: greedy from the origin would do the same or worse; never worse.
    std::vector<std::vector<Vec2>> lines;
    for (int i = 0; i < 20; ++i) lines.push_back({{10.0 * i, 0}, {10.0 * i + 5, 0}});
    PathOrderStats st;
    const Trace out = order_paths(from_lines(lines), {0, 0}, 1e-9, &st);
    CHECK(st.travel_after <= st.travel_before);
    CHECK(out.strokes.size() == 20);
}
