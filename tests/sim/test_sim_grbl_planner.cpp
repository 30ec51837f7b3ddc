// SimGrbl's planner behaves like GRBL 1.1's: junction speeds from the junction deviation, per-axis
// limits, and trapezoids re-planned as blocks arrive.
#include <catch2/catch.hpp>

#include <cmath>
#include <string>

#include "ductus/sim/loopback.hpp"
#include "ductus/sim/sim_grbl.hpp"

using namespace ductus::sim;

namespace {

struct Trapezoid {
    double a, vn;
    // Duration of a block of length L from v0 to v1 (cruise reached).
    [[nodiscard]] double time(double L, double v0, double v1) const {
        const double d_acc = (vn * vn - v0 * v0) / (2 * a);
        const double d_dec = (vn * vn - v1 * v1) / (2 * a);
        REQUIRE(d_acc + d_dec < L);
        return (vn - v0) / a + (vn - v1) / a + (L - d_acc - d_dec) / vn;
    }
};

SimGrblOptions square_options(double rate_hz = 20000.0) {
    SimGrblOptions o;
    o.settings.values[100] = o.settings.values[101] = 1000.0;  // fine steps: quantisation far below 1 %
    o.settings.values[110] = o.settings.values[111] = 6000.0;  // 100 mm/s
    o.settings.values[120] = o.settings.values[121] = 500.0;   // mm/s²
    o.settings.values[11] = 0.05;                              // junction deviation, mm
    o.log_rate_hz = rate_hz;
    // The trapezoids alone: the step-rate floor shortens each ramp from rest by ~60 µs here and
    // has tests of its own.
    o.min_step_rate = 0.0;
    return o;
}

double junction_speed(double junction_accel, double deviation, double turn_deg) {
    // θ between the reversed incoming and the outgoing direction; sin(θ/2) from the half-angle identity.
    const double cos_theta = -std::cos(turn_deg * M_PI / 180.0);
    const double s = std::sqrt(0.5 * (1.0 - cos_theta));
    return std::sqrt(junction_accel * deviation * s / (1.0 - s));
}

double last_motion_end(const SimGrbl& grbl) {
    double t = 0.0;
    for (const auto& o : grbl.planner_occupancy())
        if (o.blocks == 0) t = o.t;
    return t;
}

double min_speed_near(const SimGrbl& grbl, double t, double window) {
    double v = 1e9;
    for (const auto& s : grbl.log().samples)
        if (std::fabs(s.t - t) <= window) v = std::min(v, s.speed);
    return v;
}

}  // namespace

TEST_CASE("A square has GRBL's junction speeds at its corners and the trapezoid duration", "[sim][grbl][planner]") {
    SimGrbl grbl(square_options());
    Loopback link(grbl);
    link.read_line(1.0);
    link.write("G1 X40 Y0 F3000\nG1 X40 Y40\nG1 X0 Y40\nG1 X0 Y0\n");
    link.advance(0.0);
    REQUIRE(grbl.planner_blocks() == 4);
    // Junction acceleration: the axis limits along the difference of the unit vectors, (−1, 1)/√2.
    const double a_junction = 500.0 * std::sqrt(2.0);
    const double vj = junction_speed(a_junction, 0.05, 90.0);
    CHECK(vj == Approx(9.2388).epsilon(1e-4));
    const auto& blocks = grbl.planner().blocks();
    CHECK(blocks[0].entry_speed_sqr == 0.0);
    for (int i = 1; i < 4; ++i) CHECK(std::sqrt(blocks[i].entry_speed_sqr) == Approx(vj).epsilon(1e-9));

    const double t0 = grbl.lines().back().t_answered;
    grbl.run_until_idle(30.0);
    const Trapezoid tz{500.0, 50.0};
    const double expected = tz.time(40, 0, vj) + 2 * tz.time(40, vj, vj) + tz.time(40, vj, 0);
    const double executed = last_motion_end(grbl) - t0;
    CHECK(executed == Approx(expected).epsilon(0.01));
    CHECK(executed == Approx(expected).epsilon(1e-6));  // analytic executor: exact, not just 1 %
    // Executed corner speeds (the log at 20 kHz resolves them to a·dt = 0.025 mm/s).
    double t_corner = t0 + tz.time(40, 0, vj);
    for (int k = 0; k < 3; ++k) {
        CHECK(min_speed_near(grbl, t_corner, 0.002) == Approx(vj).epsilon(0.01));
        t_corner += tz.time(40, vj, vj);
    }
    CHECK(grbl.machine_position()[0] == Approx(0.0).margin(1e-9));
}

