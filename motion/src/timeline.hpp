#pragma once
// The program's plan before any dialect: phases (pen lift/lower, pen-up travel, drawing) on the
// program clock. Every emitter walks the same phases, so all formats share layout and timing.
#include <cstdint>
#include <vector>

#include "ductus/motion/compile.hpp"

namespace ductus::motion::detail {

/// pause: waiting for the user (pen change, layer pause, next copy), no time on the program clock;
/// wait: a timed delay the drawing asks for (AxiDraw's +D, --copy-delay).
enum class PhaseKind { pen_up, pen_down, travel, draw, pause, wait };

/// Trapezoidal (or triangular) speed profile over a straight line: accelerate at `accel` to
/// `v_peak`, cruise, decelerate. Duration may be padded to a quantum by lowering v_peak.
struct Trapezoid {
    double length = 0.0;
    double v_peak = 0.0;
    double accel = 0.0;
    double duration = 0.0;
    /// Distance travelled after t seconds (0 ≤ t ≤ duration) and the speed then.
    [[nodiscard]] double distance_at(double t, double* speed = nullptr) const;
};
/// Fastest profile for `length` within v_max and a_max, then stretched to a whole number of
/// `quantum` seconds (quantum 0: not padded).
/// Also lasts at least `min_duration` when the length is not zero.
Trapezoid make_trapezoid(double length, double v_max, double a_max, double quantum, double min_duration = 0.0);

struct Phase {
    PhaseKind kind = PhaseKind::travel;
    double start = 0.0;
    double duration = 0.0;
    Vec2 from, to;
    std::uint32_t gesture = 0;       ///< index into Timeline::gestures (draw, and the pen phases around it)
    Trapezoid travel;                ///< travel only
    double z_time = 0.0;             ///< pen phases on a Z axis: time spent moving Z (rest is settle)
    std::size_t section = 0;         ///< index into Timeline::sections
};

struct Timeline {
    std::vector<PlacedGesture> gestures;  ///< placed, guarded, ordered, time-scaled (own clocks)
    std::vector<Phase> phases;
    std::vector<Section> sections;        ///< at least one (a default section without pauses)
    std::vector<std::size_t> gesture_section;  ///< per gesture
    std::vector<Pen> pens;
    TimeScaling scaling;                  ///< the largest k (per gesture) or the one k* (global), with peaks over all
    std::vector<double> gesture_k;        ///< per gesture: its time scale
    Placement placement;
    std::size_t clipped = 0;
    Vec2 bbox_min, bbox_max;
    double pen_down_mm = 0.0;
    double pen_up_mm = 0.0;
    std::size_t released_bytes = 0;       ///< samples freed by release_gesture since memory was last given back
    [[nodiscard]] double duration() const { return phases.empty() ? 0.0 : phases.back().start + phases.back().duration; }
};

/// Phase timing rules of one output format.
struct Timing {
    double quantum = 0.0;       ///< every phase lasts a whole number of quanta (EBB 1 ms, set-points 1/rate)
    double min_motion = 0.0;    ///< shortest non-empty travel or draw phase (EBB: the minimum SM duration)
    const GcodeSettings* dwells = nullptr;  ///< G-code: settle times and delays as the firmware runs them
};
Timing timing_for(const MachineProfile& m, OutputFormat f);
/// From the gestures as layout_placed left them (o.layout's placement done).
Timeline build_timeline(LayoutResult placed, const MachineProfile& m, const CompileOptions& o, Timing timing);

/// Position (and velocity) of a placed gesture at time t on its own clock; holds at the ends.
Vec2 gesture_position(const PlacedGesture& g, double t, Vec2* velocity = nullptr);
/// Position during a phase at local time t (0…duration).
Vec2 phase_position(const Timeline& tl, const Phase& p, double t, Vec2* velocity = nullptr);

/// Frees the samples of a gesture that has been emitted, giving freed memory back to the system now
/// and then (the allocator would keep it, and the program being written needs about as much).
void release_gesture(Timeline& tl, std::uint32_t gesture);
/// Room for the program's commands, guessed from the samples (one command per sample is more than
/// the emitters write): the command list grows in place instead of by copies, and reserved room
/// that is never written costs no memory.
std::size_t command_capacity_hint(const Timeline& tl);

/// The pause record of a pause phase whose command is `command` in the program.
ProgramPause pause_record(const Timeline& tl, const Phase& ph, std::size_t command);

/// The G-code and EBB emitters free each gesture's samples once it is drawn (a big drawing's samples
/// and its program are not held whole at once): the timeline is spent afterwards.
Program emit_gcode(Timeline& tl, const MachineProfile& m, ProgramReport& report);
Program emit_ebb(Timeline& tl, const MachineProfile& m, ProgramReport& report);
Program emit_setpoints(const Timeline& tl, const MachineProfile& m, ProgramReport& report);

}  // namespace ductus::motion::detail
