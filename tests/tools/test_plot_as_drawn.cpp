// End-to-end: real plotter SVGs compiled with no layout options land exactly where they are drawn,
// the right way up, decoded by each machine's own conventions (tests/support/plot_decode.hpp), not
// by ductus' simulators.
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "support/plot_decode.hpp"
#include "support/cli_json.hpp"
#include "support/run_command.hpp"

using namespace ductus;
using namespace ductus::test;
using namespace ductus::testing;
using Catch::Matchers::Contains;

namespace {

const std::string kSvg = std::string(DUCTUS_SHARED_DATA_DIR) + "/svg/";

/// An asymmetric glyph, an "F", on a 50 × 50 mm page: stem x = 10 from y 10 (top) to 40, top bar
/// to x = 30 at y = 10, middle bar to x = 25 at y = 25 (SVG page coordinates, y down).
const char* kF = R"(<svg xmlns="http://www.w3.org/2000/svg" width="50mm" height="50mm" viewBox="0 0 50 50">
<path d="M 10 40 L 10 10 L 30 10" fill="none" stroke="black"/>
<path d="M 10 25 L 25 25" fill="none" stroke="black"/>
</svg>
)";

void check_within(const Polylines& plotted, const Polylines& drawn, double tol, const std::string& what) {
    INFO(what);
    REQUIRE(!plotted.empty());
    const double out = directed_distance(plotted, drawn);
    const double missed = directed_distance(drawn, plotted);
    CHECK(out <= tol);
    CHECK(missed <= tol);
}

}  // namespace

TEST_CASE("an SVG compiled for the AxiDraw is plotted as drawn: page top-left at home, y down", "[cli][page][acceptance]") {
    TempDir dir;
    for (const char* name : {"axidraw-trivial.svg", "axidraw-hatch_fill_tests.svg", "axidraw-page_size_demo.svg",
                             "vpype-fixed_size_200_600.svg", "vpype-multilayer.svg"}) {
        const std::string in = kSvg + name;
        const std::string out = dir.file("out.ebb");
        const auto rep = compile_json(in + " --machine axidraw -o " + out);
        check_within(decode_ebb(slurp(out)), svg_page_geometry(in), 0.1, name);
        CHECK(rep["input_deviation_mm"].get<double>() <= 0.1);
        CHECK(rep["input_deviation_p99_mm"].get<double>() <= rep["input_deviation_mm"].get<double>());
        CHECK(rep["geometry"] == "exact");
        CHECK(rep["warnings"].is_array());
    }
}

TEST_CASE("an SVG compiled for a GRBL plotter has Y = page height − y", "[cli][page][acceptance]") {
    TempDir dir;
    // (vpype-multilayer.svg draws below its page's bottom edge: on a GRBL plotter, whose origin is
    // that edge, it is refused as drawn.)
    for (const char* name : {"axidraw-trivial.svg", "vpype-cmyk_file1.svg", "axidraw-hatch_fill_tests.svg", "axidraw-page_size_demo.svg"}) {
        const std::string in = kSvg + name;
        const std::string out = dir.file("out.gcode");
        compile_json(in + " --machine grbl-servo -o " + out);
        Polylines expected = svg_page_geometry(in);
        const auto page = nlohmann::json::parse(run_ductus("compile " + in + " --machine grbl-servo -o " + out + " --json").out)["page"];
        const double h = page["height_mm"].get<double>();
        for (auto& l : expected)
            for (Vec2& p : l) p.y = h - p.y;
        check_within(decode_gcode_servo(slurp(out), 1000.0), expected, 0.1, name);
    }
}

