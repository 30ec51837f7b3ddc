#include "ductus/planner/path_timing.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "ductus/planner/errors.hpp"

namespace ductus {
namespace {

void require_positive(double v, const char* name) {
    if (!(v > 0.0) || !std::isfinite(v)) throw InputError(std::string("path timing: ") + name + " must be a positive number");
}

/// GRBL's junction speed for the turn from direction u1 to u2 (unit vectors): the angle between
/// −u1 and u2 is θ, v² = a·δ·sin(θ/2)/(1 − sin(θ/2)); straight on is unlimited.
double junction_speed(Vec2 u1, Vec2 u2, double accel, double deviation) {
    const double s = std::sqrt(std::clamp(0.5 * (1.0 + dot(u1, u2)), 0.0, 1.0));  // sin(θ/2)
    if (s >= 1.0 - 1e-12) return std::numeric_limits<double>::infinity();
    return std::sqrt(accel * deviation * s / (1.0 - s));
}

constexpr double kMaxSamples = 2e8;  // ≈ 10 GB of samples: beyond this the input, not the machine, is wrong

Vec2 unit(Vec2 v) {
    const double n = norm(v);
    return n > 0.0 ? v / n : Vec2{};
}

}  // namespace

SpeedBell::SpeedBell(double asymmetry) {
    if (!(asymmetry > 0.0 && asymmetry < 1.0)) throw InputError("path timing: the bell's Ac must lie in (0, 1)");
    const double sigma = std::sqrt(-std::log(1.0 - asymmetry));
    const double t0 = std::exp(-3.0 * sigma), t1 = std::exp(3.0 * sigma);
    auto lognormal = [&](double t) {
        const double z = std::log(t) / sigma;
        return std::exp(-0.5 * z * z) / (sigma * std::sqrt(2.0 * std::numbers::pi) * t);
    };
    const double l0 = lognormal(t0), l1 = lognormal(t1);
    b_.resize(kTable);
    cum_.resize(kTable);
    const double du = 1.0 / static_cast<double>(kTable - 1);
    for (std::size_t i = 0; i < kTable; ++i) {
        const double u = static_cast<double>(i) * du;
        b_[i] = std::max(0.0, lognormal(t0 + u * (t1 - t0)) - (l0 + u * (l1 - l0)));
    }
    b_.front() = b_.back() = 0.0;
    cum_[0] = 0.0;
    for (std::size_t i = 1; i < kTable; ++i) cum_[i] = cum_[i - 1] + 0.5 * (b_[i] + b_[i - 1]) * du;
    const double area = cum_.back();
    for (std::size_t i = 0; i < kTable; ++i) {
        b_[i] /= area;
        cum_[i] /= area;
    }
    cum_.back() = 1.0;
    for (std::size_t i = 0; i < kTable; ++i) {
        peak_ = std::max(peak_, b_[i]);
        if (i > 0) peak_accel_ = std::max(peak_accel_, std::abs(b_[i] - b_[i - 1]) / du);
        if (i > 0 && i + 1 < kTable) peak_jerk_ = std::max(peak_jerk_, std::abs(b_[i + 1] - 2.0 * b_[i] + b_[i - 1]) / (du * du));
    }
}

double SpeedBell::lookup(const std::vector<double>& table, double u) {
    const double x = u * static_cast<double>(kTable - 1);
    const auto i = std::min(static_cast<std::size_t>(x), kTable - 2);
    const double f = x - static_cast<double>(i);
    return table[i] + f * (table[i + 1] - table[i]);
}

double SpeedBell::speed(double u) const { return !(u > 0.0) || u >= 1.0 ? 0.0 : lookup(b_, u); }

double SpeedBell::progress(double u) const {
    if (!(u > 0.0)) return 0.0;
    return u >= 1.0 ? 1.0 : lookup(cum_, u);
}

double SpeedBell::time_at(double p) const {
    if (!(p > 0.0)) return 0.0;
    if (p >= 1.0) return 1.0;
    const auto it = std::upper_bound(cum_.begin(), cum_.end(), p);
    const auto i = static_cast<std::size_t>(it - cum_.begin()) - 1;
    const double span = cum_[i + 1] - cum_[i];
    const double f = span > 0.0 ? (p - cum_[i]) / span : 0.0;
    return (static_cast<double>(i) + f) / static_cast<double>(kTable - 1);
}

Trajectory time_path(const Trace& trace, const PathTimingOptions& o, PathTimingStats* stats) {
    require_positive(o.peak_speed, "peak speed");
    require_positive(o.acceleration, "acceleration");
    require_positive(o.junction_deviation, "junction deviation");
    require_positive(o.rate_hz, "sample rate");
    require_positive(o.min_bell_s, "shortest bell");
    if (!(o.jerk >= 0.0) || !std::isfinite(o.jerk)) throw InputError("path timing: jerk must be ≥ 0");
    if (!(o.pen_up_gap_s >= 0.0) || !std::isfinite(o.pen_up_gap_s)) throw InputError("path timing: pen-up gap must be ≥ 0");
    if (!(o.corner_speed_ratio >= 0.0 && o.corner_speed_ratio <= 1.0))
        throw InputError("path timing: corner speed ratio must lie in 0…1");
    const SpeedBell bell(o.asymmetry);
    PathTimingStats st;
    Trajectory out;
    double clock = 0.0;
    std::vector<Vec2> pts;
    std::vector<double> arc;
    std::vector<double> times;
    for (std::size_t si = 0; si < trace.strokes.size(); ++si) {
        const auto segment = static_cast<std::uint32_t>(si);
        pts.clear();
        for (const TracePoint& p : trace.strokes[si].points)
            if (pts.empty() || distance(pts.back(), p.position) > 1e-12) pts.push_back(p.position);
        if (pts.empty()) continue;
        ++st.strokes;
        if (si > 0 || !out.samples.empty()) clock += o.pen_up_gap_s;
        if (pts.size() == 1) {  // a dot: the pen comes down and lifts again
            out.samples.push_back({clock, pts[0], true, {}, segment});
            continue;
        }
        arc.assign(pts.size(), 0.0);
        for (std::size_t i = 1; i < pts.size(); ++i) arc[i] = arc[i - 1] + distance(pts[i - 1], pts[i]);
        // Speed limit at each vertex, and the corners where the pen comes to rest.
        std::vector<double> vertex_speed(pts.size(), 0.0);
        std::vector<std::size_t> keys{0};
        for (std::size_t i = 1; i + 1 < pts.size(); ++i) {
            const double v = junction_speed(unit(pts[i] - pts[i - 1]), unit(pts[i + 1] - pts[i]), o.acceleration, o.junction_deviation);
            vertex_speed[i] = v;
            if (v < o.corner_speed_ratio * o.peak_speed) keys.push_back(i);
        }
        keys.push_back(pts.size() - 1);
        st.corners += keys.size() - 2;
        for (std::size_t k = 0; k + 1 < keys.size(); ++k) {
            const std::size_t i0 = keys[k], i1 = keys[k + 1];
            const double len = arc[i1] - arc[i0];
            // The bell's duration D: speed ∝ 1/D, acceleration ∝ 1/D², jerk ∝ 1/D³.
            double dur = std::max({o.min_bell_s, len * bell.peak_speed() / o.peak_speed,
                                   std::sqrt(len * bell.peak_acceleration() / o.acceleration)});
            if (o.jerk > 0.0) dur = std::max(dur, std::cbrt(len * bell.peak_jerk() / o.jerk));
            for (std::size_t i = i0 + 1; i < i1; ++i)
                if (std::isfinite(vertex_speed[i]))
                    dur = std::max(dur, len * bell.speed(bell.time_at((arc[i] - arc[i0]) / len)) / vertex_speed[i]);
            ++st.bells;
            st.drawing_s += dur;
            if (st.drawing_s * o.rate_hz > kMaxSamples)
                throw InputError("path timing: the drawing would last " + std::to_string(st.drawing_s) + " s pen down at " +
                                 std::to_string(o.rate_hz) + " Hz, more than " + std::to_string(kMaxSamples) +
                                 " samples (a peak speed far too low for its size?)");
            // Sample times: the rate grid, every vertex at its own time, and the end.
            times.clear();
            const auto n = static_cast<std::size_t>(std::floor(dur * o.rate_hz));
            for (std::size_t j = 0; j <= n; ++j) times.push_back(static_cast<double>(j) / o.rate_hz);
            std::vector<std::pair<double, std::size_t>> vertex_times;
            for (std::size_t i = i0 + 1; i < i1; ++i) vertex_times.emplace_back(dur * bell.time_at((arc[i] - arc[i0]) / len), i);
            std::size_t vt = 0;
            std::size_t seg = i0;  // the path segment [seg, seg + 1] holding the current arc length
            auto emit = [&](double tau, const Vec2* exact) {
                const double u = tau / dur;
                const double s = arc[i0] + len * bell.progress(u);
                while (seg + 1 < i1 && arc[seg + 1] <= s) ++seg;
                Vec2 p;
                if (exact) {
                    p = *exact;
                } else {
                    const double span = arc[seg + 1] - arc[seg];
                    const double f = span > 0.0 ? std::clamp((s - arc[seg]) / span, 0.0, 1.0) : 0.0;
                    p = pts[seg] + f * (pts[seg + 1] - pts[seg]);
                }
                const Vec2 v = (len / dur) * bell.speed(u) * unit(pts[seg + 1] - pts[seg]);
                if (!out.samples.empty() && out.samples.back().segment == segment && clock + tau <= out.samples.back().t) return;
                out.samples.push_back({clock + tau, p, true, v, segment});
            };
            for (std::size_t j = 0; j < times.size(); ++j) {
                const double tau = times[j];
                while (vt < vertex_times.size() && vertex_times[vt].first <= tau) {
                    emit(vertex_times[vt].first, &pts[vertex_times[vt].second]);  // a grid time equal to it is skipped
                    ++vt;
                }
                if (j == 0) {
                    if (k == 0) emit(0.0, &pts[i0]);  // later pieces start where the last one rested
                    continue;
                }
                emit(tau, nullptr);
            }
            while (vt < vertex_times.size()) {
                emit(vertex_times[vt].first, &pts[vertex_times[vt].second]);
                ++vt;
            }
            // The end of the piece exactly at its key point.
            if (out.samples.back().t < clock + dur) out.samples.push_back({clock + dur, pts[i1], true, {}, segment});
            else out.samples.back().position = pts[i1];
            clock += dur;
        }
    }
    if (stats) *stats = st;
    return out;
}

}  // namespace ductus
