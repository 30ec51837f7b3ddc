#include "ductus/drivers/journal.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <ctime>
#include <cstring>
#include <fstream>

#include <nlohmann/json.hpp>

#include "ductus/planner/errors.hpp"

namespace ductus::drivers {

namespace {
using nlohmann::json;
}

Journal read_journal(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw InputError("cannot read journal '" + path + "': " + std::strerror(errno));
    std::string line;
    if (!std::getline(in, line)) throw InputError("journal '" + path + "' is empty");
    Journal j;
    try {
        const json h = json::parse(line);
        if (h.value("format", "") != "ductus-journal") throw InputError("journal '" + path + "': line 1 is not a ductus journal header");
        j.header.protocol = h.at("protocol").get<std::string>();
        j.header.machine = h.value("machine", "");
        j.header.port = h.value("port", "");
        j.header.source = h.value("source", "");
        j.header.estimated_s = h.value("estimated_s", 0.0);
        j.header.lines = h.at("lines").get<std::vector<std::string>>();
        j.header.planned_end_s = h.value("planned_end_s", std::vector<double>{});
        if (const auto it = h.find("pauses"); it != h.end()) {
            for (const auto& p : *it) {
                const auto at = p.at("line").get<std::size_t>();
                if (at >= j.header.lines.size()) throw InputError("journal '" + path + "': a pause after the last line");
                j.header.pauses.push_back({at, p.value("message", ""), p.value("kind", "pause")});
            }
        }
    } catch (const json::exception& e) {
        throw InputError("journal '" + path + "' line 1: " + e.what());
    }
    // Records; a torn or partial last line (crash while writing) is skipped. A record that parses
    // but holds the wrong types or indices beyond the program is damage, not a crash: InputError.
    const long n = static_cast<long>(j.header.lines.size());
    const auto where = [&](std::size_t line_no) { return "journal '" + path + "' line " + std::to_string(line_no) + ": "; };
    const auto line_index = [&](const json& v, long lo, long hi, std::size_t line_no, const char* field) {
        if (!v.is_number_integer()) throw InputError(where(line_no) + "'" + field + "' is not an integer");
        const auto x = v.get<long long>();
        if (x < lo || x > hi) {
            throw InputError(where(line_no) + "'" + field + "' = " + std::to_string(x) + " is outside the program's lines " +
                             std::to_string(lo) + "…" + std::to_string(hi));
        }
        return static_cast<long>(x);
    };
    std::size_t line_no = 1;
    while (std::getline(in, line)) {
        ++line_no;
        json r;
        try {
            r = json::parse(line);
        } catch (const json::exception&) {
            continue;
        }
        if (!r.is_object()) throw InputError(where(line_no) + "a record is a JSON object");
        try {
            if (r.contains("a")) {
                j.state.acked = line_index(r["a"], -1, n - 1, line_no, "a");
                j.state.sent = r.contains("s") ? line_index(r["s"], j.state.acked, n - 1, line_no, "s") : j.state.acked;
                j.state.stopped.reset();
            } else if (r.contains("stop")) {
                const json& s = r["stop"];
                if (!s.is_object()) throw InputError(where(line_no) + "'stop' is not an object");
                link::ResumePoint p;
                p.line = static_cast<std::size_t>(line_index(s.at("line"), 0, n, line_no, "stop.line"));
                p.mid_line = s.value("mid", false);
                p.position = {s.value("x", 0.0), s.value("y", 0.0), s.value("z", 0.0)};
                if (!std::isfinite(p.position.x) || !std::isfinite(p.position.y) || !std::isfinite(p.position.z)) {
                    throw InputError(where(line_no) + "the stop position is not finite");
                }
                if (p.mid_line && p.line >= j.header.lines.size()) throw InputError(where(line_no) + "a mid-line stop after the last line");
                j.state.stopped = p;
            } else if (r.contains("done")) {
                j.state.done = true;
            }
        } catch (const json::exception& e) {
            throw InputError(where(line_no) + e.what());
        }
    }
    return j;
}

JournalWriter::JournalWriter(const std::string& path, const JournalHeader& h) : path_(path) {
    fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd_ < 0) throw WorkError("cannot create journal '" + path + "': " + std::strerror(errno));
    json header = {{"format", "ductus-journal"}, {"version", 1},       {"protocol", h.protocol},
                   {"machine", h.machine},       {"port", h.port},     {"source", h.source},
                   {"estimated_s", h.estimated_s}, {"lines", h.lines}, {"planned_end_s", h.planned_end_s}};
    if (!h.pauses.empty()) {
        header["pauses"] = json::array();
        for (const PlotPause& p : h.pauses) header["pauses"].push_back({{"line", p.line}, {"message", p.message}, {"kind", p.kind}});
    }
    append(header.dump());
    // Make the new file's directory entry durable too.
    const auto slash = path.rfind('/');
    const std::string dir = slash == std::string::npos ? "." : (slash == 0 ? "/" : path.substr(0, slash));
    if (const int d = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC); d >= 0) {
        ::fsync(d);
        ::close(d);
    }
}

JournalWriter::JournalWriter(const std::string& path) : path_(path) {
    fd_ = ::open(path.c_str(), O_WRONLY | O_APPEND | O_CLOEXEC);
    if (fd_ < 0) throw WorkError("cannot append to journal '" + path + "': " + std::strerror(errno));
    // A torn last record must not glue onto the next one.
    append("");
}

JournalWriter::~JournalWriter() {
    if (fd_ >= 0) ::close(fd_);
}

namespace {
double steady_now() {
    timespec ts{};
    ::clock_gettime(CLOCK_MONOTONIC, &ts);
    return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}
}  // namespace

void JournalWriter::append(const std::string& line, bool sync) {
    const std::string data = line + "\n";
    std::size_t done = 0;
    while (done < data.size()) {
        const ssize_t n = ::write(fd_, data.data() + done, data.size() - done);
        if (n < 0) {
            if (errno == EINTR) continue;
            throw WorkError("cannot write journal '" + path_ + "': " + std::strerror(errno));
        }
        done += static_cast<std::size_t>(n);
    }
    const double now = steady_now();
    if (!sync && now - last_sync_ < sync_interval_s) return;
    last_sync_ = now;
    if (::fdatasync(fd_) != 0) throw WorkError("cannot sync journal '" + path_ + "': " + std::strerror(errno));
}

bool JournalWriter::progress(long acked, long sent) {
    if (acked == acked_ && sent == sent_) return false;
    acked_ = acked;
    sent_ = sent;
    append(json{{"a", acked}, {"s", sent}}.dump(), false);
    return true;
}

void JournalWriter::stopped(const link::ResumePoint& at) {
    append(json{{"stop", {{"line", at.line}, {"mid", at.mid_line}, {"x", at.position.x}, {"y", at.position.y}, {"z", at.position.z}}}}.dump());
}

void JournalWriter::done() { append(R"({"done":true})"); }

}  // namespace ductus::drivers
