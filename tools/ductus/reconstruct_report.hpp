#pragma once
// Shared by reconstruct and text: the JSON summary and the SVG preview of a reconstruction.
#include <string>

#include <nlohmann/json.hpp>

#include "ductus/planner/reconstruct.hpp"
#include "ductus/planner/trace.hpp"

namespace ductus::cli {

/// {"snr_t_db", "iterations" (total), "max_iterations", "strokes" (total), "added_strokes",
/// "input_deviation_mm", "input_deviation_p99_mm" (in the drawing's units), "tolerance_mm",
/// "tolerance_met" (both null without a tolerance), "gestures": [{"snr_t_db", "iterations", "strokes",
/// "max_deviation", "p99_deviation", …}…]}; a single-point gesture's SNR is null.
nlohmann::json reconstruction_summary(const ReconstructionResult& result);

/// One line for people: "12 gestures, 48 strokes, SNR_t 31.2 dB, refinement ≤ 3 iterations (total 20)".
std::string reconstruction_line(const ReconstructionResult& result);

/// Input (grey), reconstruction coloured by speed, virtual targets, key points, speed plot.
std::string reconstruction_preview(const Trace& input, const ReconstructionResult& result, const std::string& title);

}  // namespace ductus::cli
