// The dry run's fidelity measures, accumulated as the samples stream by, against the measures taken
// the plain way (every 1 kHz sample held and resampled on the grid, every planned segment searched);
// and the dry run holding none of the log: its memory follows the program's lines, not its duration.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <string>
#include <unordered_map>
#include <vector>

#include "ductus/motion/compile.hpp"
#include "ductus/planner/plan_json.hpp"
#include "ductus/planner/trajectory.hpp"
#include "ductus/sim/dry_run.hpp"
#include "ductus/sim/fidelity.hpp"
#include "ductus/sim/loopback.hpp"
#include "ductus/sim/sim_ebb.hpp"
#include "ductus/sim/sim_grbl.hpp"
#include "support/run_command.hpp"

using namespace ductus;

namespace {

// v(t) of a held trajectory by linear interpolation between its samples, 0 outside.
double speed_at(const Trajectory& tr, double t) {
    const auto& s = tr.samples;
    if (s.empty() || t < s.front().t || t > s.back().t) return 0.0;
    const auto it = std::lower_bound(s.begin(), s.end(), t, [](const Sample& a, double x) { return a.t < x; });
    if (it == s.begin()) return norm(it->velocity);
    const Sample& a = *(it - 1);
    const Sample& b = *it;
    const double w = b.t > a.t ? (t - a.t) / (b.t - a.t) : 0.0;
    return norm(a.velocity) + (norm(b.velocity) - norm(a.velocity)) * w;
}

// The measures as they were taken before streaming: everything held, brute force.
sim::Fidelity reference_fidelity(const Trajectory& planned, const Trajectory& executed, double grid_hz) {
    sim::Fidelity f;
    f.planned_duration_s = planned.end_time() - planned.start_time();
    f.duration_s = executed.end_time() - executed.start_time();
    f.duration_ratio = f.duration_s / f.planned_duration_s;
    double num = 0.0, den = 0.0;
    for (const double t : time_grid(std::min(planned.start_time(), executed.start_time()),
                                    std::max(planned.end_time(), executed.end_time()), grid_hz)) {
        const double a = speed_at(planned, t), b = speed_at(executed, t);
        num += (b - a) * (b - a);
        den += a * a;
    }
    f.speed_error = std::sqrt(num / den);
    const double k = f.duration_ratio;
    num = den = 0.0;
    for (const double t : time_grid(planned.start_time(), planned.end_time(), grid_hz)) {
        const double a = speed_at(planned, t);
        const double b = k * speed_at(executed, executed.start_time() + k * (t - planned.start_time()));
        num += (b - a) * (b - a);
        den += a * a;
    }
    f.shape_error = std::sqrt(num / den);
    std::vector<std::pair<Vec2, Vec2>> segs;
    const auto& ps = planned.samples;
    for (std::size_t i = 1; i < ps.size(); ++i)
        if (ps[i].pen_down && ps[i - 1].pen_down && ps[i].segment == ps[i - 1].segment)
            segs.emplace_back(ps[i - 1].position, ps[i].position);
    // Nearest segment through a grid of 1 mm cells holding every segment in its bounding box: the
    // 3 × 3 cells around a point hold every segment within 1 mm of it; beyond that, all of them.
    auto key = [](long long cx, long long cy) { return (cx << 32) ^ (cy & 0xffffffffLL); };
    auto cell = [](double v) { return static_cast<long long>(std::floor(v)); };
    std::unordered_map<long long, std::vector<std::size_t>> grid;
    for (std::size_t i = 0; i < segs.size(); ++i) {
        const auto& [a, b] = segs[i];
        for (long long cx = cell(std::min(a.x, b.x)); cx <= cell(std::max(a.x, b.x)); ++cx)
            for (long long cy = cell(std::min(a.y, b.y)); cy <= cell(std::max(a.y, b.y)); ++cy) grid[key(cx, cy)].push_back(i);
    }
    double sum2 = 0.0;
    std::size_t count = 0;
    for (const Sample& s : executed.samples) {
        if (!s.pen_down) continue;
        double best = 1e300;
        for (long long dx = -1; dx <= 1; ++dx)
            for (long long dy = -1; dy <= 1; ++dy) {
                const auto it = grid.find(key(cell(s.position.x) + dx, cell(s.position.y) + dy));
                if (it == grid.end()) continue;
                for (const std::size_t i : it->second) best = std::min(best, segment_distance(s.position, segs[i].first, segs[i].second));
            }
        if (best > 1.0)
            for (const auto& [a, b] : segs) best = std::min(best, segment_distance(s.position, a, b));
        f.path_deviation_mm = std::max(f.path_deviation_mm, best);
        sum2 += best * best;
        ++count;
    }
    f.path_deviation_rms_mm = std::sqrt(sum2 / static_cast<double>(count));
    return f;
}

// The raw log on the program clock, as the dry run reads it: from the program's start, each
// sample's direction from its neighbours.
Trajectory executed_from_log(const std::vector<sim::LogSample>& s, double t0) {
    Trajectory tr;
    std::uint32_t segment = 0;
    bool prev_pen = false;
    for (std::size_t i = 0; i < s.size(); ++i) {
        if (s[i].t < t0 - 1e-9) continue;
        const std::size_t a = i > 0 ? i - 1 : i, b = i + 1 < s.size() ? i + 1 : i;
        const Vec2 d{s[b].x - s[a].x, s[b].y - s[a].y};
        const Vec2 dir = norm(d) > 0.0 ? d / norm(d) : Vec2{};
        if (s[i].pen && !prev_pen) ++segment;
        prev_pen = s[i].pen;
        tr.samples.push_back({s[i].t - t0, {s[i].x, s[i].y}, s[i].pen, dir * s[i].speed, segment});
    }
    return tr;
}

void check_same(const sim::Fidelity& got, const sim::Fidelity& want) {
    CHECK(got.duration_s == Approx(want.duration_s).margin(1e-9));
    CHECK(got.planned_duration_s == Approx(want.planned_duration_s).margin(1e-9));
    CHECK(got.duration_ratio == Approx(want.duration_ratio).margin(1e-9));
    CHECK(got.speed_error == Approx(want.speed_error).margin(1e-6));
    CHECK(got.shape_error == Approx(want.shape_error).margin(1e-6));
    CHECK(got.path_deviation_mm == Approx(want.path_deviation_mm).margin(1e-5));
    CHECK(got.path_deviation_rms_mm == Approx(want.path_deviation_rms_mm).margin(1e-5));
}

struct Compiled {
    motion::MachineProfile machine;
    std::string text;
};

Compiled compile_loops(const std::string& machine) {
    const Plan plan = parse_plan(test::slurp(std::string(DUCTUS_SOURCE_DATA_DIR) + "/examples/loops.plan.json"), "loops");
    Compiled c;
    c.machine = motion::preset(machine);
    c.text = motion::compile(sample_plan(plan, 1000.0), c.machine, motion::native_format(c.machine), {}).text();
    return c;
}

}  // namespace

