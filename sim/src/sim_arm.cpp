#include "ductus/sim/sim_arm.hpp"

#include <cstdio>
#include <cstdlib>
#include <sstream>

#include "ductus/firmware_link/framing.h"

namespace ductus::sim {

// ---------------------------------------------------------------------------------------------
// ArmCore

bool ArmCore::push(const ArmSetpoint& sp, double now) {
    if (queue_.size() >= capacity_) return false;
    if (!started_) {
        started_ = true;
        clock0_ = now + start_delay_ - sp.t;  // the first set-point runs start_delay_s from now
    }
    queue_.push_back(sp);
    return true;
}

void ArmCore::run_until(double now) {
    while (!queue_.empty() && started_ && clock0_ + queue_.front().t <= now + 1e-12) {
        const ArmSetpoint sp = queue_.front();
        queue_.pop_front();
        q_ = sp.q;
        pen_ = sp.pen;
        ++executed_;
        history_.emplace_back(clock0_ + sp.t, sp);
    }
}

void ArmCore::reset() {
    queue_.clear();
    started_ = false;
}

// ---------------------------------------------------------------------------------------------
// Line protocol

namespace {

std::uint8_t checksum(std::string_view s) {
    std::uint8_t x = 0;
    for (char c : s) x ^= static_cast<std::uint8_t>(c);
    return x;
}

}  // namespace

std::string ArmLineProtocol::host_line(std::string_view body) {
    char buf[8];
    std::snprintf(buf, sizeof buf, "*%02X\n", checksum(body));
    return std::string(body) + buf;
}

void ArmLineProtocol::reset() {
    line_.clear();
    expected_ = 0;
}

void ArmLineProtocol::on_bytes(std::string_view bytes, double now, ArmCore& core, std::string& out) {
    for (char c : bytes) {
        if (c == '\n' || c == '\r') {
            if (!line_.empty()) handle(line_, now, core, out);
            line_.clear();
        } else if (line_.size() < 200) {
            line_ += c;
        } else {
            line_.clear();  // runaway line: drop it, the checksum of the next one decides
            ++bad_;
        }
    }
}

void ArmLineProtocol::handle(const std::string& line, double now, ArmCore& core, std::string& out) {
    const std::size_t star = line.rfind('*');
    if (star == std::string::npos || star + 3 != line.size() ||
        std::strtoul(line.substr(star + 1).c_str(), nullptr, 16) != checksum(std::string_view(line).substr(0, star))) {
        ++bad_;
        out += "N " + std::to_string(expected_) + "\n";
        return;
    }
    std::istringstream in(line.substr(0, star));
    std::string cmd;
    in >> cmd;
    if (cmd == "?") {
        out += "STATUS " + std::to_string(core.executed()) + " " + std::to_string(core.queued()) + " " +
               std::to_string(core.late()) + " " + std::to_string(static_cast<long long>(core.program_time(now) * 1e6)) + "\n";
        return;
    }
    if (cmd == "R") {
        core.reset();
        expected_ = 0;
        out += "A 0\n";
        return;
    }
    if (cmd != "S") {
        out += "E unknown command '" + cmd + "'\n";
        return;
    }
    std::uint32_t seq = 0;
    long long t_us = 0;
    int pen = 0;
    double q1 = 0.0, q2 = 0.0;
    if (!(in >> seq >> t_us >> pen >> q1 >> q2)) {
        ++bad_;
        out += "N " + std::to_string(expected_) + "\n";
        return;
    }
    if (seq < expected_) {  // a duplicate (retransmission of something we have)
        ++duplicates_;
        out += "A " + std::to_string(expected_) + "\n";
        return;
    }
    if (seq > expected_) {  // a gap: something before it was lost
        out += "N " + std::to_string(expected_) + "\n";
        return;
    }
    if (!core.push({seq, static_cast<double>(t_us) * 1e-6, pen != 0, {q1, q2}}, now)) {
        out += "F " + std::to_string(expected_) + "\n";
        return;
    }
    ++expected_;
    out += "A " + std::to_string(expected_) + "\n";
}

// ---------------------------------------------------------------------------------------------
// Framed protocol (firmware_link's MCU side)

struct ArmFramedProtocol::State {
    dl_device device{};
};

ArmFramedProtocol::ArmFramedProtocol() : state_(std::make_unique<State>()) { dl_device_init(&state_->device); }
ArmFramedProtocol::~ArmFramedProtocol() = default;

void ArmFramedProtocol::reset() { dl_device_init(&state_->device); }

std::uint64_t ArmFramedProtocol::delivered() const { return state_->device.delivered; }
std::uint64_t ArmFramedProtocol::duplicates() const { return state_->device.duplicates; }

void ArmFramedProtocol::on_bytes(std::string_view bytes, double now, ArmCore& core, std::string& out) {
    for (const char c : bytes) {
        dl_device_event ev{};
        dl_device_feed(&state_->device, static_cast<std::uint8_t>(c), &ev);
        if (ev.deliver) {
            dl_setpoint sp{};
            if (dl_setpoint_decode(ev.payload, ev.payload_len, &sp) && sp.joints >= 2) {
                ArmSetpoint a{sp.index, static_cast<double>(sp.t_us) * 1e-6, sp.pen != 0,
                              {static_cast<double>(sp.q[0]) * 1e-6, static_cast<double>(sp.q[1]) * 1e-6}};
                // The frame is already acknowledged by sequence, so a full queue can only drop it;
                // the queue of the framed arm is sized for the host's window.
                if (!core.push(a, now)) ++refused_;
            } else if (!(ev.payload_len > 0 && (ev.payload[0] == DL_MSG_HELLO || ev.payload[0] == DL_MSG_CONFIG))) {
                // A hello request or a calibration is acknowledged and needs nothing here: the simulated
                // arm's joints are ideal (the AVR firmware answers both, firmware/arm).
                ++refused_;
            }
        }
        if (ev.reply_len > 0) out.append(reinterpret_cast<const char*>(ev.reply), ev.reply_len);
    }
}

// ---------------------------------------------------------------------------------------------
// SimArm

SimArm::SimArm(SimArmOptions options, std::unique_ptr<ArmProtocol> protocol)
    : options_(options),
      protocol_(protocol ? std::move(protocol) : std::make_unique<ArmLineProtocol>()),
      core_(options.queue_capacity, options.start_delay_s) {
    log_.rate_hz = options_.log_rate_hz;
}

void SimArm::receive(std::string_view bytes) {
    core_.run_until(now_);
    protocol_->on_bytes(bytes, now_, core_, out_);
}

std::string SimArm::take_output() {
    std::string o;
    o.swap(out_);
    return o;
}

void SimArm::power_cycle() {
    core_.reset();
    protocol_->reset();
    out_.clear();
}

void SimArm::advance_to(double t, bool stop_on_output) {
    const double tick = 1.0 / options_.log_rate_hz;
    if (stop_on_output && !out_.empty()) return;
    while (now_ < t) {
        const double next = options_.log ? std::min(t, static_cast<double>(next_tick_) * tick) : t;
        now_ = std::max(now_, next);
        core_.run_until(now_);
        if (options_.log && now_ >= static_cast<double>(next_tick_) * tick - 1e-12) {
            log_.samples.push_back({now_, core_.q()[0], core_.q()[1], 0.0, core_.pen(), 0.0});
            ++next_tick_;
        }
    }
}

}  // namespace ductus::sim
