#pragma once
// A GRBL plotting session over any transport: streaming with the journal, feed hold with a
// resume-or-abort choice, safe stop (hold, reset, pen up, park), and resume after a disconnect or a
// crash from exactly the right line (DESIGN §7).
#include <cstddef>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "ductus/drivers/journal.hpp"
#include "ductus/drivers/transport.hpp"
#include "ductus/firmware_link/grbl_streamer.hpp"

namespace ductus::drivers {

enum class Interrupt { none, hold, terminate };
enum class HoldChoice { pending, resume, abort };

struct PlotProgress {
    double fraction = 0;  ///< of the planned time
    double eta_s = 0;
    std::string state;    ///< GRBL state or session phase
    std::size_t acked = 0, total = 0;
};

/// Callbacks into the front end (all optional).
struct PlotHooks {
    std::function<Interrupt()> interrupt;         ///< polled every cycle (signal flags)
    std::function<void()> on_hold;                ///< a feed hold began: show the prompt
    std::function<HoldChoice()> hold_choice;      ///< non-blocking answer to the prompt
    std::function<void(const PlotProgress&)> progress;
    std::function<void(const std::string&)> warn;
    /// `$$` as read at connect: return warnings (mismatch with the machine profile).
    std::function<std::vector<std::string>(const link::GrblSettings&)> check_settings;
    /// `$$` as read at connect: a reason not to plot at all (steps/mm that would draw at the wrong
    /// size), or "". Asked before any program line goes out.
    std::function<std::string(const link::GrblSettings&)> refuse_settings;
    /// Information from the device that is no warning (check mode entered or left).
    std::function<void(const std::string&)> info;
    /// A program pause (pen change, layer pause, new sheet) began: show its prompt. `number` counts
    /// the pauses of the program from 1, of `total`.
    std::function<void(const PlotPause&, std::size_t number, std::size_t total)> on_pause;
    /// Non-blocking answer to that prompt (absent: go on at once).
    std::function<HoldChoice()> pause_choice;
    /// Every bytes-in/bytes-out cycle, for tests and measurements.
    std::function<void(const link::GrblStreamer&)> observe;
};

struct GrblPlotJob {
    std::vector<std::string> lines;
    std::vector<double> planned_end_s;  ///< per line (optional, for progress and ETA)
    double estimated_s = 0;
    link::GrblStreamerOptions options;
    std::vector<std::string> stop_lines;  ///< pen up and park, sent after a stop
    std::string journal_path;             ///< empty: no journal
    JournalHeader header;                 ///< for a new journal
    std::optional<Journal> resume;        ///< continue from this journal (appending to journal_path)
    double poll_s = 0.005;                ///< read timeout per cycle
    double hold_timeout_s = 30;           ///< a feed hold must come to rest within this
    /// Where the program waits for the user; each line is an M0, at which GRBL holds (Hold:0)
    /// until cycle start '~' and answers the M0 only then.
    std::vector<PlotPause> pauses;
};

/// How full GRBL's planner stayed while drawing, from the `Bf:` field of its 5 Hz status reports
/// (present when `$10` has bit 1, buffer data, set).
struct PlannerOccupancy {
    /// Reports counted: Run, from the first to the last with a block queued, not while GRBL empties its
    /// planner on purpose (a pen command, a dwell or a pause awaiting its answer, the program's end).
    std::size_t samples = 0;
    int capacity = 0;             ///< blocks: the most ever reported free (an idle GRBL 1.1 reports 15)
    int threshold = 0;            ///< capacity − 3 (12 on GRBL 1.1)
    double mean_used = 0;         ///< blocks queued, mean over the samples
    int min_used = 0;
    double fraction_at_least_threshold = 0;  ///< share of the samples with ≥ threshold blocks queued
    int min_rx_free = 0;          ///< receive buffer bytes free, the least reported
};

/// Collects the status reports of a plot and computes PlannerOccupancy from their `Bf:` fields.
class PlannerOccupancyMeter {
public:
    /// A status report received while the program streams; `draining`: GRBL was emptying its
    /// planner on purpose (link::GrblStreamer::planner_draining), so the report does not count.
    void add(const link::GrblStatus& s, bool draining = false);
    /// A report that only tells the capacity (e.g. the one at connect, with the planner empty).
    void note_capacity(const link::GrblStatus& s);
    /// Whether any report carried `Bf:`.
    [[nodiscard]] bool reported() const { return reported_; }
    /// nullopt without `Bf:` reports or when none fell within the drawing.
    [[nodiscard]] std::optional<PlannerOccupancy> result() const;

private:
    struct Sample {
        int free = 0, rx_free = 0;
        bool counted = false;  ///< Run and not draining on purpose
    };
    std::vector<Sample> samples_;
    int capacity_ = 0;
    bool reported_ = false;
};

struct PlotResult {
    std::size_t lines_sent = 0, ok = 0, errors = 0, alarms = 0;
    double duration_s = 0, estimated_s = 0;
    bool completed = false, aborted = false;
    std::string failure;  ///< why it did not complete (empty when it did)
    std::size_t max_in_flight = 0;
    std::size_t resumed_at = 0;  ///< first program line of this run (0-based)
    std::size_t pauses = 0;      ///< program pauses passed (pen changes, layer pauses, new sheets)
    std::size_t pen_changes = 0; ///< of which pen changes
    std::optional<link::ResumePoint> stopped_at;
    link::GrblSettings settings;
    std::vector<std::string> warnings;
    std::optional<PlannerOccupancy> planner;  ///< GRBL with `Bf:` in its status reports ($10 bit 1)
    bool buffer_reported = false;             ///< any status report carried `Bf:`
};

/// Connects and returns one status report once the device is at rest (its position, state, spindle).
link::GrblStatus read_grbl_status(Transport& transport, const Clock& clock, link::GrblStreamerOptions options, double poll_s = 0.005);

/// Connects, reads `$$` and returns the settings (the device is left idle and connected).
link::GrblSettings read_grbl_settings(Transport& transport, const Clock& clock, link::GrblStreamerOptions options, double poll_s = 0.005);

/// Runs the job. A vanished device throws TransportClosed, a silent one LinkTimeout (both WorkError),
/// with the journal kept and named in the message; errors and alarms end in a PlotResult with failure set.
PlotResult plot_grbl(Transport& transport, const Clock& clock, const GrblPlotJob& job, const PlotHooks& hooks = {});

}  // namespace ductus::drivers
