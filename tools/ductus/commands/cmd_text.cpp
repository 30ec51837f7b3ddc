// ductus text "words" --font F --size MM -o PLAN.json: Hershey text laid out in millimetres, reconstructed.
#include <iostream>
#include <memory>

#include "command.hpp"
#include "ductus/planner/drawing_io.hpp"
#include "ductus/planner/errors.hpp"
#include "ductus/planner/hershey.hpp"
#include "ductus/planner/plan_json.hpp"
#include "ductus/planner/reconstruct.hpp"
#include "io.hpp"
#include "reconstruct_report.hpp"

namespace ductus::cli {
namespace {

struct TextCliOptions {
    std::string text;
    std::string output;
    std::string svg;
    bool json = false;
    HersheyOptions layout;
};

/// The glyphs' own polylines as an SVG page that just holds them, for exact-geometry plots.
void write_text_svg(const TextCliOptions& o, Trace trace) {
    const auto b = trace_bounds(trace);
    if (b)
        for (TraceStroke& s : trace.strokes)
            for (TracePoint& p : s.points) p.position -= b->min;
    write_output(o.output, write_trace_svg(trace));
    if (o.json) {
        std::ostream& summary = o.output == "-" ? std::cerr : std::cout;
        summary << nlohmann::json{{"font", o.layout.font},
                                  {"size_mm", o.layout.size_mm},
                                  {"strokes", trace.strokes.size()},
                                  {"points", point_count(trace)},
                                  {"width_mm", b ? b->width() : 0.0},
                                  {"height_mm", b ? b->height() : 0.0}}
                       .dump()
                << "\n";
    }
}

void run_text(const TextCliOptions& o) {
    const Trace trace = hershey_text(o.text, o.layout);
    if (extension_of(o.output) == "svg") {
        if (!o.svg.empty()) throw InputError("--svg previews a plan; with -o FILE.svg the output is the drawing itself");
        write_text_svg(o, trace);
        return;
    }
    const ReconstructionResult result = reconstruct(trace);
    const std::string plan_text = serialize_plan(result.plan);
    const std::string preview = o.svg.empty() ? std::string{} : reconstruction_preview(trace, result, "\"" + o.text + "\" in " + o.layout.font);
    write_output(o.output, plan_text);
    if (!o.svg.empty()) write_output(o.svg, preview);
    std::ostream& summary = o.output == "-" || o.svg == "-" ? std::cerr : std::cout;
    if (o.json) {
        nlohmann::json doc = reconstruction_summary(result);
        doc["font"] = o.layout.font;
        doc["size_mm"] = o.layout.size_mm;
        summary << doc.dump() << "\n";
    } else {
        std::cerr << o.layout.font << ": " << reconstruction_line(result) << "\n";
    }
}

void setup_text(CLI::App& root) {
    auto opts = std::make_shared<TextCliOptions>();
    std::string fonts;
    CLI::App* cmd = root.add_subcommand(
        "text", "Hershey text as a Sigma-Lognormal plan in millimetres (baseline at y = 0, y up). Fonts: any .jhf in " +
                    hershey_font_dir() + " by name (e.g. futural, scripts, gothiceng), or a path to a .jhf file");
    cmd->add_option("text", opts->text, "The words to write; \\n in the argument is not special, use a real newline")->required();
    cmd->add_option("-o,--output", opts->output,
                    "Plan JSON to write ('-' for stdout); FILE.svg writes the glyphs' own strokes on a page that holds them, "
                    "for plotting with exact geometry")
        ->required();
    cmd->add_option("--font", opts->layout.font, "Font name or .jhf path")->capture_default_str();
    cmd->add_option("--size", opts->layout.size_mm, "Cap height in millimetres")->capture_default_str()->check(CLI::Range(1e-3, 1e5));
    cmd->add_option("--letter-spacing", opts->layout.letter_spacing_mm, "Extra space after each character, mm")->capture_default_str();
    cmd->add_option("--line-spacing", opts->layout.line_spacing, "Baseline distance in cap heights")->capture_default_str()
        ->check(CLI::PositiveNumber);
    cmd->add_option("--svg", opts->svg, "Also write a preview: text, reconstruction, targets, key points");
    cmd->add_flag("--json", opts->json, "Print {snr_t_db, iterations, strokes, gestures:[…]} on stdout");
    cmd->callback([opts] { run_text(*opts); });
}

const CommandRegistration registration{35, &setup_text};

}  // namespace
}  // namespace ductus::cli
