// End-to-end: ductus machines, compile (G-code, EBB, set-points, report, preview, guard) and sample --machine.
#include <catch2/catch.hpp>

#include <algorithm>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>
#include <pugixml.hpp>

#include "ductus/firmware_link/framing.h"
#include "ductus/motion/machine.hpp"
#include "ductus/planner/plan_json.hpp"
#include "ductus/planner/trajectory.hpp"
#include "ductus/planner/trajectory_io.hpp"
#include "support/run_command.hpp"

using namespace ductus;
using namespace ductus::test;
using Catch::Matchers::Contains;

namespace {
const std::string kLoops = std::string(DUCTUS_SOURCE_DATA_DIR) + "/examples/loops.plan.json";

/// The example moved by (dx, dy) mm, written to `path`.
void write_moved_example(const std::string& path, Vec2 by) {
    Plan p = parse_plan(slurp(kLoops));
    for (Gesture& g : p.gestures)
        for (Vec2& v : g.targets) v += by;
    std::ofstream(path) << serialize_plan(p);
}
}  // namespace

TEST_CASE("ductus machines lists the presets", "[cli][machines]") {
    const auto r = run_ductus("machines");
    REQUIRE(r.exit_code == 0);
    for (const char* name : {"axidraw", "axidraw-a3", "axidraw-xlx", "axidraw-minikit", "axidraw-a2", "axidraw-a1", "axidraw-b6",
                             "grbl-servo", "grbl-z", "marlin-polargraph", "scara", "fivebar"})
        CHECK_THAT(r.out, Contains(name));
    const auto j = run_ductus("machines --json");
    REQUIRE(j.exit_code == 0);
    const auto list = nlohmann::json::parse(j.out);
    CHECK(list.size() == 12);
    CHECK(list[0].contains("dialect"));
    const auto show = run_ductus("machines --show axidraw");
    REQUIRE(show.exit_code == 0);
    CHECK(nlohmann::json::parse(show.out)["kinematics"]["kind"] == "corexy");
}

TEST_CASE("compile writes G-code and a report with the documented fields", "[cli][compile]") {
    TempDir dir;
    const auto r = run_ductus("compile " + kLoops + " --machine grbl-servo --format gcode -o " + dir.file("out.gcode") +
                              " --report " + dir.file("report.json") + " --svg " + dir.file("preview.svg"));
    REQUIRE(r.exit_code == 0);
    const std::string g = slurp(dir.file("out.gcode"));
    CHECK_THAT(g, Contains("G21\n") && Contains("G90\n") && Contains("\nG1 X") && Contains("M5\nG4 P0.150\nG1 X") && Contains("M3 S") &&
                      Contains("M5") && Contains("G4 P"));
    const auto rep = nlohmann::json::parse(slurp(dir.file("report.json")));
    for (const char* key : {"duration_s", "time_scale", "binding_limit", "chord_error_mm", "pen_down_mm", "pen_up_mm", "actuators"})
        CHECK(rep.contains(key));
    CHECK(rep["time_scale"].get<double>() >= 1.0);
    CHECK(rep["duration_s"].get<double>() > 0.0);
    CHECK(rep["chord_error_mm"].get<double>() <= 0.005 + 1e-12);
    CHECK(rep["actuators"].size() == 2);
    pugi::xml_document svg;
    CHECK(svg.load_file(dir.file("preview.svg").c_str()));
}

TEST_CASE("compile speaks EBB for the AxiDraw and set-points for the arms", "[cli][compile]") {
    TempDir dir;
    const auto e = run_ductus("compile " + kLoops + " --machine axidraw -o " + dir.file("out.ebb") + " --json");
    REQUIRE(e.exit_code == 0);
    const std::string ebb = slurp(dir.file("out.ebb"));
    CHECK(ebb.rfind("EM,", 0) == 0);
    CHECK_THAT(ebb, Contains("\nSM,") && Contains("\nSP,0,") && Contains("\nSP,1,"));
    // One command per LF-ended line, as wc -l and head read it (the link sends the board its CR).
    CHECK(ebb.find('\r') == std::string::npos);
    CHECK(ebb.back() == '\n');
    CHECK(static_cast<long>(std::count(ebb.begin(), ebb.end(), '\n')) == nlohmann::json::parse(e.out)["commands"].get<long>());
    CHECK(nlohmann::json::parse(e.out)["format"] == "ebb");
    const auto s = run_ductus("compile " + kLoops + " --machine scara -o " + dir.file("arm.csv"));
    REQUIRE(s.exit_code == 0);
    CHECK(slurp(dir.file("arm.csv")).rfind("t,q1,q2,pen\n", 0) == 0);
    const auto jl = run_ductus("compile " + kLoops + " --machine fivebar -o " + dir.file("arm.jsonl"));
    REQUIRE(jl.exit_code == 0);
    std::istringstream lines(slurp(dir.file("arm.jsonl")));
    std::string first;
    std::getline(lines, first);
    CHECK(nlohmann::json::parse(first).contains("q"));
    // a G-code machine cannot take EBB commands
    const auto wrong = run_ductus("compile " + kLoops + " --machine grbl-servo --format ebb -o " + dir.file("no.ebb"));
    CHECK(wrong.exit_code == 2);
    CHECK_FALSE(std::filesystem::exists(dir.file("no.ebb")));
}

