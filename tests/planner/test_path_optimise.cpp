// optimise_paths: merging over all ends, duplicates, filtering, simplification, order with reloop
// and the improvement pass, checked as properties over seeded random drawings.
#include <catch2/catch.hpp>

#include <algorithm>
#include <random>
#include <string>

#include "ductus/planner/drawing_io.hpp"
#include "ductus/planner/errors.hpp"
#include "ductus/planner/path_optimise.hpp"
#include "ductus/planner/path_order.hpp"

using namespace ductus;

namespace {

using Line = std::vector<Vec2>;

Trace trace_of(const std::vector<Line>& lines, std::uint32_t layer = 0) {
    Trace t;
    for (const Line& l : lines) {
        TraceStroke s;
        s.layer = layer;
        for (const Vec2 p : l) s.points.push_back({p});
        t.strokes.push_back(std::move(s));
    }
    return t;
}

std::vector<std::pair<Vec2, Vec2>> segments_of(const Trace& t) {
    std::vector<std::pair<Vec2, Vec2>> out;
    for (const TraceStroke& s : t.strokes) {
        if (s.points.size() == 1) out.emplace_back(s.points[0].position, s.points[0].position);
        for (std::size_t i = 1; i < s.points.size(); ++i) out.emplace_back(s.points[i - 1].position, s.points[i].position);
    }
    return out;
}

/// The largest distance from a point of `a` (sampled, 9 a segment) to the drawing `b`.
double directed_deviation(const Trace& a, const Trace& b) {
    const auto sb = segments_of(b);
    double worst = 0.0;
    for (const auto& [p, q] : segments_of(a))
        for (int k = 0; k <= 8; ++k) {
            const Vec2 x = p + (k / 8.0) * (q - p);
            double best = std::numeric_limits<double>::infinity();
            for (const auto& [u, v] : sb) best = std::min(best, segment_distance(x, u, v));
            worst = std::max(worst, best);
        }
    return worst;
}

/// Seeded random drawings like real plotter files: polylines cut into pieces that are shuffled
/// and reversed (so they touch end to end, in no particular order), closed loops, free segments,
/// exact, reversed and near duplicates, and a few pieces sharing an end (T-junctions).
Trace random_drawing(unsigned seed, std::size_t polylines, double tol) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> page(0.0, 150.0), step(-4.0, 4.0), unit(0.0, 1.0);
    std::vector<Line> lines;
    for (std::size_t i = 0; i < polylines; ++i) {
        Line l{{page(rng), page(rng)}};
        const int n = 2 + static_cast<int>(unit(rng) * 12);
        for (int k = 0; k < n; ++k) l.push_back(l.back() + Vec2{step(rng), step(rng)});
        if (unit(rng) < 0.2) l.push_back(l.front());  // closed
        // Cut into pieces sharing their cut points.
        std::size_t from = 0;
        while (from + 1 < l.size()) {
            const std::size_t to = std::min(l.size() - 1, from + 1 + static_cast<std::size_t>(unit(rng) * 4));
            Line piece(l.begin() + static_cast<std::ptrdiff_t>(from), l.begin() + static_cast<std::ptrdiff_t>(to) + 1);
            if (unit(rng) < 0.5) std::reverse(piece.begin(), piece.end());
            lines.push_back(std::move(piece));
            from = to;
        }
        if (unit(rng) < 0.1) lines.push_back({l[1], l[1] + Vec2{5, 5}});  // a T off the second vertex
    }
    const std::size_t drawn = lines.size();
    for (std::size_t i = 0; i < drawn / 10; ++i) {
        Line d = lines[static_cast<std::size_t>(unit(rng) * static_cast<double>(drawn))];
        const double kind = unit(rng);
        if (kind < 0.33) std::reverse(d.begin(), d.end());
        else if (kind < 0.66)
            for (Vec2& p : d) p += Vec2{0.4 * tol, -0.3 * tol};  // within the tolerance everywhere
        lines.push_back(std::move(d));
    }
    std::shuffle(lines.begin(), lines.end(), rng);
    return trace_of(lines, 3);
}

std::size_t point_total(const Trace& t) {
    std::size_t n = 0;
    for (const auto& s : t.strokes) n += s.points.size();
    return n;
}

}  // namespace

