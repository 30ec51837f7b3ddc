// Multi-colour drawings as plotter users plot them: a pen per layer, M0 and a park between pens,
// layers chosen on the command line at their place on the page, paths joined and ordered per layer,
// and `ductus plot` stopping for each pen (prompt or skip) with a journal that resumes at the right pen.
// Geometry is checked against the SVG itself (tests/support/plot_decode.hpp), not ductus' simulators.
#include <catch2/catch.hpp>

#include <signal.h>

#include <filesystem>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "ductus/planner/drawing_io.hpp"
#include "ductus/planner/path_order.hpp"
#include "support/child_process.hpp"
#include "support/plot_decode.hpp"
#include "support/cli_json.hpp"
#include "support/run_command.hpp"

using namespace ductus;
using namespace ductus::test;
using namespace ductus::testing;
using Catch::Matchers::Contains;

namespace {

const std::string kSvg = std::string(DUCTUS_SHARED_DATA_DIR) + "/svg/";
const std::string kCmyk = kSvg + "vpype-cmyk_file1.svg";  // layers cyan, magenta, yellow, black

/// The program's text cut at its M0 lines.
std::vector<std::string> split_at_m0(const std::string& gcode) {
    std::vector<std::string> parts(1);
    std::istringstream in(gcode);
    std::string line;
    while (std::getline(in, line)) {
        if (line == "M0") parts.emplace_back();
        else parts.back() += line + "\n";
    }
    return parts;
}

/// A layer's geometry as a GRBL plotter draws it: Y = page height − y_svg.
Polylines grbl_layer(const std::string& svg, std::uint32_t layer) {
    Polylines l = svg_page_geometry(svg, layer);
    const double h = read_drawing_file(svg).page->height_mm;
    for (auto& line : l)
        for (Vec2& p : line) p.y = h - p.y;
    return l;
}

void check_within(const Polylines& plotted, const Polylines& drawn, double tol, const std::string& what) {
    INFO(what);
    REQUIRE(!plotted.empty());
    REQUIRE(!drawn.empty());
    CHECK(directed_distance(plotted, drawn) <= tol);
    CHECK(directed_distance(drawn, plotted) <= tol);
}

/// Pen-down polylines of a `sim serve --log` motion log (t,x,y,z,pen,speed).
Polylines logged_pen_down(const std::string& csv) {
    Polylines out;
    std::istringstream in(csv);
    std::string line;
    std::getline(in, line);  // header
    bool down = false;
    while (std::getline(in, line)) {
        const auto f = split_fields(line, ',');
        if (f.size() < 5) continue;
        const bool pen = std::atof(f[4].c_str()) > 0.5;
        if (pen && !down) out.emplace_back();
        if (pen) out.back().push_back({std::atof(f[1].c_str()), std::atof(f[2].c_str())});
        down = pen;
    }
    return out;
}

double length_of(const Polylines& p) {
    double n = 0;
    for (const auto& l : p)
        for (std::size_t i = 1; i < l.size(); ++i) n += distance(l[i - 1], l[i]);
    return n;
}

/// Greedy nearest end with reversal from `at`, over one layer's paths; returns the travel and moves `at`.
double greedy_travel(const std::vector<std::pair<Vec2, Vec2>>& ends, Vec2& at) {
    double travel = 0;
    std::vector<bool> used(ends.size(), false);
    for (std::size_t n = 0; n < ends.size(); ++n) {
        double best = std::numeric_limits<double>::infinity();
        std::size_t k = 0;
        bool flip = false;
        for (std::size_t i = 0; i < ends.size(); ++i) {
            if (used[i]) continue;
            if (const double d = distance(at, ends[i].first); d < best) best = d, k = i, flip = false;
            if (const double d = distance(at, ends[i].second); d < best) best = d, k = i, flip = true;
        }
        used[k] = true;
        travel += best;
        at = flip ? ends[k].first : ends[k].second;
    }
    return travel;
}

}  // namespace

