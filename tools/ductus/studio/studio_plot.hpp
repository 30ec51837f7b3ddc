#pragma once
// The studio's Plot button: a compiled program streamed on a background thread by the drivers'
// plot sessions (drivers::plot_grbl / plot_ebb / plot_setpoints), with pause (feed hold; arms have
// none and ignore it), resume and a safe abort.
#include <atomic>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "ductus/motion/machine.hpp"
#include "ductus/motion/program.hpp"

namespace ductus::cli {

class PlotSession {
public:
    PlotSession(motion::MachineProfile machine, std::string port, double sim_speed);
    ~PlotSession();
    PlotSession(const PlotSession&) = delete;
    PlotSession& operator=(const PlotSession&) = delete;

    /// Starts streaming; false (and `why`) when a plot is already running.
    bool start(const motion::Program& program, std::string& why);
    /// false when there is nothing running to pause / resume / abort.
    bool pause();
    bool resume();
    bool abort();
    /// {"state": idle|connecting|running|paused|done|aborted|failed, "fraction", "acked", "total", …}
    [[nodiscard]] nlohmann::json status() const;
    /// Aborts a running plot and joins its thread.
    void stop();

private:
    void run(std::vector<std::string> lines, std::vector<double> planned_end, double estimated_s, std::string protocol);

    motion::MachineProfile machine_;
    std::string port_;
    double sim_speed_;
    mutable std::mutex mutex_;
    std::thread worker_;
    std::atomic<bool> pause_requested_{false}, resume_requested_{false}, abort_requested_{false};
    std::atomic<bool> running_{false};
    // Guarded by mutex_.
    std::string state_ = "idle";
    double fraction_ = 0, eta_s_ = 0, estimated_s_ = 0, duration_s_ = 0;
    std::size_t acked_ = 0, total_ = 0, errors_ = 0;
    std::string device_state_, message_;
    std::vector<std::string> warnings_;
    int runs_ = 0;
};

}  // namespace ductus::cli
