#include "ductus/motion/machine.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <iterator>
#include <set>

#include <nlohmann/json.hpp>

#include "ductus/motion/kinematics.hpp"
#include "ductus/planner/errors.hpp"
#include "machine_presets.hpp"

namespace ductus::motion {
namespace {

using nlohmann::json;

[[noreturn]] void fail(std::string_view source, const std::string& field, const std::string& what) {
    throw InputError("machine '" + std::string(source) + "': " + field + " " + what);
}

std::string fmt(double v) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%g", v);
    return buf;
}

/// Reads JSON objects field by field; unknown keys are refused so typos do not pass silently.
class Reader {
public:
    Reader(const json& j, std::string_view source, std::string path) : j_(j), source_(source), path_(std::move(path)) {
        if (!j_.is_object()) fail(source_, path_.empty() ? "the profile" : path_, "must be a JSON object");
    }
    std::string field(std::string_view key) const { return path_.empty() ? std::string(key) : path_ + "." + std::string(key); }
    const json* find(std::string_view key) {
        seen_.insert(std::string(key));
        const auto it = j_.find(std::string(key));
        return it == j_.end() ? nullptr : &*it;
    }
    double number(std::string_view key, double fallback, bool required = false) {
        const json* v = find(key);
        if (!v) {
            if (required) fail(source_, field(key), "is required");
            return fallback;
        }
        if (!v->is_number()) fail(source_, field(key), "must be a number");
        const double d = v->get<double>();
        if (!std::isfinite(d)) fail(source_, field(key), "must be finite");
        return d;
    }
    int integer(std::string_view key, int fallback) {
        const double d = number(key, fallback);
        if (d != std::floor(d) || std::abs(d) > 1e9) fail(source_, field(key), "must be an integer");
        return static_cast<int>(d);
    }
    std::string string(std::string_view key, std::string fallback, bool required = false) {
        const json* v = find(key);
        if (!v) {
            if (required) fail(source_, field(key), "is required");
            return fallback;
        }
        if (!v->is_string()) fail(source_, field(key), "must be a string");
        return v->get<std::string>();
    }
    Vec2 point(std::string_view key, Vec2 fallback, bool required = false) {
        const json* v = find(key);
        if (!v) {
            if (required) fail(source_, field(key), "is required");
            return fallback;
        }
        if (!v->is_array() || v->size() != 2 || !(*v)[0].is_number() || !(*v)[1].is_number())
            fail(source_, field(key), "must be [x, y] in mm");
        const Vec2 p{(*v)[0].get<double>(), (*v)[1].get<double>()};
        if (!std::isfinite(p.x) || !std::isfinite(p.y)) fail(source_, field(key), "must be finite");
        return p;
    }
    template <typename E>
    E choice(std::string_view key, std::initializer_list<std::pair<const char*, E>> options, E fallback, bool required = false) {
        const std::string s = string(key, "", required);
        if (s.empty() && !required && !find(key)) return fallback;
        std::string names;
        for (const auto& [name, value] : options) {
            if (s == name) return value;
            names += names.empty() ? name : std::string(", ") + name;
        }
        fail(source_, field(key), "must be one of " + names + ", got '" + s + "'");
    }
    void finish() const {
        for (const auto& [key, value] : j_.items()) {
            (void)value;
            if (!seen_.count(key)) fail(source_, field(key), "is not a known field (see docs/machines.md)");
        }
    }

private:
    const json& j_;
    std::string_view source_;
    std::string path_;
    std::set<std::string> seen_;
};

void positive(std::string_view source, const std::string& field, double v) {
    if (!(v > 0.0) || !std::isfinite(v)) fail(source, field, "must be > 0, got " + fmt(v));
}
void non_negative(std::string_view source, const std::string& field, double v) {
    if (!(v >= 0.0) || !std::isfinite(v)) fail(source, field, "must be ≥ 0, got " + fmt(v));
}
void sign(std::string_view source, const std::string& field, int v) {
    if (v != 1 && v != -1) fail(source, field, "must be +1 or -1, got " + std::to_string(v));
}

json point_json(Vec2 p) { return json::array({p.x, p.y}); }

}  // namespace

