// Sessions against the project's GRBL simulator (sim/) over the loopback at 115200 baud in virtual
// time: steady drawing keeps the planner full, and disconnects with resume run each line once.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <random>

#include "ductus/drivers/grbl_plot.hpp"
#include "ductus/drivers/loopback.hpp"
#include "ductus/firmware_link/grbl_protocol.hpp"
#include "ductus/motion/machine.hpp"
#include "ductus/sim/machine_config.hpp"
#include "ductus/sim/sim_grbl.hpp"
#include "support/run_command.hpp"
#include "support/sim_adapter.hpp"

using namespace ductus;
using namespace ductus::drivers;
using ductus::test::SimAdapter;

namespace {

/// Steady drawing: 0.5 mm segments along a gentle curve at a constant feed.
std::vector<std::string> steady_program(int segments, double feed_mm_min, double* drawing_s) {
    std::vector<std::string> l = {"G21 G90", "M5", "G0 X20 Y20", "M3 S1000", "G4 P0.15"};
    double x = 20, y = 20;
    char buf[64];
    for (int i = 0; i < segments; ++i) {
        const double a = 0.6 * std::sin(i * 0.01);
        x += 0.5 * std::cos(a);
        y += 0.5 * std::sin(a);
        std::snprintf(buf, sizeof buf, "G1 X%.3f Y%.3f F%.0f", x, y, feed_mm_min);
        l.emplace_back(buf);
    }
    l.emplace_back("M5");
    *drawing_s = segments * 0.5 / (feed_mm_min / 60.0);
    return l;
}

}  // namespace

TEST_CASE("steady drawing at 115200 baud with 0.5 mm segments keeps the simulated GRBL planner full") {
    const auto m = motion::load_machine("grbl-servo");
    sim::SimGrbl grbl(sim::grbl_options_for(m));
    SimAdapter adapter(grbl);
    VirtualClock clock;
    LoopbackTransport t(adapter, clock, {0.001, 115200.0, {}});
    double drawing_s = 0;
    GrblPlotJob job;
    job.lines = steady_program(2000, 3000, &drawing_s);  // 50 mm/s: 100 lines/s, ~2.4 kB/s on the wire
    const PlotResult r = plot_grbl(t, clock, job);
    REQUIRE(r.completed);
    CHECK(grbl.bytes_lost() == 0);
    CHECK(r.max_in_flight <= 127);
    // Occupancy while drawing: from the first G1 block to the last.
    const auto& rec = grbl.lines();
    double t0 = -1, t1 = 0;
    for (const auto& lr : rec) {
        if (lr.text.starts_with("G1")) {
            if (t0 < 0) t0 = lr.t_answered;
            t1 = lr.t_answered;
        }
    }
    REQUIRE(t0 >= 0);
    // Once the buffer has filled, and until the last line is in: at least 12 of 15 blocks nearly always.
    const double frac = sim::occupancy_fraction_at_least(grbl.planner_occupancy(), 12, t0 + 0.5, t1);
    WARN("planner >= 12 blocks for " << frac * 100 << " % of the steady drawing");
    CHECK(frac > 0.95);
    // The drawing part runs at the commanded feed: its duration matches the plan within 2 %.
    double draw_start = -1, draw_end = 0;
    for (const auto& s : grbl.log().samples) {
        if (s.pen && s.speed > 0.1) {
            if (draw_start < 0) draw_start = s.t;
            draw_end = s.t;
        }
    }
    const double executed = draw_end - draw_start;
    WARN("steady drawing executed in " << executed << " s, planned " << drawing_s << " s");
    CHECK(std::abs(executed / drawing_s - 1.0) < 0.02);
}

TEST_CASE("disconnects from the GRBL simulator, each resumed, still run every drawing line once and in order") {
    test::TempDir dir;
    const auto m = motion::load_machine("grbl-servo");
    for (unsigned seed = 1; seed <= 10; ++seed) {
        sim::SimGrbl grbl(sim::grbl_options_for(m));
        SimAdapter adapter(grbl);
        VirtualClock clock;
        double drawing_s = 0;
        const auto program = steady_program(150, 1500 + 300 * seed, &drawing_s);
        std::size_t total = 0;
        for (const auto& l : program) total += l.size() + 1;
        std::mt19937 rng(seed);
        const std::string journal = dir.file("sim" + std::to_string(seed) + ".journal");
        std::optional<Journal> resume;
        for (int run = 0;; ++run) {
            REQUIRE(run < 6);
            LoopbackOptions lo{0.001, 115200.0, {}};
            if (run < 2) lo.break_after_bytes = 1 + rng() % total;
            LoopbackTransport t(adapter, clock, lo);
            GrblPlotJob job;
            job.lines = program;
            job.journal_path = journal;
            job.header.lines = program;
            job.resume = resume;
            bool completed = false;
            try {
                completed = plot_grbl(t, clock, job).completed;
            } catch (const TransportClosed&) {
                resume = read_journal(journal);
                continue;
            }
            REQUIRE(completed);
            break;
        }
        std::vector<std::string> want, got;
        for (const auto& l : program) {
            const auto c = link::grbl_canonical_length_text(l);
            if (c.starts_with("G1")) want.push_back(c);
        }
        for (const auto& lr : grbl.lines()) {
            if (lr.text.starts_with("G1")) got.push_back(lr.text);
        }
        INFO("seed " << seed);
        CHECK(got == want);
        CHECK(grbl.bytes_lost() == 0);
    }
}
