// End-to-end: ductus plot of compiled files on the simulators: EBB timing, dialect refusals, the
// machine inferred from the program, and journals of other plots kept.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <utility>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "ductus/motion/machine.hpp"
#include "ductus/planner/plan_json.hpp"
#include "support/run_command.hpp"

using namespace ductus;
using namespace ductus::test;
using Catch::Matchers::Contains;

namespace {
const std::string kLoops = std::string(DUCTUS_SOURCE_DATA_DIR) + "/examples/loops.plan.json";

/// `ductus compile` of the example for `machine` to `out`; the report's JSON.
nlohmann::json compile_to(const std::string& machine, const std::string& out, const std::string& input = kLoops) {
    const auto c = run_ductus("compile " + input + " --machine " + machine + " -o " + out + " --json");
    INFO(c.err);
    REQUIRE(c.exit_code == 0);
    return nlohmann::json::parse(c.out);
}

/// A smaller drawing than the example (its first gestures), so plots on the simulators stay quick.
std::string small_drawing(const TempDir& dir) {
    Plan p = parse_plan(slurp(kLoops));
    p.gestures.resize(std::min<std::size_t>(p.gestures.size(), 3));
    const std::string path = dir.file("small.plan.json");
    std::ofstream(path) << serialize_plan(p);
    return path;
}

void write_file(const std::string& path, const std::string& text) { std::ofstream(path, std::ios::binary) << text; }

/// A finished plot's journal made unfinished: its "done" record dropped.
std::string unfinished(const std::string& journal) {
    std::istringstream in(journal);
    std::string line, out;
    while (std::getline(in, line))
        if (line.find("\"done\"") == std::string::npos) out += line + "\n";
    return out;
}
}  // namespace

TEST_CASE("plot times an EBB file from its commands, as the compiler planned it", "[cli][plot][ebb]") {
    TempDir dir;
    const std::string ebb = dir.file("s.ebb");
    const auto rep = compile_to("axidraw", ebb, small_drawing(dir));
    const double planned = rep["duration_s"].get<double>();
    REQUIRE(planned > 1.0);
    const auto p = run_ductus("plot " + ebb + " --machine axidraw --port sim:ebb --json --no-progress", 120);
    INFO(p.err);
    REQUIRE(p.exit_code == 0);
    const auto j = nlohmann::json::parse(p.out);
    CHECK(j["completed"] == true);
    CHECK(j["lines_sent"].get<long>() == rep["commands"].get<long>());
    // Within a millisecond per command of the compiler's plan (it is on the same 1 ms grid).
    CHECK(std::abs(j["estimated_s"].get<double>() - planned) <= 1e-3 * rep["commands"].get<double>());
    CHECK(j["estimated_s"].get<double>() == Approx(planned).margin(1e-6));
    // The files with one command per LF-ended line still run on `ductus sim run`.
    const auto s = run_ductus("sim run " + ebb + " --machine axidraw --json", 120);
    INFO(s.err);
    REQUIRE(s.exit_code == 0);
    CHECK(nlohmann::json::parse(s.out)["lines"].get<long>() == rep["commands"].get<long>());
}