std::string_view to_string(KinematicsKind k) {
    switch (k) {
        case KinematicsKind::cartesian: return "cartesian";
        case KinematicsKind::corexy: return "corexy";
        case KinematicsKind::polargraph: return "polargraph";
        case KinematicsKind::scara: return "scara";
        case KinematicsKind::fivebar: return "fivebar";
    }
    return "?";
}
std::string_view to_string(PenKind k) {
    switch (k) {
        case PenKind::servo: return "servo";
        case PenKind::z_axis: return "z_axis";
        case PenKind::ebb: return "ebb";
        case PenKind::setpoint: return "setpoint";
    }
    return "?";
}
std::string_view to_string(Dialect d) {
    switch (d) {
        case Dialect::grbl: return "grbl";
        case Dialect::marlin: return "marlin";
        case Dialect::ebb: return "ebb";
        case Dialect::setpoints: return "setpoints";
    }
    return "?";
}

MachineProfile machine_from_json(const json& j, std::string_view source) {
    MachineProfile m;
    Reader r(j, source, "");
    m.name = r.string("name", "", true);
    m.description = r.string("description", "");
    m.dialect = r.choice<Dialect>("dialect",
                                  {{"grbl", Dialect::grbl}, {"marlin", Dialect::marlin}, {"ebb", Dialect::ebb},
                                   {"setpoints", Dialect::setpoints}},
                                  Dialect::grbl, true);
    m.home = r.point("home", m.home);
    if (m.dialect == Dialect::grbl) {
        // GRBL 1.1 on a 16 MHz AVR (measured, DESIGN §7): G4 in 50 ms steps rounded up, plus ≈ 1 ms.
        m.gcode.dwell_step_s = 0.05;
        m.gcode.dwell_overhead_s = 0.001;
        m.gcode.start_latency_s = 0.012;
        // stepper.c: with AMASS the slowest timer period is 0xFFFF cycles at level 3 (÷8).
        m.gcode.min_step_rate = 16e6 / (65535.0 * 8.0);
    }
    if (r.find("format")) {
        const json& f = j.at("format");
        if (f != "ductus-machine") fail(source, "format", "must be \"ductus-machine\" when present");
    }
    if (r.find("version")) {
        if (j.at("version") != 1) fail(source, "version", "must be 1 when present");
    }
    {
        const json* k = r.find("kinematics");
        if (!k) fail(source, "kinematics", "is required");
        Reader kr(*k, source, "kinematics");
        Kinematics& g = m.kinematics;
        g.kind = kr.choice<KinematicsKind>("kind",
                                           {{"cartesian", KinematicsKind::cartesian}, {"corexy", KinematicsKind::corexy},
                                            {"polargraph", KinematicsKind::polargraph}, {"scara", KinematicsKind::scara},
                                            {"fivebar", KinematicsKind::fivebar}},
                                           KinematicsKind::cartesian, true);
        const bool polar = g.kind == KinematicsKind::polargraph;
        const bool scara = g.kind == KinematicsKind::scara;
        const bool five = g.kind == KinematicsKind::fivebar;
        if (polar) {
            g.anchor_left = kr.point("anchor_left", {}, true);
            g.anchor_right = kr.point("anchor_right", {}, true);
        }
        if (scara || five) {
            g.base = kr.point("base", g.base);
            g.link1 = kr.number("link1", 0, true);
            g.link2 = kr.number("link2", 0, true);
        }
        if (scara) g.elbow = kr.integer("elbow", 1);
        if (five) {
            g.motor_spacing = kr.number("motor_spacing", 0, true);
            g.branch_left = kr.integer("branch_left", 1);
            g.branch_right = kr.integer("branch_right", 1);
        }
        kr.finish();
    }
    {
        const json* w = r.find("work_area");
        if (!w) fail(source, "work_area", "is required");
        Reader wr(*w, source, "work_area");
        m.work_area.min = wr.point("min", {}, true);
        m.work_area.max = wr.point("max", {}, true);
        wr.finish();
    }
    {
        const json* a = r.find("actuators");
        if (!a) fail(source, "actuators", "is required");
        if (!a->is_array() || a->size() != 2) fail(source, "actuators", "must be an array of exactly two actuators");
        for (std::size_t i = 0; i < 2; ++i) {
            Reader ar((*a)[i], source, "actuators[" + std::to_string(i) + "]");
            ActuatorLimits& l = m.actuators[i];
            l.name = ar.string("name", "", true);
            l.unit = ar.string("unit", "mm");
            l.velocity = ar.number("velocity", 0, true);
            l.acceleration = ar.number("acceleration", 0, true);
            l.jerk = ar.number("jerk", 0, true);
            l.steps_per_unit = ar.number("steps_per_unit", 0);
            ar.finish();
        }
    }
    {
        const json* p = r.find("pen");
        if (!p) fail(source, "pen", "is required");
        Reader pr(*p, source, "pen");
        PenMechanism& pen = m.pen;
        pen.kind = pr.choice<PenKind>("kind",
                                      {{"servo", PenKind::servo}, {"z_axis", PenKind::z_axis}, {"ebb", PenKind::ebb},
                                       {"setpoint", PenKind::setpoint}},
                                      PenKind::servo, true);
        pen.up = pr.number("up", pen.up);
        pen.down = pr.number("down", pen.down);
        for (const auto& [key, value] : {std::pair{"up_percent", &pen.up}, std::pair{"down_percent", &pen.down}}) {
            if (!pr.find(key)) continue;
            if (pen.kind != PenKind::ebb) fail(source, std::string("pen.") + key, "applies to ebb pens only");
            const double percent = pr.number(key, 0.0);
            if (percent < 0.0 || percent > 100.0) fail(source, std::string("pen.") + key, "must be within 0…100 %");
            *value = std::round(ebb_servo_from_percent(percent));
        }
        pen.z_feed = pr.number("z_feed", pen.z_feed);
        pen.z_acceleration = pr.number("z_acceleration", pen.z_acceleration);
        pen.z_steps_per_mm = pr.number("z_steps_per_mm", pen.z_steps_per_mm);
        pen.lift_s = pr.number("lift_s", pen.lift_s);
        pen.lower_s = pr.number("lower_s", pen.lower_s);
        pen.servo_rate = pr.number("servo_rate", pen.servo_rate);
        pr.finish();
    }
    if (const json* g = r.find("gcode")) {
        Reader gr(*g, source, "gcode");
        m.gcode.junction_deviation = gr.number("junction_deviation", m.gcode.junction_deviation);
        m.gcode.chord_tolerance = gr.number("chord_tolerance", m.gcode.chord_tolerance);
        m.gcode.acceleration = gr.number("acceleration", m.gcode.acceleration);
        m.gcode.planner_blocks = gr.integer("planner_blocks", m.gcode.planner_blocks);
        m.gcode.max_segment = gr.number("max_segment", m.gcode.max_segment);
        m.gcode.speed_tolerance = gr.number("speed_tolerance", m.gcode.speed_tolerance);
        m.gcode.min_segment_s = gr.number("min_segment_s", m.gcode.min_segment_s);
        m.gcode.dwell_step_s = gr.number("dwell_step_s", m.gcode.dwell_step_s);
        m.gcode.dwell_overhead_s = gr.number("dwell_overhead_s", m.gcode.dwell_overhead_s);
        m.gcode.start_latency_s = gr.number("start_latency_s", m.gcode.start_latency_s);
        m.gcode.min_step_rate = gr.number("min_step_rate", m.gcode.min_step_rate);
        gr.finish();
    }
    if (const json* e = r.find("ebb")) {
        Reader er(*e, source, "ebb");
        m.ebb.microstepping = er.integer("microstepping", m.ebb.microstepping);
        m.ebb.min_move_ms = er.number("min_move_ms", m.ebb.min_move_ms);
        m.ebb.max_move_ms = er.number("max_move_ms", m.ebb.max_move_ms);
        m.ebb.chord_tolerance = er.number("chord_tolerance", m.ebb.chord_tolerance);
        er.finish();
    }
    if (const json* s = r.find("setpoints")) {
        Reader sr(*s, source, "setpoints");
        m.setpoints.rate_hz = sr.number("rate_hz", m.setpoints.rate_hz);
        if (const json* sv = sr.find("servos")) {
            if (!sv->is_array() || sv->size() != 2) fail(source, "setpoints.servos", "must be an array of exactly two servos (q1, q2)");
            for (std::size_t i = 0; i < 2; ++i) {
                Reader vr((*sv)[i], source, "setpoints.servos[" + std::to_string(i) + "]");
                ServoCalibration c;
                c.q0 = vr.number("q0", 0, true);
                c.pulse0_us = vr.number("pulse0_us", 0, true);
                c.q1 = vr.number("q1", 0, true);
                c.pulse1_us = vr.number("pulse1_us", 0, true);
                c.min_us = vr.number("min_us", 0, true);
                c.max_us = vr.number("max_us", 0, true);
                vr.finish();
                m.setpoints.servos.push_back(c);
            }
        }
        m.setpoints.pen_up_us = sr.number("pen_up_us", m.setpoints.pen_up_us);
        m.setpoints.pen_down_us = sr.number("pen_down_us", m.setpoints.pen_down_us);
        sr.finish();
    }
    if (const json* pg = r.find("page")) {
        Reader gr(*pg, source, "page");
        m.page.y_down = gr.choice<bool>("y", {{"up", false}, {"down", true}}, false);
        m.page.origin = gr.point("origin", m.page.origin);
        gr.finish();
    }
    if (const json* pc = r.find("pen_change")) {
        Reader cr(*pc, source, "pen_change");
        if (cr.find("park")) m.pen_change.park = cr.point("park", {});
        if (const json* pens = cr.find("pens")) m.pen_change.pens = parse_pens(*pens, std::string(source) + ": pen_change");
        cr.finish();
    }
    if (const json* t = r.find("travel")) {
        Reader tr(*t, source, "travel");
        m.travel.velocity = tr.number("velocity", m.travel.velocity);
        m.travel.acceleration = tr.number("acceleration", m.travel.acceleration);
        tr.finish();
    }
    if (const json* pp = r.find("pen_path")) {
        Reader pr(*pp, source, "pen_path");
        m.pen_path.velocity = pr.number("velocity", m.pen_path.velocity);
        m.pen_path.acceleration = pr.number("acceleration", m.pen_path.acceleration);
        m.pen_path.junction_deviation = pr.number("junction_deviation", m.pen_path.junction_deviation);
        pr.finish();
    }
    r.finish();
    validate(m, source);
    return m;
}

