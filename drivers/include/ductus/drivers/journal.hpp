#pragma once
// The plot journal: an append-only file, fsync'd after every record, that lets `ductus plot --resume`
// continue after a disconnect or a crash from exactly the right line. Line 1 is a JSON header holding
// the program itself; every later line is one JSON record. A torn last line (crash mid-write) is ignored.
//   {"a":ACKED,"s":SENT}      last program line acknowledged / last one (possibly partly) written;
//                             "s" is recorded before the bytes go out, so it never under-states
//   {"stop":{"line":K,"mid":bool,"x":…,"y":…,"z":…}}   the machine was stopped here on purpose
//   {"done":true}             the program completed
#include <cstdio>
#include <optional>
#include <string>
#include <vector>

#include "ductus/firmware_link/gcode_state.hpp"

namespace ductus::drivers {

/// Where a plot waits for the user (a pen change, a layer pause, a new sheet): before program line
/// `line` is executed. G-code: that line is the M0 the device holds at; EBB: the host waits there.
struct PlotPause {
    std::size_t line = 0;
    std::string message;
    std::string kind = "pause";  ///< pen-change | pause | copy (motion::PauseKind), or M0 for a file's own
    friend bool operator==(const PlotPause&, const PlotPause&) = default;
};

struct JournalHeader {
    std::string protocol = "grbl";  ///< grbl | ebb
    std::string machine;            ///< profile name or path
    std::string port;               ///< where it was plotting
    std::string source;             ///< the input file
    double estimated_s = 0;
    std::vector<std::string> lines;       ///< the program as streamed
    std::vector<double> planned_end_s;    ///< planned end time of each line (may be empty)
    std::vector<PlotPause> pauses;        ///< in line order
};

struct JournalState {
    long acked = -1;
    long sent = -1;
    std::optional<link::ResumePoint> stopped;
    bool done = false;
};

struct Journal {
    JournalHeader header;
    JournalState state;
};

/// Reads a journal (InputError naming the file and line when it is not one).
Journal read_journal(const std::string& path);

/// Every record is written at once (a crash of ductus loses nothing); fdatasync runs at most every
/// `sync_interval_s` and always for stop/done records, so a power loss costs at most that much
/// progress — and a journal that under-states progress makes a resume refuse, never repeat a line.
class JournalWriter {
public:
    static constexpr double sync_interval_s = 0.1;
    /// Creates (truncates) the journal and writes the header.
    JournalWriter(const std::string& path, const JournalHeader& header);
    /// Appends to an existing journal (for --resume).
    explicit JournalWriter(const std::string& path);
    ~JournalWriter();
    JournalWriter(const JournalWriter&) = delete;
    JournalWriter& operator=(const JournalWriter&) = delete;

    /// Records progress if it changed; returns true when a record was written.
    bool progress(long acked, long sent);
    void stopped(const link::ResumePoint& at);
    void done();
    [[nodiscard]] const std::string& path() const { return path_; }

private:
    void append(const std::string& line, bool sync = true);
    std::string path_;
    int fd_ = -1;
    long acked_ = -2, sent_ = -2;
    double last_sync_ = -1e9;
};

}  // namespace ductus::drivers
