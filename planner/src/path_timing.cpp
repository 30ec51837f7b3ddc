#include "ductus/planner/path_timing.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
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

Vec2 unit(Vec2 v) {
    const double n = norm(v);
    return n > 0.0 ? v / n : Vec2{};
}

/// The speeds vertex i of a polyline allows. `junction`: GRBL's junction model for the turn, the
/// angle between the incoming and outgoing directions being π − θ, v² = a·δ·sin(θ/2)/(1 − sin(θ/2));
/// straight on is unlimited. `round`: as a curve, no faster than a circle tangent to both segments
/// within half the shorter one allows (v² ≤ a·R, R = ½·L·tan(θ/2), as Klipper bounds it): the
/// junction model alone grants a fine polyline of a small curve √(8aδ)/φ per vertex, far more than
/// the curve's own radius allows.
struct VertexSpeeds {
    double junction, round;
};
VertexSpeeds vertex_speeds(const std::vector<Vec2>& pts, std::size_t i, double accel, double deviation) {
    const Vec2 d1 = pts[i] - pts[i - 1], d2 = pts[i + 1] - pts[i];
    const double l1 = norm(d1), l2 = norm(d2);
    const double c = dot(d1 / l1, d2 / l2);
    const double sin_half = std::sqrt(std::clamp(0.5 * (1.0 + c), 0.0, 1.0));  // sin(θ/2)
    const double cos_half = std::sqrt(std::clamp(0.5 * (1.0 - c), 0.0, 1.0));
    constexpr double kUnlimited = std::numeric_limits<double>::infinity();
    if (sin_half >= 1.0 - 1e-12) return {kUnlimited, kUnlimited};
    return {std::sqrt(accel * deviation * sin_half / (1.0 - sin_half)),
            cos_half > 0.0 ? std::sqrt(accel * 0.5 * std::min(l1, l2) * sin_half / cos_half) : kUnlimited};
}

constexpr double kMaxSamples = 2e8;  // ≈ 10 GB of samples: beyond this the input, not the machine, is wrong

/// The bells of one stroke: bell k moves the pen L_k along the path from arc A_k (the lengths
/// before it), from T_k for D_k. The arc reached at t is the sum of every bell's progress, as ΣΛ
/// strokes' displacements add: starts and ends stay in order, so the bells that have ended are a
/// prefix and at most kMaxActive run at once.
class BellChain {
public:
    static constexpr std::size_t kMaxActive = 8;
    explicit BellChain(const SpeedBell& bell) : bell_(bell) {}
    /// Bell k after the others, at first without overlap (starting where the last one ends).
    void add(double start_arc, double length, double duration) {
        a_.push_back(start_arc);
        l_.push_back(length);
        d_.push_back(duration);
        t_.push_back(e_.empty() ? 0.0 : e_.back());
        e_.push_back(t_.back() + duration);
    }
    void set_start(std::size_t k, double start) {
        t_[k] = start;
        e_[k] = start + d_[k];
    }
    [[nodiscard]] double start(std::size_t k) const { return t_[k]; }
    [[nodiscard]] double end() const { return e_.back(); }
    /// The earliest start bell k may have: not before the one before it starts, not ending before
    /// it ends, and never more than kMaxActive at once.
    [[nodiscard]] double earliest_start(std::size_t k) const {
        double lo = std::max(t_[k - 1], e_[k - 1] - d_[k]);
        if (k >= kMaxActive) lo = std::max(lo, e_[k - kMaxActive]);
        return std::min(lo, e_[k - 1]);
    }

    /// Arc length reached at time t (and the speed and acceleration along the path then).
    double arc_at(double t, double* speed = nullptr, double* accel = nullptr) const {
        const auto started = static_cast<std::size_t>(std::upper_bound(t_.begin(), t_.end(), t) - t_.begin());
        const std::size_t last = started == 0 ? 0 : started - 1;
        const auto first = std::min(static_cast<std::size_t>(std::upper_bound(e_.begin(), e_.end(), t) - e_.begin()), last);
        double s = a_[first], v = 0.0, acc = 0.0;
        for (std::size_t j = first; j <= last; ++j) {
            const double u = (t - t_[j]) / d_[j];
            s += l_[j] * bell_.progress(u);
            v += l_[j] / d_[j] * bell_.speed(u);
            acc += l_[j] / (d_[j] * d_[j]) * bell_.acceleration(u);
        }
        if (speed) *speed = v;
        if (accel) *accel = acc;
        return s;
    }

