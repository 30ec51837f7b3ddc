#include <catch2/catch.hpp>

#include <cmath>
#include <functional>
#include <numbers>
#include <sstream>
#include <string>

#include "ductus/planner/drawing_io.hpp"
#include "ductus/planner/errors.hpp"

using namespace ductus;
using Catch::Matchers::Contains;

namespace {

constexpr double kTol = 0.05;

// A 100 × 100 mm page whose user unit is 1 mm: output (x, 100 − y).
std::string page(const std::string& body) {
    return "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"100mm\" height=\"100mm\" viewBox=\"0 0 100 100\">" + body +
           "</svg>";
}

Trace svg(const std::string& text) { return read_drawing(text, "t.svg", DrawingFormat::Svg); }
Trace path(const std::string& d) { return svg(page("<path d=\"" + d + "\"/>")); }

std::string error_of(const std::string& text) {
    try {
        (void)svg(text);
    } catch (const InputError& e) {
        return e.what();
    }
    return "no error";
}

Vec2 out(double x, double y) { return {x, 100.0 - y}; }

void check_points(const TraceStroke& s, std::initializer_list<Vec2> expected) {
    REQUIRE(s.points.size() == expected.size());
    std::size_t i = 0;
    for (Vec2 e : expected) {
        CAPTURE(i);
        CHECK(s.points[i].position.x == Approx(e.x).margin(1e-9));
        CHECK(s.points[i].position.y == Approx(e.y).margin(1e-9));
        ++i;
    }
}

/// The largest distance from the polyline (vertices and points along its segments) to the curve
/// `c(t)`, t ∈ [0, 1] (in SVG user coordinates, compared in output coordinates), and the largest
/// distance of a vertex from the curve.
struct Deviation {
    double along = 0.0;
    double vertex = 0.0;
};
Deviation deviation(const TraceStroke& s, const std::function<Vec2(double)>& c) {
    std::vector<Vec2> dense;
    const int n = 20000;
    for (int i = 0; i <= n; ++i) {
        const Vec2 p = c(static_cast<double>(i) / n);
        dense.push_back(out(p.x, p.y));
    }
    auto dist = [&](Vec2 q) {
        double best = 1e300;
        for (Vec2 d : dense) best = std::min(best, distance(d, q));
        return best;
    };
    Deviation dev;
    for (std::size_t i = 0; i < s.points.size(); ++i) {
        dev.vertex = std::max(dev.vertex, dist(s.points[i].position));
        if (i == 0) continue;
        for (int k = 1; k < 4; ++k) {
            const double t = k / 4.0;
            dev.along = std::max(dev.along, dist(s.points[i - 1].position * (1 - t) + s.points[i].position * t));
        }
    }
    return dev;
}

Vec2 cubic(Vec2 p0, Vec2 p1, Vec2 p2, Vec2 p3, double t) {
    const double u = 1 - t;
    return u * u * u * p0 + 3 * u * u * t * p1 + 3 * u * t * t * p2 + t * t * t * p3;
}
Vec2 quad(Vec2 p0, Vec2 p1, Vec2 p2, double t) {
    const double u = 1 - t;
    return u * u * p0 + 2 * u * t * p1 + t * t * p2;
}

}  // namespace

TEST_CASE("SVG lines: M L H V Z absolute and relative, implicit repeats", "[drawing][svg]") {
    const Trace a = path("M10 10 L20 10 H30 V20 l-5 5 h-5 v-5 Z");
    REQUIRE(a.strokes.size() == 1);
    check_points(a.strokes[0], {out(10, 10), out(20, 10), out(30, 10), out(30, 20), out(25, 25), out(20, 25), out(20, 20),
                                out(10, 10)});
    // Implicit lineto after moveto, compact number syntax, relative moveto at the start.
    check_points(path("M0,0 10,0 10-10").strokes[0], {out(0, 0), out(10, 0), out(10, -10)});
    check_points(path("m5 5 5 0 0 5").strokes[0], {out(5, 5), out(10, 5), out(10, 10)});
    check_points(path("M.5.5L1.5.5").strokes[0], {out(0.5, 0.5), out(1.5, 0.5)});
    check_points(path("M0 0H1 2 3").strokes[0], {out(0, 0), out(1, 0), out(2, 0), out(3, 0)});
    check_points(path("M1e1 0l1E1,0").strokes[0], {out(10, 0), out(20, 0)});
    // Subpaths are strokes; drawing after Z starts from the subpath start; a lone moveto is dropped.
    const Trace b = path("M0 0 L10 0 Z l0 10 M50 50 M60 60 L70 70 m1 1 l1 1");
    REQUIRE(b.strokes.size() == 4);
    check_points(b.strokes[1], {out(0, 0), out(0, 10)});
    check_points(b.strokes[2], {out(60, 60), out(70, 70)});
    check_points(b.strokes[3], {out(71, 71), out(72, 72)});
}

