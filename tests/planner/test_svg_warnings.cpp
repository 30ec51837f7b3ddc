#include <catch2/catch.hpp>

#include <string>
#include <vector>

#include "ductus/planner/drawing_io.hpp"
#include "ductus/planner/errors.hpp"

using namespace ductus;
using Catch::Matchers::Contains;

namespace {

constexpr double kMmPerPx = 25.4 / 96.0;

// A 100 × 100 mm page whose user unit is 1 mm.
std::string page(const std::string& body) {
    return "<svg xmlns=\"http://www.w3.org/2000/svg\" xmlns:xlink=\"http://www.w3.org/1999/xlink\""
           " xmlns:inkscape=\"http://www.inkscape.org/namespaces/inkscape\""
           " width=\"100mm\" height=\"100mm\" viewBox=\"0 0 100 100\">" +
           body + "</svg>";
}

// A page without a viewBox: the user unit is 1 px (25.4/96 mm).
std::string px_page(const std::string& body) {
    return "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"500\" height=\"500\">" + body + "</svg>";
}

Trace svg(const std::string& text) { return read_drawing(text, "test.svg", DrawingFormat::Svg); }

std::string error_of(const std::string& text) {
    try {
        (void)svg(text);
    } catch (const InputError& e) {
        return e.what();
    }
    return "no error";
}

// What a stroked line needs to draw without warnings.
const std::string kLine = R"(<line x1="0" y1="0" x2="10" y2="0" stroke="black"/>)";

double length_mm(const TraceStroke& s) {
    double len = 0.0;
    for (std::size_t i = 1; i < s.points.size(); ++i) len += distance(s.points[i - 1].position, s.points[i].position);
    return len;
}

std::vector<double> lengths_mm(const Trace& t) {
    std::vector<double> out;
    for (const TraceStroke& s : t.strokes) out.push_back(length_mm(s));
    return out;
}

/// The dashes of a horizontal `len`-px line at y = 10 px with the given style attributes.
Trace dashed_line(double len, const std::string& attrs) {
    return svg(px_page("<line x1=\"0\" y1=\"10\" x2=\"" + std::to_string(len) + "\" y2=\"10\" stroke=\"black\" " +
                       attrs + "/>"));
}

void check_values(const std::vector<double>& got, const std::vector<double>& expected, double scale) {
    REQUIRE(got.size() == expected.size());
    for (std::size_t i = 0; i < got.size(); ++i) {
        CAPTURE(i);
        CHECK(got[i] == Approx(expected[i] * scale).margin(1e-9));
    }
}

void check_lengths_px(const Trace& t, const std::vector<double>& expected_px) {
    check_values(lengths_mm(t), expected_px, kMmPerPx);
}

/// Where each stroke starts along the x axis, in px.
std::vector<double> starts_px(const Trace& t) {
    std::vector<double> out;
    for (const TraceStroke& s : t.strokes) out.push_back(s.points.front().position.x / kMmPerPx);
    return out;
}

const DrawingWarning* find(const Trace& t, const std::string& kind) {
    for (const DrawingWarning& w : t.warnings)
        if (w.kind == kind) return &w;
    return nullptr;
}

}  // namespace

