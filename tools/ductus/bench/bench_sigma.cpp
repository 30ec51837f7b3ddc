// ductus bench sigma: ΣΛ sampling throughput (position + velocity) for a 50-stroke plan at 1 kHz.
#include <chrono>
#include <cmath>
#include <iostream>
#include <random>

#include <nlohmann/json.hpp>

#include "command.hpp"
#include "ductus/planner/sigma_lognormal.hpp"
#include "ductus/planner/trajectory.hpp"

namespace ductus::cli {
namespace {

Plan bench_plan(std::size_t strokes, std::uint32_t seed) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> step(-60.0, 60.0);
    std::uniform_real_distribution<double> theta(-1.0, 1.0);
    std::uniform_real_distribution<double> dt(0.2, 0.6);
    Gesture g;
    g.targets.push_back({0, 0});
    for (std::size_t i = 0; i < strokes; ++i) {
        g.targets.push_back(g.targets.back() + Vec2{step(rng), step(rng)});
        g.strokes.push_back({i == 0 ? 0.0 : dt(rng), theta(rng), kDefaultStrokeDuration, kDefaultAsymmetry});
    }
    return Plan{{g}, kDefaultPenUpGap};
}

void run_sigma_bench(const std::vector<std::string>&) {
    const Plan plan = bench_plan(50, 7);
    const double rate = 1000.0;
    std::size_t samples = 0;
    double checksum = 0.0;
    const auto begin = std::chrono::steady_clock::now();
    double elapsed = 0.0;
    int rounds = 0;
    while (elapsed < 1.0 || rounds < 5) {
        const Trajectory t = sample_plan(plan, rate);
        samples += t.samples.size();
        checksum += t.samples[t.samples.size() / 2].position.x;
        ++rounds;
        elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count();
    }
    // The kernel alone, without building Sample records: the figure the model evaluation reaches.
    const GestureMotion motion(plan.gestures.front());
    const std::vector<double> times = time_grid(motion.start_time(), motion.end_time(), rate);
    std::vector<Vec2> pos(times.size());
    std::vector<Vec2> vel(times.size());
    std::size_t kernel_samples = 0;
    const auto kbegin = std::chrono::steady_clock::now();
    double kelapsed = 0.0;
    while (kelapsed < 1.0) {
        motion.evaluate(times, pos, vel);
        kernel_samples += times.size();
        checksum += pos[times.size() / 2].y;
        kelapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - kbegin).count();
    }
    std::cout << nlohmann::json{{"benchmark", "sigma"},
                                {"strokes", 50},
                                {"rate_hz", rate},
                                {"samples_per_plan", samples / static_cast<std::size_t>(rounds)},
                                {"samples_per_s", static_cast<double>(kernel_samples) / kelapsed},
                                {"trajectory_samples_per_s", static_cast<double>(samples) / elapsed},
                                {"threads", 1},
                                {"checksum", checksum}}
                     .dump()
              << "\n";
}

const BenchRegistration registration{"sigma", "ΣΛ samples/s (position + velocity), 50 strokes at 1 kHz, one thread",
                                     &run_sigma_bench};

}  // namespace
}  // namespace ductus::cli
