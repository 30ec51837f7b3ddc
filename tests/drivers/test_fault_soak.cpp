// Fault soak (issue 11): plots against the simulators with random disconnects, stalls, garbage
// bytes, GRBL alarms (and the error:9 answers that follow them), and 5 % frame loss and corruption
// on the set-point link, each followed by recovery in place or a resume from the journal (the path
// `ductus plot --resume` takes: read_journal → plot_grbl with job.resume). Checked on the device
// side: every program command executed exactly once and in order, the pen down only on the planned
// pen-down path, nothing outside the work area. Seeded: the same faults every run. The figures are
// printed (run `test_drivers "[soak]"`) for the closing note.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <random>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "ductus/drivers/grbl_plot.hpp"
#include "ductus/drivers/loopback.hpp"
#include "ductus/firmware_link/gcode_state.hpp"
#include "ductus/firmware_link/grbl_protocol.hpp"
#include "ductus/firmware_link/setpoint_link.hpp"
#include "ductus/motion/machine.hpp"
#include "ductus/sim/faults.hpp"
#include "ductus/sim/loopback.hpp"
#include "ductus/sim/machine_config.hpp"
#include "ductus/sim/sim_arm.hpp"
#include "ductus/sim/sim_grbl.hpp"
#include "support/run_command.hpp"

using namespace ductus;
using namespace ductus::drivers;

namespace {

struct Counts {
    int trials = 0, runs = 0, resumes = 0;
    int disconnects = 0, long_stalls = 0, short_stalls = 0, alarms = 0, garbage_lines = 0, delays = 0, rejected = 0, rejected_counting = 0, garbled_bytes = 0, lost_answers = 0;
    std::size_t commands = 0, lost = 0, repeated = 0, errors_seen = 0;
};

/// A pen plot inside the work area: strokes of short G1 segments, pen by spindle (servo).
std::vector<std::string> soak_program(std::mt19937& rng, const motion::WorkArea& wa, int strokes) {
    std::uniform_real_distribution<double> ux(wa.min.x + 10, wa.max.x - 10), uy(wa.min.y + 10, wa.max.y - 10);
    std::uniform_real_distribution<double> step(0.4, 3.0), turn(-1.2, 1.2);
    std::vector<std::string> l = {"G21 G90", "M5"};
    char buf[96];
    for (int s = 0; s < strokes; ++s) {
        double x = ux(rng), y = uy(rng), a = turn(rng) * 3;
        std::snprintf(buf, sizeof buf, "G0 X%.3f Y%.3f", x, y);
        l.emplace_back(buf);
        l.emplace_back("M3 S1000");
        l.emplace_back("G4 P0.05");
        const int n = 4 + static_cast<int>(rng() % 10);
        for (int i = 0; i < n; ++i) {
            a += turn(rng);
            const double d = step(rng);
            x = std::clamp(x + d * std::cos(a), wa.min.x + 2, wa.max.x - 2);
            y = std::clamp(y + d * std::sin(a), wa.min.y + 2, wa.max.y - 2);
            std::snprintf(buf, sizeof buf, "G1 X%.3f Y%.3f F%d", x, y, 900 + static_cast<int>(rng() % 2100));
            l.emplace_back(buf);
        }
        l.emplace_back("M5");
    }
    l.emplace_back("G0 X0 Y0");
    return l;
}

/// SimGrbl behind FaultyDevice (byte delays both ways), plus what FaultyDevice does not do: device
/// stalls (no output, no progress), noise lines between the device's lines, and alarms (a reset
/// while moving: ALARM:3, then error:9 for every line until $X).
class SoakGrbl final : public LoopbackDevice {
public:
    SoakGrbl(sim::SimGrbl& grbl, sim::FaultOptions fo, std::uint64_t seed) : grbl_(grbl), faulty_(grbl, fo), rng_(seed) {}