void validate(const MachineProfile& m, std::string_view source) {
    if (m.name.empty()) fail(source, "name", "must not be empty");
    const WorkArea& w = m.work_area;
    if (!(w.max.x > w.min.x)) fail(source, "work_area.max", "x must be greater than work_area.min x");
    if (!(w.max.y > w.min.y)) fail(source, "work_area.max", "y must be greater than work_area.min y");
    const Kinematics& k = m.kinematics;
    switch (k.kind) {
        case KinematicsKind::polargraph:
            if (distance(k.anchor_left, k.anchor_right) <= 0.0)
                fail(source, "kinematics.anchor_right", "must differ from kinematics.anchor_left");
            if (w.max.y >= std::min(k.anchor_left.y, k.anchor_right.y))
                fail(source, "work_area.max", "y must lie below both anchors (the pen hangs from the cables)");
            break;
        case KinematicsKind::scara:
            positive(source, "kinematics.link1", k.link1);
            positive(source, "kinematics.link2", k.link2);
            sign(source, "kinematics.elbow", k.elbow);
            break;
        case KinematicsKind::fivebar:
            positive(source, "kinematics.link1", k.link1);
            positive(source, "kinematics.link2", k.link2);
            positive(source, "kinematics.motor_spacing", k.motor_spacing);
            sign(source, "kinematics.branch_left", k.branch_left);
            sign(source, "kinematics.branch_right", k.branch_right);
            break;
        default: break;
    }
    const bool rotary = k.kind == KinematicsKind::scara || k.kind == KinematicsKind::fivebar;
    for (std::size_t i = 0; i < 2; ++i) {
        const ActuatorLimits& a = m.actuators[i];
        const std::string f = "actuators[" + std::to_string(i) + "]";
        if (a.name.empty()) fail(source, f + ".name", "must not be empty");
        if (a.unit != (rotary ? "rad" : "mm"))
            fail(source, f + ".unit", std::string("must be \"") + (rotary ? "rad" : "mm") + "\" for " +
                                          std::string(to_string(k.kind)) + " kinematics, got \"" + a.unit + "\"");
        positive(source, f + ".velocity", a.velocity);
        positive(source, f + ".acceleration", a.acceleration);
        positive(source, f + ".jerk", a.jerk);
        non_negative(source, f + ".steps_per_unit", a.steps_per_unit);
    }
    if (m.actuators[0].name == m.actuators[1].name) fail(source, "actuators[1].name", "must differ from actuators[0].name");
    const PenMechanism& p = m.pen;
    non_negative(source, "pen.lift_s", p.lift_s);
    non_negative(source, "pen.lower_s", p.lower_s);
    const bool gcode = m.dialect == Dialect::grbl || m.dialect == Dialect::marlin;
    if (gcode && p.kind != PenKind::servo && p.kind != PenKind::z_axis)
        fail(source, "pen.kind", "must be servo or z_axis for the " + std::string(to_string(m.dialect)) + " dialect");
    if (m.dialect == Dialect::ebb && p.kind != PenKind::ebb) fail(source, "pen.kind", "must be ebb for the ebb dialect");
    if (m.dialect == Dialect::setpoints && p.kind != PenKind::setpoint)
        fail(source, "pen.kind", "must be setpoint for the setpoints dialect");
    if (p.kind == PenKind::servo && (p.down < 0 || p.up < 0)) fail(source, "pen.down", "servo S values must be ≥ 0");
    if (p.kind == PenKind::z_axis) {
        positive(source, "pen.z_feed", p.z_feed);
        positive(source, "pen.z_acceleration", p.z_acceleration);
        non_negative(source, "pen.z_steps_per_mm", p.z_steps_per_mm);
    }
    if (p.kind == PenKind::ebb) {
        for (const auto& [name, v] : {std::pair{"pen.up", p.up}, std::pair{"pen.down", p.down}})
            if (v < 1 || v > 65535 || v != std::floor(v)) fail(source, name, "must be an EBB servo position 1…65535");
        non_negative(source, "pen.servo_rate", p.servo_rate);
    }
    if (gcode) {
        positive(source, "gcode.junction_deviation", m.gcode.junction_deviation);
        positive(source, "gcode.chord_tolerance", m.gcode.chord_tolerance);
        non_negative(source, "gcode.acceleration", m.gcode.acceleration);
        positive(source, "gcode.max_segment", m.gcode.max_segment);
        positive(source, "gcode.speed_tolerance", m.gcode.speed_tolerance);
        non_negative(source, "gcode.min_segment_s", m.gcode.min_segment_s);
        non_negative(source, "gcode.dwell_step_s", m.gcode.dwell_step_s);
        non_negative(source, "gcode.dwell_overhead_s", m.gcode.dwell_overhead_s);
        non_negative(source, "gcode.start_latency_s", m.gcode.start_latency_s);
        non_negative(source, "gcode.min_step_rate", m.gcode.min_step_rate);
        if (m.gcode.planner_blocks < 1) fail(source, "gcode.planner_blocks", "must be ≥ 1");
    }
    if (m.dialect == Dialect::ebb) {
        if (m.ebb.microstepping < 1 || m.ebb.microstepping > 5) fail(source, "ebb.microstepping", "must be 1…5 (EM argument)");
        if (!(m.ebb.min_move_ms >= 2.0)) fail(source, "ebb.min_move_ms", "must be ≥ 2 (shorter SM moves leave gaps)");
        if (!(m.ebb.max_move_ms >= m.ebb.min_move_ms)) fail(source, "ebb.max_move_ms", "must be ≥ ebb.min_move_ms");
        positive(source, "ebb.chord_tolerance", m.ebb.chord_tolerance);
        for (std::size_t i = 0; i < 2; ++i) {
            const ActuatorLimits& a = m.actuators[i];
            const std::string f = "actuators[" + std::to_string(i) + "]";
            positive(source, f + ".steps_per_unit", a.steps_per_unit);
            if (a.velocity * a.steps_per_unit > 25000.0)
                fail(source, f + ".velocity", "× steps_per_unit exceeds the EBB's 25000 steps/s");
        }
    }
    if (m.dialect == Dialect::setpoints) {
        const double r = m.setpoints.rate_hz;
        if (!(r >= 1.0 && r <= 10000.0)) fail(source, "setpoints.rate_hz", "must be within 1…10000 Hz, got " + fmt(r));
        for (std::size_t i = 0; i < m.setpoints.servos.size(); ++i) {
            const ServoCalibration& c = m.setpoints.servos[i];
            const std::string f = "setpoints.servos[" + std::to_string(i) + "]";
            if (c.q0 == c.q1) fail(source, f + ".q1", "must differ from q0 (two known joint values), both are " + fmt(c.q0));
            if (c.pulse0_us == c.pulse1_us) fail(source, f + ".pulse1_us", "must differ from pulse0_us, both are " + fmt(c.pulse0_us));
            if (!(c.min_us > 0 && c.min_us < c.max_us && c.max_us < 20000))
                fail(source, f, "needs 0 < min_us < max_us < 20000 µs, got " + fmt(c.min_us) + " and " + fmt(c.max_us));
        }
        for (const auto& [key, v] : {std::pair{"pen_up_us", m.setpoints.pen_up_us}, std::pair{"pen_down_us", m.setpoints.pen_down_us}}) {
            if (!(v > 0 && v < 20000)) fail(source, std::string("setpoints.") + key, "must be within 0…20000 µs, got " + fmt(v));
        }
    }
    positive(source, "travel.velocity", m.travel.velocity);
    positive(source, "travel.acceleration", m.travel.acceleration);
    for (const auto& [key, v] : {std::pair{"pen_path.velocity", m.pen_path.velocity}, std::pair{"pen_path.acceleration", m.pen_path.acceleration},
                                 std::pair{"pen_path.junction_deviation", m.pen_path.junction_deviation}})
        if (!(v >= 0.0) || !std::isfinite(v)) fail(source, key, "must be ≥ 0 (0 = no limit), got " + fmt(v));
    if (!w.contains(m.home)) fail(source, "home", "must lie inside the work area");
    if (m.pen_change.park) {
        if (!w.contains(*m.pen_change.park)) fail(source, "pen_change.park", "must lie inside the work area");
        if (const std::string why = unreachable_reason(k, *m.pen_change.park); !why.empty())
            fail(source, "pen_change.park", "is not reachable: " + why);
    }
    if (const std::string why = unreachable_reason(k, m.home); !why.empty()) fail(source, "home", "is not reachable: " + why);
}

