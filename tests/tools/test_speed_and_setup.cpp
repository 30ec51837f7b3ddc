// Speed in plotter terms and setting a machine up: per-gesture time scaling, --timing constant,
// --travel-speed, --accel, pen heights, and `ductus pen|motors|walk` against `ductus sim serve`
// (started by fork/exec, stopped by PID, every wait bounded).
#include <catch2/catch.hpp>

#include <signal.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "ductus/motion/machine.hpp"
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

/// Largest F of the G1 lines while the pen is down (M3 S1000 lowers it on grbl-servo).
double max_draw_feed(const std::string& gcode) {
    std::istringstream in(gcode);
    std::string line;
    bool down = false;
    double f = 0;
    while (std::getline(in, line)) {
        if (line.rfind("M3 S1000", 0) == 0) down = true;
        else if (line.rfind("M3", 0) == 0 || line.rfind("M5", 0) == 0) down = false;
        const auto p = line.find(" F");
        if (down && line.rfind("G1 X", 0) == 0 && p != std::string::npos) f = std::max(f, std::atof(line.c_str() + p + 2));
    }
    return f;
}

/// The last row of a `sim serve --log` motion log: x, y and the pen.
std::array<double, 3> last_logged(const std::string& csv) {
    std::istringstream in(csv);
    std::string line, last;
    while (std::getline(in, line))
        if (!line.empty()) last = line;
    const auto f = split_fields(last, ',');
    REQUIRE(f.size() >= 5);
    return {std::atof(f[1].c_str()), std::atof(f[2].c_str()), std::atof(f[4].c_str())};
}

}  // namespace

TEST_CASE("each gesture gets its own time scale unless --time-scale global", "[cli][speed]") {
    TempDir dir;
    // A tag's ΣΛ strokes keep their own timing, so their gestures need different time scales (an
    // SVG's bells are already timed within the AxiDraw's limits: k = 1 throughout).
    const std::string in = kSvg + "../gml/TemptAtoZ.gml";
    const auto per = compile_json(in + " --machine axidraw-a3 -o " + dir.file("p.ebb"));
    const auto global = compile_json(in + " --machine axidraw-a3 --time-scale global -o " + dir.file("g.ebb"));
    CHECK(per["time_scale_mode"] == "per-gesture");
    const auto& k = per["gesture_time_scale"];
    CHECK(k["min"].get<double>() >= 1.0);
    CHECK(k["min"].get<double>() <= k["median"].get<double>());
    CHECK(k["median"].get<double>() <= k["max"].get<double>());
    CHECK(k["min"].get<double>() < k["max"].get<double>());  // the gestures differ
    CHECK(global["gesture_time_scale"]["min"] == global["gesture_time_scale"]["max"]);
    CHECK(global["time_scale"].get<double>() == Approx(k["max"].get<double>()));
    // The same limits, each gesture only as slow as it must be: the plot is shorter.
    CHECK(per["duration_s"].get<double>() < global["duration_s"].get<double>());
    for (const auto& a : per["actuators"]) {
        CHECK(a["acceleration"].get<double>() <= a["acceleration_limit"].get<double>() * 1.0001);
        CHECK(a["velocity"].get<double>() <= a["velocity_limit"].get<double>() * 1.0001);
    }
}