TEST_CASE("the streamed fidelity measures equal the ones taken on the whole held log", "[sim][fidelity]") {
    for (const char* machine : {"grbl-servo", "axidraw"}) {
        INFO(machine);
        const Compiled c = compile_loops(machine);
        const auto kind = c.machine.dialect == motion::Dialect::ebb ? sim::ProgramKind::ebb : sim::ProgramKind::gcode;
        std::vector<sim::LogSample> log;
        Trajectory planned;
        sim::DryRunOptions o;
        o.on_log_sample = [&](const sim::LogSample& s) { log.push_back(s); };
        o.on_planned_sample = [&](const Sample& s) { planned.samples.push_back(s); };
        const sim::DryRunResult r = sim::dry_run(c.text, kind, c.machine, o);
        REQUIRE(r.errors == 0);
        REQUIRE(log.size() == r.log_samples);
        REQUIRE(r.fidelity.path_deviation_mm > 0.0);
        REQUIRE(r.fidelity.speed_error > 0.0);
        const Trajectory executed = executed_from_log(log, r.start_s);
        check_same(r.fidelity, reference_fidelity(planned, executed, 1000.0));
        // compare() on held trajectories goes the same way.
        check_same(sim::compare(planned, executed, 1000.0), r.fidelity);
        // The reduced traces are a small part of the samples.
        CHECK(r.planned.speed().samples() == planned.samples.size());
        INFO("planned speed vertices " << r.planned.speed().vertices().size() << " of " << planned.samples.size());
        CHECK(r.planned.speed().vertices().size() < planned.samples.size() / 2);
        CHECK(r.executed.speed().samples() == executed.samples.size());
    }
}

TEST_CASE("a speed trace keeps only the samples linear interpolation needs, within its tolerance", "[sim][fidelity]") {
    // Trapezoids with a little noise, a step (two samples at one time) and a pen change.
    struct In {
        double t, v;
        bool pen;
    };
    std::vector<In> in;
    for (int i = 0; i <= 3000; ++i) {
        const double t = i * 1e-3;
        double v = std::min({t * 100.0, 50.0, (3.0 - t) * 100.0});
        if (i > 1500 && i < 1600) v += 1e-7 * std::sin(i);
        in.push_back({t, v, i < 2000});
        if (i == 1200) in.push_back({t, 20.0, true});
    }
    sim::SpeedTrace trace(1e-6);
    for (const auto& s : in) trace.add(s.t, s.v, s.pen);
    trace.finish();
    CHECK(trace.samples() == in.size());
    CHECK(trace.vertices().size() < 20);
    // The pen goes up at the sample of t = 2 s, which is kept with the one before it.
    for (std::size_t i = 0; i < trace.vertices().size(); ++i) CHECK(trace.pen(i) == (trace.vertices()[i].t < 2.0 - 1e-9));
    sim::SpeedTrace::Cursor at(trace);
    for (std::size_t i = 0; i < in.size(); ++i) {
        if (i > 0 && in[i].t == in[i - 1].t) continue;  // a step: either side
        INFO("sample " << i);
        CHECK(std::abs(at.at(in[i].t) - in[i].v) <= 1e-6 + 1e-12);
    }
}

