// The GRBL streamer against a fake GRBL over the loopback: character counting, errors, alarms,
// hold and resume, check mode, timeouts.
#include <catch2/catch.hpp>

#include "ductus/drivers/loopback.hpp"
#include "ductus/firmware_link/grbl_streamer.hpp"
#include "support/fake_grbl.hpp"
#include "support/link_programs.hpp"

using namespace ductus;
using namespace ductus::link;

namespace {

std::vector<StreamLine> to_stream(const std::vector<std::string>& lines) {
    std::vector<StreamLine> out;
    for (std::size_t i = 0; i < lines.size(); ++i) out.push_back({lines[i], static_cast<long>(i)});
    return out;
}

// Pumps bytes both ways until the streamer finishes; checks the byte budget on every cycle.
void run(GrblStreamer& s, drivers::LoopbackTransport& t, drivers::VirtualClock& clock, double limit_s = 3600,
         const std::function<void()>& each = {}) {
    char buf[512];
    while (!s.finished() && clock.now() < limit_s) {
        const std::string out = s.poll(clock.now());
        if (!out.empty()) t.write(out);
        const std::size_t n = t.read(buf, 0.002);
        if (n) s.receive({buf, n}, clock.now());
        REQUIRE(s.in_flight_bytes() <= 127);
        if (each) each();
    }
}

}  // namespace

TEST_CASE("the streamer never has more than 127 bytes un-acknowledged, over random programs and reply timing") {
    for (unsigned seed = 1; seed <= 12; ++seed) {
        const auto program = test::random_plot_program(seed, 8);
        test::FakeGrbl dev(seed, seed % 3 == 0 ? 0.0 : 0.004 * seed);
        drivers::VirtualClock clock;
        drivers::LoopbackTransport t(dev, clock, {0.001, seed % 2 ? 115200.0 : 0.0, {}});
        GrblStreamerOptions o;
        o.read_settings = seed % 2 == 0;
        GrblStreamer s(to_stream(program), o, clock.now());
        run(s, t, clock);
        INFO("seed " << seed << ": " << s.failure());
        REQUIRE(s.phase() == GrblPhase::Done);
        CHECK(s.lines_acked() == program.size());
        CHECK(s.max_in_flight_bytes() <= 127);
        CHECK(s.max_in_flight_bytes() > 60);  // it did fill the buffer
        CHECK(dev.overflows == 0);
        CHECK(dev.max_rx <= 127);
        REQUIRE(dev.executed.size() == program.size());
        for (std::size_t i = 0; i < program.size(); ++i) CHECK(dev.executed[i].line == program[i]);
        if (o.read_settings) CHECK(s.settings().at(110) == Approx(6000));
    }
}

TEST_CASE("send-response mode keeps one line in flight") {
    const auto program = test::random_plot_program(7, 3);
    test::FakeGrbl dev(7, 0.002);
    drivers::VirtualClock clock;
    drivers::LoopbackTransport t(dev, clock);
    GrblStreamerOptions o;
    o.send_response = true;
    GrblStreamer s(to_stream(program), o, clock.now());
    std::size_t max_lines_bytes = 0;
    run(s, t, clock, 3600, [&] { max_lines_bytes = std::max(max_lines_bytes, s.in_flight_bytes()); });
    REQUIRE(s.phase() == GrblPhase::Done);
    std::size_t longest = 0;
    for (const auto& l : program) longest = std::max(longest, l.size() + 1);
    CHECK(max_lines_bytes <= longest);
}

TEST_CASE("an error stops the stream by default and is named, continue-on-error goes on") {
    auto program = test::random_plot_program(3, 4);
    program[10] = "G1 BAD X1";
    for (const bool go_on : {false, true}) {
        test::FakeGrbl dev(3);
        drivers::VirtualClock clock;
        drivers::LoopbackTransport t(dev, clock);
        GrblStreamerOptions o;
        o.continue_on_error = go_on;
        GrblStreamer s(to_stream(program), o, clock.now());
        run(s, t, clock);
        CHECK(s.errors() == 1);
        if (go_on) {
            CHECK(s.phase() == GrblPhase::Done);
            CHECK(dev.executed.size() == program.size() - 1);
        } else {
            REQUIRE(s.phase() == GrblPhase::Failed);
            CHECK(s.failure().find("program line 11: error:20 (Unsupported command") != std::string::npos);
            CHECK(s.lines_sent() < program.size());
            // Lines already buffered still ran (GRBL does not stop them); nothing after them.
            CHECK(dev.executed.size() < program.size() - 1);
        }
    }
}

