// Set-point plots for arms: firmware_link's framed host streams a program's set-points to SimArm
// (the portable C device side) over the loopback in virtual time, paced ahead of their time stamps,
// also under injected faults; every set-point executes once, in order, at its time.
#include <catch2/catch.hpp>

#include <cmath>

#include "ductus/drivers/loopback.hpp"
#include "ductus/drivers/setpoint_plot.hpp"
#include "ductus/sim/faults.hpp"
#include "ductus/sim/sim_arm.hpp"
#include "support/sim_adapter.hpp"

using namespace ductus;
using namespace ductus::drivers;
using ductus::test::SimAdapter;

namespace {

std::vector<std::string> arm_program(std::size_t n, double rate_hz) {
    std::vector<std::string> l;
    for (std::size_t i = 0; i < n; ++i) {
        const double t = static_cast<double>(i) / rate_hz;
        l.push_back(format_setpoint_line(t, 0.5 * std::sin(t), 1.0 + 0.25 * std::cos(3 * t), (i / 50) % 2 == 1));
    }
    return l;
}

}  // namespace

TEST_CASE("set-point lines round-trip to the wire form and bad ones are refused", "[setpoints]") {
    const dl_setpoint sp = parse_setpoint_line(format_setpoint_line(1.25, -0.5, 2.000001, true), 7);
    CHECK(sp.index == 7);
    CHECK(sp.t_us == 1250000);
    CHECK(sp.pen == 1);
    CHECK(sp.joints == 2);
    CHECK(sp.q[0] == -500000);
    CHECK(sp.q[1] == 2000001);
    CHECK_THROWS_AS(parse_setpoint_line("1.0,2.0,3.0", 0), InputError);
    CHECK_THROWS_AS(parse_setpoint_line("1.0,2.0,3.0,2", 0), InputError);
    CHECK_THROWS_AS(parse_setpoint_line("x,2.0,3.0,1", 0), InputError);
    CHECK_THROWS_WITH(parse_setpoint_line("-1,0,0,0", 4), Catch::Contains("set-point 5"));
}

TEST_CASE("an arm plot over the framed link executes every set-point once, in order, on time — also under faults", "[setpoints]") {
    for (const bool faults : {false, true}) {
        sim::SimArmOptions ao;
        ao.queue_capacity = 4096;  // log on: the 1 kHz joint log shows when each set-point took effect
        sim::SimArm arm(ao, std::make_unique<sim::ArmFramedProtocol>());
        sim::FaultOptions fo;
        fo.seed = 77;
        if (faults) {
            fo.drop_rate = 0.01 / 27;     // ≈ 1 % of frames
            fo.corrupt_rate = 0.01 / 27;  // ≈ 1 % of frames
            fo.duplicate_rate = 0.01 / 27;  // ≈ 1 % of frames (each way)
            fo.delay_rate = 0.0005;
        }
        sim::FaultyDevice faulty(arm, fo);
        SimAdapter adapter(faulty);
        VirtualClock clock;
        LoopbackTransport t(adapter, clock, {0.001, 115200.0, {}});
        SetpointPlotJob job;
        job.lines = arm_program(1200, 200.0);
        job.estimated_s = 1199 / 200.0;
        job.wire_bytes_per_s = 11520;
        std::size_t progress_calls = 0;
        PlotHooks hooks;
        hooks.progress = [&](const PlotProgress& p) {
            ++progress_calls;
            CHECK(p.fraction <= 1.0);
        };
        const SetpointPlotResult r = plot_setpoints(t, clock, job, hooks);
        INFO("faults " << faults << ": retransmissions " << r.link.retransmissions << ", NAKs " << r.link.naks);
        REQUIRE(r.completed);
        CHECK(r.lines_sent == job.lines.size());
        CHECK(r.ok == job.lines.size());
        const auto& h = arm.core().history();
        REQUIRE(h.size() == job.lines.size());
        for (std::size_t i = 0; i < h.size(); ++i) REQUIRE(h[i].second.seq == i);
        CHECK(h.back().second.q[0] == Approx(0.5 * std::sin(1199 / 200.0)).margin(1e-6));
        // On time: between two time stamps the arm holds the earlier set-point's joints (a set-point
        // that arrived late would show the one before it).
        std::size_t checked = 0, late = 0;
        for (const auto& smp : arm.log().samples) {
            const double k = (smp.t - h.front().first) * 200.0;
            const double frac = k - std::floor(k);
            if (k < 0 || k >= static_cast<double>(h.size() - 1) || frac < 0.05 || frac > 0.95) continue;
            const auto& want = h[static_cast<std::size_t>(std::floor(k))].second.q;
            ++checked;
            if (std::abs(smp.x - want[0]) > 1e-9 || std::abs(smp.y - want[1]) > 1e-9) ++late;
        }
        CHECK(checked > 4000);
        CHECK(late == 0);
        CHECK(progress_calls > 10);
        // The plot ends once the last set-point ran on the device.
        CHECK(clock.now() >= h.back().first - 1e-9);
        if (faults) CHECK(r.link.retransmissions > 0);
    }
}

TEST_CASE("a silent arm ends the plot with a timeout, a Ctrl-C with the pen lifted", "[setpoints]") {
    struct Mute : LoopbackDevice {
        void receive(std::string_view) override {}
        std::string advance(double) override { return {}; }
    } mute;
    VirtualClock clock;
    LoopbackTransport t(mute, clock, {0.001, 115200.0, {}});
    SetpointPlotJob job;
    job.lines = arm_program(100, 200.0);
    job.reply_timeout_s = 1.0;
    CHECK_THROWS_WITH(plot_setpoints(t, clock, job), Catch::Contains("stopped answering"));

    sim::SimArmOptions ao;
    ao.log = false;
    ao.queue_capacity = 4096;
    sim::SimArm arm(ao, std::make_unique<sim::ArmFramedProtocol>());
    SimAdapter adapter(arm);
    VirtualClock clock2;
    LoopbackTransport t2(adapter, clock2, {0.001, 115200.0, {}});
    job.lines = arm_program(600, 200.0);  // pen down from set-point 50 to 99, 150 to 199 …
    PlotHooks hooks;
    hooks.interrupt = [&] { return clock2.now() > 0.6 ? Interrupt::terminate : Interrupt::none; };
    const SetpointPlotResult r = plot_setpoints(t2, clock2, job, hooks);
    CHECK_FALSE(r.completed);
    CHECK(r.aborted);
    arm.run_until_idle(clock2.now() + 5);
    CHECK(arm.core().executed() < 600);
    CHECK_FALSE(arm.core().pen());  // the last set-point lifted the pen
}