TEST_CASE("an AxiDraw draws a diagonal as fast as a horizontal line: axicli's limits are on the pen, not on each motor",
          "[cli][speed]") {
    TempDir dir;
    // The same 120 mm stroke, along x and at 45°. On a CoreXY one motor turns √2 × as fast on the
    // diagonal; the EBB's 25 kHz step rate leaves room for that, so the pen keeps its own limits.
    auto line = [&](const std::string& name, double dx, double dy) {
        const std::string path = dir.file(name + ".svg");
        std::ofstream(path) << "<svg xmlns='http://www.w3.org/2000/svg' width='297mm' height='210mm' viewBox='0 0 297 210'>"
                            << "<path d='M 40 40 l " << dx << " " << dy << "' stroke='black' fill='none'/></svg>";
        return compile_json(path + " --machine axidraw -o " + dir.file(name + ".ebb"));
    };
    const double d = 120.0 / std::sqrt(2.0);
    const auto across = line("across", 120.0, 0.0);
    const auto diagonal = line("diagonal", d, d);
    for (const auto* r : {&across, &diagonal}) {
        CHECK((*r)["time_scale"].get<double>() == Approx(1.0).margin(1e-6));
        const auto& pen = (*r)["pen_path"];
        CHECK(pen["velocity"].get<double>() <= 220.9 * 1.0001);
        CHECK(pen["acceleration"].get<double>() <= 1016.0 * 1.0001);
        CHECK(pen["velocity"].get<double>() >= 0.79 * 220.9);  // a long stroke's bell peaks at 80 % of the pen's limit
        for (const auto& a : (*r)["actuators"]) CHECK(a["velocity"].get<double>() <= a["velocity_limit"].get<double>() * 1.0001);
    }
    CHECK(diagonal["drawing_s"].get<double>() == Approx(across["drawing_s"].get<double>()).epsilon(0.01));
    // The diagonal's busy motor runs at √2 × the pen's speed, the other stands still.
    const double m1 = diagonal["actuators"][0]["velocity"].get<double>(), m2 = diagonal["actuators"][1]["velocity"].get<double>();
    CHECK(std::max(m1, m2) == Approx(std::sqrt(2.0) * diagonal["pen_path"]["velocity"].get<double>()).epsilon(0.01));
    CHECK(std::min(m1, m2) <= 1e-6);
}

TEST_CASE("an AxiDraw takes corners as axicli does (cornering 0.0508 mm), and the time scale accepts them", "[cli][speed]") {
    TempDir dir;
    // A zig-zag of 3.5 mm legs turning 90° at each vertex, as in a scribbled portrait.
    std::ostringstream d;
    d << "M 40 40";
    std::vector<Vec2> corners;
    Vec2 at{40, 40};
    const double leg = 3.5 / std::sqrt(2.0);
    for (int i = 0; i < 40; ++i) {
        const Vec2 step{leg, i % 2 ? leg : -leg};
        d << " l " << step.x << " " << step.y;
        at = at + step;
        corners.push_back(at);
    }
    corners.pop_back();  // the end, at rest
    const std::string svg = dir.file("zigzag.svg");
    std::ofstream(svg) << "<svg xmlns='http://www.w3.org/2000/svg' width='297mm' height='210mm' viewBox='0 0 297 210'>"
                       << "<path d='" << d.str() << "' stroke='black' fill='none'/></svg>";
    // The same AxiDraw with GRBL's default junction deviation instead of axicli's.
    auto profile = nlohmann::json::parse(run_ductus("machines --show axidraw").out);
    CHECK(profile["pen_path"]["junction_deviation"].get<double>() == Approx(0.0508));
    profile["pen_path"]["junction_deviation"] = 0.01;
    const std::string grbl_corners = dir.file("grbl-corners.json");
    std::ofstream(grbl_corners) << profile.dump();
    const auto axicli = compile_json(svg + " --machine axidraw -o " + dir.file("a.ebb"));
    const auto tight = compile_json(svg + " --machine " + grbl_corners + " -o " + dir.file("g.ebb"));
    // The time scale accepts corners the junction model allows (it would stretch the stroke by
    // √2 or more if it saw each 90° turn as an acceleration over 10 ms).
    CHECK(axicli["gesture_time_scale"]["max"].get<double>() <= 1.1);
    CHECK(axicli["pen_path"]["acceleration"].get<double>() <= 1016.0 * 1.0001);
    CHECK(axicli["drawing_s"].get<double>() < 0.95 * tight["drawing_s"].get<double>());
    // At each corner the pen is at about the junction speed, v² = a·δ·sin 45°/(1 − sin 45°).
    const double s45 = std::sqrt(0.5);
    const double v_corner = std::sqrt(1016.0 * 0.0508 * s45 / (1.0 - s45));
    const auto sampled = run_ductus("sample " + svg + " --machine axidraw --rate 1000 -o -");
    REQUIRE(sampled.exit_code == 0);
    std::vector<std::array<double, 3>> rows;  // x, y, speed
    std::istringstream in(sampled.out);
    std::string line;
    std::getline(in, line);  // header
    while (std::getline(in, line)) {
        const auto f = split_fields(line, ',');
        if (f.size() >= 6 && f[3] == "1")
            rows.push_back({std::atof(f[1].c_str()), std::atof(f[2].c_str()), std::hypot(std::atof(f[4].c_str()), std::atof(f[5].c_str()))});
    }
    double slowest = 1e9, fastest = 0.0;
    for (const Vec2 c : corners) {
        double best = 1e9, speed = 0.0;
        for (const auto& r : rows)
            if (const double dist = std::hypot(r[0] - c.x, r[1] - c.y); dist < best) {
                best = dist;
                speed = r[2];
            }
        REQUIRE(best < 0.02);
        slowest = std::min(slowest, speed);
        fastest = std::max(fastest, speed);
    }
    CHECK(fastest <= v_corner * 1.05);
    CHECK(slowest >= 0.6 * v_corner);
}

