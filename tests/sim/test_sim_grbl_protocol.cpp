// SimGrbl answers like GRBL 1.1: welcome, ok/error codes, buffer overflow, hold/resume, reset, check mode.
#include <catch2/catch.hpp>

#include <cmath>
#include <deque>
#include <string>
#include <utility>
#include <vector>

#include "ductus/sim/loopback.hpp"
#include "ductus/sim/sim_grbl.hpp"

using namespace ductus::sim;

namespace {

SimGrblOptions fast_options() {
    SimGrblOptions o;
    o.settings.values[110] = o.settings.values[111] = 6000.0;  // 100 mm/s
    o.settings.values[120] = o.settings.values[121] = 500.0;
    o.settings.values[100] = o.settings.values[101] = 100.0;
    return o;
}

// Sends one line and returns the first answer line that is ok or error:N.
std::string ask(Loopback& link, const std::string& line, double timeout = 5.0) {
    link.write(line + "\n");
    for (;;) {
        const std::string reply = link.read_line(timeout);
        if (reply.empty() || reply == "ok" || reply.rfind("error:", 0) == 0) return reply;
    }
}

}  // namespace

TEST_CASE("SimGrbl prints the GRBL 1.1h welcome line at power-on", "[sim][grbl]") {
    SimGrbl grbl;
    Loopback link(grbl);
    CHECK(link.read(0.1) == "\r\nGrbl 1.1h ['$' for help]\r\n");
    CHECK(grbl.state_name() == "Idle");
}

TEST_CASE("SimGrbl answers malformed lines with GRBL 1.1 error codes", "[sim][grbl]") {
    SimGrbl grbl;
    Loopback link(grbl);
    link.read_line(1.0);
    CHECK(ask(link, "G1 X10") == "error:22");          // feed rate never set
    CHECK(ask(link, "1G0") == "error:1");              // expected command letter
    CHECK(ask(link, "G1 X F100") == "error:2");        // bad number format
    CHECK(ask(link, "G1 X1.2.3 F100") == "error:1");   // the second '.' starts a new (invalid) word
    CHECK(ask(link, "G5 X1") == "error:20");           // unsupported command
    CHECK(ask(link, "M7") == "error:20");
    CHECK(ask(link, "G90 G91 X1") == "error:21");      // modal group violation
    CHECK(ask(link, "G0 G1 X1") == "error:24");        // two axis commands (GRBL checks this first)
    CHECK(ask(link, "G1.5 X1") == "error:23");
    CHECK(ask(link, "G0 X1 X2") == "error:25");        // word repeated
    CHECK(ask(link, "G92") == "error:26");             // G92 needs axis words
    CHECK(ask(link, "G4") == "error:28");              // dwell needs P
    CHECK(ask(link, "G0 X1 P3") == "error:36");        // P unused
    CHECK(ask(link, "G2 X10 Y0 R2 F100") == "error:34");  // radius too small for the chord
    CHECK(ask(link, "F-1") == "error:4");
    CHECK(ask(link, "$999=1") == "error:3");
    CHECK(ask(link, "$110=-5") == "error:4");
    CHECK(ask(link, "$20=1") == "error:10");            // soft limits need homing
    CHECK(ask(link, "$H") == "error:5");                // homing disabled
    // Errors leave the parser state untouched: F is still undefined after a failed line.
    CHECK(ask(link, "G1 X5 F100 Q1") == "error:20");
    CHECK(ask(link, "G1 X5") == "error:22");
    // 79 characters after stripping spaces and comments are fine, 80 are not.
    const std::string digits79 = "G1X" + std::string(70, '1') + "F100";  // 3 + 70 + 4 = 77
    CHECK(ask(link, "(comment) " + digits79 + "  ;tail") == "ok");
    CHECK(ask(link, "G0X" + std::string(76, '0') + "1") == "error:11");  // 80 characters
    CHECK(ask(link, "G0 X" + std::string(75, '0')) == "ok");           // 79, spaces stripped
    CHECK(ask(link, "") == "ok");                                     // empty line: ok
    CHECK(ask(link, "g21 g90 (mm, absolute) g0 x0 y0") == "ok");
}

