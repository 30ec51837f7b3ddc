// Paper, page frames and placement (motion/page.hpp), and the AxiDraw presets' documented facts.
#include <catch2/catch.hpp>

#include <random>

#include "ductus/motion/machine.hpp"
#include "ductus/motion/page.hpp"
#include "ductus/planner/errors.hpp"

using namespace ductus;
using namespace ductus::motion;
using Catch::Matchers::Contains;

TEST_CASE("paper sizes by name and by dimensions", "[motion][page]") {
    CHECK(parse_paper("A4").width_mm == 210.0);
    CHECK(parse_paper("a4").height_mm == 297.0);
    CHECK(parse_paper("letter").width_mm == Approx(215.9));
    const PaperSize in = parse_paper("11x8.5in");
    CHECK(in.width_mm == Approx(279.4));
    CHECK(in.height_mm == Approx(215.9));
    CHECK(parse_paper("300x218").width_mm == 300.0);
    CHECK(parse_paper("30x20cm").height_mm == 200.0);
    CHECK_THROWS_WITH(parse_paper("a9"), Contains("a4") && Contains("letter") && Contains("WIDTHxHEIGHT"));
    CHECK_THROWS_AS(parse_paper("x"), InputError);
    CHECK_THROWS_AS(parse_paper("-3x4"), InputError);
    CHECK_THROWS_AS(parse_paper("3x4furlong"), InputError);
}

TEST_CASE("alignment words", "[motion][page]") {
    CHECK(parse_alignment("top-left").h == 0.0);
    CHECK(parse_alignment("top-left").v == 0.0);
    CHECK(parse_alignment("bottom-right").v == 1.0);
    CHECK(parse_alignment("centre").h == 0.5);
    CHECK(parse_alignment("center").v == 0.5);
    CHECK_THROWS_AS(parse_alignment("sideways"), InputError);
}

TEST_CASE("AxiDraw presets follow axidraw_conf.py", "[motion][page][machine]") {
    struct Model {
        const char* name;
        double w, h;
    };
    for (const Model& model : {Model{"axidraw", 300, 218}, Model{"axidraw-a3", 430, 297}, Model{"axidraw-xlx", 595, 218},
                               Model{"axidraw-minikit", 160, 101.6}, Model{"axidraw-a2", 594, 432},
                               Model{"axidraw-a1", 864, 594}, Model{"axidraw-b6", 190, 140}}) {
        INFO(model.name);
        const MachineProfile m = preset(model.name);
        CHECK(m.work_area.width() == Approx(model.w));
        CHECK(m.work_area.height() == Approx(model.h));
        CHECK(m.page.y_down);
        CHECK(m.home == Vec2{0, 0});
        CHECK(m.actuators[0].steps_per_unit == 80.0);
        // axicli bounds the pen along its path (8.6979 in/s at 16× microstepping, 40 in/s² pen
        // down); the motors only by the EiBotBoard's 25 kHz step rate at 80 steps/mm.
        CHECK(m.pen_path.velocity == Approx(220.9));
        CHECK(m.pen_path.acceleration == Approx(1016.0));
        // axicli's corners: `cornering` 10, δ = 10/5000 in.
        CHECK(m.pen_path.junction_deviation == Approx(0.002 * 25.4));
        CHECK(m.actuators[0].velocity == Approx(25000.0 / 80.0));
        CHECK(m.travel.acceleration == Approx(1524.0));
        CHECK(m.pen.up == std::round(9855 + 0.60 * (27831 - 9855)));
        CHECK(m.pen.down == std::round(9855 + 0.30 * (27831 - 9855)));
        CHECK(m.pen.lift_s == Approx(0.045 + 0.00269 * 30).margin(1e-3));
    }
    CHECK(ebb_servo_percent(ebb_servo_from_percent(42.0)) == Approx(42.0));
    CHECK(!preset("grbl-servo").page.y_down);
}