TEST_CASE("a 4-layer drawing compiles for GRBL with M0 between layers, each layer's geometry between them", "[cli][layers][acceptance]") {
    TempDir dir;
    const std::string out = dir.file("cmyk.gcode");
    const auto rep = compile_json(kCmyk + " --machine grbl-servo -o " + out);
    const std::string gcode = slurp(out);
    const auto parts = split_at_m0(gcode);
    REQUIRE(parts.size() == 4);  // three M0 for four layers
    const char* names[] = {"cyan", "magenta", "yellow", "black"};
    for (std::uint32_t k = 0; k < 4; ++k) check_within(decode_gcode_servo(parts[k], 1000.0), grbl_layer(kCmyk, k), 0.1, names[k]);
    // Before each M0 the pen is up and parked at the profile's park position (home), and the prompt names the pen.
    CHECK_THAT(gcode, Contains("; pause (pen-change): insert pen 2 (magenta, layer 'magenta'), then continue\nM0\n"));
    for (std::size_t k = 0; k + 1 < parts.size(); ++k) {
        const std::string& p = parts[k];
        const auto last_line = p.substr(p.rfind('\n', p.size() - 2) + 1);
        CHECK(last_line.rfind("; pause", 0) == 0);
        CHECK_THAT(p, Contains("G1 X0.000 Y0.000"));
    }
    // The report: layers with their pens, pen changes, the same before optimisation.
    CHECK(rep["pen_changes"] == 3);
    REQUIRE(rep["layers"].size() == 4);
    for (std::size_t k = 0; k < 4; ++k) {
        CHECK(rep["layers"][k]["name"] == names[k]);
        CHECK(rep["layers"][k]["pen"] == k + 1);
        CHECK(rep["layers"][k]["pen_downs"].get<int>() > 0);
        CHECK(rep["layers"][k]["pen_down_mm"].get<double>() > 10.0);
    }
    CHECK(rep["pens"][1]["colour"] == "#ff00ff");
    CHECK(rep["pen_downs"] == 14);
    CHECK(rep["unoptimised"]["pen_downs"] == 14);
    CHECK(rep["pen_up_mm"].get<double>() <= rep["unoptimised"]["pen_up_mm"].get<double>() + 1e-6);
}

TEST_CASE("one layer chosen with --layer plots where it lies on the page, with no pen change", "[cli][layers][acceptance]") {
    TempDir dir;
    const std::string out = dir.file("magenta.gcode");
    const auto rep = compile_json(kCmyk + " --machine grbl-servo --layer magenta -o " + out);
    const std::string gcode = slurp(out);
    CHECK(gcode.find("\nM0\n") == std::string::npos);
    check_within(decode_gcode_servo(gcode, 1000.0), grbl_layer(kCmyk, 1), 0.1, "magenta alone, not re-fitted");
    CHECK(rep["layers"].size() == 1);
    CHECK(rep["pen_changes"] == 0);
    // The same with --fit page: the whole drawing's scale and place, not the layer's own.
    const std::string fitted = dir.file("fit.gcode");
    compile_json(kCmyk + " --machine grbl-servo --fit page -o " + fitted);
    compile_json(kCmyk + " --machine grbl-servo --fit page --layer magenta -o " + out);
    const auto whole = split_at_m0(slurp(fitted));
    REQUIRE(whole.size() == 4);
    check_within(decode_gcode_servo(slurp(out), 1000.0), decode_gcode_servo(whole[1], 1000.0), 0.02, "fitted as part of the whole");
    // Numbers select AxiDraw-numbered layers; an unknown layer is refused listing those there are.
    const auto two = compile_json(kSvg + "vpype-two_layers_a4.svg --machine axidraw-a3 --layer 2 -o " + dir.file("two.ebb"));
    REQUIRE(two["layers"].size() == 1);
    CHECK(two["layers"][0]["name"] == "2");
    const auto bad = run_ductus("compile " + kCmyk + " --machine grbl-servo --layer orange -o " + dir.file("bad.gcode"));
    CHECK(bad.exit_code == 2);
    CHECK_THAT(bad.err, Contains("--layer orange") && Contains("'cyan'") && Contains("'black'"));
    CHECK_FALSE(std::filesystem::exists(dir.file("bad.gcode")));
}