    void receive(std::string_view bytes) override {
        if (trace_bytes) std::printf("%.3f H>D %s [%s %zu blocks at %.6f,%.6f]\n", t_, std::string(bytes).c_str(), grbl_.state_name().c_str(), grbl_.planner_blocks(), grbl_.machine_position()[0], grbl_.machine_position()[1]);
        for (const char c : bytes) {
            if (c == '\x18') resets_.push_back(grbl_.now());
        }
        std::string in(bytes);
        // A GRBL error: from `reject_at` on, the first line starting with 'G' gets an unsupported
        // word instead ('U'), so the device answers error:20 and runs nothing of it.
        for (char& ch : in) {
            if (at_line_start_ && ch == 'G' && reject_at >= 0 && t_ >= reject_at) {
                ch = 'U';
                reject_at = -1;
                ++rejected;
            }
            at_line_start_ = ch == '\n';
        }
        if (frozen()) {
            held_.append(in);
        } else {
            faulty_.receive(in);
        }
    }
    std::string advance(double dt) override {
        t_ += dt;
        if (frozen()) return {};
        if (!held_.empty()) {
            faulty_.receive(held_);
            held_.clear();
        }
        if (alarm_at_ >= 0 && t_ >= alarm_at_ && grbl_.state_name() == "Run") {
            alarm_at_ = -1;
            resets_.push_back(grbl_.now());
            grbl_.receive(std::string(1, '\x18'));
            ++alarms;
        }
        faulty_.advance_to(faulty_.now() + dt);
        std::string out = faulty_.take_output();
        // Noise inside lines: now and then a byte of the device's line is hit (a letter or symbol,
        // never a digit: GRBL has no checksum, a changed digit would be a plausible wrong number).
        // A garbled `ok` is an answer lost. Noise between lines: bytes that are no GRBL message
        // (first byte ≥ 0x80), then CR LF.
        std::string noisy;
        for (char c : out) {
            if (c != '\n' && c != '\r' && std::uniform_real_distribution<double>(0, 1)(rng_) < garbled_byte_rate) {
                static constexpr char kNoise[] = "#%&*@^`~qwzQWZ\x95\xb7\xfe";
                c = kNoise[rng_() % (sizeof kNoise - 1)];
                ++garbled_bytes;
            }
            noisy += c;
            if (c == '\n' && std::uniform_real_distribution<double>(0, 1)(rng_) < garbage_rate) {
                const int n = 1 + static_cast<int>(rng_() % 12);
                noisy += static_cast<char>(0x80 + rng_() % 0x80);
                for (int i = 1; i < n; ++i) {
                    char g = static_cast<char>(rng_() % 256);
                    if (g == '\n' || g == '\r') g = '#';
                    noisy += g;
                }
                noisy += "\r\n";
                ++garbage_lines;
            }
        }
        if (trace_bytes && !noisy.empty()) std::printf("%.3f D>H %s\n", t_, noisy.c_str());
        return noisy;
    }
    void disconnected() override {}

    void stall(double from, double seconds) {
        stall_from_ = from;
        stall_until_ = from + seconds;
    }
    void alarm_at(double t) { alarm_at_ = t; }
    [[nodiscard]] double now() const { return t_; }
    [[nodiscard]] const std::vector<double>& resets() const { return resets_; }
    [[nodiscard]] const sim::FaultStats& byte_faults() const { return faulty_.stats(); }

    double garbage_rate = 0.0;
    double garbled_byte_rate = 0.0;
    bool trace_bytes = false;
    double reject_at = -1;
    int alarms = 0, garbage_lines = 0, rejected = 0, garbled_bytes = 0;

private:
    [[nodiscard]] bool frozen() const { return t_ >= stall_from_ && t_ < stall_until_; }

