// ductus bench rmdn: RMDN training step (batch 32, L = 64) and batch-1 sampling (64 steps) for the
// paper's 2×400/K = 20 and the CI-sized 2×128/K = 10 networks, fp32.
#include <algorithm>
#include <chrono>
#include <ctime>
#include <iostream>
#include <random>
#include <string>

#include <nlohmann/json.hpp>

#include "command.hpp"
#include "ductus/planner/rmdn.hpp"
#include "ductus/planner/rmdn_sample.hpp"
#include "ductus/planner/rmdn_train.hpp"

namespace ductus::cli {
namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

double cpu_ms(clockid_t clock) {
    timespec ts{};
    clock_gettime(clock, &ts);
    return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) * 1e-6;
}

double thread_cpu_ms() { return cpu_ms(CLOCK_THREAD_CPUTIME_ID); }
double process_cpu_ms() { return cpu_ms(CLOCK_PROCESS_CPUTIME_ID); }

// Median wall-clock, calling-thread CPU and process CPU milliseconds of `rounds` runs after one
// warm-up. The CPU figures exclude time spent preempted, which matters on a shared machine; with
// --threads N the thread figure is the caller's share and the process figure the total work.
struct Timing {
    double wall = 0, cpu = 0, process = 0;
};
std::vector<Timing> g_timings;

template <class F>
double median_ms(int rounds, F&& f) {
    f();
    std::vector<double> t, c, p;
    for (int i = 0; i < rounds; ++i) {
        const double c0 = thread_cpu_ms();
        const double p0 = process_cpu_ms();
        const auto t0 = Clock::now();
        f();
        t.push_back(ms_since(t0));
        c.push_back(thread_cpu_ms() - c0);
        p.push_back(process_cpu_ms() - p0);
    }
    std::sort(t.begin(), t.end());
    std::sort(c.begin(), c.end());
    std::sort(p.begin(), p.end());
    g_timings.push_back({t[t.size() / 2], c[c.size() / 2], p[p.size() / 2]});
    return t[t.size() / 2];
}

double train_step_ms(rmdn::Shape shape, int rounds, int threads) {
    constexpr int B = 32, L = 64;
    rmdn::Network<float> net(shape);
    net.initialise(1);
    std::mt19937_64 rng(2);
    std::normal_distribution<float> n(0.0f, 1.0f);
    std::vector<rmdn::Sequence> seqs(B);
    std::vector<rmdn::Window> windows;
    for (std::size_t b = 0; b < seqs.size(); ++b) {
        for (int i = 0; i < L * shape.inputs; ++i) seqs[b].inputs.push_back(n(rng));
        for (int i = 0; i < L * 2; ++i) seqs[b].targets.push_back(n(rng));
        windows.push_back({b, 0, L});
    }
    rmdn::Adam adam;
    rmdn::TrainConfig config;
    config.threads = threads;
    rmdn::StepScratch scratch;
    std::uint64_t seed = 0;
    return median_ms(rounds, [&] { rmdn::train_step(net, adam, seqs, windows, config, ++seed, scratch); });
}

double sample_ms(rmdn::Shape shape, int rounds) {
    rmdn::Network<float> net(shape);
    net.initialise(1);
    rmdn::MixtureSampler sampler(3, 0.0);
    std::vector<float> x(static_cast<std::size_t>(shape.inputs), 0.1f);
    std::vector<float> y(static_cast<std::size_t>(shape.outputs()));
    double checksum = 0.0;
    // initial_state() also snapshots (packs) the weights for step(); that is per model, not per step.
    rmdn::State<float> state = net.initial_state();
    const double ms = median_ms(rounds, [&] {
        std::fill(state.h.begin(), state.h.end(), 0.0f);
        std::fill(state.c.begin(), state.c.end(), 0.0f);
        for (int i = 0; i < 64; ++i) {
            net.step(state, x, y);
            const auto [a, b] = sampler.sample(y, shape.mixtures);
            x[3] = static_cast<float>(a);
            x[4] = static_cast<float>(b);
            checksum += a;
        }
    });
    return checksum == 12345.678 ? ms + 1e-9 : ms;  // keeps the work observable
}

void run_rmdn_bench(const std::vector<std::string>& args) {
    int threads = 1;
    for (std::size_t i = 0; i + 1 < args.size(); ++i)
        if (args[i] == "--threads") threads = std::max(1, std::stoi(args[i + 1]));
    const rmdn::Shape big{5, 400, 2, 20};
    const rmdn::Shape small{5, 128, 2, 10};
    nlohmann::json out{{"benchmark", "rmdn"},
                       {"batch", 32},
                       {"seq_length", 64},
                       {"train_step_ms_2x400", train_step_ms(big, 7, threads)},
                       {"train_step_ms_2x128", train_step_ms(small, 21, threads)},
                       {"sample64_ms_2x400", sample_ms(big, 31)},
                       {"sample64_ms_2x128", sample_ms(small, 201)},
                       {"threads", threads}};
    const char* names[] = {"train_step_ms_2x400", "train_step_ms_2x128", "sample64_ms_2x400", "sample64_ms_2x128"};
    for (std::size_t i = 0; i < g_timings.size() && i < 4; ++i) {
        out[std::string("cpu_") + names[i]] = g_timings[i].cpu;
        if (i < 2) out[std::string("process_cpu_") + names[i]] = g_timings[i].process;
    }
    std::cout << out.dump() << "\n";
}

const BenchRegistration registration{"rmdn", "RMDN fp32: training step (batch 32, L = 64) and 64-step batch-1 sampling, 2×400 and 2×128; [--threads N]",
                                     &run_rmdn_bench};

}  // namespace
}  // namespace ductus::cli