TEST_CASE("optimise_paths draws every input segment, and nothing else, within the tolerance", "[path_optimise]") {
    for (unsigned seed = 1; seed <= 6; ++seed) {
        PathOptimiseOptions o;
        o.start = {0, 150};
        o.simplify = seed % 2 == 0 ? 0.02 : 0.0;
        const Trace in = random_drawing(seed, 60, o.merge_tolerance);
        PathOptimiseStats st;
        const Trace out = optimise_paths(in, o, &st);
        INFO("seed " << seed);
        const double within = o.merge_tolerance + o.simplify + 1e-9;
        CHECK(directed_deviation(in, out) <= within);
        CHECK(directed_deviation(out, in) <= within);
        CHECK(st.paths_in == st.paths_out + st.merged + st.duplicates + st.filtered);
        CHECK(st.duplicates > 0);
        CHECK(st.paths_out < in.strokes.size() / 3);
        CHECK(st.points_in == point_total(in));
        CHECK(st.points_out == point_total(out));
        for (const TraceStroke& s : out.strokes) CHECK(s.layer == 3);
    }
}

TEST_CASE("optimise_paths never has more pen-downs or pen-up travel than the file order", "[path_optimise]") {
    for (unsigned seed = 10; seed < 22; ++seed) {
        PathOptimiseOptions o;
        o.start = {0, 0};
        o.dedupe = seed % 3 != 0;
        o.reorder = seed % 4 != 1;
        o.reloop = seed % 5 != 2;
        Trace in = random_drawing(seed, 40, o.merge_tolerance);
        if (seed % 2 == 0) {
            // A file already drawn in good order (sorted along x): the optimiser must not lose to it.
            std::sort(in.strokes.begin(), in.strokes.end(), [](const TraceStroke& a, const TraceStroke& b) {
                return a.points.front().position.x < b.points.front().position.x;
            });
        }
        PathOptimiseStats st;
        const Trace out = optimise_paths(in, o, &st);
        INFO("seed " << seed << ", chosen " << st.chosen);
        CHECK(out.strokes.size() <= join_adjoining(in, o.merge_tolerance).strokes.size());
        CHECK(st.travel_after == Approx(travel_length(out, o.start)).margin(1e-9));
        CHECK(st.travel_before == Approx(travel_length(in, o.start)));
        if (st.duplicates == 0) CHECK(st.travel_after <= st.travel_before + 1e-9);
        CHECK(st.travel_after <= 0.5 * st.travel_before);  // shuffled pieces: far from optimal as filed
    }
    // A single file-ordered chain is kept as it is.
    std::vector<Line> chain;
    for (int i = 0; i < 100; ++i) chain.push_back({{1.0 * i, 0}, {1.0 * i + 1, 0}});
    PathOptimiseStats st;
    const Trace out = optimise_paths(trace_of(chain), {}, &st);
    REQUIRE(out.strokes.size() == 1);
    CHECK(out.strokes[0].points.size() == 101);
    CHECK(st.reversed == 0);
    CHECK(st.travel_after == 0.0);
}

TEST_CASE("a line cut into shuffled, reversed pieces becomes one stroke, T-junctions are deterministic", "[path_optimise]") {
    std::mt19937 rng(5);
    std::vector<Line> pieces;
    for (int i = 0; i < 2000; ++i) pieces.push_back({{0.1 * i, std::sin(0.01 * i)}, {0.1 * (i + 1), std::sin(0.01 * (i + 1))}});
    for (Line& p : pieces)
        if (rng() % 2) std::reverse(p.begin(), p.end());
    std::shuffle(pieces.begin(), pieces.end(), rng);
    PathOptimiseStats st;
    const Trace out = optimise_paths(trace_of(pieces), {}, &st);
    CHECK(out.strokes.size() == 1);
    CHECK(st.merged == 1999);
    CHECK(join_adjoining(trace_of(pieces), 0.05).strokes.size() > 1000);

    // A star: 9 spokes meeting at the centre join in pairs, the odd one stays alone; the same input
    // gives the same strokes every time.
    std::vector<Line> star;
    for (int k = 0; k < 9; ++k) star.push_back({{0, 0}, {10 * std::cos(0.7 * k), 10 * std::sin(0.7 * k)}});
    const Trace a = optimise_paths(trace_of(star), {}, &st);
    CHECK(a.strokes.size() == 5);
    for (int run = 0; run < 3; ++run) {
        const Trace b = optimise_paths(trace_of(star), {}, nullptr);
        REQUIRE(b.strokes.size() == a.strokes.size());
        for (std::size_t i = 0; i < a.strokes.size(); ++i) {
            REQUIRE(b.strokes[i].points.size() == a.strokes[i].points.size());
            for (std::size_t k = 0; k < a.strokes[i].points.size(); ++k)
                CHECK(b.strokes[i].points[k].position == a.strokes[i].points[k].position);
        }
    }
}

