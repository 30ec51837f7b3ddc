// ductus plot IN --machine M --port PORT|auto|sim:grbl|sim:ebb|sim:arm [--resume JOURNAL]: stream a
// program to a device with a live progress bar, feed hold on Ctrl-C, a safe stop on SIGTERM, and a
// journal for resuming after a disconnect or a crash. Arms (set-point machines) are streamed over
// the framed protocol.
#include <poll.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "command.hpp"
#include "connect.hpp"
#include "ductus/drivers/ebb_plot.hpp"
#include "ductus/drivers/grbl_plot.hpp"
#include "ductus/drivers/journal.hpp"
#include "ductus/drivers/setpoint_plot.hpp"
#include "ductus/motion/machine.hpp"
#include "ductus/sim/motion_log.hpp"
#include "ductus/sim/sim_arm.hpp"
#include "ductus/sim/sim_grbl.hpp"
#include "io.hpp"
#include "motion_cli.hpp"
#include "plot_program.hpp"

namespace ductus::cli {
namespace {

/// The machine profile's servo calibration as the firmware's DL_MSG_CONFIG message (framing.h), or
/// nothing when the profile has none (the firmware keeps its own).
std::vector<std::uint8_t> servo_config(const motion::MachineProfile& m) {
    const auto& sp = m.setpoints;
    if (sp.servos.size() != DL_CONFIG_JOINTS) return {};
    auto micro = [](double q) { return static_cast<std::int32_t>(std::llround(q * 1e6)); };
    auto half_us = [](double us) { return static_cast<std::uint16_t>(std::clamp(std::llround(us * 2.0), 0LL, 65535LL)); };
    dl_config c{};
    for (std::size_t j = 0; j < DL_CONFIG_JOINTS; ++j) {
        const motion::ServoCalibration& s = sp.servos[j];
        c.joint[j] = {micro(s.q0), half_us(s.pulse0_us), micro(s.q1), half_us(s.pulse1_us), half_us(s.min_us), half_us(s.max_us)};
    }
    c.pen_up = half_us(sp.pen_up_us);
    c.pen_down = half_us(sp.pen_down_us);
    std::vector<std::uint8_t> out(DL_CONFIG_LEN);
    dl_config_encode(&c, out.data(), out.size());
    return out;
}

std::atomic<int> g_sigint{0};
std::atomic<int> g_sigterm{0};
void plot_on_sigint(int) { g_sigint.fetch_add(1); }
void plot_on_sigterm(int) { g_sigterm.store(1); }

struct PlotOptions {
    std::string input;
    std::string machine;  ///< empty: from the journal or the program (infer_machine)
    std::string port = "auto";
    std::string resume;
    std::string journal;
    int baud = 115200;
    bool json = false;
    bool check = false;
    bool continue_on_error = false;
    bool send_response = false;
    std::size_t send_response_lines = 1;
    bool no_progress = false;
    bool adopt_settings = false;
    bool unlock = false;
    double wait_for_device = -1;
    double timeout_s = 5.0;
    double connect_timeout_s = 10.0;
    std::string pen_change = "prompt";  ///< prompt | skip
    std::vector<std::string> sim_settings;  ///< sim:grbl: N=V
    LayoutFlags layout;
    GeometryFlags geometry;
};

std::vector<std::string> settings_warnings(const motion::MachineProfile& m, const link::GrblSettings& s) {
    std::vector<std::string> w;
    auto cmp = [&](int n, double want, const std::string& what) {
        const auto it = s.find(n);
        if (it == s.end() || want <= 0) return;
        if (std::abs(it->second - want) > 1e-6 * std::max(1.0, want) + 1e-3) {
            char buf[200];
            std::snprintf(buf, sizeof buf, "firmware $%d=%g but the machine profile '%s' assumes %g (%s)", n, it->second,
                          m.name.c_str(), want, what.c_str());
            w.emplace_back(buf);
        }
    };
    if (m.kinematics.kind == motion::KinematicsKind::cartesian) {
        cmp(110, m.actuators[0].velocity * 60.0, "x max rate, mm/min");
        cmp(111, m.actuators[1].velocity * 60.0, "y max rate, mm/min");
        const double acc = m.firmware_acceleration();
        cmp(120, acc, "x acceleration, mm/s²");
        cmp(121, acc, "y acceleration, mm/s²");
    }
    cmp(11, m.gcode.junction_deviation, "junction deviation, mm");
    return w;
}

/// Steps per mm ($100/$101, and $102 for a pen on the Z axis) that differ from the profile's: every
/// position (or pen height) would be off by their ratio, so the plot is refused (or the firmware's are
/// adopted with --adopt-settings).
std::string steps_mismatch(const motion::MachineProfile& m, const link::GrblSettings& s) {
    std::string out;
    auto check = [&](int n, double want, const std::string& axis) {
        const auto it = s.find(n);
        if (want <= 0 || it == s.end() || std::abs(it->second - want) <= 1e-6 * want) return;
        const double ratio = it->second / want;
        char effect[96];
        if (n == 102) {
            std::snprintf(effect, sizeof effect, "the pen would move %.3g× as far between its heights", ratio);
        } else {
            std::snprintf(effect, sizeof effect, "the plot would come out %.3g× %s", ratio, ratio > 1 ? "larger" : "smaller");
        }
        char buf[360];
        std::snprintf(buf, sizeof buf,
                      "firmware $%d=%g steps/mm but machine '%s' assumes %g for %s: %s; write $%d=%g to the firmware, or plot "
                      "with --adopt-settings",
                      n, it->second, m.name.c_str(), want, axis.c_str(), effect, n, want);
        out += (out.empty() ? "" : "; ") + std::string(buf);
    };
    for (std::size_t i = 0; i < 2; ++i) check(100 + static_cast<int>(i), m.actuators[i].steps_per_unit, m.actuators[i].name);
    if (m.pen.kind == motion::PenKind::z_axis) check(102, m.pen.z_steps_per_mm, "the pen's z axis");
    return out;
}

drivers::HoldChoice read_choice() {
    pollfd p{STDIN_FILENO, POLLIN, 0};
    if (::poll(&p, 1, 0) <= 0) return drivers::HoldChoice::pending;
    char c = 0;
    const ssize_t n = ::read(STDIN_FILENO, &c, 1);
    if (n <= 0) return drivers::HoldChoice::abort;  // no one to ask: stop safely
    if (c == 'r' || c == 'R') return drivers::HoldChoice::resume;
    if (c == 'a' || c == 'A' || c == 'q' || c == 'Q') return drivers::HoldChoice::abort;
    return drivers::HoldChoice::pending;
}

std::string preset_list() {
    std::string list;
    for (const auto& n : motion::preset_names()) list += (list.empty() ? "" : ", ") + n;
    return list;
}

/// The machine a program is for when --machine is not given: an EBB file is for the AxiDraw, G-code
/// `ductus compile` wrote names its machine in its first line; anything else cannot tell.
std::string infer_machine(const std::string& input) {
    const std::string protocol = file_protocol(input);
    std::string why;
    if (protocol == "ebb") {
        std::cerr << "ductus: plot: " << input << " is EBB commands: plotting on the 'axidraw' preset (--machine for another)\n";
        return "axidraw";
    }
    if (protocol == "grbl") {
        const std::optional<std::string> named = gcode_compiled_for(read_input(input));
        if (named) {
            const auto presets = motion::preset_names();
            if (std::find(presets.begin(), presets.end(), *named) != presets.end()) {
                std::cerr << "ductus: plot: " << input << " was compiled for '" << *named << "': plotting on that preset\n";
                return *named;
            }
            why = input + " was compiled for machine '" + *named + "', which is no preset (give its profile JSON)";
        } else {
            why = input + " is G-code that does not name its machine";
        }
    } else {
        why = (input == "-" ? std::string("standard input") : input) + " is a drawing, compiled for the machine first";
    }
    throw InputError("plot: --machine is required: " + why + "; presets: " + preset_list() + " (or a profile JSON's path)");
}

/// A program file the machine cannot take is refused before anything is connected or written.
void check_file_fits(const std::string& input, const motion::MachineProfile& m) {
    const std::string file = file_protocol(input), machine = machine_protocol(m);
    if (file.empty() || file == machine) return;
    auto speaks = [](const std::string& p) { return p == "ebb" ? std::string("EBB commands") : p == "grbl" ? std::string("G-code") : "set-points"; };
    throw InputError("plot: " + input + " is " + speaks(file) + " but machine '" + m.name + "' takes " + speaks(machine) + " (" +
                     std::string(motion::to_string(m.dialect)) + "); compile the drawing for it, or pass the machine the file was made for");
}

/// Where a new plot's journal goes. A journal that records an unfinished plot of another program (or
/// is no journal at all) is how that plot continues, so it is kept: the default path moves on to
/// INPUT.2.journal, INPUT.3.journal, …; a path the user named is refused.
std::string choose_journal(const PlotOptions& o, const PlotProgram& program) {
    const bool named = !o.journal.empty();
    const std::string first = named ? o.journal : (o.input.empty() || o.input == "-") ? std::string() : o.input + ".journal";
    if (first.empty()) return first;
    // Why the journal at `path` must be kept, or "" when a new plot may replace it.
    auto keep = [&](const std::string& path) -> std::string {
        std::error_code ec;
        if (!std::filesystem::exists(path, ec)) return {};
        try {
            const drivers::Journal j = drivers::read_journal(path);
            if (j.state.done || (j.header.protocol == program.protocol && j.header.lines == program.lines)) return {};
            return path + " holds an unfinished plot of another program (" + (j.header.source.empty() ? "?" : j.header.source) + ", " +
                   std::to_string(j.state.acked + 1) + " of " + std::to_string(j.header.lines.size()) +
                   " lines done); continue it with `ductus plot --resume " + path + "`";
        } catch (const InputError&) {
            return path + " exists and is not a plot journal";
        }
    };
    std::string why = keep(first);
    if (why.empty()) return first;
    if (named) throw InputError("plot: --journal " + why + ", or name another journal");
    const std::string stem = o.input + ".";
    for (int n = 2; n < 1000; ++n) {
        const std::string next = stem + std::to_string(n) + ".journal";
        if (keep(next).empty()) {
            std::cerr << "ductus: plot: kept " << why << "; this plot's journal is " << next << "\n";
            return next;
        }
    }
    throw InputError("plot: " + why + "; pass --journal PATH for this plot's");
}

void run_plot(const PlotOptions& o) {
    std::optional<drivers::Journal> journal;
    PlotProgram program;
    std::string machine_name = o.machine;
    std::string port = o.port;
    if (!o.resume.empty()) {
        journal = drivers::read_journal(o.resume);
        program.lines = journal->header.lines;
        program.planned_end_s = journal->header.planned_end_s;
        program.estimated_s = journal->header.estimated_s;
        program.protocol = journal->header.protocol;
        program.pauses = journal->header.pauses;
        if (!journal->header.machine.empty()) machine_name = journal->header.machine;
        if (port == "auto" && !journal->header.port.empty()) port = journal->header.port;
        if (machine_name.empty()) {
            throw InputError("plot: --machine is required: journal " + o.resume + " does not name its machine; presets: " + preset_list());
        }
    } else {
        if (o.input.empty()) throw InputError("plot: an input file (or --resume JOURNAL) is required");
        if (machine_name.empty()) machine_name = infer_machine(o.input);
    }
    motion::MachineProfile m = motion::load_machine(machine_name);
    if (journal && program.protocol != machine_protocol(m)) {
        throw InputError("--resume " + o.resume + ": the journal's program is for the " + program.protocol + " protocol but machine '" +
                         m.name + "' takes " + machine_protocol(m));
    }
    const bool adopt = o.adopt_settings && o.resume.empty() && m.dialect != motion::Dialect::ebb && m.dialect != motion::Dialect::setpoints;
    std::string journal_path = o.resume;
    if (o.resume.empty()) {
        check_file_fits(o.input, m);
        if (file_protocol(o.input) == "grbl" && !o.machine.empty()) {
            if (const auto named = gcode_compiled_for(read_input(o.input)); named && *named != m.name.substr(0, 24)) {
                std::cerr << "ductus: warning: " << o.input << " was compiled for '" << *named << "', plotting on '" << m.name
                          << "' (times and limits are that machine's)\n";
            }
        }
        // Load before connecting, so a program that cannot be plotted is refused with nothing touched
        // (--adopt-settings plans with the firmware's limits: it loads once they are read).
        if (!adopt) {
            program = load_plot_program(o.input, m, o.layout, o.geometry);
            journal_path = choose_journal(o, program);
        }
    }
    if (program.protocol == "setpoints" && !program.pauses.empty() && o.pen_change != "skip") {
        // The arm executes set-points on its own clock from one stream: it cannot wait mid-stream.
        throw InputError("plot: this arm program has " + std::to_string(program.pauses.size()) +
                         " pause(s) (the first: " + program.pauses.front().message +
                         "), but a set-point arm cannot stop mid-stream for a pen change; plot one layer at a time with --layer, "
                         "or --pen-change skip to draw every layer with the pen in the arm");
    }
    if (!o.sim_settings.empty() && port != "sim:grbl") {
        // A real device's settings are its own: plot never writes them.
        throw InputError("--sim-setting: only for --port sim:grbl (the simulator's firmware settings), not " + port);
    }
    ConnectOptions co;
    co.baud = o.baud;
    co.wait_for_device = o.wait_for_device;
    co.sim_settings = o.sim_settings;
    const std::unique_ptr<Connection> conn = connect_device(port, m, co);
    Connection& c = *conn;
    if (adopt) {
        // Plan with the firmware's own limits: read $$ first, then compile.
        if (m.kinematics.kind != motion::KinematicsKind::cartesian) {
            throw InputError("--adopt-settings: GRBL's $110/$120 are per motor; only cartesian machines can adopt them");
        }
        link::GrblStreamerOptions so;
        so.connect_timeout_s = o.connect_timeout_s;
        so.reply_timeout_s = o.timeout_s;
        const link::GrblSettings s = drivers::read_grbl_settings(*c.transport, c.clock(), so);
        auto get = [&](int n, double fallback) {
            const auto it = s.find(n);
            return it != s.end() && it->second > 0 ? it->second : fallback;
        };
        m.actuators[0].velocity = get(110, m.actuators[0].velocity * 60.0) / 60.0;
        m.actuators[1].velocity = get(111, m.actuators[1].velocity * 60.0) / 60.0;
        m.actuators[0].acceleration = get(120, m.actuators[0].acceleration);
        m.actuators[1].acceleration = get(121, m.actuators[1].acceleration);
        m.gcode.acceleration = std::min(m.actuators[0].acceleration, m.actuators[1].acceleration);
        m.gcode.junction_deviation = get(11, m.gcode.junction_deviation);
        m.actuators[0].steps_per_unit = get(100, m.actuators[0].steps_per_unit);
        m.actuators[1].steps_per_unit = get(101, m.actuators[1].steps_per_unit);
        const bool z_pen = m.pen.kind == motion::PenKind::z_axis;
        if (z_pen) m.pen.z_steps_per_mm = get(102, m.pen.z_steps_per_mm);
        std::cerr << "ductus: adopted the firmware's limits (" << (z_pen ? "$100/$101/$102" : "$100/$101")
                  << " steps/mm, $110/$111 rate, $120/$121 acceleration, $11 junction deviation)\n";
        program = load_plot_program(o.input, m, o.layout, o.geometry);
        journal_path = choose_journal(o, program);
    }
    if (program.untimed > 0) {
        std::cerr << "ductus: warning: the time estimate leaves out " << program.untimed
                  << " HM/L3 command(s): their durations depend on where the motors stand\n";
    }

    std::signal(SIGINT, plot_on_sigint);
    std::signal(SIGTERM, plot_on_sigterm);
    ProgressBar bar("plot", !o.no_progress);
    drivers::PlotHooks hooks;
    int seen_sigint = 0;
    hooks.interrupt = [&] {
        if (g_sigterm.load()) return drivers::Interrupt::terminate;
        const int n = g_sigint.load();
        if (n > seen_sigint) {
            seen_sigint = n;
            if (n >= 2) return drivers::Interrupt::terminate;  // a second Ctrl-C while paused: stop
            return drivers::Interrupt::hold;
        }
        return drivers::Interrupt::none;
    };
    hooks.on_hold = [&] { std::cerr << "\nductus: paused (feed hold). [r]esume or [a]bort (pen up, park)? " << std::flush; };
    hooks.hold_choice = [&] {
        const auto c2 = read_choice();
        if (c2 == drivers::HoldChoice::resume) g_sigint.store(0), seen_sigint = 0;
        return c2;
    };
    hooks.progress = [&](const drivers::PlotProgress& p) {
        char buf[120];
        std::snprintf(buf, sizeof buf, "%s  %zu/%zu %s  planned ETA %.0f s", p.state.c_str(), p.acked, p.total,
                      program.protocol == "setpoints" ? "set-points" : "lines", p.eta_s);
        bar.update(p.fraction, buf);
    };
    hooks.warn = [&](const std::string& w) { std::cerr << "\nductus: warning: " << w << "\n"; };
    const bool ask = o.pen_change == "prompt";
    hooks.on_pause = [&, ask](const drivers::PlotPause& p, std::size_t number, std::size_t total) {
        std::cerr << "\nductus: pause " << number << " of " << total << ": " << p.message;
        if (ask) std::cerr << ". Press Enter to go on, or [a] then Enter to stop here (pen up, park; --resume asks again): " << std::flush;
        else std::cerr << " (--pen-change skip: going on)\n";
    };
    if (ask) {
        hooks.pause_choice = [] {
            pollfd p{STDIN_FILENO, POLLIN, 0};
            if (::poll(&p, 1, 0) <= 0) return drivers::HoldChoice::pending;
            char key = 0;
            if (::read(STDIN_FILENO, &key, 1) <= 0) {
                // No terminal to answer: stop safely rather than go on with the wrong pen.
                std::cerr << "\nductus: no answer on standard input (end of file): stopping at the pause; use --pen-change skip "
                             "to plot without stopping\n";
                return drivers::HoldChoice::abort;
            }
            if (key == 'a' || key == 'A' || key == 'q' || key == 'Q') return drivers::HoldChoice::abort;
            return key == '\n' || key == '\r' || key == 'r' || key == 'R' ? drivers::HoldChoice::resume : drivers::HoldChoice::pending;
        };
    }
    if (!o.adopt_settings) hooks.check_settings = [&](const link::GrblSettings& s) { return settings_warnings(m, s); };
    if (!o.adopt_settings) hooks.refuse_settings = [&](const link::GrblSettings& s) { return steps_mismatch(m, s); };
    hooks.info = [&](const std::string& i) { std::cerr << "\nductus: " << i << "\n"; };

    drivers::JournalHeader header;
    header.protocol = program.protocol;
    header.machine = machine_name;
    header.port = c.simulated() ? std::string() : c.name;
    header.source = o.input;
    header.estimated_s = program.estimated_s;
    header.lines = program.lines;
    header.planned_end_s = program.planned_end_s;
    header.pauses = program.pauses;

    drivers::PlotResult r;
    nlohmann::json link_json;
    if (program.protocol == "setpoints") {
        drivers::SetpointPlotJob job;
        job.lines = program.lines;
        job.estimated_s = program.estimated_s;
        job.reply_timeout_s = o.timeout_s;
        job.wire_bytes_per_s = o.baud / 10.0;
        job.config = servo_config(m);
        // The journal holds the program; where to go on is the device's to say (its status report).
        job.journal_path = journal_path;
        job.header = header;
        job.resume = journal;
        const drivers::SetpointPlotResult sr = drivers::plot_setpoints(*c.transport, c.clock(), job, hooks);
        r = sr;
        link_json = {{"frames_sent", sr.link.frames_sent}, {"retransmissions", sr.link.retransmissions},
                     {"naks", sr.link.naks}, {"bad_frames", sr.link.bad_frames},
                     {"retransmit_timeout_s", sr.retransmit_timeout_s}, {"lead_s", sr.lead_s},
                     {"calibration_checked", sr.calibration_checked}, {"executed", sr.executed},
                     {"resumable", sr.resumable}};
        if (journal) link_json["approach_s"] = sr.approach_s;
        if (sr.hello) {
            link_json["firmware"] = {{"name", sr.hello->firmware}, {"protocol", sr.hello->protocol},
                                     {"joints", sr.hello->joints}, {"queue_capacity", sr.hello->queue_capacity}};
        }
    } else if (program.protocol == "ebb") {
        drivers::EbbPlotJob job;
        job.lines = program.lines;
        job.planned_end_s = program.planned_end_s;
        job.estimated_s = program.estimated_s;
        job.options.reply_timeout_s = o.timeout_s;
        job.options.connect_timeout_s = o.connect_timeout_s;
        job.options.continue_on_error = o.continue_on_error;
        job.journal_path = journal_path;
        job.header = header;
        job.resume = journal;
        job.pauses = program.pauses;
        r = drivers::plot_ebb(*c.transport, c.clock(), job, hooks);
    } else {
        drivers::GrblPlotJob job;
        job.lines = program.lines;
        job.planned_end_s = program.planned_end_s;
        job.estimated_s = program.estimated_s;
        job.options.check_first = o.check;
        job.options.continue_on_error = o.continue_on_error;
        job.options.send_response = o.send_response;
        job.options.send_response_lines = o.send_response_lines;
        job.options.reply_timeout_s = o.timeout_s;
        job.options.connect_timeout_s = o.connect_timeout_s;
        job.options.unlock_alarm = o.unlock;
        job.stop_lines = grbl_stop_lines(m);
        job.journal_path = journal_path;
        job.header = header;
        job.resume = journal;
        job.pauses = program.pauses;
        r = drivers::plot_grbl(*c.transport, c.clock(), job, hooks);
    }
    bar.finish();
    std::signal(SIGINT, SIG_DFL);
    std::signal(SIGTERM, SIG_DFL);
    const bool grbl = program.protocol != "setpoints" && program.protocol != "ebb";
    const std::string occupancy_note = r.buffer_reported ? "no status report with a block queued fell within the drawing"
                                                         : "the device's status reports carry no Bf: field (GRBL: $10 without bit 1, "
                                                           "buffer data; $10=3 reports MPos and buffer data)";
    if (grbl && r.lines_sent > 0) {
        if (r.planner) {
            char buf[200];
            std::snprintf(buf, sizeof buf, "ductus: planner: %.1f of %d blocks queued on average, >= %d in %.0f %% of %zu status reports, least %d\n",
                          r.planner->mean_used, r.planner->capacity, r.planner->threshold, 100.0 * r.planner->fraction_at_least_threshold,
                          r.planner->samples, r.planner->min_used);
            std::cerr << buf;
        } else {
            std::cerr << "ductus: planner occupancy not measured: " << occupancy_note << "\n";
        }
    }
    if (o.json) {
        nlohmann::json j = {{"lines_sent", r.lines_sent}, {"ok", r.ok},           {"errors", r.errors},
                            {"alarms", r.alarms},         {"duration_s", r.duration_s}, {"estimated_s", r.estimated_s},
                            {"completed", r.completed},   {"aborted", r.aborted},   {"port", c.name},
                            {"max_in_flight_bytes", r.max_in_flight}, {"resumed_at_line", r.resumed_at + 1},
                            {"journal", journal_path},    {"warnings", r.warnings},
                            {"pauses", r.pauses},
                            {"pauses_planned", program.pauses.size()},
                            {"pen_changes", r.pen_changes}};
        if (!r.failure.empty()) j["failure"] = r.failure;
        if (grbl) {
            if (r.planner) {
                const drivers::PlannerOccupancy& p = *r.planner;
                j["planner_occupancy"] = {{"samples", p.samples},
                                          {"capacity_blocks", p.capacity},
                                          {"threshold_blocks", p.threshold},
                                          {"mean_blocks_used", p.mean_used},
                                          {"min_blocks_used", p.min_used},
                                          {"fraction_at_least_threshold", p.fraction_at_least_threshold},
                                          {"min_rx_free_bytes", p.min_rx_free}};
            } else {
                j["planner_occupancy"] = nullptr;
                j["planner_occupancy_note"] = occupancy_note;
            }
        }
        if (!link_json.is_null()) j["link"] = link_json;
        if (auto* a = dynamic_cast<sim::SimArm*>(c.device.get())) {
            // What the arm executed: every set-point once, in order, is what the framed link promises.
            const auto& h = a->core().history();
            bool in_order = true;
            for (std::size_t i = 0; i < h.size(); ++i) in_order = in_order && h[i].second.seq == i;
            auto* fp = dynamic_cast<sim::ArmFramedProtocol*>(&a->protocol());
            j["sim"] = {{"executed", a->core().executed()}, {"in_order", in_order},
                        {"duplicates", fp ? fp->duplicates() : 0}, {"refused", fp ? fp->refused() : 0},
                        {"executed_s", h.empty() ? 0.0 : h.back().first - h.front().first}};
        }
        if (auto* g = dynamic_cast<sim::SimGrbl*>(c.device.get())) {
            // Planner occupancy while the machine was moving (the link keeps the look-ahead fed).
            const auto& occ = g->planner_occupancy();
            const sim::BusySpan busy = sim::occupancy_busy_span(occ);
            j["sim"] = {{"bytes_lost", g->bytes_lost()},
                        {"final_state", g->state_name()},
                        {"planner_mean_blocks", busy.mean_blocks},
                        {"planner_fraction_ge_12", busy.empty() ? 0.0 : sim::occupancy_fraction_at_least(occ, 12, busy.t0, busy.t1)}};
        }
        std::cout << j.dump() << "\n";
    }
    if (!r.completed) {
        std::string msg = r.failure.empty() ? "the plot did not complete" : r.failure;
        if (!o.unlock && r.failure.find("in alarm state") != std::string::npos) {
            msg += "; once the machine is safe to move from where it stands, --unlock sends $X";
        }
        if (!journal_path.empty()) msg += "; continue with: ductus plot --resume " + journal_path;
        throw WorkError(msg);
    }
}

void setup_plot(CLI::App& root) {
    auto o = std::make_shared<PlotOptions>();
    CLI::App* cmd = root.add_subcommand("plot", "Stream a program (or a drawing, compiled first) to a plotter, with pause, resume and a crash-safe journal");
    cmd->add_option("input", o->input, "G-code (.gcode/.nc/.ngc), EBB commands (.ebb), or a drawing to compile");
    cmd->add_option("-m,--machine", o->machine,
                    "Machine preset or profile JSON (default: axidraw for .ebb files, the preset a compiled G-code file names "
                    "in its first line, the journal's with --resume; otherwise required)");
    cmd->add_option("-p,--port", o->port, "Serial port, pty, tcp://host:port, auto, sim:grbl, sim:ebb or sim:arm")->capture_default_str();
    cmd->add_option("--baud", o->baud, "Baud rate (also the simulated line's rate)")->capture_default_str();
    cmd->add_option("--resume", o->resume, "Continue the plot recorded in this journal");
    cmd->add_option("--journal", o->journal, "Journal file (default: INPUT.journal)");
    cmd->add_flag("--check", o->check, "Run the whole program in GRBL check mode ($C) first; plot only if it is clean");
    cmd->add_flag("--continue-on-error", o->continue_on_error, "Keep streaming after error:N (default: stop safely)");
    cmd->add_flag("--adopt-settings", o->adopt_settings, "Read the firmware's $$ first and plan with its rates, accelerations and junction deviation");
    cmd->add_flag("--unlock", o->unlock, "GRBL: send $X if the controller is locked in Alarm at connect (after an alarm, or homing enabled but not run); its position must be right");
    CLI::Option* send_response = cmd->add_flag(
        "--send-response", o->send_response,
        "One line at a time instead of character counting: each line goes out the moment the previous one is answered, never "
        "two awaiting an answer (for links or firmware that cannot take character counting)");
    cmd->add_option("--send-response-lines", o->send_response_lines,
                    "With --send-response: up to N lines awaiting their answers (default 1), each still within GRBL's 127-byte "
                    "count; 2 keeps GRBL's parser busy while an answer and the next line are on the wire")
        ->needs(send_response)
        ->check(CLI::Range(std::size_t{1}, std::size_t{64}));
    cmd->add_option("--sim-setting", o->sim_settings,
                    "sim:grbl: start the simulated firmware with setting N=V (repeatable), e.g. 10=3 for buffer data (Bf:) in its "
                    "status reports");
    cmd->add_option("--timeout", o->timeout_s, "Seconds of silence from the device before giving up")->capture_default_str()->check(CLI::PositiveNumber);
    cmd->add_option("--connect-timeout", o->connect_timeout_s, "Seconds to wait for the device to answer at all")->capture_default_str()->check(CLI::PositiveNumber);
    cmd->add_option("--wait-for-device", o->wait_for_device, "Wait up to this many seconds for the device to be plugged in")->check(CLI::NonNegativeNumber);
    cmd->add_flag("--no-progress", o->no_progress, "No progress bar");
    cmd->add_option("--pen-change", o->pen_change,
                    "At pen changes and pauses: prompt (wait for Enter on the terminal) or skip (go on at once, for scripts and tests)")
        ->capture_default_str()
        ->check(CLI::IsMember({"prompt", "skip"}));
    add_layout_flags(cmd, o->layout);
    add_geometry_flags(cmd, o->geometry);
    cmd->add_flag("--json", o->json,
                  "Print a JSON summary (lines_sent, ok, errors, alarms, duration_s, estimated_s; GRBL: planner_occupancy from the "
                  "status reports' Bf: field, null with planner_occupancy_note when $10 does not report it)");
    cmd->callback([o] { run_plot(*o); });
}

const CommandRegistration registration{90, &setup_plot};

}  // namespace
}  // namespace ductus::cli
