// ductus reconstruct IN -o PLAN.json [--svg PREVIEW.svg] [--json] [--tolerance D]: a drawing becomes a ΣΛ plan.
#include <iostream>
#include <memory>

#include "command.hpp"
#include "ductus/planner/plan_json.hpp"
#include "ductus/planner/reconstruct.hpp"
#include "inputs.hpp"
#include "io.hpp"
#include "reconstruct_report.hpp"

namespace ductus::cli {
namespace {

struct ReconstructCliOptions {
    std::string input;
    std::string output;
    std::string svg;
    bool json = false;
    ReconstructOptions params;
};

void run_reconstruct(const ReconstructCliOptions& o) {
    const TraceInput in = load_trace_input(o.input);
    const ReconstructionResult result = reconstruct(in.trace, o.params);
    // Everything is computed before anything is written, so a failure leaves no file behind.
    const std::string plan_text = serialize_plan(result.plan);
    const std::string preview = o.svg.empty() ? std::string{} : reconstruction_preview(in.trace, result, in.source);
    write_output(o.output, plan_text);
    if (!o.svg.empty()) write_output(o.svg, preview);
    // Plan on stdout: the summary goes to stderr so the plan stays parseable.
    std::ostream& summary = o.output == "-" || o.svg == "-" ? std::cerr : std::cout;
    if (o.json) {
        summary << reconstruction_summary(result).dump() << "\n";
    } else {
        std::cerr << in.source << ": " << reconstruction_line(result) << "\n";
    }
}

void setup_reconstruct(CLI::App& root) {
    auto opts = std::make_shared<ReconstructCliOptions>();
    ReconstructOptions& p = opts->params;
    CLI::App* cmd = root.add_subcommand(
        "reconstruct",
        "Turn a drawing (GML, 000000book JSON, SVG, CSV, or a plan) into a Sigma-Lognormal plan: one gesture per "
        "stroke, in the input's coordinates. Prints SNR_t and refinement iterations. See docs/reconstruction.md");
    cmd->add_option("input", opts->input, "Drawing or plan ('-' for stdin)")->required();
    cmd->add_option("-o,--output", opts->output, "Plan JSON to write ('-' for stdout)")->required();
    cmd->add_option("--svg", opts->svg, "Also write a preview: input, reconstruction, targets, key points");
    cmd->add_flag("--json", opts->json, "Print {snr_t_db, iterations, strokes, input_deviation_mm, tolerance_met, gestures:[…]} on stdout");
    cmd->add_option("--samples-per-diagonal", p.samples_per_diagonal, "Resampling density per stroke bounding-box diagonal")
        ->capture_default_str()->check(CLI::PositiveNumber);
    cmd->add_option("--spacing", p.spacing, "Absolute resampling spacing in input units (0: from the bounding box)")
        ->capture_default_str()->check(CLI::NonNegativeNumber);
    cmd->add_option("--hann-window", p.hann_window, "Hann window for the sharpness signal, samples")->capture_default_str()
        ->check(CLI::Range(1, 100000));
    cmd->add_option("--dt-min", p.dt_min, "Δt of the smoothest junction")->capture_default_str()->check(CLI::NonNegativeNumber);
    cmd->add_option("--dt-max", p.dt_max, "Δt of the sharpest corner")->capture_default_str()->check(CLI::NonNegativeNumber);
    cmd->add_option("--em-iterations", p.em_iterations, "EM rounds of the sharpness mixture")->capture_default_str();
    cmd->add_option("--refine-iterations", p.refine_iterations, "Cap on target refinement rounds")->capture_default_str();
    cmd->add_option("--refine-mse", p.refine_mse, "Stop refining below this key-point MSE / diagonal²")->capture_default_str()
        ->check(CLI::PositiveNumber);
    cmd->add_option("--max-arc-deviation", p.max_arc_deviation, "Split a segment whose arc misses its samples by more (× diagonal)")
        ->capture_default_str()->check(CLI::PositiveNumber);
    cmd->add_option("--tolerance", p.tolerance,
                    "Refine until the plotted path stays within this distance of the drawing, both ways, in the "
                    "drawing's own units (0: no refinement; the deviation is reported either way)")
        ->capture_default_str()->check(CLI::NonNegativeNumber);
    cmd->add_option("--T", p.T, "Duration of every stroke, s")->capture_default_str()->check(CLI::PositiveNumber);
    cmd->add_option("--Ac", p.Ac, "Asymmetry of every stroke, (0, 1)")->capture_default_str();
    cmd->callback([opts] { run_reconstruct(*opts); });
}

const CommandRegistration registration{30, &setup_reconstruct};

}  // namespace
}  // namespace ductus::cli
