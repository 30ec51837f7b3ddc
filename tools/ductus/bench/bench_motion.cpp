// ductus bench motion: compile throughput. "segments_per_s" is G-code segments emitted per second
// by the emitter (segmentation, feeds, formatting); "…_end_to_end" includes layout, the envelope
// guard, IK and time scaling; the same for EBB moves. Times are the thread's CPU time, so a busy
// shared machine does not count time the bench spent preempted.
#include <malloc.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include <algorithm>
#include <chrono>
#include <iostream>
#include <random>

#include <nlohmann/json.hpp>

#include "command.hpp"
#include "ductus/motion/compile.hpp"
#include "ductus/motion/machine.hpp"
#include "ductus/planner/errors.hpp"
#include "ductus/planner/trajectory.hpp"

namespace ductus::cli {
namespace {

Plan bench_plan(std::size_t gestures, std::size_t strokes, std::uint32_t seed) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> step(-8.0, 8.0);
    std::uniform_real_distribution<double> theta(-1.2, 1.2);
    std::uniform_real_distribution<double> dt(0.2, 0.6);
    std::uniform_real_distribution<double> start(0.0, 200.0);
    Plan plan;
    for (std::size_t g = 0; g < gestures; ++g) {
        Gesture ge;
        ge.targets.push_back({start(rng), start(rng)});
        for (std::size_t i = 0; i < strokes; ++i) {
            ge.targets.push_back(ge.targets.back() + Vec2{step(rng), step(rng)});
            ge.strokes.push_back({i == 0 ? 0.0 : dt(rng), theta(rng), kDefaultStrokeDuration, kDefaultAsymmetry});
        }
        plan.gestures.push_back(std::move(ge));
    }
    return plan;
}

struct Measure {
    double seconds = 0.0;
    std::size_t segments = 0;
    std::size_t bytes = 0;
    int rounds = 0;
    motion::ProgramReport report;
    motion::StageTimes stages;
};

Measure measure(const Trajectory& t, const motion::MachineProfile& m, motion::OutputFormat f) {
    Measure r;
    motion::CompileOptions o;
    o.layout.fit = motion::Fit::page;
    const auto begin = std::chrono::steady_clock::now();
    double wall = 0.0;
    while (wall < 1.0 || r.rounds < 3) {
        const motion::Program p = motion::compile(t, m, f, o, &r.report, &r.stages);
        r.bytes += p.text().size();
        r.segments += r.report.motion_segments;
        ++r.rounds;
        r.seconds = r.stages.prepare_s + r.stages.emit_s;
        wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count();
    }
    return r;
}

/// A big plotter drawing: `points` points in polylines of 200, smooth random walks on an A3 page.
void write_big_svg(const std::string& path, std::size_t points, std::uint32_t seed) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    std::ofstream out(path);
    out << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"420mm\" height=\"297mm\" viewBox=\"0 0 420 297\">\n";
    char buf[64];
    for (std::size_t done = 0; done < points;) {
        double x = 20 + 380 * u(rng), y = 20 + 257 * u(rng), heading = 6.283 * u(rng);
        out << "<polyline fill=\"none\" stroke=\"black\" points=\"";
        for (int i = 0; i < 200 && done < points; ++i, ++done) {
            std::snprintf(buf, sizeof buf, "%.2f,%.2f ", x, y);
            out << buf;
            heading += 0.6 * (u(rng) - 0.5);
            x = std::clamp(x + 0.5 * std::cos(heading), 5.0, 415.0);
            y = std::clamp(y + 0.5 * std::sin(heading), 5.0, 292.0);
        }
        out << "\"/>\n";
    }
    out << "</svg>\n";
}

