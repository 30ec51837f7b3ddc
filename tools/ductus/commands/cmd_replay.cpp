// ductus replay TAKE.gml --machine M --port P|sim:grbl|sim:ebb --timing recorded|sigma|stylised
// [--model STYLE.dpp]: plays a recorded take back on a plotter, with the person's own timing (scaled
// uniformly only where the machine needs it), the ΣΛ reconstruction's timing, or a learnt style's.
#include <algorithm>
#include <atomic>
#include <csignal>
#include <iostream>
#include <memory>

#include <nlohmann/json.hpp>

#include "command.hpp"
#include "connect.hpp"
#include "ductus/drivers/ebb_plot.hpp"
#include "ductus/drivers/grbl_plot.hpp"
#include "ductus/drivers/loopback.hpp"
#include "ductus/drivers/tablet_replay.hpp"
#include "ductus/motion/compile.hpp"
#include "ductus/motion/machine.hpp"
#include "ductus/planner/drawing_io.hpp"
#include "ductus/planner/errors.hpp"
#include "ductus/planner/reconstruct.hpp"
#include "ductus/planner/rmdn_dpp.hpp"
#include "ductus/planner/rmdn_model.hpp"
#include "ductus/planner/trajectory.hpp"
#include "ductus/sim/dry_run.hpp"
#include "ductus/sim/machine_config.hpp"
#include "ductus/sim/sim_ebb.hpp"
#include "ductus/sim/sim_grbl.hpp"
#include "io.hpp"
#include "motion_cli.hpp"
#include "plot_program.hpp"