    sim::SimGrbl& grbl_;
    sim::FaultyDevice faulty_;
    std::mt19937_64 rng_;
    std::string held_;
    bool at_line_start_ = true;
    double t_ = 0, stall_from_ = -1, stall_until_ = -1, alarm_at_ = -1;
    std::vector<double> resets_;
};

double segment_distance(double px, double py, double ax, double ay, double bx, double by) {
    const double dx = bx - ax, dy = by - ay, len2 = dx * dx + dy * dy;
    const double u = len2 > 0 ? std::clamp(((px - ax) * dx + (py - ay) * dy) / len2, 0.0, 1.0) : 0.0;
    return std::hypot(ax + u * dx - px, ay + u * dy - py);
}

/// Which G1 program lines the device ran, judged on the device side. GRBL answers `ok` when a line
/// enters its planner, and a reset flushes the planner, so a line the device accepted ran only if
/// the machine reached its end before the next reset (`resets`: the device's times, sorted).
struct G1Runs {
    std::vector<std::size_t> expected;                   ///< the program's G1 lines
    std::vector<std::size_t> ran;                        ///< in the order they ran
    std::vector<std::pair<std::size_t, double>> again;   ///< lines that ran a second time (and when received)
    std::size_t lost = 0;                                ///< expected lines that never ran
};

G1Runs count_g1_runs(const std::vector<std::string>& program, const sim::SimGrbl& grbl, const std::vector<double>& resets) {
    const auto states = link::gcode_states(program);
    G1Runs out;
    std::map<std::string, std::size_t> index;
    for (std::size_t k = 0; k < program.size(); ++k) {
        const auto canon = link::grbl_canonical_length_text(program[k]);
        if (!canon.starts_with("G1")) continue;
        REQUIRE(index.emplace(canon, k).second);
        out.expected.push_back(k);
    }
    const auto& samples = grbl.log().samples;
    auto reached_end_before_reset = [&](double from, std::size_t k) {
        const auto r = std::upper_bound(resets.begin(), resets.end(), from);
        const double until = r == resets.end() ? 1e300 : *r;
        auto it = std::lower_bound(samples.begin(), samples.end(), from, [](const sim::LogSample& a, double t) { return a.t < t; });
        // On the sampled path (1 kHz: up to 0.05 mm apart), within 0.02 mm of the line's end (steps
        // are 0.0125 mm). Up to the sample at the reset's own instant: it is taken before the reset
        // acts and shows where the reset caught the machine (soak seed 160: 0.0007 mm before a G1's
        // end, at 25 mm/s; the sample before was 0.025 mm away, and the line counted as lost).
        for (; it != samples.end() && it->t <= until; ++it) {
            const auto next = it + 1;
            const auto& b = next != samples.end() && next->t <= until ? *next : *it;
            if (segment_distance(states[k + 1].x, states[k + 1].y, it->x, it->y, b.x, b.y) < 0.02) return true;
        }
        return false;
    };
    double last_received = -1;
    for (const auto& rec : grbl.lines()) {
        if (rec.status != 0 || !rec.text.starts_with("G1")) continue;
        const auto it = index.find(rec.text);
        INFO("the device ran a G1 that is in no program line: " << rec.text);
        REQUIRE(it != index.end());
        if (!reached_end_before_reset(rec.t_received, it->second)) continue;  // flushed by a reset
        // The same line again right after a reset that caught it within a step or two of its end
        // is its rest, sent by a mid-line resume (the end test cannot tell 0.02 mm apart).
        if (!out.ran.empty() && out.ran.back() == it->second &&
            std::any_of(resets.begin(), resets.end(), [&](double r) { return r > last_received && r < rec.t_received; })) {
            last_received = rec.t_received;
            continue;
        }
        last_received = rec.t_received;
        if (std::find(out.ran.begin(), out.ran.end(), it->second) != out.ran.end()) out.again.emplace_back(it->second, rec.t_received);
        out.ran.push_back(it->second);
    }
    for (const auto k : out.expected) out.lost += std::find(out.ran.begin(), out.ran.end(), k) == out.ran.end();
    return out;
}

}  // namespace

