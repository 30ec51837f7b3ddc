#pragma once
// A set-point plotting session for arms: the program's fixed-rate joint set-points streamed over the
// framed protocol (firmware_link/setpoint_link.hpp) a little ahead of their time stamps, with a
// journal of what the device acknowledged, progress, and a safe stop (one last pen-up set-point).
// Firmware that reports its status (framing.h, DL_MSG_STATUS) makes the plot resumable: the journal
// holds the program, and on --resume the device says which set-point it executed last.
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
    /// Bytes per second the line carries (baud / 10; 0 = unknown: link.retransmit_timeout_s as given).
    /// Known, the retransmit timeout is derived from it: twice the wire time of a full window of
    /// set-point frames and one acknowledgement, plus `scheduling_margin_s` for the two ends' latency
    /// (a USB-serial adapter's, the OS's), so a slow line is never mistaken for a loss (spurious
    /// go-back-N rewinds would only add to the backlog).
    double wire_bytes_per_s = 0;
    double scheduling_margin_s = 0.02;
    double lead_s = 0.5;                ///< send each set-point this long before its time stamp
    /// Ask the device who it is first (a DL_MSG_HELLO message): firmware that answers reports its
    /// protocol version, joint count and queue capacity, and the lead is then capped so that the
    /// set-points it holds never exceed 80 % of its queue. A device that only acknowledges (the
    /// in-process simulator) keeps the lead as given.
    bool handshake = true;
    /// Calibration to send after the handshake (a DL_MSG_CONFIG payload, framing.h; empty: none).
    /// A device that said hello must echo its CRC-16 in a DL_MSG_CONFIG_ACK report, or the plot is
    /// refused before the first set-point.
    std::vector<std::uint8_t> config;
    double start_delay_s = 0.05;        ///< the device starts its program clock this long after the first set-point
    double reply_timeout_s = 5.0;       ///< frames un-acknowledged and nothing received this long → LinkTimeout
    double poll_s = 0.002;
    std::string journal_path;
    JournalHeader header;
    /// Continue the plot this journal records (its program is `lines`). The device's status report
    /// names the last set-point it executed of this program (the id: setpoint_program_id); the plot
    /// goes on from the next one, after an approach with the pen up: the arm moves to the last executed
    /// set-point's joints, waits `resume_settle_s`, lowers the pen there if it was down and waits
    /// `resume_pen_s`, then follows the program on its own timing. A device that cannot say (no status
    /// report: other firmware, the in-process simulator; reset or power-cycled since; another program
    /// since) makes the resume refuse, never repeat or skip.
    std::optional<Journal> resume;
    double resume_settle_s = 0.3;
    double resume_pen_s = 0.3;
    /// On resume, stay silent this long first, so firmware still running the interrupted program (a
    /// host killed and restarted at once) reaches its silence stop (ARM_SILENCE_US, 0.5 s) and forgets
    /// the old link state before the new host speaks.
    double resume_quiet_s = 0.7;
};

/// The id a program's set-points go by on the device (DL_MSG_PROGRAM): FNV-1a over the lines.
std::uint32_t setpoint_program_id(const std::vector<std::string>& lines);

/// What a device said in its hello report (framing.h, DL_MSG_HELLO).
struct ArmHello {
    int protocol = 0;
    int joints = 0;
    int queue_capacity = 0;
    std::string firmware;
};

struct SetpointPlotResult : PlotResult {
    link::SetpointLinkStats link;
    std::optional<ArmHello> hello;       ///< when the device answered the handshake
    bool calibration_checked = false;    ///< the device echoed the calibration's CRC
    double retransmit_timeout_s = 0;     ///< as used
    double lead_s = 0;                   ///< as used
    long executed = -1;                  ///< the last executed-index report (−1: none)
    bool resumable = false;              ///< the device reports its status: an interruption can be resumed
    double approach_s = 0;               ///< on resume: program time of the resumed set-point's start (the approach's length)
};

/// The retransmit timeout for a window of two-joint set-point frames on a line of this many bytes/s.
double derived_retransmit_timeout(std::size_t window, double wire_bytes_per_s, double margin_s);

/// Streams the job. A vanished device throws TransportClosed, a silent one LinkTimeout (journal kept).
SetpointPlotResult plot_setpoints(Transport& transport, const Clock& clock, const SetpointPlotJob& job, const PlotHooks& hooks = {});

}  // namespace ductus::drivers