TEST_CASE("constant timing (--timing constant) cruises at --speed with ramps, the axicli baseline", "[cli][speed]") {
    TempDir dir;
    const std::string in = kSvg + "axidraw-hatch_fill_tests.svg";
    const std::string out = dir.file("c.gcode");
    const auto c = compile_json(in + " --machine grbl-servo --timing constant --speed 20 -o " + out);
    // Cruise at 20 mm/s: the planned axis speeds (before any time scale) reach it on the long
    // horizontal and vertical lines and never exceed it.
    double fastest = 0;
    for (const auto& a : c["actuators"]) fastest = std::max(fastest, a["unscaled"]["velocity"].get<double>());
    CHECK(fastest <= 20.0 * 1.01);
    CHECK(fastest >= 20.0 * 0.95);
    CHECK(max_draw_feed(slurp(out)) > 0.0);
    CHECK(c["input_deviation_mm"].get<double>() <= 0.1);
    const auto b = compile_json(in + " --machine grbl-servo --speed 20 -o " + dir.file("b.gcode"));
    // Bells to a 20 mm/s peak average less than a 20 mm/s cruise.
    CHECK(b["drawing_s"].get<double>() > c["drawing_s"].get<double>());
    const auto bad = run_ductus("compile " + kSvg + "../gml/TemptAtoZ.gml --machine grbl-servo --timing constant -o " + dir.file("x"));
    CHECK(bad.exit_code == 2);
    CHECK_THAT(bad.err, Contains("--timing constant applies to --geometry exact"));
}

TEST_CASE("the speed bells are near-symmetric by default, and --bell-asymmetry 0.1 (the paper's) is slower", "[cli][speed]") {
    TempDir dir;
    const std::string in = kSvg + "vpype-cmyk_file1.svg";
    const auto symmetric = compile_json(in + " --machine axidraw -o " + dir.file("s.ebb"));
    const auto paper = compile_json(in + " --machine axidraw --bell-asymmetry 0.1 -o " + dir.file("p.ebb"));
    // 14 strokes of 4–15 mm from rest to rest, bound by acceleration: D ∝ √(c·L/a), c = 5.0 against 10.7.
    const double ratio = symmetric["drawing_s"].get<double>() / paper["drawing_s"].get<double>();
    CHECK(ratio < 0.85);
    CHECK(ratio > 0.65);
    for (const auto* r : {&symmetric, &paper}) {
        CHECK((*r)["pen_path"]["acceleration"].get<double>() <= 1016.0 * 1.001);
        CHECK((*r)["timing"] == "bell");
    }
    CHECK(symmetric["bell_asymmetry"].get<double>() == Approx(0.001));
    CHECK(paper["bell_asymmetry"].get<double>() == Approx(0.1));
    const auto constant = compile_json(in + " --machine axidraw --timing constant -o " + dir.file("c.ebb"));
    CHECK(constant["timing"] == "constant");
    CHECK(constant["bell_asymmetry"].is_null());
    const auto bad = run_ductus("compile " + in + " --machine axidraw --bell-asymmetry 1.5 -o " + dir.file("x.ebb"));
    CHECK(bad.exit_code != 0);
    CHECK_THAT(bad.err, Contains("--bell-asymmetry"));
    CHECK(!std::filesystem::exists(dir.file("x.ebb")));
}

