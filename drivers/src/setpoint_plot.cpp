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

namespace {

std::optional<ArmHello> decode_hello(const std::vector<std::uint8_t>& r) {
    if (r.size() < 4 || r[0] != DL_MSG_HELLO) return std::nullopt;
    ArmHello h;
    h.protocol = r[1];
    h.joints = r[2];
    h.queue_capacity = r[3];
    for (std::size_t i = 4; i < r.size(); ++i) h.firmware.push_back(r[i] >= 32 && r[i] < 127 ? static_cast<char>(r[i]) : '?');
    return h;
}

}  // namespace

std::uint32_t setpoint_program_id(const std::vector<std::string>& lines) {
    std::uint32_t h = 2166136261u;
    auto mix = [&h](unsigned char c) { h = (h ^ c) * 16777619u; };
    for (const std::string& l : lines) {
        for (const char c : l) mix(static_cast<unsigned char>(c));
        mix('\n');
    }
    return h;
}

double derived_retransmit_timeout(std::size_t window, double wire_bytes_per_s, double margin_s) {
    const double frame = DL_FRAME_OVERHEAD + 11.0 + 2 * 4.0;  // a two-joint set-point frame
    const double ack = DL_FRAME_OVERHEAD;
    return 2.0 * (static_cast<double>(window) * frame + ack) / wire_bytes_per_s + margin_s;
}

