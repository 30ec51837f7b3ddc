// Setting a machine up by hand: `ductus pen up|down|toggle`, `ductus motors off`, `ductus walk X Y`
// (pen raised, to a point in machine millimetres inside the work area). Each talks to the device
// the way `plot` does (GRBL lines, EBB commands) and works against the simulators (sim:grbl, sim:ebb).
#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>

#include <nlohmann/json.hpp>

#include "command.hpp"
#include "connect.hpp"
#include "ductus/drivers/ebb_plot.hpp"
#include "ductus/drivers/grbl_plot.hpp"
#include "ductus/motion/kinematics.hpp"
#include "ductus/planner/errors.hpp"
#include "motion_cli.hpp"

namespace ductus::cli {
namespace {

struct MachineCommandOptions {
    std::string machine;
    std::string port = "auto";
    int baud = 115200;
    double timeout_s = 5.0;
    bool json = false;
    GeometryFlags pen;  ///< --pen-up / --pen-down
    std::string action;
    double x = 0.0, y = 0.0;
};

std::string fmt(const char* f, double v) {
    char buf[64];
    std::snprintf(buf, sizeof buf, f, v);
    return buf;
}

std::string grbl_pen_line(const motion::MachineProfile& m, bool down) {
    const motion::PenMechanism& p = m.pen;
    if (p.kind == motion::PenKind::z_axis)
        return down ? fmt("G1 Z%.3f", p.down) + fmt(" F%.1f", p.z_feed) : fmt("G0 Z%.3f", p.up);
    if (down) return fmt("M3 S%.0f", p.down);
    return p.up > 0 ? fmt("M3 S%.0f", p.up) : std::string("M5");
}

/// The machine's commands for one action, given whether the pen is down now (toggle) and where the
/// machine stands (walk, EBB: steps since the last CS).
struct Link {
    std::unique_ptr<Connection> c;
    const motion::MachineProfile& m;
    double timeout_s;

    [[nodiscard]] bool ebb() const { return m.dialect == motion::Dialect::ebb; }