TEST_CASE("a path trace drops only points within its tolerance of the kept polyline", "[sim][fidelity]") {
    // A square spiral sampled finely, with sub-tolerance jitter and a dwell, then a second run.
    std::vector<Vec2> pts;
    Vec2 p{0.0, 0.0};
    const Vec2 dirs[] = {{1, 0}, {0, 1}, {-1, 0}, {0, -1}};
    for (int leg = 0; leg < 12; ++leg)
        for (int k = 0; k < 200; ++k) {
            p = p + dirs[leg % 4] * (0.01 * (12 - leg));
            pts.push_back(p + Vec2{2e-7 * std::sin(k), 2e-7 * std::cos(3 * k)});
            if (leg == 5 && k == 100)
                for (int d = 0; d < 50; ++d) pts.push_back(pts.back());
        }
    sim::PathTrace trace(1e-6);
    for (std::size_t i = 0; i < pts.size(); ++i) trace.add(pts[i], i == 0);
    trace.add({50, 50}, true);
    trace.add({51, 50}, false);
    trace.finish();
    REQUIRE(trace.runs() == 2);
    CHECK(trace.run(0).size() < 30);
    CHECK(trace.run(0).front() == pts.front());
    CHECK(trace.run(0).back() == pts.back());
    CHECK(trace.run(1).size() == 2);
    const auto kept = trace.run(0);
    for (std::size_t i = 0; i < pts.size(); ++i) {
        double best = 1e300;
        for (std::size_t k = 1; k < kept.size(); ++k)
            best = std::min(best, segment_distance(pts[i], kept[k - 1], kept[k]));
        INFO("point " << i);
        CHECK(best <= 1e-6 + 1e-12);
    }
}

TEST_CASE("a long dry run holds no log: its memory follows the program's lines, not its duration", "[sim][fidelity]") {
    // Slow moves in a handful of lines: tens of thousands of log samples at 1 kHz.
    SECTION("G-code") {
        const motion::MachineProfile m = motion::preset("grbl-servo");
        const std::string program = "G21 G90\nG0 X10 Y10\nM3 S1000\nG4 P0.2\nG1 X40 Y10 F180\nG1 X40 Y40\nG1 X10 Y40\n"
                                    "G1 X10 Y10\nM5\nG4 P0.2\nG0 X0 Y0\n";
        sim::DryRunOptions o;
        o.keep_executed_paths = true;
        const sim::DryRunResult r = sim::dry_run(program, sim::ProgramKind::gcode, m, o);
        REQUIRE(r.errors == 0);
        CHECK(r.log_samples > 40000);
        CHECK(r.fidelity.duration_ratio == Approx(1.0).epsilon(0.01));
        CHECK(r.fidelity.path_deviation_mm < 0.01);
        // What the dry run keeps of both sides: a few vertices per line.
        CHECK(r.planned.speed().vertices().size() < 100);
        CHECK(r.executed.speed().vertices().size() < 100);
        CHECK(r.planned.paths().points() < 20);
        CHECK(r.executed.paths().points() < 20);
    }
    SECTION("EBB") {
        const motion::MachineProfile m = motion::preset("axidraw");
        std::string program = "EM,1,1\nSP,0,200\n";
        for (int i = 0; i < 6; ++i) program += std::string("SM,10000,") + (i % 2 ? "-800" : "800") + ",400\n";
        program += "SP,1,200\n";
        sim::DryRunOptions o;
        o.keep_executed_paths = true;
        const sim::DryRunResult r = sim::dry_run(program, sim::ProgramKind::ebb, m, o);
        REQUIRE(r.errors == 0);
        CHECK(r.log_samples > 60000);
        CHECK(r.fidelity.duration_ratio == Approx(1.0).epsilon(0.01));
        CHECK(r.planned.speed().vertices().size() < 100);
        CHECK(r.executed.speed().vertices().size() < 100);
        CHECK(r.executed.paths().points() < 20);
    }
    SECTION("a simulator with a log sink holds no samples") {
        std::size_t seen = 0;
        sim::SimGrblOptions go;
        go.log_sink = [&](const sim::LogSample&) { ++seen; };
        sim::SimGrbl grbl(go);
        grbl.advance_to(2.0);
        CHECK(seen >= 2000);
        CHECK(grbl.log().samples.empty());
        sim::SimEbbOptions eo;
        eo.log_sink = [&](const sim::LogSample&) { ++seen; };
        sim::SimEbb ebb(eo);
        ebb.advance_to(2.0);
        CHECK(seen >= 4000);
        CHECK(ebb.log().samples.empty());
        CHECK(ebb.step_log().empty());
    }
}