// The F is compiled with --no-optimise: its strokes keep their file direction, which the checks read.
TEST_CASE("the F lands the right way up on every machine kind", "[cli][page]") {
    TempDir dir;
    const std::string f = dir.file("f.svg");
    std::ofstream(f) << kF;
    SECTION("AxiDraw: page coordinates as in an SVG viewer") {
        compile_json(f + " --machine axidraw --no-optimise -o " + dir.file("f.ebb"));
        const Polylines p = decode_ebb(slurp(dir.file("f.ebb")));
        REQUIRE(p.size() == 2);
        CHECK(distance(p[0].front(), {10, 40}) < 0.02);
        CHECK(distance(p[0].back(), {30, 10}) < 0.02);
        CHECK(distance(p[1].front(), {10, 25}) < 0.02);
        CHECK(distance(p[1].back(), {25, 25}) < 0.02);
    }
    SECTION("GRBL: origin at the page's front-left corner, +Y away from the operator") {
        compile_json(f + " --machine grbl-servo --no-optimise -o " + dir.file("f.gcode"));
        const Polylines p = decode_gcode_servo(slurp(dir.file("f.gcode")), 1000.0);
        REQUIRE(p.size() == 2);
        CHECK(distance(p[0].front(), {10, 10}) < 0.01);  // the stem's foot is near the front
        CHECK(distance(p[0].back(), {30, 40}) < 0.01);   // the top bar is away from the operator
        CHECK(distance(p[1].back(), {25, 25}) < 0.01);
    }
    SECTION("polargraph, fitted to its work area: the top bar is higher than the middle bar") {
        compile_json(f + " --machine marlin-polargraph --fit page --no-optimise -o " + dir.file("f.gcode"));
        const std::string g = slurp(dir.file("f.gcode"));
        // Marlin's polargraph takes Cartesian X/Y, y up the wall; the pen is a Z axis (down at 0, up at 2).
        const Polylines p = decode_gcode_z(g, 1.0);
        REQUIRE(p.size() == 2);
        const double top_y = p[0].back().y, mid_y = p[1].back().y;
        CHECK(top_y > mid_y);                       // +y is up the wall
        CHECK(p[0].back().x > p[0].front().x);      // the bar points right
        CHECK(p[1].back().x < p[0].back().x);       // the middle bar is shorter
    }
}

TEST_CASE("the F lands the right way up on a SCARA arm, decoded through its own forward kinematics", "[cli][page]") {
    TempDir dir;
    const std::string f = dir.file("f.svg");
    std::ofstream(f) << kF;
    compile_json(f + " --machine scara --fit page --no-optimise -o " + dir.file("f.csv"));
    // Set-points t,q1,q2,pen; the scara preset: shoulder at the origin, links 150 + 150 mm, so
    // x = L1 cos q1 + L2 cos(q1 + q2), y = L1 sin q1 + L2 sin(q1 + q2) (DESIGN §6).
    std::istringstream in(slurp(dir.file("f.csv")));
    std::string line;
    std::getline(in, line);
    CHECK(line == "t,q1,q2,pen");
    Polylines p;
    bool was_down = false;
    while (std::getline(in, line)) {
        const auto v = split_fields(line, ',');
        REQUIRE(v.size() == 4);
        const double q1 = std::atof(v[1].c_str()), q2 = std::atof(v[2].c_str());
        const bool down = v[3] == "1";
        const Vec2 at{150 * std::cos(q1) + 150 * std::cos(q1 + q2), 150 * std::sin(q1) + 150 * std::sin(q1 + q2)};
        if (down && !was_down) p.emplace_back();
        if (down) p.back().push_back(at);
        was_down = down;
    }
    REQUIRE(p.size() == 2);
    CHECK(p[0].back().y > p[1].back().y);     // the top bar above the middle bar: y up, away from the base
    CHECK(p[0].back().x > p[0].front().x);    // the bars point right
    CHECK(p[0].front().y < p[1].front().y);   // the stem starts at the bottom
}

TEST_CASE("a drawing that does not fit is refused with its size and the options, never rescaled", "[cli][page]") {
    TempDir dir;
    // vpype's voronoi is 377.9 × 297 mm: larger than the AxiDraw's 300 × 218 both ways.
    const auto r = run_ductus("compile " + kSvg + "vpype-voronoi.svg --machine axidraw -o " + dir.file("v.ebb"));
    CHECK(r.exit_code == 2);
    CHECK_THAT(r.err, Contains("does not fit") && Contains("377.9") && Contains("--fit page"));
    CHECK(!std::filesystem::exists(dir.file("v.ebb")));
    // It fits the A3 model as drawn.
    const auto a3 = compile_json(kSvg + "vpype-voronoi.svg --machine axidraw-a3 -o " + dir.file("v3.ebb"));
    CHECK(a3["page"]["scale"].get<double>() == 1.0);
    // Scaled only when asked.
    const auto fit = compile_json(kSvg + "vpype-voronoi.svg --machine axidraw --fit page -o " + dir.file("v.ebb"));
    CHECK(fit["page"]["scale"].get<double>() < 1.0);
    // Enlarged, its curves are flattened finer: still within the tolerance at plotted size.
    const auto big = compile_json(kSvg + "vpype-cmyk_file1.svg --machine axidraw --fit page -o " + dir.file("c.ebb"));
    CHECK(big["page"]["scale"].get<double>() > 2.5);
    CHECK(big["input_deviation_mm"].get<double>() <= 0.1);
}

