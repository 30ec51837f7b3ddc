#pragma once
// What a simulated machine did, sampled on a fixed virtual-time grid (1 kHz by default).
#include <functional>
#include <string>
#include <vector>

namespace ductus::sim {

struct LogSample {
    double t = 0.0;      ///< virtual seconds since power-on
    double x = 0.0;      ///< machine position, mm
    double y = 0.0;
    double z = 0.0;
    bool pen = false;    ///< pen down (spindle on, Z below the pen threshold, or SP down)
    double speed = 0.0;  ///< path speed, mm/s
};

/// Planner (or FIFO) occupancy: a new entry each time the count changes.
struct OccupancySample {
    double t = 0.0;
    int blocks = 0;
};

struct MotionLog {
    using Sink = std::function<void(const LogSample&)>;
    double rate_hz = 1000.0;
    std::vector<LogSample> samples;  ///< every sample, unless a sink takes them
    /// When set, each sample goes here as it is taken and `samples` stays empty: hours at 1 kHz
    /// are hundreds of MB held whole (the dry run reduces them as they come).
    Sink sink;

    void add(const LogSample& s) {
        if (sink) sink(s);
        else samples.push_back(s);
    }
    [[nodiscard]] bool holds() const { return !sink; }
    /// CSV with header t,x,y,z,pen,speed.
    [[nodiscard]] std::string to_csv() const;
    static constexpr const char* kCsvHeader = "t,x,y,z,pen,speed\n";
    /// One CSV row of `s`, appended to `out`.
    static void append_csv(std::string& out, const LogSample& s);
};

/// Fraction of the time in [t0, t1] during which occupancy was ≥ `threshold` blocks.
double occupancy_fraction_at_least(const std::vector<OccupancySample>& occupancy, int threshold, double t0, double t1);

/// From the first to the last moment with a block queued, and the mean blocks queued over it.
struct BusySpan {
    double t0 = 0.0, t1 = 0.0;
    double mean_blocks = 0.0;
    [[nodiscard]] bool empty() const { return !(t1 > t0); }
};
BusySpan occupancy_busy_span(const std::vector<OccupancySample>& occupancy);

}  // namespace ductus::sim
