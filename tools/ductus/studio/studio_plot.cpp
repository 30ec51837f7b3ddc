#include "studio_plot.hpp"

#include <chrono>
#include <exception>

#include "connect.hpp"
#include "ductus/drivers/ebb_plot.hpp"
#include "ductus/drivers/grbl_plot.hpp"
#include "ductus/drivers/setpoint_plot.hpp"
#include "ductus/planner/errors.hpp"
#include "plot_program.hpp"

namespace ductus::cli {
PlotSession::PlotSession(motion::MachineProfile machine, std::string port, double sim_speed)
    : machine_(std::move(machine)), port_(std::move(port)), sim_speed_(sim_speed) {}

PlotSession::~PlotSession() { stop(); }

void PlotSession::stop() {
    abort_requested_.store(true);
    if (worker_.joinable()) worker_.join();
}

bool PlotSession::start(const motion::Program& program, std::string& why) {
    std::lock_guard lock(mutex_);
    if (running_.load()) {
        why = "a plot is already running (abort it first)";
        return false;
    }
    if (worker_.joinable()) worker_.join();
    std::vector<std::string> lines;
    std::vector<double> planned_end;
    const bool arm = program.dialect == motion::Dialect::setpoints;
    for (const auto& c : program.commands) {
        if (arm) lines.push_back(drivers::format_setpoint_line(c.start_s + c.duration_s, c.joints[0], c.joints[1], c.pen_down));
        else if (c.text.empty()) continue;
        else lines.push_back(c.text);
        planned_end.push_back(c.start_s + c.duration_s);
    }
    if (lines.empty()) {
        why = "the program has no commands";
        return false;
    }
    pause_requested_ = resume_requested_ = abort_requested_ = false;
    running_ = true;
    state_ = "connecting";
    fraction_ = eta_s_ = duration_s_ = 0;
    acked_ = errors_ = 0;
    total_ = lines.size();
    estimated_s_ = program.duration();
    device_state_.clear();
    message_.clear();
    warnings_.clear();
    ++runs_;
    const std::string protocol = arm ? "setpoints" : program.dialect == motion::Dialect::ebb ? "ebb" : "grbl";
    worker_ = std::thread([this, l = std::move(lines), p = std::move(planned_end), e = program.duration(), protocol]() mutable {
        run(std::move(l), std::move(p), e, protocol);
    });
    return true;
}

bool PlotSession::pause() {
    if (!running_.load()) return false;
    pause_requested_ = true;
    return true;
}
bool PlotSession::resume() {
    if (!running_.load()) return false;
    resume_requested_ = true;
    return true;
}
bool PlotSession::abort() {
    if (!running_.load()) return false;
    abort_requested_ = true;
    return true;
}

nlohmann::json PlotSession::status() const {
    std::lock_guard lock(mutex_);
    return {{"state", state_},     {"fraction", fraction_},         {"eta_s", eta_s_},     {"acked", acked_},
            {"total", total_},     {"errors", errors_},             {"estimated_s", estimated_s_},
            {"duration_s", duration_s_}, {"device_state", device_state_}, {"message", message_},
            {"warnings", warnings_}, {"port", port_},               {"runs", runs_}};
}

void PlotSession::run(std::vector<std::string> lines, std::vector<double> planned_end, double estimated_s, std::string protocol) {
    const auto wall0 = std::chrono::steady_clock::now();
    auto finish = [&](const std::string& state, const std::string& message) {
        std::lock_guard lock(mutex_);
        state_ = state;
        message_ = message;
        running_ = false;
    };
    try {
        ConnectOptions co;
        co.sim_log = false;  // a long session in the studio must not grow without bound
        const std::unique_ptr<Connection> c = connect_device(port_, machine_, co);
        const bool simulated = c->simulated();
        const drivers::Clock& clock = c->clock();
        drivers::Transport& transport = *c->transport;

        drivers::PlotHooks hooks;
        bool held = false;
        hooks.interrupt = [&] {
            // Keep a simulated device on (scaled) wall time, so progress and pause mean something.
            if (simulated && sim_speed_ > 0) {
                const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
                const double ahead = clock.now() / sim_speed_ - wall;
                if (ahead > 0.002) std::this_thread::sleep_for(std::chrono::duration<double>(std::min(ahead, 0.05)));
            }
            if (abort_requested_.load()) return drivers::Interrupt::terminate;
            // A pause asked for while connecting waits until the program is streaming. An arm has no
            // feed hold (a hold would be a stop), so it ignores pauses.
            if (protocol == "setpoints") pause_requested_ = false;
            if (pause_requested_.load() && !held) {
                std::lock_guard lock(mutex_);
                if (state_ == "running") {
                    pause_requested_ = false;
                    return drivers::Interrupt::hold;
                }
            }
            return drivers::Interrupt::none;
        };
        hooks.on_hold = [&] {
            held = true;
            resume_requested_ = false;
            std::lock_guard lock(mutex_);
            state_ = "paused";
        };
        hooks.hold_choice = [&] {
            if (abort_requested_.load()) return drivers::HoldChoice::abort;
            if (resume_requested_.exchange(false)) {
                held = false;
                pause_requested_ = false;
                std::lock_guard lock(mutex_);
                state_ = "running";
                return drivers::HoldChoice::resume;
            }
            std::this_thread::sleep_for(std::chrono::milliseconds(5));
            return drivers::HoldChoice::pending;
        };
        hooks.progress = [&](const drivers::PlotProgress& p) {
            std::lock_guard lock(mutex_);
            fraction_ = p.fraction;
            eta_s_ = p.eta_s;
            acked_ = p.acked;
            total_ = p.total;
            device_state_ = p.state;
            if (state_ == "connecting" && p.state != "connecting" && p.state != "reading settings") state_ = "running";
        };
        hooks.warn = [&](const std::string& w) {
            std::lock_guard lock(mutex_);
            warnings_.push_back(w);
        };

        drivers::PlotResult r;
        if (protocol == "setpoints") {
            drivers::SetpointPlotJob job;
            job.lines = std::move(lines);
            job.estimated_s = estimated_s;
            job.wire_bytes_per_s = 11520;  // the simulator's modelled 115200 baud, and real ports' default
            r = drivers::plot_setpoints(transport, clock, job, hooks);
        } else if (protocol == "ebb") {
            drivers::EbbPlotJob job;
            job.lines = std::move(lines);
            job.planned_end_s = std::move(planned_end);
            job.estimated_s = estimated_s;
            r = drivers::plot_ebb(transport, clock, job, hooks);
        } else {
            drivers::GrblPlotJob job;
            job.lines = std::move(lines);
            job.planned_end_s = std::move(planned_end);
            job.estimated_s = estimated_s;
            job.stop_lines = grbl_stop_lines(machine_);
            r = drivers::plot_grbl(transport, clock, job, hooks);
        }
        {
            std::lock_guard lock(mutex_);
            duration_s_ = r.duration_s;
            errors_ = r.errors + r.alarms;
            for (const auto& w : r.warnings) warnings_.push_back(w);
            if (r.completed) fraction_ = 1.0;
        }
        if (r.completed) finish("done", "");
        else if (r.aborted || abort_requested_.load()) finish("aborted", r.failure.empty() ? "aborted: pen up, parked" : r.failure);
        else finish("failed", r.failure.empty() ? "the plot did not complete" : r.failure);
    } catch (const std::exception& e) {
        finish("failed", e.what());
    }
}

}  // namespace ductus::cli