TEST_CASE("SVG cubic and quadratic Béziers, with smooth reflections, stay within tolerance", "[drawing][svg]") {
    struct Case {
        const char* d;
        std::function<Vec2(double)> curve;
    };
    const Vec2 o{0, 0}, c1{0, 30}, c2{30, 30}, e{30, 0};
    const auto c_abs = [&](double t) { return cubic(o, c1, c2, e, t); };
    // S reflects the previous second control point: (2·30 − 30, 2·0 − 30) = (30, −30).
    const auto s_part = [&](double t) { return cubic(e, {30, -30}, {60, -30}, {60, 0}, t); };
    // T reflects the previous control (15, 30) about (30, 0): (45, −30).
    const auto q_part = [&](double t) { return quad(o, {15, 30}, e, t); };
    const auto t_part = [&](double t) { return quad(e, {45, -30}, {60, 0}, t); };
    for (const Case& k : {Case{"M0 0 C0 30 30 30 30 0", c_abs}, Case{"M0 0 c0 30 30 30 30 0", c_abs},
                          Case{"M0 0 Q15 30 30 0", q_part}, Case{"M0 0 q15 30 30 0", q_part}}) {
        CAPTURE(k.d);
        const Trace t = path(k.d);
        REQUIRE(t.strokes.size() == 1);
        const auto dev = deviation(t.strokes[0], k.curve);
        CHECK(dev.vertex < 5e-3);  // vertices lie on the curve (to the dense sampling's resolution)
        CHECK(dev.along <= kTol * 1.01);
        CHECK(t.strokes[0].points.size() > 5);
        CHECK(t.strokes[0].points.back().position.x == Approx(30));
    }
    for (const char* d : {"M0 0 C0 30 30 30 30 0 S60 -30 60 0", "M0 0 C0 30 30 30 30 0 s30 -30 30 0"}) {
        CAPTURE(d);
        const Trace t = path(d);
        // Split the polyline at the join (x = 30, y_out = 100) and check each half.
        const auto& pts = t.strokes[0].points;
        std::size_t join = 0;
        for (std::size_t i = 0; i < pts.size(); ++i)
            if (std::abs(pts[i].position.x - 30) < 1e-12 && std::abs(pts[i].position.y - 100) < 1e-12) join = i;
        REQUIRE(join > 0);
        TraceStroke first, second;
        first.points.assign(pts.begin(), pts.begin() + static_cast<std::ptrdiff_t>(join) + 1);
        second.points.assign(pts.begin() + static_cast<std::ptrdiff_t>(join), pts.end());
        CHECK(deviation(first, c_abs).along <= kTol * 1.01);
        CHECK(deviation(second, s_part).along <= kTol * 1.01);
        CHECK(deviation(second, s_part).vertex < 5e-3);
    }
    for (const char* d : {"M0 0 Q15 30 30 0 T60 0", "M0 0 q15 30 30 0 t30 0"}) {
        CAPTURE(d);
        const Trace tr = path(d);
        const auto& pts = tr.strokes[0].points;
        std::size_t join = 0;
        for (std::size_t i = 0; i < pts.size(); ++i)
            if (std::abs(pts[i].position.x - 30) < 1e-12) join = i;
        TraceStroke second;
        second.points.assign(pts.begin() + static_cast<std::ptrdiff_t>(join), pts.end());
        CHECK(deviation(second, t_part).vertex < 5e-3);
        CHECK(deviation(second, t_part).along <= kTol * 1.01);
    }
    // S and T without a preceding C/Q use the current point as the first control point.
    const Trace s_trace = path("M0 0 S30 30 30 0");
    const auto& s_alone = s_trace.strokes[0];
    CHECK(deviation(s_alone, [](double t) { return cubic({0, 0}, {0, 0}, {30, 30}, {30, 0}, t); }).vertex < 5e-3);
    const Trace t_trace = path("M0 0 T30 0");
    const auto& t_alone = t_trace.strokes[0];
    check_points(t_alone, {out(0, 0), out(30, 0)});
    // A tighter tolerance gives more points.
    DrawingReadOptions fine;
    fine.svg_tolerance_mm = 0.005;
    const Trace t_fine = read_drawing(page("<path d='M0 0 C0 30 30 30 30 0'/>"), "f.svg", DrawingFormat::Svg, fine);
    CHECK(t_fine.strokes[0].points.size() > 2 * path("M0 0 C0 30 30 30 30 0").strokes[0].points.size());
    CHECK(deviation(t_fine.strokes[0], c_abs).along <= 0.005 * 1.05);
}

