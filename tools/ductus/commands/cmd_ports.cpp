// ductus ports [NODE…] [--json] [--usb]: serial ports with their USB identity and the recognised device
// kind, and for each one whether this user may open it, and if not why and what to do (issue 23).
#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <iostream>
#include <memory>

#include <nlohmann/json.hpp>

#include "command.hpp"
#include "ductus/drivers/discovery.hpp"
#include "ductus/planner/errors.hpp"

namespace ductus::cli {
namespace {

struct PortsOptions {
    bool json = false;
    bool usb = false;
    double wait_s = -1;
    std::vector<std::string> nodes;  ///< checked as well, whether or not libserialport lists them
};

/// "EACCES" for the JSON (stable across locales, unlike strerror).
std::string errno_name(int e) {
    switch (e) {
    case EACCES: return "EACCES";
    case EPERM: return "EPERM";
    case ENOENT: return "ENOENT";
    case ENXIO: return "ENXIO";
    case ENODEV: return "ENODEV";
    default: return std::to_string(e);
    }
}

std::string hex4(std::uint16_t v) {
    char buf[8];
    std::snprintf(buf, sizeof buf, "%04x", v);
    return buf;
}

void run_ports(const PortsOptions& o) {
    drivers::SerialPortEnumerator e;
    std::vector<drivers::PortInfo> ports;
    if (o.wait_s >= 0) {
        if (drivers::wait_for_device(e, [](const drivers::PortInfo& q) { return !q.kind.empty(); }, o.wait_s)) {
            ports = e.list();
        } else {
            throw WorkError("no known device appeared within " + std::to_string(static_cast<int>(o.wait_s)) + " s");
        }
    } else {
        ports = e.list();
    }
    for (const std::string& node : o.nodes) {
        if (std::any_of(ports.begin(), ports.end(), [&](const drivers::PortInfo& p) { return p.path == node; })) continue;
        drivers::PortInfo given;
        given.path = node;
        given.description = "given on the command line";
        given.transport = "unknown";
        ports.push_back(std::move(given));
    }
    std::vector<drivers::PortAccess> access;
    for (const auto& p : ports) access.push_back(drivers::check_port_access(p.path));
    if (o.json) {
        nlohmann::json arr = nlohmann::json::array();
        for (const auto& p : ports) {
            nlohmann::json j = {{"path", p.path}, {"description", p.description}, {"transport", p.transport},
                                {"manufacturer", p.manufacturer}, {"product", p.product}, {"serial", p.serial},
                                {"kind", p.kind}, {"kind_name", p.kind_name}};
            j["vid"] = p.vid ? nlohmann::json(hex4(*p.vid)) : nlohmann::json(nullptr);
            j["pid"] = p.pid ? nlohmann::json(hex4(*p.pid)) : nlohmann::json(nullptr);
            const drivers::PortAccess& a = access[arr.size()];
            j["access"] = {{"ok", a.ok}, {"errno", a.ok ? nlohmann::json(nullptr) : nlohmann::json(errno_name(a.error))},
                           {"cause", a.cause}, {"fix", a.fix}};
            arr.push_back(j);
        }
        nlohmann::json out = {{"ports", arr}};
        if (o.usb) {
            nlohmann::json usb = nlohmann::json::array();
            for (const auto& u : drivers::list_usb_devices()) {
                usb.push_back({{"bus", u.bus}, {"address", u.address}, {"vid", hex4(u.vid)}, {"pid", hex4(u.pid)}, {"kind", u.kind}, {"kind_name", u.kind_name}});
            }
            out["usb"] = usb;
        }
        std::cout << out.dump(2) << "\n";
        return;
    }
    if (ports.empty()) std::cout << "no serial ports found\n";
    for (std::size_t i = 0; i < ports.size(); ++i) {
        const drivers::PortInfo& p = ports[i];
        std::cout << p.path;
        if (p.vid && p.pid) std::cout << "  " << hex4(*p.vid) << ":" << hex4(*p.pid);
        if (!p.product.empty()) std::cout << "  " << p.product;
        if (!p.serial.empty()) std::cout << "  serial " << p.serial;
        std::cout << "  " << (p.kind.empty() ? "(unrecognised)" : p.kind + ": " + p.kind_name) << "\n";
        if (!access[i].ok) std::cout << "  cannot open: " << access[i].message() << "\n";
    }
    if (o.usb) {
        for (const auto& u : drivers::list_usb_devices()) {
            std::cout << "usb " << u.bus << ":" << u.address << "  " << hex4(u.vid) << ":" << hex4(u.pid) << "  "
                      << (u.kind.empty() ? "(unrecognised)" : u.kind_name) << "\n";
        }
    }
}

void setup_ports(CLI::App& root) {
    auto o = std::make_shared<PortsOptions>();
    CLI::App* cmd = root.add_subcommand("ports", "List serial ports and USB devices: VID:PID, product, serial number, recognised kind, "
                                                 "and why a port cannot be opened (permissions: docs/install.md)");
    cmd->add_option("node", o->nodes, "Device nodes to check as well (e.g. /dev/ttyUSB0), listed or not");
    cmd->add_flag("--json", o->json, "Machine-readable list");
    cmd->add_flag("--usb", o->usb, "Also list USB devices seen by libusb");
    cmd->add_option("--wait-for-device", o->wait_s, "Wait up to this many seconds for a known device to appear")
        ->check(CLI::NonNegativeNumber);
    cmd->callback([o] { run_ports(*o); });
}

const CommandRegistration registration{91, &setup_ports};

}  // namespace
}  // namespace ductus::cli