TEST_CASE("a portrait A4 page is turned to fit a landscape machine, and says so", "[cli][page]") {
    TempDir dir;
    // A portrait A4 page (210 × 297 mm) drawn down to 280 mm: taller than the AxiDraw's 218 mm.
    const std::string in = dir.file("a4.svg");
    std::ofstream(in) << R"(<svg xmlns="http://www.w3.org/2000/svg" width="210mm" height="297mm" viewBox="0 0 210 297">
<path d="M 20 280 L 20 20 L 120 20" fill="none" stroke="black"/>
<path d="M 20 150 L 90 150" fill="none" stroke="black"/>
<circle cx="150" cy="240" r="30" fill="none" stroke="black"/>
</svg>
)";
    const auto r = run_ductus("compile " + in + " --machine axidraw -o " + dir.file("a4.ebb") + " --json");
    INFO(r.err);
    REQUIRE(r.exit_code == 0);
    const auto rep = nlohmann::json::parse(r.out);
    CHECK(rep["page"]["rotated"] == true);
    CHECK_THAT(r.err, Contains("turned 90°"));
    // Turned counter-clockwise seen from the front, as axicli's auto-rotation: page point (x, y) on
    // the 210 × 297 sheet goes to (y, 210 − x) on the 297 × 210 one.
    Polylines expected = svg_page_geometry(in);
    for (auto& l : expected)
        for (Vec2& p : l) p = {p.y, 210.0 - p.x};
    check_within(decode_ebb(slurp(dir.file("a4.ebb"))), expected, 0.1, "A4 portrait turned");
    const auto refused = run_ductus("compile " + in + " --machine axidraw --no-auto-rotate -o " + dir.file("b.ebb"));
    CHECK(refused.exit_code == 2);
    CHECK_THAT(refused.err, Contains("does not fit"));
    // vpype's two A4 layers are such a page too.
    const auto two = compile_json(kSvg + "vpype-two_layers_a4.svg --machine axidraw -o " + dir.file("two.ebb"));
    CHECK(two["page"]["rotated"] == true);
    CHECK(two["input_deviation_mm"].get<double>() <= 0.1);
}

TEST_CASE("page options: paper sizes, position and alignment", "[cli][page]") {
    TempDir dir;
    const std::string f = dir.file("f.svg");
    std::ofstream(f) << kF;
    // The F's drawing box is x 10…30, y 10…40 on its page; --position moves its top-left.
    compile_json(f + " --machine axidraw --position 100,50 --no-optimise -o " + dir.file("p.ebb"));
    const Polylines p = decode_ebb(slurp(dir.file("p.ebb")));
    REQUIRE(p.size() == 2);
    CHECK(distance(p[0].back(), {120, 50}) < 0.02);
    // Centred on a letter-size landscape sheet (279.4 × 215.9): the box centre at the sheet's.
    const auto rep = compile_json(f + " --machine axidraw --page letter --landscape --align centre --no-optimise -o " + dir.file("c.ebb"));
    const auto& d = rep["page"]["drawing_mm"];
    CHECK(0.5 * (d["min"][0].get<double>() + d["max"][0].get<double>()) == Approx(279.4 / 2).margin(1e-6));
    CHECK(0.5 * (d["min"][1].get<double>() + d["max"][1].get<double>()) == Approx(215.9 / 2).margin(1e-6));
    CHECK(rep["page"]["width_mm"].get<double>() == Approx(279.4));
    const auto bad = run_ductus("compile " + f + " --machine axidraw --page a9 -o " + dir.file("x.ebb"));
    CHECK(bad.exit_code == 2);
    CHECK_THAT(bad.err, Contains("a4") && Contains("letter"));
    const auto neg = run_ductus("compile " + f + " --machine axidraw --fit page --scale -1 -o " + dir.file("x.ebb"));
    CHECK(neg.exit_code == 2);
    CHECK_THAT(neg.err, Contains("positive"));
}

TEST_CASE("sigma geometry reports its deviation from the input honestly", "[cli][page]") {
    TempDir dir;
    const std::string f = dir.file("f.svg");
    std::ofstream(f) << kF;
    const auto exact = compile_json(f + " --machine grbl-servo -o " + dir.file("e.gcode"));
    const auto sigma = compile_json(f + " --machine grbl-servo --geometry sigma -o " + dir.file("s.gcode"));
    CHECK(exact["input_deviation_mm"].get<double>() < 0.05);
    // ΣΛ strokes round the F's corner: the report says by how much, against the input itself.
    CHECK(sigma["input_deviation_mm"].get<double>() > exact["input_deviation_mm"].get<double>());
    const double measured = directed_distance(decode_gcode_servo(slurp(dir.file("s.gcode")), 1000.0), [&] {
        Polylines e = svg_page_geometry(f);
        for (auto& l : e)
            for (Vec2& p : l) p.y = 50.0 - p.y;
        return e;
    }());
    CHECK(sigma["input_deviation_mm"].get<double>() >= measured - 0.01);
}

