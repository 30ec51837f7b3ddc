#include "ductus/drivers/discovery.hpp"

#include <libserialport.h>
#include <libusb-1.0/libusb.h>

#include <fcntl.h>
#include <grp.h>
#include <pwd.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <thread>

namespace ductus::drivers {

namespace {
constexpr std::array<KnownDevice, 11> kKnown = {{
    {0x04d8, 0xfd92, "ebb", "EiBotBoard (AxiDraw, EggBot)"},
    {0x2341, std::nullopt, "arduino", "Arduino"},
    {0x2a03, std::nullopt, "arduino", "Arduino (arduino.org)"},
    {0x1a86, 0x7523, "usb-serial", "CH340 USB-serial (Arduino clones, GRBL boards)"},
    {0x1a86, 0x55d4, "usb-serial", "CH9102 USB-serial"},
    {0x0403, 0x6001, "usb-serial", "FTDI FT232R USB-serial"},
    {0x0403, 0x6015, "usb-serial", "FTDI FT231X USB-serial"},
    {0x10c4, 0xea60, "usb-serial", "Silicon Labs CP210x USB-serial"},
    {0x067b, 0x2303, "usb-serial", "Prolific PL2303 USB-serial"},
    {0x1d50, 0x6015, "usb-serial", "Smoothieboard"},
    {0x0483, 0x5740, "usb-serial", "STM32 virtual COM port (grblHAL)"},
}};
}  // namespace

std::span<const KnownDevice> known_devices() { return kKnown; }

const KnownDevice* recognise(std::uint16_t vid, std::uint16_t pid) {
    for (const auto& k : kKnown) {
        if (k.vid == vid && (!k.pid || *k.pid == pid)) return &k;
    }
    return nullptr;
}

void classify(PortInfo& p) {
    if (!p.vid || !p.pid) return;
    if (const KnownDevice* k = recognise(*p.vid, *p.pid)) {
        p.kind = std::string(k->kind);
        p.kind_name = std::string(k->name);
    }
}

std::vector<PortInfo> SerialPortEnumerator::list() {
    std::vector<PortInfo> out;
    sp_port** ports = nullptr;
    if (sp_list_ports(&ports) != SP_OK) return out;
    for (sp_port** p = ports; *p; ++p) {
        PortInfo info;
        auto str = [](const char* s) { return s ? std::string(s) : std::string(); };
        info.path = str(sp_get_port_name(*p));
        info.description = str(sp_get_port_description(*p));
        const sp_transport t = sp_get_port_transport(*p);
        info.transport = t == SP_TRANSPORT_USB ? "usb" : t == SP_TRANSPORT_BLUETOOTH ? "bluetooth" : "native";
        if (t == SP_TRANSPORT_USB) {
            int vid = 0, pid = 0;
            if (sp_get_port_usb_vid_pid(*p, &vid, &pid) == SP_OK) {
                info.vid = static_cast<std::uint16_t>(vid);
                info.pid = static_cast<std::uint16_t>(pid);
            }
            info.manufacturer = str(sp_get_port_usb_manufacturer(*p));
            info.product = str(sp_get_port_usb_product(*p));
            info.serial = str(sp_get_port_usb_serial(*p));
        }
        classify(info);
        out.push_back(std::move(info));
    }
    sp_free_port_list(ports);
    return out;
}

std::vector<UsbDeviceInfo> list_usb_devices() {
    std::vector<UsbDeviceInfo> out;
    libusb_context* ctx = nullptr;
    if (libusb_init(&ctx) != 0) return out;  // no USB bus (sandboxes, containers)
    libusb_device** list = nullptr;
    const ssize_t n = libusb_get_device_list(ctx, &list);
    for (ssize_t i = 0; i < n; ++i) {
        libusb_device_descriptor d{};
        if (libusb_get_device_descriptor(list[i], &d) != 0) continue;
        UsbDeviceInfo u;
        u.bus = libusb_get_bus_number(list[i]);
        u.address = libusb_get_device_address(list[i]);
        u.vid = d.idVendor;
        u.pid = d.idProduct;
        if (const KnownDevice* k = recognise(u.vid, u.pid)) {
            u.kind = std::string(k->kind);
            u.kind_name = std::string(k->name);
        }
        out.push_back(u);
    }
    if (n >= 0) libusb_free_device_list(list, 1);
    libusb_exit(ctx);
    return out;
}

namespace {

std::string mode_string(mode_t m) {
    std::string s = S_ISCHR(m) ? "c" : S_ISBLK(m) ? "b" : S_ISFIFO(m) ? "p" : S_ISDIR(m) ? "d" : S_ISREG(m) ? "-" : "?";
    const char* rwx = "rwxrwxrwx";
    for (int i = 0; i < 9; ++i) s += (m & (0400u >> i)) ? rwx[i] : '-';
    return s;
}

std::string group_name(gid_t gid) {
    if (const group* g = ::getgrgid(gid)) return g->gr_name;
    return std::to_string(gid);
}

std::string user_name(uid_t uid) {
    if (const passwd* p = ::getpwuid(uid)) return p->pw_name;
    return std::to_string(uid);
}

}  // namespace

NodeAccessContext node_access_context(const std::string& path) {
    NodeAccessContext c;
    struct stat st {};
    if (::stat(path.c_str(), &st) != 0) return c;
    c.owner = user_name(st.st_uid);
    c.group = group_name(st.st_gid);
    c.mode = mode_string(st.st_mode);
    // This session's groups.
    c.in_group_now = ::getegid() == st.st_gid;
    const int n = ::getgroups(0, nullptr);
    if (n > 0) {
        std::vector<gid_t> groups(static_cast<std::size_t>(n));
        const int got = ::getgroups(n, groups.data());
        for (int i = 0; i < got; ++i) c.in_group_now = c.in_group_now || groups[static_cast<std::size_t>(i)] == st.st_gid;
    }
    // The group database: what the next login will have.
    if (const passwd* p = ::getpwuid(::geteuid())) {
        int count = 64;
        std::vector<gid_t> groups(static_cast<std::size_t>(count));
        if (::getgrouplist(p->pw_name, p->pw_gid, groups.data(), &count) < 0) {
            groups.resize(static_cast<std::size_t>(count));
            ::getgrouplist(p->pw_name, p->pw_gid, groups.data(), &count);
        }
        for (int i = 0; i < count && i < static_cast<int>(groups.size()); ++i)
            c.in_group_database = c.in_group_database || groups[static_cast<std::size_t>(i)] == st.st_gid;
    }
    return c;
}

PortAccess describe_port_access(const std::string& path, int error, const NodeAccessContext& node) {
    PortAccess a;
    a.ok = error == 0;
    a.error = error;
    if (a.ok) return a;
    const std::string rules = "install ductus's udev rules (" + std::string(kUdevRulesPath) +
                              ", in the ductus package; docs/install.md), then unplug and replug the device";
    if (error == EACCES || error == EPERM) {
        a.cause = "permission denied: " + path;
        if (!node.group.empty()) a.cause += " (" + node.owner + ":" + node.group + ", " + node.mode + ")";
        const std::string& g = node.group;
        if (!g.empty() && node.in_group_database && !node.in_group_now) {
            a.fix = "you are in the " + g + " group, but this login session is not yet: log out and in again (or run `newgrp " + g + "`)";
        } else if (!g.empty() && g != "root" && !node.in_group_now) {
            a.fix = "add yourself to the " + g + " group (sudo usermod -aG " + g + " $USER, then log in again) or " + rules;
        } else {
            a.fix = rules + ", or ask the administrator for read and write access to " + path;
        }
    } else if (error == ENOENT) {
        a.cause = "no such device node: " + path;
        a.fix = "the device was unplugged or renamed; plug it in and run `ductus ports` again";
    } else if (error == ENXIO || error == ENODEV) {
        a.cause = path + ": no device behind this node";
        a.fix = "unplug and replug the device";
    } else {
        a.cause = path + ": " + std::strerror(error);
    }
    return a;
}

PortAccess check_port_access(const std::string& path) {
    // access(), not faccessat(AT_EACCESS): the same for a program that is not set-uid, and umockdev
    // (the device tests) fakes access() but not faccessat().
    if (::access(path.c_str(), R_OK | W_OK) == 0) return {};
    const int error = errno;
    return describe_port_access(path, error, node_access_context(path));
}

std::optional<PortInfo> choose_port(const std::vector<PortInfo>& ports, std::span<const std::string_view> kinds) {
    for (const auto k : kinds) {
        for (const auto& p : ports) {
            if (p.kind == k) return p;
        }
    }
    return std::nullopt;
}

namespace {

class LibusbHotplug final : public HotplugMonitor {
public:
    ~LibusbHotplug() override {
        if (ctx_ == nullptr) return;
        if (registered_) libusb_hotplug_deregister_callback(ctx_, handle_);
        libusb_exit(ctx_);
    }
    bool open() {
        if (libusb_init(&ctx_) != 0) {
            ctx_ = nullptr;
            return false;
        }
        if (libusb_has_capability(LIBUSB_CAP_HAS_HOTPLUG) == 0) return false;
        registered_ = libusb_hotplug_register_callback(ctx_, LIBUSB_HOTPLUG_EVENT_DEVICE_ARRIVED, static_cast<libusb_hotplug_flag>(0),
                                                       LIBUSB_HOTPLUG_MATCH_ANY, LIBUSB_HOTPLUG_MATCH_ANY, LIBUSB_HOTPLUG_MATCH_ANY,
                                                       &LibusbHotplug::arrived, this, &handle_) == LIBUSB_SUCCESS;
        return registered_;
    }
    bool wait_for_arrival(double timeout_s) override {
        const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(std::max(0.0, timeout_s));
        while (arrivals_ == 0) {
            const double left = std::chrono::duration<double>(deadline - std::chrono::steady_clock::now()).count();
            if (left <= 0) break;
            const double slice = std::min(left, 0.1);  // bounded, whatever the event loop does
            timeval tv{static_cast<time_t>(slice), static_cast<suseconds_t>((slice - std::floor(slice)) * 1e6)};
            if (libusb_handle_events_timeout_completed(ctx_, &tv, nullptr) != 0) {
                std::this_thread::sleep_for(std::chrono::duration<double>(slice));
            }
        }
        const bool any = arrivals_ > 0;
        arrivals_ = 0;
        return any;
    }

private:
    static int LIBUSB_CALL arrived(libusb_context*, libusb_device*, libusb_hotplug_event, void* self) {
        ++static_cast<LibusbHotplug*>(self)->arrivals_;
        return 0;  // stay registered
    }
    libusb_context* ctx_ = nullptr;
    libusb_hotplug_callback_handle handle_{};
    bool registered_ = false;
    int arrivals_ = 0;
};

}  // namespace

std::unique_ptr<HotplugMonitor> open_usb_hotplug() {
    auto m = std::make_unique<LibusbHotplug>();
    if (!m->open()) return nullptr;
    return m;
}

std::optional<PortInfo> wait_for_device(PortEnumerator& e, const std::function<bool(const PortInfo&)>& accept, const DeviceWait& w) {
    const auto now = [&] {
        if (w.now) return w.now();
        return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
    };
    const auto sleep = [&](double dt) {
        if (w.sleep) w.sleep(dt);
        else std::this_thread::sleep_for(std::chrono::duration<double>(dt));
    };
    const double deadline = now() + std::max(0.0, w.timeout_s);
    double settling_until = -1e300;
    while (true) {
        for (const auto& p : e.list()) {
            if (accept(p)) return p;
        }
        const double t = now();
        const double left = deadline - t;
        if (left <= 0) return std::nullopt;
        if (w.hotplug == nullptr || t < settling_until) {
            sleep(std::min(w.interval_s, left));
        } else if (w.hotplug->wait_for_arrival(std::min(w.rescan_s, left))) {
            settling_until = now() + w.settle_s;
        }
    }
}

std::optional<PortInfo> wait_for_device(PortEnumerator& e, const std::function<bool(const PortInfo&)>& accept,
                                        double timeout_s, double interval_s, const std::function<void(double)>& sleep) {
    // Polling on a clock made of the sleeps, so a test's fake sleep is its clock too.
    double waited = 0;
    DeviceWait w;
    w.timeout_s = timeout_s;
    w.interval_s = interval_s;
    w.now = [&] { return waited; };
    w.sleep = [&](double dt) {
        if (sleep) sleep(dt);
        else std::this_thread::sleep_for(std::chrono::duration<double>(dt));
        waited += dt;
    };
    return wait_for_device(e, accept, w);
}

}  // namespace ductus::drivers