TEST_CASE("travel speed, acceleration and pen heights in plotter terms", "[cli][speed][pen]") {
    TempDir dir;
    const std::string in = kSvg + "vpype-cmyk_file1.svg";
    const auto base = compile_json(in + " --machine axidraw -o " + dir.file("a.ebb"));
    const auto slow = compile_json(in + " --machine axidraw --travel-speed 20 --accel 50 -o " + dir.file("s.ebb"));
    CHECK(slow["duration_s"].get<double>() > base["duration_s"].get<double>());
    for (const auto& a : slow["actuators"]) CHECK(a["acceleration"].get<double>() <= 0.5 * 2155.0 * 1.0001);
    CHECK(slow["pen_path"]["acceleration_limit"].get<double>() == Approx(0.5 * 1016.0));
    CHECK(slow["pen_path"]["acceleration"].get<double>() <= 0.5 * 1016.0 * 1.0001);
    const auto too_fast = run_ductus("compile " + in + " --machine axidraw --travel-speed 900 -o " + dir.file("x.ebb"));
    CHECK(too_fast.exit_code == 2);
    CHECK_THAT(too_fast.err, Contains("--travel-speed"));
    // AxiDraw pen heights in axicli's percent: 40 % is servo position 9855 + 0.4 × (27831 − 9855).
    compile_json(in + " --machine axidraw --pen-down 40 --pen-up 70 -o " + dir.file("h.ebb"));
    const std::string ebb = slurp(dir.file("h.ebb"));
    CHECK_THAT(ebb, Contains("SC,5," + std::to_string(static_cast<int>(motion::ebb_servo_from_percent(40)))));
    CHECK_THAT(ebb, Contains("SC,4," + std::to_string(static_cast<int>(motion::ebb_servo_from_percent(70)))));
}

TEST_CASE("ductus pen, walk and motors set a machine up, inside its work area", "[cli][pen][pty]") {
    TempDir dir;
    const std::string pty = dir.file("ebb.pty");
    const std::string log = dir.file("motion.csv");
    Child serve({DUCTUS_BINARY, "sim", "serve", "ebb", "--machine", "axidraw", "--speed", "5", "--link", pty, "--log", log},
                dir.file("serve.out"), dir.file("serve.err"));
    REQUIRE(wait_for([&] { return std::filesystem::exists(pty); }, 10));
    auto run = [&](const std::string& args) {
        const auto r = run_ductus(args + " --machine axidraw --port " + pty + " --json", 30);
        INFO(args << ": " << r.err);
        REQUIRE(r.exit_code == 0);
        return nlohmann::json::parse(r.out);
    };
    CHECK(run("pen down")["pen"] == "down");
    CHECK(run("pen toggle")["pen"] == "up");  // the board keeps its state between connections, as an EBB does
    CHECK(run("pen toggle")["pen"] == "down");
    run("walk 120 40");  // lifts the pen first
    const auto outside = run_ductus("walk 120 400 --machine axidraw --port " + pty, 30);
    CHECK(outside.exit_code == 2);
    CHECK_THAT(outside.err, Contains("outside machine 'axidraw''s work area"));
    CHECK(run("motors off")["motors"] == "off");
    serve.signal(SIGTERM);
    REQUIRE(serve.wait(20) >= 0);
    const auto at = last_logged(slurp(log));
    CHECK(at[0] == Approx(120.0).margin(0.02));
    CHECK(at[1] == Approx(40.0).margin(0.02));
    CHECK(at[2] < 0.5);  // pen up
    // GRBL: pen lines and a move, against the in-process simulator.
    const auto g = run_ductus("walk 10 20 --machine grbl-servo --port sim:grbl --json", 30);
    CHECK(g.exit_code == 0);
    const auto arm = run_ductus("pen up --machine scara --port sim:arm", 30);
    CHECK(arm.exit_code == 2);
}