TEST_CASE("plot times hand-written EBB commands, CRLF, LF and CR endings all plot", "[cli][plot][ebb]") {
    TempDir dir;
    const motion::MachineProfile m = motion::preset("axidraw");
    // SP without a delay lasts the profile's settle time; LM its 25 kHz ticks (40 steps at 1/128
    // step per tick: 5120 ticks); set-up nothing.
    const std::string cmds[] = {"EM,1,1", "SC,4,16000", "SP,0", "SM,250,200,-200", "SP,1,120", "LM,16777216,40,0,16777216,-40,0", "SP,1", "EM,0,0"};
    const double expected = m.pen.lower_s + 0.25 + 0.12 + 5120.0 / 25000.0 + m.pen.lift_s;
    for (const std::string end : {"\r\n", "\n", "\r"}) {
        std::string text;
        for (const auto& c : cmds) text += c + end;
        write_file(dir.file("h.ebb"), text);
        const auto p = run_ductus("plot " + dir.file("h.ebb") + " --machine axidraw --port sim:ebb --json --no-progress " +
                                  "--journal " + dir.file("h.journal"), 60);
        INFO(p.err);
        REQUIRE(p.exit_code == 0);
        const auto j = nlohmann::json::parse(p.out);
        CHECK(j["completed"] == true);
        CHECK(j["lines_sent"].get<long>() == static_cast<long>(std::size(cmds)));
        CHECK(j["estimated_s"].get<double>() == Approx(expected).margin(1e-9));
    }
    write_file(dir.file("bad.ebb"), "EM,1,1\nSM,fast,1,1\n");
    const auto bad = run_ductus("plot " + dir.file("bad.ebb") + " --machine axidraw --port sim:ebb --no-progress");
    CHECK(bad.exit_code == 2);
    CHECK_THAT(bad.err, Contains("bad.ebb") && Contains("command 2") && Contains("'SM,fast,1,1'"));
    CHECK_FALSE(std::filesystem::exists(dir.file("bad.ebb.journal")));
}

TEST_CASE("plot refuses a file of the other dialect before connecting, and keeps the journal there", "[cli][plot][errors]") {
    TempDir dir;
    compile_to("axidraw", dir.file("l.ebb"));
    compile_to("grbl-servo", dir.file("l.gcode"));
    const std::string other = "{\"format\":\"ductus-journal\",\"protocol\":\"grbl\",\"lines\":[\"G0 X1\"],\"source\":\"x.gcode\"}\n{\"a\":-1,\"s\":0}\n";
    write_file(dir.file("l.ebb.journal"), other);
    write_file(dir.file("l.gcode.journal"), other);
    const auto e = run_ductus("plot " + dir.file("l.ebb") + " --machine grbl-servo --port sim:grbl --no-progress");
    CHECK(e.exit_code == 2);
    CHECK_THAT(e.err, Contains(dir.file("l.ebb")) && Contains("EBB commands") && Contains("'grbl-servo'") && Contains("G-code"));
    const auto g = run_ductus("plot " + dir.file("l.gcode") + " --machine axidraw --port sim:ebb --no-progress");
    CHECK(g.exit_code == 2);
    CHECK_THAT(g.err, Contains(dir.file("l.gcode")) && Contains("G-code") && Contains("'axidraw'") && Contains("EBB commands"));
    // Refused before connecting: not even a port that does not exist is tried.
    const auto nowhere = run_ductus("plot " + dir.file("l.ebb") + " --machine grbl-servo --port /dev/ductus-no-such-port --no-progress");
    CHECK(nowhere.exit_code == 2);
    CHECK_THAT(nowhere.err, Contains("EBB commands"));
    CHECK(slurp(dir.file("l.ebb.journal")) == other);
    CHECK(slurp(dir.file("l.gcode.journal")) == other);
}

