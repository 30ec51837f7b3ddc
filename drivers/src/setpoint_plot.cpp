#include "ductus/drivers/setpoint_plot.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <memory>

#include "ductus/firmware_link/grbl_streamer.hpp"  // LinkTimeout

namespace ductus::drivers {

std::string format_setpoint_line(double t_s, double q1, double q2, bool pen_down) {
    char buf[96];
    std::snprintf(buf, sizeof buf, "%.6f,%.9f,%.9f,%d", t_s, q1, q2, pen_down ? 1 : 0);
    return buf;
}

dl_setpoint parse_setpoint_line(std::string_view line, std::uint32_t index) {
    std::array<double, 4> v{};
    std::size_t field = 0;
    std::string_view rest = line;
    for (; field < 4; ++field) {
        const auto comma = rest.find(',');
        const std::string_view f = rest.substr(0, comma);
        const auto r = std::from_chars(f.data(), f.data() + f.size(), v[field]);
        if (r.ec != std::errc() || r.ptr != f.data() + f.size() || !std::isfinite(v[field])) break;
        if (comma == std::string_view::npos) {
            ++field;
            break;
        }
        rest.remove_prefix(comma + 1);
    }
    auto micro = [](double x) { return std::abs(x) < 2.1e3; };
    if (field != 4 || v[0] < 0 || v[0] > 4294.0 || !micro(v[1]) || !micro(v[2]) || (v[3] != 0 && v[3] != 1)) {
        throw InputError("set-point " + std::to_string(index + 1) + ": '" + std::string(line) +
                         "' is not t,q1,q2,pen (t 0…4294 s, |q| < 2100, pen 0 or 1)");
    }
    dl_setpoint sp{};
    sp.index = index;
    sp.t_us = static_cast<std::uint32_t>(std::llround(v[0] * 1e6));
    sp.pen = v[3] != 0 ? 1 : 0;
    sp.joints = 2;
    sp.q[0] = static_cast<std::int32_t>(std::llround(v[1] * 1e6));
    sp.q[1] = static_cast<std::int32_t>(std::llround(v[2] * 1e6));
    return sp;
}

SetpointPlotResult plot_setpoints(Transport& t, const Clock& clock, const SetpointPlotJob& job, const PlotHooks& hooks) {
    SetpointPlotResult result;
    result.estimated_s = job.estimated_s;
    std::vector<dl_setpoint> points;
    points.reserve(job.lines.size() + 1);
    for (std::size_t i = 0; i < job.lines.size(); ++i) points.push_back(parse_setpoint_line(job.lines[i], static_cast<std::uint32_t>(i)));
    if (points.empty()) throw InputError("set-point program: no set-points");
    std::unique_ptr<JournalWriter> journal;
    if (!job.journal_path.empty()) journal = std::make_unique<JournalWriter>(job.journal_path, job.header);
    auto kept = [&](const std::string& what) {
        return journal ? what + "; progress is kept in " + journal->path() : what;
    };

    link::SetpointLinkOptions lo = job.link;
    if (job.wire_bytes_per_s > 0) {
        const double window_s = static_cast<double>(lo.window) * (DL_FRAME_OVERHEAD + 11 + 2 * 4) / job.wire_bytes_per_s;
        lo.retransmit_timeout_s = std::max(lo.retransmit_timeout_s, 2.0 * window_s);
    }
    link::SetpointLinkHost host(lo);
    const double t0 = clock.now();
    double last_rx = t0, first_ack = -1, last_progress = -1e9;
    std::size_t enqueued = 0;
    double end_t = points.back().t_us * 1e-6;  // program time of the last set-point
    bool aborted = false;
    std::array<char, 4096> buf{};
    try {
        for (;;) {
            const double now = clock.now();
            const Interrupt in = hooks.interrupt ? hooks.interrupt() : Interrupt::none;
            if (in != Interrupt::none && !aborted) {
                // No feed hold on a set-point arm: stop sending, and lift the pen where the arm stands.
                aborted = true;
                if (enqueued > 0 && enqueued < points.size()) {
                    dl_setpoint up = points[enqueued - 1];
                    up.index = static_cast<std::uint32_t>(enqueued);
                    up.pen = 0;
                    up.t_us += 10000;
                    points.resize(enqueued);
                    points.push_back(up);
                    end_t = up.t_us * 1e-6;
                }
            }
            // Pace: a set-point goes out `lead_s` before its time on the device's clock.
            while (enqueued < points.size() && (now - t0) + job.lead_s >= points[enqueued].t_us * 1e-6) {
                host.enqueue_setpoint(points[enqueued++]);
            }
            const auto frames = host.poll(now);
            if (journal) journal->progress(static_cast<long>(std::min(host.acknowledged(), job.lines.size())) - 1,
                                           static_cast<long>(std::min(enqueued, job.lines.size())) - 1);
            if (!frames.empty()) t.write(std::string_view(reinterpret_cast<const char*>(frames.data()), frames.size()));
            const std::size_t n = t.read(buf, job.poll_s);
            if (n) {
                last_rx = clock.now();
                host.receive(std::span(reinterpret_cast<const std::uint8_t*>(buf.data()), n), clock.now());
                if (first_ack < 0 && host.acknowledged() > 0) first_ack = clock.now();
            }
            const double after = clock.now();
            if (!host.idle() && after - last_rx > job.reply_timeout_s) {
                char msg[200];
                std::snprintf(msg, sizeof msg, "the arm stopped answering: nothing received for %.1f s (%zu set-point(s) awaiting acknowledgement)",
                              after - last_rx, host.queued() - host.acknowledged());
                throw link::LinkTimeout(kept(msg));
            }
            if (hooks.progress && after - last_progress >= 0.1) {
                last_progress = after;
                PlotProgress p;
                p.total = job.lines.size();
                p.acked = std::min(host.acknowledged(), job.lines.size());
                const double done_t = p.acked ? points[p.acked - 1].t_us * 1e-6 : 0.0;
                p.fraction = job.estimated_s > 0 ? std::min(1.0, done_t / job.estimated_s) : 0.0;
                p.eta_s = std::max(0.0, job.estimated_s - done_t);
                p.state = aborted ? "stopping" : first_ack < 0 ? "connecting" : "run";
                hooks.progress(p);
            }
            // Done when everything is acknowledged and the last set-point's time has passed on the device.
            if (enqueued == points.size() && host.idle() && first_ack >= 0 && after >= first_ack + job.start_delay_s + end_t) break;
        }
    } catch (const TransportClosed& e) {
        throw TransportClosed(kept(e.what()));
    }
    result.lines_sent = std::min(enqueued, job.lines.size());
    result.ok = std::min(host.acknowledged(), job.lines.size());
    result.duration_s = clock.now() - t0;
    result.aborted = aborted;
    result.link = host.stats();
    if (aborted) {
        result.failure = "stopped: the pen was lifted after set-point " + std::to_string(result.lines_sent);
    } else {
        result.completed = true;
        if (journal) journal->done();
    }
    return result;
}

}  // namespace ductus::drivers
