// Inputs found by the fuzz targets (tests/fuzz, docs/fuzzing.md), kept as regression tests.
#include <catch2/catch.hpp>

#include "ductus/motion/machine.hpp"
#include "ductus/planner/errors.hpp"

TEST_CASE("fuzz: a machine profile with a number beyond double is an InputError", "[fuzz][machine]") {
    // fuzz_machine (crash-8a19e9ed…): "22222…0000" with ~200 digits made nlohmann's parser throw
    // out_of_range 406, which parse_machine (catching only parse_error) let escape.
    const std::string big = "2" + std::string(400, '0');
    CHECK_THROWS_AS(ductus::motion::parse_machine(R"({"format": "ductus-machine", "steps_per_mm": )" + big + "}", "fuzz.json"),
                    ductus::InputError);
    CHECK_THROWS_AS(ductus::motion::parse_machine("[1e999]", "fuzz.json"), ductus::InputError);
}