TEST_CASE("Junction speeds follow the formula for several turn angles", "[sim][grbl][planner]") {
    for (const double turn : {30.0, 60.0, 120.0, 150.0}) {
        SimGrbl grbl(square_options());
        Loopback link(grbl);
        link.read_line(1.0);
        const double rad = turn * M_PI / 180.0;
        char second[96];
        std::snprintf(second, sizeof second, "G1 X%.6f Y%.6f\n", 40.0 + 40.0 * std::cos(rad), 40.0 * std::sin(rad));
        link.write(std::string("G1 X40 Y0 F3000\n") + second);
        link.advance(0.0);
        REQUIRE(grbl.planner_blocks() == 2);
        const auto& b = grbl.planner().blocks()[1];
        // Junction unit vector u2 − u1 and the per-axis acceleration limit along it.
        const double jx = std::cos(rad) - 1.0, jy = std::sin(rad);
        const double n = std::hypot(jx, jy);
        const double a_j = std::min(500.0 / std::fabs(jx / n), 500.0 / std::fabs(jy / n));
        const double vj = std::min(junction_speed(a_j, 0.05, turn), 50.0);
        CHECK(std::sqrt(b.max_junction_speed_sqr) == Approx(junction_speed(a_j, 0.05, turn)).epsilon(1e-6));
        CHECK(std::sqrt(b.entry_speed_sqr) == Approx(vj).epsilon(1e-6));
    }
}

TEST_CASE("Per-axis rate and acceleration limits bound a diagonal move", "[sim][grbl][planner]") {
    SimGrblOptions o = square_options(1000.0);
    o.settings.values[111] = 1200.0;  // Y: 20 mm/s
    o.settings.values[121] = 100.0;   // Y: 100 mm/s²
    SimGrbl grbl(o);
    Loopback link(grbl);
    link.read_line(1.0);
    link.write("G1 X30 Y30 F6000\n");
    link.advance(0.0);
    const auto& b = grbl.planner().blocks().front();
    const double u = 1.0 / std::sqrt(2.0);
    CHECK(b.acceleration == Approx(100.0 / u));
    CHECK(b.nominal_speed == Approx(20.0 / u));
    const double t0 = grbl.lines().back().t_answered;
    grbl.run_until_idle(30.0);
    const Trapezoid tz{100.0 / u, 20.0 / u};
    CHECK(last_motion_end(grbl) - t0 == Approx(tz.time(30.0 * std::sqrt(2.0), 0, 0)).epsilon(1e-6));
}

TEST_CASE("Blocks that arrive while the machine moves are re-planned into the motion", "[sim][grbl][planner]") {
    // The second side arrives while the first is cruising: the first block's exit speed rises from 0
    // to the junction speed, so the corner is taken without stopping and the total time matches the
    // all-at-once plan.
    SimGrbl grbl(square_options());
    Loopback link(grbl);
    link.read_line(1.0);
    link.write("G1 X40 Y0 F3000\n");
    link.advance(0.3);
    CHECK(grbl.speed() == Approx(50.0));
    link.write("G1 X40 Y40\n");
    link.advance(0.0);
    const double vj = junction_speed(500.0 * std::sqrt(2.0), 0.05, 90.0);
    CHECK(std::sqrt(grbl.planner().blocks()[1].entry_speed_sqr) == Approx(vj).epsilon(1e-9));
    grbl.run_until_idle(30.0);
    const Trapezoid tz{500.0, 50.0};
    const double t0 = grbl.lines().front().t_answered;
    CHECK(last_motion_end(grbl) - t0 == Approx(tz.time(40, 0, vj) + tz.time(40, vj, 0)).epsilon(1e-6));

    // A block that arrives too late (the first one is already braking) cannot restore the speed.
    SimGrbl late(square_options());
    Loopback link2(late);
    link2.read_line(1.0);
    link2.write("G1 X40 Y0 F3000\n");
    link2.advance(0.88);  // braking starts at 0.1 + 0.7 s = 0.8 s
    const double v_now = late.speed();
    CHECK(v_now < 45.0);
    link2.write("G1 X40 Y40\n");
    link2.advance(0.0);
    late.run_until_idle(30.0);
    const double t1 = late.lines().front().t_answered;
    CHECK(last_motion_end(late) - t1 > tz.time(40, 0, vj) + tz.time(40, vj, 0) + 1e-3);
}

TEST_CASE("Arcs are cut into chords within the arc tolerance", "[sim][grbl][planner]") {
    SimGrbl grbl(square_options(1000.0));
    Loopback link(grbl);
    link.read_line(1.0);
    link.write("G0 X10 Y0\nG2 X-10 Y0 I-10 J0 F1200\n");
    grbl.run_until_idle(30.0);
    CHECK(grbl.machine_position()[0] == Approx(-10.0));
    double max_err = 0.0;
    bool on_arc = false;  // after the G0 has reached (10, 0)
    for (const auto& s : grbl.log().samples) {
        on_arc = on_arc || s.x >= 10.0 - 1e-9;
        if (on_arc && s.speed > 0.0) max_err = std::max(max_err, std::fabs(std::hypot(s.x, s.y) - 10.0));
    }
    CHECK(max_err <= 0.002 + 1e-3);  // $12 plus step quantisation
}
