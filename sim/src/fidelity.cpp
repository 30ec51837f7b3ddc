#include "ductus/sim/fidelity.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <utility>

namespace ductus::sim {
namespace {

// hypot() is exact but slow; these lengths need no protection from overflow.
inline double len(Vec2 v) { return std::sqrt(v.x * v.x + v.y * v.y); }

double point_segment_distance(Vec2 p, Vec2 a, Vec2 b) {
    const Vec2 ab = b - a;
    const double L2 = dot(ab, ab);
    const double w = L2 > 0.0 ? std::clamp(dot(p - a, ab) / L2, 0.0, 1.0) : 0.0;
    return len(p - (a + ab * w));
}

// Angle in [−π, π].
double wrap(double a) { return a - 2.0 * std::numbers::pi * std::round(a / (2.0 * std::numbers::pi)); }

constexpr double kCell = 0.5;  // mm
constexpr long long kRings = 4;  // searched around a point's cell before trying every segment

long long cell_of(double v) { return static_cast<long long>(std::floor(v / kCell)); }
long long key(long long cx, long long cy) { return (cx << 32) ^ (cy & 0xffffffffLL); }

// Every `first + k / rate_hz` up to `last`, as time_grid() lists them (without the list).
template <class F>
void for_grid(double first, double last, double rate_hz, F&& f) {
    if (!(last >= first)) return;
    const auto n = static_cast<std::size_t>(std::floor((last - first) * rate_hz + 1e-9 * rate_hz)) + 1;
    for (std::size_t k = 0; k < n; ++k) f(first + static_cast<double>(k) / rate_hz);
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// SpeedTrace

void SpeedTrace::push(const SpeedVertex& v, bool pen) {
    if (vertices_.empty()) first_pen_ = pen;
    else if (pen != last_pen_) pen_changes_.push_back(vertices_.size());
    last_pen_ = pen;
    vertices_.push_back(v);
}

bool SpeedTrace::pen(std::size_t i) const {
    const auto changes = static_cast<std::size_t>(std::upper_bound(pen_changes_.begin(), pen_changes_.end(), i) - pen_changes_.begin());
    return (changes % 2 == 1) != first_pen_;
}

void SpeedTrace::add(double t, double v, bool pen) {
    ++samples_;
    const SpeedVertex s{t, v};
    if (vertices_.empty()) {
        push(s, pen);
        return;
    }
    if (has_pending_) {
        // Drop the pending sample if the line from the last vertex to this one passes within
        // tol_ of every sample since; a pen change keeps its samples (previews mask by pen).
        const SpeedVertex& a = vertices_.back();
        const double dt = t - a.t;
        const bool fits = dt > 0.0 && pen == last_pen_ && pen == pending_pen_ && (v - a.v) / dt >= lo_ && (v - a.v) / dt <= hi_;
        if (fits) {
            lo_ = std::max(lo_, (v - tol_ - a.v) / dt);
            hi_ = std::min(hi_, (v + tol_ - a.v) / dt);
            pending_ = s;
            return;
        }
        keep_pending();
    }
    const SpeedVertex& b = vertices_.back();
    const double db = t - b.t;
    if (db <= 0.0) {  // samples at one time (a step in the profile): keep both
        push(s, pen);
        return;
    }
    lo_ = (v - tol_ - b.v) / db;
    hi_ = (v + tol_ - b.v) / db;
    pending_ = s;
    pending_pen_ = pen;
    has_pending_ = true;
}

void SpeedTrace::keep_pending() {
    if (!has_pending_) return;
    push(pending_, pending_pen_);
    has_pending_ = false;
}

void SpeedTrace::finish() { keep_pending(); }

double SpeedTrace::Cursor::at(double t) {
    if (v_.empty() || t < v_.front().t || t > v_.back().t) return 0.0;
    while (i_ + 1 < v_.size() && v_[i_ + 1].t < t) ++i_;
    while (i_ > 0 && v_[i_].t > t) --i_;
    if (i_ + 1 >= v_.size()) return v_[i_].v;
    const double a = v_[i_].v, b = v_[i_ + 1].v;
    const double span = v_[i_ + 1].t - v_[i_].t;
    const double w = span > 0.0 ? (t - v_[i_].t) / span : 0.0;
    return a + (b - a) * std::clamp(w, 0.0, 1.0);
}

// ---------------------------------------------------------------------------------------------
// PathTrace

void PathTrace::add(Vec2 p, bool starts_run) {
    if (starts_run || starts_.empty()) {
        keep_pending();
        starts_.push_back(points_.size());
        points_.push_back(p);
        cone_ = false;
        reach_ = 0.0;
        return;
    }
    const Vec2 a = points_.back();
    const Vec2 d = p - a;
    const double r = len(d);
    if (has_pending_) {
        // The segment from the last kept point to p passes within tol_ of every point dropped
        // since when p's direction is inside all their cones and p reaches past them.
        bool fits = true;
        if (cone_) {
            const double rel = wrap(std::atan2(d.y, d.x) - ref_);
            fits = r >= reach_ && rel >= lo_ && rel <= hi_;
        }
        if (!fits) {
            keep_pending();
            add(p, false);
            return;
        }
    }
    // p is now the pending point: later segments must pass within tol_ of it.
    reach_ = std::max(reach_, r);
    if (r > tol_) {
        const double phi = std::atan2(d.y, d.x);
        const double half = std::asin(tol_ / r);
        if (!cone_) {
            ref_ = phi;
            lo_ = -half;
            hi_ = half;
            cone_ = true;
        } else {
            const double rel = wrap(phi - ref_);
            lo_ = std::max(lo_, rel - half);
            hi_ = std::min(hi_, rel + half);
        }
    }
    pending_ = p;
    has_pending_ = true;
}

void PathTrace::keep_pending() {
    if (!has_pending_) return;
    points_.push_back(pending_);
    has_pending_ = false;
    cone_ = false;
    reach_ = 0.0;
}

void PathTrace::finish() { keep_pending(); }

std::span<const Vec2> PathTrace::run(std::size_t i) const {
    const std::size_t end = i + 1 < starts_.size() ? starts_[i + 1] : points_.size();
    return std::span<const Vec2>(points_).subspan(starts_[i], end - starts_[i]);
}

std::vector<std::vector<Vec2>> PathTrace::polylines() const {
    std::vector<std::vector<Vec2>> out;
    out.reserve(runs());
    for (std::size_t i = 0; i < runs(); ++i) {
        const auto r = run(i);
        out.emplace_back(r.begin(), r.end());
    }
    return out;
}

// ---------------------------------------------------------------------------------------------
// MotionTrace

void MotionTrace::add(const Sample& s) {
    if (empty()) start_ = s.t;
    end_ = s.t;
    speed_.add(s.t, len(s.velocity), s.pen_down);
    if (s.pen_down && keep_paths_) paths_.add(s.position, !(prev_pen_ && prev_segment_ == s.segment));
    prev_pen_ = s.pen_down;
    prev_segment_ = s.segment;
}

void MotionTrace::finish() {
    speed_.finish();
    paths_.finish();
}

// ---------------------------------------------------------------------------------------------
// PathIndex

PathIndex::PathIndex(const PathTrace& paths) : pts_(paths.all_points()) {
    const auto starts = paths.run_starts();
    for (std::size_t r = 0; r < starts.size(); ++r) {
        const std::size_t end = r + 1 < starts.size() ? starts[r + 1] : pts_.size();
        for (std::size_t k = starts[r]; k + 1 < end; ++k) segs_.push_back(static_cast<std::uint32_t>(k));
    }
    // A segment goes into every cell its pieces of ≤ half a cell touch (their bounding boxes):
    // a superset of the cells it crosses, without the whole bounding box of a long diagonal.
    for (const std::uint32_t k : segs_) {
        const Vec2 a = pts_[k], b = pts_[k + 1];
        const auto pieces = static_cast<std::size_t>(std::ceil(len(b - a) / (0.5 * kCell)));
        const std::size_t n = std::max<std::size_t>(1, pieces);
        for (std::size_t j = 0; j < n; ++j) {
            const Vec2 p = a + (b - a) * (static_cast<double>(j) / static_cast<double>(n));
            const Vec2 q = j + 1 == n ? b : a + (b - a) * (static_cast<double>(j + 1) / static_cast<double>(n));
            for (long long cx = cell_of(std::min(p.x, q.x)); cx <= cell_of(std::max(p.x, q.x)); ++cx)
                for (long long cy = cell_of(std::min(p.y, q.y)); cy <= cell_of(std::max(p.y, q.y)); ++cy) {
                    auto& cell = grid_[key(cx, cy)];
                    if (cell.empty() || cell.back() != k) cell.push_back(k);
                }
        }
    }
    for (auto& [cell, list] : grid_) list.shrink_to_fit();
}

double PathIndex::distance_to(Vec2 p, std::uint32_t k) const { return point_segment_distance(p, pts_[k], pts_[k + 1]); }

double PathIndex::distance(Vec2 p, std::uint32_t& hint) const {
    double best = 1e300;
    auto consider = [&](std::uint32_t k) {
        const double d = distance_to(p, k);
        if (d < best) {
            best = d;
            hint = k;
        }
    };
    // The segment nearest the previous point bounds the search: usually only p's own cell needs
    // looking into. Rings of cells around it follow until no cell beyond can hold anything nearer.
    if (hint != kNoSegment) consider(hint);
    auto visit = [&](long long cx, long long cy) {
        const auto it = grid_.find(key(cx, cy));
        if (it != grid_.end())
            for (const std::uint32_t k : it->second) consider(k);
    };
    const long long cx = cell_of(p.x), cy = cell_of(p.y);
    for (long long r = 0; r <= kRings; ++r) {
        if (r == 0) visit(cx, cy);
        for (long long d = -r; d <= r && r > 0; ++d) {
            visit(cx + d, cy - r);
            visit(cx + d, cy + r);
            if (d > -r && d < r) {
                visit(cx - r, cy + d);
                visit(cx + r, cy + d);
            }
        }
        // Every cell not visited lies at least this far from p.
        const double reach = std::min({p.x - static_cast<double>(cx - r) * kCell, static_cast<double>(cx + r + 1) * kCell - p.x,
                                       p.y - static_cast<double>(cy - r) * kCell, static_cast<double>(cy + r + 1) * kCell - p.y});
        if (best <= reach) return best;
    }
    for (const std::uint32_t k : segs_) consider(k);
    return best;
}

// ---------------------------------------------------------------------------------------------
// FidelityMeter

namespace {
MotionTrace finished(MotionTrace trace) {
    trace.finish();
    return trace;
}
}  // namespace

FidelityMeter::FidelityMeter(MotionTrace planned, double grid_hz, bool keep_executed_paths)
    : planned_(finished(std::move(planned))), grid_hz_(grid_hz), index_(planned_.paths()),
      executed_(kTraceTolerance, keep_executed_paths) {}

void FidelityMeter::add(const Sample& executed) {
    executed_.add(executed);
    if (!executed.pen_down || index_.empty()) return;
    const double d = index_.distance(executed.position, hint_);
    worst_ = std::max(worst_, d);
    sum2_ += d * d;
    ++count_;
}

Fidelity FidelityMeter::finish() {
    executed_.finish();
    Fidelity f;
    const MotionTrace& p = planned_;
    const MotionTrace& e = executed_;
    if (p.empty() || e.empty()) return f;
    f.planned_duration_s = p.end_time() - p.start_time();
    f.duration_s = e.end_time() - e.start_time();
    f.duration_ratio = f.planned_duration_s > 0.0 ? f.duration_s / f.planned_duration_s : 0.0;
    {
        SpeedTrace::Cursor vp(p.speed()), ve(e.speed());
        double num = 0.0, den = 0.0;
        for_grid(std::min(p.start_time(), e.start_time()), std::max(p.end_time(), e.end_time()), grid_hz_, [&](double t) {
            const double a = vp.at(t), b = ve.at(t);
            num += (b - a) * (b - a);
            den += a * a;
        });
        f.speed_error = den > 0.0 ? std::sqrt(num / den) : 0.0;
    }
    {
        const double k = f.duration_ratio > 0.0 ? f.duration_ratio : 1.0;
        SpeedTrace::Cursor vp(p.speed()), ve(e.speed());
        double num = 0.0, den = 0.0;
        for_grid(p.start_time(), p.end_time(), grid_hz_, [&](double t) {
            const double a = vp.at(t);
            const double b = k * ve.at(e.start_time() + k * (t - p.start_time()));
            num += (b - a) * (b - a);
            den += a * a;
        });
        f.shape_error = den > 0.0 ? std::sqrt(num / den) : 0.0;
    }
    fit_clock(f);
    f.path_deviation_mm = worst_;
    f.path_deviation_rms_mm = count_ > 0 ? std::sqrt(sum2_ / static_cast<double>(count_)) : 0.0;
    return f;
}

double FidelityMeter::clock_error(double offset, double scale, double grid_hz) const {
    const MotionTrace& p = planned_;
    const MotionTrace& e = executed_;
    SpeedTrace::Cursor vp(p.speed()), ve(e.speed());
    double num = 0.0, den = 0.0;
    for_grid(p.start_time(), p.end_time(), grid_hz, [&](double t) {
        const double a = vp.at(t);
        const double b = scale * ve.at(e.start_time() + offset + scale * (t - p.start_time()));
        num += (b - a) * (b - a);
        den += a * a;
    });
    return den > 0.0 ? std::sqrt(num / den) : 0.0;
}

void FidelityMeter::fit_clock(Fidelity& f) const {
    // Pattern search from the start-aligned, duration-scaled clock, on a coarse grid first (each
    // evaluation is a pass over the whole profile), then the result on the full grid.
    const double coarse = std::min(grid_hz_, 200.0);
    double offset = 0.0, scale = f.duration_ratio > 0.0 ? f.duration_ratio : 1.0;
    double best = clock_error(offset, scale, coarse);
    const double span = std::max(planned_.end_time() - planned_.start_time(), 1e-3);
    for (const double step : {0.05, 0.01, 0.002, 0.0005}) {
        const double step_scale = step / span;  // moves the clock's end as far as the offset step
        for (bool moved = true; moved;) {
            moved = false;
            for (const auto& [da, db] : {std::pair{step, 0.0}, {-step, 0.0}, {0.0, step_scale}, {0.0, -step_scale}}) {
                if (scale + db <= 0.0) continue;
                const double err = clock_error(offset + da, scale + db, coarse);
                if (err < best - 1e-12) {
                    best = err;
                    offset += da;
                    scale += db;
                    moved = true;
                }
            }
        }
    }
    f.clock_offset_s = offset;
    f.clock_scale = scale;
    f.shape_error_fitted = clock_error(offset, scale, grid_hz_);
}

Fidelity compare(const Trajectory& planned, const Trajectory& executed, double grid_hz) {
    MotionTrace p;
    for (const Sample& s : planned.samples) p.add(s);
    FidelityMeter meter(std::move(p), grid_hz);
    for (const Sample& s : executed.samples) meter.add(s);
    return meter.finish();
}

}  // namespace ductus::sim
