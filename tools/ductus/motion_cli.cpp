#include "motion_cli.hpp"

#include <cstdio>
#include <iostream>

#include "ductus/planner/drawing_io.hpp"
#include "ductus/planner/errors.hpp"
#include "ductus/planner/path_optimise.hpp"
#include "ductus/planner/path_order.hpp"
#include "ductus/planner/path_timing.hpp"
#include "ductus/planner/plan_json.hpp"
#include "ductus/planner/reconstruct.hpp"
#include "ductus/planner/trajectory_io.hpp"
#include "inputs.hpp"
#include "io.hpp"

namespace ductus::cli {
namespace {

std::vector<motion::Polyline> trace_polylines(const Trace& trace) {
    std::vector<motion::Polyline> out;
    out.reserve(trace.strokes.size());
    for (const TraceStroke& s : trace.strokes) {
        motion::Polyline l;
        l.reserve(s.points.size());
        for (const TracePoint& p : s.points) l.push_back(p.position);
        out.push_back(std::move(l));
    }
    return out;
}

std::vector<motion::Polyline> trajectory_polylines(const Trajectory& t) {
    std::vector<motion::Polyline> out;
    bool open = false;
    std::uint32_t segment = 0;
    for (const Sample& s : t.samples) {
        if (!s.pen_down) {
            open = false;
            continue;
        }
        if (!open || s.segment != segment) out.emplace_back();
        open = true;
        segment = s.segment;
        out.back().push_back(s.position);
    }
    return out;
}

bool has_times(const Trace& trace) {
    for (const TraceStroke& s : trace.strokes)
        for (const TracePoint& p : s.points)
            if (p.has_time()) return true;
    return false;
}

Vec2 parse_position(const std::string& text) {
    const auto comma = text.find(',');
    try {
        if (comma != std::string::npos) {
            std::size_t ux = 0, uy = 0;
            const std::string xs = text.substr(0, comma), ys = text.substr(comma + 1);
            const double x = std::stod(xs, &ux), y = std::stod(ys, &uy);
            if (ux == xs.size() && uy == ys.size() && std::isfinite(x) && std::isfinite(y)) return {x, y};
        }
    } catch (const std::exception&) {
        // the message below
    }
    throw InputError("--position: expected X,Y in mm from the paper's top-left corner, got '" + text + "'");
}

/// How fast the bells of an exact-geometry path may go on this machine, in mm: 80 % of the pen's
/// own speed limit where the machine has one (axicli's, on an AxiDraw), else of the slowest
/// actuator's (a bell averages about half its peak: near axicli's default pen-down speed), the same
/// for acceleration, the actuators' jerk (the time scale then fits whatever remains), and the
/// junction deviation for the corners (the driver's own cornering where the profile gives one).
PathTimingOptions machine_path_timing(const motion::MachineProfile& m, double speed) {
    PathTimingOptions t;
    const bool rotary = m.actuators[0].unit == "rad";
    double v = rotary ? m.travel.velocity : std::min(m.actuators[0].velocity, m.actuators[1].velocity);
    double a = rotary ? m.travel.acceleration : std::min(m.actuators[0].acceleration, m.actuators[1].acceleration);
    if (m.pen_path.velocity > 0.0) v = std::min(v, m.pen_path.velocity);
    if (m.pen_path.acceleration > 0.0) a = std::min(a, m.pen_path.acceleration);
    t.peak_speed = speed > 0.0 ? speed : 0.8 * v;
    t.acceleration = a;
    t.jerk = rotary ? 0.0 : std::min(m.actuators[0].jerk, m.actuators[1].jerk);
    t.junction_deviation = m.pen_path.junction_deviation > 0.0 ? m.pen_path.junction_deviation : m.gcode.junction_deviation;
    return t;
}

}  // namespace

Trajectory load_timed_input(const std::string& path, double rate_hz) {
    // A trajectory CSV (as `ductus sample` writes it) is recognised by its header and used as-is;
    // any other CSV is a drawing for load_plan_input. Stdin goes to load_plan_input (read once).
    if (path != "-" && extension_of(path) == "csv") {
        const std::string text = read_input(path);
        if (text.rfind("t,x,y,pen", 0) == 0) return trajectory_from_csv(text, path);
    }
    return sample_plan(load_plan_input(path), rate_hz);
}

motion::CompileOptions LayoutFlags::options(const std::optional<PageSize>& document) const {
    motion::CompileOptions o;
    motion::LayoutOptions& l = o.layout;
    l.document = document;
    l.fit = fit == "auto" ? (document ? motion::Fit::none : motion::Fit::page) : motion::parse_fit(fit);
    l.margin_mm = margin;
    if (scale < 0.0 || !std::isfinite(scale)) throw InputError("--scale must be positive");
    if (scale > 0.0 && l.fit != motion::Fit::page) throw InputError("--scale needs --fit page (as drawn is 1 mm per mm)");
    l.scale = scale;
    l.rotation_deg = rotate;
    l.reorder = order;
    if (!page.empty()) l.paper = motion::parse_paper(page);
    if (landscape && portrait) throw InputError("--landscape and --portrait exclude each other");
    l.orientation = landscape ? motion::Orientation::landscape : portrait ? motion::Orientation::portrait : motion::Orientation::as_given;
    if (!align.empty()) l.align = motion::parse_alignment(align);
    if (!position.empty()) l.position = parse_position(position);
    if (l.align && l.position) throw InputError("--align and --position exclude each other");
    l.auto_rotate = !no_rotate;
    o.clip = clip;
    o.time_scale = motion::parse_time_scale(time_scale);
    return o;
}

void add_layout_flags(CLI::App* cmd, LayoutFlags& f) {
    cmd->add_option("--fit", f.fit,
                    "none: as drawn (the drawing's own size and place on its page); page: scaled to fit the paper inside the "
                    "margins; auto: as drawn for drawings with a physical page (SVG), page for the rest (GML, plans, text)")
        ->capture_default_str()
        ->check(CLI::IsMember({"auto", "none", "as-drawn", "page"}));
    cmd->add_option("--page", f.page,
                    "Paper: a0…a6, b4…b6, letter, legal, tabloid, ledger or WxH[mm|cm|in] (default: the drawing's own page, else "
                    "the work area); its top-left corner lies at the machine's page origin");
    cmd->add_flag("--landscape", f.landscape, "Turn the paper so it is wider than tall");
    cmd->add_flag("--portrait", f.portrait, "Turn the paper so it is taller than wide");
    cmd->add_option("--align", f.align, "Move the drawing (never scaled) inside the margins: centre, top-left, bottom-right, …");
    cmd->add_option("--position", f.position, "Put the drawing's top-left corner at X,Y mm from the paper's top-left");
    cmd->add_option("--margin", f.margin, "Margin inside the paper with --fit page and --align, mm")
        ->capture_default_str()
        ->check(CLI::NonNegativeNumber);
    cmd->add_option("--scale", f.scale, "With --fit page: this scale (mm per input unit) instead of the largest that fits");
    cmd->add_option("--rotate", f.rotate, "Rotate the drawing counter-clockwise by this many degrees first");
    cmd->add_flag("--no-auto-rotate", f.no_rotate, "Refuse a page that fits the machine only turned 90° instead of turning it");
    cmd->add_flag("--order", f.order,
                  "Reorder to shorten pen-up travel, nearest first: exact geometry may reverse paths (their timing is given "
                  "afterwards) and joins those that then meet; ΣΛ gestures keep their direction");
    cmd->add_flag("--clip", f.clip, "Drop what lies outside the work area instead of refusing the drawing");
    cmd->add_option("--time-scale", f.time_scale,
                    "per-gesture: each gesture slowed only as far as its own limits need (its speed profile keeps its shape); "
                    "global: one time scale for the whole drawing (one clock, as for an animation)")
        ->capture_default_str()
        ->check(CLI::IsMember({"per-gesture", "global"}));
}

void add_geometry_flags(CLI::App* cmd, GeometryFlags& f) {
    cmd->add_option("--geometry", f.geometry,
                    "exact: the input's own path, only the timing ΣΛ (speed bells between corners); sigma: the drawing "
                    "reconstructed as ΣΛ strokes; auto: exact for drawings without timing (SVG, CSV without times), sigma "
                    "for traces and plans (GML, 000000book, tablets)")
        ->capture_default_str()
        ->check(CLI::IsMember({"auto", "exact", "sigma"}));
    cmd->add_option("--tolerance", f.tolerance, "Largest distance of the plotted path from the input, mm at plotted size")
        ->capture_default_str()
        ->check(CLI::PositiveNumber);
    cmd->add_option("--speed", f.speed, "Exact geometry: peak pen-down speed of the speed bells, mm/s (default: 80 % of the machine's limit)")
        ->check(CLI::PositiveNumber);
    cmd->add_option("--timing", f.timing,
                    "Exact geometry: bell (ΣΛ speed bells between corners, the default) or constant (cruise at --speed with "
                    "acceleration ramps and junction speeds, as axicli and GRBL plan; default speed 25 % of the machine's)")
        ->capture_default_str()
        ->check(CLI::IsMember({"bell", "constant"}));
    cmd->add_option("--bell-asymmetry", f.bell_asymmetry,
                    "Exact geometry: the speed bells' lognormal asymmetry Ac (0.0001–0.9); near-symmetric bells are the quickest "
                    "within the machine's acceleration, the paper's strokes use 0.1 (a steep rise and a long tail)")
        ->capture_default_str()
        ->check(CLI::Range(0.0001, 0.9));
    cmd->add_option("--travel-speed", f.travel_speed, "Pen-up speed, mm/s (default: the machine profile's travel velocity)")
        ->check(CLI::PositiveNumber);
    cmd->add_option("--accel", f.accel_percent, "Accelerations as a percentage of the machine's (pen down and up)")
        ->capture_default_str()
        ->check(CLI::Range(1.0, 100.0));
    cmd->add_option("--pen-up", f.pen_up, "Pen-up height: % on EBB machines (axicli's 0–100 scale), else the profile's unit (servo S, Z mm)")
        ->check(CLI::NonNegativeNumber);
    cmd->add_option("--pen-down", f.pen_down, "Pen-down height, likewise")->check(CLI::NonNegativeNumber);
    cmd->add_flag("--no-join", f.no_join,
                  "Exact geometry: lift the pen between every two paths of the file, even where one continues the other");
    cmd->add_flag("--strict", f.strict, "Treat warnings (content not drawn, tolerance missed) as errors: exit 2, no output");
    LayerFlags& l = f.paths;
    cmd->add_option("--layer", l.layers,
                    "Plot only this layer (name, or AxiDraw layer number: the name's leading integer); repeatable. Layers keep "
                    "their place on the page");
    cmd->add_option("--layer-order", l.layer_order, "document: as in the file; number: by layer number")
        ->capture_default_str()
        ->check(CLI::IsMember({"document", "number"}));
    cmd->add_option("--group-by", l.group_by,
                    "What makes a layer (one pen each): layer (Inkscape layers), colour (stroke colour) or none")
        ->capture_default_str()
        ->check(CLI::IsMember({"layer", "colour", "color", "none"}));
    cmd->add_option("--pens", l.pens,
                    "Pen table JSON ({\"pens\": [{\"name\", \"colour\", \"width_mm\", \"speed_mm_s\", \"down_percent\", \"layers\"}]}); "
                    "default: the machine profile's pen_change.pens, else a pen per layer colour");
    cmd->add_option("--copies", l.copies, "Plot the drawing this many times, pausing for a new sheet between copies")
        ->capture_default_str()
        ->check(CLI::Range(1, 1000));
    cmd->add_option("--copy-delay", l.copy_delay, "Wait this many seconds between copies instead of pausing")->check(CLI::NonNegativeNumber);
    cmd->add_flag("--no-optimise,--no-optimize", [&l](std::int64_t) { l.optimise = false; },
                  "Exact geometry: keep the file's path order and direction (paths that continue one another are still joined)");
    cmd->add_option("--merge-tolerance", l.merge_tolerance,
                    "Exact geometry: join paths whose ends lie this close, mm at plotted size (reversing where needed)")
        ->capture_default_str()
        ->check(CLI::PositiveNumber);
    cmd->add_option("--min-length", l.min_length, "Exact geometry: drop paths shorter than this, mm at plotted size")
        ->check(CLI::NonNegativeNumber);
}

namespace {

/// What the user should know about the layers: documentation layers skipped, several colours in one layer.
void layer_notes(const Trace& whole, const Trace& selected, GroupBy group_by, std::vector<std::string>& notes) {
    std::string docs;
    for (const LayerInfo& l : whole.layers)
        if (l.documentation) docs += (docs.empty() ? "'" : ", '") + l.name + "'";
    if (!docs.empty()) notes.push_back("documentation layer(s) " + docs + " not plotted (AxiDraw's '%' convention)");
    if (group_by == GroupBy::layer && selected.layers.size() <= 1 && !selected.layers.empty() && selected.layers.front().colours > 1)
        notes.push_back(std::to_string(selected.layers.front().colours) +
                        " stroke colours in one layer, drawn with one pen: --group-by colour draws each colour with a pen of its own");
}

}  // namespace

PreparedInput prepare_input(const std::string& path, const motion::MachineProfile& m, const LayoutFlags& layout,
                            const GeometryFlags& geometry, double rate_hz, const StageProgress& progress) {
    auto report = [&](double f, std::string_view stage) {
        if (progress) progress(f, stage);
    };
    report(0.0, "reading");
    PreparedInput in;
    const std::string text = read_input(path);
    const std::string source = path == "-" ? "<stdin>" : path;
    if (path != "-" && extension_of(path) == "csv" && text.rfind("t,x,y,pen", 0) == 0) {
        in.runs.push_back(trajectory_from_csv(text, path));
        in.reference = trajectory_polylines(in.runs.front());
        in.geometry = "timed";
        in.options = layout.options();
        in.options.layout.slack_mm = geometry.tolerance;
        return in;
    }
    const DrawingFormat format = detect_drawing_format(path == "-" ? std::string_view{} : std::string_view{path}, text);
    if (format == DrawingFormat::PlanJson) {
        if (geometry.geometry == "exact") throw InputError(source + ": --geometry exact needs a drawing; a plan is ΣΛ strokes already");
        const Plan plan = parse_plan(text, source);
        in.runs.push_back(sample_plan(plan, rate_hz));
        // The plan's own path is its continuous ΣΛ curve: sampled ten times finer as the reference.
        in.reference = trajectory_polylines(sample_plan(plan, std::max(10.0 * rate_hz, 10000.0)));
        in.geometry = "sigma";
        in.options = layout.options();
        return in;
    }
    DrawingReadOptions ro;
    ro.svg_tolerance_mm = std::min(ro.svg_tolerance_mm, 0.25 * geometry.tolerance);
    ro.group_by = parse_group_by(geometry.paths.group_by);
    Trace whole = read_drawing(text, source, format, ro);
    for (const DrawingWarning& w : whole.warnings) {
        in.warnings.push_back(source + ": " + w.message);
        in.not_drawn.emplace_back(w.kind, w.count);
    }
    in.options = layout.options(whole.page);
    const bool exact = geometry.geometry == "exact" || (geometry.geometry == "auto" && !has_times(whole) &&
                                                         format != DrawingFormat::Gml && format != DrawingFormat::Json000000book);
    in.geometry = exact ? "exact" : "sigma";
    in.options.layout.slack_mm = geometry.tolerance;
    // Speeds and tolerances are in plotted millimetres: find the placement's scale first, from the
    // whole drawing, so that a selection of layers keeps its place on the page.
    const auto bounds = [&] {
        std::vector<Vec2> points;
        for (const TraceStroke& s : whole.strokes)
            for (const TracePoint& p : s.points) points.push_back(p.position);
        return motion::rotated_bounds(points, in.options.layout.rotation_deg);
    }();
    double scale = 1.0;
    motion::Placement placement;
    if (bounds) {
        placement = motion::place_drawing(*bounds, m, in.options.layout, geometry.tolerance, true);
        scale = placement.scale;
        in.options.layout.place_by = *bounds;
    }
    if (format == DrawingFormat::Svg && scale > 1.0) {
        // Enlarged: flatten the curves again, finer by the scale, so they stay within the tolerance on paper.
        ro.svg_tolerance_mm /= scale;
        whole = read_drawing(text, source, format, ro);
    }
    const LayerOrder order = parse_layer_order(geometry.paths.layer_order);
    Trace trace = select_layers(whole, geometry.paths.layers, order, source);
    in.reference = trace_polylines(trace);
    layer_notes(whole, trace, ro.group_by, in.notes);
    whole = Trace{};  // the selection is all that is drawn

    // Pens: the --pens file, else the machine's table; layers without one get a pen of their colour.
    const std::vector<motion::Pen> table = geometry.paths.pens.empty() ? m.pen_change.pens : motion::read_pen_file(geometry.paths.pens);
    std::vector<LayerInfo> layers = trace.layers;
    if (layers.empty()) layers.emplace_back();
    const motion::PenAssignment pens = motion::assign_pens(layers, table);
    std::vector<motion::Section> sections = motion::layer_sections(layers, pens);
    in.options.pens = pens.pens;
    if (m.pen.kind != motion::PenKind::ebb)
        for (motion::Section& s : sections)
            if (std::exchange(s.pen_down_percent, std::nullopt) && in.notes.size() < 64)
                in.notes.push_back("pen-down heights per pen or layer (+H, down_percent) are set on EBB machines only; '" + m.name +
                                   "' uses its profile's pen-down for every layer");

    const Vec2 home = placement.to_machine.inverse().apply(m.home);
    const Vec2 park = placement.to_machine.inverse().apply(m.park());
    PathTimingOptions timing = machine_path_timing(m, geometry.speed);
    timing.asymmetry = geometry.bell_asymmetry;
    if (geometry.timing == "constant") {
        if (!exact) throw InputError("--timing constant applies to --geometry exact (ΣΛ strokes keep their own timing)");
        timing.profile = TimingProfile::constant;
        // axicli's default pen-down speed: 25 % of the machine's.
        if (geometry.speed <= 0.0) timing.peak_speed = 0.25 * timing.peak_speed / 0.8;
    }
    // The window over which the time scale sees a vertex: a corner taken at its junction speed
    // changes velocity by 2·v·sin(φ/2) at once, which over h = √(8δ/a) is at most a (equal for mild
    // turns), so the time scale accepts what the junction model allows, as the machine's driver
    // does; never under 10 ms, the millisecond moves' own rounding.
    const double corner_window_s = std::max(0.01, std::sqrt(8.0 * timing.junction_deviation / timing.acceleration));
    const double machine_speed = timing.peak_speed;
    timing.peak_speed /= scale;
    timing.acceleration /= scale;
    timing.jerk /= scale;
    timing.junction_deviation /= scale;
    timing.rate_hz = rate_hz;
    const double gap = std::min(0.01, 0.1 * geometry.tolerance) / scale;
    ReconstructOptions ro_sigma;
    ro_sigma.tolerance = geometry.tolerance / scale;
    if (!exact && geometry.speed > 0.0) throw InputError("--speed applies to --geometry exact (ΣΛ strokes keep their own timing)");

    // Each layer on its own: optimised (exact geometry), timed with its pen's speed, appended to one
    // trajectory whose pen-down runs the sections count.
    motion::ProgramReport::Unoptimised before;
    PathOptimiseStats total;
    Vec2 at = home, at_before = home;
    std::uint32_t segment_base = 0;
    std::size_t runs = 0;  // pen-down runs appended so far: where each section starts
    double t_base = 0.0;
    double t_end = 0.0;  // the last sample's time so far
    std::vector<Trace> parts = split_layers(std::move(trace));
    std::vector<motion::Section> placed_sections;
    for (std::size_t li = 0; li < parts.size(); ++li) {
        report(0.1 + 0.4 * static_cast<double>(li) / static_cast<double>(parts.size()), exact ? "paths and timing" : "ΣΛ reconstruction");
        Trace& part = parts[li];
        motion::Section section = sections[li];
        if (section.pause != motion::PauseKind::none && (li > 0 || section.pause == motion::PauseKind::pause)) {
            before.pen_up_mm += distance(at_before, park) * scale;  // both orders park here
            at = at_before = park;
        }
        before.pen_downs += part.strokes.size();
        before.pen_up_mm += travel_length(part, at_before) * scale;
        at_before = part.strokes.empty() ? at_before : part.strokes.back().points.back().position;
        std::vector<Trajectory> timed;
        if (exact) {
            PathOptimiseStats st;
            if (geometry.no_join) {
                st.paths_in = st.paths_out = part.strokes.size();
            } else if (geometry.paths.optimise || geometry.paths.min_length > 0.0) {
                PathOptimiseOptions po;
                po.start = at;
                po.merge_tolerance = geometry.paths.merge_tolerance / scale;
                po.min_length = geometry.paths.min_length / scale;
                po.reorder = po.reloop = po.merge = po.dedupe = geometry.paths.optimise;
                part = optimise_paths(part, po, &st);
            } else {
                PathOrderStats j;
                part = join_adjoining(part, gap, &j);
                st.paths_in = j.strokes_in;
                st.paths_out = j.strokes_out;
            }
            total.paths_in += st.paths_in;
            total.paths_out += st.paths_out;
            total.reversed += st.reversed;
            total.duplicates += st.duplicates;
            total.filtered += st.filtered;
            PathTimingOptions t = timing;
            const motion::Pen& pen = pens.pens[section.pen];
            if (pen.speed_mm_s && geometry.speed <= 0.0) t.peak_speed = *pen.speed_mm_s / scale;
            if (const auto& pct = layers[li].speed_percent; pct && geometry.speed <= 0.0) t.peak_speed = machine_speed / 0.8 * *pct / 100.0 / scale;
            timed = time_path_runs(part, t);  // one run per stroke: the samples are never copied
        } else {
            timed.push_back(sample_plan(reconstruct(part, ro_sigma).plan, rate_hz));
        }
        if (!part.strokes.empty()) at = part.strokes.back().points.back().position;
        part = Trace{};  // timed: its samples are all that is needed now
        section.first_gesture = static_cast<std::uint32_t>(runs);
        placed_sections.push_back(std::move(section));
        std::uint32_t top = 0;
        for (Trajectory& run : timed) {
            runs += motion::pen_down_runs(run);
            for (Sample& s : run.samples) {
                s.segment += segment_base;
                s.t += t_base;
                top = std::max(top, s.segment);
            }
            if (!run.samples.empty()) t_end = run.samples.back().t;
            in.runs.push_back(std::move(run));
        }
        segment_base = top + 1;
        t_base = t_end + 1.0;
    }
    before.pen_up_mm += distance(at_before, home) * scale;
    const int copies = geometry.paths.copies;
    if (copies < 1 || copies > 1000) throw InputError("--copies must be 1…1000");
    if (copies > 1) {
        // The whole drawing again on a new sheet: a pause (or --copy-delay) before each copy.
        const std::size_t originals = in.runs.size();
        const std::size_t per_copy = placed_sections.size();
        const motion::Pen& first_pen = pens.pens[placed_sections.front().pen];
        for (int c = 1; c < copies; ++c) {
            for (std::size_t k = 0; k < per_copy; ++k) {
                motion::Section s = placed_sections[k];
                s.first_gesture += static_cast<std::uint32_t>(runs * static_cast<std::size_t>(c));
                if (k == 0) {
                    s.pause = geometry.paths.copy_delay > 0.0 ? motion::PauseKind::none : motion::PauseKind::copy;
                    s.message = motion::pause_message(motion::PauseKind::copy, s.pen, first_pen, s.layer);
                    s.delay_s += geometry.paths.copy_delay;
                }
                placed_sections.push_back(std::move(s));
            }
            for (std::size_t i = 0; i < originals; ++i) {
                Trajectory copy = in.runs[i];
                for (Sample& s : copy.samples) {
                    s.segment += segment_base * static_cast<std::uint32_t>(c);
                    s.t += t_base * c;
                }
                in.runs.push_back(std::move(copy));
            }
        }
        before.pen_downs *= static_cast<std::size_t>(copies);
        before.pen_up_mm *= copies;
    }
    in.unoptimised = before;
    in.options.sections = std::move(placed_sections);
    if (exact) {
        in.options.derivative_window_s = corner_window_s;
        in.options.pen_path_measure = motion::PenPathMeasure::along_path;
        in.options.layout.reorder = false;  // done above, with reversal, per layer
        if (total.paths_in > total.paths_out || total.reversed > 0) {
            std::string what;
            auto count = [&](std::size_t n, const char* label) {
                if (n > 0) what += (what.empty() ? "" : ", ") + std::to_string(n) + label;
            };
            count(total.reversed, " reversed");
            count(total.duplicates, total.duplicates == 1 ? " duplicate dropped" : " duplicates dropped");
            count(total.filtered, " shorter than --min-length dropped");
            in.path_order = std::to_string(total.paths_in) + " paths drawn as " + std::to_string(total.paths_out) + " pen-down stroke" +
                            (total.paths_out == 1 ? "" : "s") + (what.empty() ? "" : " (" + what + ")") +
                            (geometry.paths.optimise ? " by joining and ordering per layer (--no-optimise keeps the file's order)" : "");
        }
    }
    return in;
}

motion::MachineProfile adjusted_machine(const motion::MachineProfile& base, const GeometryFlags& geometry) {
    motion::MachineProfile m = base;
    if (geometry.travel_speed > 0.0) {
        const double most = std::min({m.actuators[0].velocity, m.actuators[1].velocity,
                                      m.pen_path.velocity > 0.0 ? m.pen_path.velocity : m.actuators[0].velocity});
        if (m.actuators[0].unit == "mm" && geometry.travel_speed > most + 1e-9)
            throw InputError("--travel-speed " + std::to_string(geometry.travel_speed) + " mm/s exceeds machine '" + m.name +
                             "''s speed limit of " + std::to_string(most) + " mm/s");
        m.travel.velocity = geometry.travel_speed;
    }
    // EBB pens in axicli's percent scale (values above 100 are servo units, as the profile's own);
    // G-code pens in the profile's unit (spindle S for a servo, Z mm).
    auto pen_value = [&](double v) { return m.pen.kind == motion::PenKind::ebb && v <= 100.0 ? motion::ebb_servo_from_percent(v) : v; };
    if (geometry.pen_up >= 0.0) m.pen.up = pen_value(geometry.pen_up);
    if (geometry.pen_down >= 0.0) m.pen.down = pen_value(geometry.pen_down);
    if (geometry.accel_percent < 100.0) {
        const double f = geometry.accel_percent / 100.0;
        for (auto& a : m.actuators) a.acceleration *= f;
        m.pen_path.acceleration *= f;
        m.travel.acceleration *= f;
        m.gcode.acceleration *= f;
    }
    return m;
}

CompiledInput compile_input(const std::string& path, const motion::MachineProfile& machine, motion::OutputFormat format,
                            const LayoutFlags& layout, const GeometryFlags& geometry, double rate_hz, bool quiet,
                            const StageProgress& progress) {
    const motion::MachineProfile m = adjusted_machine(machine, geometry);
    PreparedInput in = prepare_input(path, m, layout, geometry, rate_hz, progress);
    CompiledInput out;
    if (progress) progress(0.5, "program");
    out.program = motion::compile(std::move(in.runs), m, format, in.options, &out.report);
    if (progress) progress(0.85, "checking against the input");
    motion::ProgramReport& r = out.report;
    r.geometry = in.geometry;
    if (in.geometry == "exact") {
        r.timing = geometry.timing;
        if (geometry.timing == "bell") r.bell_asymmetry = geometry.bell_asymmetry;
    }
    r.tolerance_mm = geometry.tolerance;
    r.warnings.insert(r.warnings.begin(), in.warnings.begin(), in.warnings.end());
    r.not_drawn = in.not_drawn;
    if (!in.path_order.empty()) r.notes.push_back(in.path_order);
    r.notes.insert(r.notes.end(), in.notes.begin(), in.notes.end());
    r.unoptimised = in.unoptimised;
    if (!in.reference.empty()) {
        const motion::Affine2& t = r.placement.to_machine;
        for (auto& line : in.reference)
            for (Vec2& p : line) p = t.apply(p);
        const auto drawn = motion::program_polylines(out.program, m);
        if (const auto d = motion::path_deviation(in.reference, drawn, 0.5 * geometry.tolerance)) {
            r.input_deviation_mm = d->max_mm;
            r.input_deviation_p99_mm = d->p99_mm;
            if (d->max_mm > geometry.tolerance && !r.clipped_samples) {
                char line[240];
                std::snprintf(line, sizeof line,
                              "the plot strays up to %.3f mm from the input (p99 %.3f mm), beyond --tolerance %.3f mm%s",
                              d->max_mm, d->p99_mm, geometry.tolerance,
                              in.geometry == "sigma" ? "; --geometry exact keeps the input's own path" : "");
                r.warnings.emplace_back(line);
            }
        }
    }
    if (!quiet)
        for (const std::string& w : r.warnings) std::cerr << "warning: " << w << "\n";
    if (geometry.strict && !r.warnings.empty())
        throw InputError("--strict: " + std::to_string(r.warnings.size()) + " warning(s), nothing written (first: " + r.warnings.front() + ")");
    return out;
}

std::string summary_line(const motion::ProgramReport& r) {
    char line[320];
    std::snprintf(line, sizeof line, "%s for %s: %.0f s (%.0f s drawing), %zu pen-down%s, pen-up travel %.0f mm", r.format.c_str(),
                  r.machine.c_str(), r.duration_s, r.drawing_s, r.gestures, r.gestures == 1 ? "" : "s", r.pen_up_mm);
    std::string s = line;
    if (r.unoptimised && (r.unoptimised->pen_downs != r.gestures || r.unoptimised->pen_up_mm > r.pen_up_mm + 0.5)) {
        std::snprintf(line, sizeof line, " (in file order: %zu, %.0f mm)", r.unoptimised->pen_downs, r.unoptimised->pen_up_mm);
        s += line;
    }
    if (r.layers.size() > 1 || r.pauses > 0) {
        std::snprintf(line, sizeof line, "; %zu layer%s, %zu pen%s, %zu pen change%s", r.layers.size(), r.layers.size() == 1 ? "" : "s",
                      r.pens.size(), r.pens.size() == 1 ? "" : "s", r.pen_changes, r.pen_changes == 1 ? "" : "s");
        s += line;
        if (r.pauses > r.pen_changes) s += ", " + std::to_string(r.pauses - r.pen_changes) + " other pause(s)";
    }
    return s;
}

Preview program_preview(const motion::Program& program, const motion::MachineProfile& m, const motion::ProgramReport& r,
                        const std::string& title, bool by_pen) {
    using motion::CommandKind;
    Preview pv;
    pv.title = title;
    pv.y_down = m.page.y_down;
    pv.speed_unit = "mm/s";
    pv.frame = Box{m.work_area.min, m.work_area.max};
    PathLayer travel{"pen-up travel", "#999999", {}, 0.8, true, 0.8};
    Trajectory drawn;
    SpeedSeries speed{"commanded speed (mm/s)", "#d62728", {}, {}};
    Vec2 at = m.home;
    std::uint32_t segment = 0;
    bool in_draw = false;
    double draw_end_s = 0.0;
    auto end_draw = [&] {
        if (in_draw) {
            speed.t.push_back(draw_end_s);
            speed.speed.push_back(0.0);
        }
        in_draw = false;
    };
    // By pen: one layer per pen in its own colour; the pen changes at each pause.
    std::vector<PathLayer> pen_layers;
    for (std::size_t k = 0; k < r.pens.size(); ++k) {
        std::string colour = r.pens[k].colour.empty() ? "#000000" : r.pens[k].colour;
        if (colour == "#ffffff") colour = "#dddddd";  // white ink on a white preview
        pen_layers.push_back({"pen " + std::to_string(k + 1) + ": " + r.pens[k].name, colour, {}, 1.6, false, 1.0});
    }
    if (pen_layers.empty()) pen_layers.push_back({"pen 1", "#000000", {}, 1.6, false, 1.0});
    std::size_t pen = r.layers.empty() ? 0 : std::min(r.layers.front().pen, pen_layers.size() - 1);
    std::size_t next_pause = 0;
    PointLayer pauses{"pauses (pen changes)", "#ff7f0e", {}, 5.0, true};
    // Draw points closer than this to the one before last are merged (the renderer leaves out far
    // more, below a pixel): millions of commands make a preview of a few hundred MB less.
    const double step_mm = std::max(m.work_area.max.x - m.work_area.min.x, m.work_area.max.y - m.work_area.min.y) / 4000.0;
    for (std::size_t i = 0; i < program.commands.size(); ++i) {
        const motion::Command& c = program.commands[i];
        for (; next_pause < program.pauses.size() && program.pauses[next_pause].command <= i; ++next_pause) {
            pen = std::min(program.pauses[next_pause].pen, pen_layers.size() - 1);
            pauses.points.push_back(at);
        }
        const bool moves = c.end != at;
        if (by_pen && c.kind == CommandKind::draw && moves) {
            auto& lines = pen_layers[pen].polylines;
            if (!in_draw || lines.empty()) lines.push_back({at});
            auto& line = lines.back();
            if (line.size() >= 2 && distance(line[line.size() - 2], c.end) < step_mm) line.back() = c.end;
            else line.push_back(c.end);
        }
        if (c.kind == CommandKind::draw && moves) {
            const double v = c.duration_s > 0.0 ? distance(at, c.end) / c.duration_s : 0.0;
            if (!in_draw) {
                ++segment;
                drawn.samples.push_back({c.start_s, at, true, {}, segment});
                speed.t.push_back(c.start_s);  // from rest: the plot drops to zero between gestures
                speed.speed.push_back(0.0);
            }
            const Sample end{c.start_s + c.duration_s, c.end, true, v * (c.end - at) / std::max(distance(at, c.end), 1e-12), segment};
            auto& ds = drawn.samples;
            const std::size_t n = ds.size();
            if (n >= 2 && ds[n - 2].segment == segment && distance(ds[n - 2].position, c.end) < step_mm) ds.back() = end;
            else ds.push_back(end);
            speed.t.push_back(c.start_s + 0.5 * c.duration_s);
            speed.speed.push_back(v);
            draw_end_s = c.start_s + c.duration_s;
            in_draw = true;
        } else if (c.kind == CommandKind::travel && moves) {
            travel.polylines.push_back({at, c.end});
            end_draw();
        } else if (c.kind != CommandKind::draw) {
            end_draw();
        }
        at = c.end;
    }
    end_draw();
    pv.paths.push_back(std::move(travel));
    if (by_pen) {
        for (PathLayer& l : pen_layers)
            if (!l.polylines.empty()) pv.paths.push_back(std::move(l));
    } else {
        pv.speed_coloured = std::move(drawn);
    }
    if (!pauses.points.empty()) pv.points.push_back(std::move(pauses));
    pv.speed_plots.push_back(std::move(speed));
    char line[240];
    std::snprintf(line, sizeof line, "%s on %s: %.2f s, k* = %.3f (%s), chord error %.4f mm, pen down %.0f mm, pen up %.0f mm",
                  r.format.c_str(), m.name.c_str(), r.duration_s, r.time_scale, r.binding_limit.c_str(), r.chord_error_mm,
                  r.pen_down_mm, r.pen_up_mm);
    pv.notes.emplace_back(line);
    if (r.pens.size() > 1 || r.pauses > 0) {
        std::string pens = std::to_string(r.layers.size()) + " layer(s), " + std::to_string(r.pens.size()) + " pen(s), " +
                           std::to_string(r.pen_changes) + " pen change(s)";
        for (const auto& l : r.layers) pens += "; " + l.name + " → pen " + std::to_string(l.pen + 1);
        pv.notes.push_back(pens);
    }
    if (r.input_deviation_mm) {
        std::snprintf(line, sizeof line, "geometry %s: within %.3f mm of the input (p99 %.3f mm); paper %s %.1f × %.1f mm%s",
                      r.geometry.c_str(), *r.input_deviation_mm, r.input_deviation_p99_mm.value_or(0.0),
                      r.placement.paper.name.c_str(), r.placement.paper.width_mm, r.placement.paper.height_mm,
                      r.placement.rotated ? " (turned)" : "");
        pv.notes.emplace_back(line);
    }
    return pv;
}

}  // namespace ductus::cli
