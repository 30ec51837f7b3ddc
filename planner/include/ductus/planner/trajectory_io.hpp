#pragma once
// Trajectories as text: CSV with header t,x,y,pen,vx,vy, or JSON.
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "ductus/planner/trajectory.hpp"

namespace ductus {

std::string trajectory_to_csv(const Trajectory& trajectory);
/// The CSV's header line and one sample's row, for writing it out sample by sample.
inline constexpr std::string_view kTrajectoryCsvHeader = "t,x,y,pen,vx,vy\n";
void append_csv_row(std::string& out, const Sample& s);
nlohmann::json trajectory_to_json(const Trajectory& trajectory);
/// Reads the CSV written above (header required). A new segment starts where the pen goes down
/// again or where the time step jumps to more than 3× the median step. Errors name source and line.
Trajectory trajectory_from_csv(std::string_view text, std::string_view source = "trajectory");

}  // namespace ductus
