#include "connect.hpp"

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <iostream>
#include <span>

#include "ductus/drivers/discovery.hpp"
#include "ductus/planner/errors.hpp"
#include "ductus/sim/machine_config.hpp"
#include "ductus/sim/sim_arm.hpp"
#include "ductus/sim/sim_ebb.hpp"
#include "ductus/sim/sim_grbl.hpp"

namespace ductus::cli {
namespace {

std::unique_ptr<sim::Device> make_simulator(const std::string& kind, const motion::MachineProfile& m, const ConnectOptions& o) {
    const bool ebb = m.dialect == motion::Dialect::ebb, arm = m.dialect == motion::Dialect::setpoints;
    const std::string speaks = "machine '" + m.name + "' speaks " + std::string(motion::to_string(m.dialect));
    if (kind == "grbl") {
        if (ebb || arm) throw InputError("--port sim:grbl: " + speaks + "; use sim:" + (ebb ? "ebb" : "arm"));
        sim::SimGrblOptions so = sim::grbl_options_for(m);  // configured as the profile says the real firmware is
        so.log = o.sim_log;
        so.log_rate_hz = o.sim_log_rate_hz;
        sim::apply_setting_overrides(so.settings, o.sim_settings, "--sim-setting");
        return std::make_unique<sim::SimGrbl>(so);
    }
    if (!o.sim_settings.empty()) throw InputError("--sim-setting: only sim:grbl has GRBL settings, not sim:" + kind);
    if (kind == "ebb") {
        if (!ebb) throw InputError("--port sim:ebb: " + speaks + "; use sim:" + (arm ? "arm" : "grbl"));
        sim::SimEbbOptions so = sim::ebb_options_for(m);
        so.log = o.sim_log;
        so.log_rate_hz = o.sim_log_rate_hz;
        return std::make_unique<sim::SimEbb>(so);
    }
    if (kind == "arm") {
        if (!arm) throw InputError("--port sim:arm: " + speaks + "; use sim:" + (ebb ? "ebb" : "grbl"));
        sim::SimArmOptions so;
        so.queue_capacity = 4096;  // framed set-points are acknowledged on receipt: room for any lead
        so.log = o.sim_log;
        so.log_rate_hz = o.sim_log_rate_hz;
        return std::make_unique<sim::SimArm>(so, std::make_unique<sim::ArmFramedProtocol>());
    }
    throw InputError("--port sim:" + kind + ": unknown simulator (sim:grbl, sim:ebb, sim:arm)");
}

std::optional<drivers::PortInfo> wait_for(drivers::PortEnumerator& e, const std::function<bool(const drivers::PortInfo&)>& accept,
                                          double timeout_s, double rescan_s) {
    drivers::DeviceWait w;
    w.timeout_s = std::max(0.0, timeout_s);
    w.rescan_s = rescan_s;
    std::unique_ptr<drivers::HotplugMonitor> hotplug = w.timeout_s > 0 ? drivers::open_usb_hotplug() : nullptr;
    w.hotplug = hotplug.get();
    return drivers::wait_for_device(e, accept, w);
}

}  // namespace

std::unique_ptr<Connection> connect_device(const std::string& port, const motion::MachineProfile& m, const ConnectOptions& o) {
    auto c = std::make_unique<Connection>();
    c->name = port;
    if (port.starts_with("sim:")) {
        c->device = make_simulator(port.substr(4), m, o);
        c->adapter = std::make_unique<SimLoopbackDevice>(*c->device);
        c->virtual_clock = std::make_unique<drivers::VirtualClock>();
        drivers::LoopbackOptions lo;
        lo.baud = o.baud;
        c->transport = std::make_unique<drivers::LoopbackTransport>(*c->adapter, *c->virtual_clock, lo);
        return c;
    }
    std::string path = port;
    if (port == "auto") {
        drivers::SerialPortEnumerator e;
        static constexpr std::string_view ebb[] = {"ebb"};
        static constexpr std::string_view other[] = {"arduino", "usb-serial"};
        const bool is_ebb = m.dialect == motion::Dialect::ebb;
        const std::span<const std::string_view> kinds = is_ebb ? std::span<const std::string_view>(ebb) : std::span<const std::string_view>(other);
        const auto found = wait_for(e, [&](const drivers::PortInfo& p) { return std::find(kinds.begin(), kinds.end(), p.kind) != kinds.end(); },
                                    o.wait_for_device, 2.0);
        if (!found) {
            throw WorkError(std::string("--port auto: no ") + (is_ebb ? "EiBotBoard" : "Arduino or USB-serial board") +
                            " found (see ductus ports; --wait-for-device SECONDS waits for one to be plugged in)");
        }
        path = found->path;
        std::cerr << "ductus: using " << path << " (" << found->kind_name << ")\n";
    } else if (o.wait_for_device > 0 && !port.starts_with("tcp://") && ::access(port.c_str(), F_OK) != 0) {
        drivers::SerialPortEnumerator e;
        // A named path may be a pty or a symlink, which no USB event announces: look again often.
        if (!wait_for(e, [&](const drivers::PortInfo& p) { return p.path == port || ::access(port.c_str(), F_OK) == 0; },
                      o.wait_for_device, 0.25)) {
            char buf[64];
            std::snprintf(buf, sizeof buf, "%g", o.wait_for_device);
            throw WorkError("--wait-for-device: " + port + " did not appear within " + buf + " s");
        }
    }
    c->name = path;
    c->transport = drivers::open_transport(path, o.baud);
    return c;
}

}  // namespace ductus::cli