TEST_CASE("a new plot keeps the journal of another program's unfinished plot", "[cli][plot][journal]") {
    TempDir dir;
    compile_to("axidraw", dir.file("a.ebb"), small_drawing(dir));
    write_file(dir.file("b.ebb"), "EM,1,1\nSP,1,50\nSM,100,100,100\nSM,100,-100,-100\nEM,0,0\n");
    const auto a = run_ductus("plot " + dir.file("a.ebb") + " --machine axidraw --port sim:ebb --json --no-progress", 120);
    INFO(a.err);
    REQUIRE(a.exit_code == 0);
    // a.ebb's plot as if cut off: unfinished, resumable from its journal; moved where b's default goes.
    const std::string a_journal = unfinished(slurp(dir.file("a.ebb.journal")));
    write_file(dir.file("b.ebb.journal"), a_journal);
    // Named with --journal: refused, nothing connected or written.
    const auto named = run_ductus("plot " + dir.file("b.ebb") + " --machine axidraw --port sim:ebb --no-progress --journal " +
                                  dir.file("b.ebb.journal"));
    CHECK(named.exit_code == 2);
    CHECK_THAT(named.err, Contains(dir.file("b.ebb.journal")) && Contains("unfinished plot of another program") &&
                              Contains("--resume " + dir.file("b.ebb.journal")));
    CHECK(slurp(dir.file("b.ebb.journal")) == a_journal);
    // The default path: this plot's journal gets the next free name, and says so.
    const auto b = run_ductus("plot " + dir.file("b.ebb") + " --machine axidraw --port sim:ebb --json --no-progress", 60);
    INFO(b.err);
    REQUIRE(b.exit_code == 0);
    CHECK(nlohmann::json::parse(b.out)["journal"] == dir.file("b.ebb.2.journal"));
    CHECK_THAT(b.err, Contains("kept " + dir.file("b.ebb.journal")));
    CHECK(slurp(dir.file("b.ebb.journal")) == a_journal);
    CHECK_THAT(slurp(dir.file("b.ebb.2.journal")), Contains("{\"done\":true}"));
    // A finished plot's journal is replaced as before (b.ebb.journal is still kept).
    const auto again = run_ductus("plot " + dir.file("b.ebb") + " --machine axidraw --port sim:ebb --json --no-progress", 60);
    REQUIRE(again.exit_code == 0);
    CHECK(nlohmann::json::parse(again.out)["journal"] == dir.file("b.ebb.2.journal"));
    CHECK(slurp(dir.file("b.ebb.journal")) == a_journal);
    CHECK_FALSE(std::filesystem::exists(dir.file("b.ebb.3.journal")));
}

TEST_CASE("plot without --machine takes it from the program, or asks for it listing the presets", "[cli][plot][errors]") {
    TempDir dir;
    const std::string small = small_drawing(dir);
    compile_to("axidraw", dir.file("s.ebb"), small);
    compile_to("grbl-z", dir.file("s.gcode"), small);
    const auto e = run_ductus("plot " + dir.file("s.ebb") + " --port sim:ebb --json --no-progress", 120);
    INFO(e.err);
    REQUIRE(e.exit_code == 0);
    CHECK_THAT(e.err, Contains("'axidraw'"));
    // The G-code names its machine in its first line; a grbl-servo default would plot a Z pen as a servo.
    const auto g = run_ductus("plot " + dir.file("s.gcode") + " --port sim:grbl --json --no-progress", 120);
    INFO(g.err);
    REQUIRE(g.exit_code == 0);
    CHECK_THAT(g.err, Contains("'grbl-z'"));
    CHECK_THAT(slurp(dir.file("s.gcode.journal")), Contains("\"machine\":\"grbl-z\""));
    // G-code that does not say, and drawings: --machine is required.
    write_file(dir.file("hand.gcode"), "G21\nG90\nG1 X10 Y10 F600\n");
    for (const std::string& input : {dir.file("hand.gcode"), small}) {
        const auto r = run_ductus("plot " + input + " --port sim:grbl --no-progress");
        CHECK(r.exit_code == 2);
        CHECK_THAT(r.err, Contains("--machine is required") && Contains(input) && Contains("grbl-servo") && Contains("axidraw"));
    }
    CHECK_FALSE(std::filesystem::exists(dir.file("hand.gcode.journal")));
    const auto help = run_ductus("plot --help");
    CHECK_THAT(help.out, Contains("axidraw for .ebb files") && Contains("otherwise required"));
}

