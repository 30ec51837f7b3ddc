// Layout on the work area (fit, scale, centre, margins, rotation, none) and gesture ordering.
#include <catch2/catch.hpp>

#include <numbers>

#include "ductus/motion/compile.hpp"
#include "ductus/motion/firmware_model.hpp"
#include "motion_test_support.hpp"

using namespace ductus;
using namespace ductus::motion;

namespace {

struct Bounds {
    Vec2 lo{1e300, 1e300}, hi{-1e300, -1e300};
    void add(Vec2 p) {
        lo = {std::min(lo.x, p.x), std::min(lo.y, p.y)};
        hi = {std::max(hi.x, p.x), std::max(hi.y, p.y)};
    }
};

Bounds bounds(const std::vector<PlacedGesture>& gs) {
    Bounds b;
    for (const auto& g : gs)
        for (const Sample& s : g.samples) b.add(s.position);
    return b;
}

Trajectory line_gesture(Vec2 a, Vec2 b, std::uint32_t segment, double t0) {
    Trajectory t;
    for (int i = 0; i <= 50; ++i) t.samples.push_back({t0 + i * 0.01, a + (i / 50.0) * (b - a), true, (b - a) / 0.5, segment});
    return t;
}

}  // namespace

TEST_CASE("fit page fills the work area minus the margins, centred, keeping the aspect", "[motion][layout]") {
    const MachineProfile m = preset("grbl-servo");
    const Trajectory t = sample_plan(test::example_plan(), 500.0);
    LayoutOptions o;
    o.margin_mm = 20.0;
    const auto gs = layout(t, m, o);
    const Bounds b = bounds(gs);
    const double aw = m.work_area.width() - 40, ah = m.work_area.height() - 40;
    const double w = b.hi.x - b.lo.x, h = b.hi.y - b.lo.y;
    CHECK((std::abs(w - aw) < 1e-9 || std::abs(h - ah) < 1e-9));
    CHECK(w <= aw + 1e-9);
    CHECK(h <= ah + 1e-9);
    CHECK(0.5 * (b.lo.x + b.hi.x) == Approx(0.5 * (m.work_area.min.x + m.work_area.max.x)));
    CHECK(0.5 * (b.lo.y + b.hi.y) == Approx(0.5 * (m.work_area.min.y + m.work_area.max.y)));
    // the same scale applies to the velocities, and each gesture's clock starts at 0
    Bounds in;
    for (const Sample& s : t.samples) in.add(s.position);
    const double scale = w / (in.hi.x - in.lo.x);
    CHECK(norm(gs[0].samples[40].velocity) == Approx(scale * norm(t.samples[40].velocity)));
    for (const auto& g : gs) CHECK(g.samples.front().t == 0.0);
}

TEST_CASE("fixed scale, rotation and fit none", "[motion][layout]") {
    const MachineProfile m = preset("grbl-servo");
    const Trajectory t = line_gesture({10, 20}, {30, 20}, 0, 5.0);
    LayoutOptions none;
    none.fit = Fit::none;
    const auto kept = layout(t, m, none);
    REQUIRE(kept.size() == 1);
    CHECK(kept[0].samples.front().position == Vec2{10, 20});
    CHECK(kept[0].samples.back().position == Vec2{30, 20});
    CHECK(kept[0].samples.back().t == Approx(0.5));
    LayoutOptions rot = none;
    rot.rotation_deg = 90;
    const auto turned = layout(t, m, rot);
    CHECK(turned[0].samples.front().position.x == Approx(-20));
    CHECK(turned[0].samples.front().position.y == Approx(10));
    LayoutOptions scaled;
    scaled.scale = 2.0;
    const auto big = layout(t, m, scaled);
    CHECK(distance(big[0].samples.front().position, big[0].samples.back().position) == Approx(40));
}

TEST_CASE("ordering shortens pen-up travel and keeps every gesture's direction", "[motion][layout]") {
    const MachineProfile m = preset("grbl-servo");
    Trajectory t;
    // far, near, far, near: in input order the pen zig-zags across the bed
    const std::vector<std::pair<Vec2, Vec2>> lines{{{250, 180}, {260, 180}}, {{20, 20}, {30, 20}},
                                                   {{240, 170}, {250, 160}}, {{30, 30}, {20, 40}}};
    for (std::uint32_t i = 0; i < lines.size(); ++i) {
        const Trajectory g = line_gesture(lines[i].first, lines[i].second, i, i * 1.0);
        t.samples.insert(t.samples.end(), g.samples.begin(), g.samples.end());
    }
    CompileOptions o;
    o.layout.fit = Fit::none;
    ProgramReport plain, ordered;
    compile(t, m, OutputFormat::gcode, o, &plain);
    o.layout.reorder = true;
    compile(t, m, OutputFormat::gcode, o, &ordered);
    CHECK(ordered.pen_up_mm < 0.7 * plain.pen_up_mm);
    CHECK(ordered.pen_down_mm == Approx(plain.pen_down_mm));

    auto gs = layout(t, m, o.layout);
    order_gestures(gs, m.home);
    std::vector<std::uint32_t> order;
    for (const auto& g : gs) order.push_back(g.source);
    CHECK(order == std::vector<std::uint32_t>{1, 3, 2, 0});
    for (const auto& g : gs) {
        CHECK(g.samples.front().position == lines[g.source].first);  // never reversed
        CHECK(g.samples.back().position == lines[g.source].second);
    }
}

TEST_CASE("pen lift and lower take their settle times", "[motion][layout]") {
    const MachineProfile m = preset("grbl-servo");
    CompileOptions o;
    o.layout.fit = Fit::none;
    const Program p = compile(line_gesture({50, 50}, {60, 50}, 0, 0.0), m, OutputFormat::gcode, o, nullptr);
    double down = 0, up = 0;
    for (const Command& c : p.commands) {
        if (c.kind == CommandKind::pen_down) down += c.duration_s;
        if (c.kind == CommandKind::pen_up) up += c.duration_s;
    }
    // As GRBL runs G4: in 50 ms steps rounded up, plus its ≈ 1 ms, and it starts moving ≈ 12 ms
    // later (the profile's dwell settings).
    CHECK(down == Approx(firmware_dwell_s(m.gcode, m.pen.lower_s)));
    CHECK(up == Approx(2 * firmware_dwell_s(m.gcode, m.pen.lift_s)));  // once at the start, once after the gesture
    CHECK(firmware_dwell_s(m.gcode, m.pen.lower_s) == Approx(0.151 + 0.012));
    CHECK(firmware_dwell_s(m.gcode, m.pen.lower_s, false) == Approx(0.151));  // after another dwell
}
