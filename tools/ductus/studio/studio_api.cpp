#include "studio_api.hpp"

#include <algorithm>
#include <cmath>
#include <exception>
#include <mutex>
#include <optional>

#include <nlohmann/json.hpp>

#include "ductus/motion/compile.hpp"
#include "ductus/motion/program.hpp"
#include "ductus/planner/drawing_io.hpp"
#include "ductus/planner/errors.hpp"
#include "ductus/planner/plan_json.hpp"
#include "ductus/planner/reconstruct.hpp"
#include "ductus/planner/rmdn_dpp.hpp"
#include "ductus/planner/rmdn_vtp.hpp"
#include "ductus/planner/sigma_lognormal.hpp"
#include "ductus/planner/trajectory.hpp"
#include "preview.hpp"
#include "studio_assets.hpp"
#include "studio_plot.hpp"

namespace ductus::cli {
namespace {

using nlohmann::json;

[[noreturn]] void fail(std::string field, std::string message, int status = 400) {
    throw ApiError{status, std::move(field), std::move(message)};
}

// Replies quote what the client sent (file names, parse errors with the offending bytes): bytes that
// are not UTF-8 become U+FFFD instead of making dump() throw outside handle()'s try.
StudioReply json_reply(const json& j, int status = 200) {
    return {status, "application/json", j.dump(-1, ' ', false, json::error_handler_t::replace)};
}

json parse_body(std::string_view body) {
    if (body.size() > kStudioMaxBodyBytes) {
        fail("body", "request body of " + std::to_string(body.size()) + " bytes is larger than the limit of " +
                         std::to_string(kStudioMaxBodyBytes) + " bytes", 400);
    }
    json j;
    try {
        j = json::parse(body);
    } catch (const json::exception& e) {  // parse_error, and out_of_range 406 for numbers beyond double
        fail("body", std::string("not valid JSON: ") + e.what());
    }
    if (!j.is_object()) fail("body", "must be a JSON object");
    return j;
}

double number_field(const json& j, const char* name, double fallback, double lo, double hi) {
    const auto it = j.find(name);
    if (it == j.end() || it->is_null()) return fallback;
    if (!it->is_number()) fail(name, std::string("'") + name + "' must be a number");
    const double v = it->get<double>();
    if (!std::isfinite(v) || v < lo || v > hi) {
        fail(name, std::string("'") + name + "' must be between " + json(lo).dump() + " and " + json(hi).dump());
    }
    return v;
}

std::string string_field(const json& j, const char* name, std::string fallback, std::size_t max_size = 256) {
    const auto it = j.find(name);
    if (it == j.end() || it->is_null()) return fallback;
    if (!it->is_string()) fail(name, std::string("'") + name + "' must be a string");
    std::string s = it->get<std::string>();
    if (s.size() > max_size) fail(name, std::string("'") + name + "' is longer than " + std::to_string(max_size) + " bytes");
    return s;
}

/// Refuses a plan longer than kStudioMaxSeconds, naming `field`.
void check_duration(const Plan& plan, std::string_view field) {
    const PlanMotion motion(plan);
    const double span = motion.end_time() - motion.start_time();
    if (!(span <= kStudioMaxSeconds)) {
        char buf[160];
        std::snprintf(buf, sizeof buf, "the drawing lasts %.0f s; the studio takes drawings of up to %.0f s (use ductus compile for longer ones)",
                      span, kStudioMaxSeconds);
        fail(std::string(field), buf);
    }
}

/// The plan in field `name`: sizes checked before the full parse, then the planner's own validation.
Plan plan_field(const json& j, const char* name = "plan") {
    const auto it = j.find(name);
    if (it == j.end()) fail(name, std::string("'") + name + "' is required");
    if (!it->is_object()) fail(name, std::string("'") + name + "' must be a ductus plan object");
    const auto g = it->find("gestures");
    if (g == it->end() || !g->is_array()) fail(std::string(name) + ".gestures", std::string("'") + name + ".gestures' must be an array");
    std::size_t targets = 0;
    for (std::size_t i = 0; i < g->size(); ++i) {
        const json& gi = (*g)[i];
        const std::string where = std::string(name) + ".gestures[" + std::to_string(i) + "]";
        if (!gi.is_object()) fail(where, "'" + where + "' must be an object");
        const auto t = gi.find("targets");
        if (t == gi.end() || !t->is_array()) fail(where + ".targets", "'" + where + ".targets' must be an array");
        targets += t->size();
        if (targets > kStudioMaxTargets) {
            fail(std::string(name) + ".gestures", "more than " + std::to_string(kStudioMaxTargets) + " targets in '" + name + "'");
        }
    }
    json doc = *it;
    // The page sends bare {"gestures": …}; the planner's reader wants the file header too.
    if (!doc.contains("format")) doc["format"] = std::string(kPlanFormat);
    if (!doc.contains("version")) doc["version"] = kPlanVersion;
    try {
        Plan p = plan_from_json(doc, name);
        if (p.gestures.empty()) fail(std::string(name) + ".gestures", "the plan has no gestures (a gesture needs two targets)");
        check_duration(p, name);
        return p;
    } catch (const InputError& e) {
        fail(name, e.what());
    } catch (const json::exception& e) {
        fail(name, std::string("'") + name + "': " + e.what());
    }
}

double rate_field(const json& j) { return number_field(j, "rate", 200.0, 10.0, 2000.0); }

json trajectory_json(const Plan& plan, double rate) {
    const PlanMotion motion(plan);
    const double span = motion.end_time() - motion.start_time();
    if (span * rate > kStudioMaxSamples) {
        fail("rate", "the plan lasts " + std::to_string(span) + " s: more than " + std::to_string(static_cast<long>(kStudioMaxSamples)) +
                         " samples at this rate; lower 'rate'");
    }
    const Trajectory traj = sample_plan(plan, rate);
    std::vector<double> t, x, y, v;
    std::vector<std::uint32_t> seg;
    t.reserve(traj.samples.size());
    x.reserve(traj.samples.size());
    y.reserve(traj.samples.size());
    v.reserve(traj.samples.size());
    seg.reserve(traj.samples.size());
    // Four decimals (0.1 µm, 0.1 ms) keep the reply short without changing the picture.
    auto r4 = [](double a) { return std::round(a * 1e4) / 1e4; };
    double vmax = 0;
    for (const Sample& s : traj.samples) {
        t.push_back(r4(s.t));
        x.push_back(r4(s.position.x));
        y.push_back(r4(s.position.y));
        const double speed = std::hypot(s.velocity.x, s.velocity.y);
        vmax = std::max(vmax, speed);
        v.push_back(r4(speed));
        seg.push_back(s.segment);
    }
    return {{"t", t},
            {"x", x},
            {"y", y},
            {"speed", v},
            {"segment", seg},
            {"samples", traj.samples.size()},
            {"start_s", motion.start_time()},
            {"end_s", motion.end_time()},
            {"duration_s", span},
            {"max_speed", vmax}};
}

json model_info(const StudioModel& m) {
    return {{"name", m.name},
            {"kind", m.model->kind},
            {"hidden", m.model->shape.hidden},
            {"layers", m.model->shape.layers},
            {"mixtures", m.model->shape.mixtures}};
}

/// The loaded model named in field `field` (the first of `kind` when the field is absent), of that kind.
const StudioModel& model_field(const StudioConfig& config, const json& j, const char* field, const std::string& kind) {
    const StudioModel* first = nullptr;
    for (const auto& m : config.models)
        if (m.model->kind == kind && first == nullptr) first = &m;
    const std::string name = string_field(j, field, first ? first->name : "");
    for (const auto& m : config.models) {
        if (m.name != name) continue;
        if (m.model->kind != kind)
            fail(field, "'" + name + "' is a " + m.model->kind + " model; '" + field + "' needs a " + kind + " model");
        return m;
    }
    if (first == nullptr)
        fail(field, "no " + kind + " model loaded (start the studio with --model " + (kind == "dpp" ? "STYLE.dpp" : "SHAPES.vtp") + ")");
    fail(field, "no model named '" + name + "'");
}

/// A priming example the studio was started with (--prime), by name; `field` names the request field.
const Plan& prime_named(const StudioConfig& config, const std::string& name, const char* field) {
    for (const auto& p : config.primes)
        if (p.name == name) return p.plan;
    fail(field, "no priming example named '" + name + "'");
}

/// A non-negative integer seed in field "seed", or `fallback`.
std::uint64_t seed_field(const json& j, std::uint64_t fallback) {
    const auto seed = j.find("seed");
    if (seed == j.end() || seed->is_null()) return fallback;
    if (!seed->is_number_unsigned()) fail("seed", "'seed' must be a non-negative integer");
    return seed->get<std::uint64_t>();
}

json machine_info(const motion::MachineProfile& m) {
    return {{"name", m.name},
            {"work_area", {{"min", {m.work_area.min.x, m.work_area.min.y}}, {"max", {m.work_area.max.x, m.work_area.max.y}}}},
            {"home", {m.home.x, m.home.y}},
            {"format", motion::native_format(m) == motion::OutputFormat::gcode ? "gcode"
                       : motion::native_format(m) == motion::OutputFormat::ebb ? "ebb"
                                                                               : "setpoints"}};
}

std::optional<DrawingFormat> parse_drawing_format(const std::string& s) {
    if (s.empty() || s == "auto") return DrawingFormat::Unknown;
    if (s == "gml") return DrawingFormat::Gml;
    if (s == "svg") return DrawingFormat::Svg;
    if (s == "csv") return DrawingFormat::Csv;
    if (s == "plan" || s == "plan-json") return DrawingFormat::PlanJson;
    if (s == "000000book" || s == "000000book-json" || s == "json") return DrawingFormat::Json000000book;
    return std::nullopt;
}

}  // namespace

StudioReply error_reply(const ApiError& e) { return json_reply({{"error", e.message}, {"field", e.field}}, e.status); }

StudioApi::StudioApi(StudioConfig config)
    : config_(std::move(config)), plot_(std::make_unique<PlotSession>(config_.machine, config_.port, config_.sim_speed)) {}

StudioApi::~StudioApi() = default;

void StudioApi::shutdown() { plot_->stop(); }

StudioReply StudioApi::handle(std::string_view method, std::string_view path, std::string_view body) {
    try {
        return dispatch(method, path, body);
    } catch (const ApiError& e) {
        return error_reply(e);
    } catch (const InputError& e) {
        return error_reply({400, "", e.what()});
    } catch (const json::exception& e) {
        return error_reply({400, "body", e.what()});
    } catch (const std::bad_alloc&) {
        return error_reply({413, "body", "request too large"});
    } catch (const std::exception& e) {
        return error_reply({500, "", e.what()});
    }
}

StudioReply StudioApi::dispatch(std::string_view method, std::string_view path, std::string_view body) {
    if (method == "GET" && !path.starts_with("/api/")) {
        const std::string_view file = path == "/" ? std::string_view("/index.html") : path;
        for (const StudioAsset& a : studio_assets()) {
            if (file == a.path) return {200, std::string(a.content_type), std::string(a.body)};
        }
        return error_reply({404, "path", "no such page: " + std::string(path)});
    }
    if (method == "GET" && path == "/api/config") {
        json models = json::array(), primes = json::array();
        for (const auto& m : config_.models) models.push_back(model_info(m));
        for (const auto& p : config_.primes) primes.push_back(p.name);
        return json_reply({{"models", models},
                           {"primes", primes},
                           {"machine", machine_info(config_.machine)},
                           {"port", config_.port},
                           {"limits", {{"max_targets", kStudioMaxTargets}, {"max_body_bytes", kStudioMaxBodyBytes}, {"max_seconds", kStudioMaxSeconds}}}});
    }
    if (method == "GET" && path == "/api/plot/status") return json_reply(plot_->status());
    if (method != "POST") return error_reply({405, "method", std::string(method) + " " + std::string(path) + ": not supported"});

    if (path == "/api/trajectory") {
        const json j = parse_body(body);
        const Plan plan = plan_field(j);
        return json_reply({{"trajectory", trajectory_json(plan, rate_field(j))}});
    }
    if (path == "/api/stylise") {
        const json j = parse_body(body);
        const Plan plan = plan_field(j);
        const StudioModel& model = model_field(config_, j, "model", "dpp");
        rmdn::PredictOptions po;
        po.seed = seed_field(j, po.seed);
        po.bias = number_field(j, "bias", 0.0, 0.0, 100.0);
        const auto ml = j.find("most_likely");
        if (ml != j.end() && !ml->is_null()) {
            if (!ml->is_boolean()) fail("most_likely", "'most_likely' must be true or false");
            po.most_likely = ml->get<bool>();
        }
        const std::string prime_name = string_field(j, "prime", "");
        if (!prime_name.empty()) po.prime = &prime_named(config_, prime_name, "prime");
        Plan out;
        {
            std::lock_guard lock(*model.lock);
            out = rmdn::stylise(*model.model, plan, po);
        }
        return json_reply({{"plan", plan_to_json(out)}, {"trajectory", trajectory_json(out, rate_field(j))}});
    }
    if (path == "/api/generate") {
        // A new tag: targets from a shape model (VTP) primed with the chosen examples (their style
        // code conditions every step), dynamics from a style model (DPP), as `ductus generate`.
        const json j = parse_body(body);
        const StudioModel& vtp = model_field(config_, j, "vtp", "vtp");
        const StudioModel& dpp = model_field(config_, j, "dpp", "dpp");
        std::vector<Plan> primes;
        if (const auto it = j.find("prime_vtp"); it != j.end() && !it->is_null()) {
            if (!it->is_array() || it->size() > 16) fail("prime_vtp", "'prime_vtp' must be a list of up to 16 priming example names");
            for (const json& name : *it) {
                if (!name.is_string()) fail("prime_vtp", "'prime_vtp' must hold example names (strings)");
                primes.push_back(prime_named(config_, name.get<std::string>(), "prime_vtp"));
            }
        }
        rmdn::GenerateOptions g;
        g.targets.targets = static_cast<std::size_t>(number_field(j, "targets", 40, 2, 2000));
        g.targets.seed = seed_field(j, 1);
        g.targets.bias = number_field(j, "bias", 0.0, 0.0, 100.0);
        g.targets.primes = primes;
        g.dynamics.seed = g.targets.seed ^ 0x9e3779b97f4a7c15ULL;  // as ductus generate: independent of the target draws
        g.dynamics.bias = g.targets.bias;
        const std::string prime_dpp = string_field(j, "prime_dpp", "");
        if (!prime_dpp.empty()) g.dynamics.prime = &prime_named(config_, prime_dpp, "prime_dpp");
        g.size = number_field(j, "size", 100.0, 1.0, 2000.0);
        Plan out;
        {
            std::scoped_lock lock(*vtp.lock, *dpp.lock);
            out = rmdn::generate(*vtp.model, *dpp.model, g);
        }
        check_duration(out, "plan");
        return json_reply({{"plan", plan_to_json(out)}, {"trajectory", trajectory_json(out, rate_field(j))}});
    }
    if (path == "/api/compile") {
        const json j = parse_body(body);
        const Plan plan = plan_field(j);
        const std::string machine_name = string_field(j, "machine", "");
        const motion::MachineProfile machine = machine_name.empty() || machine_name == config_.machine.name ? config_.machine : [&] {
            // A preset name only: a path from the page would let any local page read files.
            const auto presets = motion::preset_names();
            if (std::find(presets.begin(), presets.end(), machine_name) == presets.end())
                fail("machine", "unknown machine '" + machine_name + "': the studio compiles for a preset or its own --machine");
            try {
                return motion::preset(machine_name);
            } catch (const InputError& e) {
                fail("machine", e.what());
            }
        }();
        const std::string format_name = string_field(j, "format", "");
        motion::OutputFormat format = motion::native_format(machine);
        if (!format_name.empty()) {
            try {
                format = motion::parse_format(format_name);
            } catch (const InputError& e) {
                fail("format", e.what());
            }
        }
        motion::CompileOptions co;
        try {
            co.layout.fit = motion::parse_fit(string_field(j, "fit", "none"));
        } catch (const InputError& e) {
            fail("fit", e.what());
        }
        co.layout.margin_mm = number_field(j, "margin", 10.0, 0.0, 1000.0);
        const Trajectory traj = sample_plan(plan, rate_field(j) < 500 ? 1000.0 : rate_field(j));
        motion::ProgramReport report;
        motion::Program program;
        try {
            program = motion::compile(traj, machine, format, co, &report);
        } catch (const InputError& e) {
            fail("plan", e.what());
        }
        return json_reply({{"text", program.text()}, {"report", motion::report_to_json(report)}, {"estimated_s", program.duration()}});
    }
    if (path == "/api/load") {
        const json j = parse_body(body);
        const std::string name = string_field(j, "name", "upload");
        const auto text_it = j.find("text");
        if (text_it == j.end() || !text_it->is_string()) fail("text", "'text' (the drawing's file content) must be a string");
        const std::string& text = text_it->get_ref<const std::string&>();
        const auto format = parse_drawing_format(string_field(j, "format", "auto"));
        if (!format) fail("format", "'format' must be auto, gml, svg, csv, 000000book or plan");
        DrawingFormat f = *format == DrawingFormat::Unknown ? detect_drawing_format(name, text) : *format;
        Plan plan;
        try {
            if (f == DrawingFormat::PlanJson) {
                plan = parse_plan(text, name);
            } else {
                DrawingReadOptions ro;
                ro.max_points = 200'000;
                Trace trace = read_drawing(text, name, f, ro);
                // Onto the work area, so what the page shows is where the pen goes.
                const auto& wa = config_.machine.work_area;
                const bool fit = j.value("fit", true);
                if (fit) {
                    trace = place_on_page(trace, PageBox{wa.width(), wa.height(), std::min(10.0, 0.1 * std::min(wa.width(), wa.height()))});
                    for (auto& s : trace.strokes) {
                        for (auto& p : s.points) {
                            p.position.x += wa.min.x;
                            p.position.y += wa.min.y;
                        }
                    }
                }
                plan = reconstruct(trace).plan;
            }
        } catch (const InputError& e) {
            fail("text", e.what());
        }
        if (stroke_count(plan) + plan.gestures.size() > kStudioMaxTargets) fail("text", "the drawing has more than " + std::to_string(kStudioMaxTargets) + " targets");
        check_duration(plan, "text");
        return json_reply({{"plan", plan_to_json(plan)}, {"format", std::string(to_string(f))}, {"strokes", stroke_count(plan)}});
    }
    if (path == "/api/export/plan") {
        const json j = parse_body(body);
        return {200, "application/json", serialize_plan(plan_field(j)) + "\n"};
    }
    if (path == "/api/export/svg") {
        const json j = parse_body(body);
        const Plan plan = plan_field(j);
        Preview preview = plan_preview(plan, sample_plan(plan, 500.0), string_field(j, "title", "ductus studio"));
        const auto& wa = config_.machine.work_area;
        preview.frame = Box{wa.min, wa.max};
        return {200, "image/svg+xml", render_svg(preview)};
    }
    if (path == "/api/plot/start") {
        const json j = parse_body(body);
        const Plan plan = plan_field(j);
        motion::CompileOptions co;
        co.layout.fit = motion::Fit::none;
        motion::Program program;
        try {
            program = motion::compile(sample_plan(plan, 1000.0), config_.machine, motion::native_format(config_.machine), co);
        } catch (const InputError& e) {
            fail("plan", e.what());
        }
        std::string why;
        if (!plot_->start(program, why)) fail("plot", why, 409);
        return json_reply(plot_->status());
    }
    if (path == "/api/plot/pause" || path == "/api/plot/resume" || path == "/api/plot/abort") {
        const bool ok = path == "/api/plot/pause" ? plot_->pause() : path == "/api/plot/resume" ? plot_->resume() : plot_->abort();
        if (!ok) fail("plot", "no plot is running", 409);
        return json_reply(plot_->status());
    }
    return error_reply({404, "path", "no such endpoint: " + std::string(method) + " " + std::string(path)});
}

}  // namespace ductus::cli