TEST_CASE("a steps/mm mismatch with the firmware refuses the plot before any line, and --adopt-settings adopts it", "[cli][plot][settings][pty]") {
    TempDir dir;
    const std::string pty = dir.file("grbl.pty");
    Child serve({DUCTUS_BINARY, "sim", "serve", "grbl", "--machine", "grbl-servo", "--speed", "max", "--link", pty},
                dir.file("serve.out"), dir.file("serve.err"));
    REQUIRE(wait_for([&] { return std::filesystem::exists(pty); }, 10));
    // A profile like grbl-servo's but with 100 steps/mm where the firmware has 80.
    nlohmann::json profile = motion::machine_to_json(motion::load_machine("grbl-servo"));
    profile["name"] = "grbl-100";
    for (auto& a : profile["actuators"]) a["steps_per_unit"] = 100;
    const std::string machine = dir.file("grbl-100.json");
    std::ofstream(machine) << profile.dump();
    const std::string svg = dir.file("cmyk.svg");
    std::filesystem::copy_file(kSvg + "vpype-cmyk_file1.svg", svg);
    const auto r = run_ductus("plot " + svg + " --machine " + machine + " --port " + pty + " --layer cyan --json --no-progress", 60);
    CHECK(r.exit_code == 1);
    CHECK_THAT(r.err, Contains("$100=80 steps/mm but machine 'grbl-100' assumes 100") && Contains("0.8× smaller"));
    CHECK(nlohmann::json::parse(r.out)["lines_sent"] == 0);
    const auto adopted = run_ductus("plot " + svg + " --machine " + machine + " --port " + pty + " --layer cyan --adopt-settings --json --no-progress --journal " +
                                        dir.file("j2"), 60);
    INFO(adopted.err);
    CHECK(adopted.exit_code == 0);
    CHECK_THAT(adopted.err, Contains("$100/$101 steps/mm"));
    serve.signal(SIGTERM);
    REQUIRE(serve.wait(20) >= 0);
}

TEST_CASE("a pen on the Z axis: a $102 mismatch with the firmware refuses the plot, and --adopt-settings adopts it", "[cli][plot][settings][pty]") {
    TempDir dir;
    const std::string pty = dir.file("grbl.pty");
    // A GRBL set up for grbl-z except Z: 250 steps/mm (a fresh GRBL's) against the profile's 400.
    Child serve({DUCTUS_BINARY, "sim", "serve", "grbl", "--machine", "grbl-z", "--setting", "102=250", "--speed", "max", "--link", pty},
                dir.file("serve.out"), dir.file("serve.err"));
    REQUIRE(wait_for([&] { return std::filesystem::exists(pty); }, 10));
    const std::string svg = dir.file("cmyk.svg");
    std::filesystem::copy_file(kSvg + "vpype-cmyk_file1.svg", svg);
    const std::string plot = "plot " + svg + " --machine grbl-z --port " + pty + " --layer cyan --json --no-progress";
    const auto r = run_ductus(plot, 60);
    CHECK(r.exit_code == 1);
    CHECK_THAT(r.err, Contains("$102=250 steps/mm but machine 'grbl-z' assumes 400") && Contains("0.625× as far") &&
                          Contains("--adopt-settings"));
    CHECK_THAT(r.err, !Contains("$100=") && !Contains("$101="));  // X and Y agree
    CHECK(nlohmann::json::parse(r.out)["lines_sent"] == 0);
    const auto adopted = run_ductus(plot + " --adopt-settings --journal " + dir.file("j2"), 60);
    INFO(adopted.err);
    CHECK(adopted.exit_code == 0);
    CHECK_THAT(adopted.err, Contains("$100/$101/$102 steps/mm"));
    CHECK(nlohmann::json::parse(adopted.out)["completed"] == true);
    serve.signal(SIGTERM);
    REQUIRE(serve.wait(20) >= 0);
    // A servo pen has no Z axis to check: the same firmware $102 does not matter to grbl-servo.
    Child servo({DUCTUS_BINARY, "sim", "serve", "grbl", "--machine", "grbl-servo", "--setting", "102=123", "--speed", "max", "--link",
                 dir.file("servo.pty")},
                dir.file("servo.out"), dir.file("servo.err"));
    REQUIRE(wait_for([&] { return std::filesystem::exists(dir.file("servo.pty")); }, 10));
    const auto s = run_ductus("plot " + svg + " --machine grbl-servo --port " + dir.file("servo.pty") +
                                  " --layer cyan --json --no-progress --journal " + dir.file("j3"),
                              60);
    INFO(s.err);
    CHECK(s.exit_code == 0);
    servo.signal(SIGTERM);
    REQUIRE(servo.wait(20) >= 0);
}