TEST_CASE("SimGrbl lists and changes settings", "[sim][grbl]") {
    SimGrbl grbl;
    Loopback link(grbl);
    link.read_line(1.0);
    link.write("$$\n");
    std::string all;
    for (int i = 0; i < 40; ++i) {
        const std::string l = link.read_line(1.0);
        if (l.empty() || l == "ok") break;
        all += l + "\n";
    }
    CHECK(all.find("$11=0.010\n") != std::string::npos);
    CHECK(all.find("$12=0.002\n") != std::string::npos);
    CHECK(all.find("$110=500.000\n") != std::string::npos);
    CHECK(all.find("$120=10.000\n") != std::string::npos);
    CHECK(all.find("$0=10\n") != std::string::npos);
    CHECK(ask(link, "$110=3000") == "ok");
    CHECK(ask(link, "$11=0.05") == "ok");
    CHECK(grbl.settings().get(110) == 3000.0);
    CHECK(grbl.settings().junction_deviation() == 0.05);
}

TEST_CASE("SimGrbl loses the bytes that arrive while its 128-byte buffer is full", "[sim][grbl]") {
    SimGrbl grbl(fast_options());
    Loopback link(grbl, {115200.0});
    link.read_line(1.0);
    // A one-second dwell blocks the main loop; everything streamed meanwhile piles up.
    link.write("G4 P1\n");
    std::string burst;
    for (int i = 0; burst.size() < 300; ++i) burst += "G0 X" + std::to_string(i % 10) + "\n";
    link.write(burst);
    link.advance(0.5);  // 300 bytes take 26 ms at 115200 baud
    CHECK(grbl.rx_used() == 128);
    CHECK(grbl.bytes_lost() == burst.size() - 128);
    grbl.run_until_idle(30.0);
    CHECK(grbl.rx_used() == 0);
    // Lines cut by the loss come out as other commands or errors; the count of answers shows it.
    std::size_t answers = 0;
    for (const auto& r : grbl.lines()) answers += r.text.empty() ? 0 : 1;
    CHECK(answers < 1 + burst.size() / 6);
}

TEST_CASE("SimGrbl keeps every byte under character counting", "[sim][grbl]") {
    SimGrbl grbl(fast_options());
    Loopback link(grbl, {115200.0});
    link.read_line(1.0);
    std::vector<std::string> program;
    for (int i = 0; i < 200; ++i) program.push_back("G1 X" + std::to_string(i % 7) + " Y" + std::to_string(i % 5) + " F3000");
    std::deque<std::size_t> in_flight;
    std::size_t used = 0;
    std::size_t next = 0;
    std::size_t oks = 0;
    while (oks < program.size()) {
        while (next < program.size() && used + program[next].size() + 1 <= 128) {
            link.write(program[next] + "\n");
            in_flight.push_back(program[next].size() + 1);
            used += program[next].size() + 1;
            ++next;
        }
        const std::string reply = link.read_line(10.0);
        REQUIRE(!reply.empty());
        REQUIRE(reply == "ok");
        used -= in_flight.front();
        in_flight.pop_front();
        ++oks;
    }
    CHECK(grbl.bytes_lost() == 0);
    CHECK(grbl.lines().size() == program.size());
}

