// Pens for layers: a table's pen by layer, colour or name, else one per layer colour; the sections
// and pauses between them.
#include <catch2/catch.hpp>

#include <nlohmann/json.hpp>

#include "ductus/motion/machine.hpp"
#include "ductus/motion/pens.hpp"
#include "ductus/planner/errors.hpp"

using namespace ductus;
using namespace ductus::motion;
using Catch::Matchers::Contains;

namespace {

LayerInfo layer(const std::string& name, const std::string& colour) {
    LayerInfo l = parse_layer_name(name);
    l.colour = colour;
    return l;
}

}  // namespace

TEST_CASE("without a pen table, layers of one colour share a pen", "[motion][pens]") {
    const std::vector<LayerInfo> layers{layer("a", "#ff0000"), layer("b", "#0000ff"), layer("c", "#ff0000"), layer("d", "")};
    const PenAssignment a = assign_pens(layers, {});
    CHECK(a.layer_pen == std::vector<std::size_t>{0, 1, 0, 2});
    REQUIRE(a.pens.size() == 3);
    CHECK(a.pens[0].name == "red");
    CHECK(a.pens[2].name == "d");
}

TEST_CASE("a pen table matches layers by listed name or number, then colour, then name", "[motion][pens]") {
    const auto table = parse_pens(nlohmann::json::parse(R"({"pens": [
        {"name": "fine black", "colour": "black", "width_mm": 0.1, "layers": ["2"]},
        {"name": "red", "colour": "#f00", "speed_mm_s": 30, "down_percent": 35},
        {"name": "outline"}]})"), "pens.json");
    REQUIRE(table.size() == 3);
    CHECK(table[1].colour == "#ff0000");
    const std::vector<LayerInfo> layers{layer("1 fill", "#ff0000"), layer("2 hatch", "#00ff00"), layer("outline", "#123456"),
                                        layer("other", "#00ff00")};
    const PenAssignment a = assign_pens(layers, table);
    CHECK(a.pens[a.layer_pen[0]].name == "red");
    CHECK(a.pens[a.layer_pen[1]].name == "fine black");
    CHECK(a.pens[a.layer_pen[2]].name == "outline");
    CHECK(a.pens[a.layer_pen[3]].colour == "#00ff00");  // made up for it
    // Sections: a pen change where the pen differs, the table pen's height.
    const auto sections = layer_sections(layers, a);
    REQUIRE(sections.size() == 4);
    CHECK(sections[0].pause == PauseKind::none);
    CHECK(sections[0].pen_down_percent == 35.0);
    CHECK(sections[1].pause == PauseKind::pen_change);
    CHECK_THAT(sections[1].message, Contains("insert pen 2 (fine black, layer '2 hatch')"));
}

TEST_CASE("a layer's '!' pauses with the same pen, +H and +D are the section's", "[motion][pens]") {
    const std::vector<LayerInfo> layers{layer("1", "#000000"), layer("!2+H70+D250", "#000000")};
    const auto sections = layer_sections(layers, assign_pens(layers, {}));
    REQUIRE(sections.size() == 2);
    CHECK(sections[1].pause == PauseKind::pause);
    CHECK(sections[1].pen == sections[0].pen);
    CHECK(sections[1].pen_down_percent == 70.0);
    CHECK(sections[1].delay_s == Approx(0.25));
}

TEST_CASE("bad pen tables are refused naming the field", "[motion][pens]") {
    CHECK_THROWS_WITH(parse_pens(nlohmann::json::parse(R"({"pens": [{"colour": "mauve-ish"}]})"), "p.json"),
                      Contains("p.json: pens[0].colour: not a colour"));
    CHECK_THROWS_WITH(parse_pens(nlohmann::json::parse(R"([{"name": "x", "speed": 3}])"), "p.json"), Contains("pens[0].speed: unknown field"));
    CHECK_THROWS_WITH(parse_pens(nlohmann::json::parse(R"([{"down_percent": 120}])"), "p.json"), Contains("pens[0].down_percent"));
}

TEST_CASE("a machine profile carries its park position and pens", "[motion][pens][machine]") {
    MachineProfile m = load_machine("grbl-servo");
    nlohmann::json j = machine_to_json(m);
    j["pen_change"] = {{"park", {5.0, 200.0}}, {"pens", {{{"name", "blue"}, {"colour", "blue"}}}}};
    const MachineProfile p = parse_machine(j.dump(), "custom.json");
    CHECK(p.park() == Vec2{5.0, 200.0});
    REQUIRE(p.pen_change.pens.size() == 1);
    CHECK(p.pen_change.pens[0].colour == "#0000ff");
    CHECK(parse_machine(machine_to_json(p).dump(), "again.json") == p);
    j["pen_change"]["park"] = {5000.0, 0.0};
    CHECK_THROWS_WITH(parse_machine(j.dump(), "custom.json"), Contains("pen_change.park"));
    CHECK(m.park() == m.home);
}
