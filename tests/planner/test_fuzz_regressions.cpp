// Inputs found by the fuzz targets (tests/fuzz, docs/fuzzing.md), kept as regression tests.
#include <catch2/catch.hpp>

#include <cstdint>
#include <cstring>
#include <functional>
#include <string>

#include <nlohmann/json.hpp>

#include "ductus/planner/drawing_io.hpp"
#include "ductus/planner/errors.hpp"
#include "ductus/planner/rmdn_model.hpp"

using namespace ductus;
using Catch::Matchers::Contains;

namespace {

rmdn::Model tiny_model() {
    rmdn::Model m;
    m.shape = {5, 3, 1, 2};
    m.net = rmdn::Network<float>(m.shape);
    return m;
}

std::uint32_t u32_at(const std::string& s, std::size_t at) {
    std::uint32_t v;
    std::memcpy(&v, s.data() + at, 4);
    return v;
}

// A model file with its JSON header edited and `floats` bytes of arrays, checksum recomputed: every
// check after the checksum is reached.
std::string with_header(const std::string& file, const std::function<void(nlohmann::json&)>& edit, std::size_t float_bytes) {
    const std::uint32_t len = u32_at(file, 12);
    nlohmann::json h = nlohmann::json::parse(file.substr(16, len));
    edit(h);
    const std::string text = h.dump();
    std::string out = file.substr(0, 12);
    const auto n = static_cast<std::uint32_t>(text.size());
    out.append(reinterpret_cast<const char*>(&n), 4);
    out += text;
    out.append(float_bytes, '\0');
    const std::uint64_t sum = rmdn::fnv1a64(out);
    out.append(reinterpret_cast<const char*>(&sum), 8);
    return out;
}

std::string model_error(const std::string& bytes) {
    try {
        (void)rmdn::parse_model(bytes, "fuzz.rmdn");
    } catch (const InputError& e) {
        return e.what();
    }
    return "no error";
}

}  // namespace

TEST_CASE("fuzz: model headers with missing or mistyped fields are InputErrors", "[fuzz][rmdn]") {
    const std::string file = rmdn::serialise_model(tiny_model());
    const std::size_t floats = file.size() - 16 - u32_at(file, 12) - 8;
    REQUIRE_NOTHROW(rmdn::parse_model(with_header(file, [](nlohmann::json&) {}, floats), "fuzz.rmdn"));
    // No "blocks": nlohmann's out_of_range escaped.
    CHECK_THAT(model_error(with_header(file, [](nlohmann::json& h) { h.erase("blocks"); }, floats)),
               Contains("fuzz.rmdn") && Contains("blocks"));
    // A block that is not an object: type_error escaped.
    CHECK_THAT(model_error(with_header(file, [](nlohmann::json& h) { h["blocks"][0] = 7; }, floats)), Contains("blocks"));
    // Out-of-range numbers where integers belong (a float → int conversion that overflows is UB).
    CHECK_THAT(model_error(with_header(file, [](nlohmann::json& h) { h["architecture"]["hidden"] = 1e300; }, floats)),
               Contains("architecture"));
    CHECK_THAT(model_error(with_header(file, [](nlohmann::json& h) { h["architecture"]["layers"] = -1e300; }, floats)),
               Contains("architecture"));
    CHECK_THAT(model_error(with_header(file, [](nlohmann::json& h) { h["arrays"][0]["count"] = 1e300; }, floats)),
               Contains("arrays"));
    CHECK_THAT(model_error(with_header(file, [](nlohmann::json& h) { h["arrays"][0]["count"] = -3; }, floats)),
               Contains("arrays"));
}

TEST_CASE("fuzz: array counts that overflow the file size are refused", "[fuzz][rmdn]") {
    const std::string file = rmdn::serialise_model(tiny_model());
    // 4 × 2^62 wraps to 0: the size check passed and the reader then copied 2^64 bytes.
    const std::string bad = with_header(file, [](nlohmann::json& h) { h["arrays"][0]["count"] = std::uint64_t{1} << 62; }, 0);
    CHECK_THAT(model_error(bad), Contains("fuzz.rmdn") && Contains("truncated"));
}