TEST_CASE("SimGrbl answers a line only when the planner has room", "[sim][grbl]") {
    SimGrbl grbl(fast_options());
    Loopback link(grbl);
    link.read_line(1.0);
    CHECK(ask(link, "G1 F600") == "ok");  // 10 mm/s
    std::string lines;
    for (int i = 1; i <= 16; ++i) lines += "G1 X" + std::to_string(i) + "\n";  // fits in 128 bytes
    link.write(lines);
    link.advance(1e-3);
    const std::string burst = link.drain();
    std::size_t oks = 0;
    for (std::size_t p = burst.find("ok"); p != std::string::npos; p = burst.find("ok", p + 1)) ++oks;
    CHECK(oks == 15);
    CHECK(grbl.planner_blocks() == 15);
    // The 16th answer comes when the first 1 mm block has executed.
    const std::string reply = link.read_line(5.0);
    CHECK(reply == "ok");
    const double t_first_block = grbl.lines().back().t_answered;
    CHECK(t_first_block > 0.05);
    CHECK(t_first_block < 0.5);
    bool reached_15 = false;
    for (const auto& o : grbl.planner_occupancy()) reached_15 = reached_15 || o.blocks == 15;
    CHECK(reached_15);
}

TEST_CASE("SimGrbl feed hold decelerates to a stop and resume finishes the move", "[sim][grbl]") {
    SimGrbl grbl(fast_options());
    Loopback link(grbl);
    link.read_line(1.0);
    CHECK(ask(link, "G1 X150 F6000") == "ok");  // 100 mm/s, a = 500 mm/s²
    link.advance(0.5);
    CHECK(grbl.state_name() == "Run");
    CHECK(grbl.speed() == Approx(100.0));
    link.write("!");
    link.advance(0.05);
    CHECK(grbl.state_name() == "Hold:1");
    link.advance(0.2);  // 100 mm/s at 500 mm/s² stops in 0.2 s
    CHECK(grbl.state_name() == "Hold:0");
    CHECK(grbl.speed() == 0.0);
    const double x_hold = grbl.machine_position()[0];
    link.drain();
    link.write("?");
    const std::string status = link.read_line(0.1);
    CHECK(status.rfind("<Hold:0|MPos:", 0) == 0);
    CHECK(status.find("|FS:0,0") != std::string::npos);
    link.advance(1.0);
    CHECK(grbl.machine_position()[0] == Approx(x_hold));
    link.write("~");
    link.advance(0.01);
    CHECK(grbl.state_name() == "Run");
    grbl.run_until_idle(10.0);
    CHECK(grbl.machine_position()[0] == Approx(150.0));
    CHECK(grbl.state_name() == "Idle");
}

TEST_CASE("SimGrbl soft reset while moving raises ALARM:3 and locks until $X", "[sim][grbl]") {
    SimGrbl grbl(fast_options());
    Loopback link(grbl);
    link.read_line(1.0);
    CHECK(ask(link, "G1 X100 F3000") == "ok");
    link.advance(0.3);
    link.write(std::string(1, '\x18'));
    CHECK(link.read_line(0.01) == "ALARM:3");
    // The welcome line comes back after the reset delay.
    CHECK(link.read_line(0.2).empty());
    CHECK(link.read_line(0.5) == "Grbl 1.1h ['$' for help]");
    CHECK(link.read_line(0.1) == "[MSG:'$H'|'$X' to unlock]");
    CHECK(grbl.state_name() == "Alarm");
    const double x = grbl.machine_position()[0];
    CHECK(x > 1.0);
    CHECK(ask(link, "G0 X0") == "error:9");
    link.write("$X\n");
    CHECK(link.read_line(0.1) == "[MSG:Caution: Unlocked]");
    CHECK(link.read_line(0.1) == "ok");
    CHECK(ask(link, "G0 X0") == "ok");
    grbl.run_until_idle(10.0);
    CHECK(grbl.machine_position()[0] == Approx(0.0).margin(1e-9));
}

TEST_CASE("SimGrbl soft reset while idle just restarts", "[sim][grbl]") {
    SimGrbl grbl;
    Loopback link(grbl);
    link.read_line(1.0);
    link.write(std::string(1, '\x18'));
    CHECK(link.read_line(0.01) == "Grbl 1.1h ['$' for help]");
    CHECK(grbl.state_name() == "Idle");
}