TEST_CASE("SVG warnings: each kind counted once per thing not drawn as shown, in a fixed order", "[svg][warnings]") {
    const Trace t = svg(page(kLine + R"~(
        <text x="1" y="1">one <tspan>two</tspan><textPath href="#p">three</textPath></text>
        <g><text x="1" y="5">four</text></g>
        <image href="photo.png" width="10" height="10"/>
        <use href="#nothing"/><use xlink:href="other.svg#a"/><use href=""/>
        <rect width="5" height="5"/>
        <path style="fill:red;stroke:none" d="M0 0 L5 5"/>
        <g stroke="black"><circle r="3" cx="5" cy="5"/></g>
        <g clip-path="url(#c)"><path d="M0 0 L1 1" stroke="black"/></g>
        <path mask="url(#m)" d="M0 0 L2 2" stroke="black"/>
        <path clip-path="none" d="M0 0 L3 3" stroke="black"/>
        <path display="none" d="M0 0 L4 4"/>
        <g inkscape:groupmode="layer" inkscape:label="Sketch" style="display:none"><path d="M0 0 L5 5"/></g>
        <path visibility="hidden" d="M0 0 L6 6" stroke="black"/>
        <g style="display:none"><title>nothing drawable</title></g>
        <text display="none">hidden text is not a text warning</text>)~"));
    std::vector<std::pair<std::string, std::size_t>> got;
    for (const DrawingWarning& w : t.warnings) got.emplace_back(w.kind, w.count);
    const std::vector<std::pair<std::string, std::size_t>> expected{
        {"text", 2}, {"image", 1}, {"unresolved-reference", 2}, {"fill-only", 2}, {"clip-path", 2}, {"hidden", 3}};
    CHECK(got == expected);
    // Everything not hidden is still drawn: the line, rect, path, circle, and the three paths.
    CHECK(t.strokes.size() == 7);

    REQUIRE(find(t, "text"));
    CHECK_THAT(find(t, "text")->message, Contains("2 <text> elements are not plotted") && Contains("ductus text"));
    CHECK_THAT(find(t, "image")->message, Contains("1 <image> element is not plotted"));
    CHECK_THAT(find(t, "unresolved-reference")->message,
               Contains("2 <use> elements draw nothing") && Contains("'#nothing'"));
    CHECK_THAT(find(t, "fill-only")->message, Contains("2 filled shapes without a stroke are drawn as their outlines"));
    CHECK_THAT(find(t, "clip-path")->message, Contains("2 elements have clip paths") && Contains("whole shape is drawn"));
    CHECK_THAT(find(t, "hidden")->message,
               Contains("hidden layer 'Sketch' and 2 hidden elements") && Contains("skipped"));
    for (const DrawingWarning& w : t.warnings) {
        CAPTURE(w.kind);
        CHECK(w.message.find('\n') == std::string::npos);
    }
}

TEST_CASE("SVG warnings: singular messages, and a drawing without any", "[svg][warnings]") {
    CHECK(svg(page(kLine)).warnings.empty());
    const Trace t = svg(page(kLine + R"(<use href="#gone"/><rect width="5" height="5"/>
        <g inkscape:groupmode="layer" inkscape:label="Layer 2" display="none"><line x2="5" stroke="black"/></g>)"));
    REQUIRE(t.warnings.size() == 3);
    CHECK(t.warnings[0] == DrawingWarning{"unresolved-reference", 1,
                                          "1 <use> draws nothing: its reference '#gone' names no element in this file "
                                          "(external files are not read)"});
    CHECK_THAT(t.warnings[1].message, Contains("1 filled shape without a stroke is drawn as its outline"));
    CHECK(t.warnings[2].kind == "hidden");
    CHECK_THAT(t.warnings[2].message, Contains("hidden layer 'Layer 2' skipped: make it visible"));
}

TEST_CASE("SVG warnings: fill and stroke are inherited through groups, style, use and symbols", "[svg][warnings]") {
    auto fill_only = [](const std::string& body) {
        const Trace t = svg(page(body));
        const DrawingWarning* w = find(t, "fill-only");
        return w ? w->count : 0;
    };
    // vpype's layers: fill="none" stroke=… on the group.
    CHECK(fill_only(R"(<g fill="none" stroke="#00f"><line x2="5"/><polygon points="0 0 5 0 5 5"/></g>)") == 0);
    // Inkscape's: everything in the shape's style.
    CHECK(fill_only(R"(<path style="fill:none;stroke:#000000;stroke-width:1" d="M0 0 L5 5"/>)") == 0);
    // The style attribute wins over the presentation attribute.
    CHECK(fill_only(R"(<path style="stroke:none" stroke="black" d="M0 0 L5 5"/>)") == 1);
    CHECK(fill_only(R"(<path style="stroke:black" stroke="none" d="M0 0 L5 5"/>)") == 0);
    // A later declaration wins within the style.
    CHECK(fill_only(R"(<path style="stroke:black;stroke:none" d="M0 0 L5 5"/>)") == 1);
    // Nearer ancestors win; inherit keeps the parent's value.
    CHECK(fill_only(R"(<g stroke="black"><g stroke="none"><path d="M0 0 L5 5"/></g></g>)") == 1);
    CHECK(fill_only(R"(<g stroke="none"><g stroke="black"><path stroke="inherit" d="M0 0 L5 5"/></g></g>)") == 0);
    // Fill none without stroke paints nothing, so it is not a fill drawn as an outline.
    CHECK(fill_only(R"(<g fill="none"><path d="M0 0 L5 5"/></g>)") == 0);
    // The root's style is inherited too.
    CHECK(find(svg("<svg width='10mm' height='10mm' style='stroke:black'><path d='M0 0 L5 5'/></svg>"), "fill-only") ==
          nullptr);
    // A <use> passes its style to the instance, not the definition's ancestors.
    CHECK(fill_only(R"(<defs><g stroke="black"><path id="p" d="M0 0 L5 5"/></g></defs><use href="#p"/>)") == 1);
    CHECK(fill_only(R"(<defs><path id="p" d="M0 0 L5 5"/></defs><use href="#p" stroke="black"/>)") == 0);
    CHECK(fill_only(R"(<symbol id="s" style="stroke:black"><path d="M0 0 L5 5"/></symbol><use href="#s"/>)") == 0);
    CHECK(fill_only(R"(<symbol id="s" viewBox="0 0 10 10" fill="none"><path d="M0 0 L5 5"/></symbol>
        <use href="#s" width="10" height="10"/>)") == 0);
    // Every instance counts.
    CHECK(fill_only(R"(<defs><path id="p" d="M0 0 L5 5"/></defs><use href="#p"/><use href="#p" x="3"/>)") == 2);
    // Shapes that draw nothing are not counted.
    CHECK(fill_only(kLine + R"(<rect width="0" height="5"/>)") == 0);
}

TEST_CASE("SVG warnings: hidden content, by display and visibility, through use and symbols", "[svg][warnings]") {
    const Trace t = svg(page(kLine + R"(
        <g visibility="hidden"><path d="M0 0 L1 1"/><path d="M0 0 L2 2"/><path visibility="visible" stroke="black" d="M0 0 L3 3"/></g>
        <defs><path id="h" display="none" d="M0 0 L1 1"/></defs><use href="#h"/>
        <symbol id="s" style="display:none"><path d="M0 0 L1 1"/></symbol><use href="#s"/>
        <g display="none"><g><path d="M0 0 L1 1"/><path d="M0 0 L2 2"/></g></g>
        <g display="none"><use href="#nothing"/></g>
        <g inkscape:groupmode="layer" inkscape:label="A" display="none"><line x2="1"/></g>
        <g inkscape:groupmode="layer" id="layer9" display="none"><line x2="1"/></g>
        <g inkscape:groupmode="layer" inkscape:label="empty" display="none"/>)"));
    const DrawingWarning* w = find(t, "hidden");
    REQUIRE(w);
    // 2 invisible paths, the hidden <use> target, the hidden symbol, one group (not its paths), the
    // group holding only a <use>, and two layers (one known by its id).
    CHECK(w->count == 8);
    CHECK_THAT(w->message, Contains("hidden layers 'A', 'layer9' and 6 hidden elements") && Contains("make them visible"));
    // The hidden group's dangling <use> is never looked at.
    CHECK(find(t, "unresolved-reference") == nullptr);
    CHECK(t.strokes.size() == 2);
}

TEST_CASE("SVG use with a dangling or external reference is a warning, cycles stay errors", "[svg][warnings]") {
    const Trace t = svg(page(kLine + R"(<use href="#nothing"/><use href="lib.svg#x"/><use xlink:href="#also-not"/>)"));
    REQUIRE(t.warnings.size() == 1);
    CHECK(t.warnings[0].kind == "unresolved-reference");
    CHECK(t.warnings[0].count == 3);
    CHECK_THAT(t.warnings[0].message, Contains("(the first '#nothing')"));
    CHECK(t.strokes.size() == 1);
    CHECK_THAT(error_of(page(R"(<g id="a"><use href="#a"/></g>)")), Contains("cycle"));
    CHECK_THAT(error_of(page(R"(<use href="#nothing"/>)")), Contains("no strokes") && Contains("'#nothing'"));
}

TEST_CASE("SVG dashes become separate strokes along the pattern", "[svg][dash]") {
    // 100 px with 10,5: dashes at 0, 15, …, 90, each 10 px long, in millimetres.
    const Trace t = dashed_line(100, R"(stroke-dasharray="10,5")");
    check_lengths_px(t, {10, 10, 10, 10, 10, 10, 10});
    check_values(starts_px(t), {0, 15, 30, 45, 60, 75, 90}, 1.0);
    for (const TraceStroke& s : t.strokes) {
        REQUIRE(s.points.size() == 2);
        CHECK(s.points[0].position.y == Approx((500 - 10) * kMmPerPx));
    }
    CHECK(t.warnings.empty());
    // The last dash is cut by the end of the line.
    check_lengths_px(dashed_line(98, R"(stroke-dasharray="10 5")"), {10, 10, 10, 10, 10, 10, 8});
    // In the style, with units: 2.5 mm dashes, 1 mm gaps on a 96 px = 25.4 mm line.
    const Trace mm = dashed_line(96, R"(style="stroke-dasharray: 2.5mm, 1mm")");
    check_values(lengths_mm(mm), {2.5, 2.5, 2.5, 2.5, 2.5, 2.5, 2.5, 0.9}, 1.0);
    // An odd list repeats: 10 → 10,10.
    check_lengths_px(dashed_line(100, R"(stroke-dasharray="10")"), {10, 10, 10, 10, 10});
    // Solid: none, all zeros, empty, inherit of nothing.
    for (const char* solid : {"none", "0", "0,0", "", "inherit"}) {
        CAPTURE(solid);
        check_lengths_px(dashed_line(100, std::string("stroke-dasharray=\"") + solid + "\""), {100});
    }
}

TEST_CASE("SVG dash offsets shift the pattern, negative offsets wrap", "[svg][dash]") {
    const Trace t = dashed_line(100, R"(stroke-dasharray="10,5" stroke-dashoffset="5")");
    check_lengths_px(t, {5, 10, 10, 10, 10, 10, 10});
    check_values(starts_px(t), {0, 10, 25, 40, 55, 70, 85}, 1.0);
    // −3: the line starts 3 px before the end of a gap.
    const Trace neg = dashed_line(100, R"(style="stroke-dasharray:10,5;stroke-dashoffset:-3")");
    check_lengths_px(neg, {10, 10, 10, 10, 10, 10, 7});
    CHECK(starts_px(neg).front() == Approx(3));
    // A whole number of periods changes nothing.
    check_lengths_px(dashed_line(100, R"(stroke-dasharray="10,5" stroke-dashoffset="30")"), {10, 10, 10, 10, 10, 10, 10});
    // Exactly at the end of a dash: the line starts with the gap.
    const Trace at_gap = dashed_line(100, R"(stroke-dasharray="10,5" stroke-dashoffset="10")");
    CHECK(starts_px(at_gap).front() == Approx(5));
}

TEST_CASE("SVG dashes follow corners, restart on each subpath, and scale with the transform", "[svg][dash]") {
    // One 15 px dash around the corner of an L: three points.
    const Trace corner = svg(px_page(R"(<polyline points="0,0 10,0 10,10" stroke="black" fill="none" stroke-dasharray="15,100"/>)"));
    REQUIRE(corner.strokes.size() == 1);
    CHECK(corner.strokes[0].points.size() == 3);
    CHECK(length_mm(corner.strokes[0]) == Approx(15 * kMmPerPx));
    // Each subpath starts the pattern afresh.
    check_lengths_px(svg(px_page(R"(<path d="M0 0 H12 M0 10 H12" stroke="black" stroke-dasharray="10,5"/>)")), {10, 10});
    // Inherited from a group, in user units: scale(2) makes 20 px dashes and 10 px gaps.
    check_lengths_px(svg(px_page(R"~(<g transform="scale(2)" style="stroke:black;stroke-dasharray:10,5">
        <line x2="50"/></g>)~")), {20, 20, 20, 10});
    // A non-uniform scale uses the mean stretch: (2 + 1) / 2 → 15 px dashes, 7.5 px gaps.
    check_lengths_px(svg(px_page(R"~(<line x2="50" transform="scale(2,1)" stroke="black" stroke-dasharray="10,5"/>)~")),
                     {15, 15, 15, 15, 10});
    // A rotation does not change lengths.
    check_lengths_px(svg(px_page(R"~(<line x2="100" transform="rotate(30)" stroke="black" stroke-dasharray="10,5"/>)~")),
                     {10, 10, 10, 10, 10, 10, 10});
}

TEST_CASE("SVG zero-length dashes are dots with round or square caps, nothing with butt caps", "[svg][dash]") {
    const Trace dots = dashed_line(35, R"(stroke-dasharray="0,10" stroke-linecap="round")");
    REQUIRE(dots.strokes.size() == 4);
    for (std::size_t i = 0; i < dots.strokes.size(); ++i) {
        CAPTURE(i);
        REQUIRE(dots.strokes[i].points.size() == 1);
        CHECK(dots.strokes[i].points[0].position.x == Approx(10.0 * static_cast<double>(i) * kMmPerPx));
    }
    CHECK(dashed_line(35, R"(stroke-dasharray="0,10" style="stroke-linecap:square")").strokes.size() == 4);
    // Butt caps: a zero-length dash shows nothing, so nothing is drawn (and the file says so).
    CHECK_THAT(error_of(px_page(R"(<line x2="35" stroke="black" stroke-dasharray="0,10"/>)")), Contains("no strokes"));
    // Zero gaps join dashes end to end: every piece is still drawn.
    check_lengths_px(dashed_line(30, R"(stroke-dasharray="10,0")"), {10, 10, 10});
}

TEST_CASE("SVG malformed dashes are errors naming the element", "[svg][dash][errors]") {
    CHECK_THAT(error_of(page(R"(<line x2="5" stroke="black" stroke-dasharray="5,-1"/>)")),
               Contains("test.svg") && Contains("/svg/line[1]") && Contains("stroke-dasharray: negative length '-1'"));
    CHECK_THAT(error_of(page(R"(<g stroke-dasharray="5,x"><line x2="5" stroke="black"/></g>)")),
               Contains("/svg/g[1]/line[1]") && Contains("stroke-dasharray: expected a length, found 'x'"));
    CHECK_THAT(error_of(page(R"(<line x2="5" stroke="black" stroke-dasharray="5em"/>)")), Contains("unit 'em'"));
    CHECK_THAT(error_of(page(R"(<line x2="5" stroke="black" stroke-dasharray="5" stroke-dashoffset="q"/>)")),
               Contains("stroke-dashoffset: expected a length, found 'q'"));
    DrawingReadOptions limited;
    limited.max_points = 1000;
    CHECK_THROWS_WITH(read_drawing(page(R"(<line x2="100" stroke="black" stroke-dasharray="0.01"/>)"), "dash.svg",
                                   DrawingFormat::Svg, limited),
                      Contains("dash.svg") && Contains("point limit"));
}

TEST_CASE("an SVG of only text says why it has no strokes", "[svg][warnings]") {
    CHECK_THAT(error_of(page(R"(<g><text x="1" y="1">Hello <tspan>world</tspan></text></g>)")),
               Contains("test.svg") && Contains("no strokes") && Contains("1 <text> element is not plotted") &&
                   Contains("ductus text"));
    const std::string file = std::string(DUCTUS_SHARED_DATA_DIR) + "/svg/vpype-text_element.svg";
    CHECK_THROWS_MATCHES(read_drawing_file(file), InputError,
                         Catch::Matchers::Message(file +
                                                  ": the drawing has no strokes (nothing to draw); 1 <text> element is "
                                                  "not plotted: use `ductus text` for lettering, or convert text to "
                                                  "paths in your editor (Inkscape: Path > Object to Path)"));
    // Nothing at all to say: the plain error.
    CHECK(error_of(page("")) == "test.svg: the drawing has no strokes (nothing to draw)");
}

TEST_CASE("real plotter SVGs get only the warnings they deserve", "[svg][warnings][data]") {
    // Checked by hand: no <text>, <image>, <use>, hidden content, dashes or fills without a stroke in
    // any of them (vpype puts fill="none" stroke=… on its layer groups, Inkscape files style every
    // path); axidraw-woolf.svg has one group with clip-path (a page-sized clip).
    const std::vector<std::pair<std::string, std::vector<DrawingWarning>>> files{
        {"axidraw-hatch_fill_tests.svg", {}},
        {"axidraw-page_size_demo.svg", {}},
        {"axidraw-precision_test.svg", {}},
        {"axidraw-trivial.svg", {}},
        {"axidraw-woolf.svg",
         {{"clip-path", 1,
           "1 element has a clip path or mask, which is not applied: the whole shape is drawn (cut the paths in "
           "your editor if the clipped parts must not be plotted)"}}},
        {"vpype-7k_lines.svg", {}},
        {"vpype-all_shapes.svg", {}},
        {"vpype-cmyk_file1.svg", {}},
        {"vpype-color_width_opacity.svg", {}},
        {"vpype-fixed_size_200_600.svg", {}},
        {"vpype-multilayer.svg", {}},
        {"vpype-multilayer_by_attributes.svg", {}},
        {"vpype-multilayer_named_layers.svg", {}},
        {"vpype-no_size_viewbox.svg", {}},
        {"vpype-two_layers_a4.svg", {}},
        {"vpype-voronoi.svg", {}},
    };
    for (const auto& [name, expected] : files) {
        CAPTURE(name);
        const Trace t = read_drawing_file(std::string(DUCTUS_SHARED_DATA_DIR) + "/svg/" + name);
        CHECK(!t.strokes.empty());
        CHECK(t.warnings == expected);
    }
}
