// Device discovery: `ductus ports` against a faked sysfs (umockdev: an EiBotBoard and a CH340),
// the VID:PID table, and waiting for a device through a fake enumerator.
#include <catch2/catch.hpp>

#include <grp.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "ductus/drivers/discovery.hpp"
#include "support/run_command.hpp"

using namespace ductus;
using namespace ductus::drivers;

TEST_CASE("ductus ports lists a faked EiBotBoard and CH340 with VID:PID, product, serial and kind") {
    const std::string data = (std::filesystem::path(__FILE__).parent_path() / "data" / "usb_plotters.umockdev").string();
    test::TempDir dir;
    const std::string out = dir.file("ports.json");
    const std::string cmd = "timeout 30 umockdev-run -d " + data + " -- " + DUCTUS_BINARY + " ports --json > " + out + " 2>" + dir.file("err");
    REQUIRE(std::system(cmd.c_str()) == 0);
    const auto j = nlohmann::json::parse(test::slurp(out));
    REQUIRE(j["ports"].size() == 2);
    const auto& ebb = j["ports"][0]["path"] == "/dev/ttyACM0" ? j["ports"][0] : j["ports"][1];
    const auto& ch340 = j["ports"][0]["path"] == "/dev/ttyACM0" ? j["ports"][1] : j["ports"][0];
    CHECK(ebb["vid"] == "04d8");
    CHECK(ebb["pid"] == "fd92");
    CHECK(ebb["product"] == "EiBotBoard");
    CHECK(ebb["serial"] == "EBB-0042");
    CHECK(ebb["kind"] == "ebb");
    CHECK(ch340["path"] == "/dev/ttyUSB0");
    CHECK(ch340["vid"] == "1a86");
    CHECK(ch340["pid"] == "7523");
    CHECK(ch340["kind"] == "usb-serial");
    // The text listing too.
    const std::string txt = dir.file("ports.txt");
    REQUIRE(std::system(("timeout 30 umockdev-run -d " + data + " -- " + DUCTUS_BINARY + " ports > " + txt).c_str()) == 0);
    CHECK(test::slurp(txt).find("/dev/ttyACM0  04d8:fd92  EiBotBoard  serial EBB-0042  ebb:") != std::string::npos);
}

TEST_CASE("the VID:PID table recognises the usual plotter boards") {
    REQUIRE(recognise(0x04d8, 0xfd92));
    CHECK(recognise(0x04d8, 0xfd92)->kind == "ebb");
    CHECK(recognise(0x2341, 0x0043)->kind == "arduino");  // any Arduino product
    CHECK(recognise(0x1a86, 0x7523)->kind == "usb-serial");
    CHECK(recognise(0x0403, 0x6001)->kind == "usb-serial");
    CHECK(recognise(0x04d8, 0x0001) == nullptr);
}

namespace {
/// An EiBotBoard as libserialport would list it.
PortInfo ebb_port(const std::string& path) {
    PortInfo p;
    p.path = path;
    p.vid = 0x04d8;
    p.pid = 0xfd92;
    classify(p);
    return p;
}

struct FakeEnumerator : PortEnumerator {
    int calls = 0;
    int appears_at = 3;
    std::vector<PortInfo> list() override {
        ++calls;
        std::vector<PortInfo> v;
        PortInfo tty;
        tty.path = "/dev/ttyS0";
        tty.transport = "native";
        v.push_back(tty);
        if (calls >= appears_at) v.push_back(ebb_port("/dev/ttyACM7"));
        return v;
    }
};
}  // namespace

TEST_CASE("waiting for a device returns when it is plugged in, and gives up at the timeout") {
    FakeEnumerator e;
    double slept = 0;
    auto sleep = [&](double dt) { slept += dt; };
    auto is_ebb = [](const PortInfo& p) { return p.kind == "ebb"; };
    const auto found = wait_for_device(e, is_ebb, 10, 0.25, sleep);
    REQUIRE(found);
    CHECK(found->path == "/dev/ttyACM7");
    CHECK(e.calls == 3);
    CHECK(slept == Approx(0.5));
    FakeEnumerator never;
    never.appears_at = 1000;
    slept = 0;
    CHECK_FALSE(wait_for_device(never, is_ebb, 2, 0.25, sleep));
    CHECK(slept == Approx(2));
    static constexpr std::string_view kinds[] = {"arduino", "ebb"};
    const auto chosen = choose_port(e.list(), kinds);
    REQUIRE(chosen);
    CHECK(chosen->path == "/dev/ttyACM7");
}