TEST_CASE("on the AxiDraw, paths are joined and ordered: no more pen-downs than a plain join, travel near greedy", "[cli][layers][paths][acceptance]") {
    TempDir dir;
    for (const char* name : {"axidraw-woolf.svg", "axidraw-hatch_fill_tests.svg", "axidraw-trivial.svg", "vpype-all_shapes.svg",
                             "axidraw-precision_test.svg"}) {
        INFO(name);
        const std::string in = kSvg + name;
        const auto rep = compile_json(in + " --machine axidraw -o " + dir.file("out.ebb"));
        REQUIRE(rep["pen_changes"] == 0);  // one pen: no parking between layers
        const Trace t = read_drawing_file(in);
        // Plain join of paths whose ends touch, in file order.
        const std::size_t joined = join_adjoining(t, 1e-3).strokes.size();
        CHECK(rep["pen_downs"].get<std::size_t>() <= joined);
        // Greedy nearest end with reversal over the joined paths of each layer in turn, from home (the
        // page's top-left) and back, in page mm.
        const Trace j = join_adjoining(t, 1e-3);
        const Vec2 home{0.0, t.page->height_mm};
        Vec2 at = home;
        double greedy = 0;
        for (std::uint32_t layer = 0; layer < std::max<std::size_t>(t.layers.size(), 1); ++layer) {
            std::vector<std::pair<Vec2, Vec2>> ends;
            for (const auto& st : j.strokes)
                if (st.layer == layer) ends.emplace_back(st.points.front().position, st.points.back().position);
            greedy += greedy_travel(ends, at);
        }
        greedy += distance(at, home);
        CHECK(rep["pen_up_mm"].get<double>() <= 1.05 * greedy);
    }
}

TEST_CASE("group by colour gives a pen per stroke colour, a pen table names and orders the pens", "[cli][layers][pens]") {
    TempDir dir;
    const std::string pens = dir.file("pens.json");
    {
        std::ofstream(pens) << R"({"pens": [{"name": "Stabilo 68 black", "colour": "black", "speed_mm_s": 20},
                                   {"name": "fine cyan", "layers": ["cyan"], "width_mm": 0.3}]})";
    }
    const auto rep = compile_json(kCmyk + " --machine grbl-servo --pens " + pens + " -o " + dir.file("p.gcode"));
    CHECK(rep["layers"][0]["pen_name"] == "fine cyan");
    CHECK(rep["layers"][3]["pen_name"] == "Stabilo 68 black");
    CHECK_THAT(slurp(dir.file("p.gcode")), Contains("insert pen 4 (Stabilo 68 black, layer 'black')"));
    // The whole file by colour, and as one pen.
    const auto none = compile_json(kCmyk + " --machine grbl-servo --group-by none -o " + dir.file("n.gcode"));
    CHECK(none["pen_changes"] == 0);
    const auto colour = compile_json(kSvg + "vpype-multilayer_named_layers.svg --machine grbl-servo --fit page --group-by colour -o " +
                                     dir.file("c.gcode"));
    std::set<std::string> names;
    for (const auto& l : colour["layers"]) names.insert(l["name"].get<std::string>());
    CHECK(names.count("blue") == 1);
    const auto bad = run_ductus("compile " + kCmyk + " --machine grbl-servo --pens " + dir.file("none.json") + " -o " + dir.file("x.gcode"));
    CHECK(bad.exit_code == 2);
    CHECK_THAT(bad.err, Contains("none.json"));
}

