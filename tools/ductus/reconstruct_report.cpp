#include "reconstruct_report.hpp"

#include <cmath>
#include <cstdio>

#include "ductus/planner/trajectory.hpp"
#include "preview.hpp"

namespace ductus::cli {
namespace {

nlohmann::json number_or_null(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

}  // namespace

nlohmann::json reconstruction_summary(const ReconstructionResult& r) {
    nlohmann::json gestures = nlohmann::json::array();
    for (const GestureReconstruction& g : r.gestures) {
        gestures.push_back({{"snr_t_db", number_or_null(g.snr_t_db)}, {"iterations", g.iterations}, {"strokes", g.strokes},
                            {"key_point_rms", g.key_point_rms}, {"dot", g.dot}, {"max_deviation", g.max_deviation},
                            {"p99_deviation", g.p99_deviation}, {"added_strokes", g.added_strokes},
                            {"tolerance_met", g.tolerance_met}});
    }
    // Deviations are in the drawing's own units (millimetres for every reader that knows its scale).
    const bool asked = r.tolerance > 0.0;
    return {{"snr_t_db", number_or_null(r.snr_t_db)}, {"iterations", r.iterations}, {"max_iterations", r.max_iterations},
            {"strokes", r.strokes}, {"added_strokes", r.added_strokes}, {"gesture_count", r.plan.gestures.size()},
            {"input_deviation_mm", r.max_deviation}, {"input_deviation_p99_mm", r.p99_deviation},
            {"tolerance_mm", asked ? nlohmann::json(r.tolerance) : nlohmann::json(nullptr)},
            {"tolerance_met", asked ? nlohmann::json(r.tolerance_met) : nlohmann::json(nullptr)},
            {"gestures", std::move(gestures)}};
}

std::string reconstruction_line(const ReconstructionResult& r) {
    char line[320];
    std::snprintf(line, sizeof line,
                  "%zu gestures, %zu strokes, SNR_t %.1f dB, refinement <= %zu iterations per gesture (%zu in total), "
                  "deviation max %.4g p99 %.4g",
                  r.plan.gestures.size(), r.strokes, r.snr_t_db, r.max_iterations, r.iterations, r.max_deviation, r.p99_deviation);
    std::string out = line;
    if (r.tolerance > 0.0) {
        std::snprintf(line, sizeof line, ", tolerance %.4g %s (%zu strokes added)", r.tolerance, r.tolerance_met ? "met" : "NOT met",
                      r.added_strokes);
        out += line;
    }
    return out;
}

std::string reconstruction_preview(const Trace& input, const ReconstructionResult& result, const std::string& title) {
    const Trajectory trajectory = sample_plan(result.plan, 500.0);
    Preview preview = plan_preview(result.plan, trajectory, title);
    PathLayer drawn{"input", "#222222", {}, 2.5, false, 0.25};
    for (const TraceStroke& s : input.strokes) {
        std::vector<Vec2> line;
        for (const TracePoint& p : s.points) line.push_back(p.position);
        drawn.polylines.push_back(std::move(line));
    }
    preview.paths.insert(preview.paths.begin(), std::move(drawn));
    PointLayer keys{"key points", "#2ca02c", {}, 2.0, false};
    for (const GestureReconstruction& g : result.gestures) keys.points.insert(keys.points.end(), g.key_points.begin(), g.key_points.end());
    preview.points.push_back(std::move(keys));
    preview.notes.push_back(reconstruction_line(result));
    preview.notes.emplace_back("grey: input; colour: reconstruction (slow blue to fast red); dashed: virtual targets; green: key points");
    return render_svg(preview);
}

}  // namespace ductus::cli