TEST_CASE("the whole result is deterministic for the same input", "[path_optimise]") {
    const Trace in = random_drawing(77, 300, 0.05);
    PathOptimiseOptions o;
    o.time_budget_s = 60.0;  // the work limit, not the clock, ends the pass
    PathOptimiseStats s1, s2;
    const Trace a = optimise_paths(in, o, &s1);
    const Trace b = optimise_paths(in, o, &s2);
    CHECK_FALSE(s1.budget_exhausted);
    CHECK(s1.improve_moves == s2.improve_moves);
    REQUIRE(a.strokes.size() == b.strokes.size());
    for (std::size_t i = 0; i < a.strokes.size(); ++i) {
        REQUIRE(a.strokes[i].points.size() == b.strokes[i].points.size());
        for (std::size_t k = 0; k < a.strokes[i].points.size(); ++k) CHECK(a.strokes[i].points[k].position == b.strokes[i].points[k].position);
    }
}

TEST_CASE("duplicates are dropped, same or reversed or within the tolerance, near ones outside it are kept", "[path_optimise]") {
    const Line base{{0, 0}, {10, 0}, {10, 10}};
    auto shifted = [](Line l, Vec2 d) {
        for (Vec2& p : l) p += d;
        return l;
    };
    Line reversed = base;
    std::reverse(reversed.begin(), reversed.end());
    PathOptimiseOptions o;
    o.merge = false;  // count pen-downs without joining
    o.merge_tolerance = 0.1;
    PathOptimiseStats st;
    CHECK(optimise_paths(trace_of({base, base}), o, &st).strokes.size() == 1);
    CHECK(st.duplicates == 1);
    CHECK(optimise_paths(trace_of({base, reversed}), o, &st).strokes.size() == 1);
    CHECK(st.duplicates == 1);
    CHECK(optimise_paths(trace_of({base, shifted(base, {0.05, 0.05})}), o, &st).strokes.size() == 1);
    CHECK(st.duplicates == 1);
    // More vertices, same shape: still a duplicate.
    CHECK(optimise_paths(trace_of({base, {{0, 0}, {5, 0}, {10, 0}, {10, 5}, {10, 10}}}), o, &st).strokes.size() == 1);
    // Twice the tolerance away, or the same ends with another middle: kept.
    CHECK(optimise_paths(trace_of({base, shifted(base, {0.2, 0})}), o, &st).strokes.size() == 2);
    CHECK(st.duplicates == 0);
    CHECK(optimise_paths(trace_of({base, {{0, 0}, {10, 0.3}, {10, 10}}}), o, &st).strokes.size() == 2);
    CHECK(optimise_paths(trace_of({base, {{0, 0}, {10, 10}}}), o, &st).strokes.size() == 2);
    o.dedupe = false;
    CHECK(optimise_paths(trace_of({base, base}), o, &st).strokes.size() == 2);
    // A duplicate the drawing passes through is kept: dropping it would lift the pen.
    PathOptimiseOptions joined;
    const Trace retrace = trace_of({{{0, 0}, {5, 0}}, {{5, 0}, {5, 5}}, {{5, 5}, {5, 0}}, {{5, 0}, {9, 0}}});
    const Trace out = optimise_paths(trace_of({{{0, 0}, {5, 0}}, {{5, 0}, {5, 5}}, {{5, 0}, {5, 5}}, {{5, 5}, {5, 0}}, {{5, 0}, {9, 0}}}), joined, &st);
    CHECK(st.duplicates == 1);  // the exact repeat of the second stroke; the way back up is needed
    CHECK(out.strokes.size() == join_adjoining(retrace, joined.merge_tolerance).strokes.size());
}

TEST_CASE("reloop starts a closed path at the vertex nearest the pen", "[path_optimise]") {
    // A square whose file start is its far corner from the pen.
    const Line square{{20, 20}, {10, 20}, {10, 10}, {20, 10}, {20, 20}};
    PathOptimiseOptions o;
    o.start = {0, 0};
    PathOptimiseStats with, without;
    const Trace a = optimise_paths(trace_of({square}), o, &with);
    o.reloop = false;
    optimise_paths(trace_of({square}), o, &without);
    REQUIRE(a.strokes.size() == 1);
    CHECK(a.strokes[0].points.front().position == Vec2{10, 10});
    CHECK(a.strokes[0].points.back().position == Vec2{10, 10});
    CHECK(a.strokes[0].points.size() == 5);
    CHECK(with.reloops == 1);
    CHECK(without.reloops == 0);
    CHECK(with.travel_after == Approx(std::hypot(10, 10)));
    CHECK(with.travel_after < without.travel_after);
    // Between two paths, the loop is entered where it is cheapest to go on.
    const std::vector<Line> between{{{0, 0}, {9, 9}}, square, {{21, 9}, {30, 0}}};
    o.reloop = true;
    const Trace b = optimise_paths(trace_of(between), o, &with);
    o.reloop = false;
    optimise_paths(trace_of(between), o, &without);
    CHECK(b.strokes.size() == 3);
    CHECK(with.reloops == 1);
    CHECK(with.travel_after < without.travel_after - 1.0);
}