TEST_CASE("SimGrbl check mode parses without moving and leaves through a reset", "[sim][grbl]") {
    SimGrbl grbl(fast_options());
    Loopback link(grbl);
    link.read_line(1.0);
    link.write("$C\n");
    CHECK(link.read_line(0.1) == "[MSG:Enabled]");
    CHECK(link.read_line(0.1) == "ok");
    CHECK(grbl.state_name() == "Check");
    CHECK(ask(link, "G1 X50 Y20 F1000") == "ok");
    CHECK(ask(link, "G1 X") == "error:2");
    CHECK(ask(link, "M3 S500") == "ok");
    link.advance(1.0);
    CHECK(grbl.machine_position()[0] == 0.0);
    CHECK(grbl.planner_blocks() == 0);
    CHECK(!grbl.pen_down());
    link.write("$C\n");
    CHECK(link.read_line(0.1) == "[MSG:Disabled]");
    CHECK(link.read_line(0.1) == "ok");
    CHECK(link.read_line(0.1) == "Grbl 1.1h ['$' for help]");
    CHECK(grbl.state_name() == "Idle");
}

TEST_CASE("SimGrbl soft limits stop the machine with ALARM:2", "[sim][grbl]") {
    SimGrblOptions o = fast_options();
    o.settings.values[22] = 1.0;  // homing enabled: the controller starts locked
    o.settings.values[20] = 1.0;
    o.settings.values[130] = o.settings.values[131] = 100.0;
    SimGrbl grbl(o);
    Loopback link(grbl);
    CHECK(link.read_line(1.0) == "Grbl 1.1h ['$' for help]");
    CHECK(link.read_line(1.0) == "[MSG:'$H'|'$X' to unlock]");
    CHECK(ask(link, "$H") == "ok");
    CHECK(grbl.state_name() == "Idle");
    CHECK(ask(link, "G1 X50 F3000") == "ok");
    link.write("G1 X120\n");
    CHECK(link.read_line(2.0) == "ALARM:2");
    CHECK(link.read_line(0.1) == "[MSG:Reset to continue]");
    CHECK(grbl.machine_position()[0] <= 100.0);
    // Locked: lines are not even answered until a reset.
    link.write("$X\n");
    CHECK(link.read_line(0.2).empty());
    link.write(std::string(1, '\x18'));
    CHECK(link.read_line(1.0) == "Grbl 1.1h ['$' for help]");
    CHECK(link.read_line(1.0) == "[MSG:'$H'|'$X' to unlock]");
}

TEST_CASE("SimGrbl status reports follow the $10 mask and the WCO/Ov refresh", "[sim][grbl]") {
    SimGrbl grbl;
    Loopback link(grbl);
    link.read_line(1.0);
    link.write("?");
    CHECK(link.read_line(0.1) == "<Idle|MPos:0.000,0.000,0.000|FS:0,0|WCO:0.000,0.000,0.000>");
    link.write("?");
    CHECK(link.read_line(0.1) == "<Idle|MPos:0.000,0.000,0.000|FS:0,0|Ov:100,100,100>");
    link.write("?");
    CHECK(link.read_line(0.1) == "<Idle|MPos:0.000,0.000,0.000|FS:0,0>");
    CHECK(ask(link, "$10=3") == "ok");
    link.write("?");
    CHECK(link.read_line(0.1) == "<Idle|MPos:0.000,0.000,0.000|Bf:15,128|FS:0,0>");
}

