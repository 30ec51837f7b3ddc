// Layers as plotter users make them: Inkscape layers named by AxiDraw's layer-control conventions,
// stroke colours, selection that keeps every layer where it is.
#include <catch2/catch.hpp>

#include "ductus/planner/drawing_io.hpp"
#include "ductus/planner/errors.hpp"
#include "ductus/planner/layers.hpp"

using namespace ductus;
using Catch::Matchers::Contains;

namespace {

const std::string kSvg = std::string(DUCTUS_SHARED_DATA_DIR) + "/svg/";

Trace read_svg_text(const std::string& text, GroupBy by = GroupBy::layer) {
    DrawingReadOptions o;
    o.group_by = by;
    return read_drawing(text, "test.svg", DrawingFormat::Svg, o);
}

// Three layers (one a documentation layer), a sublayer, a hidden layer and a line outside them.
const char* kLayered = R"svg(<svg xmlns="http://www.w3.org/2000/svg" xmlns:inkscape="http://www.inkscape.org/namespaces/inkscape"
     width="100mm" height="100mm" viewBox="0 0 100 100">
  <line x1="0" y1="0" x2="5" y2="5" stroke="black"/>
  <g inkscape:groupmode="layer" inkscape:label="2 outline" stroke="#f00">
    <line x1="10" y1="10" x2="20" y2="10"/>
    <g inkscape:groupmode="layer" inkscape:label="sub"><line x1="10" y1="20" x2="20" y2="20" stroke="blue"/></g>
  </g>
  <g inkscape:groupmode="layer" inkscape:label="% notes"><line x1="50" y1="50" x2="60" y2="60" stroke="green"/><text>x</text></g>
  <g inkscape:groupmode="layer" inkscape:label="!1+S25 fill" style="stroke:rgb(0,0,255)"><line x1="30" y1="30" x2="40" y2="30"/></g>
  <g inkscape:groupmode="layer" inkscape:label="9 hidden" style="display:none"><line x1="0" y1="0" x2="1" y2="1" stroke="red"/></g>
</svg>)svg";

}  // namespace

TEST_CASE("AxiDraw's layer-name codes: number, pause, documentation, +H +S +D", "[planner][layers]") {
    const LayerInfo a = parse_layer_name("  12 outline");
    CHECK(a.number == 12);
    CHECK_FALSE(a.pause_before);
    CHECK_FALSE(a.documentation);
    const LayerInfo b = parse_layer_name("!3+h40+S25+D500 red");
    CHECK(b.pause_before);
    CHECK(b.number == 3);
    CHECK(b.pen_down_percent == 40.0);
    CHECK(b.speed_percent == 25.0);
    CHECK(b.delay_s == Approx(0.5));
    CHECK(parse_layer_name("%doc").documentation);
    CHECK(parse_layer_name("  % 1 marks").documentation);
    CHECK_FALSE(parse_layer_name("cyan").number);
    CHECK_FALSE(parse_layer_name("1001 too big").number);  // AxiDraw numbers are 0…1000
    CHECK_FALSE(parse_layer_name("1+S0").speed_percent);     // out of range: ignored
    CHECK(parse_layer_name("1+S10+S20").speed_percent == 20.0);  // the last one wins
}

TEST_CASE("colours are read as plotter files write them", "[planner][layers]") {
    CHECK(normalise_colour("#F00") == "#ff0000");
    CHECK(normalise_colour("Cyan") == "#00ffff");
    CHECK(normalise_colour("rgb(0, 128, 255)") == "#0080ff");
    CHECK(normalise_colour("rgb(100%,0%,0%)") == "#ff0000");
    CHECK_FALSE(normalise_colour("none"));
    CHECK_FALSE(normalise_colour("url(#grad)"));
    CHECK(colour_name("#ff00ff") == "magenta");
    CHECK(colour_name("#123456") == "#123456");
}