    /// The time the pen reaches arc length `s` (not before `after`), by bisection: arc_at is monotone.
    [[nodiscard]] double time_of(double s, double after) const {
        double lo = after, hi = end();
        for (int it = 0; it < 60 && hi - lo > 1e-12; ++it) {
            const double mid = 0.5 * (lo + hi);
            (arc_at(mid) < s ? lo : hi) = mid;
        }
        return hi;
    }

private:
    const SpeedBell& bell_;
    std::vector<double> a_, l_, d_, t_, e_;
};

/// Where bell k (the last one added) starts: as early as the bells' sum allows, i.e. while the
/// pen, where it runs faster for the overlap, stays within the peak speed and the acceleration,
/// crosses the corner between k − 1 and k at no more than that corner's speed and every other
/// vertex it passes meanwhile within its own. Returns the overlap it got.
double overlap_bell(BellChain& chain, std::size_t k, const std::vector<double>& arc, const std::vector<double>& vertex_speed,
                    std::size_t corner, const PathTimingOptions& o) {
    const double latest = chain.start(k);  // no overlap: always allowed (bell k alone meets its limits)
    const double earliest = chain.earliest_start(k);
    if (!(vertex_speed[corner] > 0.0) || !(earliest < latest)) return 0.0;
    auto ok = [&](double start) {
        chain.set_start(k, start);
        constexpr int kChecks = 24;
        constexpr double kBetweenChecks = 0.998;  // the sum may peak a little between two checks
        std::array<double, kChecks + 1> at{}, speed{};
        for (int i = 0; i <= kChecks; ++i) {
            const double t = start + (latest - start) * i / kChecks;
            double a = 0.0;
            at[static_cast<std::size_t>(i)] = chain.arc_at(t, &speed[static_cast<std::size_t>(i)], &a);
            if (speed[static_cast<std::size_t>(i)] > kBetweenChecks * o.peak_speed || std::abs(a) > o.acceleration * 1.0001) return false;
        }
        // The vertices passed during the overlap, their speed interpolated between the checks.
        auto v = std::upper_bound(arc.begin(), arc.end(), at.front());
        for (std::size_t i = 1; i <= kChecks && v != arc.end(); ++i) {
            for (; v != arc.end() && *v <= at[i]; ++v) {
                const auto vi = static_cast<std::size_t>(v - arc.begin());
                if (vi == corner || !std::isfinite(vertex_speed[vi])) continue;
                const double span = at[i] - at[i - 1];
                const double f = span > 0.0 ? (*v - at[i - 1]) / span : 1.0;
                if (speed[i - 1] + f * (speed[i] - speed[i - 1]) > vertex_speed[vi]) return false;
            }
        }
        double at_corner = 0.0;
        chain.arc_at(chain.time_of(arc[corner], start), &at_corner);
        return at_corner <= vertex_speed[corner];
    };
    double lo = earliest, hi = latest;
    if (ok(lo)) return latest - lo;
    for (int it = 0; it < 14; ++it) {
        const double mid = 0.5 * (lo + hi);
        (ok(mid) ? hi : lo) = mid;
    }
    chain.set_start(k, hi);
    return latest - hi;
}

}  // namespace

