// End-to-end: a smooth take digitised from an evemu recording is replayed on the simulators in each
// timing mode; with the recorded timing the executed speed profile follows the take after the
// uniform time scale (e_v ≤ 5 %).
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <numbers>
#include <string>

#include <nlohmann/json.hpp>

#include "ductus/planner/drawing_io.hpp"
#include "ductus/planner/reconstruct.hpp"
#include "ductus/planner/rmdn_dpp.hpp"
#include "ductus/planner/rmdn_model.hpp"
#include "support/run_command.hpp"

using namespace ductus;
using Catch::Matchers::Contains;

namespace {

// A pen at 200 Hz, 100 units/mm: a circle (r = 20 mm, 1.2 s) and a line (40 mm, 0.5 s), each with a
// smooth start and stop (s(τ) = τ − sin 2πτ / 2π), 0.3 s hovering between them.
std::string smooth_take_evemu() {
    std::string out =
        "# EVEMU 1.3\nN: Smooth Test Pen\nI: 0003 056a 0001 0001\n"
        "A: 00 0 30000 0 0 100\nA: 01 0 20000 0 0 100\nA: 18 0 1023 0 0 0\n";
    char line[96];
    long long us = 0;
    auto ev = [&](int type, int code, long long value) {
        std::snprintf(line, sizeof line, "E: %lld.%06lld %04x %04x %lld\n", us / 1000000, us % 1000000, type, code, value);
        out += line;
    };
    auto frame = [&](double x_mm, double y_mm) {
        ev(3, 0, std::llround(x_mm * 100));
        ev(3, 1, std::llround(20000 - y_mm * 100));
        ev(3, 0x18, 600);
        ev(0, 0, 0);
        us += 5000;
    };
    auto smooth = [](double tau) { return tau - std::sin(2 * std::numbers::pi * tau) / (2 * std::numbers::pi); };
    ev(1, 0x140, 1);  // proximity
    ev(1, 0x14a, 1);  // touch
    for (int i = 0; i <= 240; ++i) {
        const double a = 2 * std::numbers::pi * smooth(i / 240.0);
        frame(60 + 20 * std::cos(a), 60 + 20 * std::sin(a));
    }
    ev(1, 0x14a, 0);
    ev(0, 0, 0);
    us += 300000;
    ev(1, 0x14a, 1);
    for (int i = 0; i <= 100; ++i) frame(100 + 40 * smooth(i / 100.0), 40);
    ev(1, 0x14a, 0);
    ev(0, 0, 0);
    return out;
}

// grbl-servo with G-code segments of at most 1 mm instead of 5: the emitter then resolves the
// straight line's acceleration ramp (with 5 mm segments e_v is ≈ 10 % on this take, all of it there).
std::string fine_grbl_profile(const test::TempDir& dir) {
    std::ifstream in(std::string(DUCTUS_SOURCE_DATA_DIR) + "/machines/grbl-servo.json");
    nlohmann::json j = nlohmann::json::parse(in);
    j["name"] = "grbl-servo-1mm";
    j["gcode"]["max_segment"] = 1;
    const std::string path = dir.file("grbl-servo-1mm.json");
    std::ofstream(path) << j.dump();
    return path;
}

struct Take {
    test::TempDir dir;
    std::string gml;
    Take() {
        std::ofstream(dir.file("smooth.evemu")) << smooth_take_evemu();
        gml = dir.file("take.gml");
        const auto r = test::run_ductus("record --from-evemu " + dir.file("smooth.evemu") + " -o " + gml);
        REQUIRE(r.exit_code == 0);
    }
};

nlohmann::json replay(const std::string& args) {
    const auto r = test::run_ductus("replay " + args + " --no-progress --json");
    INFO(r.err);
    REQUIRE(r.exit_code == 0);
    return nlohmann::json::parse(r.out);
}

}  // namespace

