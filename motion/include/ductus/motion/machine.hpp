#pragma once
// A machine profile: what one plotter or arm can do. Value type, loaded from JSON (docs/machines.md);
// presets ship under data/machines/*.json and are compiled into the library.
#include <algorithm>
#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "ductus/motion/pens.hpp"
#include "ductus/planner/vec2.hpp"

namespace ductus::motion {

enum class KinematicsKind {
    cartesian,   ///< a = x, b = y
    corexy,      ///< mixed axis (CoreXY / H-bot / AxiDraw): a = x + y, b = x − y
    polargraph,  ///< a = |p − left anchor|, b = |p − right anchor|
    scara,       ///< two-link serial arm: a = shoulder angle q1, b = elbow angle q2 (rad)
    fivebar,     ///< parallel arm: a, b = the two motor angles (rad)
};

/// Geometry of the kinematics; only the fields of the chosen kind are used.
struct Kinematics {
    KinematicsKind kind = KinematicsKind::cartesian;
    // polargraph
    Vec2 anchor_left{0.0, 1000.0};
    Vec2 anchor_right{1000.0, 1000.0};
    // scara: base is the shoulder; fivebar: base is the midpoint between the two motors
    Vec2 base{0.0, 0.0};
    double link1 = 0.0;       ///< scara upper arm / fivebar proximal links (mm)
    double link2 = 0.0;       ///< scara forearm / fivebar distal links (mm)
    double motor_spacing = 0.0;  ///< fivebar: distance between the two motor axes (mm)
    int elbow = 1;            ///< scara: +1 elbow q2 > 0 ("left-handed" / counter-clockwise), −1 the other
    int branch_left = 1;      ///< fivebar: which intersection the left elbow takes (+1 outward, −1 inward)
    int branch_right = 1;     ///< fivebar: same for the right elbow
    friend bool operator==(const Kinematics&, const Kinematics&) = default;
};

/// Axis-aligned rectangle of allowed pen positions in machine millimetres (which way y runs on the
/// page: PageFrame).
struct WorkArea {
    Vec2 min{0.0, 0.0};
    Vec2 max{0.0, 0.0};
    [[nodiscard]] bool contains(Vec2 p, double slack = 1e-9) const {
        return p.x >= min.x - slack && p.x <= max.x + slack && p.y >= min.y - slack && p.y <= max.y + slack;
    }
    [[nodiscard]] double width() const { return max.x - min.x; }
    [[nodiscard]] double height() const { return max.y - min.y; }
    friend bool operator==(const WorkArea&, const WorkArea&) = default;
};

/// Limits of one actuator in its own unit (mm for linear/belt/cable, rad for rotary joints).
struct ActuatorLimits {
    std::string name;             ///< "x", "m1", "left", "q1", …
    std::string unit = "mm";      ///< "mm" or "rad"
    double velocity = 0.0;        ///< unit/s, > 0
    double acceleration = 0.0;    ///< unit/s², > 0
    double jerk = 0.0;            ///< unit/s³, > 0
    double steps_per_unit = 0.0;  ///< steps per mm (or per rad); 0 = not a stepper output
    friend bool operator==(const ActuatorLimits&, const ActuatorLimits&) = default;
};

enum class PenKind {
    servo,  ///< G-code spindle PWM: lower = "M3 S<down>", lift = "M5" (or "M3 S<up>" when up > 0)
    z_axis, ///< G-code Z axis: lower = "G1 Z<down> F<z_feed>", lift = "G0 Z<up>"
    ebb,    ///< EiBotBoard servo: SC,4 (up position) / SC,5 (down position) at set-up, SP,1 lift, SP,0 lower
    setpoint,  ///< arms: the pen state travels with every set-point
};

struct PenMechanism {
    PenKind kind = PenKind::servo;
    double up = 0.0;          ///< servo S value / Z height (mm) / EBB servo position
    double down = 0.0;        ///< same for pen down
    double z_feed = 600.0;    ///< mm/min, Z pen only
    double z_acceleration = 100.0;  ///< mm/s², Z pen only: the firmware's Z acceleration ($122)
    double z_steps_per_mm = 0.0;    ///< Z pen only: the firmware's Z steps/mm ($102); 0 = not known, not checked
    double lift_s = 0.15;     ///< settle time after lifting (s)
    double lower_s = 0.15;    ///< settle time after lowering (s)
    double servo_rate = 0.0;  ///< EBB: SC,11/SC,12 servo rate (0 = firmware default)
    // EBB pens may be given in axicli's percent scale ("up_percent", "down_percent" in the profile):
    // servo position = 9855 + percent × (27831 − 9855) / 100, in 83.3 ns units.
    friend bool operator==(const PenMechanism&, const PenMechanism&) = default;
};

enum class Dialect { grbl, marlin, ebb, setpoints };

/// How the firmware plans, used to segment G-code so that it follows the planned speed.
struct GcodeSettings {
    double junction_deviation = 0.01;  ///< mm (GRBL $11)
    double chord_tolerance = 0.005;    ///< mm, maximum distance of a G1 chord from the trajectory
    double acceleration = 0.0;         ///< mm/s² the firmware uses ($120/$121); 0 = the smallest actuator limit
    int planner_blocks = 15;           ///< look-ahead the firmware has
    double max_segment = 5.0;          ///< mm, upper bound on one G1 (keeps the look-ahead fed)
    double speed_tolerance = 0.1;      ///< largest planned speed change within one G1, relative to its feed
    double min_segment_s = 0.005;      ///< G1s shorter in time are not split for speed (the link must keep up)
    /// How the firmware runs G4 P: in steps of dwell_step_s, rounded up, plus dwell_overhead_s
    /// (GRBL 1.1 on a 16 MHz AVR: 50 ms steps, ≈ 1 ms; 0 for firmware that dwells exactly).
    double dwell_step_s = 0.0;
    double dwell_overhead_s = 0.0;
    /// After a G4 the firmware starts the next move this late: it parses the lines buffered during
    /// the dwell before it starts the cycle (GRBL 1.1 on a 16 MHz AVR: 10–14 ms measured).
    double start_latency_s = 0.0;
    /// Slowest step rate of a block's busiest axis, steps/s: a G1 planned slower runs at this
    /// rate (GRBL 1.1 with AMASS on a 16 MHz AVR: 16 MHz / (0xFFFF·8) ≈ 30.5 steps/s). 0: none.
    double min_step_rate = 0.0;
    friend bool operator==(const GcodeSettings&, const GcodeSettings&) = default;
};

struct EbbSettings {
    int microstepping = 1;       ///< EM argument: 1 = 1/16, 2 = 1/8, 3 = 1/4, 4 = 1/2, 5 = full
    double min_move_ms = 2.0;    ///< shortest SM move (gap-free streaming)
    double max_move_ms = 50.0;   ///< longest SM move while drawing (chord tolerance also applies)
    double chord_tolerance = 0.02;  ///< mm
    friend bool operator==(const EbbSettings&, const EbbSettings&) = default;
};

/// A hobby servo's calibration (set-point arms, sent to the firmware at connect): the pulse at two
/// known joint values (the slope's sign is the direction) and the pulse limits it is never driven beyond.
struct ServoCalibration {
    double q0 = 0;          ///< joint value (the actuator's unit) …
    double pulse0_us = 0;   ///< … and its pulse
    double q1 = 0;
    double pulse1_us = 0;
    double min_us = 0;
    double max_us = 0;
    friend bool operator==(const ServoCalibration&, const ServoCalibration&) = default;
};

struct SetpointSettings {
    double rate_hz = 200.0;  ///< fixed output rate
    /// Joint servos, one per actuator, or none (the firmware keeps its built-in calibration).
    std::vector<ServoCalibration> servos;
    double pen_up_us = 1000;    ///< pen servo pulses (with servos)
    double pen_down_us = 1600;
    friend bool operator==(const SetpointSettings&, const SetpointSettings&) = default;
};

/// Limits on the pen's own motion in the page plane, whatever each motor does: what a driver like
/// axicli bounds on an AxiDraw (speed and acceleration along the path, in every direction), next
/// to the motors' own limits (the EiBotBoard's step rate). 0 = no such limit.
struct PenPathLimits {
    double velocity = 0.0;      ///< mm/s
    double acceleration = 0.0;  ///< mm/s²
    /// mm: the driver's own cornering (GRBL's junction model, v² = a·δ·sin(θ/2)/(1 − sin(θ/2)), with
    /// the acceleration above): axicli's `cornering` 10 is δ = 10/5000 in = 0.0508 mm. 0 = the
    /// G-code block's junction_deviation.
    double junction_deviation = 0.0;
    [[nodiscard]] bool any() const { return velocity > 0.0 || acceleration > 0.0; }
    friend bool operator==(const PenPathLimits&, const PenPathLimits&) = default;
};

/// Pen-up travel between gestures: a straight line in x, y with a trapezoidal speed profile.
struct TravelSettings {
    double velocity = 100.0;      ///< mm/s
    double acceleration = 1000.0; ///< mm/s²
    friend bool operator==(const TravelSettings&, const TravelSettings&) = default;
};

/// How the paper lies on the machine, from the machine's own documentation: machine +y runs down
/// the page (toward the front) with the page's top-left corner at `origin` (AxiDraw/EBB), or up
/// the page with its bottom-left (front-left) corner at `origin` (GRBL and Marlin plotters, whose
/// +Y points away from the operator; polargraphs and arms in their kinematics' own frame).
struct PageFrame {
    bool y_down = false;
    Vec2 origin{0.0, 0.0};  ///< machine mm of the page's top-left (y_down) or bottom-left corner
    friend bool operator==(const PageFrame&, const PageFrame&) = default;
};

/// Where the pen waits while the user changes it (pens.hpp), and the pens the machine has.
struct PenChangeSettings {
    std::optional<Vec2> park;  ///< machine mm; default: home
    std::vector<Pen> pens;     ///< the machine's pen table (a --pens file replaces it)
    friend bool operator==(const PenChangeSettings&, const PenChangeSettings&) = default;
};

struct MachineProfile {
    std::string name;
    std::string description;
    Kinematics kinematics;
    WorkArea work_area;
    std::array<ActuatorLimits, 2> actuators;
    PenMechanism pen;
    Dialect dialect = Dialect::grbl;
    GcodeSettings gcode;
    EbbSettings ebb;
    SetpointSettings setpoints;
    TravelSettings travel;
    PenPathLimits pen_path;  ///< pen-down limits along the path (JSON "pen_path")
    PageFrame page;
    PenChangeSettings pen_change;
    Vec2 home{0.0, 0.0};  ///< where the program starts and ends (machine mm)
    [[nodiscard]] Vec2 park() const { return pen_change.park.value_or(home); }
    /// The acceleration a G-code firmware plans with: gcode.acceleration, else the smaller actuator limit.
    [[nodiscard]] double firmware_acceleration() const {
        return gcode.acceleration > 0.0 ? gcode.acceleration : std::min(actuators[0].acceleration, actuators[1].acceleration);
    }
    friend bool operator==(const MachineProfile&, const MachineProfile&) = default;
};

/// A preset name (see preset_names()) or a path to a JSON profile. InputError naming the field
/// (e.g. "machine 'x.json': actuators[1].velocity must be > 0") or listing the presets.
MachineProfile load_machine(std::string_view name_or_path);
/// Parses and validates one profile; `source` names it in messages.
MachineProfile parse_machine(std::string_view json_text, std::string_view source);
MachineProfile machine_from_json(const nlohmann::json& j, std::string_view source);
nlohmann::json machine_to_json(const MachineProfile& m);
/// Throws InputError naming the field for any inconsistent value.
void validate(const MachineProfile& m, std::string_view source = "machine");

/// AxiDraw pen heights: axicli's percent scale (0 … 100 %) ↔ EBB servo positions (9855 … 27831).
double ebb_servo_from_percent(double percent);
double ebb_servo_percent(double position);

/// The presets compiled in, in listing order.
std::vector<std::string> preset_names();
MachineProfile preset(std::string_view name);

std::string_view to_string(KinematicsKind k);
std::string_view to_string(PenKind k);
std::string_view to_string(Dialect d);

}  // namespace ductus::motion