namespace ductus::cli {
namespace {

std::atomic<int> g_replay_signal{0};
extern "C" void ductus_replay_on_signal(int sig) { g_replay_signal.store(sig); }

struct ReplayOptions {
    std::string take;
    std::string machine = "grbl-servo";
    std::string port;
    std::string timing = "recorded";
    std::string model;
    std::uint64_t seed = 1;
    double bias = 0.0;
    double rate_hz = 200.0;
    double grid_hz = 1000.0;
    int baud = 115200;
    double timeout_s = 5.0;
    bool no_progress = false;
    bool json = false;
    LayoutFlags layout;
};

/// The take's trajectory in its own millimetres, timed the way --timing says.
struct TimedTake {
    Trajectory trajectory;
    double snr_t_db = std::numeric_limits<double>::quiet_NaN();  ///< reconstruction quality (sigma, stylised)
    std::size_t sigma_strokes = 0;
};

TimedTake time_take(const Trace& take, const ReplayOptions& o) {
    TimedTake out;
    if (o.timing == "recorded") {
        out.trajectory = drivers::recorded_trajectory(take, o.take);
        return out;
    }
    // ΣΛ timing: the reconstruction's plan (geometry from the take, its own timing ignored).
    const ReconstructionResult rec = reconstruct(take);
    out.snr_t_db = rec.snr_t_db;
    out.sigma_strokes = rec.strokes;
    Plan plan = rec.plan;
    if (o.timing == "stylised") {
        rmdn::Model model = rmdn::parse_model(read_input(o.model), o.model);
        rmdn::PredictOptions po;
        po.seed = o.seed;
        po.bias = o.bias;
        plan = rmdn::predict_dynamics(model, plan, po);
    }
    out.trajectory = sample_plan(plan, o.rate_hz);
    return out;
}

/// The simulator's log as a trajectory on the program clock: aligned so that the first pen-down
/// sample falls where the plan puts it (the host's handshake before the program is not motion).
Trajectory executed_on_program_clock(const sim::MotionLog& log, const Trajectory& planned) {
    Trajectory tr;
    const auto& s = log.samples;
    const auto first_exec = std::find_if(s.begin(), s.end(), [](const sim::LogSample& x) { return x.pen; });
    const auto first_plan = std::find_if(planned.samples.begin(), planned.samples.end(), [](const Sample& x) { return x.pen_down; });
    if (first_exec == s.end() || first_plan == planned.samples.end()) return tr;
    const double shift = first_plan->t - first_exec->t;
    std::uint32_t segment = 0;
    bool prev_pen = false;
    for (std::size_t i = 0; i < s.size(); ++i) {
        const double t = s[i].t + shift;
        if (t < planned.start_time() - 1e-9) continue;
        const std::size_t a = i > 0 ? i - 1 : i, b = i + 1 < s.size() ? i + 1 : i;
        const Vec2 d{s[b].x - s[a].x, s[b].y - s[a].y};
        const Vec2 dir = norm(d) > 0.0 ? d / norm(d) : Vec2{};
        if (s[i].pen && !prev_pen) ++segment;
        prev_pen = s[i].pen;
        tr.samples.push_back({t, {s[i].x, s[i].y}, s[i].pen, dir * s[i].speed, segment});
    }
    // Trailing idle after the last motion is not part of the drawing.
    while (tr.samples.size() > 1 && tr.samples.back().velocity == Vec2{} && tr.samples[tr.samples.size() - 2].velocity == Vec2{} &&
           tr.samples.back().t > planned.end_time())
        tr.samples.pop_back();
    return tr;
}


/// The pen-down runs of a trajectory, each as (time, speed) pairs on its own clock (0 at its start).
std::vector<std::vector<std::pair<double, double>>> pen_down_runs(const Trajectory& t) {
    std::vector<std::vector<std::pair<double, double>>> runs;
    bool in_run = false;
    std::uint32_t segment = 0;
    double t0 = 0.0;
    for (const Sample& s : t.samples) {
        if (!s.pen_down) {
            in_run = false;
            continue;
        }
        if (!in_run || s.segment != segment) {
            runs.emplace_back();
            t0 = s.t;
            segment = s.segment;
            in_run = true;
        }
        runs.back().emplace_back(s.t - t0, norm(s.velocity));
    }
    return runs;
}

double speed_at(const std::vector<std::pair<double, double>>& run, double t) {
    if (run.empty() || t < run.front().first || t > run.back().first) return 0.0;
    const auto it = std::lower_bound(run.begin(), run.end(), t, [](const auto& p, double x) { return p.first < x; });
    if (it == run.begin()) return it->second;
    const auto& b = *it;
    const auto& a = *(it - 1);
    return b.first > a.first ? a.second + (b.second - a.second) * (t - a.first) / (b.first - a.first) : b.second;
}

/// e_v of the drawing itself: every pen-down run of the execution against the planned one, each
/// aligned at its own pen-down (pen-up travel is the machine's, not the person's), on a common grid.
/// NaN when the runs do not pair up.
double drawing_speed_error(const Trajectory& planned, const Trajectory& executed, double grid_hz, std::size_t* runs_out) {
    const auto p = pen_down_runs(planned);
    const auto e = pen_down_runs(executed);
    *runs_out = e.size();
    if (p.size() != e.size() || p.empty()) return std::numeric_limits<double>::quiet_NaN();
    double num = 0.0, den = 0.0;
    for (std::size_t g = 0; g < p.size(); ++g) {
        const double end = std::max(p[g].back().first, e[g].back().first);
        for (const double t : time_grid(0.0, end, grid_hz)) {
            const double a = speed_at(p[g], t), b = speed_at(e[g], t);
            num += (b - a) * (b - a);
            den += a * a;
        }
    }
    return den > 0.0 ? std::sqrt(num / den) : 0.0;
}

void run_replay(const ReplayOptions& o) {
    if (o.timing == "stylised" && o.model.empty()) throw InputError("replay: --timing stylised needs --model STYLE.dpp");
    if (o.timing != "stylised" && !o.model.empty()) throw InputError("replay: --model is only used with --timing stylised");
    if (o.port.empty()) throw InputError("replay: --port is required (a serial port, pty, tcp://host:port, sim:grbl or sim:ebb)");
    const Trace take = read_drawing_file(o.take);
    const TimedTake timed = time_take(take, o);
    const motion::MachineProfile m = motion::load_machine(o.machine);
    const motion::CompileOptions co = o.layout.options();
    const motion::OutputFormat format = motion::native_format(m);
    if (format == motion::OutputFormat::setpoints)
        throw InputError("replay: machine '" + m.name + "' takes set-points; only GRBL and EBB machines can be plotted in this build");
    motion::ProgramReport report;
    const motion::Program program = motion::compile(timed.trajectory, m, format, co, &report);

    std::vector<std::string> lines;
    std::vector<double> ends;
    for (const motion::Command& c : program.commands) {
        if (c.text.empty()) continue;
        lines.push_back(c.text);
        ends.push_back(c.start_s + c.duration_s);
    }

    ConnectOptions conn_options;
    conn_options.baud = o.baud;
    conn_options.sim_log_rate_hz = o.grid_hz;  // the log is the executed trajectory, on the fidelity grid
    const std::unique_ptr<Connection> conn = connect_device(o.port, m, conn_options);
    drivers::Transport* transport = conn->transport.get();
    const drivers::Clock* clock = &conn->clock();

    g_replay_signal.store(0);
    std::signal(SIGINT, ductus_replay_on_signal);
    std::signal(SIGTERM, ductus_replay_on_signal);
    ProgressBar bar("replay", !o.no_progress);
    drivers::PlotHooks hooks;
    // No interactive hold here: Ctrl-C or SIGTERM stop safely (pen up, park).
    hooks.interrupt = [] { return g_replay_signal.load() ? drivers::Interrupt::terminate : drivers::Interrupt::none; };
    hooks.progress = [&](const drivers::PlotProgress& p) { bar.update(p.fraction, p.state); };
    hooks.warn = [](const std::string& w) { std::cerr << "\nductus: warning: " << w << "\n"; };

    drivers::PlotResult r;
    if (m.dialect == motion::Dialect::ebb) {
        drivers::EbbPlotJob job;
        job.lines = lines;
        job.planned_end_s = ends;
        job.estimated_s = program.duration();
        job.options.reply_timeout_s = o.timeout_s;
        r = drivers::plot_ebb(*transport, *clock, job, hooks);
    } else {
        drivers::GrblPlotJob job;
        job.lines = lines;
        job.planned_end_s = ends;
        job.estimated_s = program.duration();
        job.options.reply_timeout_s = o.timeout_s;
        job.stop_lines = grbl_stop_lines(m);  // the pen lifted the way this machine lifts it (servo S value, Z or M5)
        r = drivers::plot_grbl(*transport, *clock, job, hooks);
    }
    bar.finish();
    std::signal(SIGINT, SIG_DFL);
    std::signal(SIGTERM, SIG_DFL);

    nlohmann::json j = {{"take", o.take},
                        {"timing", o.timing},
                        {"machine", m.name},
                        {"port", o.port},
                        {"gestures", report.gestures},
                        {"time_scale", report.time_scale},
                        {"binding_limit", report.binding_limit},
                        {"take_s", timed.trajectory.end_time() - timed.trajectory.start_time()},
                        {"planned_s", program.duration()},
                        {"drawing_s", report.drawing_s},
                        {"lines_sent", r.lines_sent},
                        {"errors", r.errors},
                        {"alarms", r.alarms},
                        {"duration_s", r.duration_s},
                        {"completed", r.completed}};
    if (!std::isnan(timed.snr_t_db)) j["snr_t_db"] = timed.snr_t_db;
    if (conn->simulated() && r.completed) {
        // Fidelity of what the simulator executed against the plan (= the timed take after layout
        // and the uniform time scale), DESIGN §6.
        const motion::MachineTimeline planned = motion::plan_timeline(timed.trajectory, m, co, o.grid_hz);
        const sim::MotionLog* log = nullptr;
        if (auto* g = dynamic_cast<sim::SimGrbl*>(conn->device.get())) log = &g->log();
        if (auto* e = dynamic_cast<sim::SimEbb*>(conn->device.get())) log = &e->log();
        if (log) {
            const Trajectory executed = executed_on_program_clock(*log, planned.trajectory);
            const sim::Fidelity f = sim::compare(planned.trajectory, executed, o.grid_hz);
            std::size_t runs = 0;
            const double e_v = drawing_speed_error(planned.trajectory, executed, o.grid_hz, &runs);
            j["fidelity"] = {{"speed_error", std::isnan(e_v) ? nlohmann::json(nullptr) : nlohmann::json(e_v)},
                             {"pen_down_runs", runs},
                             {"timeline_speed_error", f.speed_error},
                             {"shape_error", f.shape_error},
                             {"duration_ratio", f.duration_ratio},
                             {"planned_duration_s", f.planned_duration_s},
                             {"executed_duration_s", f.duration_s},
                             {"path_deviation_mm", f.path_deviation_mm},
                             {"path_deviation_rms_mm", f.path_deviation_rms_mm}};
        }
    }
    if (o.json) std::cout << j.dump() << "\n";
    if (!r.completed) throw WorkError(r.failure.empty() ? "the replay did not complete" : r.failure);
}

void setup_replay(CLI::App& root) {
    auto o = std::make_shared<ReplayOptions>();
    CLI::App* cmd = root.add_subcommand(
        "replay", "Play a recorded take back on a plotter: the person's own timing, the ΣΛ reconstruction's, or a learnt style's");
    cmd->add_option("take", o->take, "The take (GML with <t>, e.g. from ductus record; any drawing for sigma/stylised)")->required();
    cmd->add_option("-m,--machine", o->machine, "Machine preset or profile JSON")->capture_default_str();
    cmd->add_option("-p,--port", o->port, "Serial port, pty, tcp://host:port, sim:grbl or sim:ebb")->required();
    cmd->add_option("--timing", o->timing,
                    "recorded: the take's own times, slowed uniformly only if the machine needs it; sigma: the ΣΛ "
                    "reconstruction's; stylised: the DPP's (needs --model)")
        ->capture_default_str()
        ->check(CLI::IsMember({"recorded", "sigma", "stylised"}));
    cmd->add_option("--model", o->model, "DPP style model (ductus train dpp) for --timing stylised");
    cmd->add_option("--seed", o->seed, "Seed for the style's sampling")->capture_default_str();
    cmd->add_option("--bias", o->bias, "Sampling bias ≥ 0 (larger is tidier)")->capture_default_str()->check(CLI::NonNegativeNumber);
    cmd->add_option("--rate", o->rate_hz, "Sampling rate of ΣΛ plans, Hz")->capture_default_str()->check(CLI::PositiveNumber);
    cmd->add_option("--baud", o->baud, "Baud rate (also the simulated line's rate)")->capture_default_str();
    cmd->add_option("--timeout", o->timeout_s, "Seconds of silence from the device before giving up")->capture_default_str()->check(CLI::PositiveNumber);
    add_layout_flags(cmd, o->layout);
    cmd->add_flag("--no-progress", o->no_progress, "No progress bar");
    cmd->add_flag("--json", o->json, "Print a JSON summary (time scale, durations; fidelity on simulators)");
    cmd->callback([o] { run_replay(*o); });
}

const CommandRegistration registration{95, &setup_replay};

}  // namespace
}  // namespace ductus::cli
