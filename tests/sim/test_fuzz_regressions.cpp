// Inputs found by the fuzz targets (tests/fuzz, docs/fuzzing.md), kept as regression tests.
#include <catch2/catch.hpp>

#include <cmath>
#include <string>

#include "ductus/sim/sim_grbl.hpp"

using namespace ductus::sim;
using Catch::Matchers::Contains;

namespace {

std::string answer(SimGrbl& grbl, const std::string& line) {
    (void)grbl.take_output();
    grbl.receive(line + "\n");
    grbl.advance_to(grbl.now() + 0.1);
    return grbl.take_output();
}

}  // namespace

TEST_CASE("fuzz: G-code words with numbers beyond int are unsupported commands", "[fuzz][sim]") {
    // fuzz_sim_gcode: "G99999999999" converted 1e11 to int (UB) before looking the command up.
    SimGrbl grbl;
    grbl.advance_to(0.1);
    CHECK_THAT(answer(grbl, "G99999999999"), Contains("error:20"));
    CHECK_THAT(answer(grbl, "M-99999999999.5"), Contains("error:20"));
    CHECK_THAT(answer(grbl, "G1X1F600"), Contains("ok"));
    CHECK_THAT(answer(grbl, "N99999999999G1X2"), Contains("error:"));  // line number out of range
}

TEST_CASE("fuzz: arcs with a radius below half the arc tolerance are one straight segment", "[fuzz][sim]") {
    // fuzz_sim_gcode: the segment count was NaN (sqrt of a negative) converted to an unsigned int (UB).
    SimGrbl grbl;
    grbl.advance_to(0.1);
    CHECK_THAT(answer(grbl, "G21G90G0X1Y1"), Contains("ok"));
    CHECK_THAT(answer(grbl, "G2X1Y1.0001I0J0.00005F100"), Contains("ok"));
    grbl.advance_to(grbl.now() + 1.0);
    const Axes p = grbl.machine_position();  // within one step (1/250 mm by default) of the target
    CHECK(p[0] == Approx(1.0).margin(0.005));
    CHECK(p[1] == Approx(1.0001).margin(0.005));
}

TEST_CASE("fuzz: negative setting numbers are invalid statements", "[fuzz][sim]") {
    // "$-99999999999=1" passed the "> 255" check and converted -1e11 to int (UB).
    SimGrbl grbl;
    grbl.advance_to(0.1);
    CHECK_THAT(answer(grbl, "$-99999999999=1"), Contains("error:3"));
    CHECK_THAT(answer(grbl, "$-1=1"), Contains("error:3"));
    CHECK_THAT(answer(grbl, "$110=1000"), Contains("ok"));
}

TEST_CASE("fuzz: integer settings beyond a byte are kept as GRBL keeps them, in a byte", "[fuzz][sim]") {
    // fuzz_sim_grbl (session 3, two inputs): "$10=3001300000" stored 3.0e9, and the next status
    // report converted the status mask to int (UB). GRBL stores integer settings as uint8_t.
    SimGrbl grbl;
    grbl.advance_to(0.1);
    CHECK_THAT(answer(grbl, "$10=3001300000"), Contains("ok"));
    CHECK(grbl.settings().get(10) == 3001300000.0 - 11723828.0 * 256.0);  // the low byte: 32
    CHECK_THAT(answer(grbl, "?"), Contains("<Idle|"));
    CHECK_THAT(answer(grbl, "$10=105777777777"), Contains("ok"));
    CHECK(grbl.settings().get(10) == std::fmod(105777777777.0, 256.0));
    CHECK_THAT(answer(grbl, "?"), Contains("<Idle|"));
    CHECK_THAT(answer(grbl, "$10=2"), Contains("ok"));
    CHECK(grbl.settings().get(10) == 2.0);
}

TEST_CASE("fuzz: targets beyond the step counters' range do not move the machine", "[fuzz][sim]") {
    // fuzz_sim_grbl: Y1.07e34 overflowed llround(target × steps/mm) and negating the delta (UB).
    SimGrbl grbl;
    grbl.advance_to(0.1);
    CHECK_THAT(answer(grbl, "G21G90G1X12Y10666666666666666666666666666666666F3000"), Contains("ok"));
    grbl.advance_to(grbl.now() + 1.0);
    const Axes p = grbl.machine_position();
    CHECK(p[0] == 0.0);
    CHECK(p[1] == 0.0);
    CHECK_THAT(answer(grbl, "G1X1Y1F3000"), Contains("ok"));
}
