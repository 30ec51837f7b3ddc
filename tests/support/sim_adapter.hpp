#pragma once
// A simulated device (sim::Device) as the far end of the drivers' loopback, for tests.
#include <string>
#include <string_view>

#include "ductus/drivers/loopback.hpp"
#include "ductus/sim/device.hpp"

namespace ductus::test {

struct SimAdapter : drivers::LoopbackDevice {
    explicit SimAdapter(sim::Device& d) : dev(d) {}
    void receive(std::string_view b) override { dev.receive(b); }
    std::string advance(double dt) override {
        dev.advance_to(dev.now() + dt);
        return dev.take_output();
    }
    sim::Device& dev;
};

}  // namespace ductus::test
