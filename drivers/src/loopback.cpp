#include "ductus/drivers/loopback.hpp"

#include <algorithm>
#include <cstring>

namespace ductus::drivers {

LoopbackTransport::LoopbackTransport(LoopbackDevice& device, VirtualClock& clock, LoopbackOptions options)
    : device_(device), clock_(clock), opt_(options) {}

void LoopbackTransport::breaks() {
    if (broken_) return;
    broken_ = true;
    device_.disconnected();
}

void LoopbackTransport::step(double dt) {
    // Bytes on the wire move at the baud rate, in both directions. An idle line banks no credit: a
    // line written after a pause still takes its bytes' time to arrive (a burst allowance would make
    // one-line-at-a-time streaming look faster than a UART lets it be).
    if (opt_.baud > 0) {
        const double per_s = opt_.baud / 10.0;
        tx_credit_ = std::min(tx_credit_ + dt * per_s, static_cast<double>(to_device_.size()) + 1.0);
        const auto n = std::min(to_device_.size(), static_cast<std::size_t>(tx_credit_));
        if (n > 0) {
            device_.receive(std::string_view(to_device_).substr(0, n));
            to_device_.erase(0, n);
            tx_credit_ -= static_cast<double>(n);
        }
        if (to_device_.empty()) tx_credit_ = 0;
    } else if (!to_device_.empty()) {
        device_.receive(to_device_);
        to_device_.clear();
    }
    to_host_ += device_.advance(dt);
    clock_.advance(dt);
}

std::size_t LoopbackTransport::read(std::span<char> buf, double timeout_s) {
    if (closed_) throw TransportClosed("loopback: read after close");
    if (broken_) throw TransportClosed("the device went away (loopback link broken)");
    double waited = 0;
    while (true) {
        std::size_t available = to_host_.size();
        if (opt_.baud > 0) available = std::min(available, static_cast<std::size_t>(rx_credit_));
        if (available > 0) {
            const std::size_t n = std::min(available, buf.size());
            std::memcpy(buf.data(), to_host_.data(), n);
            to_host_.erase(0, n);
            if (opt_.baud > 0) rx_credit_ -= static_cast<double>(n);
            return n;
        }
        if (waited >= timeout_s) return 0;
        const double dt = std::max(1e-6, std::min(opt_.step_s, timeout_s - waited));
        step(dt);
        if (opt_.baud > 0) rx_credit_ = std::min(rx_credit_ + dt * opt_.baud / 10.0, static_cast<double>(to_host_.size()) + 1.0);
        waited += dt;
    }
}

void LoopbackTransport::write(std::string_view bytes) {
    if (closed_) throw TransportClosed("loopback: write after close");
    if (broken_) throw TransportClosed("the device went away (loopback link broken)");
    if (opt_.break_after_bytes && written_ + bytes.size() >= *opt_.break_after_bytes) {
        const std::size_t keep = *opt_.break_after_bytes - written_;
        to_device_.append(bytes.substr(0, keep));
        written_ += keep;
        // What reached the wire arrives; then the link is gone.
        if (!to_device_.empty()) device_.receive(to_device_);
        to_device_.clear();
        breaks();
        throw TransportClosed("the device went away (loopback link broken after " + std::to_string(written_) + " bytes)");
    }
    to_device_.append(bytes);
    written_ += bytes.size();
    if (opt_.baud <= 0) {
        device_.receive(to_device_);
        to_device_.clear();
    }
}

}  // namespace ductus::drivers
