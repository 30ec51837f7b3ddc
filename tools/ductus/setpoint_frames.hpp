#pragma once
// Set-point programs as the framed protocol carries them (firmware_link/framing.h): one
// DL_MSG_SETPOINT message per set-point, each in its own frame with an 8-bit sequence number.
#include <string>
#include <vector>

#include "ductus/firmware_link/framing.h"
#include "ductus/motion/program.hpp"

namespace ductus::cli {

/// The program's set-points: index, time stamp of the set-point (its end) in µs, pen, and the
/// joints in micro-units (µm for millimetre actuators, µrad for radians).
std::vector<dl_setpoint> program_setpoints(const motion::Program& program);

/// The byte stream a host would send without losses: frames with sequence numbers 0, 1, … (mod 256).
std::string encode_setpoint_frames(const std::vector<dl_setpoint>& setpoints);

}  // namespace ductus::cli
