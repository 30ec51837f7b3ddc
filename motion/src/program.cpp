#include "ductus/motion/program.hpp"

#include <charconv>
#include <cstdio>

#include <nlohmann/json.hpp>

namespace ductus::motion {
namespace {

void append_number(std::string& out, double v, int precision) {
    char buf[64];
    const auto r = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::fixed, precision);
    out.append(buf, r.ptr);
}

}  // namespace

std::string_view to_string(CommandKind k) {
    switch (k) {
        case CommandKind::setup: return "setup";
        case CommandKind::pen_up: return "pen_up";
        case CommandKind::pen_down: return "pen_down";
        case CommandKind::draw: return "draw";
        case CommandKind::travel: return "travel";
        case CommandKind::dwell: return "dwell";
        case CommandKind::footer: return "footer";
        case CommandKind::pause: return "pause";
    }
    return "?";
}

std::string Program::text() const {
    std::string out;
    if (dialect == Dialect::setpoints) {
        out.reserve(commands.size() * 40);
        out += "t," + actuator_names[0] + "," + actuator_names[1] + ",pen\n";
        std::size_t next_pause = 0;
        for (std::size_t i = 0; i < commands.size(); ++i) {
            const Command& c = commands[i];
            for (; next_pause < pauses.size() && pauses[next_pause].command <= i; ++next_pause)
                out += "# pause (" + std::string(motion::to_string(pauses[next_pause].kind)) + "): " + pauses[next_pause].message + "\n";
            if (c.kind == CommandKind::pause) continue;
            append_number(out, c.start_s + c.duration_s, 6);
            out += ',';
            append_number(out, c.joints[0], 9);
            out += ',';
            append_number(out, c.joints[1], 9);
            out += c.pen_down ? ",1\n" : ",0\n";
        }
        return out;
    }
    // EBB files too end lines with LF, so line tools read them; the link ends each command with the
    // CR the board wants (link::EbbSession).
    const char end = '\n';
    std::size_t size = 0;
    for (const Command& c : commands) size += c.text.size() + 1;
    out.reserve(size);
    std::size_t next_pause = 0;
    for (std::size_t i = 0; i < commands.size(); ++i) {
        const Command& c = commands[i];
        // The prompt travels with the file as a comment, so `ductus plot FILE` can ask for the right pen.
        for (; next_pause < pauses.size() && pauses[next_pause].command <= i; ++next_pause)
            out += "; pause (" + std::string(motion::to_string(pauses[next_pause].kind)) + "): " + pauses[next_pause].message + end;
        if (c.text.empty()) continue;
        out += c.text;
        out += end;
    }
    return out;
}

std::string Program::setpoints_jsonl() const {
    std::string out;
    out.reserve(commands.size() * 80);
    for (const Command& c : commands) {
        out += "{\"t\":";
        append_number(out, c.start_s + c.duration_s, 6);
        out += ",\"q\":[";
        append_number(out, c.joints[0], 9);
        out += ',';
        append_number(out, c.joints[1], 9);
        out += "],\"pen\":";
        out += c.pen_down ? '1' : '0';
        out += ",\"x\":";
        append_number(out, c.end.x, 4);
        out += ",\"y\":";
        append_number(out, c.end.y, 4);
        out += "}\n";
    }
    return out;
}

namespace {

nlohmann::json peak_json(const ActuatorPeak& p) {
    return {{"name", p.name},
            {"unit", p.unit},
            {"velocity", p.velocity},
            {"acceleration", p.acceleration},
            {"jerk", p.jerk},
            {"velocity_limit", p.velocity_limit},
            {"acceleration_limit", p.acceleration_limit},
            {"jerk_limit", p.jerk_limit},
            {"unscaled", {{"velocity", p.raw_velocity}, {"acceleration", p.raw_acceleration}, {"jerk", p.raw_jerk}}}};
}

}  // namespace

