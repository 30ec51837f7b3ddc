// ductus bench geometry [SVG…]: exact-geometry compile throughput on real plotter files, with the
// fidelity of each result against its input. Default files: AxiDraw's Woolf (11,654 two-point
// paths) and vpype's 7k-line benchmark. `--survey DIR` compiles every SVG in DIR for the AxiDraw
// and the GRBL plotter (fitted when it does not fit as drawn) and reports the worst deviation.
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <ctime>
#include <filesystem>
#include <iostream>

#include <nlohmann/json.hpp>

#include "command.hpp"
#include "data_dir.hpp"
#include "ductus/motion/machine.hpp"
#include "ductus/planner/errors.hpp"
#include "motion_cli.hpp"

namespace ductus::cli {
namespace {

double cpu_seconds() {
    timespec ts{};
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

double peak_rss_mb() {
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    return static_cast<double>(u.ru_maxrss) / 1024.0;
}

nlohmann::json compile_one(const std::string& path, const std::string& machine, LayoutFlags layout) {
    const motion::MachineProfile m = motion::preset(machine);
    const double c0 = cpu_seconds();
    const auto w0 = std::chrono::steady_clock::now();
    const CompiledInput r = compile_input(path, m, motion::native_format(m), layout, GeometryFlags{}, 1000.0, true);
    const double cpu = cpu_seconds() - c0;
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
    return {{"machine", machine},
            {"fit", layout.fit},
            {"compile_cpu_s", cpu},
            {"compile_wall_s", wall},
            {"commands", r.report.commands},
            {"commands_per_s", static_cast<double>(r.report.commands) / cpu},
            {"pen_down_mm", r.report.pen_down_mm},
            {"pen_down_mm_per_cpu_s", r.report.pen_down_mm / cpu},
            {"gestures", r.report.gestures},
            {"plot_duration_s", r.report.duration_s},
            {"time_scale", r.report.time_scale},
            {"input_deviation_mm", r.report.input_deviation_mm.value_or(-1.0)},
            {"input_deviation_p99_mm", r.report.input_deviation_p99_mm.value_or(-1.0)},
            {"peak_rss_mb", peak_rss_mb()}};
}

/// As drawn, or fitted when the machine refuses it as drawn (the row says which and why).
nlohmann::json compile_as_drawn_or_fitted(const std::string& path, const std::string& machine) {
    LayoutFlags layout;
    try {
        return compile_one(path, machine, layout);
    } catch (const InputError& e) {
        layout.fit = "page";
        try {
            nlohmann::json row = compile_one(path, machine, layout);
            row["as_drawn_refused"] = e.what();
            return row;
        } catch (const InputError& e2) {
            return {{"machine", machine}, {"refused", e2.what()}};
        }
    }
}

void run_geometry_bench(const std::vector<std::string>& args) {
    std::vector<std::string> files;
    std::string survey;
    for (std::size_t i = 0; i < args.size(); ++i) {
        if (args[i] == "--survey") {
            if (i + 1 >= args.size()) throw InputError("bench geometry: --survey needs a folder");
            survey = args[++i];
        } else {
            files.push_back(args[i]);
        }
    }
    nlohmann::json out{{"benchmark", "geometry"}};
    if (!survey.empty()) {
        std::vector<std::filesystem::path> svgs;
        for (const auto& e : std::filesystem::directory_iterator(survey))
            if (e.path().extension() == ".svg") svgs.push_back(e.path());
        std::sort(svgs.begin(), svgs.end());
        double worst = 0.0;
        std::string worst_file;
        nlohmann::json rows = nlohmann::json::array();
        for (const auto& p : svgs)
            for (const char* machine : {"axidraw", "grbl-servo"}) {
                nlohmann::json row{{"file", p.filename().string()}};
                row.update(compile_as_drawn_or_fitted(p.string(), machine));
                if (row.contains("input_deviation_mm") && row["input_deviation_mm"].get<double>() > worst) {
                    worst = row["input_deviation_mm"].get<double>();
                    worst_file = row["file"].get<std::string>() + " on " + machine;
                }
                rows.push_back(std::move(row));
            }
        out["survey"] = rows;
        out["worst_input_deviation_mm"] = worst;
        out["worst"] = worst_file;
        std::cout << out.dump() << "\n";
        return;
    }
    if (files.empty())
        for (const char* f : {"axidraw-woolf.svg", "vpype-7k_lines.svg"})
            files.push_back((data_dir() / "reference/svg" / f).string());
    nlohmann::json results = nlohmann::json::array();
    for (const std::string& f : files) {
        nlohmann::json row{{"file", std::filesystem::path(f).filename().string()}};
        row["ebb"] = compile_as_drawn_or_fitted(f, "axidraw");
        row["gcode"] = compile_as_drawn_or_fitted(f, "grbl-servo");
        results.push_back(std::move(row));
    }
    out["files"] = results;
    std::cout << out.dump() << "\n";
}

const BenchRegistration registration{"geometry",
                                     "exact-geometry compile of real SVGs (default: Woolf, 7k lines); --survey DIR: worst "
                                     "deviation from the input over every SVG in DIR",
                                     &run_geometry_bench};

}  // namespace
}  // namespace ductus::cli
