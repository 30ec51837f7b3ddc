// ductus bench reconstruct: reconstruction time per 1000 input samples, over seeded synthetic traces
// (random ΣΛ plans of 3–20 strokes sampled at 200 Hz), one thread.
#include <chrono>
#include <ctime>
#include <cmath>
#include <iostream>
#include <numbers>
#include <random>

#include <nlohmann/json.hpp>

#include "command.hpp"
#include "ductus/planner/reconstruct.hpp"

namespace ductus::cli {
namespace {

double uniform(std::mt19937_64& rng, double lo, double hi) {
    return lo + (hi - lo) * static_cast<double>(rng() >> 11) * 0x1.0p-53;
}

Plan bench_plan(std::mt19937_64& rng) {
    const auto m = static_cast<int>(3 + rng() % 18);
    Gesture g;
    g.targets.push_back({0, 0});
    double heading = 0.0;
    for (int i = 0; i < m; ++i) {
        heading += uniform(rng, -2.6, 2.6);
        const double len = uniform(rng, 15.0, 80.0);
        g.targets.push_back(g.targets.back() + Vec2{len * std::cos(heading), len * std::sin(heading)});
        g.strokes.push_back({i == 0 ? 0.0 : uniform(rng, 0.25, 0.85), uniform(rng, -1.2, 1.2), kDefaultStrokeDuration, kDefaultAsymmetry});
    }
    return Plan{{g}, kDefaultPenUpGap};
}

void run_reconstruct_bench(const std::vector<std::string>&) {
    std::mt19937_64 rng(42);
    std::vector<Trace> traces;
    std::size_t samples = 0;
    for (int k = 0; k < 50; ++k) {
        traces.push_back(trace_from_plan(bench_plan(rng), 200.0));
        for (const TraceStroke& s : traces.back().strokes) samples += s.points.size();
    }
    double checksum = 0.0;
    std::size_t rounds = 0;
    std::size_t strokes = 0;
    // Thread CPU time is the headline figure: on a shared machine the wall clock counts other jobs too.
    auto cpu_now = [] {
        timespec ts{};
        clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
        return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
    };
    const double cpu_begin = cpu_now();
    const auto begin = std::chrono::steady_clock::now();
    double elapsed = 0.0;
    while (elapsed < 2.0 || rounds < 2) {
        for (const Trace& t : traces) {
            const ReconstructionResult r = reconstruct(t);
            checksum += r.snr_t_db;
            strokes += r.strokes;
        }
        ++rounds;
        elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count();
    }
    const double cpu = cpu_now() - cpu_begin;
    const double total_samples = static_cast<double>(samples * rounds);
    std::cout << nlohmann::json{{"benchmark", "reconstruct"},
                                {"traces", traces.size()},
                                {"input_samples", samples},
                                {"rounds", rounds},
                                {"ms_per_1000_samples", cpu * 1e3 / total_samples * 1000.0},
                                {"wall_ms_per_1000_samples", elapsed * 1e3 / total_samples * 1000.0},
                                {"ms_per_trace", cpu * 1e3 / static_cast<double>(traces.size() * rounds)},
                                {"clock", "thread CPU time"},
                                {"mean_snr_t_db", checksum / static_cast<double>(traces.size() * rounds)},
                                {"strokes_per_trace", static_cast<double>(strokes) / static_cast<double>(traces.size() * rounds)},
                                {"threads", 1}}
                     .dump()
              << "\n";
}

const BenchRegistration registration{"reconstruct", "ΣΛ reconstruction ms per 1000 input samples (synthetic traces, 200 Hz), one thread",
                                     &run_reconstruct_bench};

}  // namespace
}  // namespace ductus::cli
