#include "ductus/sim/machine_config.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>

#include "ductus/planner/errors.hpp"

namespace ductus::sim {

SimGrblOptions grbl_options_for(const motion::MachineProfile& m) {
    SimGrblOptions o;
    auto& s = o.settings.values;
    for (int i = 0; i < 2; ++i) {
        const motion::ActuatorLimits& a = m.actuators[static_cast<std::size_t>(i)];
        s[110 + i] = a.velocity * 60.0;
        s[120 + i] = m.gcode.acceleration > 0.0 ? m.gcode.acceleration : a.acceleration;
        if (a.steps_per_unit > 0.0) s[100 + i] = a.steps_per_unit;
    }
    s[11] = m.gcode.junction_deviation;
    o.dwell_step_s = m.gcode.dwell_step_s;
    o.dwell_overhead_s = m.gcode.dwell_overhead_s;
    o.start_latency_s = m.gcode.start_latency_s;
    o.min_step_rate = m.gcode.min_step_rate;
    s[130] = m.work_area.width();
    s[131] = m.work_area.height();
    o.envelope_min = {m.work_area.min.x, m.work_area.min.y, -s[132]};
    o.start_position = {m.home.x, m.home.y, 0.0};
    if (m.pen.kind == motion::PenKind::z_axis) {
        o.pen = PenSource::ZAxis;
        o.pen_z_threshold = 0.5 * (m.pen.up + m.pen.down);
        o.start_position = {m.home.x, m.home.y, m.pen.up};  // powered on with the pen raised
        s[112] = std::max(s[112], m.pen.z_feed);
        s[122] = m.pen.z_acceleration;
        if (m.pen.z_steps_per_mm > 0.0) s[102] = m.pen.z_steps_per_mm;
    } else {
        o.pen = PenSource::Spindle;
        o.pen_spindle_threshold = std::max(1.0, 0.5 * (m.pen.up + m.pen.down));
    }
    return o;
}

SimEbbOptions ebb_options_for(const motion::MachineProfile& m) {
    SimEbbOptions o;
    if (m.actuators[0].steps_per_unit > 0.0) o.steps_per_mm = m.actuators[0].steps_per_unit;
    return o;
}

void apply_setting_overrides(GrblSettings& settings, const std::vector<std::string>& overrides, const std::string& flag) {
    for (const std::string& o : overrides) {
        const std::string what = flag + " '" + o + "'";
        const auto eq = o.find('=');
        if (eq == std::string::npos || eq == 0 || eq + 1 == o.size()) throw InputError(what + ": expected N=VALUE, e.g. 10=3");
        const std::string name = o.substr(o[0] == '$' ? 1 : 0, eq - (o[0] == '$' ? 1 : 0));
        char* end = nullptr;
        const long n = std::strtol(name.c_str(), &end, 10);
        if (name.empty() || *end != '\0') throw InputError(what + ": '" + name + "' is no setting number");
        const double v = std::strtod(o.c_str() + eq + 1, &end);
        if (*end != '\0' || !std::isfinite(v)) throw InputError(what + ": '" + o.substr(eq + 1) + "' is no number");
        if (!settings.known(static_cast<int>(n))) throw InputError(what + ": GRBL 1.1 has no setting $" + name);
        if (v < 0) throw InputError(what + ": settings are never negative");
        if (GrblSettings::is_integer_setting(static_cast<int>(n)) && v != std::trunc(v))
            throw InputError(what + ": $" + name + " is an integer setting");
        settings.values[static_cast<int>(n)] = v;
    }
}

}  // namespace ductus::sim
