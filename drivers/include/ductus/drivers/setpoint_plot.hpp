#pragma once
// A set-point plotting session for arms: the program's fixed-rate joint set-points streamed over the
// framed protocol (firmware_link/setpoint_link.hpp) a little ahead of their time stamps, with a
// journal of what the device acknowledged, progress, and a safe stop (one last pen-up set-point).
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "ductus/drivers/grbl_plot.hpp"
#include "ductus/firmware_link/setpoint_link.hpp"

namespace ductus::drivers {

/// One set-point as `ductus plot` carries it (and the journal stores it): "t,q1,q2,pen" with t in s,
/// joints in the machine's units (mm or rad) and pen 0 (up) or 1 (down).
std::string format_setpoint_line(double t_s, double q1, double q2, bool pen_down);
/// The wire form: index, t in µs, joints in micro-units. InputError naming the line when malformed.
dl_setpoint parse_setpoint_line(std::string_view line, std::uint32_t index);

struct SetpointPlotJob {
    std::vector<std::string> lines;     ///< set-points, format_setpoint_line()
    double estimated_s = 0;
    link::SetpointLinkOptions link;
    /// Bytes per second the line carries (baud / 10; 0 = unknown). The retransmit timeout is kept at
    /// least twice the time a full window takes on the wire, so a slow line is not mistaken for a loss
    /// (spurious go-back-N rewinds would only add to the backlog).
    double wire_bytes_per_s = 0;
    double lead_s = 0.5;                ///< send each set-point this long before its time stamp
    double start_delay_s = 0.05;        ///< the device starts its program clock this long after the first set-point
    double reply_timeout_s = 5.0;       ///< frames un-acknowledged and nothing received this long → LinkTimeout
    double poll_s = 0.002;
    std::string journal_path;
    JournalHeader header;
};

struct SetpointPlotResult : PlotResult {
    link::SetpointLinkStats link;
};

/// Streams the job. A vanished device throws TransportClosed, a silent one LinkTimeout (journal kept).
SetpointPlotResult plot_setpoints(Transport& transport, const Clock& clock, const SetpointPlotJob& job, const PlotHooks& hooks = {});

}  // namespace ductus::drivers