MachineProfile parse_machine(std::string_view json_text, std::string_view source) {
    json j;
    try {
        j = json::parse(json_text);
    } catch (const json::parse_error& e) {
        throw InputError("machine '" + std::string(source) + "': not valid JSON: " + e.what());
    } catch (const json::exception& e) {
        // out_of_range 406: a number literal beyond double (1e999) is not a parse_error.
        throw InputError("machine '" + std::string(source) + "': not valid JSON: " + e.what());
    }
    return machine_from_json(j, source);
}

json machine_to_json(const MachineProfile& m) {
    json j;
    j["format"] = "ductus-machine";
    j["version"] = 1;
    j["name"] = m.name;
    j["description"] = m.description;
    j["dialect"] = to_string(m.dialect);
    const Kinematics& k = m.kinematics;
    json kin{{"kind", to_string(k.kind)}};
    if (k.kind == KinematicsKind::polargraph) {
        kin["anchor_left"] = point_json(k.anchor_left);
        kin["anchor_right"] = point_json(k.anchor_right);
    }
    if (k.kind == KinematicsKind::scara || k.kind == KinematicsKind::fivebar) {
        kin["base"] = point_json(k.base);
        kin["link1"] = k.link1;
        kin["link2"] = k.link2;
    }
    if (k.kind == KinematicsKind::scara) kin["elbow"] = k.elbow;
    if (k.kind == KinematicsKind::fivebar) {
        kin["motor_spacing"] = k.motor_spacing;
        kin["branch_left"] = k.branch_left;
        kin["branch_right"] = k.branch_right;
    }
    j["kinematics"] = kin;
    j["work_area"] = {{"min", point_json(m.work_area.min)}, {"max", point_json(m.work_area.max)}};
    j["home"] = point_json(m.home);
    j["actuators"] = json::array();
    for (const ActuatorLimits& a : m.actuators)
        j["actuators"].push_back({{"name", a.name}, {"unit", a.unit}, {"velocity", a.velocity},
                                  {"acceleration", a.acceleration}, {"jerk", a.jerk}, {"steps_per_unit", a.steps_per_unit}});
    j["pen"] = {{"kind", to_string(m.pen.kind)}, {"up", m.pen.up},         {"down", m.pen.down},
                {"z_feed", m.pen.z_feed}, {"z_acceleration", m.pen.z_acceleration},
                {"z_steps_per_mm", m.pen.z_steps_per_mm}, {"lift_s", m.pen.lift_s}, {"lower_s", m.pen.lower_s},
                {"servo_rate", m.pen.servo_rate}};
    j["gcode"] = {{"junction_deviation", m.gcode.junction_deviation}, {"chord_tolerance", m.gcode.chord_tolerance},
                  {"acceleration", m.gcode.acceleration}, {"planner_blocks", m.gcode.planner_blocks},
                  {"max_segment", m.gcode.max_segment}, {"speed_tolerance", m.gcode.speed_tolerance},
                  {"min_segment_s", m.gcode.min_segment_s}, {"dwell_step_s", m.gcode.dwell_step_s},
                  {"dwell_overhead_s", m.gcode.dwell_overhead_s}, {"start_latency_s", m.gcode.start_latency_s},
                  {"min_step_rate", m.gcode.min_step_rate}};
    j["ebb"] = {{"microstepping", m.ebb.microstepping}, {"min_move_ms", m.ebb.min_move_ms},
                {"max_move_ms", m.ebb.max_move_ms}, {"chord_tolerance", m.ebb.chord_tolerance}};
    j["setpoints"] = {{"rate_hz", m.setpoints.rate_hz}};
    if (!m.setpoints.servos.empty()) {
        json sv = json::array();
        for (const ServoCalibration& c : m.setpoints.servos) {
            sv.push_back({{"q0", c.q0}, {"pulse0_us", c.pulse0_us}, {"q1", c.q1}, {"pulse1_us", c.pulse1_us},
                          {"min_us", c.min_us}, {"max_us", c.max_us}});
        }
        j["setpoints"]["servos"] = sv;
        j["setpoints"]["pen_up_us"] = m.setpoints.pen_up_us;
        j["setpoints"]["pen_down_us"] = m.setpoints.pen_down_us;
    }
    j["travel"] = {{"velocity", m.travel.velocity}, {"acceleration", m.travel.acceleration}};
    if (m.pen_path.any() || m.pen_path.junction_deviation > 0.0)
        j["pen_path"] = {{"velocity", m.pen_path.velocity},
                         {"acceleration", m.pen_path.acceleration},
                         {"junction_deviation", m.pen_path.junction_deviation}};
    j["page"] = {{"y", m.page.y_down ? "down" : "up"}, {"origin", point_json(m.page.origin)}};
    if (m.pen_change.park || !m.pen_change.pens.empty()) {
        json pc = json::object();
        if (m.pen_change.park) pc["park"] = point_json(*m.pen_change.park);
        if (!m.pen_change.pens.empty()) {
            pc["pens"] = json::array();
            for (const Pen& p : m.pen_change.pens) {
                json o{{"name", p.name}};
                if (!p.colour.empty()) o["colour"] = p.colour;
                if (p.width_mm > 0) o["width_mm"] = p.width_mm;
                if (p.speed_mm_s) o["speed_mm_s"] = *p.speed_mm_s;
                if (p.down_percent) o["down_percent"] = *p.down_percent;
                if (!p.layers.empty()) o["layers"] = p.layers;
                pc["pens"].push_back(o);
            }
        }
        j["pen_change"] = pc;
    }
    return j;
}