TEST_CASE("the work-area guard refuses before writing anything, --clip opts out", "[cli][compile][errors]") {
    TempDir dir;
    // The example in its own coordinates has y < 0: outside every Cartesian bed.
    const auto r = run_ductus("compile " + kLoops + " --machine grbl-servo --fit none -o " + dir.file("out.gcode") +
                              " --report " + dir.file("r.json"));
    CHECK(r.exit_code == 2);
    CHECK_THAT(r.err, Contains("does not fit machine 'grbl-servo'") && Contains("spans x") && Contains("--clip"));
    CHECK_FALSE(std::filesystem::exists(dir.file("out.gcode")));
    CHECK_FALSE(std::filesystem::exists(dir.file("r.json")));
    const auto c = run_ductus("compile " + kLoops + " --machine grbl-servo --fit none --clip -o " + dir.file("out.gcode") +
                              " --report " + dir.file("r.json"));
    CHECK(c.exit_code == 0);
    CHECK(nlohmann::json::parse(slurp(dir.file("r.json")))["clipped_samples"].get<int>() > 0);
}

TEST_CASE("bad machines exit 2 naming the field or listing the presets", "[cli][compile][errors]") {
    TempDir dir;
    const auto unknown = run_ductus("compile " + kLoops + " --machine nonesuch -o " + dir.file("o"));
    CHECK(unknown.exit_code == 2);
    CHECK_THAT(unknown.err, Contains("nonesuch") && Contains("axidraw"));
    auto j = motion::machine_to_json(motion::preset("grbl-servo"));
    j["actuators"][0]["acceleration"] = 0;
    std::ofstream(dir.file("bad.json")) << j.dump();
    const auto bad = run_ductus("compile " + kLoops + " --machine " + dir.file("bad.json") + " -o " + dir.file("o"));
    CHECK(bad.exit_code == 2);
    CHECK_THAT(bad.err, Contains("bad.json") && Contains("actuators[0].acceleration"));
    CHECK_FALSE(std::filesystem::exists(dir.file("o")));
}

TEST_CASE("fit none keeps the input's millimetres, sample --machine gives the planned program", "[cli][compile][sample]") {
    TempDir dir;
    write_moved_example(dir.file("moved.json"), {100, 100});
    const auto c = run_ductus("compile " + dir.file("moved.json") + " --machine grbl-servo --fit none -o " + dir.file("o.gcode") +
                              " --report " + dir.file("r.json"));
    REQUIRE(c.exit_code == 0);
    const auto rep = nlohmann::json::parse(slurp(dir.file("r.json")));
    // the plan's own samples bound the drawn path
    const Trajectory own = sample_plan(parse_plan(slurp(dir.file("moved.json"))), 1000.0);
    double min_x = 1e9, max_y = -1e9;
    for (const Sample& s : own.samples) {
        min_x = std::min(min_x, s.position.x);
        max_y = std::max(max_y, s.position.y);
    }
    CHECK(rep["bbox_mm"]["min"][0].get<double>() == Approx(min_x).margin(1e-9));
    CHECK(rep["bbox_mm"]["max"][1].get<double>() == Approx(max_y).margin(1e-9));

    const auto s = run_ductus("sample " + dir.file("moved.json") + " --machine grbl-servo --fit none --rate 500 -o " +
                              dir.file("planned.csv"));
    REQUIRE(s.exit_code == 0);
    const Trajectory planned = trajectory_from_csv(slurp(dir.file("planned.csv")));
    CHECK(planned.end_time() == Approx(rep["duration_s"].get<double>()).margin(2.0 / 500));
    // the planned program starts and ends at the machine's home with the pen up
    CHECK(planned.samples.front().position == motion::preset("grbl-servo").home);
    CHECK_FALSE(planned.samples.back().pen_down);
    // its pen-down samples lie on the plan's own path (same millimetres, slower clock)
    bool any_down = false;
    for (const Sample& p : planned.samples) {
        if (!p.pen_down) continue;
        any_down = true;
        double best = 1e9;
        for (const Sample& o : own.samples) best = std::min(best, distance(o.position, p.position));
        CHECK(best < 0.2);
        if (best >= 0.2) break;
    }
    CHECK(any_down);
}