SetpointPlotResult plot_setpoints(Transport& t, const Clock& clock, const SetpointPlotJob& job, const PlotHooks& hooks) {
    SetpointPlotResult result;
    result.estimated_s = job.estimated_s;
    std::vector<dl_setpoint> points;
    points.reserve(job.lines.size() + 1);
    for (std::size_t i = 0; i < job.lines.size(); ++i) points.push_back(parse_setpoint_line(job.lines[i], static_cast<std::uint32_t>(i)));
    if (points.empty()) throw InputError("set-point program: no set-points");
    std::vector<std::uint32_t> plan_t_us;  // the program's own times (a resume re-times its stream)
    plan_t_us.reserve(points.size());
    for (const dl_setpoint& p : points) plan_t_us.push_back(p.t_us);
    if (job.config.size() > DL_MAX_PAYLOAD) throw InputError("set-point program: calibration message too long");
    if (job.resume && job.resume->state.done) {
        result.completed = true;
        return result;
    }
    std::unique_ptr<JournalWriter> journal;
    // A resume appends to its journal only once the device said where it stands (ready, below).
    if (!job.journal_path.empty() && !job.resume) journal = std::make_unique<JournalWriter>(job.journal_path, job.header);
    const std::uint32_t program_id = setpoint_program_id(job.lines);
    if (job.resume && job.resume_quiet_s > 0) {
        // Firmware still running the interrupted program would take our frames for the old link's.
        const double until = clock.now() + job.resume_quiet_s;
        std::array<char, 256> drain{};
        while (clock.now() < until) (void)t.read(drain, std::min(job.poll_s * 10, std::max(0.0, until - clock.now())));
    }

    link::SetpointLinkOptions lo = job.link;
    if (job.wire_bytes_per_s > 0) lo.retransmit_timeout_s = derived_retransmit_timeout(lo.window, job.wire_bytes_per_s, job.scheduling_margin_s);
    result.retransmit_timeout_s = lo.retransmit_timeout_s;
    link::SetpointLinkHost host(lo);
    // The preamble: a hello request and the calibration, acknowledged before the first set-point.
    std::size_t preamble = 0;
    if (job.handshake) {
        const std::uint8_t hello = DL_MSG_HELLO;
        host.enqueue({&hello, 1});
        ++preamble;
    }
    if (!job.config.empty()) {
        host.enqueue(job.config);
        ++preamble;
    }
    bool ready = preamble == 0;
    auto kept = [&](const std::string& what) {
        if (journal && !result.resumable && ready) {
            return what + "; the arm does not report what it executed, so the plot in " + journal->path() + " cannot be resumed";
        }
        if (journal) return what + "; progress is kept in " + journal->path() + " (continue with: ductus plot --resume " + journal->path() + ")";
        if (job.resume && !job.journal_path.empty()) return what + "; the journal " + job.journal_path + " is kept as it was";
        return what;
    };
    double lead_s = job.lead_s;
    const double period_s = points.size() > 1 ? (points[1].t_us - points[0].t_us) * 1e-6 : 0.005;
    std::optional<std::pair<int, std::uint16_t>> config_ack;  // status, CRC
    std::optional<dl_status> status;
    auto set_points_acked = [&] { return host.acknowledged() > preamble ? host.acknowledged() - preamble : std::size_t{0}; };
    // Progress in the program's own set-point numbers (a resume's stream starts mid-program).
    long first_index = 0;
    auto program_done = [&](std::size_t count) {
        return count == 0 ? first_index : std::min(static_cast<long>(points[count - 1].index) + 1, static_cast<long>(job.lines.size()));
    };

    double t0 = clock.now();
    double waiting_since = t0, first_ack = -1, last_progress = -1e9;
    std::size_t enqueued = 0, last_acked = 0;
    bool was_idle = false;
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
                if (!ready) break;
                if (enqueued > 0 && enqueued < points.size()) {
                    // The lift carries the last sent set-point's number: a resume goes on after it.
                    dl_setpoint up = points[enqueued - 1];
                    up.pen = 0;
                    up.t_us += 10000;
                    points.resize(enqueued);
                    points.push_back(up);
                    end_t = up.t_us * 1e-6;
                }
            }
            if (!ready && host.acknowledged() >= preamble) {
                ready = true;
                if (result.hello) {
                    const ArmHello& h = *result.hello;
                    if (h.protocol != DL_PROTOCOL_VERSION || h.joints < 2) {
                        throw WorkError("the arm's firmware '" + h.firmware + "' speaks protocol " + std::to_string(h.protocol) + " with " +
                                        std::to_string(h.joints) + " joint(s); ductus needs protocol " +
                                        std::to_string(DL_PROTOCOL_VERSION) + " with 2 joints");
                    }
                    // Keep what the device holds (the lead plus its start delay) within 80 % of its queue.
                    const double fits_s = 0.8 * h.queue_capacity * period_s - job.start_delay_s;
                    if (fits_s <= 0) throw WorkError("the arm's queue of " + std::to_string(h.queue_capacity) + " set-points is too short for this program's rate");
                    lead_s = std::min(lead_s, fits_s);
                    if (!job.config.empty()) {
                        const std::uint16_t want = dl_crc16(job.config.data(), job.config.size(), 0xFFFFu);
                        if (!config_ack) throw WorkError("the arm's firmware '" + h.firmware + "' did not confirm the calibration (no config report)");
                        if (config_ack->first != 0) throw WorkError("the arm's firmware '" + h.firmware + "' refused the machine profile's servo calibration");
                        if (config_ack->second != want) {
                            char msg[160];
                            std::snprintf(msg, sizeof msg, "the arm's firmware holds a different calibration than the machine profile's (CRC %04X, expected %04X)",
                                          config_ack->second, want);
                            throw WorkError(msg);
                        }
                        result.calibration_checked = true;
                    }
                }
                if (result.hello && status) {
                    // Name the program, so the device's executed index can be matched to it on a resume.
                    std::array<std::uint8_t, DL_PROGRAM_LEN> msg{DL_MSG_PROGRAM,
                                                                 static_cast<std::uint8_t>(program_id),
                                                                 static_cast<std::uint8_t>(program_id >> 8),
                                                                 static_cast<std::uint8_t>(program_id >> 16),
                                                                 static_cast<std::uint8_t>(program_id >> 24),
                                                                 static_cast<std::uint8_t>(job.resume ? DL_PROGRAM_RESUME : 0u)};
                    host.enqueue(msg);
                    ++preamble;
                    result.resumable = true;
                }
                if (job.resume) {
                    const std::string no = "cannot resume this arm plot: ";
                    const std::string redo = "; which set-points were drawn is unknown, so plot again from the start (the journal is kept)";
                    if (!result.hello) throw WorkError(no + "the device did not answer the handshake (not the ductus arm firmware)" + redo);
                    if (!status) throw WorkError(no + "the arm's firmware '" + result.hello->firmware + "' does not report what it executed" + redo);
                    if ((status->flags & DL_STATUS_RUNNING) != 0) {
                        throw WorkError(no + "the arm is still running a program; wait until it stops (pen up) and resume again");
                    }
                    if (status->program_id != program_id) {
                        throw WorkError(no + "the arm's last program is not this journal's (it was reset or power-cycled, or plotted another program since)" +
                                        redo);
                    }
                    const long k = (status->flags & DL_STATUS_EXECUTED) != 0 ? static_cast<long>(status->executed) + 1 : 0;
                    if (k > static_cast<long>(points.size())) throw WorkError(no + "the arm reports set-point " + std::to_string(k) + " executed, beyond the program's " + std::to_string(points.size()));
                    first_index = k;
                    result.resumed_at = static_cast<std::size_t>(k);
                    result.executed = k - 1;
                    if (!job.journal_path.empty()) journal = std::make_unique<JournalWriter>(job.journal_path);
                    if (k == static_cast<long>(points.size())) {
                        // The arm drew it all; only the host missed the end.
                        result.link = host.stats();
                        result.completed = true;
                        if (journal) {
                            journal->progress(k - 1, k - 1);
                            journal->done();
                        }
                        return result;
                    }
                    if (k > 0) {
                        // The approach: pen up to the last executed set-point's joints, settle, the pen as it
                        // was there, then the rest on the program's timing from there.
                        const dl_setpoint from = points[static_cast<std::size_t>(k - 1)];
                        std::vector<dl_setpoint> rest;
                        rest.reserve(points.size() - static_cast<std::size_t>(k) + 4);
                        auto at = [&](double t_s, std::uint8_t pen) {
                            dl_setpoint p = from;
                            p.t_us = static_cast<std::uint32_t>(std::llround(t_s * 1e6));
                            p.pen = pen;
                            rest.push_back(p);
                        };
                        const double step_s = period_s > 0 ? period_s : 0.005;
                        at(0, 0);
                        at(job.resume_settle_s, 0);
                        at(job.resume_settle_s + step_s, from.pen);
                        const double start_s = job.resume_settle_s + step_s + (from.pen ? job.resume_pen_s : 0.0);
                        at(start_s, from.pen);
                        const std::int64_t shift = std::llround(start_s * 1e6) - static_cast<std::int64_t>(from.t_us);
                        for (std::size_t i = static_cast<std::size_t>(k); i < points.size(); ++i) {
                            dl_setpoint p = points[i];
                            p.t_us = static_cast<std::uint32_t>(static_cast<std::int64_t>(p.t_us) + shift);
                            rest.push_back(p);
                        }
                        points = std::move(rest);
                        end_t = points.back().t_us * 1e-6;
                        result.approach_s = start_s;
                    }
                    if (hooks.info) {
                        hooks.info("resuming at set-point " + std::to_string(k + 1) + " of " + std::to_string(job.lines.size()) +
                                   (k > 0 ? " (the arm reports " + std::to_string(k) + " executed; moving there with the pen up)" : " (the arm executed none)"));
                    }
                }
                t0 = clock.now();  // the program's clock starts with the first set-point
            }
            // Pace: a set-point goes out `lead_s` before its time on the device's clock, and never so
            // many that the device's queue could overflow: it holds at most what was sent since the last
            // set-point it reported executed (the reports are stale, so this errs on the safe side).
            auto device_has_room = [&] {
                if (!result.hello) return true;
                // Counted by the set-points' own indices, not by position: a resumed run's list starts
                // with the approach, at the index it resumes from, and the device reports indices.
                const auto sent = points.begin() + static_cast<std::ptrdiff_t>(enqueued);
                const auto done = std::upper_bound(points.begin(), sent, result.executed,
                                                   [](long e, const dl_setpoint& p) { return e < static_cast<long>(p.index); });
                const long held = static_cast<long>(sent - done);
                return held < result.hello->queue_capacity - 4;
            };
            while (ready && enqueued < points.size() && (now - t0) + lead_s >= points[enqueued].t_us * 1e-6 && device_has_room()) {
                host.enqueue_setpoint(points[enqueued++]);
            }
            if (host.idle()) {
                was_idle = true;
            } else if (was_idle) {
                was_idle = false;
                waiting_since = now;
            }
            const auto frames = host.poll(now);
            if (journal && ready) journal->progress(program_done(std::min(set_points_acked(), enqueued)) - 1, program_done(enqueued) - 1);
            if (!frames.empty()) t.write(std::string_view(reinterpret_cast<const char*>(frames.data()), frames.size()));
            const std::size_t n = t.read(buf, job.poll_s);
            if (n) {
                host.receive(std::span(reinterpret_cast<const std::uint8_t*>(buf.data()), n), clock.now());
                for (const auto& r : host.take_reports()) {
                    dl_executed e{};
                    dl_status st{};
                    if (auto h = decode_hello(r)) {
                        result.hello = h;
                    } else if (dl_status_decode(r.data(), r.size(), &st)) {
                        status = st;
                    } else if (dl_executed_decode(r.data(), r.size(), &e)) {
                        result.executed = e.index;
                    } else if (r.size() == 4 && r[0] == DL_MSG_CONFIG_ACK) {
                        config_ack = std::make_pair(static_cast<int>(r[1]), static_cast<std::uint16_t>(r[2] | (r[3] << 8)));
                    }
                }
                if (first_ack < 0 && set_points_acked() > 0) first_ack = clock.now();
            }
            const double after = clock.now();
            if (host.acknowledged() != last_acked) {
                last_acked = host.acknowledged();
                waiting_since = after;
            }
            // Silence is judged by acknowledgements, not by any byte: a device that keeps reporting but
            // accepts nothing is as stuck as a mute one.
            if (!host.idle() && after - waiting_since > job.reply_timeout_s) {
                char msg[200];
                std::snprintf(msg, sizeof msg, "the arm stopped answering: no acknowledgement for %.1f s (%zu message(s) awaiting one)",
                              after - waiting_since, host.queued() - host.acknowledged());
                throw link::LinkTimeout(kept(msg));
            }
            if (hooks.progress && after - last_progress >= 0.1) {
                last_progress = after;
                PlotProgress p;
                p.total = job.lines.size();
                const std::size_t acked = std::min(set_points_acked(), points.size());
                p.acked = static_cast<std::size_t>(program_done(acked));
                const double done_t = p.acked ? plan_t_us[p.acked - 1] * 1e-6 : 0.0;
                p.fraction = job.estimated_s > 0 ? std::min(1.0, done_t / job.estimated_s) : 0.0;
                p.eta_s = std::max(0.0, job.estimated_s - done_t);
                p.state = aborted ? "stopping" : first_ack < 0 ? "connecting" : "run";
                hooks.progress(p);
            }
            // Done when everything is acknowledged and the last set-point's time has passed on the device;
            // firmware that said hello must also have reported it executed (its clock is its own), which
            // it does within the reply timeout or the plot ends with a LinkTimeout.
            if (ready && enqueued == points.size() && host.idle() && first_ack >= 0 && after >= first_ack + job.start_delay_s + end_t) {
                const long last = static_cast<long>(points.back().index);
                if (!result.hello || aborted || result.executed >= last) break;
                if (after >= first_ack + job.start_delay_s + end_t + job.reply_timeout_s) {
                    char msg[200];
                    std::snprintf(msg, sizeof msg, "the arm acknowledged every set-point but reported only %ld of %ld executed %.1f s after the last one's time",
                                  result.executed + 1, last + 1, job.reply_timeout_s);
                    throw link::LinkTimeout(kept(msg));
                }
            }
        }
    } catch (const TransportClosed& e) {
        throw TransportClosed(kept(e.what()));
    }
    result.lead_s = lead_s;
    result.lines_sent = static_cast<std::size_t>(program_done(enqueued));
    result.ok = static_cast<std::size_t>(program_done(std::min(set_points_acked(), enqueued)));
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