/// `ductus compile` of that drawing in a child process: its wall time and peak resident memory.
nlohmann::json big_compile(std::size_t points) {
    const auto dir = std::filesystem::temp_directory_path() / ("ductus-bench-" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir);
    const std::string svg = (dir / "big.svg").string();
    write_big_svg(svg, points, 5);
    const std::string out = (dir / "big.ebb").string(), preview = (dir / "preview.svg").string();
    const auto begin = std::chrono::steady_clock::now();
    const pid_t pid = ::fork();
    if (pid == 0) {
        ::execl("/proc/self/exe", "ductus", "compile", svg.c_str(), "--machine", "axidraw-a3", "-o", out.c_str(), "--svg", preview.c_str(),
                "--no-progress", static_cast<char*>(nullptr));
        ::_exit(127);
    }
    int status = 0;
    rusage usage{};
    ::wait4(pid, &status, 0, &usage);
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count();
    nlohmann::json j{{"big_points", points},
                     {"big_compile_s", seconds},
                     {"big_compile_peak_mb", static_cast<double>(usage.ru_maxrss) / 1024.0},
                     {"big_compile_exit", WIFEXITED(status) ? WEXITSTATUS(status) : -1},
                     {"big_preview_mb", std::filesystem::exists(preview) ? static_cast<double>(std::filesystem::file_size(preview)) / 1e6 : 0.0}};
    std::filesystem::remove_all(dir);
    return j;
}

void run_motion_bench(const std::vector<std::string>& args) {
    std::size_t big_points = 1'000'000;
    for (std::size_t i = 0; i < args.size(); ++i) {
        if (args[i] == "--big-points" && i + 1 < args.size()) big_points = std::stoul(args[++i]);
        else if (args[i] == "--no-big") big_points = 0;
        else throw InputError("bench motion: unknown argument '" + args[i] + "' (--big-points N, --no-big)");
    }
    // Keep freed memory in the process between rounds: otherwise glibc unmaps the large buffers
    // after every compile and each round mostly measures the kernel zeroing fresh pages.
    mallopt(M_MMAP_THRESHOLD, 256 * 1024 * 1024);
    mallopt(M_TRIM_THRESHOLD, 512 * 1024 * 1024);
    const Plan plan = bench_plan(40, 12, 11);
    const Trajectory t = sample_plan(plan, 1000.0);
    const Measure g = measure(t, motion::preset("grbl-servo"), motion::OutputFormat::gcode);
    const Measure e = measure(t, motion::preset("axidraw"), motion::OutputFormat::ebb);
    std::cout << nlohmann::json{{"benchmark", "motion"},
                                {"input_samples", t.samples.size()},
                                {"gcode",
                                 {{"machine", "grbl-servo"},
                                  {"segments_per_compile", g.report.motion_segments},
                                  {"segments_per_s", static_cast<double>(g.segments) / g.stages.emit_s},
                                  {"segments_per_s_end_to_end", static_cast<double>(g.segments) / g.seconds},
                                  {"emit_s_per_compile", g.stages.emit_s / g.rounds},
                                  {"prepare_s_per_compile", g.stages.prepare_s / g.rounds},
                                  {"input_samples_per_s", static_cast<double>(t.samples.size()) * g.rounds / g.seconds},
                                  {"text_bytes_per_compile", g.bytes / static_cast<std::size_t>(g.rounds)},
                                  {"chord_error_mm", g.report.chord_error_mm},
                                  {"time_scale", g.report.time_scale}}},
                                {"ebb",
                                 {{"machine", "axidraw"},
                                  {"moves_per_compile", e.report.motion_segments},
                                  {"moves_per_s", static_cast<double>(e.segments) / e.stages.emit_s},
                                  {"moves_per_s_end_to_end", static_cast<double>(e.segments) / e.seconds},
                                  {"chord_error_mm", e.report.chord_error_mm}}},
                                {"big", big_points > 0 ? big_compile(big_points) : nlohmann::json(nullptr)}}
                     .dump()
              << "\n";
}

const BenchRegistration registration{"motion", "compile throughput: G-code segments and EBB moves per second",
                                     &run_motion_bench};

}  // namespace
}  // namespace ductus::cli