TEST_CASE("fuzz: huge architectures are refused before anything is allocated", "[fuzz][rmdn]") {
    const std::string file = rmdn::serialise_model(tiny_model());
    const std::size_t floats = file.size() - 16 - u32_at(file, 12) - 8;
    // A small file claiming a 2^20-unit LSTM: the network (terabytes) was allocated before the weight
    // count was compared with the file.
    const std::string big = with_header(file, [](nlohmann::json& h) {
        h["architecture"]["hidden"] = 1 << 20;
        h["blocks"] = nlohmann::json::array({{{"rows", 4 << 20}, {"cols", 5 + (1 << 20)}}, {{"rows", 4 << 20}, {"cols", 1}},
                                             {{"rows", 12}, {"cols", 1 << 20}}, {{"rows", 12}, {"cols", 1}}});
    }, floats);
    CHECK_THAT(model_error(big), Contains("fuzz.rmdn"));
    // 4 × hidden overflowed int in the parameter layout.
    const std::string overflow = with_header(file, [](nlohmann::json& h) { h["architecture"]["hidden"] = 1 << 30; }, floats);
    CHECK_THAT(model_error(overflow), Contains("architecture"));
    const std::string layers = with_header(file, [](nlohmann::json& h) { h["architecture"]["layers"] = 2'000'000'000; }, floats);
    CHECK_THAT(model_error(layers), Contains("architecture"));
}

TEST_CASE("fuzz: <use> fan-out cannot expand an SVG exponentially", "[fuzz][svg]") {
    // Ten levels of groups each using the previous one ten times: 10^10 element visits, no points
    // drawn, so the point budget never stopped it (a hang).
    std::string doc = R"(<svg xmlns="http://www.w3.org/2000/svg" width="10mm" height="10mm"><defs><g id="g0"/>)";
    for (int level = 1; level <= 10; ++level) {
        doc += "<g id=\"g" + std::to_string(level) + "\">";
        for (int k = 0; k < 10; ++k) doc += "<use href=\"#g" + std::to_string(level - 1) + "\"/>";
        doc += "</g>";
    }
    doc += R"(</defs><use href="#g10"/><path d="M0 0 L1 1"/></svg>)";
    try {
        (void)read_drawing(doc, "fuzz.svg", DrawingFormat::Svg);
        FAIL("expected an InputError");
    } catch (const InputError& e) {
        CHECK_THAT(std::string(e.what()), Contains("fuzz.svg") && Contains("<use>"));
    }
    // Moderate reuse still reads: one symbol used 200 times.
    std::string ok = R"(<svg xmlns="http://www.w3.org/2000/svg" width="10mm" height="10mm"><defs><g id="dot"><path d="M0 0 L0.1 0"/></g></defs>)";
    for (int k = 0; k < 200; ++k) ok += "<use href=\"#dot\" x=\"" + std::to_string(k % 10) + "\" y=\"" + std::to_string(k / 10) + "\"/>";
    ok += "</svg>";
    CHECK(read_drawing(ok, "ok.svg", DrawingFormat::Svg).strokes.size() == 200);
}

TEST_CASE("fuzz: JSON number literals beyond double are InputErrors, not out_of_range", "[fuzz][json]") {
    // fuzz_machine: nlohmann's parser throws out_of_range 406 (not a parse_error) for a literal such
    // as 2e999; the readers caught only parse_error. Same check for the 000000book reader.
    CHECK_THROWS_AS(read_drawing(R"({"gml": {"tag": 2e999}})", "fuzz.json", DrawingFormat::Json000000book), InputError);
    CHECK_THROWS_AS(read_drawing(R"({"gml": -2e999})", "fuzz.json", DrawingFormat::Json000000book), InputError);
}