TEST_CASE("SVG arcs: endpoint to centre conversion, flags, radii correction, rotation", "[drawing][svg]") {
    auto on_circle = [](const TraceStroke& s, Vec2 centre_svg, double r) {
        const Vec2 c = out(centre_svg.x, centre_svg.y);
        double vertex = 0.0, along = 0.0;
        for (std::size_t i = 0; i < s.points.size(); ++i) {
            vertex = std::max(vertex, std::abs(distance(s.points[i].position, c) - r));
            if (i > 0) along = std::max(along, std::abs(distance((s.points[i - 1].position + s.points[i].position) * 0.5, c) - r));
        }
        CHECK(vertex < 1e-9);
        CHECK(along <= kTol);
        CHECK(along > 0.0);
    };
    auto max_y = [](const TraceStroke& s) {
        double m = -1e300;
        for (const auto& p : s.points) m = std::max(m, p.position.y);
        return m;
    };
    auto min_y = [](const TraceStroke& s) {
        double m = 1e300;
        for (const auto& p : s.points) m = std::min(m, p.position.y);
        return m;
    };
    // Half circle centre (50, 50), r 50; sweep 1 goes clockwise on screen, over the top (SVG y = 0).
    const Trace top_trace = path("M0 50 A50 50 0 0 1 100 50");
    const auto& top = top_trace.strokes[0];
    on_circle(top, {50, 50}, 50);
    CHECK(max_y(top) == Approx(100).margin(kTol));
    CHECK(top.points.back().position.x == Approx(100.0));
    // Relative, sweep 0: under the bottom (SVG y = 100, output y = 0). The large-arc flag is moot
    // for a half circle.
    const Trace bottom_trace = path("M0 50 a50 50 0 1 0 100 0");
    const auto& bottom = bottom_trace.strokes[0];
    on_circle(bottom, {50, 50}, 50);
    CHECK(min_y(bottom) == Approx(0).margin(kTol));
    // Quarter arcs: small vs large arc between (50,0) and (100,50) on r = 50.
    const Trace small_trace = path("M50 0 A50 50 0 0 1 100 50");
    const auto& small = small_trace.strokes[0];
    on_circle(small, {50, 50}, 50);
    const Trace large_trace = path("M50 0 A50 50 0 1 0 100 50");
    const auto& large = large_trace.strokes[0];
    on_circle(large, {50, 50}, 50);
    CHECK(large.points.size() > 2 * small.points.size());
    const Trace other_centre_trace = path("M50 0 A50 50 0 1 1 100 50");
    const auto& other_centre = other_centre_trace.strokes[0];
    on_circle(other_centre, {100, 0}, 50);
    // Radii too small are scaled up to just fit: a half circle of r = 5 around (5, 0).
    const Trace tiny_trace = path("M0 0 A1 1 0 0 1 10 0");
    const auto& tiny = tiny_trace.strokes[0];
    on_circle(tiny, {5, 0}, 5);
    // Zero radius is a straight line; an arc to the current point draws nothing.
    check_points(path("M0 0 A0 5 0 0 1 10 0").strokes[0], {out(0, 0), out(10, 0)});
    check_points(path("M0 0 L1 0 A5 5 0 0 1 1 0").strokes[0], {out(0, 0), out(1, 0)});
    // Rotated ellipse (rx 20, ry 10, 30°) through its two vertices at ±rx along the axis.
    const double phi = 30.0 * std::numbers::pi / 180.0;
    const Vec2 c{50, 50};
    const Vec2 ax{20 * std::cos(phi), 20 * std::sin(phi)};
    std::ostringstream os;
    os.precision(17);
    os << "M" << c.x - ax.x << " " << c.y - ax.y << " A20 10 30 0 1 " << c.x + ax.x << " " << c.y + ax.y;
    const std::string d = os.str();
    const Trace ell_trace = path(d);
    const auto& ell = ell_trace.strokes[0];
    for (const auto& p : ell.points) {
        const Vec2 q = Vec2{p.position.x, 100 - p.position.y} - c;
        const double u = (std::cos(phi) * q.x + std::sin(phi) * q.y) / 20;
        const double v = (-std::sin(phi) * q.x + std::cos(phi) * q.y) / 10;
        CHECK(u * u + v * v == Approx(1.0).margin(1e-5));
    }
    CHECK(ell.points.size() > 10);
}

