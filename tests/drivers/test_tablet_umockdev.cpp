// The live path (libevdev on /dev/input/eventN) under umockdev: the Wacom fixture becomes a mocked
// device whose events umockdev replays in real time. Skipped (with a warning) without umockdev-run.
#include <catch2/catch.hpp>

#include <cmath>
#include <string>

#include <nlohmann/json.hpp>

#include "drivers/tablet_fixtures.hpp"
#include "drivers/umockdev_fixture.hpp"
#include "ductus/planner/drawing_io.hpp"
#include "support/run_command.hpp"

using namespace ductus;

namespace {

std::string umockdev_prefix(const test::UmockdevFiles& f) {
    return "timeout -k 5 60 umockdev-run -d " + f.device + " -i " + f.node + "=" + f.ioctl + " -e " + f.node + "=" + f.events + " -- ";
}

/// A testbed mocking the tablet of one evemu fixture; `run` runs a shell command inside it.
struct MockedTablet {
    explicit MockedTablet(const std::string& fixture, int event_number = 7) {
        const auto path = test::evemu_dir() / fixture;
        files = test::write_umockdev_testbed(drivers::parse_evemu(test::slurp(path), path.string()), dir.path().string(), event_number);
    }
    [[nodiscard]] test::CommandResult run(const std::string& command) const {
        return test::run_ductus(std::string("--version >/dev/null && ").append(umockdev_prefix(files)) + command, 60);
    }
    test::TempDir dir;
    test::UmockdevFiles files;
};

// Positions and pressures are the fixture's exactly; times come from umockdev's replay clock, so only
// their order is checked (no timing assertions).
void check_live_take(const Trace& take, std::size_t strokes) {
    const auto& want = test::wacom_pen_strokes();
    REQUIRE(take.strokes.size() == strokes);
    double last = -1.0;
    for (std::size_t s = 0; s < strokes; ++s) {
        REQUIRE(take.strokes[s].points.size() == want[s].size());
        for (std::size_t i = 0; i < want[s].size(); ++i) {
            const TracePoint& p = take.strokes[s].points[i];
            CHECK(p.position.x == Approx(test::wacom_x_mm(want[s][i].x)).margin(1e-9));
            CHECK(p.position.y == Approx(test::wacom_y_mm(want[s][i].y)).margin(1e-9));
            CHECK(p.pressure == test::wacom_pressure(want[s][i].pressure));
            CHECK(p.t >= last);
            last = p.t;
        }
    }
}

}  // namespace

TEST_CASE("umockdev: ductus record --device reads a mocked Wacom pen through libevdev", "[tablet][umockdev]") {
    if (!test::have_umockdev()) {
        WARN("umockdev-run not installed: live libevdev path not tested");
        return;
    }
    const MockedTablet tablet("wacom_pen.evemu");
    const std::string out = tablet.dir.file("live.gml");
    // The events span 1.53 s; the take stops by itself after 2.5 s.
    const auto r = tablet.run(std::string(DUCTUS_BINARY) + " record --device " + tablet.files.node + " -o " + out + " --duration 2.5 --json");
    INFO(r.err);
    REQUIRE(r.exit_code == 0);
    CHECK(r.out.find("\"stopped_by\":\"duration\"") != std::string::npos);
    CHECK(r.out.find("\"events\":111") != std::string::npos);
    check_live_take(read_drawing_file(out), 3);
}

TEST_CASE("umockdev: SIGTERM during a live take saves a complete GML", "[tablet][umockdev]") {
    if (!test::have_umockdev()) {
        WARN("umockdev-run not installed: live libevdev path not tested");
        return;
    }
    const MockedTablet tablet("wacom_pen.evemu");
    const std::string out = tablet.dir.file("live.gml");
    // No --device: the pen is found under /dev/input. No --duration: the take runs until the signal;
    // wait for the stroke data, then TERM it by PID.
    const std::string script = std::string(DUCTUS_BINARY) + " record -o " + out +
                               " --json & pid=$!; sleep 4; kill -TERM $pid; wait $pid";
    const auto r = tablet.run("sh -c '" + script + "'");
    INFO(r.err);
    REQUIRE(r.exit_code == 0);
    CHECK(r.out.find("\"stopped_by\":\"signal\"") != std::string::npos);
    const Trace take = read_drawing_file(out);
    check_live_take(take, take.strokes.size());  // whatever arrived before the signal, exactly
    CHECK(take.strokes.size() == 3);
}

TEST_CASE("umockdev: record --list finds the mocked pen under /dev/input", "[tablet][umockdev]") {
    if (!test::have_umockdev()) {
        WARN("umockdev-run not installed: device discovery not tested");
        return;
    }
    const MockedTablet tablet("wacom_pen.evemu", 3);
    const auto r = tablet.run(std::string(DUCTUS_BINARY) + " record --list");
    INFO(r.err);
    REQUIRE(r.exit_code == 0);
    const auto list = nlohmann::json::parse(r.out);
    REQUIRE(list.size() == 1);
    CHECK(list[0]["path"] == "/dev/input/event3");
    CHECK(list[0]["kind"] == "pen");
    CHECK(list[0]["name"] == "Wacom Intuos Pro M Pen");
}

TEST_CASE("umockdev: a kernel SYN_DROPPED goes through libevdev's sync mode", "[tablet][umockdev]") {
    if (!test::have_umockdev()) {
        WARN("umockdev-run not installed: libevdev sync path not tested");
        return;
    }
    // The mocked device's ioctls report every key released and every axis at 0, so the state libevdev
    // reads back after the drop is "pen out of proximity": the stroke ends at the drop, and neither the
    // garbage frame nor the frames after it (no new proximity) draw.
    const MockedTablet tablet("wacom_syn_dropped.evemu");
    const std::string out = tablet.dir.file("live.gml");
    const auto r = tablet.run(std::string(DUCTUS_BINARY) + " record --device " + tablet.files.node + " -o " + out + " --duration 1.5 --json");
    INFO(r.err);
    REQUIRE(r.exit_code == 0);
    const auto summary = nlohmann::json::parse(r.out);
    CHECK(summary["dropped"] == 1);
    const Trace take = read_drawing_file(out);
    REQUIRE(take.strokes.size() == 1);
    const auto& want = test::wacom_dropped_strokes()[0];
    REQUIRE(take.strokes[0].points.size() == 2);
    for (std::size_t i = 0; i < 2; ++i) {
        CHECK(take.strokes[0].points[i].position.x == Approx(test::wacom_x_mm(want[i].x)).margin(1e-9));
        CHECK(take.strokes[0].points[i].pressure == test::wacom_pressure(want[i].pressure));
    }
}