TEST_CASE("SimGrbl pen follows M3/M5 after the planner drains", "[sim][grbl]") {
    SimGrbl grbl(fast_options());
    Loopback link(grbl);
    link.read_line(1.0);
    link.write("G1 X10 F600\nM3 S1000\nG4 P0.5\nG1 X20\nM5\n");
    grbl.run_until_idle(20.0);
    // The pen goes down only after the first move (1 s at 10 mm/s plus ramps).
    const auto& log = grbl.log().samples;
    double t_down = -1.0, t_up = -1.0;
    for (const auto& s : log) {
        if (s.pen && t_down < 0) t_down = s.t;
        if (t_down >= 0 && !s.pen && t_up < 0) t_up = s.t;
    }
    REQUIRE(t_down > 0);
    CHECK(t_down > 1.0);
    CHECK(t_up > t_down + 1.5);
    for (const auto& s : log) {
        if (s.t > t_down && s.t < t_down + 0.5) CHECK(s.speed == 0.0);  // dwell
    }
    CHECK(grbl.machine_position()[0] == Approx(20.0));
}

TEST_CASE("SimGrbl holds at M0 and answers it only after cycle start, as GRBL's program pause does", "[sim][grbl]") {
    SimGrbl grbl(fast_options());
    Loopback link(grbl);
    link.read_line(1.0);
    CHECK(ask(link, "G1 X20 F6000") == "ok");
    // M0 waits for the move before it, then holds; the line behind it stays unread meanwhile.
    link.write("M0\nG1 X40\n");
    link.advance(1.0);
    CHECK(grbl.state_name() == "Hold:0");
    CHECK(grbl.machine_position()[0] == Approx(20.0));
    std::string early = link.read(0.1);
    CHECK(early.find("ok") == std::string::npos);
    link.advance(2.0);
    CHECK(grbl.machine_position()[0] == Approx(20.0));
    link.write("~");
    CHECK(link.read_line(1.0) == "ok");  // the M0
    CHECK(link.read_line(1.0) == "ok");  // the move behind it
    grbl.run_until_idle(10.0);
    CHECK(grbl.machine_position()[0] == Approx(40.0));
    CHECK(grbl.state_name() == "Idle");
}

TEST_CASE("SimGrbl: a soft reset at an M0 clears the pause and what was buffered behind it, with no alarm", "[sim][grbl]") {
    SimGrbl grbl(fast_options());
    Loopback link(grbl);
    link.read_line(1.0);
    link.write("G1 X10 F6000\nM0\nG1 X30\n");
    link.advance(1.0);
    CHECK(grbl.state_name() == "Hold:0");
    link.drain();
    link.write(std::string(1, '\x18'));
    link.advance(1.0);
    CHECK(link.read(0.2).find("Grbl 1.1h") != std::string::npos);
    CHECK(grbl.state_name() == "Idle");
    grbl.run_until_idle(5.0);
    CHECK(grbl.machine_position()[0] == Approx(10.0));
}

TEST_CASE("SimGrbl runs G4 as GRBL 1.1 on a 16 MHz AVR does: 50 ms steps rounded up, plus 1 ms", "[sim][grbl]") {
    // Measured on the stock firmware (DESIGN §7): P0.001, P0.023, P0.050 → 51 ms; P0.051 → 101 ms; P0.150 → 151 ms.
    for (const auto& [p, ms] : std::vector<std::pair<std::string, double>>{
             {"0.001", 51.0}, {"0.023", 51.0}, {"0.050", 51.0}, {"0.051", 101.0}, {"0.150", 151.0}}) {
        INFO("G4 P" << p);
        SimGrbl grbl(fast_options());
        Loopback link(grbl);
        link.read_line(1.0);
        link.write("G4 P" + p + "\n");
        const double sent = link.now();
        CHECK(link.read_line(1.0) == "ok");
        // The answer comes once the dwell is over (the line's own time on the wire aside).
        CHECK((link.now() - sent) * 1000.0 == Approx(ms).margin(1.5));
    }
}

namespace {

/// First and last log times at which the machine moves.
std::pair<double, double> motion_span(const SimGrbl& grbl) {
    double first = -1.0, last = -1.0;
    for (const auto& s : grbl.log().samples)
        if (s.speed > 0.0) {
            if (first < 0.0) first = s.t;
            last = s.t;
        }
    return {first, last};
}

}  // namespace

