// ductus sim serve grbl|ebb|arm: a simulated device on a pty, in real time or faster.
// ductus sim run PROGRAM --machine M: a compiled program executed in virtual time, with a timing
// log, an SVG of planned against executed motion, and a fidelity report.
#include <csignal>
#include <cstdio>
#include <iostream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "command.hpp"
#include "ductus/motion/machine.hpp"
#include "ductus/planner/errors.hpp"
#include "ductus/planner/trajectory_io.hpp"
#include "ductus/sim/dry_run.hpp"
#include "ductus/sim/machine_config.hpp"
#include "ductus/sim/pty_server.hpp"
#include "ductus/sim/sim_arm.hpp"
#include "io.hpp"
#include "preview.hpp"

namespace ductus::cli {
namespace {

std::atomic<bool> g_stop{false};

void on_sim_serve_signal(int) { g_stop.store(true); }

double parse_speed(const std::string& s) {
    if (s == "max") return 0.0;
    char* end = nullptr;
    const double v = std::strtod(s.c_str(), &end);
    if (end == s.c_str() || *end != '\0' || !(v > 0.0)) throw InputError("--speed '" + s + "': expected a positive number or 'max'");
    return v;
}

struct ServeOptions {
    std::string kind;
    std::string link;
    std::string speed = "1";
    std::string machine;
    std::string log;
    std::string protocol = "framed";
    bool homing = false;
    bool json = false;
    std::vector<std::string> settings;  ///< grbl: N=V
};

void run_serve(const ServeOptions& o) {
    const double speed = parse_speed(o.speed);
    std::unique_ptr<sim::Device> device;
    sim::SimGrbl* grbl = nullptr;
    sim::SimEbb* ebb = nullptr;
    const bool want_log = !o.log.empty();
    if (o.kind != "grbl" && !o.settings.empty()) throw InputError("--setting: only the grbl simulator has GRBL settings");
    if (o.kind == "grbl") {
        const motion::MachineProfile m = motion::load_machine(o.machine.empty() ? "grbl-servo" : o.machine);
        sim::SimGrblOptions go = sim::grbl_options_for(m);
        go.log = want_log;
        if (o.homing) go.settings.values[22] = 1.0;  // boots locked in Alarm until $H or $X, as GRBL does
        sim::apply_setting_overrides(go.settings, o.settings, "--setting");
        auto d = std::make_unique<sim::SimGrbl>(go);
        grbl = d.get();
        device = std::move(d);
    } else if (o.kind == "ebb") {
        const motion::MachineProfile m = motion::load_machine(o.machine.empty() ? "axidraw" : o.machine);
        sim::SimEbbOptions eo = sim::ebb_options_for(m);
        eo.log = want_log;
        auto d = std::make_unique<sim::SimEbb>(eo);
        ebb = d.get();
        device = std::move(d);
    } else {
        sim::SimArmOptions ao;
        ao.log = want_log;
        std::unique_ptr<sim::ArmProtocol> proto;
        if (o.protocol == "framed") {
            ao.queue_capacity = 4096;  // frames are acknowledged on receipt: room for any window
            proto = std::make_unique<sim::ArmFramedProtocol>();
        } else {
            proto = std::make_unique<sim::ArmLineProtocol>();
        }
        device = std::make_unique<sim::SimArm>(ao, std::move(proto));
    }
    struct sigaction sa {};
    sa.sa_handler = on_sim_serve_signal;
    sigemptyset(&sa.sa_mask);
    sa.sa_flags = 0;  // no SA_RESTART: poll returns on the signal
    sigaction(SIGINT, &sa, nullptr);
    sigaction(SIGTERM, &sa, nullptr);
    // An Arduino (GRBL, the arm firmware) resets when its port opens (DTR); an EiBotBoard does not.
    sim::PtyServer server(*device, {o.link, speed, o.kind != "ebb"});
    std::cout << server.slave_path() << std::endl;
    std::cerr << "ductus sim serve: " << o.kind << " on " << server.slave_path()
              << (o.link.empty() ? "" : " (link " + o.link + ")") << ", speed " << o.speed << "; Ctrl-C stops\n";
    server.serve(g_stop);
    if (want_log) {
        const sim::MotionLog* log = grbl ? &grbl->log() : ebb ? &ebb->log() : nullptr;
        if (log != nullptr) write_output(o.log, log->to_csv());
    }
    if (o.json) {
        const auto& s = server.stats();
        nlohmann::json summary{{"device", o.kind},         {"pty", server.slave_path()}, {"bytes_in", s.bytes_in},
                               {"bytes_out", s.bytes_out}, {"connections", s.connections},  {"virtual_s", s.virtual_s},
                               {"real_s", s.real_s}};
        if (grbl != nullptr) summary["state"] = grbl->state_name();
        std::cout << summary.dump() << std::endl;
    }
}

struct RunOptions {
    std::string program;
    std::string machine;
    std::string format;
    std::string log;
    std::string svg;
    std::string report;
    std::string planned;
    std::string plan_log;
    double baud = 115200.0;
    bool json = false;
    bool no_progress = false;
};

nlohmann::json report_json(const sim::DryRunResult& r, const std::string& machine) {
    const auto& f = r.fidelity;
    const double virtual_s = r.virtual_s;
    return {{"machine", machine},
            {"duration_s", f.duration_s},
            {"planned_duration_s", f.planned_duration_s},
            {"duration_ratio", f.duration_ratio},
            {"speed_error", f.speed_error},
            {"shape_error", f.shape_error},
            {"shape_error_fitted", f.shape_error_fitted},
            {"clock_offset_s", f.clock_offset_s},
            {"clock_scale", f.clock_scale},
            {"path_deviation_mm", f.path_deviation_mm},
            {"path_deviation_rms_mm", f.path_deviation_rms_mm},
            {"lines", r.lines},
            {"errors", r.errors},
            {"alarms", r.alarms},
            {"pauses", r.pauses},
            {"bytes_lost", r.bytes_lost},
            {"planner_full_fraction", r.planner_full_fraction},
            {"virtual_s", virtual_s},
            {"real_s", r.real_s},
            {"sim_s", r.sim_s},
            {"speedup", r.sim_s > 0.0 ? virtual_s / r.sim_s : 0.0}};
}

// Speed against time for the preview, from a reduced trace (0 while the pen is up, as speed_series).
SpeedSeries trace_speed_series(const sim::MotionTrace& trace, std::string label, std::string color) {
    SpeedSeries series{std::move(label), std::move(color), {}, {}};
    const auto& vertices = trace.speed().vertices();
    for (std::size_t i = 0; i < vertices.size(); ++i) {
        series.t.push_back(vertices[i].t);
        series.speed.push_back(trace.speed().pen(i) ? vertices[i].v : 0.0);
    }
    return series;
}

void run_run(const RunOptions& o) {
    const std::string text = read_input(o.program);
    const motion::MachineProfile m = motion::load_machine(o.machine);
    std::string format = o.format;
    if (format.empty()) {
        const std::string ext = extension_of(o.program);
        if (ext == "gcode" || ext == "nc" || ext == "ngc" || ext == "gc") format = "gcode";
        else if (ext == "ebb") format = "ebb";
        else format = m.dialect == motion::Dialect::ebb ? "ebb" : "gcode";
    }
    if ((format == "ebb") != (m.dialect == motion::Dialect::ebb))
        throw InputError("program '" + o.program + "' is " + format + " but machine '" + m.name + "' speaks " +
                         std::string(motion::to_string(m.dialect)));
    if (m.dialect != motion::Dialect::grbl && m.dialect != motion::Dialect::ebb)
        throw InputError("machine '" + m.name + "': sim run simulates grbl and ebb machines");
    Trajectory planned;
    if (!o.planned.empty()) planned = trajectory_from_csv(read_input(o.planned), o.planned);
    sim::DryRunOptions dro;
    dro.baud = o.baud;
    dro.keep_executed_paths = !o.svg.empty();
    ProgressBar bar("sim run", !o.no_progress);
    dro.progress = [&](double f) { bar.update(f, "streaming"); };
    // The logs asked for are written as the samples come (hours at 1 kHz are not held), and
    // replace their files only once the run has succeeded.
    std::optional<StreamingOutput> log_out, plan_out;
    std::string row;
    if (!o.log.empty()) {
        log_out.emplace(o.log);
        log_out->write(sim::MotionLog::kCsvHeader);
        dro.on_log_sample = [&](const sim::LogSample& s) {
            row.clear();
            sim::MotionLog::append_csv(row, s);
            log_out->write(row);
        };
    }
    if (!o.plan_log.empty()) {
        plan_out.emplace(o.plan_log);
        plan_out->write(kTrajectoryCsvHeader);
        dro.on_planned_sample = [&](const Sample& s) {
            row.clear();
            append_csv_row(row, s);
            plan_out->write(row);
        };
    }
    const sim::DryRunResult r = sim::dry_run(text, format == "ebb" ? sim::ProgramKind::ebb : sim::ProgramKind::gcode, m,
                                             dro, std::move(planned));
    bar.finish();
    const nlohmann::json rep = report_json(r, m.name);
    if (plan_out) plan_out->commit();
    if (log_out) log_out->commit();
    if (!o.report.empty()) write_output(o.report, rep.dump(2) + "\n");
    if (!o.svg.empty()) {
        Preview p;
        p.title = o.program + " on " + m.name + " (simulated)";
        p.frame = Box{m.work_area.min, m.work_area.max};
        p.y_down = m.page.y_down;
        p.speed_unit = "mm/s";
        p.paths.push_back({"planned", "#999999", r.planned.paths().polylines(), 2.5, false, 0.6});
        p.paths.push_back({"executed", "#d62728", r.executed.paths().polylines(), 0.8, false, 1.0});
        p.speed_plots.push_back(trace_speed_series(r.planned, "planned speed", "#7f7f7f"));
        p.speed_plots.push_back(trace_speed_series(r.executed, "executed speed", "#d62728"));
        char line[256];
        std::snprintf(line, sizeof line,
                      "executed %.3f s, planned %.3f s (ratio %.4f); speed error %.2f %%, shape error %.2f %% (%.2f %% on a fitted clock)",
                      r.fidelity.duration_s, r.fidelity.planned_duration_s, r.fidelity.duration_ratio,
                      100 * r.fidelity.speed_error, 100 * r.fidelity.shape_error, 100 * r.fidelity.shape_error_fitted);
        p.notes.emplace_back(line);
        std::snprintf(line, sizeof line, "path deviation max %.4f mm, rms %.4f mm; %zu commands, %zu errors",
                      r.fidelity.path_deviation_mm, r.fidelity.path_deviation_rms_mm, r.lines, r.errors);
        p.notes.emplace_back(line);
        write_output(o.svg, render_svg(p));
    }
    if (o.json) std::cout << rep.dump() << "\n";
    if (r.errors > 0 || r.alarms > 0)
        throw WorkError("the simulated machine reported " + std::to_string(r.errors) + " error(s) and " +
                        std::to_string(r.alarms) + " alarm(s)");
}

void setup_sim(CLI::App& root) {
    CLI::App* sim = root.add_subcommand("sim", "Simulated devices: serve one on a pty, or dry-run a program in virtual time");
    sim->require_subcommand(1);

    auto so = std::make_shared<ServeOptions>();
    CLI::App* serve = sim->add_subcommand("serve", "Serve a simulated GRBL, EBB or set-point arm on a pseudo-terminal until SIGINT/SIGTERM; prints the pty path");
    serve->add_option("kind", so->kind, "grbl, ebb or arm")->required()->check(CLI::IsMember({"grbl", "ebb", "arm"}));
    serve->add_option("--link", so->link, "Also create a symlink to the pty at this path (removed on exit)");
    serve->add_option("--speed", so->speed, "Virtual seconds per real second (1 = real time), or 'max'")->capture_default_str();
    serve->add_option("--machine", so->machine, "Machine profile the simulator is set up for (default grbl-servo / axidraw)");
    serve->add_option("--log", so->log, "Write the 1 kHz motion log (t,x,y,z,pen,speed CSV) here on exit");
    serve->add_option("--protocol", so->protocol, "arm: framed (firmware_link's binary frames) or line (checksummed text)")
        ->capture_default_str()->check(CLI::IsMember({"framed", "line"}));
    serve->add_flag("--homing", so->homing, "grbl: homing enabled ($22=1): the device starts locked in Alarm until $H or $X");
    serve->add_option("--setting", so->settings,
                      "grbl: start with firmware setting N=V (repeatable), as if written with $N=V, e.g. 10=3 for buffer data (Bf:) "
                      "in the status reports");
    serve->add_flag("--json", so->json, "Print a JSON summary on exit (with grbl, its final state)");
    serve->callback([so] { run_serve(*so); });

    auto ro = std::make_shared<RunOptions>();
    CLI::App* run = sim->add_subcommand("run", "Execute a compiled program (G-code or EBB) on the simulator in virtual time and compare it with the plan");
    run->add_option("program", ro->program, "Program file (.gcode or .ebb; '-' for stdin)")->required();
    run->add_option("--machine", ro->machine, "Machine profile (preset name or JSON file)")->required();
    run->add_option("--format", ro->format, "gcode or ebb (default: from the extension, else the machine's dialect)")
        ->check(CLI::IsMember({"gcode", "ebb"}));
    run->add_option("--log", ro->log, "Timing log CSV (t,x,y,z,pen,speed at 1 kHz)");
    run->add_option("--svg", ro->svg, "SVG: planned and executed paths and speed profiles");
    run->add_option("--report", ro->report, "JSON report: duration_s, planned_duration_s, speed_error, shape_error, shape_error_fitted, path_deviation_mm, lines, …");
    run->add_option("--plan-log", ro->plan_log, "Write the plan compared against (t,x,y,pen,vx,vy CSV at 1 kHz) here");
    run->add_option("--planned", ro->planned, "Planned trajectory CSV (from `ductus sample --machine`) to compare against; default: recomputed from the program");
    run->add_option("--baud", ro->baud, "Serial line rate modelled between streamer and device (0 = instant)")->capture_default_str();
    run->add_flag("--json", ro->json, "Print the report on stdout");
    run->add_flag("--no-progress", ro->no_progress, "No progress bar (it shows only when standard error is a terminal)");
    run->callback([ro] { run_run(*ro); });
}

const CommandRegistration registration{70, &setup_sim};

}  // namespace
}  // namespace ductus::cli