TEST_CASE("min_length drops short paths after joining, simplify stays within its distance", "[path_optimise]") {
    PathOptimiseOptions o;
    o.min_length = 1.0;
    PathOptimiseStats st;
    // Ten 0.2-long pieces of one line (2 long joined) survive; a lone 0.5 dash and a dot do not.
    std::vector<Line> lines;
    for (int i = 0; i < 10; ++i) lines.push_back({{0.2 * i, 0}, {0.2 * (i + 1), 0}});
    lines.push_back({{50, 50}, {50.5, 50}});
    lines.push_back({{70, 70}});
    const Trace out = optimise_paths(trace_of(lines), o, &st);
    REQUIRE(out.strokes.size() == 1);
    CHECK(st.filtered == 2);
    CHECK(st.merged == 9);

    std::mt19937 rng(3);
    std::normal_distribution<double> noise(0.0, 0.01);
    Line wobbly;
    for (int i = 0; i <= 2000; ++i) wobbly.push_back({0.05 * i + noise(rng), 10 * std::sin(0.002 * i) + noise(rng)});
    PathOptimiseOptions s;
    s.simplify = 0.05;
    const Trace in = trace_of({wobbly});
    const Trace simple = optimise_paths(in, s, &st);
    REQUIRE(simple.strokes.size() == 1);
    CHECK(st.points_out < st.points_in / 10);
    CHECK(simple.strokes[0].points.front().position == wobbly.front());
    CHECK(simple.strokes[0].points.back().position == wobbly.back());
    CHECK(directed_deviation(in, simple) <= 0.05 + 1e-9);
    CHECK(directed_deviation(simple, in) <= 0.05 + 1e-9);
}

TEST_CASE("the improvement pass shortens greedy order and the result beats plain order_paths", "[path_optimise]") {
    std::mt19937 rng(9);
    std::uniform_real_distribution<double> u(0.0, 200.0), d(-2.0, 2.0);
    std::vector<Line> lines;
    for (int i = 0; i < 3000; ++i) {
        const Vec2 p{u(rng), u(rng)};
        lines.push_back({p, p + Vec2{d(rng), d(rng)}});
    }
    const Trace in = trace_of(lines);
    PathOptimiseOptions o;
    o.time_budget_s = 0.0;
    PathOptimiseStats greedy, improved;
    optimise_paths(in, o, &greedy);
    o.time_budget_s = 30.0;
    optimise_paths(in, o, &improved);
    CHECK(improved.improve_moves > 0);
    CHECK(improved.travel_after < 0.95 * greedy.travel_after);
    PathOrderStats plain;
    order_paths(in, o.start, o.merge_tolerance, &plain);
    CHECK(improved.travel_after < plain.travel_after);
}

TEST_CASE("AxiDraw's Woolf (11,654 two-point paths) becomes a handful of pen-downs", "[path_optimise]") {
    const Trace woolf = read_drawing_file(std::string(DUCTUS_SOURCE_DATA_DIR) + "/reference/svg/axidraw-woolf.svg");
    REQUIRE(woolf.strokes.size() == 11654);
    PathOptimiseOptions o;
    o.start = {0, woolf.page ? woolf.page->height_mm : 0.0};
    PathOptimiseStats st;
    const Trace out = optimise_paths(woolf, o, &st);
    CHECK(out.strokes.size() <= 5);
    CHECK(st.travel_after <= st.travel_before);
    CHECK(out.page == woolf.page);
}

TEST_CASE("optimise_paths refuses bad options and keeps empty input empty", "[path_optimise]") {
    PathOptimiseOptions o;
    o.merge_tolerance = -1.0;
    CHECK_THROWS_AS(optimise_paths(trace_of({{{0, 0}, {1, 1}}}), o), InputError);
    o = {};
    o.time_budget_s = std::numeric_limits<double>::quiet_NaN();
    CHECK_THROWS_WITH(optimise_paths(trace_of({{{0, 0}, {1, 1}}}), o), Catch::Contains("time_budget_s"));
    PathOptimiseStats st;
    Trace empty;
    empty.strokes.resize(2);
    CHECK(optimise_paths(empty, {}, &st).strokes.empty());
    CHECK(st.filtered == 2);
}
