// Layout on the work area, the envelope guard and gesture ordering.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>

#include "ductus/motion/compile.hpp"
#include "ductus/motion/kinematics.hpp"
#include "ductus/planner/errors.hpp"

namespace ductus::motion {
namespace {

std::string describe(Vec2 p) {
    char buf[96];
    std::snprintf(buf, sizeof buf, "(%.3f, %.3f) mm", p.x, p.y);
    return buf;
}

std::string area_text(const WorkArea& w) {
    char buf[160];
    std::snprintf(buf, sizeof buf, "x %.1f…%.1f mm, y %.1f…%.1f mm", w.min.x, w.max.x, w.min.y, w.max.y);
    return buf;
}

}  // namespace

namespace {

/// Whole as one gesture: every sample pen down, in one segment.
bool single_run(const Trajectory& t) {
    if (t.samples.empty()) return false;
    const std::uint32_t segment = t.samples.front().segment;
    return std::all_of(t.samples.begin(), t.samples.end(), [&](const Sample& s) { return s.pen_down && s.segment == segment; });
}

/// Appends the pen-down runs of `input` (a new gesture wherever the segment changes or the pen comes
/// down again) to `out`, copying the samples; `count` numbers them.
void split_runs(const Trajectory& input, std::vector<PlacedGesture>& out, std::uint32_t& count) {
    // Count the runs first so each gesture's samples are allocated once.
    std::vector<std::size_t> sizes;
    {
        bool open_run = false;
        std::uint32_t seg = 0;
        for (const Sample& s : input.samples) {
            if (!s.pen_down) { open_run = false; continue; }
            if (!open_run || s.segment != seg) { sizes.push_back(0); seg = s.segment; open_run = true; }
            ++sizes.back();
        }
    }
    out.reserve(out.size() + sizes.size());
    bool open = false;
    std::uint32_t segment = 0;
    std::size_t run = 0;
    for (const Sample& s : input.samples) {
        if (!s.pen_down) {
            open = false;
            continue;
        }
        if (!open || s.segment != segment) {
            out.push_back({count++, {}});
            out.back().samples.reserve(sizes[run++]);
            segment = s.segment;
            open = true;
        }
        out.back().samples.push_back(s);
    }
}

/// Each gesture on its own clock and the whole placed on the work area, in place.
void place(LayoutResult& result, const MachineProfile& m, const LayoutOptions& o, bool clip) {
    std::vector<PlacedGesture>& out = result.gestures;
    const double angle = o.rotation_deg * std::numbers::pi / 180.0;
    Vec2 lo{std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity()};
    Vec2 hi = -lo;
    for (PlacedGesture& g : out) {
        const double t0 = g.samples.front().t;
        for (Sample& s : g.samples) {
            if (!std::isfinite(s.t) || !std::isfinite(s.position.x) || !std::isfinite(s.position.y))
                throw InputError("trajectory sample at t = " + std::to_string(s.t) + " is not finite");
            if (s.t < t0) throw InputError("trajectory times go backwards at t = " + std::to_string(s.t));
            s.t -= t0;
            const Vec2 p = angle != 0.0 ? rotate(s.position, angle) : s.position;
            lo = {std::min(lo.x, p.x), std::min(lo.y, p.y)};
            hi = {std::max(hi.x, p.x), std::max(hi.y, p.y)};
        }
    }
    if (out.empty()) return;
    result.placement = place_drawing(o.place_by.value_or(Box2{lo, hi}), m, o, o.slack_mm, clip);
    const Affine2& t = result.placement.to_machine;
    for (PlacedGesture& g : out)
        for (Sample& s : g.samples) {
            s.position = t.apply(s.position);
            s.velocity = t.apply_vector(s.velocity);
        }
}

}  // namespace

LayoutResult layout_placed(const Trajectory& input, const MachineProfile& m, const LayoutOptions& o, bool clip) {
    LayoutResult result;
    std::uint32_t count = 0;
    split_runs(input, result.gestures, count);
    place(result, m, o, clip);
    return result;
}

LayoutResult layout_placed(std::vector<Trajectory>&& runs, const MachineProfile& m, const LayoutOptions& o, bool clip) {
    LayoutResult result;
    std::uint32_t count = 0;
    for (Trajectory& run : runs) {
        if (single_run(run)) {
            result.gestures.push_back({count++, std::move(run.samples)});
        } else {
            split_runs(run, result.gestures, count);
            std::vector<Sample>().swap(run.samples);
        }
    }
    place(result, m, o, clip);
    return result;
}

std::vector<PlacedGesture> layout(const Trajectory& input, const MachineProfile& m, const LayoutOptions& o) {
    return layout_placed(input, m, o, true).gestures;  // placement only: refusing is the envelope guard's job
}

std::size_t guard_envelope(std::vector<PlacedGesture>& gestures, const MachineProfile& m, bool clip, double slack_mm) {
    const WorkArea& w = m.work_area;
    Joints q{};
    if (slack_mm > 0.0)
        for (PlacedGesture& g : gestures)
            for (Sample& s : g.samples)
                if (!w.contains(s.position) && w.contains(s.position, slack_mm))
                    s.position = {std::clamp(s.position.x, w.min.x, w.max.x), std::clamp(s.position.y, w.min.y, w.max.y)};
    auto inside = [&](Vec2 p) { return w.contains(p) && try_inverse(m.kinematics, p, q); };
    if (!clip) {
        for (std::size_t g = 0; g < gestures.size(); ++g)
            for (const Sample& s : gestures[g].samples) {
                if (inside(s.position)) continue;
                char when[64];
                std::snprintf(when, sizeof when, "%.4f s", s.t);
                const std::string where = "gesture " + std::to_string(gestures[g].source) + " at t = " + when +
                                          " (from the gesture's start) is at " + describe(s.position);
                const std::string why = !w.contains(s.position) ? "outside the work area " + area_text(w)
                                                                : "out of reach: " + unreachable_reason(m.kinematics, s.position);
                throw InputError(where + ", " + why + " of machine '" + m.name +
                                 "'; place it with --fit page (or --scale/--margin/--position), or drop what lies outside with --clip");
            }
        return 0;
    }
    std::size_t dropped = 0;
    std::vector<PlacedGesture> kept;
    for (PlacedGesture& g : gestures) {
        PlacedGesture piece{g.source, {}};
        auto flush = [&] {
            if (piece.samples.size() >= 2) {
                const double t0 = piece.samples.front().t;
                for (Sample& s : piece.samples) s.t -= t0;
                kept.push_back(std::move(piece));
            } else {
                dropped += piece.samples.size();
            }
            piece = PlacedGesture{g.source, {}};
        };
        for (const Sample& s : g.samples) {
            if (inside(s.position)) {
                piece.samples.push_back(s);
            } else {
                ++dropped;
                flush();
            }
        }
        flush();
    }
    gestures = std::move(kept);
    return dropped;
}

void order_gestures(std::vector<PlacedGesture>& gestures, Vec2 home) {
    // Greedy nearest neighbour on the start points; each gesture keeps its direction (its timing is directional).
    std::vector<PlacedGesture> ordered;
    ordered.reserve(gestures.size());
    std::vector<bool> used(gestures.size(), false);
    Vec2 at = home;
    for (std::size_t n = 0; n < gestures.size(); ++n) {
        std::size_t best = 0;
        double best_d = std::numeric_limits<double>::infinity();
        for (std::size_t i = 0; i < gestures.size(); ++i) {
            if (used[i]) continue;
            const double d = distance(at, gestures[i].samples.front().position);
            if (d < best_d) {
                best_d = d;
                best = i;
            }
        }
        used[best] = true;
        at = gestures[best].samples.back().position;
        ordered.push_back(std::move(gestures[best]));
    }
    gestures = std::move(ordered);
}

std::size_t section_of(const std::vector<Section>& sections, std::uint32_t gesture) {
    // Sections are in drawing order: the last one that starts at or before the gesture.
    const auto it = std::upper_bound(sections.begin(), sections.end(), gesture,
                                     [](std::uint32_t g, const Section& s) { return g < s.first_gesture; });
    return it == sections.begin() ? 0 : static_cast<std::size_t>(it - sections.begin() - 1);
}

std::size_t pen_down_runs(const Trajectory& t) {
    std::size_t n = 0;
    bool open = false;
    std::uint32_t segment = 0;
    for (const Sample& s : t.samples) {
        if (!s.pen_down) {
            open = false;
            continue;
        }
        if (!open || s.segment != segment) ++n;
        open = true;
        segment = s.segment;
    }
    return n;
}

TimeScaleMode parse_time_scale(std::string_view s) {
    if (s == "per-gesture" || s == "gesture") return TimeScaleMode::per_gesture;
    if (s == "global") return TimeScaleMode::global;
    throw InputError("--time-scale must be per-gesture or global, got '" + std::string(s) + "'");
}

Fit parse_fit(std::string_view s) {
    if (s == "none" || s == "as-drawn") return Fit::none;
    if (s == "page") return Fit::page;
    throw InputError("--fit must be none (as drawn) or page, got '" + std::string(s) + "'");
}

OutputFormat parse_format(std::string_view s) {
    if (s == "gcode") return OutputFormat::gcode;
    if (s == "ebb") return OutputFormat::ebb;
    if (s == "setpoints") return OutputFormat::setpoints;
    throw InputError("--format must be gcode, ebb or setpoints, got '" + std::string(s) + "'");
}

OutputFormat native_format(const MachineProfile& m) {
    switch (m.dialect) {
        case Dialect::grbl:
        case Dialect::marlin: return OutputFormat::gcode;
        case Dialect::ebb: return OutputFormat::ebb;
        case Dialect::setpoints: return OutputFormat::setpoints;
    }
    return OutputFormat::gcode;
}

}  // namespace ductus::motion
