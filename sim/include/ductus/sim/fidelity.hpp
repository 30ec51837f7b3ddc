#pragma once
// Fidelity of executed against planned motion (DESIGN §6), accumulated as the samples stream by.
// A dry run sees 1 kHz samples for hours of motion; holding them (and resampling them on a common
// grid) took memory in proportion to the duration. Here each side is reduced on arrival to the
// samples that linear interpolation needs, within a tolerance far below what the measures resolve:
// a speed profile and pen-down paths whose size follows the program's commands, not its duration.
#include <cstddef>
#include <cstdint>
#include <deque>
#include <span>
#include <unordered_map>
#include <vector>

#include "ductus/planner/trajectory.hpp"
#include "ductus/planner/vec2.hpp"

namespace ductus::sim {

struct Fidelity {
    double duration_s = 0.0;          ///< executed, from the first command received to the last motion or dwell
    double planned_duration_s = 0.0;
    double duration_ratio = 0.0;      ///< executed / planned
    double speed_error = 0.0;         ///< ‖v_exec − v_plan‖₂ / ‖v_plan‖₂ on a common grid
    double shape_error = 0.0;         ///< the same with v_exec time-scaled by the duration ratio
    /// The same on ONE clock fitted to the plan: t_exec = start + clock_offset_s + clock_scale·t
    /// minimising the error (what a measurement of a real machine against the plan can do).
    double shape_error_fitted = 0.0;
    double clock_offset_s = 0.0;
    double clock_scale = 1.0;
    double path_deviation_mm = 0.0;   ///< largest distance of an executed pen-down point from the planned pen-down path
    double path_deviation_rms_mm = 0.0;
};

/// Tolerance of the reductions: mm/s for speeds, mm for paths.
inline constexpr double kTraceTolerance = 1e-6;

struct SpeedVertex {
    double t = 0.0;
    double v = 0.0;  ///< path speed
};

/// A speed profile v(t) through its samples, linear between them and 0 outside, kept as the
/// samples where the profile bends: every dropped sample is within the tolerance of the line
/// through the kept ones (swing-door compression), so v(t) is reproduced within it everywhere.
class SpeedTrace {
public:
    explicit SpeedTrace(double tolerance = kTraceTolerance) : tol_(tolerance) {}
    /// Next sample, in time order.
    void add(double t, double v, bool pen);
    /// Keeps the last sample; call once after the last add().
    void finish();
    /// A deque: no reallocation doubling the memory of a long trace while it grows.
    [[nodiscard]] const std::deque<SpeedVertex>& vertices() const { return vertices_; }
    [[nodiscard]] std::size_t samples() const { return samples_; }
    /// Pen down at vertex i (kept apart: a pen flag per vertex would cost a third more).
    [[nodiscard]] bool pen(std::size_t i) const;

    /// v(t) for non-decreasing t (as the samples' own linear interpolation: 0 outside them).
    class Cursor {
    public:
        explicit Cursor(const SpeedTrace& trace) : v_(trace.vertices()) {}
        double at(double t);

    private:
        const std::deque<SpeedVertex>& v_;
        std::size_t i_ = 0;
    };

private:
    void keep_pending();

    double tol_;
    void push(const SpeedVertex& v, bool pen);

    std::deque<SpeedVertex> vertices_;
    bool first_pen_ = false, last_pen_ = false;  ///< pen at the first and the last vertex
    std::vector<std::size_t> pen_changes_;        ///< vertices whose pen differs from the one before
    SpeedVertex pending_;      ///< last sample, not yet known to be needed
    bool pending_pen_ = false;
    bool has_pending_ = false;
    double lo_ = 0.0, hi_ = 0.0;  ///< slopes from the last vertex that keep every dropped sample within tol_
    std::size_t samples_ = 0;
};

/// Pen-down paths as polylines through a subset of their samples: every dropped sample lies
/// within the tolerance of the kept polyline (a cone of directions from the last kept point).
class PathTrace {
public:
    explicit PathTrace(double tolerance = kTraceTolerance) : tol_(tolerance) {}
    /// Next pen-down point; `starts_run`: the first of a new run (the pen just went down, or a new segment).
    void add(Vec2 p, bool starts_run);
    /// Keeps the last point of the current run; call after the last add().
    void finish();
    [[nodiscard]] std::size_t runs() const { return starts_.size(); }
    /// Points of run i.
    [[nodiscard]] std::span<const Vec2> run(std::size_t i) const;
    [[nodiscard]] std::size_t points() const { return points_.size(); }
    [[nodiscard]] std::span<const Vec2> all_points() const { return points_; }
    [[nodiscard]] std::span<const std::size_t> run_starts() const { return starts_; }
    [[nodiscard]] std::vector<std::vector<Vec2>> polylines() const;

private:
    void keep_pending();