namespace {
/// A USB bus on a fake clock: the board arrives at `arrives_at`, its tty node `tty_delay` later.
struct FakeBus {
    double now = 0, arrives_at = 1e9, tty_delay = 0.6;
    int waits = 0, lists = 0;
};
struct FakeHotplug final : HotplugMonitor {
    explicit FakeHotplug(FakeBus& b) : bus(b) {}
    bool wait_for_arrival(double timeout_s) override {
        ++bus.waits;
        REQUIRE(timeout_s > 0);
        if (bus.now < bus.arrives_at && bus.now + timeout_s >= bus.arrives_at) {
            bus.now = bus.arrives_at;
            return true;
        }
        bus.now += timeout_s;
        return false;
    }
    FakeBus& bus;
};
struct BusEnumerator final : PortEnumerator {
    explicit BusEnumerator(FakeBus& b) : bus(b) {}
    std::vector<PortInfo> list() override {
        ++bus.lists;
        std::vector<PortInfo> v;
        if (bus.now >= bus.arrives_at + bus.tty_delay) v.push_back(ebb_port("/dev/ttyACM0"));
        return v;
    }
    FakeBus& bus;
};
}  // namespace

TEST_CASE("with hot-plug, waiting lists the ports when a board arrives, polls while its tty appears, and is bounded", "[ports][hotplug]") {
    auto is_ebb = [](const PortInfo& p) { return p.kind == "ebb"; };
    FakeBus bus;
    bus.arrives_at = 7.3;
    FakeHotplug hp(bus);
    BusEnumerator e(bus);
    DeviceWait w;
    w.timeout_s = 30;
    w.hotplug = &hp;
    w.now = [&] { return bus.now; };
    w.sleep = [&](double dt) { bus.now += dt; };
    const auto found = wait_for_device(e, is_ebb, w);
    REQUIRE(found);
    CHECK(found->path == "/dev/ttyACM0");
    // Found within one polling interval of the tty node appearing, not at the next 2 s rescan.
    CHECK(bus.now >= 7.9);
    CHECK(bus.now <= 7.9 + w.interval_s + 1e-9);
    // Between arrivals it waited on the bus (rescan every 2 s), not by polling every 0.25 s.
    CHECK(bus.waits == 4);
    CHECK(bus.lists == 4 + 4);  // before each wait, then at 7.3, 7.55, 7.8, 8.05

    // No board: gives up at the timeout, every wait within it.
    FakeBus none;
    FakeHotplug hp2(none);
    BusEnumerator e2(none);
    w.hotplug = &hp2;
    w.timeout_s = 5;
    w.now = [&] { return none.now; };
    w.sleep = [&](double dt) { none.now += dt; };
    CHECK_FALSE(wait_for_device(e2, is_ebb, w));
    CHECK(none.now == Approx(5));
    CHECK(none.waits == 3);  // 2 + 2 + 1 s

    // Without hot-plug the same wait polls.
    FakeBus polled;
    polled.arrives_at = 1.0;
    BusEnumerator e3(polled);
    w.hotplug = nullptr;
    w.timeout_s = 10;
    w.now = [&] { return polled.now; };
    w.sleep = [&](double dt) { polled.now += dt; };
    REQUIRE(wait_for_device(e3, is_ebb, w));
    CHECK(polled.waits == 0);
    CHECK(polled.now == Approx(1.75));  // the first 0.25 s tick after 1.6 s
}

TEST_CASE("libusb hot-plug opens where libusb has it, and an empty bus only times out", "[ports][hotplug]") {
    auto hp = open_usb_hotplug();
    if (!hp) {
        WARN("libusb has no hot-plug here (or no USB at all): ductus polls");
        return;
    }
    // Returns (the call is bounded by its timeout), and nothing is plugged in inside the sandbox.
    CHECK_FALSE(hp->wait_for_arrival(0.2));
}

// --- why a port cannot be opened (issue 23) -------------------------------------------------------

