// ductus bench paths [--survey DIR] [--seed N] [--paths N]: optimise_paths throughput on AxiDraw's
// Woolf (11,654 two-point paths) and a generated drawing of 100,000 short paths, and with
// --survey DIR, for every SVG in DIR and each of its layers, pen-downs and pen-up travel in file
// order, with join_adjoining, and after optimise_paths, starting from the page's top-left corner.
#include <algorithm>
#include <chrono>
#include <ctime>
#include <filesystem>
#include <iostream>
#include <map>
#include <random>

#include <nlohmann/json.hpp>

#include "command.hpp"
#include "data_dir.hpp"
#include "ductus/planner/drawing_io.hpp"
#include "ductus/planner/errors.hpp"
#include "ductus/planner/path_optimise.hpp"
#include "ductus/planner/path_order.hpp"

namespace ductus::cli {
namespace {

double process_cpu_seconds() { return static_cast<double>(std::clock()) / CLOCKS_PER_SEC; }

/// The SVG reader puts y up from the page's bottom edge, so the top-left corner, where a plotter's
/// home usually is, is (0, page height); without a page, the top-left of the drawing.
Vec2 top_left(const Trace& t) {
    if (t.page) return {0.0, t.page->height_mm};
    const auto b = trace_bounds(t);
    return b ? Vec2{b->min.x, b->max.y} : Vec2{};
}

/// Seeded, like a generative plot: polylines cut into pieces of 1–3 segments that are shuffled
/// and half reversed (so pieces touch end to end in no order), loops, and free short segments,
/// on an A3 page, until `count` paths.
Trace generated_drawing(std::size_t count, unsigned seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> x(0.0, 420.0), y(0.0, 297.0), step(-3.0, 3.0), unit(0.0, 1.0);
    Trace t;
    t.page = PageSize{420.0, 297.0};
    auto add = [&](std::vector<Vec2> pts) {
        TraceStroke s;
        for (const Vec2 p : pts) s.points.push_back({p});
        t.strokes.push_back(std::move(s));
    };
    while (t.strokes.size() < count) {
        const Vec2 p0{x(rng), y(rng)};
        if (unit(rng) < 0.4) {
            add({p0, p0 + Vec2{step(rng), step(rng)}});
            continue;
        }
        std::vector<Vec2> line{p0};
        const int n = 3 + static_cast<int>(unit(rng) * 10);
        for (int k = 0; k < n; ++k) line.push_back(line.back() + Vec2{step(rng), step(rng)});
        if (unit(rng) < 0.2) line.push_back(p0);
        for (std::size_t from = 0; from + 1 < line.size() && t.strokes.size() < count;) {
            const std::size_t to = std::min(line.size() - 1, from + 1 + static_cast<std::size_t>(unit(rng) * 3));
            std::vector<Vec2> piece(line.begin() + static_cast<std::ptrdiff_t>(from), line.begin() + static_cast<std::ptrdiff_t>(to) + 1);
            if (unit(rng) < 0.5) std::reverse(piece.begin(), piece.end());
            add(std::move(piece));
            from = to;
        }
    }
    std::shuffle(t.strokes.begin(), t.strokes.end(), rng);
    return t;
}

nlohmann::json optimise_row(const Trace& trace, Vec2 start) {
    PathOptimiseOptions o;
    o.start = start;
    PathOptimiseStats st;
    const double c0 = process_cpu_seconds();
    const auto w0 = std::chrono::steady_clock::now();
    const Trace out = optimise_paths(trace, o, &st);
    const double cpu = process_cpu_seconds() - c0;
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
    PathOrderStats greedy;
    order_paths(trace, start, o.merge_tolerance, &greedy);
    return {{"paths_in", st.paths_in},
            {"pen_downs_join_adjoining", join_adjoining(trace, o.merge_tolerance).strokes.size()},
            {"pen_downs_after", st.paths_out},
            {"merged", st.merged},
            {"duplicates", st.duplicates},
            {"reversed", st.reversed},
            {"reloops", st.reloops},
            {"travel_before_mm", st.travel_before},
            {"travel_order_paths_mm", greedy.travel_after},
            {"travel_after_mm", st.travel_after},
            {"chosen", st.chosen},
            {"improve_moves", st.improve_moves},
            {"budget_exhausted", st.budget_exhausted},
            {"cpu_s", cpu},
            {"wall_s", wall},
            {"paths_per_cpu_s", static_cast<double>(st.paths_in) / std::max(cpu, 1e-9)}};
}

nlohmann::json survey(const std::string& dir) {
    std::vector<std::filesystem::path> svgs;
    for (const auto& e : std::filesystem::directory_iterator(dir))
        if (e.path().extension() == ".svg") svgs.push_back(e.path());
    std::sort(svgs.begin(), svgs.end());
    nlohmann::json rows = nlohmann::json::array();
    for (const auto& path : svgs) {
        Trace whole;
        try {
            whole = read_drawing_file(path.string());
        } catch (const InputError& e) {
            rows.push_back({{"file", path.filename().string()}, {"refused", e.what()}});
            continue;
        }
        // One pen a layer: each layer is ordered on its own, from the same home.
        std::map<std::uint32_t, Trace> layers;
        for (const TraceStroke& s : whole.strokes) {
            Trace& l = layers[s.layer];
            if (l.strokes.empty()) l.page = whole.page;
            l.strokes.push_back(s);
        }
        for (const auto& [layer, trace] : layers) {
            nlohmann::json row{{"file", path.filename().string()}, {"layer", layer}};
            row.update(optimise_row(trace, top_left(whole)));
            rows.push_back(std::move(row));
        }
    }
    return rows;
}

void run_paths_bench(const std::vector<std::string>& args) {
    std::string survey_dir;
    unsigned seed = 1;
    std::size_t count = 100'000;
    for (std::size_t i = 0; i < args.size(); ++i) {
        auto value = [&](const char* what) {
            if (i + 1 >= args.size()) throw InputError(std::string("bench paths: ") + args[i] + " needs " + what);
            return args[++i];
        };
        if (args[i] == "--survey") {
            survey_dir = value("a folder");
        } else if (args[i] == "--seed") {
            seed = static_cast<unsigned>(std::stoul(value("a number")));
        } else if (args[i] == "--paths") {
            count = std::stoul(value("a number"));
        } else {
            throw InputError("bench paths: unknown argument '" + args[i] + "' (expected --survey DIR, --seed N, --paths N)");
        }
    }
    nlohmann::json out{{"benchmark", "paths"}};
    const std::string woolf_path = (data_dir() / "reference/svg/axidraw-woolf.svg").string();
    const Trace woolf = read_drawing_file(woolf_path);
    out["woolf"] = optimise_row(woolf, top_left(woolf));
    const Trace generated = generated_drawing(count, seed);
    nlohmann::json g = optimise_row(generated, top_left(generated));
    g["seed"] = seed;
    out["generated"] = g;
    if (!survey_dir.empty()) out["survey"] = survey(survey_dir);
    std::cout << out.dump() << "\n";
}

const BenchRegistration registration{"paths",
                                     "optimise_paths throughput on Woolf and 100,000 generated paths; --survey DIR: "
                                     "pen-downs and pen-up travel before and after for every SVG (and layer) in DIR",
                                     &run_paths_bench};

}  // namespace
}  // namespace ductus::cli
