// ductus bench sim: how much faster than real time the simulators run, the planner occupancy of
// SimGrbl under steady streaming, and the dry-run fidelity of the bundled drawing per machine.
#include <chrono>
#include <cmath>
#include <ctime>
#include <cstdio>
#include <deque>
#include <iostream>

#include <nlohmann/json.hpp>

#include "command.hpp"
#include "data_dir.hpp"
#include "ductus/motion/compile.hpp"
#include "ductus/planner/plan_json.hpp"
#include "ductus/sim/dry_run.hpp"
#include "ductus/sim/loopback.hpp"
#include "ductus/sim/machine_config.hpp"
#include "inputs.hpp"
#include "io.hpp"

namespace ductus::cli {
namespace {

// Steady drawing: a circle of 0.5 mm G1 segments at 50 mm/s, streamed by character counting at
// 115200 baud; the share of time the planner holds ≥ 12 of its 15 blocks.
nlohmann::json steady_occupancy() {
    sim::SimGrblOptions o = sim::grbl_options_for(motion::preset("grbl-servo"));
    sim::SimGrbl grbl(o);
    sim::Loopback link(grbl, {115200.0});
    while (link.read_line(1.0).find("Grbl") == std::string::npos) {}
    std::vector<std::string> lines{"G1 F3000"};
    const double r = 40.0;
    const int n = static_cast<int>(2 * M_PI * r / 0.5);
    for (int k = 0; k <= 3 * n; ++k) {
        char buf[64];
        const double a = 2 * M_PI * k / n;
        std::snprintf(buf, sizeof buf, "G1 X%.3f Y%.3f", 100 + r * std::cos(a), 100 + r * std::sin(a));
        lines.emplace_back(buf);
    }
    std::deque<std::size_t> in_flight;
    std::size_t used = 0, next = 0, answered = 0;
    while (answered < lines.size()) {
        while (next < lines.size() && used + lines[next].size() + 1 <= 127) {
            link.write(lines[next] + "\n");
            in_flight.push_back(lines[next].size() + 1);
            used += lines[next++].size() + 1;
        }
        const std::string reply = link.read_line(10.0);
        if (reply == "ok" || reply.rfind("error", 0) == 0) {
            used -= in_flight.front();
            in_flight.pop_front();
            ++answered;
        }
    }
    grbl.run_until_idle(link.now() + 60.0);
    const auto& lr = grbl.lines();
    const double t0 = lr[lr.size() / 10].t_received, t1 = lr[lr.size() * 9 / 10].t_received;
    return {{"segments", lines.size() - 1}, {"segment_mm", 0.5}, {"feed_mm_s", 50}, {"baud", 115200},
            {"occupancy_ge_12", sim::occupancy_fraction_at_least(grbl.planner_occupancy(), 12, t0, t1)},
            {"occupancy_ge_15", sim::occupancy_fraction_at_least(grbl.planner_occupancy(), 15, t0, t1)}};
}

void run_sim_bench(const std::vector<std::string>&) {
    nlohmann::json machines = nlohmann::json::array();
    double virtual_total = 0.0, real_total = 0.0;
    // The bundled example plan, a reconstructed graffiti tag and a handwritten letter.
    for (const char* drawing : {"examples/loops.plan.json", "reference/gml/temptTag-2010_6_7_14_52_1.gml",
                                "reference/handwriting/jules/A.gml"}) {
    const Trajectory input = sample_plan(load_plan_input((data_dir() / drawing).string()), 1000.0);
    for (const char* name : {"grbl-servo", "grbl-z", "axidraw"}) {
        const motion::MachineProfile m = motion::preset(name);
        const motion::CompileOptions co;
        motion::ProgramReport report;
        const motion::Program program = motion::compile(input, m, motion::native_format(m), co, &report);
        const Trajectory planned = motion::plan_timeline(input, m, co, 1000.0).trajectory;
        const std::string text = program.text();
        const auto kind = m.dialect == motion::Dialect::ebb ? sim::ProgramKind::ebb : sim::ProgramKind::gcode;
        sim::DryRunResult r;
        int rounds = 0;
        double real = 0.0, simulated = 0.0, cpu = 0.0;
        while (real < 1.0 || rounds < 3) {
            const std::clock_t c0 = std::clock();
            r = sim::dry_run(text, kind, m, {}, planned);
            cpu += static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
            ++rounds;
            real += r.real_s;
            simulated += r.sim_s;
        }
        const double virtual_s = r.virtual_s;
        virtual_total += virtual_s * rounds;
        real_total += simulated;
        const auto& f = r.fidelity;
        // Also against the program's own plan (the dry run's default: the firmware model of the text).
        const sim::Fidelity own = sim::dry_run(text, kind, m, {}).fidelity;
        machines.push_back({{"drawing", drawing}, {"machine", name}, {"commands", program.commands.size()}, {"planned_duration_s", report.duration_s},
                            {"duration_s", f.duration_s}, {"duration_ratio", f.duration_s / report.duration_s},
                            {"speed_error", f.speed_error}, {"shape_error", f.shape_error},
                            {"path_deviation_mm", f.path_deviation_mm}, {"path_deviation_rms_mm", f.path_deviation_rms_mm},
                            {"errors", r.errors}, {"shape_error_vs_program", own.shape_error},
                            {"speed_error_vs_program", own.speed_error},
                            {"speedup_simulation", virtual_s * rounds / simulated},
                            {"speedup_dry_run", virtual_s * rounds / real},
                            {"speedup_dry_run_cpu", virtual_s * rounds / cpu}});
    }
    }
    std::cout << nlohmann::json{{"benchmark", "sim"},
                                {"threads", 1},
                                {"speedup_vs_real_time", virtual_total / real_total},  // simulation alone, wall clock
                                {"machines", machines},
                                {"steady_streaming", steady_occupancy()}}
                     .dump()
              << "\n";
}

const BenchRegistration registration{"sim", "Simulators: virtual vs real time, dry-run fidelity of the bundled drawing per machine, GRBL planner occupancy",
                                     &run_sim_bench};

}  // namespace
}  // namespace ductus::cli