TEST_CASE("an alarm fails the stream with GRBL's explanation") {
    auto program = test::random_plot_program(4, 4);
    program[12] = "G1 ALARMME";
    test::FakeGrbl dev(4);
    drivers::VirtualClock clock;
    drivers::LoopbackTransport t(dev, clock);
    GrblStreamer s(to_stream(program), {}, clock.now());
    run(s, t, clock);
    REQUIRE(s.phase() == GrblPhase::Failed);
    CHECK(s.alarms() == 1);
    CHECK(s.failure().find("ALARM:2 (Soft limit") != std::string::npos);
}

TEST_CASE("bytes before the welcome line are discarded") {
    struct Noisy : test::FakeGrbl {
        bool first = true;
        std::string advance(double dt) override {
            std::string out = test::FakeGrbl::advance(dt);
            if (first) {
                first = false;
                return std::string("\x00\xfe\x7f garbage ok error:3\r\n", 23) + out;
            }
            return out;
        }
    } dev;
    drivers::VirtualClock clock;
    drivers::LoopbackTransport t(dev, clock);
    const auto program = test::random_plot_program(5, 2);
    GrblStreamer s(to_stream(program), {}, clock.now());
    run(s, t, clock);
    REQUIRE(s.phase() == GrblPhase::Done);
    CHECK(s.errors() == 0);
    CHECK(s.version() == "1.1h");
}

TEST_CASE("feed hold stops the machine and resume finishes the program") {
    const auto program = test::random_plot_program(6, 6);
    test::FakeGrbl dev(6);
    drivers::VirtualClock clock;
    drivers::LoopbackTransport t(dev, clock);
    GrblStreamer s(to_stream(program), {}, clock.now());
    bool held = false, resumed = false;
    std::size_t executed_at_hold = 0;
    double hold_at = 0;
    run(s, t, clock, 3600, [&] {
        if (!held && dev.executed.size() > 15) {
            s.feed_hold();
            held = true;
            hold_at = clock.now();
            executed_at_hold = dev.executed.size();
        }
        if (held && !resumed && clock.now() > hold_at + 2.0) {
            // Nothing ran during the hold.
            CHECK(dev.executed.size() <= executed_at_hold + 1);
            REQUIRE(s.last_status());
            CHECK(s.last_status()->state == "Hold:0");
            s.resume();
            resumed = true;
        }
    });
    REQUIRE(resumed);
    REQUIRE(s.phase() == GrblPhase::Done);
    CHECK(dev.executed.size() == program.size());
}

TEST_CASE("check mode runs the program in $C first and draws only a clean one") {
    auto program = test::random_plot_program(8, 3);
    {
        test::FakeGrbl dev(8);
        drivers::VirtualClock clock;
        drivers::LoopbackTransport t(dev, clock);
        GrblStreamerOptions o;
        o.check_first = true;
        GrblStreamer s(to_stream(program), o, clock.now());
        run(s, t, clock);
        REQUIRE(s.phase() == GrblPhase::Done);
        CHECK(dev.executed.size() == program.size());
    }
    program[5] = "G1 BAD";
    test::FakeGrbl dev(8);
    drivers::VirtualClock clock;
    drivers::LoopbackTransport t(dev, clock);
    GrblStreamerOptions o;
    o.check_first = true;
    GrblStreamer s(to_stream(program), o, clock.now());
    run(s, t, clock);
    REQUIRE(s.phase() == GrblPhase::Failed);
    CHECK(s.failure().find("check mode ($C) found 1 error") != std::string::npos);
    CHECK(s.failure().find("program line 6") != std::string::npos);
    CHECK(dev.executed.empty());
}

TEST_CASE("over-long lines are refused before anything is sent") {
    std::vector<StreamLine> lines = {{"G1 X" + std::string(80, '1'), 0}};
    CHECK_THROWS_AS(GrblStreamer(lines, {}, 0.0), InputError);
}

