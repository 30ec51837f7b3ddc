#pragma once
// Where `ductus plot`, `ductus replay` and the studio send a program: a simulator in-process
// (sim:grbl, sim:ebb, sim:arm; virtual time through the drivers' loopback), a serial port, pty or
// tty, tcp://host:port, or `auto` (the first known board of the machine's kind), optionally waiting
// for the device to be plugged in (libusb hot-plug where it works, polling otherwise).
#include <memory>
#include <string>
#include <vector>

#include "ductus/drivers/loopback.hpp"
#include "ductus/drivers/transport.hpp"
#include "ductus/motion/machine.hpp"
#include "ductus/sim/device.hpp"
#include "sim_link.hpp"

namespace ductus::cli {

struct ConnectOptions {
    int baud = 115200;              ///< also the modelled line rate of the simulators
    double wait_for_device = -1;    ///< seconds to wait for the port to appear (< 0: not at all)
    bool sim_log = true;            ///< simulators keep a motion log (a long studio session turns it off)
    double sim_log_rate_hz = 1000;
    std::vector<std::string> sim_settings;  ///< sim:grbl only: `N=V` firmware settings to start with (e.g. 10=3)
};

/// A transport and the clock it runs on (virtual for the simulators).
struct Connection {
    std::unique_ptr<sim::Device> device;  ///< the simulator, for sim:KIND
    std::unique_ptr<SimLoopbackDevice> adapter;
    std::unique_ptr<drivers::VirtualClock> virtual_clock;
    drivers::SteadyClock steady;
    std::unique_ptr<drivers::Transport> transport;
    std::string name;  ///< the port as given, or the path `auto` chose
    [[nodiscard]] bool simulated() const { return device != nullptr; }
    [[nodiscard]] const drivers::Clock& clock() const {
        return virtual_clock ? static_cast<const drivers::Clock&>(*virtual_clock) : static_cast<const drivers::Clock&>(steady);
    }
};

/// Opens `port` for machine `m`. InputError for an unknown simulator or one that does not speak the
/// machine's dialect; WorkError when no device is found or it does not appear in time.
std::unique_ptr<Connection> connect_device(const std::string& port, const motion::MachineProfile& m, const ConnectOptions& o = {});

}  // namespace ductus::cli
