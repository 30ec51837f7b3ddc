#include <catch2/catch.hpp>

#include "ductus/firmware_link/gcode_state.hpp"
#include "ductus/firmware_link/grbl_protocol.hpp"

using namespace ductus::link;

TEST_CASE("GRBL response lines are classified") {
    CHECK(parse_grbl_line("ok\r").kind == GrblLineKind::Ok);
    const auto e = parse_grbl_line("error:20");
    CHECK(e.kind == GrblLineKind::Error);
    CHECK(e.code == 20);
    CHECK(std::string(grbl_error_message(20)).starts_with("Unsupported command"));
    CHECK(std::string(grbl_error_message(11)).starts_with("Line overflow"));
    const auto a = parse_grbl_line("ALARM:2");
    CHECK(a.kind == GrblLineKind::Alarm);
    CHECK(std::string(grbl_alarm_message(2)).starts_with("Soft limit"));
    const auto w = parse_grbl_line("Grbl 1.1h ['$' for help]");
    CHECK(w.kind == GrblLineKind::Welcome);
    CHECK(w.version == "1.1h");
    const auto m = parse_grbl_line("[MSG:'$H'|'$X' to unlock]");
    CHECK(m.kind == GrblLineKind::Message);
    CHECK(m.text == "'$H'|'$X' to unlock");
    const auto s = parse_grbl_line("$120=1000.000");
    CHECK(s.kind == GrblLineKind::Setting);
    CHECK(s.setting == 120);
    CHECK(s.value == Approx(1000));
    CHECK(parse_grbl_line("[GC:G0 G54 G17 G21 G90 G94 M5 M9 T0 F0 S0]").kind == GrblLineKind::Other);
}

TEST_CASE("status reports are parsed") {
    const auto l = parse_grbl_line("<Hold:0|MPos:10.500,-2.250,1.000|Bf:15,128|FS:1200,750|WCO:1.000,2.000,0.000>");
    REQUIRE(l.kind == GrblLineKind::Status);
    CHECK(l.status.state == "Hold:0");
    CHECK(l.status.base_state() == "Hold");
    REQUIRE(l.status.mpos);
    CHECK(l.status.mpos->x == Approx(10.5));
    CHECK(l.status.mpos->y == Approx(-2.25));
    CHECK(l.status.feed == Approx(1200));
    CHECK(l.status.spindle == Approx(750));
    CHECK(*l.status.planner_free == 15);
    CHECK(*l.status.rx_free == 128);
    REQUIRE(l.status.wco);
    CHECK(l.status.wco->y == Approx(2));
    CHECK(parse_grbl_line("<Idle|MPos:1,x,3>").kind == GrblLineKind::Other);
    CHECK(parse_grbl_line("<Idle|WPos:1,2,3|FS:0,0>").kind == GrblLineKind::Status);
    for (const auto s : {"<Door:1|MPos:0,0,0>", "<Jog|MPos:0,0,0>", "<Sleep|MPos:0,0,0>", "<Home|MPos:0,0,0>", "<Check|MPos:0,0,0>"}) {
        CHECK(parse_grbl_line(s).kind == GrblLineKind::Status);
    }
}

TEST_CASE("status reports garbled on the line are not taken for positions (the fault soak's garbled bytes)") {
    // Without a position field the report used to read as (0, 0, 0): a stop "placed" at the origin.
    CHECK(parse_grbl_line("<Idle|MPo#:105.415,175.583,0.000|FS:0,0>").kind == GrblLineKind::Other);
    CHECK(parse_grbl_line("<Idle|FS:0,0>").kind == GrblLineKind::Other);
    // A state GRBL does not have.
    CHECK(parse_grbl_line("<Id#e|MPos:1.000,2.000,0.000|FS:0,0>").kind == GrblLineKind::Other);
    CHECK(parse_grbl_line("<|MPos:1.000,2.000,0.000>").kind == GrblLineKind::Other);
}

TEST_CASE("line length and synchronous commands follow GRBL's rules") {
    CHECK(grbl_canonical_length_text("G1 X1 (comment) Y2 ; tail") == "G1X1Y2");
    CHECK(grbl_is_synchronous("$120=500"));
    CHECK(grbl_is_synchronous("G10 L20 P1 X0"));
    CHECK(grbl_is_synchronous("G28.1"));
    CHECK_FALSE(grbl_is_synchronous("G1 X1 F100"));
}

TEST_CASE("modal state follows positions, pen and feed, the resume preamble restores them") {
    const std::vector<std::string> lines = {"G21 G90", "M5", "G0 X10 Y10", "M3 S1000", "G4 P0.15",
                                            "G1 X20 Y10 F1200", "G1 X20 Y20", "M5", "G0 X0 Y0"};
    const auto st = gcode_states(lines);
    REQUIRE(st.size() == lines.size() + 1);
    CHECK(st[6].x == Approx(20));
    CHECK(st[6].spindle == Approx(1000));
    CHECK(st[6].feed == Approx(1200));
    CHECK(st[8].spindle == 0);
    const auto pre = resume_preamble(lines, st, ResumePoint{6, false, {}});
    const std::vector<std::string> want = {"G21 G90", "M5", "G0 X20 Y10", "M3 S1000", "G4 P0.15", "F1200"};
    CHECK(pre == want);
    // On a line end inside the window: the device at (20, 10) with the pen down → continue at line 6.
    const auto at = locate_resume_point(lines, st, 4, 8, GrblPosition{20, 10, 0}, 1000);
    REQUIRE(at);
    CHECK(at->line == 6);
    CHECK_FALSE(at->mid_line);
    const auto mid = locate_resume_point(lines, st, 4, 8, GrblPosition{20, 15, 0}, 1000);
    REQUIRE(mid);
    CHECK(mid->line == 6);
    CHECK(mid->mid_line);
    CHECK_FALSE(locate_resume_point(lines, st, 4, 8, GrblPosition{50, 50, 0}, 1000));
}

TEST_CASE("G-code words without spaces parse (no hexadecimal surprises)") {
    GcodeState st;
    apply_gcode_line(st, "G0X12.5Y-3");
    CHECK(st.x == Approx(12.5));
    CHECK(st.y == Approx(-3));
    apply_gcode_line(st, "G0 X0 Y0");
    CHECK(st.x == 0);
    CHECK(st.y == 0);
}

TEST_CASE("gcode_words reads letters and decimals in order, skipping comments and bare letters") {
    const auto w = gcode_words("g1x0X1 (a comment: G0 X9) y-2.5 z+.5 F ; M5");
    REQUIRE(w.size() == 5);  // F has no number; M5 is behind the ';'
    const std::string letters{w[0].letter, w[1].letter, w[2].letter, w[3].letter, w[4].letter};
    CHECK(letters == "GXXYZ");
    CHECK(w[0].value == 1);
    CHECK(w[1].value == 0);
    CHECK(w[2].value == 1);
    CHECK(w[3].value == -2.5);
    CHECK(w[4].value == 0.5);
    CHECK(gcode_words("").empty());
    CHECK(gcode_words("(only a comment)").empty());
}