TEST_CASE("plot stops at each pen change, --pen-change skip goes on and reports them", "[cli][plot][layers]") {
    TempDir dir;
    const std::string svg = dir.file("cmyk.svg");
    std::filesystem::copy_file(kCmyk, svg);
    for (const char* m : {"grbl-servo --port sim:grbl", "axidraw --port sim:ebb"}) {
        INFO(m);
        const auto r = run_ductus("plot " + svg + " --machine " + m + " --pen-change skip --json --no-progress --journal " + dir.file("j"), 60);
        INFO(r.err);
        REQUIRE(r.exit_code == 0);
        const auto j = nlohmann::json::parse(r.out);
        CHECK(j["completed"] == true);
        CHECK(j["pen_changes"] == 3);
        CHECK(j["pauses_planned"] == 3);
        CHECK_THAT(r.err, Contains("pause 2 of 3: insert pen 3 (yellow, layer 'yellow')"));
        std::filesystem::remove(dir.file("j"));
    }
    // Prompting with no one to answer (end of input) stops safely at the first pen change.
    const auto r = run_ductus("plot " + svg + " --machine axidraw --port sim:ebb --json --no-progress --journal " + dir.file("j") + " < /dev/null", 60);
    CHECK(r.exit_code == 1);
    CHECK_THAT(r.err, Contains("--pen-change skip"));
    const auto resumed = run_ductus("plot --resume " + dir.file("j") + " --port sim:ebb --pen-change skip --json --no-progress", 60);
    INFO(resumed.err);
    CHECK(resumed.exit_code == 0);
    CHECK(nlohmann::json::parse(resumed.out)["pen_changes"] == 3);  // it asks for pen 2 again
}

TEST_CASE("a plot killed during a pen change resumes at that pen change, nothing lost or repeated", "[cli][plot][layers][pty]") {
    TempDir dir;
    const std::string svg = dir.file("cmyk.svg");
    std::filesystem::copy_file(kCmyk, svg);
    const std::string pty = dir.file("grbl.pty");
    const std::string log = dir.file("motion.csv");
    Child serve({DUCTUS_BINARY, "sim", "serve", "grbl", "--machine", "grbl-servo", "--speed", "5", "--link", pty, "--log", log},
                dir.file("serve.out"), dir.file("serve.err"));
    REQUIRE(wait_for([&] { return std::filesystem::exists(pty); }, 10));
    const std::string journal = dir.file("plot.journal");
    Child plot({DUCTUS_BINARY, "plot", svg, "--machine", "grbl-servo", "--port", pty, "--journal", journal, "--json", "--no-progress"},
               dir.file("plot.out"), dir.file("plot.err"));
    // It waits at the first pen change (stdin open, nothing typed): kill it there, as a crash would.
    REQUIRE(wait_for([&] { return slurp(dir.file("plot.err")).find("pause 1 of 3") != std::string::npos; }, 30));
    plot.signal(SIGKILL);
    plot.wait(10);
    // The device still holds at the M0; the resume settles, resets and asks for pen 2 again.
    const auto r = run_ductus("plot --resume " + journal + " --pen-change skip --json --no-progress", 90);
    INFO(r.err);
    REQUIRE(r.exit_code == 0);
    const auto j = nlohmann::json::parse(r.out);
    CHECK(j["completed"] == true);
    CHECK(j["pen_changes"] == 3);
    CHECK_THAT(r.err, Contains("pause 1 of 3: insert pen 2 (magenta"));
    serve.signal(SIGTERM);
    REQUIRE(serve.wait(20) >= 0);
    // Everything drawn once: every layer's geometry covered, and no more ink than the program has.
    const auto rep = compile_json(svg + " --machine grbl-servo -o " + dir.file("ref.gcode"));
    const Polylines drawn = logged_pen_down(slurp(log));
    Polylines expected;
    for (std::uint32_t k = 0; k < 4; ++k)
        for (auto& l : grbl_layer(kCmyk, k)) expected.push_back(l);
    CHECK(directed_distance(expected, drawn) <= 0.1);
    CHECK(directed_distance(drawn, expected) <= 0.1);
    CHECK(length_of(drawn) == Approx(rep["pen_down_mm"].get<double>()).epsilon(0.01));
}
