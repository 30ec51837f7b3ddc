#include "ductus/planner/trajectory_io.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>

#include "ductus/planner/errors.hpp"

namespace ductus {
namespace {

void append_number(std::string& out, double v) {
    char buf[32];
    const auto res = std::to_chars(buf, buf + sizeof buf, v);
    out.append(buf, res.ptr);
}

}  // namespace

void append_csv_row(std::string& out, const Sample& s) {
    append_number(out, s.t);
    out += ',';
    append_number(out, s.position.x);
    out += ',';
    append_number(out, s.position.y);
    out += s.pen_down ? ",1," : ",0,";
    append_number(out, s.velocity.x);
    out += ',';
    append_number(out, s.velocity.y);
    out += '\n';
}

std::string trajectory_to_csv(const Trajectory& trajectory) {
    std::string out(kTrajectoryCsvHeader);
    out.reserve(out.size() + trajectory.samples.size() * 64);
    for (const Sample& s : trajectory.samples) append_csv_row(out, s);
    return out;
}

nlohmann::json trajectory_to_json(const Trajectory& trajectory) {
    nlohmann::json samples = nlohmann::json::array();
    for (const Sample& s : trajectory.samples)
        samples.push_back({s.t, s.position.x, s.position.y, s.pen_down ? 1 : 0, s.velocity.x, s.velocity.y, s.segment});
    return {{"format", "ductus-trajectory"}, {"version", 1},
            {"columns", {"t", "x", "y", "pen", "vx", "vy", "segment"}}, {"samples", std::move(samples)}};
}

Trajectory trajectory_from_csv(std::string_view text, std::string_view source) {
    Trajectory out;
    std::size_t line_no = 0;
    std::size_t pos = 0;
    bool header_seen = false;
    while (pos < text.size()) {
        std::size_t eol = text.find('\n', pos);
        if (eol == std::string_view::npos) eol = text.size();
        std::string_view line = text.substr(pos, eol - pos);
        pos = eol + 1;
        ++line_no;
        if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
        if (line.empty()) continue;
        if (!header_seen) {
            if (line.rfind("t,x,y,pen", 0) != 0)
                throw InputError(std::string(source) + ":" + std::to_string(line_no) + ": expected header t,x,y,pen,vx,vy");
            header_seen = true;
            continue;
        }
        double v[6] = {0, 0, 0, 0, 0, 0};
        std::size_t field = 0;
        std::size_t start = 0;
        while (field < 6) {
            std::size_t comma = line.find(',', start);
            const std::string_view token = line.substr(start, comma == std::string_view::npos ? line.size() - start : comma - start);
            const auto res = std::from_chars(token.data(), token.data() + token.size(), v[field]);
            if (res.ec != std::errc() || res.ptr != token.data() + token.size() || !std::isfinite(v[field]))
                throw InputError(std::string(source) + ":" + std::to_string(line_no) + ": field " + std::to_string(field + 1) +
                                 " is not a finite number: '" + std::string(token) + "'");
            ++field;
            if (comma == std::string_view::npos) break;
            start = comma + 1;
        }
        if (field < 4)
            throw InputError(std::string(source) + ":" + std::to_string(line_no) + ": expected at least t,x,y,pen");
        if (!out.samples.empty() && v[0] < out.samples.back().t)
            throw InputError(std::string(source) + ":" + std::to_string(line_no) + ": time goes backwards");
        out.samples.push_back({v[0], {v[1], v[2]}, v[3] != 0.0, {v[4], v[5]}, 0});
    }
    if (!header_seen) throw InputError(std::string(source) + ": empty trajectory file");
    // Segments: pen lifts, or gaps in time much longer than the sampling step.
    std::vector<double> steps;
    for (std::size_t i = 1; i < out.samples.size(); ++i) steps.push_back(out.samples[i].t - out.samples[i - 1].t);
    double median = 0.0;
    if (!steps.empty()) {
        std::nth_element(steps.begin(), steps.begin() + static_cast<std::ptrdiff_t>(steps.size() / 2), steps.end());
        median = steps[steps.size() / 2];
    }
    std::uint32_t segment = 0;
    for (std::size_t i = 1; i < out.samples.size(); ++i) {
        const Sample& prev = out.samples[i - 1];
        Sample& cur = out.samples[i];
        if (cur.pen_down != prev.pen_down || (median > 0.0 && cur.t - prev.t > 3.0 * median)) ++segment;
        cur.segment = segment;
    }
    return out;
}

}  // namespace ductus