TEST_CASE("fault soak: GRBL plots through disconnects, stalls, garbage and alarms run every command once, on the path", "[soak]") {
    const auto m = motion::load_machine("grbl-servo");
    test::TempDir dir;
    Counts c;
    std::size_t off_path = 0, outside = 0;
    double worst_off_path = 0;
    for (unsigned seed = 1; seed <= 200; ++seed) {
        if (const char* only = std::getenv("SOAK_SEED"); only && std::to_string(seed) != only) continue;  // debugging one trial
        ++c.trials;
        std::mt19937 rng(seed * 7919u);
        auto ms = [&](unsigned n) { return static_cast<double>(rng() % n) / 1000.0; };  // 0 … n ms, in s
        const auto program = soak_program(rng, m.work_area, 5 + static_cast<int>(seed % 4));
        const auto states = link::gcode_states(program);
        if (std::getenv("SOAK_TRACE") && std::getenv("SOAK_SEED")) {
            for (std::size_t k = 0; k < program.size(); ++k) std::fprintf(stderr, "line %zu: %s\n", k, program[k].c_str());
        }
        std::size_t total_bytes = 0;
        for (const auto& l : program) total_bytes += l.size() + 1;

        sim::SimGrbl grbl(sim::grbl_options_for(m));
        sim::FaultOptions fo;
        fo.seed = seed;
        fo.delay_rate = 0.0004;  // a byte (and those behind it) held up now and then: jitter, short stalls
        fo.delay_s = 0.25;
        SoakGrbl dev(grbl, fo, seed);
        dev.garbage_rate = 0.02;
        dev.garbled_byte_rate = 0.0005;
        dev.trace_bytes = std::getenv("SOAK_TRACE_BYTES") != nullptr;
        VirtualClock clock;
        const std::string journal = dir.file("soak" + std::to_string(seed) + ".journal");
        std::optional<Journal> resume;
        bool completed = false, after_alarm = false;
        for (int run = 0; !completed; ++run) {
            REQUIRE(run < 12);
            ++c.runs;
            LoopbackOptions lo{0.001, 115200.0, {}};
            bool job_send_response = false;
            // Faults for this run (the last runs are clean, so every trial ends).
            if (run < 3) {
                switch (rng() % 6) {
                case 5:
                    // Half in send-response mode (nothing after the line is in flight), half character
                    // counting (lines after it are already in the device's buffer and planner).
                    job_send_response = rng() % 2 == 0;
                    dev.reject_at = clock.now() + 0.5 + ms(4000);
                    break;
                case 0: lo.break_after_bytes = 1 + rng() % total_bytes; break;
                case 1: dev.stall(clock.now() + 0.5 + ms(4000), 8.0); break;  // > reply timeout
                case 2: dev.stall(clock.now() + 0.5 + ms(4000), 0.3 + ms(2500)); ++c.short_stalls; break;
                case 3: dev.alarm_at(clock.now() + 0.8 + ms(4000)); break;
                default: break;
                }
            } else {
                dev.garbage_rate = 0;
                dev.garbled_byte_rate = 0;
            }
            LoopbackTransport t(dev, clock, lo);
            GrblPlotJob job;
            job.lines = program;
            job.journal_path = journal;
            job.header.lines = program;
            job.stop_lines = {"M5", "G0 X0 Y0"};
            job.resume = resume;
            job.options.send_response = job_send_response;
            // After an alarm the operator checks the machine and allows the unlock ($X) for the resume.
            // (The consent stands until the plot is done: the resume itself may be cut off again.)
            job.options.unlock_alarm = after_alarm;
            const int rejected_before = dev.rejected;
            if (std::getenv("SOAK_TRACE")) std::fprintf(stderr, "seed %u run %d: break %ld at %.3f\n", seed, run, lo.break_after_bytes ? static_cast<long>(*lo.break_after_bytes) : -1L, clock.now());
            try {
                PlotHooks hooks;
                if (std::getenv("SOAK_TRACE")) hooks.warn = [&](const std::string& w) { std::fprintf(stderr, "seed %u run %d: %s\n", seed, run, w.c_str()); };
                const PlotResult r = plot_grbl(t, clock, job, hooks);
                completed = r.completed;
                if (!completed) {
                    INFO("seed " << seed << " run " << run << ": " << r.failure);
                    // The only failures injected without a transport error: an alarm, or an error
                    // (then the session stopped safely, recording where when that is a program line).
                    REQUIRE((r.alarms > 0 || (r.errors > 0 && r.aborted)));
                    after_alarm = after_alarm || r.alarms > 0;
                }
            } catch (const TransportClosed&) {
                ++c.disconnects;
            } catch (const link::LinkTimeout& e) {
                ++c.long_stalls;
                if (std::string_view(e.what()).find("unanswered") != std::string_view::npos) ++c.lost_answers;
            } catch (const WorkError& e) {
                FAIL("seed " << seed << " run " << run << " (after alarm: " << job.options.unlock_alarm << "): " << e.what());
            }
            if (!job_send_response) c.rejected_counting += dev.rejected - rejected_before;
            if (!completed) {
                resume = read_journal(journal);
                if (std::getenv("SOAK_TRACE")) {
                    std::fprintf(stderr, "seed %u run %d ended at %.3f: journal acked %ld sent %ld stopped %d; device %s at (%.3f, %.3f)\n", seed, run,
                                clock.now(), resume->state.acked, resume->state.sent, resume->state.stopped ? static_cast<int>(resume->state.stopped->line) : -1,
                                grbl.state_name().c_str(), grbl.machine_position()[0], grbl.machine_position()[1]);
                }
                ++c.resumes;
                // A stall that outlived the run ends before the next one talks to the device.
                dev.stall(-1, 0);
            }
        }

        // 1. Exactly once, in order: one run per G1 program line, judged by the machine reaching its
        //    end before the next reset (count_g1_runs). (A mid-line resume sends the interrupted line
        //    again from where it stopped: one run.)
        INFO("seed " << seed);
        std::vector<double> resets = dev.resets();
        std::sort(resets.begin(), resets.end());
        const G1Runs runs = count_g1_runs(program, grbl, resets);
        const auto& ran = runs.ran;
        const std::size_t lost = runs.lost, repeated = runs.again.size();
        const auto& expected = runs.expected;
        if (std::getenv("SOAK_TRACE")) {
            for (const auto& [k, t] : runs.again) std::fprintf(stderr, "seed %u: line %zu ran again (received at %.3f)\n", seed, k, t);
        }
        c.commands += expected.size();
        for (const auto& rec : grbl.lines()) c.errors_seen += rec.status != 0;
        c.lost += lost;
        c.repeated += repeated;
        CHECK(lost == 0);
        CHECK(repeated == 0);
        CHECK(std::is_sorted(ran.begin(), ran.end()));
        CHECK(grbl.bytes_lost() == 0);

        // 2. Pen down only on the planned pen-down path; 3. never outside the work area.
        struct Seg {
            double ax, ay, bx, by;
        };
        std::vector<Seg> down;
        for (std::size_t k = 0; k < program.size(); ++k) {
            if (link::gcode_is_motion(program[k]) && states[k + 1].spindle > 0) {
                down.push_back({states[k].x, states[k].y, states[k + 1].x, states[k + 1].y});
            }
        }
        for (const auto& s : grbl.log().samples) {
            if (!m.work_area.contains({s.x, s.y}, 1e-6)) ++outside;
            if (!s.pen) continue;
            double best = 1e9;
            for (const auto& d : down) {
                best = std::min(best, segment_distance(s.x, s.y, d.ax, d.ay, d.bx, d.by));
                if (best < 0.01) break;
            }
            worst_off_path = std::max(worst_off_path, best);
            if (best > 0.05) ++off_path;
        }
        c.alarms += dev.alarms;
        c.garbage_lines += dev.garbage_lines;
        c.garbled_bytes += dev.garbled_bytes;
        c.rejected += dev.rejected;
        c.delays += static_cast<int>(dev.byte_faults().delayed);
    }
    std::printf("soak grbl: %d trials, %d runs, %d resumes; faults: %d disconnects, %d stalls beyond the reply timeout (%d of them answers lost to garbling), "
                "%d short stalls, %d alarms (ALARM:3), %d lines rejected (error:20; %d while character counting), %d garbage lines, %d bytes garbled inside lines, %d delayed bytes; "
                "%zu error replies sent by the device; "
                "%zu G1 commands checked: %zu lost, %zu repeated; pen-down samples off the path: %zu (worst %.4f mm); "
                "samples outside the work area: %zu\n",
                c.trials, c.runs, c.resumes, c.disconnects, c.long_stalls, c.lost_answers, c.short_stalls, c.alarms, c.rejected, c.rejected_counting, c.garbage_lines, c.garbled_bytes, c.delays,
                c.errors_seen, c.commands, c.lost, c.repeated, off_path, worst_off_path, outside);
    CHECK(c.disconnects > 0);
    CHECK(c.long_stalls > 0);
    CHECK(c.alarms > 0);
    CHECK(c.garbage_lines > 0);
    CHECK(c.garbled_bytes > 0);
    CHECK(c.lost_answers > 0);
    CHECK(c.rejected > 0);
    CHECK(c.rejected_counting > 0);
    CHECK(c.rejected_counting < c.rejected);
    CHECK(c.errors_seen >= static_cast<std::size_t>(c.rejected));
    CHECK(off_path == 0);
    CHECK(outside == 0);
}