SpeedBell::SpeedBell(double asymmetry) {
    if (!(asymmetry > 0.0 && asymmetry < 1.0)) throw InputError("path timing: the bell's Ac must lie in (0, 1)");
    const double sigma = std::sqrt(-std::log(1.0 - asymmetry));
    // ±1.75σ holds 92 % of the lognormal's movement; wider tails add to a short stroke's time for
    // the last few % of its speed (±3σ: half again from rest to rest), and in a chain of short
    // pieces ±1.6…1.9σ carry the pen quickest (Woolf: ±2σ 0.7 % slower, ±3σ 3–5 %).
    constexpr double kWindowSigmas = 1.75;
    const double t0 = std::exp(-kWindowSigmas * sigma), t1 = std::exp(kWindowSigmas * sigma);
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
    db_.resize(kTable);
    for (std::size_t i = 0; i < kTable; ++i) {
        const std::size_t lo = i == 0 ? 0 : i - 1, hi = std::min(i + 1, kTable - 1);
        db_[i] = (b_[hi] - b_[lo]) / (static_cast<double>(hi - lo) * du);
    }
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

double SpeedBell::acceleration(double u) const { return !(u > 0.0) || u >= 1.0 ? 0.0 : lookup(db_, u); }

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

namespace {

/// Constant-speed timing of one stroke (TimingProfile::constant): speeds at the vertices from a
/// forward and a backward pass, then a trapezoid (or triangle) per segment.
void time_stroke_constant(const std::vector<Vec2>& pts, const PathTimingOptions& o, double clock, std::uint32_t segment,
                          Trajectory& out, PathTimingStats& st) {
    const std::size_t n = pts.size();
    const double a = o.acceleration, cruise = o.peak_speed;
    std::vector<double> len(n - 1), v(n, 0.0);
    for (std::size_t i = 0; i + 1 < n; ++i) len[i] = distance(pts[i], pts[i + 1]);
    for (std::size_t i = 1; i + 1 < n; ++i) {
        const VertexSpeeds limit = vertex_speeds(pts, i, a, o.junction_deviation);
        v[i] = std::min({cruise, limit.junction, limit.round});
    }
    for (std::size_t i = 1; i < n; ++i) v[i] = std::min(v[i], std::sqrt(v[i - 1] * v[i - 1] + 2.0 * a * len[i - 1]));
    for (std::size_t i = n - 1; i-- > 0;) v[i] = std::min(v[i], std::sqrt(v[i + 1] * v[i + 1] + 2.0 * a * len[i]));
    double t = 0.0;
    double next_grid = 0.0;
    const double step = 1.0 / o.rate_hz;
    out.samples.push_back({clock, pts[0], true, {}, segment});
    for (std::size_t i = 0; i + 1 < n; ++i) {
        const double va = v[i], vb = v[i + 1], L = len[i];
        const double vp = std::max({va, vb, std::min(cruise, std::sqrt(std::max(0.0, a * L + 0.5 * (va * va + vb * vb))))});
        const double d1 = (vp * vp - va * va) / (2.0 * a), d3 = (vp * vp - vb * vb) / (2.0 * a);
        const double d2 = std::max(0.0, L - d1 - d3);
        const double t1 = (vp - va) / a, t2 = vp > 0.0 ? d2 / vp : 0.0, t3 = (vp - vb) / a;
        const double dur = t1 + t2 + t3;
        const Vec2 u = unit(pts[i + 1] - pts[i]);
        auto along = [&](double tau, double& speed) {
            if (tau < t1) {
                speed = va + a * tau;
                return va * tau + 0.5 * a * tau * tau;
            }
            if (tau < t1 + t2) {
                speed = vp;
                return d1 + vp * (tau - t1);
            }
            const double r = std::min(tau - t1 - t2, t3);
            speed = vp - a * r;
            return std::min(L, d1 + d2 + vp * r - 0.5 * a * r * r);
        };
        while (next_grid < t + dur) {
            if (next_grid > t) {
                double speed = 0.0;
                const double d = along(next_grid - t, speed);
                out.samples.push_back({clock + next_grid, pts[i] + d * u, true, speed * u, segment});
            }
            next_grid += step;
        }
        t += dur;
        if (vb <= 0.0 && i + 2 < n) ++st.corners;
        out.samples.push_back({clock + t, pts[i + 1], true, vb * u, segment});
    }
    out.samples.back().velocity = {};
    st.drawing_s += t;
    ++st.bells;
}

/// One stroke's samples, from `clock` on (which it advances to the stroke's end).
void time_stroke(const std::vector<Vec2>& pts, const PathTimingOptions& o, const SpeedBell& bell, std::uint32_t segment,
                 double& clock, Trajectory& out, PathTimingStats& st) {
    std::vector<double> arc;
    std::vector<double> times;
    if (pts.size() == 1) {  // a dot: the pen comes down and lifts again
        out.samples.push_back({clock, pts[0], true, {}, segment});
        return;
    }
    if (o.profile == TimingProfile::constant) {
        double length = 0.0;
        for (std::size_t i = 1; i < pts.size(); ++i) length += distance(pts[i - 1], pts[i]);
        if ((st.drawing_s + length / o.peak_speed) * o.rate_hz > kMaxSamples)
            throw InputError("path timing: the drawing would last more than " + std::to_string(kMaxSamples / o.rate_hz) +
                             " s pen down (a speed far too low for its size?)");
        time_stroke_constant(pts, o, clock, segment, out, st);
        clock = out.samples.back().t;
        if (st.drawing_s * o.rate_hz > kMaxSamples)
            throw InputError("path timing: the drawing would last " + std::to_string(st.drawing_s) + " s pen down, more than " +
                             std::to_string(kMaxSamples) + " samples");
        return;
    }
    arc.assign(pts.size(), 0.0);
    for (std::size_t i = 1; i < pts.size(); ++i) arc[i] = arc[i - 1] + distance(pts[i - 1], pts[i]);
    // Speed limit at each vertex, and the corners where the pen comes to rest.
    std::vector<double> vertex_speed(pts.size(), 0.0);
    std::vector<std::size_t> keys{0};
    for (std::size_t i = 1; i + 1 < pts.size(); ++i) {
        // Corners by the junction model; a curve's own radius only bounds the speed along it.
        const VertexSpeeds limit = vertex_speeds(pts, i, o.acceleration, o.junction_deviation);
        vertex_speed[i] = std::min(limit.junction, limit.round);
        if (limit.junction < o.corner_speed_ratio * o.peak_speed) keys.push_back(i);
    }
    keys.push_back(pts.size() - 1);
    // The bell's duration D over [i0, i1]: speed ∝ 1/D, acceleration ∝ 1/D², jerk ∝ 1/D³; and
    // slow enough that it passes each vertex within that vertex's junction speed.
    auto limits_duration = [&](std::size_t i0, std::size_t i1) {
        const double len = arc[i1] - arc[i0];
        double dur = std::max({o.min_bell_s, len * bell.peak_speed() / o.peak_speed,
                               std::sqrt(len * bell.peak_acceleration() / o.acceleration)});
        if (o.jerk > 0.0) dur = std::max(dur, std::cbrt(len * bell.peak_jerk() / o.jerk));
        return dur;
    };
    // A long piece with one tight vertex inside would crawl all the way at the speed that vertex
    // allows: split it there (a bell on each side, overlapping through that vertex as far as its
    // speed allows) when that is quicker, and so on down. Each piece is then one bell.
    std::vector<std::pair<std::size_t, double>> pieces;  // (end vertex, duration), from the start vertex
    {
        std::vector<std::size_t> work(keys.rbegin(), keys.rend() - 1);  // piece ends, last first
        std::size_t from = 0;
        while (!work.empty()) {
            const std::size_t to = work.back();
            const double len = arc[to] - arc[from];
            const double base = limits_duration(from, to);
            double need = base;
            std::size_t binding = to;
            for (std::size_t i = from + 1; i < to; ++i) {
                if (!std::isfinite(vertex_speed[i])) continue;
                const double d = len * bell.speed(bell.time_at((arc[i] - arc[from]) / len)) / vertex_speed[i];
                if (d > need) {
                    need = d;
                    binding = i;
                }
            }
            // Split only where both halves are quicker together (each at its own limits, at least).
            if (binding != to && limits_duration(from, binding) + limits_duration(binding, to) < need) {
                work.push_back(binding);
                continue;
            }
            pieces.emplace_back(to, need);
            from = to;
            work.pop_back();
        }
    }
    // The pieces' bells overlap where the vertex between them allows (their speeds add, as ΣΛ
    // strokes do): the pen flows through a mild corner at up to its junction speed instead of
    // resting there; at a sharp corner the overlap shrinks to nothing and the pen rests.
    BellChain chain(bell);
    for (std::size_t k = 0; k < pieces.size(); ++k) {
        const std::size_t i0 = k == 0 ? 0 : pieces[k - 1].first;
        chain.add(arc[i0], arc[pieces[k].first] - arc[i0], pieces[k].second);
        if (k > 0 && overlap_bell(chain, k, arc, vertex_speed, i0, o) <= 0.0) ++st.corners;
    }
    st.bells += pieces.size();
    const double dur = chain.end();
    st.drawing_s += dur;
    if (st.drawing_s * o.rate_hz > kMaxSamples)
        throw InputError("path timing: the drawing would last " + std::to_string(st.drawing_s) + " s pen down at " +
                         std::to_string(o.rate_hz) + " Hz, more than " + std::to_string(kMaxSamples) +
                         " samples (a peak speed far too low for its size?)");
    // Sample times: the rate grid and every vertex at its own time.
    double shortest = dur;
    for (const auto& piece : pieces) shortest = std::min(shortest, piece.second);
    const double rate = std::clamp(o.samples_per_bell / shortest, std::min(o.min_rate_hz, o.rate_hz), o.rate_hz);
    times.clear();
    const auto n = static_cast<std::size_t>(std::floor(dur * rate));
    for (std::size_t j = 0; j <= n; ++j) times.push_back(static_cast<double>(j) / rate);
    std::vector<double> vertex_time(pts.size(), 0.0);
    vertex_time.back() = dur;
    for (std::size_t i = 1; i + 1 < pts.size(); ++i) vertex_time[i] = chain.time_of(arc[i], vertex_time[i - 1]);
    std::size_t seg = 0;  // the path segment [seg, seg + 1] holding the current arc length
    auto emit = [&](double tau, const Vec2* exact) {
        double speed = 0.0;
        const double sa = chain.arc_at(tau, &speed);
        while (seg + 2 < pts.size() && arc[seg + 1] <= sa) ++seg;
        Vec2 p;
        if (exact) {
            p = *exact;
        } else {
            const double span = arc[seg + 1] - arc[seg];
            const double f = span > 0.0 ? std::clamp((sa - arc[seg]) / span, 0.0, 1.0) : 0.0;
            p = pts[seg] + f * (pts[seg + 1] - pts[seg]);
        }
        const Vec2 v = speed * unit(pts[seg + 1] - pts[seg]);
        if (!out.samples.empty() && out.samples.back().segment == segment && clock + tau <= out.samples.back().t) return;
        out.samples.push_back({clock + tau, p, true, v, segment});
    };
    emit(0.0, &pts[0]);
    std::size_t vi = 1;
    for (std::size_t j = 1; j < times.size(); ++j) {
        while (vi + 1 < pts.size() && vertex_time[vi] <= times[j]) {
            emit(vertex_time[vi], &pts[vi]);  // a grid time equal to it is skipped
            ++vi;
        }
        emit(times[j], nullptr);
    }
    while (vi + 1 < pts.size()) {
        emit(vertex_time[vi], &pts[vi]);
        ++vi;
    }
    // The end of the stroke exactly at its last point.
    if (out.samples.back().t < clock + dur) out.samples.push_back({clock + dur, pts.back(), true, {}, segment});
    else out.samples.back().position = pts.back();
    clock += dur;
}

/// time_path's work: samples appended to `out`, and `stroke_done(out)` (when given) after each
/// stroke that drew something, which may take the samples away.
void time_strokes(const Trace& trace, const PathTimingOptions& o, PathTimingStats* stats, Trajectory& out,
                  const std::function<void(Trajectory&)>& stroke_done) {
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
    double clock = 0.0;
    std::vector<Vec2> pts;
    for (std::size_t si = 0; si < trace.strokes.size(); ++si) {
        const auto segment = static_cast<std::uint32_t>(si);
        pts.clear();
        for (const TracePoint& p : trace.strokes[si].points)
            if (pts.empty() || distance(pts.back(), p.position) > 1e-12) pts.push_back(p.position);
        if (pts.empty()) continue;
        ++st.strokes;
        if (si > 0 || !out.samples.empty()) clock += o.pen_up_gap_s;
        time_stroke(pts, o, bell, segment, clock, out, st);
        if (stroke_done) stroke_done(out);
    }
    if (stats) *stats = st;
}

}  // namespace

Trajectory time_path(const Trace& trace, const PathTimingOptions& o, PathTimingStats* stats) {
    Trajectory out;
    time_strokes(trace, o, stats, out, {});
    return out;
}

std::vector<Trajectory> time_path_runs(const Trace& trace, const PathTimingOptions& o, PathTimingStats* stats) {
    std::vector<Trajectory> runs;
    Trajectory scratch;
    time_strokes(trace, o, stats, scratch, [&](Trajectory& stroke) {
        runs.push_back(Trajectory{std::vector<Sample>(stroke.samples.begin(), stroke.samples.end())});  // exactly sized
        stroke.samples.clear();
    });
    return runs;
}

}  // namespace ductus