double ebb_servo_from_percent(double percent) { return 9855.0 + percent * (27831.0 - 9855.0) / 100.0; }
double ebb_servo_percent(double position) { return (position - 9855.0) * 100.0 / (27831.0 - 9855.0); }

std::vector<std::string> preset_names() {
    std::vector<std::string> names;
    for (const auto& p : detail::preset_texts()) names.emplace_back(p.name);
    std::sort(names.begin(), names.end());  // by name, so "axidraw" comes before its other models (file order has "axidraw-a1.json" first)
    return names;
}

MachineProfile preset(std::string_view name) {
    for (const auto& p : detail::preset_texts())
        if (p.name == name) return parse_machine(p.json, std::string(name) + ".json (preset)");
    std::string list;
    for (const auto& n : preset_names()) list += (list.empty() ? "" : ", ") + n;
    throw InputError("unknown machine '" + std::string(name) + "'; presets: " + list + " (or give a JSON profile's path)");
}

MachineProfile load_machine(std::string_view name_or_path) {
    const std::string arg(name_or_path);
    for (const auto& p : detail::preset_texts())
        if (p.name == arg) return preset(arg);
    const std::filesystem::path path(arg);
    std::error_code ec;
    if (std::filesystem::is_regular_file(path, ec)) {
        std::ifstream in(path, std::ios::binary);
        if (!in) throw InputError("machine '" + arg + "': cannot be read");
        const std::string text{std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
        return parse_machine(text, arg);
    }
    if (arg.find('/') != std::string::npos || path.extension() == ".json")
        throw InputError("machine '" + arg + "': no such file");
    return preset(arg);  // throws the "unknown machine" message listing the presets
}

}  // namespace ductus::motion