TEST_CASE("a pen in percent refuses other pen kinds and out-of-range values", "[motion][page][machine]") {
    std::string j = R"({"name":"x","dialect":"ebb","kinematics":{"kind":"corexy"},"work_area":{"min":[0,0],"max":[100,100]},
      "actuators":[{"name":"m1","velocity":100,"acceleration":1000,"jerk":1e5,"steps_per_unit":80},
                   {"name":"m2","velocity":100,"acceleration":1000,"jerk":1e5,"steps_per_unit":80}],
      "pen":{"kind":"ebb","up_percent":150,"down_percent":30}})";
    CHECK_THROWS_WITH(parse_machine(j, "x.json"), Contains("pen.up_percent") && Contains("0…100"));
}

TEST_CASE("placement maps drawing → page → machine consistently", "[motion][page]") {
    const MachineProfile axidraw = preset("axidraw");
    const MachineProfile grbl = preset("grbl-servo");
    PageOptions o;
    o.fit = Fit::none;
    o.document = PageSize{100, 80};
    const Box2 bounds{{10, 10}, {50, 60}};  // drawing frame: y up from the page's bottom edge
    const Placement a = place_drawing(bounds, axidraw, o, 0.0, false);
    const Placement g = place_drawing(bounds, grbl, o, 0.0, false);
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    for (int i = 0; i < 100; ++i) {
        const Vec2 p{10 + 40 * u(rng), 10 + 50 * u(rng)};
        const Vec2 page = a.to_page.apply(p);
        CHECK(page.x == Approx(p.x));
        CHECK(page.y == Approx(80 - p.y));                  // SVG page coordinates
        CHECK(a.to_machine.apply(p).y == Approx(page.y));    // AxiDraw: y down from the page's top-left
        CHECK(g.to_machine.apply(p).y == Approx(p.y));       // GRBL: Y = page height − y_svg
        CHECK(g.to_page.apply(p).y == Approx(page.y));
    }
    // Fitted: as large as fits the work area inside the margins, centred.
    o.fit = Fit::page;
    o.margin_mm = 10;
    const Placement f = place_drawing(bounds, axidraw, o, 0.0, false);
    CHECK(f.scale == Approx((218.0 - 20.0) / 50.0));
    CHECK(0.5 * (f.drawing_machine.min.x + f.drawing_machine.max.x) == Approx(150.0));
    CHECK(0.5 * (f.drawing_machine.min.y + f.drawing_machine.max.y) == Approx(109.0));
    // Upright in both machines' frames: the drawing's top (largest y) is nearest the page's top edge.
    CHECK(f.to_machine.apply({30, 60}).y < f.to_machine.apply({30, 10}).y);
}

TEST_CASE("a page that fits only turned is turned, samples within the slack are not refused", "[motion][page]") {
    const MachineProfile m = preset("axidraw");  // 300 × 218
    PageOptions o;
    o.fit = Fit::none;
    o.document = PageSize{210, 297};
    const Box2 bounds{{5, 5}, {205, 292}};
    const Placement p = place_drawing(bounds, m, o, 0.0, false);
    CHECK(p.rotated);
    CHECK(p.paper.width_mm == 297.0);
    CHECK(p.drawing_machine.max.x <= 300.0);
    CHECK(p.drawing_machine.max.y <= 218.0);
    REQUIRE(p.notes.size() == 1);
    o.auto_rotate = false;
    CHECK_THROWS_WITH(place_drawing(bounds, m, o, 0.0, false), Contains("does not fit") && Contains("200.0 × 287.0"));
    // A drawing touching the page edge by a hair is within the slack.
    PageOptions edge;
    edge.fit = Fit::none;
    edge.document = PageSize{300, 218};
    CHECK_NOTHROW(place_drawing(Box2{{-0.0016, 0}, {300.0016, 218}}, m, edge, 0.1, false));
    CHECK_THROWS_AS(place_drawing(Box2{{-0.5, 0}, {300, 218}}, m, edge, 0.1, false), InputError);
}
