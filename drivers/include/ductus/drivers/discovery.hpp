#pragma once
// Finding devices: serial ports with their USB identity (libserialport), USB devices (libusb), a
// table of known VID:PID pairs, and waiting for a device to be plugged in (DESIGN §8).
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace ductus::drivers {

struct KnownDevice {
    std::uint16_t vid;
    std::optional<std::uint16_t> pid;  ///< nullopt: any product of this vendor
    std::string_view kind;             ///< "ebb", "arduino", "usb-serial"
    std::string_view name;
};

/// EiBotBoard 04d8:fd92, Arduino 2341:*, 2a03:*, CH340 1a86:7523, CP210x 10c4:ea60, FTDI 0403:6001/6015, …
std::span<const KnownDevice> known_devices();
const KnownDevice* recognise(std::uint16_t vid, std::uint16_t pid);

struct PortInfo {
    std::string path;
    std::string description;
    std::string transport;  ///< usb, native, bluetooth
    std::optional<std::uint16_t> vid, pid;
    std::string manufacturer, product, serial;
    std::string kind;       ///< from known_devices(), empty if unknown
    std::string kind_name;
};

/// The seam for tests: something that lists serial ports.
class PortEnumerator {
public:
    virtual ~PortEnumerator() = default;
    virtual std::vector<PortInfo> list() = 0;
};

/// Serial ports as libserialport sees them (works under umockdev's fake sysfs).
class SerialPortEnumerator final : public PortEnumerator {
public:
    std::vector<PortInfo> list() override;
};

struct UsbDeviceInfo {
    int bus = 0, address = 0;
    std::uint16_t vid = 0, pid = 0;
    std::string kind, kind_name;
};
/// USB devices through libusb (empty when there is no USB bus, as in sandboxes).
std::vector<UsbDeviceInfo> list_usb_devices();

/// Fills kind/kind_name from the table.
void classify(PortInfo& p);

/// Whether this process may open a device node for reading and writing, and if not why and what to
/// do (issue 23: `ductus ports` says so instead of `plot` failing later). Checked with
/// access(R_OK | W_OK), never by opening the node: opening an Arduino's port resets the board.
struct PortAccess {
    bool ok = true;
    int error = 0;       ///< errno of the failed check (EACCES, ENOENT, …)
    std::string cause;   ///< "permission denied: /dev/ttyUSB0 (root:dialout, crw-rw----)"
    std::string fix;     ///< what to do about it; empty when nothing specific helps
    [[nodiscard]] std::string message() const { return fix.empty() ? cause : cause + ": " + fix; }
};

/// Who may use a node, and whether this user is in its group now (this login session) or only in
/// the group database (added since logging in).
struct NodeAccessContext {
    std::string owner, group;   ///< names (numbers when unknown); empty when the node could not be read
    std::string mode;           ///< "crw-rw----"
    bool in_group_now = false;
    bool in_group_database = false;
};

/// The udev rules file the package installs (packaging/udev/70-ductus.rules).
inline constexpr std::string_view kUdevRulesPath = "/usr/lib/udev/rules.d/70-ductus.rules";

PortAccess check_port_access(const std::string& path);
/// The classification and wording, for any errno (the seam for tests: they run as root).
PortAccess describe_port_access(const std::string& path, int error, const NodeAccessContext& node);
/// The node's owner, group and mode, and this process's membership in that group.
NodeAccessContext node_access_context(const std::string& path);

/// The first port whose kind is in `kinds` (in order of preference), else nullopt.
std::optional<PortInfo> choose_port(const std::vector<PortInfo>& ports, std::span<const std::string_view> kinds);

/// Arrivals on the USB bus: wait_for_arrival() blocks until a device is plugged in (true) or
/// timeout_s passes (false). The seam for tests; open_usb_hotplug() is the real one.
class HotplugMonitor {
public:
    virtual ~HotplugMonitor() = default;
    virtual bool wait_for_arrival(double timeout_s) = 0;
};

/// libusb's hot-plug callback (LIBUSB_HOTPLUG_EVENT_DEVICE_ARRIVED, any device) where
/// libusb_has_capability(LIBUSB_CAP_HAS_HOTPLUG); nullptr where libusb cannot init or has no hot-plug.
std::unique_ptr<HotplugMonitor> open_usb_hotplug();

struct DeviceWait {
    double timeout_s = 0;
    double interval_s = 0.25;     ///< polling period without hot-plug, and while a new device settles
    double rescan_s = 2.0;        ///< with hot-plug: list the ports at least this often anyway
    double settle_s = 3.0;        ///< after an arrival, poll at interval_s this long (the tty node follows the USB device)
    HotplugMonitor* hotplug = nullptr;   ///< nullptr: poll only
    std::function<void(double)> sleep;   ///< injectable for tests (default: this thread sleeps)
    std::function<double()> now;         ///< injectable for tests (default: steady clock)
};

/// Lists the ports until `accept` takes one or the timeout passes (every wait is bounded by it).
/// With a hot-plug monitor the ports are listed again at once when a USB device arrives, then every
/// interval_s while it settles, and every rescan_s otherwise; without one, every interval_s.
std::optional<PortInfo> wait_for_device(PortEnumerator& e, const std::function<bool(const PortInfo&)>& accept, const DeviceWait& w);

/// Polling only (every interval_s), as above. `sleep` is injectable for tests.
std::optional<PortInfo> wait_for_device(PortEnumerator& e, const std::function<bool(const PortInfo&)>& accept,
                                        double timeout_s, double interval_s = 0.25,
                                        const std::function<void(double)>& sleep = {});

}  // namespace ductus::drivers
