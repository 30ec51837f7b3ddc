// Uses each exported library once: plans one ΣΛ gesture (planner), compiles it to G-code for the
// grbl-servo preset (motion), dry-runs the G-code on the simulated GRBL (sim, through
// firmware_link's streamer), parses a GRBL reply (firmware_link) and looks up the EBB's VID:PID
// (drivers). Prints one summary line; exits 1 when any result is wrong.
#include <cstdio>
#include <string>

#include <ductus/drivers/discovery.hpp>
#include <ductus/firmware_link/grbl_protocol.hpp>
#include <ductus/motion/compile.hpp>
#include <ductus/motion/machine.hpp>
#include <ductus/planner/plan.hpp>
#include <ductus/planner/trajectory.hpp>
#include <ductus/sim/dry_run.hpp>

int main() {
    ductus::StrokeParams stroke;
    stroke.theta = 0.4;
    ductus::Plan plan;
    plan.gestures.push_back(ductus::make_gesture({{0, 0}, {30, 12}, {60, 0}, {80, 20}}, stroke));
    ductus::validate(plan);
    const ductus::Trajectory trajectory = ductus::sample_plan(plan, 500.0);

    const ductus::motion::MachineProfile machine = ductus::motion::preset("grbl-servo");
    ductus::motion::ProgramReport report;
    const ductus::motion::Program program =
        ductus::motion::compile(trajectory, machine, ductus::motion::OutputFormat::gcode, {}, &report);
    const std::string gcode = program.text();
    std::size_t g1 = 0;
    for (std::size_t at = gcode.find("\nG1"); at != std::string::npos; at = gcode.find("\nG1", at + 1)) ++g1;

    const ductus::sim::DryRunResult run = ductus::sim::dry_run(gcode, ductus::sim::ProgramKind::gcode, machine);
    const ductus::link::GrblLine ok = ductus::link::parse_grbl_line("ok");
    const ductus::drivers::KnownDevice* ebb = ductus::drivers::recognise(0x04d8, 0xfd92);

    std::printf("consumer: %zu G1 lines, dry run %.3f s of %.3f s planned, %zu errors, ebb=%s\n", g1,
                run.fidelity.duration_s, run.fidelity.planned_duration_s, run.errors,
                ebb ? std::string(ebb->kind).c_str() : "?");
    const bool good = g1 > 10 && run.errors == 0 && run.fidelity.duration_s > 0.2 && ebb != nullptr && ebb->kind == "ebb" &&
                      ok.kind == ductus::link::GrblLineKind::Ok;
    return good ? 0 : 1;
}
