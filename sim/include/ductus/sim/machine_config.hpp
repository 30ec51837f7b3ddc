#pragma once
// Simulators configured from a machine profile: the firmware settings a correctly set-up machine
// of that profile would have ($110/$120/$11/$100/$130 from the actuators, work area and G-code
// settings; the EBB's steps per mm), and the pen read the way the profile drives it.
#include <string>
#include <vector>

#include "ductus/motion/machine.hpp"
#include "ductus/sim/sim_ebb.hpp"
#include "ductus/sim/sim_grbl.hpp"

namespace ductus::sim {

SimGrblOptions grbl_options_for(const motion::MachineProfile& m);
SimEbbOptions ebb_options_for(const motion::MachineProfile& m);

/// Applies `N=V` overrides (e.g. "10=3" for buffer data in the status reports) to the simulated
/// firmware's settings, as if written with `$N=V` before the first client came. InputError naming
/// `flag` for a malformed entry, a setting GRBL 1.1 does not have, or a negative value.
void apply_setting_overrides(GrblSettings& settings, const std::vector<std::string>& overrides, const std::string& flag);

}  // namespace ductus::sim
