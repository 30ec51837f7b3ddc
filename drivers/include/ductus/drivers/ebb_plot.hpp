#pragma once
// An EiBotBoard plotting session: EbbSession over a transport, with hold → abort (ES, pen up), a
// journal of acknowledged and written commands, and resume after a disconnect or a crash: the board
// keeps running its FIFO and its step counters without the host, so once it is idle its QS step
// position (counted from the CS at the plot's start) and QP pen say which command it executed last.
#include "ductus/drivers/grbl_plot.hpp"
#include "ductus/firmware_link/ebb_session.hpp"

namespace ductus::drivers {

struct EbbPlotJob {
    std::vector<std::string> lines;
    std::vector<double> planned_end_s;
    double estimated_s = 0;
    link::EbbOptions options;
    std::string journal_path;
    JournalHeader header;
    std::optional<Journal> resume;  ///< continue from this journal (appending to journal_path)
    double poll_s = 0.005;
    /// Where the host waits for the user (the board has no pause): before these lines, once the
    /// board has run everything before them.
    std::vector<PlotPause> pauses;
};

/// What a resume sends before the program's remaining commands: the program's own pen-up command if
/// the pen is down (or unknown), then its pen-down command if the resume point is drawing. The board
/// already stands at the resume point (its FIFO ran to the end), so there is no travel.
std::vector<std::string> ebb_resume_preamble(const std::vector<std::string>& program, const link::EbbState& at,
                                             std::optional<bool> board_pen_up);

/// Sends `commands` (queries among them) once the board is idle and returns the data lines the
/// queries answered (QS: "m1,m2", QP: "0"/"1", …).
std::vector<std::string> ebb_exchange(Transport& transport, const Clock& clock, const std::vector<std::string>& commands,
                                      const link::EbbOptions& options = {}, double poll_s = 0.005);

PlotResult plot_ebb(Transport& transport, const Clock& clock, const EbbPlotJob& job, const PlotHooks& hooks = {});

}  // namespace ductus::drivers