TEST_CASE("fault soak: a reset that catches the machine a hair before a G1's end counts as that line's run", "[soak]") {
    // Soak seed 160 (after grbl-servo's bed grew to 300 × 220 mm): an alarm reset caught the machine
    // 0.0007 mm before the end of a G1 at 25 mm/s; the resume rightly went on from the next line,
    // but the soak's judge looked only at the samples before the reset's instant (the last one
    // 0.025 mm short) and counted the line as lost. Here the reset comes at the first 1 ms tick within
    // 0.0015 mm before the end of the middle of three collinear G1s (no slowing at the junction);
    // the tick's phase depends on where that end is, so the end moves in 0.5 µm steps until one lands.
    const auto m = motion::load_machine("grbl-servo");
    test::TempDir dir;
    int caught = 0;
    for (int i = 0; i < 50 && caught < 3; ++i) {
        const double end_x = 40.0 + 0.0005 * i;
        char cut[64];
        std::snprintf(cut, sizeof cut, "G1 X%.4f Y30 F1500", end_x);
        const std::vector<std::string> program = {"G21 G90", "M5", "G0 X20 Y30", "M3 S1000", "G4 P0.05",
                                                  "G1 X30 Y30 F1500", cut, "G1 X50 Y30 F1500", "M5", "G0 X0 Y0"};
        const std::size_t cut_line = 6;

        struct ResetNearEnd final : LoopbackDevice {
            ResetNearEnd(sim::SimGrbl& g, double x) : grbl(g), end_x(x) {}
            void receive(std::string_view b) override {
                for (const char c : b) {
                    if (c == '\x18') resets.push_back(grbl.now());
                }
                grbl.receive(b);
            }
            std::string advance(double dt) override {
                grbl.advance_to(grbl.now() + dt);
                const double short_by = end_x - grbl.machine_position()[0];
                if (armed && grbl.state_name() == "Run" && short_by >= 0 && short_by <= 0.0015) {
                    armed = false;
                    resets.push_back(grbl.now());
                    grbl.receive(std::string(1, '\x18'));  // ALARM:3, the pen off, the planner flushed
                }
                return grbl.take_output();
            }
            sim::SimGrbl& grbl;
            double end_x;
            bool armed = true;
            std::vector<double> resets;
        };
        sim::SimGrbl grbl(sim::grbl_options_for(m));
        ResetNearEnd dev(grbl, end_x);
        VirtualClock clock;
        const std::string journal = dir.file("near_end" + std::to_string(i) + ".journal");
        GrblPlotJob job;
        job.lines = program;
        job.journal_path = journal;
        job.header.lines = program;
        job.stop_lines = {"M5", "G0 X0 Y0"};
        {
            LoopbackTransport t(dev, clock, {0.001, 115200.0, {}});
            const PlotResult r = plot_grbl(t, clock, job);
            if (dev.armed) {
                // No tick landed in the window: the plot ran through; try the next end.
                REQUIRE(r.completed);
                continue;
            }
            REQUIRE(r.alarms > 0);
        }
        ++caught;
        INFO("end of line " << cut_line << " at X" << end_x);
        LoopbackTransport t(dev, clock, {0.001, 115200.0, {}});
        job.resume = read_journal(journal);
        job.options.unlock_alarm = true;
        const PlotResult r = plot_grbl(t, clock, job);
        REQUIRE(r.completed);
        // The situation of seed 160: the machine stood within the report's rounding of the end, so the
        // resume goes on from the next line and the cut line is not sent again.
        CHECK(r.resumed_at == cut_line + 1);
        std::vector<double> resets = dev.resets;
        std::sort(resets.begin(), resets.end());
        const G1Runs runs = count_g1_runs(program, grbl, resets);
        CHECK(runs.lost == 0);
        CHECK(runs.again.empty());
        CHECK(runs.ran == runs.expected);
    }
    CHECK(caught > 0);
}