TEST_CASE("replay --timing recorded on sim:grbl keeps the person's timing after the uniform scale", "[cli][replay]") {
    Take take;
    const auto j = replay(take.gml + " --machine " + fine_grbl_profile(take.dir) + " --port sim:grbl --timing recorded --fit none");
    INFO(j.dump());
    CHECK(j["completed"] == true);
    CHECK(j["gestures"] == 2);
    // The circle peaks at 2·2π·20/1.2 ≈ 209 mm/s, over the machine's 150 mm/s: slowed uniformly.
    CHECK(j["time_scale"].get<double>() > 1.2);
    CHECK(j["time_scale"].get<double>() < 2.0);
    CHECK(j["take_s"].get<double>() == Approx(1.2 + 0.3 + 0.5 + 0.005).margin(1e-9));
    CHECK(j["fidelity"]["pen_down_runs"] == 2);
    CHECK(j["fidelity"]["speed_error"].get<double>() <= 0.05);
    CHECK(j["fidelity"]["path_deviation_mm"].get<double>() < 0.1);
}

TEST_CASE("replay --timing recorded on sim:ebb (AxiDraw)", "[cli][replay]") {
    Take take;
    const auto j = replay(take.gml + " --machine axidraw --port sim:ebb --timing recorded --fit none");
    INFO(j.dump());
    CHECK(j["completed"] == true);
    CHECK(j["time_scale"].get<double>() >= 1.0);
    CHECK(j["fidelity"]["speed_error"].get<double>() <= 0.05);
}

TEST_CASE("replay --timing sigma uses the reconstruction's timing", "[cli][replay]") {
    Take take;
    const auto ebb = replay(take.gml + " --machine axidraw --port sim:ebb --timing sigma --fit none");
    INFO(ebb.dump());
    CHECK(ebb["completed"] == true);
    CHECK(ebb["snr_t_db"].get<double>() >= 20.0);
    // The ΣΛ clock is not the take's (2.005 s): T = 0.3 s strokes chained by Δt.
    CHECK(std::abs(ebb["take_s"].get<double>() - 2.005) > 0.05);
    CHECK(ebb["fidelity"]["speed_error"].get<double>() <= 0.05);
    // GRBL runs it too (its planner smooths ΣΛ's sharp accelerations: e_v is reported, not bounded).
    const auto grbl = replay(take.gml + " --machine grbl-servo --port sim:grbl --timing sigma --fit none");
    CHECK(grbl["completed"] == true);
    CHECK(grbl["fidelity"]["pen_down_runs"] == 2);
}

TEST_CASE("replay --timing stylised uses a DPP, bad usage exits 2", "[cli][replay]") {
    Take take;
    // A tiny style model, trained on the take's own reconstruction (enough to exercise the path).
    const Plan plan = reconstruct(read_drawing_file(take.gml)).plan;
    std::vector<Plan> plans(8, plan);
    rmdn::TrainConfig c;
    c.epochs = 2;
    c.batch = 4;
    c.seq_length = 4;
    const rmdn::DppTraining t = rmdn::train_dpp(plans, rmdn::Shape{5, 8, 1, 2}, c);
    const std::string model = take.dir.file("style.dpp");
    std::ofstream(model, std::ios::binary) << rmdn::serialise_model(t.model);
    const auto j = replay(take.gml + " --machine grbl-servo --port sim:grbl --timing stylised --model " + model + " --fit none");
    INFO(j.dump());
    CHECK(j["completed"] == true);
    CHECK(j["timing"] == "stylised");

    CHECK(test::run_ductus("replay " + take.gml + " --port sim:grbl --timing stylised").exit_code == 2);  // no --model
    CHECK(test::run_ductus("replay " + take.gml + " --port sim:grbl --timing fast").exit_code == 2);
    CHECK(test::run_ductus("replay " + take.gml + " --machine axidraw --port sim:grbl").exit_code == 2);
    const auto untimed = test::run_ductus("replay " + std::string(DUCTUS_SHARED_DATA_DIR) +
                                          "/handwriting/jules/A.gml --port sim:grbl --timing recorded");
    CHECK(untimed.exit_code == 2);
    CHECK_THAT(untimed.err, Contains("no time"));
}