TEST_CASE("compile accepts a trajectory CSV", "[cli][compile]") {
    TempDir dir;
    REQUIRE(run_ductus("sample " + kLoops + " --rate 1000 -o " + dir.file("t.csv")).exit_code == 0);
    const auto r = run_ductus("compile " + dir.file("t.csv") + " --machine grbl-z -o " + dir.file("o.gcode") + " --json");
    REQUIRE(r.exit_code == 0);
    const auto rep = nlohmann::json::parse(r.out);
    CHECK(rep["gestures"] == 2);
    CHECK_THAT(slurp(dir.file("o.gcode")), Contains("G1 Z"));
}

TEST_CASE("sample --fit none without a machine is the plan's own trajectory, --fit page needs one", "[cli][sample]") {
    TempDir dir;
    REQUIRE(run_ductus("sample " + kLoops + " --rate 300 -o " + dir.file("a.csv")).exit_code == 0);
    REQUIRE(run_ductus("sample " + kLoops + " --rate 300 --fit none -o " + dir.file("b.csv")).exit_code == 0);
    CHECK(slurp(dir.file("a.csv")) == slurp(dir.file("b.csv")));
    const auto r = run_ductus("sample " + kLoops + " --fit page -o " + dir.file("c.csv"));
    CHECK(r.exit_code == 2);
    CHECK_THAT(r.err, Contains("--machine"));
    CHECK_FALSE(std::filesystem::exists(dir.file("c.csv")));
}

TEST_CASE("compile writes set-points as framed binary messages that decode to the CSV", "[cli][compile][frames]") {
    TempDir dir;
    REQUIRE(run_ductus("compile " + kLoops + " --machine scara -o " + dir.file("p.csv")).exit_code == 0);
    REQUIRE(run_ductus("compile " + kLoops + " --machine scara -o " + dir.file("p.frames")).exit_code == 0);
    REQUIRE(run_ductus("compile " + kLoops + " --machine scara --encoding frames -o " + dir.file("p.out")).exit_code == 0);
    const std::string bytes = slurp(dir.file("p.frames"));
    CHECK(bytes == slurp(dir.file("p.out")));
    // Decode with the MCU side's parser: every frame valid, sequence numbers 0, 1, … mod 256.
    std::vector<dl_setpoint> decoded;
    dl_parser parser;
    dl_parser_init(&parser);
    for (const char c : bytes) {
        const dl_parse_result r = dl_parser_feed(&parser, static_cast<std::uint8_t>(c));
        REQUIRE(r != DL_PARSE_ERROR);
        if (r != DL_PARSE_FRAME) continue;
        REQUIRE(dl_parser_seq(&parser) == static_cast<std::uint8_t>(decoded.size()));
        dl_setpoint sp{};
        REQUIRE(dl_setpoint_decode(dl_parser_payload(&parser), dl_parser_payload_len(&parser), &sp) == 1);
        decoded.push_back(sp);
    }
    std::istringstream csv(slurp(dir.file("p.csv")));
    std::string line;
    std::getline(csv, line);
    CHECK(line == "t,q1,q2,pen");
    std::size_t i = 0;
    while (std::getline(csv, line)) {
        REQUIRE(i < decoded.size());
        double t = 0, q1 = 0, q2 = 0;
        int pen = 0;
        REQUIRE(std::sscanf(line.c_str(), "%lf,%lf,%lf,%d", &t, &q1, &q2, &pen) == 4);
        CHECK(decoded[i].index == i);
        CHECK(decoded[i].t_us == Approx(t * 1e6).margin(1.0));
        CHECK(decoded[i].joints == 2);
        CHECK(decoded[i].q[0] == Approx(q1 * 1e6).margin(1.0));
        CHECK(decoded[i].q[1] == Approx(q2 * 1e6).margin(1.0));
        CHECK(decoded[i].pen == pen);
        ++i;
    }
    CHECK(i == decoded.size());
    CHECK(i > 1000);
    // Not for G-code machines.
    CHECK(run_ductus("compile " + kLoops + " --machine grbl-servo --encoding frames -o " + dir.file("g.out")).exit_code == 2);
    CHECK_FALSE(std::filesystem::exists(dir.file("g.out")));
}

TEST_CASE("plot estimates a G-code file's time as the compiler planned it, and the simulator agrees", "[cli][compile][plot]") {
    TempDir dir;
    const auto c = run_ductus("compile " + kLoops + " --machine grbl-servo -o " + dir.file("l.gcode") + " --json");
    REQUIRE(c.exit_code == 0);
    const double planned = nlohmann::json::parse(c.out)["duration_s"].get<double>();
    const auto p = run_ductus("plot " + dir.file("l.gcode") + " --machine grbl-servo --port sim:grbl --json --no-progress", 120);
    INFO(p.err);
    REQUIRE(p.exit_code == 0);
    const auto j = nlohmann::json::parse(p.out);
    // The file carries no times: plot re-derives them with the firmware model of the feeds.
    CHECK(j["estimated_s"].get<double>() == Approx(planned).epsilon(0.002));
    // Executed on the simulated GRBL in virtual time, connection and settings check included.
    CHECK(j["duration_s"].get<double>() == Approx(planned).epsilon(0.02));
}