    double tol_;
    std::vector<Vec2> points_;
    std::vector<std::size_t> starts_;  ///< first point of each run
    Vec2 pending_;
    bool has_pending_ = false;
    bool cone_ = false;                ///< a dropped point constrains the direction (else any goes)
    double ref_ = 0.0, lo_ = 0.0, hi_ = 0.0;  ///< allowed directions, relative to ref_ (radians)
    double reach_ = 0.0;               ///< farthest dropped point from the last kept one
};

/// A trajectory reduced as it streams: speed profile, pen-down paths, first and last time.
/// Pen-down samples continue a path when the previous sample was down in the same segment
/// (as Trajectory's segments do).
class MotionTrace {
public:
    /// `keep_paths` false: the speed profile only (paths() stays empty).
    explicit MotionTrace(double tolerance = kTraceTolerance, bool keep_paths = true)
        : speed_(tolerance), paths_(tolerance), keep_paths_(keep_paths) {}
    void add(const Sample& s);
    void finish();
    [[nodiscard]] bool empty() const { return speed_.samples() == 0; }
    [[nodiscard]] double start_time() const { return start_; }
    [[nodiscard]] double end_time() const { return end_; }
    [[nodiscard]] const SpeedTrace& speed() const { return speed_; }
    [[nodiscard]] const PathTrace& paths() const { return paths_; }

private:
    SpeedTrace speed_;
    PathTrace paths_;
    double start_ = 0.0, end_ = 0.0;
    bool keep_paths_ = true;
    bool prev_pen_ = false;
    std::uint32_t prev_segment_ = 0;
};

/// Distance to the nearest segment of a set of paths, through a uniform grid of 0.5 mm cells
/// holding the segments that cross them: a point looks in its cell, then in rings of cells around
/// it until none farther out could hold a nearer segment (every segment beyond 2 mm away);
/// exact, as the nearest point of a segment lies in a cell the segment crosses.
class PathIndex {
public:
    /// Refers to the paths' points (which must outlive it, and may be moved: their storage stays).
    explicit PathIndex(const PathTrace& paths);
    [[nodiscard]] bool empty() const { return segs_.empty(); }
    static constexpr std::uint32_t kNoSegment = 0xffffffffU;
    /// `hint`: a segment likely near p (the previous point's nearest, or kNoSegment), set to p's nearest.
    [[nodiscard]] double distance(Vec2 p, std::uint32_t& hint) const;

private:
    [[nodiscard]] double distance_to(Vec2 p, std::uint32_t k) const;

    std::span<const Vec2> pts_;
    std::vector<std::uint32_t> segs_;  ///< segment k runs from pts_[k] to pts_[k + 1]
    std::unordered_map<long long, std::vector<std::uint32_t>> grid_;
};

/// Fidelity of executed samples, fed one by one on the program clock, against a plan reduced
/// beforehand (the path deviation of each pen-down sample is taken on arrival; the speed errors,
/// which need the executed duration, from the two speed traces at the end).
class FidelityMeter {
public:
    /// `keep_executed_paths`: also reduce the executed pen-down paths (for a preview).
    FidelityMeter(MotionTrace planned, double grid_hz, bool keep_executed_paths = true);
    void add(const Sample& executed);
    /// Finishes the executed trace and computes the measures.
    Fidelity finish();
    [[nodiscard]] const MotionTrace& planned() const { return planned_; }
    [[nodiscard]] const MotionTrace& executed() const { return executed_; }
    /// Moves the traces out (after finish()).
    MotionTrace take_planned() { return std::move(planned_); }
    MotionTrace take_executed() { return std::move(executed_); }

private:
    /// Shape error with the executed clock start + offset + scale·t.
    [[nodiscard]] double clock_error(double offset, double scale, double grid_hz) const;
    void fit_clock(Fidelity& f) const;

    MotionTrace planned_;
    double grid_hz_;
    PathIndex index_;
    MotionTrace executed_;
    double worst_ = 0.0, sum2_ = 0.0;
    std::size_t count_ = 0;
    std::uint32_t hint_ = PathIndex::kNoSegment;  ///< nearest planned segment of the previous pen-down point
};

/// Fidelity of `executed` against `planned` (both on the program clock, machine mm).
Fidelity compare(const Trajectory& planned, const Trajectory& executed, double grid_hz);

}  // namespace ductus::sim