TEST_CASE("content not drawn as shown is reported, and --strict refuses it", "[cli][page][warnings]") {
    TempDir dir;
    const std::string in = dir.file("mixed.svg");
    std::ofstream(in) << R"(<svg xmlns="http://www.w3.org/2000/svg" xmlns:inkscape="http://www.inkscape.org/namespaces/inkscape"
     width="100mm" height="100mm" viewBox="0 0 100 100">
  <text x="10" y="10">label</text>
  <g inkscape:groupmode="layer" inkscape:label="notes" style="display:none"><path d="M 0 0 L 50 50" stroke="black"/></g>
  <path d="M 10 50 L 90 50" stroke="black" fill="none" stroke-dasharray="10 10"/>
</svg>
)";
    const auto r = run_ductus("compile " + in + " --machine axidraw -o " + dir.file("m.ebb") + " --json");
    INFO(r.err);
    REQUIRE(r.exit_code == 0);
    CHECK_THAT(r.err, Contains("warning:") && Contains("<text>") && Contains("notes"));
    const auto rep = nlohmann::json::parse(r.out);
    CHECK(rep["not_drawn"]["text"] == 1);
    CHECK(rep["not_drawn"]["hidden"] == 1);
    // The dashes are plotted as dashes: 4 pen-down runs of 10 mm.
    const Polylines p = decode_ebb(slurp(dir.file("m.ebb")));
    REQUIRE(p.size() == 4);
    for (const auto& l : p) CHECK(distance(l.front(), l.back()) == Approx(10.0).margin(0.02));
    const auto strict = run_ductus("compile " + in + " --machine axidraw --strict -o " + dir.file("s.ebb"));
    CHECK(strict.exit_code == 2);
    CHECK_THAT(strict.err, Contains("--strict"));
    CHECK(!std::filesystem::exists(dir.file("s.ebb")));
    const auto text_only = run_ductus("compile " + kSvg + "vpype-text_element.svg --machine axidraw -o " + dir.file("t.ebb"));
    CHECK(text_only.exit_code == 2);
    CHECK_THAT(text_only.err, Contains("text"));
}

TEST_CASE("paths that continue one another are drawn without lifting the pen, --no-join keeps the file's lifts", "[cli][page][path_order]") {
    TempDir dir;
    const std::string in = dir.file("chain.svg");
    std::ofstream(in) << R"(<svg xmlns="http://www.w3.org/2000/svg" width="100mm" height="100mm" viewBox="0 0 100 100">
<path d="M 10 10 L 40 10" fill="none" stroke="black"/>
<path d="M 40 10 L 40 40" fill="none" stroke="black"/>
<path d="M 40 40 L 10 40" fill="none" stroke="black"/>
<path d="M 60 60 L 90 60" fill="none" stroke="black"/>
</svg>
)";
    const auto joined = compile_json(in + " --machine axidraw -o " + dir.file("j.ebb"));
    CHECK(decode_ebb(slurp(dir.file("j.ebb"))).size() == 2);
    CHECK(joined["gestures"] == 2);
    REQUIRE(joined["notes"].size() == 1);
    CHECK_THAT(joined["notes"][0].get<std::string>(), Contains("4 paths drawn as 2 pen-down strokes"));
    compile_json(in + " --machine axidraw --no-join -o " + dir.file("n.ebb"));
    CHECK(decode_ebb(slurp(dir.file("n.ebb"))).size() == 4);
    // Either way the plot is the drawing.
    check_within(decode_ebb(slurp(dir.file("j.ebb"))), svg_page_geometry(in), 0.1, "joined");
    // Ordered: the far line first is never chosen over the near chain from home, and travel shrinks or stays.
    const auto ordered = compile_json(in + " --machine axidraw --order -o " + dir.file("o.ebb"));
    CHECK(ordered["pen_up_mm"].get<double>() <= joined["pen_up_mm"].get<double>() + 1e-9);
    check_within(decode_ebb(slurp(dir.file("o.ebb"))), svg_page_geometry(in), 0.1, "ordered");
}