TEST_CASE("a port this user may not open is explained: the group to join and the udev rules", "[ports][access]") {
    NodeAccessContext node{"root", "dialout", "crw-rw----", false, false};
    const PortAccess a = describe_port_access("/dev/ttyUSB0", EACCES, node);
    CHECK_FALSE(a.ok);
    CHECK(a.error == EACCES);
    CHECK(a.cause == "permission denied: /dev/ttyUSB0 (root:dialout, crw-rw----)");
    CHECK(a.fix.find("add yourself to the dialout group (sudo usermod -aG dialout $USER, then log in again)") == 0);
    CHECK(a.fix.find("udev rules (/usr/lib/udev/rules.d/70-ductus.rules") != std::string::npos);
    CHECK(a.message() == a.cause + ": " + a.fix);
    // Added to the group since logging in: the session, not the group, is what is missing.
    node.in_group_database = true;
    const PortAccess later = describe_port_access("/dev/ttyUSB0", EACCES, node);
    CHECK(later.fix.find("you are in the dialout group, but this login session is not yet: log out and in again") == 0);
    // A node only root's group may use: the rules, not a group to join.
    const PortAccess rooted = describe_port_access("/dev/ttyACM0", EPERM, {"root", "root", "crw-------", false, false});
    CHECK(rooted.fix.find("install ductus's udev rules") == 0);
    CHECK(rooted.fix.find("usermod") == std::string::npos);
    // Gone, or no device behind it.
    CHECK(describe_port_access("/dev/ttyACM3", ENOENT, {}).cause == "no such device node: /dev/ttyACM3");
    CHECK(describe_port_access("/dev/ttyACM3", ENXIO, {}).fix == "unplug and replug the device");
    CHECK(describe_port_access("/dev/ttyACM3", 0, {}).ok);
}

TEST_CASE("ductus ports checks a node given on the command line: missing, usable, or not for this user", "[ports][access]") {
    test::TempDir dir;
    // Missing (works as root too: no permission check is involved).
    const auto missing = test::run_ductus("ports --json " + dir.file("ttyGONE"), 30);
    REQUIRE(missing.exit_code == 0);
    const auto mj = nlohmann::json::parse(missing.out);
    const auto& entry = mj["ports"].back();
    CHECK(entry["path"] == dir.file("ttyGONE"));
    CHECK(entry["access"]["ok"] == false);
    CHECK(entry["access"]["errno"] == "ENOENT");
    const auto missing_text = test::run_ductus("ports " + dir.file("ttyGONE"), 30);
    CHECK(missing_text.out.find(dir.file("ttyGONE") + "  (unrecognised)\n  cannot open: no such device node: " + dir.file("ttyGONE")) !=
          std::string::npos);

    // A node as udev makes it for a USB-serial board: root:dialout, mode 0660.
    const std::string node = dir.file("ttyUSB9");
    std::ofstream(node).put('\n');
    const group* dialout = ::getgrnam("dialout");
    REQUIRE(dialout != nullptr);  // Debian's static group 20
    REQUIRE(::chown(node.c_str(), 0, dialout->gr_gid) == 0);
    REQUIRE(::chmod(node.c_str(), 0660) == 0);
    std::filesystem::permissions(dir.path(), std::filesystem::perms::owner_all | std::filesystem::perms::group_exec |
                                                 std::filesystem::perms::others_exec);
    // This process may use it (as root, or as its owner).
    const auto mine = nlohmann::json::parse(test::run_ductus("ports --json " + node, 30).out);
    CHECK(mine["ports"].back()["access"]["ok"] == (::geteuid() == 0));

    // An unprivileged user outside dialout may not: run ductus as `nobody` (tests run as root, where
    // every permission check passes). Needs setpriv and a build folder `nobody` can read.
    const std::string as_nobody = "timeout 30 setpriv --reuid=65534 --regid=65534 --clear-groups ";
    if (::geteuid() != 0 || std::system((as_nobody + DUCTUS_BINARY + " --version >/dev/null 2>&1").c_str()) != 0) {
        WARN("skipped the unprivileged run: needs root, setpriv and a ductus binary that user 65534 can run");
        return;
    }
    const std::string out = dir.file("nobody.json"), txt = dir.file("nobody.txt");
    REQUIRE(std::system((as_nobody + DUCTUS_BINARY + " ports --json " + node + " >" + out).c_str()) == 0);
    const auto theirs = nlohmann::json::parse(test::slurp(out))["ports"].back();
    CHECK(theirs["access"]["ok"] == false);
    CHECK(theirs["access"]["errno"] == "EACCES");
    CHECK(theirs["access"]["cause"] == "permission denied: " + node + " (root:dialout, -rw-rw----)");
    CHECK(theirs["access"]["fix"].get<std::string>().find("add yourself to the dialout group (sudo usermod -aG dialout $USER") == 0);
    REQUIRE(std::system((as_nobody + DUCTUS_BINARY + " ports " + node + " >" + txt).c_str()) == 0);
    const std::string text = test::slurp(txt);
    CHECK(text.find("cannot open: permission denied: " + node) != std::string::npos);
    CHECK(text.find("udev rules") != std::string::npos);
}