TEST_CASE("SVG transforms nest: translate, scale, rotate about a centre, skews, matrix", "[drawing][svg]") {
    const Trace t = svg(page(R"~(<g transform="translate(10,20)"><g transform="scale(2)"><path d="M1 1 L2 2"/></g></g>
        <path transform="rotate(90 50 50)" d="M60 50 L70 50"/>
        <path transform="skewX(45)" d="M0 10 L0 20"/>
        <path transform="skewY(45)" d="M10 0 L20 0"/>
        <path transform="matrix(1,2,3,4,5,6)" d="M1 1 L0 0"/>
        <path transform="translate(5) scale(2,3)" d="M1 1 L2 2"/>
        <g transform="rotate(-90)"><line x1="0" y1="10" x2="0" y2="20" transform="translate(1 0)"/></g>)~"));
    REQUIRE(t.strokes.size() == 7);
    check_points(t.strokes[0], {out(12, 22), out(14, 24)});
    check_points(t.strokes[1], {out(50, 60), out(50, 70)});
    check_points(t.strokes[2], {out(10, 10), out(20, 20)});
    check_points(t.strokes[3], {out(10, 10), out(20, 20)});
    check_points(t.strokes[4], {out(9, 12), out(5, 6)});
    check_points(t.strokes[5], {out(7, 3), out(9, 6)});
    // rotate(−90) maps (x, y) → (y, −x): (1, 10) → (10, −1), (1, 20) → (20, −1).
    check_points(t.strokes[6], {out(10, -1), out(20, -1)});
    // A transformed circle is flattened in output space: a scale(10) small circle keeps the tolerance.
    const Trace c = svg(page(R"~(<circle transform="scale(10)" cx="5" cy="5" r="4"/>)~"));
    const Vec2 centre = out(50, 50);
    for (std::size_t i = 1; i < c.strokes[0].points.size(); ++i) {
        const Vec2 m = (c.strokes[0].points[i - 1].position + c.strokes[0].points[i].position) * 0.5;
        CHECK(40.0 - distance(m, centre) <= kTol);
    }
}

TEST_CASE("SVG units and viewBox map to millimetres, y upward from the page bottom", "[drawing][svg]") {
    // 2 in × 1 in showing 200 × 100 user units: 1 unit = 0.254 mm.
    const Trace a = svg(R"~(<svg width="2in" height="1in" viewBox="0 0 200 100"><path d="M100 50 L200 100"/></svg>)~");
    check_points(a.strokes[0], {{25.4, 12.7}, {50.8, 0}});
    // No viewBox: user units are CSS px (96 per inch).
    const Trace b = svg(R"~(<svg width="96px" height="96"><path d="M96 0 L0 96"/></svg>)~");
    check_points(b.strokes[0], {{25.4, 25.4}, {0, 0}});
    const Trace c = svg(R"~(<svg width="72pt" height="2.54cm" viewBox="10 10 1 1"><path d="M10 10 L11 11"/></svg>)~");
    check_points(c.strokes[0], {{0, 25.4}, {25.4, 0}});
    // viewBox only: its size in px.
    const Trace d = svg(R"~(<svg viewBox="0 0 96 48"><path d="M96 0 L0 48"/></svg>)~");
    check_points(d.strokes[0], {{25.4, 12.7}, {0, 0}});
    // preserveAspectRatio: the default centres (xMidYMid meet); none stretches; xMinYMax slice.
    const Trace e = svg(R"~(<svg width="200mm" height="100mm" viewBox="0 0 100 100"><path d="M0 0 L100 100"/></svg>)~");
    check_points(e.strokes[0], {{50, 100}, {150, 0}});
    const Trace f = svg(R"~(<svg width="200mm" height="100mm" viewBox="0 0 100 100" preserveAspectRatio="none"><path d="M0 0 L100 100"/></svg>)~");
    check_points(f.strokes[0], {{0, 100}, {200, 0}});
    const Trace g = svg(R"~(<svg width="200mm" height="100mm" viewBox="0 0 100 100" preserveAspectRatio="xMinYMax slice"><path d="M0 0 L100 100"/></svg>)~");
    check_points(g.strokes[0], {{0, 200}, {200, 0}});  // scale 2, bottom-aligned: overflows the top
    // Lengths with units and percentages on shapes.
    const Trace h = svg(page(R"~(<line x1="1cm" y1="10%" x2="0.5in" y2="50"/>)~"));
    check_points(h.strokes[0], {out(10 * 96 / 25.4, 10), out(48, 50)});
    // A nested svg establishes a new viewport.
    const Trace i = svg(page(R"~(<svg x="10" y="10" width="20" height="20" viewBox="0 0 2 2"><path d="M1 1 L2 2"/></svg>)~"));
    check_points(i.strokes[0], {out(20, 20), out(30, 30)});
}

TEST_CASE("SVG basic shapes", "[drawing][svg]") {
    const Trace t = svg(page(R"~(<rect x="10" y="10" width="20" height="10"/><line x1="1" y1="2" x2="3" y2="4"/>
        <polyline points="0,0 10,0 10,10"/><polygon points="0 0, 10 0 5 5"/><rect width="0" height="5"/>
        <circle cx="50" cy="50" r="10"/><ellipse cx="50" cy="50" rx="20" ry="10"/>
        <rect x="0" y="0" width="40" height="20" rx="5"/>)~"));
    REQUIRE(t.strokes.size() == 7);
    check_points(t.strokes[0], {out(10, 10), out(30, 10), out(30, 20), out(10, 20), out(10, 10)});
    check_points(t.strokes[1], {out(1, 2), out(3, 4)});
    check_points(t.strokes[2], {out(0, 0), out(10, 0), out(10, 10)});
    check_points(t.strokes[3], {out(0, 0), out(10, 0), out(5, 5), out(0, 0)});
    // Circle: starts and ends at the rightmost point, every vertex on the circle.
    const auto& circle = t.strokes[4].points;
    CHECK(circle.front().position.x == Approx(60));
    CHECK(distance(circle.front().position, circle.back().position) < 1e-9);
    for (const auto& p : circle) CHECK(distance(p.position, out(50, 50)) == Approx(10).margin(1e-9));
    for (const auto& p : t.strokes[5].points) {
        const Vec2 q = p.position - out(50, 50);
        CHECK(q.x * q.x / 400 + q.y * q.y / 100 == Approx(1.0).margin(1e-9));
    }
    // Rounded rect (ry defaults to rx): the corners are quarter circles of r = 5.
    const auto& rr = t.strokes[6].points;
    CHECK(rr.front().position.x == Approx(5));
    double max_corner_err = 0.0;
    for (const auto& p : rr) {
        const Vec2 s{p.position.x, 100 - p.position.y};
        if (s.x < 5 && s.y < 5) max_corner_err = std::max(max_corner_err, std::abs(distance(s, {5, 5}) - 5));
        CHECK(s.x >= -1e-9);
        CHECK(s.x <= 40 + 1e-9);
        CHECK(s.y >= -1e-9);
        CHECK(s.y <= 20 + 1e-9);
    }
    CHECK(max_corner_err < 1e-9);
}

TEST_CASE("SVG hidden content is ignored, use instantiates definitions", "[drawing][svg]") {
    const Trace t = svg(page(R"~(<defs><path id="p" d="M0 0 L1 0"/></defs>
        <title>t</title><text x="5" y="5">hello</text>
        <path d="M0 0 L5 5" display="none"/>
        <g style="display: none"><path d="M0 0 L5 5"/></g>
        <g visibility="hidden"><path d="M0 0 L6 6"/><path visibility="visible" d="M0 0 L7 7"/></g>
        <clipPath id="c"><rect width="10" height="10"/></clipPath>
        <symbol id="s"><line x1="0" y1="0" x2="0" y2="1"/></symbol>
        <use href="#p" x="10" y="20"/>
        <use xlink:href="#s" transform="translate(30,0)"/>)~"));
    REQUIRE(t.strokes.size() == 3);
    check_points(t.strokes[0], {out(0, 0), out(7, 7)});
    check_points(t.strokes[1], {out(10, 20), out(11, 20)});
    check_points(t.strokes[2], {out(30, 0), out(30, 1)});
    CHECK_THAT(error_of(page(R"~(<use href="#nothing"/>)~")), Contains("#nothing"));
    CHECK_THAT(error_of(page(R"~(<g id="a"><use href="#a"/></g>)~")), Contains("cycle"));
    CHECK_THAT(error_of(page("<defs><path d='M0 0 L1 1'/></defs>")), Contains("no strokes"));
}

TEST_CASE("malformed SVG names the element and the character offset", "[drawing][svg][errors]") {
    CHECK_THAT(error_of(page("<path d=\"M10 10 L20 x\"/>")),
               Contains("t.svg") && Contains("/svg/path[1]") && Contains("offset 11") && Contains("'x'"));
    CHECK_THAT(error_of(page("<g/><g><path d='M0 0'/><path id='q' d='L1 1'/></g>")),
               Contains("/svg/g[2]/path[2]") && Contains("id 'q'") && Contains("moveto"));
    CHECK_THAT(error_of(page("<path d='M0 0 K1 1'/>")), Contains("offset 5") && Contains("unknown path command 'K'"));
    CHECK_THAT(error_of(page("<path d='M0 0 A1 1 0 2 1 5 5'/>")), Contains("offset 12") && Contains("flag"));
    CHECK_THAT(error_of(page("<path d='M0 0 L1'/>")), Contains("offset 7") && Contains("end of the data"));
    CHECK_THAT(error_of(page("<path d='M0 0 Z 1 1'/>")), Contains("offset 7"));
    CHECK_THAT(error_of(page("<path d='M0 0 L1e400 0'/>")), Contains("out of range"));
    CHECK_THAT(error_of(page("<path d='M0 0 L1e308 0'/>")), Contains("out of range"));
    CHECK_THAT(error_of(page("<path transform='scale(1e300)' d='M0 0 C1e10 0 0 0 5 5'/>")), Contains("out of range"));
    DrawingReadOptions limited;
    limited.max_points = 1000;
    CHECK_THROWS_WITH(read_drawing(page("<path d='M0 0 A1e8 1e8 0 0 1 1e8 1e8'/>"), "arc.svg", DrawingFormat::Svg, limited),
                      Contains("arc.svg") && Contains("offset 5") && Contains("point limit"));
    CHECK_THAT(error_of(page("<polyline points='0 0 1'/>")), Contains("polyline[1]") && Contains("odd"));
    CHECK_THAT(error_of(page("<polyline points='0 0 1 q'/>")), Contains("attribute points at offset 6"));
    CHECK_THAT(error_of(page("<path transform='rotate(1,2)' d='M0 0 L1 1'/>")), Contains("attribute transform") && Contains("rotate"));
    CHECK_THAT(error_of(page("<path transform='spin(1)' d='M0 0 L1 1'/>")), Contains("unknown transform"));
    CHECK_THAT(error_of(page("<circle r='5em'/>")), Contains("circle[1]") && Contains("unit 'em'"));
    CHECK_THAT(error_of(page("<circle r='-1'/>")), Contains("negative"));
    CHECK_THAT(error_of(page("<rect width='abc' height='1'/>")), Contains("width") && Contains("'abc'"));
    CHECK_THAT(error_of("<svg viewBox='0 0 0 1'><path d='M0 0 L1 1'/></svg>"), Contains("viewBox"));
    CHECK_THAT(error_of("<svg width='1mm' height='1mm'>\n<path d='M0 0 L1 1'/>\n</svg"),
               Contains("t.svg") && Contains("line 3") && Contains("XML"));
    CHECK_THAT(error_of("<html/>"), Contains("<svg>"));
    CHECK_THAT(error_of(page("")), Contains("no strokes"));
    CHECK_THAT(error_of("<svg width='1mm' height='1mm'>\n<path d='M0 0 L1 nan'/>\n</svg>"),
               Contains("line 2") && Contains("offset 8"));
}

TEST_CASE("a million-point SVG path loads within the limits", "[drawing][svg]") {
    std::string d = "M0 0";
    d.reserve(12'000'000);
    for (int i = 1; i < 1'000'000; ++i) {
        d += " L";
        d += std::to_string(i % 1000);
        d += ' ';
        d += std::to_string(i / 1000);
    }
    const Trace t = svg(page("<path d=\"" + d + "\"/>"));
    CHECK(point_count(t) == 1'000'000);
    DrawingReadOptions small;
    small.max_points = 999'999;
    CHECK_THROWS_WITH(read_drawing(page("<path d=\"" + d + "\"/>"), "big.svg", DrawingFormat::Svg, small),
                      Contains("big.svg") && Contains("point limit"));
}