TEST_CASE("a silent device times out with a clear error") {
    struct Mute : drivers::LoopbackDevice {
        void receive(std::string_view) override {}
        std::string advance(double) override { return {}; }
    } dev;
    drivers::VirtualClock clock;
    drivers::LoopbackTransport t(dev, clock);
    GrblStreamer s(to_stream(test::random_plot_program(1, 1)), {}, clock.now());
    try {
        run(s, t, clock, 60);
        FAIL("no timeout");
    } catch (const LinkTimeout& e) {
        CHECK(std::string(e.what()).find("no answer from the device within 10.0 s") != std::string::npos);
        CHECK(clock.now() < 11);
    }
}

TEST_CASE("an answer lost on the line times out while the device reports Idle, instead of waiting forever") {
    // Status reports keep arriving, so silence never shows; the device is Idle with a line unanswered.
    struct LosesAnOk : test::FakeGrbl {
        int oks = 0;
        std::string advance(double dt) override {
            std::string out = test::FakeGrbl::advance(dt);
            for (auto at = out.find("ok\r\n"); at != std::string::npos; at = out.find("ok\r\n", at + 1)) {
                if (++oks == 9) {
                    out[at] = '#';  // "#k": not an answer
                    break;
                }
            }
            return out;
        }
    } dev;
    drivers::VirtualClock clock;
    drivers::LoopbackTransport t(dev, clock);
    const auto program = test::random_plot_program(3, 2, 6);
    GrblStreamerOptions o;
    o.read_settings = false;
    GrblStreamer s(to_stream(program), o, clock.now());
    try {
        run(s, t, clock, 600);
        FAIL("no timeout");
    } catch (const LinkTimeout& e) {
        CHECK(std::string(e.what()).find("Idle") != std::string::npos);
        CHECK(std::string(e.what()).find("unanswered") != std::string::npos);
        CHECK(clock.now() < 60);  // the drawing takes seconds; the timeout 5 s of Idle after it
    }
}

TEST_CASE("send-response sends the next line the moment an ok arrives, and at most the lines the user allows") {
    const std::vector<std::string> program = {"G21 G90", "G1 X1 Y1 F600", "G1 X2 Y1", "G1 X3 Y1", "G1 X4 Y2"};
    for (const std::size_t window : {std::size_t{1}, std::size_t{2}}) {
        GrblStreamerOptions o;
        o.send_response = true;
        o.send_response_lines = window;
        o.read_settings = false;
        o.distinct_tol_mm = 0;
        GrblStreamer s(to_stream(program), o, 0.0);
        CHECK(s.poll(0.0) == "?");  // probing for the device
        s.receive("<Idle|MPos:0.000,0.000,0.000|FS:0,0>\r\n", 0.001);
        REQUIRE(s.phase() == GrblPhase::Streaming);
        std::string sent = s.poll(0.001);
        CHECK(s.lines_sent() == window);
        for (std::size_t acked = 0; acked < program.size(); ++acked) {
            // No second poll, no status report, no time passing: the answer alone releases the next line.
            s.receive("ok\r\n", 0.002);
            sent += s.poll(0.002);
            CHECK(s.lines_sent() == std::min(program.size(), acked + 1 + window));
            CHECK(s.lines_sent() - s.lines_acked() <= window);
        }
        std::string expected;
        for (const auto& l : program) expected += l + "\n";
        CHECK(sent == expected);
        CHECK(s.lines_acked() == program.size());
    }
}

TEST_CASE("the lines that make GRBL empty its planner: pen commands, dwells, pauses and ends") {
    for (const char* yes : {"M3 S1000", "M5", "m5", "G4 P0.15", "G4P0.05", "M0", "M2", "M30", "M8", "G1 X1 M5"}) {
        INFO(yes);
        CHECK(grbl_empties_planner(yes));
    }
    for (const char* no : {"G1 X10 Y10 F600", "G0 Z3", "G40", "G43.1 Z1", "M62", "$H", "G21 G90", "S500", "(M5) G1 X1"}) {
        INFO(no);
        CHECK_FALSE(grbl_empties_planner(no));
    }
}
