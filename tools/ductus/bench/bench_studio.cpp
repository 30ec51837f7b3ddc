// ductus bench studio: the drag → redraw round trip as the server sees it: a POST /api/stylise of
// 30 targets (JSON parse, validation, a 2×128 K = 10 DPP prediction, sampling at 200 Hz, the JSON
// reply), through the same handler the HTTP server calls.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <iostream>
#include <random>

#include <nlohmann/json.hpp>

#include "command.hpp"
#include "ductus/motion/machine.hpp"
#include "ductus/planner/plan_json.hpp"
#include "studio/studio_api.hpp"

namespace ductus::cli {
namespace {

void run_studio_bench(const std::vector<std::string>& args) {
    int requests = 200;
    for (std::size_t i = 0; i + 1 < args.size(); ++i) {
        if (args[i] == "--requests") requests = std::max(100, std::stoi(args[i + 1]));
    }
    StudioConfig config;
    config.machine = motion::load_machine("grbl-servo");
    auto model = std::make_shared<rmdn::Model>();
    model->shape = rmdn::Shape{5, 128, 2, 10};
    model->net = rmdn::Network<float>(model->shape);
    model->net.initialise(7);
    model->norm.dt_min = 0.0;
    model->norm.dt_max = 0.8;
    model->norm.theta_min = -0.6;
    model->norm.theta_max = 0.6;
    config.models.push_back({"bench.dpp", model});
    StudioApi api(std::move(config));

    // 30 targets in two gestures, like a word dragged on the page.
    std::mt19937_64 rng(3);
    std::uniform_real_distribution<double> u(-8.0, 8.0);
    Plan plan;
    for (int g = 0; g < 2; ++g) {
        std::vector<Vec2> t;
        for (int i = 0; i < 15; ++i) t.push_back({40.0 + 6.0 * i + u(rng), 100.0 + 40.0 * g + u(rng)});
        plan.gestures.push_back(make_gesture(t, StrokeParams{0.4, 0.2}));
    }
    nlohmann::json req{{"plan", plan_to_json(plan)}, {"model", "bench.dpp"}, {"seed", 1}, {"bias", 0.5}};

    std::vector<double> ms;
    std::size_t reply_bytes = 0, samples = 0;
    for (int i = 0; i < requests + 5; ++i) {
        // Each request moves one target, as a drag does.
        req["plan"]["gestures"][0]["targets"][i % 15][0] = 40.0 + 6.0 * (i % 15) + u(rng);
        const std::string body = req.dump();
        const auto t0 = std::chrono::steady_clock::now();
        const StudioReply r = api.handle("POST", "/api/stylise", body);
        const auto t1 = std::chrono::steady_clock::now();
        if (r.status != 200) throw std::runtime_error("bench studio: " + r.body);
        if (i >= 5) ms.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());  // after warm-up
        reply_bytes = r.body.size();
        if (i == 0) samples = nlohmann::json::parse(r.body)["trajectory"]["samples"].get<std::size_t>();
    }
    std::sort(ms.begin(), ms.end());
    auto pct = [&](double q) { return ms[static_cast<std::size_t>(std::floor(q * static_cast<double>(ms.size() - 1)))]; };
    std::cout << nlohmann::json{{"benchmark", "studio"},
                                {"requests", ms.size()},
                                {"targets", 30},
                                {"model", "2x128 K=10"},
                                {"samples", samples},
                                {"reply_bytes", reply_bytes},
                                {"roundtrip_median_ms", pct(0.5)},
                                {"roundtrip_p90_ms", pct(0.9)},
                                {"roundtrip_min_ms", ms.front()},
                                {"goal_ms", 20}}
                     .dump()
              << "\n";
}

const BenchRegistration registration{"studio", "Studio drag → redraw round trip: POST /api/stylise, 30 targets, 2×128 model, server side; [--requests N]",
                                     &run_studio_bench};

}  // namespace
}  // namespace ductus::cli
