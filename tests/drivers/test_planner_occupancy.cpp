// Planner occupancy as plot reports it: from the `Bf:` field of GRBL's status reports, against the
// simulated GRBL over the loopback at 115200 baud in virtual time (no wall-clock assertions).
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "ductus/drivers/grbl_plot.hpp"
#include "ductus/drivers/loopback.hpp"
#include "ductus/motion/machine.hpp"
#include "ductus/sim/machine_config.hpp"
#include "ductus/sim/sim_grbl.hpp"
#include "support/sim_adapter.hpp"

using namespace ductus;
using namespace ductus::drivers;
using ductus::test::SimAdapter;

namespace {

/// Two strokes of short chords (0.15 mm at 60 mm/s: 2.5 ms a block, shorter than one line's round
/// trip at 115200 baud), a pen lift with a dwell between them.
std::vector<std::string> short_chords(int per_stroke) {
    std::vector<std::string> l = {"G21 G90", "M5", "G0 X20 Y20"};
    double x = 20, y = 20;
    char buf[64];
    for (int stroke = 0; stroke < 2; ++stroke) {
        l.emplace_back("M3 S1000");
        l.emplace_back("G4 P0.1");
        for (int i = 0; i < per_stroke; ++i) {
            const double a = 0.8 * std::sin(i * 0.02) + 3.14159 * stroke;  // out and back
            x += 0.15 * std::cos(a);
            y += 0.15 * std::sin(a);
            std::snprintf(buf, sizeof buf, "G1 X%.3f Y%.3f F3600", x, y);
            l.emplace_back(buf);
        }
        l.emplace_back("M5");
        l.emplace_back("G4 P0.1");
    }
    l.emplace_back("G0 X0 Y0");
    return l;
}

struct Run {
    PlotResult result;
    double sim_mean = 0;  ///< the simulator's own time-weighted mean while blocks were queued
};

Run plot_on_sim(const std::vector<std::string>& lines, int status_mask, bool send_response) {
    const auto m = motion::load_machine("grbl-servo");
    sim::SimGrblOptions so = sim::grbl_options_for(m);
    so.settings.values[10] = status_mask;
    sim::SimGrbl grbl(so);
    SimAdapter adapter(grbl);
    VirtualClock clock;
    LoopbackTransport t(adapter, clock, {0.001, 115200.0, {}});
    GrblPlotJob job;
    job.lines = lines;
    job.options.send_response = send_response;
    Run run;
    run.result = plot_grbl(t, clock, job);
    REQUIRE(run.result.completed);
    REQUIRE(grbl.bytes_lost() == 0);
    const sim::BusySpan busy = sim::occupancy_busy_span(grbl.planner_occupancy());
    REQUIRE_FALSE(busy.empty());
    run.sim_mean = busy.mean_blocks;
    return run;
}

}  // namespace

TEST_CASE("plot measures planner occupancy from GRBL's Bf: reports, and character counting keeps more blocks queued than send-response",
          "[drivers][plot][occupancy]") {
    const auto lines = short_chords(1500);  // ≈ 4 s of drawing per stroke: about 40 status reports
    const Run cc = plot_on_sim(lines, 3, false);
    const Run sr = plot_on_sim(lines, 3, true);
    for (const Run* r : {&cc, &sr}) {
        REQUIRE(r->result.buffer_reported);
        REQUIRE(r->result.planner);
        const PlannerOccupancy& p = *r->result.planner;
        CHECK(p.capacity == 15);  // GRBL 1.1: 16 slots, one kept free
        CHECK(p.threshold == 12);
        CHECK(p.samples >= 30);
        CHECK(p.mean_used > 0);
        CHECK(p.mean_used <= 15);
        CHECK(p.min_used >= 0);
        CHECK(p.min_used <= p.mean_used);
        CHECK(p.fraction_at_least_threshold >= 0);
        CHECK(p.fraction_at_least_threshold <= 1);
        CHECK(p.min_rx_free >= 0);
        CHECK(p.min_rx_free <= 128);
        // 5 Hz samples of what the simulator integrates over time, less the drains GRBL makes on
        // purpose (before the pen lifts, at the dwells): about the same, never much emptier.
        CHECK(p.mean_used > r->sim_mean - 0.5);
        CHECK(p.mean_used < r->sim_mean + 2.5);
    }
    WARN("character counting: " << cc.result.planner->mean_used << " blocks, >= 12 for " << cc.result.planner->fraction_at_least_threshold
                                << "; send-response: " << sr.result.planner->mean_used << " blocks, >= 12 for "
                                << sr.result.planner->fraction_at_least_threshold);
    CHECK(cc.result.planner->mean_used > sr.result.planner->mean_used + 1.0);
    CHECK(cc.result.planner->fraction_at_least_threshold > sr.result.planner->fraction_at_least_threshold);
    // Send-response never has more than one line awaiting its answer; character counting fills the buffer.
    CHECK(sr.result.max_in_flight <= 40);
    CHECK(cc.result.max_in_flight > 80);
    CHECK(sr.result.planner->min_rx_free > cc.result.planner->min_rx_free);
}

TEST_CASE("without buffer data in the status reports ($10=1, GRBL's default) plot reports no occupancy", "[drivers][plot][occupancy]") {
    const Run r = plot_on_sim(short_chords(200), 1, false);
    CHECK_FALSE(r.result.buffer_reported);
    CHECK_FALSE(r.result.planner);
}

TEST_CASE("the occupancy meter counts the reports while moving, leaving out the idle start and end, dwells, holds and drains",
          "[drivers][occupancy]") {
    auto report = [](const char* state, int free) {
        link::GrblStatus s;
        s.state = state;
        s.planner_free = free;
        s.rx_free = 127;
        return s;
    };
    PlannerOccupancyMeter m;
    m.note_capacity(report("Idle", 15));
    for (int i = 0; i < 5; ++i) m.add(report("Idle", 15));  // before the first block
    m.add(report("Run", 3));                                 // 12 queued
    m.add(report("Run", 1));                                 // 14
    m.add(report("Hold:0", 15));                             // a pen change
    m.add(report("Idle", 15));                               // a dwell inside the drawing
    m.add(report("Run", 9));                                 // 6
    m.add(report("Run", 14), true);                          // 1: draining before a pen lift, not counted
    for (int i = 0; i < 5; ++i) m.add(report("Idle", 15));  // after the last
    REQUIRE(m.reported());
    const auto o = m.result();
    REQUIRE(o);
    CHECK(o->samples == 3);
    CHECK(o->capacity == 15);
    CHECK(o->threshold == 12);
    CHECK(o->mean_used == Approx((12 + 14 + 6) / 3.0));
    CHECK(o->min_used == 6);
    CHECK(o->fraction_at_least_threshold == Approx(2.0 / 3.0));
    PlannerOccupancyMeter none;
    link::GrblStatus plain;
    plain.state = "Run";
    none.add(plain);
    CHECK_FALSE(none.reported());
    CHECK_FALSE(none.result());
}
