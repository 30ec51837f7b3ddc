#include "ductus/sim/machine_config.hpp"

#include <algorithm>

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

}  // namespace ductus::sim