TEST_CASE("fault soak: the set-point link delivers every set-point once, in order, through 5 % frame loss and corruption and disconnects", "[soak]") {
    int trials = 0;
    std::uint64_t frames = 0, dropped = 0, corrupted = 0, duplicated = 0, disconnects = 0, retransmissions = 0;
    std::size_t setpoints = 0, lost = 0, repeated = 0, wrong = 0, bytes_out = 0;
    for (unsigned seed = 1; seed <= 24; ++seed) {
        ++trials;
        sim::SimArmOptions ao;
        ao.log = false;
        ao.queue_capacity = 8192;
        sim::SimArm arm(ao, std::make_unique<sim::ArmFramedProtocol>());
        // A set-point frame is 5 + 18 bytes (index, t, pen, n, 2 joints) = 23 bytes: 5 % of frames
        // lost and 5 % corrupted means a per-byte rate of 0.05 / 23, in both directions.
        const double frame_bytes = 23.0;
        sim::FaultOptions fo;
        fo.seed = 1000 + seed;
        fo.drop_rate = 0.05 / frame_bytes;
        fo.corrupt_rate = 0.05 / frame_bytes;
        fo.duplicate_rate = 0.002;
        fo.disconnect_rate = 2e-5;
        sim::FaultyDevice faulty(arm, fo);
        sim::Loopback link(faulty, {115200.0});
        link::SetpointLinkHost host;
        // A pen path in joint space (micro-units): strokes of small steps, pen up between them.
        std::mt19937 rng(seed);
        std::vector<dl_setpoint> plan;
        double x = 100, y = 100;
        for (std::uint32_t i = 0; i < 3000; ++i) {
            const bool pen = (i / 150) % 2 == 1;
            x = std::clamp(x + (static_cast<int>(rng() % 200) - 100) * 0.005, 0.0, 200.0);
            y = std::clamp(y + (static_cast<int>(rng() % 200) - 100) * 0.005, 0.0, 200.0);
            dl_setpoint sp{};
            sp.index = i;
            sp.t_us = i * 5000;
            sp.pen = pen ? 1 : 0;
            sp.joints = 2;
            sp.q[0] = static_cast<std::int32_t>(std::lround(x * 1e6));  // micro-units: µm
            sp.q[1] = static_cast<std::int32_t>(std::lround(y * 1e6));
            plan.push_back(sp);
            host.enqueue_setpoint(sp);
        }
        double dead_since = -1;
        while (host.acknowledged() < plan.size() && link.now() < 600.0) {
            if (faulty.disconnected()) {
                // Recovery: the cable comes back 0.2 s later; the host's retransmissions carry on.
                if (dead_since < 0) dead_since = link.now();
                if (link.now() - dead_since > 0.2) {
                    faulty.reconnect();
                    dead_since = -1;
                }
            }
            const auto out = host.poll(link.now());
            if (!out.empty()) link.write(std::string(out.begin(), out.end()));
            bytes_out += out.size();
            const std::string rx = link.read(0.002);
            host.receive(std::span(reinterpret_cast<const std::uint8_t*>(rx.data()), rx.size()), link.now());
        }
        arm.run_until_idle(link.now() + 60.0);
        INFO("seed " << seed);
        REQUIRE(host.acknowledged() == plan.size());
        const auto& h = arm.core().history();
        std::vector<int> seen(plan.size(), 0);
        std::uint32_t prev = 0;
        bool in_order = true;
        for (std::size_t i = 0; i < h.size(); ++i) {
            const auto& sp = h[i].second;
            REQUIRE(sp.seq < plan.size());
            if (++seen[sp.seq] > 1) ++repeated;
            if (i > 0 && sp.seq <= prev) in_order = false;
            prev = sp.seq;
            const auto& want = plan[sp.seq];
            // Pen and joints exactly as planned (so the pen is down only on the planned path, and
            // every position is inside the planned area).
            if (sp.pen != (want.pen != 0) || std::abs(sp.q[0] - want.q[0] * 1e-6) > 1e-9 || std::abs(sp.q[1] - want.q[1] * 1e-6) > 1e-9 ||
                sp.q[0] < 0 || sp.q[0] > 200 || sp.q[1] < 0 || sp.q[1] > 200) {
                ++wrong;
            }
        }
        for (const int s : seen) lost += s == 0;
        CHECK(in_order);
        setpoints += plan.size();
        frames += host.stats().frames_sent;
        dropped += faulty.stats().dropped;
        corrupted += faulty.stats().corrupted;
        duplicated += faulty.stats().duplicated;
        disconnects += faulty.stats().disconnects;
        retransmissions += host.stats().retransmissions;
    }
    std::printf("soak set-point link: %d trials, %zu set-points, %llu frames (%zu bytes) sent; faults: %llu bytes dropped (random and into a dead link), %llu corrupted, "
                "%llu duplicated, %llu disconnects; %llu go-back-N retransmissions; lost %zu, repeated %zu, wrong pen/position %zu\n",
                trials, setpoints, static_cast<unsigned long long>(frames), bytes_out, static_cast<unsigned long long>(dropped),
                static_cast<unsigned long long>(corrupted), static_cast<unsigned long long>(duplicated),
                static_cast<unsigned long long>(disconnects), static_cast<unsigned long long>(retransmissions), lost, repeated, wrong);
    CHECK(lost == 0);
    CHECK(repeated == 0);
    CHECK(wrong == 0);
    CHECK(dropped > 0);
    CHECK(corrupted > 0);
    CHECK(disconnects > 0);
}