nlohmann::json report_to_json(const ProgramReport& r) {
    nlohmann::json peaks = nlohmann::json::array();
    for (const ActuatorPeak& p : r.peaks) peaks.push_back(peak_json(p));
    nlohmann::json out = {{"machine", r.machine},
            {"format", r.format},
            {"duration_s", r.duration_s},
            {"drawing_s", r.drawing_s},
            {"time_scale", r.time_scale},
            {"time_scale_mode", r.time_scale_mode},
            {"gesture_time_scale", {{"min", r.gesture_time_scale[0]}, {"median", r.gesture_time_scale[1]}, {"max", r.gesture_time_scale[2]}}},
            {"binding_limit", r.binding_limit},
            {"chord_error_mm", r.chord_error_mm},
            {"chord_tolerance_mm", r.chord_tolerance_mm},
            {"pen_down_mm", r.pen_down_mm},
            {"pen_up_mm", r.pen_up_mm},
            {"gestures", r.gestures},
            {"commands", r.commands},
            {"motion_segments", r.motion_segments},
            {"junction_limited", r.junction_limited},
            {"accel_limited", r.accel_limited},
            {"lookahead_limited", r.lookahead_limited},
            {"firmware_lag_s", r.firmware_lag_s},
            {"firmware_floor_lines", r.firmware_floor_lines},
            {"firmware_timing_error_s", r.firmware_timing_error_s},
            {"clipped_samples", r.clipped_samples},
            {"bbox_mm", {{"min", {r.bbox_min.x, r.bbox_min.y}}, {"max", {r.bbox_max.x, r.bbox_max.y}}}},
            {"actuators", peaks},
            {"page",
             {{"paper", r.placement.paper.name},
              {"width_mm", r.placement.paper.width_mm},
              {"height_mm", r.placement.paper.height_mm},
              {"rotated", r.placement.rotated},
              {"scale", r.placement.scale},
              {"drawing_mm",
               {{"min", {r.placement.drawing_page.min.x, r.placement.drawing_page.min.y}},
                {"max", {r.placement.drawing_page.max.x, r.placement.drawing_page.max.y}}}}}},
            {"geometry", r.geometry},
            {"timing", r.timing.empty() ? nlohmann::json(nullptr) : nlohmann::json(r.timing)},
            {"bell_asymmetry", r.bell_asymmetry ? nlohmann::json(*r.bell_asymmetry) : nlohmann::json(nullptr)},
            {"input_deviation_mm", r.input_deviation_mm ? nlohmann::json(*r.input_deviation_mm) : nlohmann::json(nullptr)},
            {"input_deviation_p99_mm", r.input_deviation_p99_mm ? nlohmann::json(*r.input_deviation_p99_mm) : nlohmann::json(nullptr)},
            {"tolerance_mm", r.tolerance_mm},
            {"warnings", r.warnings},
            {"notes", r.notes},
            {"pen_downs", r.gestures},
            {"pen_changes", r.pen_changes},
            {"pauses", r.pauses},
            {"layers", [&] {
                 nlohmann::json a = nlohmann::json::array();
                 for (const auto& l : r.layers)
                     a.push_back({{"name", l.name}, {"pen", l.pen + 1}, {"pen_name", l.pen_name}, {"pen_downs", l.pen_downs},
                                  {"pen_down_mm", l.pen_down_mm}});
                 return a;
             }()},
            {"pens", [&] {
                 nlohmann::json a = nlohmann::json::array();
                 for (std::size_t i = 0; i < r.pens.size(); ++i) {
                     const Pen& p = r.pens[i];
                     nlohmann::json o{{"pen", i + 1}, {"name", p.name}, {"colour", p.colour}, {"width_mm", p.width_mm}};
                     if (p.speed_mm_s) o["speed_mm_s"] = *p.speed_mm_s;
                     if (p.down_percent) o["down_percent"] = *p.down_percent;
                     a.push_back(o);
                 }
                 return a;
             }()},
            {"unoptimised", r.unoptimised ? nlohmann::json{{"pen_downs", r.unoptimised->pen_downs}, {"pen_up_mm", r.unoptimised->pen_up_mm}}
                                          : nlohmann::json(nullptr)},
            {"not_drawn", [&] {
                 nlohmann::json counts = nlohmann::json::object();
                 for (const auto& [kind, count] : r.not_drawn) counts[kind] = count;
                 return counts;
             }()}};
    if (r.pen_path) out["pen_path"] = peak_json(*r.pen_path);
    return out;
}

}  // namespace ductus::motion