TEST_CASE("the SVG reader puts each stroke in its Inkscape layer, sublayers belong to the outer one", "[planner][layers]") {
    const Trace t = read_svg_text(kLayered);
    // Outside, "2 outline", "% notes" (documentation, no strokes), "!1+S25 fill"; the hidden layer is a warning.
    REQUIRE(t.layers.size() == 4);
    CHECK(t.layers[0].name.empty());
    CHECK(t.layers[1].number == 2);
    CHECK(t.layers[1].colour == "#ff0000");
    CHECK(t.layers[1].colours == 2);  // red and the sublayer's blue
    CHECK(t.layers[2].documentation);
    CHECK(t.layers[3].pause_before);
    CHECK(t.layers[3].colour == "#0000ff");
    std::vector<std::size_t> per(4, 0);
    for (const TraceStroke& s : t.strokes) ++per.at(s.layer);
    CHECK(per == std::vector<std::size_t>{1, 2, 0, 1});
    // The documentation layer's text is no warning: it is not plotted on purpose.
    bool hidden = false;
    for (const auto& w : t.warnings) {
        CHECK(w.kind != "text");
        hidden = hidden || w.kind == "hidden";
    }
    CHECK(hidden);
}

TEST_CASE("group by colour and group by none", "[planner][layers]") {
    const Trace c = read_svg_text(kLayered, GroupBy::colour);
    std::vector<std::string> colours;
    for (const LayerInfo& l : c.layers)
        if (!l.documentation) colours.push_back(l.colour);  // the documentation layer stays listed, unplotted
    CHECK(colours == std::vector<std::string>{"#000000", "#ff0000", "#0000ff"});
    CHECK(c.layers[1].name == "red");
    const Trace n = read_svg_text(kLayered, GroupBy::none);
    REQUIRE(n.layers.size() == 2);  // everything, and the documentation layer listed
    for (const TraceStroke& s : n.strokes) CHECK(s.layer == 0);
}

TEST_CASE("select_layers keeps chosen layers by name or number, in document or number order", "[planner][layers]") {
    const Trace t = read_svg_text(kLayered);
    const Trace by_number = select_layers(t, {"1"}, LayerOrder::document, "test.svg");
    REQUIRE(by_number.layers.size() == 1);
    CHECK(by_number.layers[0].name == "!1+S25 fill");
    REQUIRE(by_number.strokes.size() == 1);
    CHECK(by_number.strokes[0].points[0].position.x == Approx(30.0));  // nothing moved
    const Trace by_name = select_layers(t, {"2 OUTLINE"}, LayerOrder::document, "test.svg");
    CHECK(by_name.strokes.size() == 2);
    const Trace ordered = select_layers(t, {}, LayerOrder::number, "test.svg");
    REQUIRE(ordered.layers.size() == 3);  // the documentation layer is gone
    CHECK(ordered.layers[0].number == 1);
    CHECK(ordered.layers[1].number == 2);
    CHECK(ordered.layers[2].name.empty());  // unnumbered last
    CHECK(ordered.strokes.front().layer == 0);
    CHECK_THROWS_WITH(select_layers(t, {"cyan"}, LayerOrder::document, "test.svg"),
                      Contains("--layer cyan") && Contains("'2 outline' (number 2)") && Contains("'!1+S25 fill'"));
    CHECK_THROWS_AS(select_layers(t, {"% notes"}, LayerOrder::document, "test.svg"), InputError);
}

TEST_CASE("vpype's multi-layer files read as their layers", "[planner][layers]") {
    const Trace cmyk = read_drawing_file(kSvg + "vpype-cmyk_file1.svg");
    std::vector<std::string> names;
    for (const LayerInfo& l : cmyk.layers) names.push_back(l.name + " " + l.colour);
    CHECK(names == std::vector<std::string>{"cyan #00ffff", "magenta #ff00ff", "yellow #ffff00", "black #000000"});
    const Trace two = read_drawing_file(kSvg + "vpype-two_layers_a4.svg");
    REQUIRE(two.layers.size() == 2);
    CHECK(two.layers[0].number == 1);
    CHECK(two.layers[1].colour == "#0000ff");
}