TEST_CASE("SimGrbl starts moving about 12 ms after a dwell, as GRBL does while it parses what arrived meanwhile", "[sim][grbl]") {
    SimGrblOptions o = fast_options();
    o.log_rate_hz = 10000.0;
    // Seconds from the dwell's answer (its end) to the first motion of the move behind it.
    auto start_after_dwell = [](const SimGrblOptions& options) {
        SimGrbl grbl(options);
        Loopback link(grbl);
        link.read_line(1.0);
        link.write("G4 P0.051\nG1 X5 F600\n");
        CHECK(link.read_line(1.0) == "ok");
        const double dwell_end = link.now();
        link.advance(2.0);
        const double first = motion_span(grbl).first;
        REQUIRE(first > 0.0);
        return first - dwell_end;
    };
    // The dwell itself lasts 101 ms (P0.051: two 50 ms steps and ≈ 1 ms, tested above); the move
    // starts the start latency after it.
    CHECK(o.start_latency_s == Approx(0.012));
    CHECK(start_after_dwell(o) * 1000.0 == Approx(12.0).margin(0.2));
    // Without the latency the move follows at once.
    o.start_latency_s = 0.0;
    CHECK(start_after_dwell(o) * 1000.0 == Approx(0.0).margin(0.2));
}

TEST_CASE("SimGrbl never steps slower than GRBL's AVR can: a G1 below the floor runs at 30.5 steps/s", "[sim][grbl]") {
    // stepper.c with AMASS on a 16 MHz AVR: the timer period saturates at 0xFFFF cycles at the
    // slowest level (÷8), 524,280 cycles per step → 16e6 / 524280 ≈ 30.52 steps/s on the busiest axis.
    const double floor_rate = 16e6 / 524280.0;
    SimGrblOptions o = fast_options();
    o.settings.values[100] = o.settings.values[101] = 80.0;  // the grbl-servo preset's steps/mm
    o.log_rate_hz = 10000.0;
    REQUIRE(o.min_step_rate == Approx(floor_rate));
    struct Case {
        std::string line;
        double steps;     // on the busiest axis
        double planned_s; // at the programmed feed
    };
    // The line: planned 0.49 s, measured 31 ms on the real firmware; 1 step at 80 steps/mm.
    for (const Case& c : {Case{"G1 X0.0125 F2.16", 1, 0.0125 / (2.16 / 60.0)}, Case{"G1 X1 Y0.5 F10", 80, std::hypot(1.0, 0.5) / (10.0 / 60.0)},
                          Case{"G1 X2 F60", 160, 2.0}}) {
        INFO(c.line);
        SimGrbl grbl(o);
        Loopback link(grbl);
        link.read_line(1.0);
        link.write(c.line + "\n");
        CHECK(link.read_line(1.0) == "ok");
        link.advance(c.planned_s + 1.0);
        const auto [first, last] = motion_span(grbl);
        REQUIRE(first >= 0.0);
        const double at_floor = c.steps / floor_rate;
        if (c.planned_s > at_floor) {
            CHECK(last - first == Approx(at_floor).margin(0.002));  // faster than programmed
        } else {
            CHECK(last - first == Approx(c.planned_s).margin(0.01));  // above the floor: as programmed
        }
        CHECK(grbl.machine_position()[0] == Approx(c.line == "G1 X0.0125 F2.16" ? 0.0125 : c.line == "G1 X2 F60" ? 2.0 : 1.0));
    }
    // A firmware without the floor (grblHAL on a 32-bit MCU, say: min_step_rate 0) runs it as programmed.
    o.min_step_rate = 0.0;
    SimGrbl exact(o);
    Loopback link(exact);
    link.read_line(1.0);
    link.write("G1 X0.0125 F2.16\n");
    link.read_line(1.0);
    link.advance(1.0);
    const auto [first, last] = motion_span(exact);
    CHECK(last - first == Approx(0.0125 / (2.16 / 60.0)).margin(0.002));
}