    void grbl(const std::vector<std::string>& lines) const {
        drivers::GrblPlotJob job;
        job.lines = lines;
        job.options.reply_timeout_s = timeout_s;
        job.options.read_settings = false;
        const drivers::PlotResult r = drivers::plot_grbl(*c->transport, c->clock(), job);
        if (!r.completed) throw WorkError(r.failure.empty() ? "the device did not complete the command" : r.failure);
    }
    std::vector<std::string> ebb_send(const std::vector<std::string>& commands) const {
        link::EbbOptions o;
        o.reply_timeout_s = timeout_s;
        return drivers::ebb_exchange(*c->transport, c->clock(), commands, o);
    }
    [[nodiscard]] link::GrblStatus grbl_status() const {
        link::GrblStreamerOptions o;
        o.reply_timeout_s = timeout_s;
        return drivers::read_grbl_status(*c->transport, c->clock(), o);
    }
};

std::vector<std::string> ebb_pen(const motion::MachineProfile& m, bool down) {
    const auto ms = [](double s) { return std::to_string(static_cast<long long>(std::llround(s * 1000.0))); };
    if (down) return {"SC,5," + std::to_string(static_cast<int>(m.pen.down)), "SP,0," + ms(m.pen.lower_s)};
    return {"SC,4," + std::to_string(static_cast<int>(m.pen.up)), "SP,1," + ms(m.pen.lift_s)};
}

void run_machine_command(const MachineCommandOptions& o) {
    const motion::MachineProfile m = adjusted_machine(motion::load_machine(o.machine), o.pen);
    if (m.dialect == motion::Dialect::setpoints)
        throw InputError(o.action + ": machine '" + m.name + "' is a set-point arm; its pen and joints move with a plot's set-points only");
    if (o.action == "walk") {
        // Refused before anything moves: the target must lie in the work area and within reach.
        const Vec2 target{o.x, o.y};
        motion::Joints q{};
        if (!m.work_area.contains(target) || !motion::try_inverse(m.kinematics, target, q)) {
            char buf[200];
            std::snprintf(buf, sizeof buf, "walk: (%.3f, %.3f) mm lies outside machine '%s''s work area x %.1f…%.1f, y %.1f…%.1f mm", o.x, o.y,
                          m.name.c_str(), m.work_area.min.x, m.work_area.max.x, m.work_area.min.y, m.work_area.max.y);
            throw InputError(buf);
        }
    }
    ConnectOptions co;
    co.baud = o.baud;
    const Link link{connect_device(o.port, m, co), m, o.timeout_s};
    nlohmann::json out{{"action", o.action}, {"machine", m.name}, {"port", link.c->name}};
    if (o.action == "up" || o.action == "down" || o.action == "toggle") {
        bool down = o.action == "down";
        if (o.action == "toggle") {
            if (link.ebb()) {
                // QP answers 1 while the pen is up.
                const auto data = link.ebb_send({"QP"});
                down = !data.empty() && data.front() == "1";
            } else {
                const link::GrblStatus st = link.grbl_status();
                const bool z = m.pen.kind == motion::PenKind::z_axis;
                const double now = z ? (st.wpos ? st.wpos->z : st.mpos.value_or(link::GrblPosition{}).z) : st.spindle;
                const bool is_down = z ? std::abs(now - m.pen.down) < std::abs(now - m.pen.up) : std::abs(now - m.pen.down) < 0.5;
                down = !is_down;
            }
        }
        if (link.ebb()) link.ebb_send(ebb_pen(m, down));
        else link.grbl({grbl_pen_line(m, down), "G4 P" + fmt("%.3f", down ? m.pen.lower_s : m.pen.lift_s)});
        out["pen"] = down ? "down" : "up";
    } else if (o.action == "off") {
        // EBB: EM,0,0 de-energises both motors. GRBL releases its steppers by itself $1 ms after
        // motion stops (stepper idle lock), unless $1 = 255 keeps them on: say which.
        if (link.ebb()) {
            link.ebb_send({"EM,0,0"});
            out["motors"] = "off";
        } else {
            link::GrblStreamerOptions so;
            so.reply_timeout_s = o.timeout_s;
            const link::GrblSettings s = drivers::read_grbl_settings(*link.c->transport, link.c->clock(), so);
            const auto it = s.find(1);
            const double lock = it == s.end() ? 25.0 : it->second;
            out["stepper_idle_lock_ms"] = lock;
            if (lock >= 255.0) {
                out["motors"] = "on";
                std::cerr << "ductus: GRBL keeps its motors on while idle ($1=255); set $1=25 (send it with any GRBL sender) so they "
                             "release 25 ms after each move\n";
            } else {
                out["motors"] = "off";
                std::cerr << "ductus: GRBL releases its motors " << lock << " ms after motion stops ($1); they are off now\n";
            }
        }
    } else {
        const Vec2 target{o.x, o.y};
        if (link.ebb()) {
            // QS: steps since the last CS, which every plot sends at home; pen up first.
            std::vector<std::string> data = link.ebb_send({"QS"});
            long long s1 = 0, s2 = 0;
            if (data.empty() || std::sscanf(data.front().c_str(), "%lld,%lld", &s1, &s2) != 2)
                throw WorkError("walk: the EiBotBoard did not report its step position (QS)");
            const motion::Joints q = motion::inverse(m.kinematics, target);
            const long long d1 = std::llround(q[0] * m.actuators[0].steps_per_unit) - s1;
            const long long d2 = std::llround(q[1] * m.actuators[1].steps_per_unit) - s2;
            const Vec2 from = motion::forward(m.kinematics, {static_cast<double>(s1) / m.actuators[0].steps_per_unit,
                                                             static_cast<double>(s2) / m.actuators[1].steps_per_unit});
            // At the travel speed, and never above the board's 25 kHz step rate.
            const double seconds = std::max({distance(from, target) / m.travel.velocity, static_cast<double>(std::max(std::llabs(d1), std::llabs(d2))) / 25000.0, 0.002});
            std::vector<std::string> cmds = ebb_pen(m, false);
            cmds.push_back("EM," + std::to_string(m.ebb.microstepping) + "," + std::to_string(m.ebb.microstepping));
            cmds.push_back("SM," + std::to_string(static_cast<long long>(std::ceil(seconds * 1000.0))) + "," + std::to_string(d1) + "," + std::to_string(d2));
            link.ebb_send(cmds);
        } else {
            link.grbl({grbl_pen_line(m, false), "G21", "G90", fmt("G0 X%.3f", o.x) + fmt(" Y%.3f", o.y)});
        }
        out["x"] = o.x;
        out["y"] = o.y;
    }
    if (o.json) std::cout << out.dump() << "\n";
}

void add_common(CLI::App* cmd, MachineCommandOptions& o) {
    cmd->add_option("-m,--machine", o.machine, "Machine preset or profile JSON")->required();
    cmd->add_option("-p,--port", o.port, "Serial port, pty, tcp://host:port, auto, sim:grbl or sim:ebb")->capture_default_str();
    cmd->add_option("--baud", o.baud, "Baud rate")->capture_default_str();
    cmd->add_option("--timeout", o.timeout_s, "Seconds of silence from the device before giving up")->capture_default_str()->check(CLI::PositiveNumber);
    cmd->add_option("--pen-up", o.pen.pen_up, "Pen-up height: % on EBB machines (axicli's 0–100), else the profile's unit (servo S, Z mm)");
    cmd->add_option("--pen-down", o.pen.pen_down, "Pen-down height, likewise");
    cmd->add_flag("--json", o.json, "Print what was done as JSON");
}

void setup_machine_commands(CLI::App& root) {
    auto o = std::make_shared<MachineCommandOptions>();
    CLI::App* pen = root.add_subcommand("pen", "Raise, lower or toggle the pen of a connected machine (setting up pens and heights)");
    pen->add_option("state", o->action, "up, down or toggle")->required()->check(CLI::IsMember({"up", "down", "toggle"}));
    add_common(pen, *o);
    pen->callback([o] { run_machine_command(*o); });

    auto m = std::make_shared<MachineCommandOptions>();
    CLI::App* motors = root.add_subcommand("motors", "Switch a connected machine's motors off, so the carriage moves by hand");
    motors->add_option("state", m->action, "off")->required()->check(CLI::IsMember({"off"}));
    add_common(motors, *m);
    motors->callback([m] { run_machine_command(*m); });

    auto w = std::make_shared<MachineCommandOptions>();
    CLI::App* walk = root.add_subcommand("walk", "Move a connected machine, pen up, to X Y mm (machine coordinates, inside its work area)");
    walk->add_option("x", w->x, "X, mm")->required();
    walk->add_option("y", w->y, "Y, mm")->required();
    add_common(walk, *w);
    walk->callback([w] {
        w->action = "walk";
        run_machine_command(*w);
    });
}

const CommandRegistration registration{92, &setup_machine_commands};

}  // namespace
}  // namespace ductus::cli