TEST_CASE("plot --json reports planner occupancy from GRBL's Bf: reports, only when $10 asks for buffer data", "[cli][plot][occupancy]") {
    TempDir dir;
    // Short chords (0.15 mm at 60 mm/s: 2.5 ms a block, less than a line's round trip at 115200 baud).
    std::string gcode = "G21 G90\nM5\nG0 X20 Y20\nM3 S1000\nG4 P0.1\n";
    double x = 20, y = 20;
    char buf[64];
    for (int i = 0; i < 1500; ++i) {
        x += 0.15 * std::cos(0.8 * std::sin(i * 0.02));
        y += 0.15 * std::sin(0.8 * std::sin(i * 0.02));
        std::snprintf(buf, sizeof buf, "G1 X%.3f Y%.3f F3600\n", x, y);
        gcode += buf;
    }
    gcode += "M5\nG0 X0 Y0\n";
    const std::string program = dir.file("chords.gcode");
    write_file(program, gcode);
    const std::string base = "plot " + program + " --machine grbl-servo --port sim:grbl --json --no-progress";
    auto plot = [&](const std::string& extra) {
        const auto r = run_ductus(base + extra, 120);
        INFO(extra << ": " << r.err);
        REQUIRE(r.exit_code == 0);
        return std::pair{nlohmann::json::parse(r.out), r.err};
    };
    // GRBL's default $10=1 reports no buffer data: no figures, a note saying why.
    const auto [plain, plain_err] = plot("");
    CHECK(plain["planner_occupancy"].is_null());
    CHECK_THAT(plain["planner_occupancy_note"].get<std::string>(), Contains("Bf:") && Contains("$10"));
    CHECK_THAT(plain_err, Contains("planner occupancy not measured"));
    const auto [cc, cc_err] = plot(" --sim-setting 10=3");
    const auto [sr, sr_err] = plot(" --sim-setting 10=3 --send-response");
    const auto [sr2, sr2_err] = plot(" --sim-setting 10=3 --send-response --send-response-lines 2");
    for (const auto* j : {&cc, &sr, &sr2}) {
        const auto& o = (*j)["planner_occupancy"];
        REQUIRE(o.is_object());
        CHECK_FALSE(j->contains("planner_occupancy_note"));
        CHECK(o["capacity_blocks"] == 15);
        CHECK(o["threshold_blocks"] == 12);
        CHECK(o["samples"].get<int>() >= 15);  // ≈ 4 s of drawing at 5 Hz
        CHECK(o["mean_blocks_used"].get<double>() > 0);
        CHECK(o["mean_blocks_used"].get<double>() <= 15);
        CHECK(o["min_blocks_used"].get<int>() <= o["mean_blocks_used"].get<double>());
        CHECK(o["fraction_at_least_threshold"].get<double>() >= 0);
        CHECK(o["fraction_at_least_threshold"].get<double>() <= 1);
        CHECK(o.contains("min_rx_free_bytes"));
    }
    CHECK_THAT(cc_err, Contains("ductus: planner: ") && Contains("of 15 blocks queued on average"));
    auto mean = [](const nlohmann::json& j) { return j["planner_occupancy"]["mean_blocks_used"].get<double>(); };
    auto full = [](const nlohmann::json& j) { return j["planner_occupancy"]["fraction_at_least_threshold"].get<double>(); };
    // Character counting keeps GRBL's receive buffer stocked; one line at a time cannot keep up with
    // 2.5 ms blocks; two lines awaiting their answers keep the parser busy while one is on the wire.
    CHECK(mean(cc) > mean(sr) + 1.0);
    CHECK(full(cc) > full(sr));
    CHECK(mean(sr2) > mean(sr));
    // …and each stays within what was asked: one line (≤ 26 bytes here), two lines.
    CHECK(sr["max_in_flight_bytes"].get<int>() <= 26);
    CHECK(sr2["max_in_flight_bytes"].get<int>() <= 52);
    CHECK(cc["max_in_flight_bytes"].get<int>() > 52);
    // The simulator's own record agrees on which mode keeps the planner fuller.
    CHECK(cc["sim"]["planner_mean_blocks"].get<double>() > sr["sim"]["planner_mean_blocks"].get<double>());
    // --send-response-lines means nothing without --send-response; --sim-setting only for the simulator.
    CHECK(run_ductus(base + " --send-response-lines 2", 60).exit_code == 2);
    const auto real = run_ductus("plot " + program + " --machine grbl-servo --port " + dir.file("no-such-port") + " --sim-setting 10=3", 60);
    CHECK(real.exit_code == 2);
    CHECK_THAT(real.err, Contains("--sim-setting"));
    CHECK(run_ductus(base + " --sim-setting 99=1", 60).exit_code == 2);
}
