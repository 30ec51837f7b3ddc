#include "ductus/sim/motion_log.hpp"

#include <algorithm>
#include <cstdio>

namespace ductus::sim {

void MotionLog::append_csv(std::string& out, const LogSample& s) {
    char buf[160];
    std::snprintf(buf, sizeof buf, "%.4f,%.4f,%.4f,%.4f,%d,%.4f\n", s.t, s.x, s.y, s.z, s.pen ? 1 : 0, s.speed);
    out += buf;
}

std::string MotionLog::to_csv() const {
    std::string out = kCsvHeader;
    out.reserve(out.size() + samples.size() * 48);
    for (const LogSample& s : samples) append_csv(out, s);
    return out;
}

double occupancy_fraction_at_least(const std::vector<OccupancySample>& occupancy, int threshold, double t0, double t1) {
    if (t1 <= t0) return 0.0;
    double good = 0.0;
    int level = 0;
    double t_prev = t0;
    for (const OccupancySample& o : occupancy) {
        if (o.t > t0) {
            const double a = std::max(t_prev, t0);
            const double b = std::min(o.t, t1);
            if (b > a && level >= threshold) good += b - a;
            t_prev = o.t;
        }
        if (o.t >= t1) break;
        level = o.blocks;
    }
    if (t_prev < t1 && level >= threshold) good += t1 - std::max(t_prev, t0);
    return good / (t1 - t0);
}

BusySpan occupancy_busy_span(const std::vector<OccupancySample>& occupancy) {
    BusySpan span;
    double t0 = -1.0, t1 = 0.0, sum = 0.0;
    for (std::size_t i = 0; i + 1 < occupancy.size(); ++i) {
        if (occupancy[i].blocks > 0 && t0 < 0.0) t0 = occupancy[i].t;
        if (occupancy[i].blocks > 0) t1 = occupancy[i + 1].t;
    }
    for (std::size_t i = 0; i + 1 < occupancy.size(); ++i) {
        const double a = std::max(occupancy[i].t, t0), b = std::min(occupancy[i + 1].t, t1);
        if (b > a) sum += (b - a) * occupancy[i].blocks;
    }
    if (t1 > t0 && t0 >= 0.0) {
        span.t0 = t0;
        span.t1 = t1;
        span.mean_blocks = sum / (t1 - t0);
    }
    return span;
}

}  // namespace ductus::sim
