// EBB plots broken off at seeded random bytes and resumed from the journal: the board runs its FIFO
// on and keeps its step counters, so QS/QP after it is idle say where to continue. Checked on the
// device side: every connection's commands tile the program (each command once, in order, apart
// from the resume's own pen lines), and the motors end exactly where the program puts them.
#include <catch2/catch.hpp>

#include <optional>
#include <random>
#include <string>
#include <vector>

#include "ductus/drivers/ebb_plot.hpp"
#include "ductus/drivers/loopback.hpp"
#include "ductus/firmware_link/ebb_session.hpp"
#include "ductus/sim/sim_ebb.hpp"
#include "support/run_command.hpp"

using namespace ductus;
using namespace ductus::drivers;

namespace {

/// The simulated board behind the loopback, recording the command lines it receives per connection.
struct RecordingEbb : LoopbackDevice {
    explicit RecordingEbb(sim::SimEbb& b) : ebb(b) {}
    void receive(std::string_view bytes) override {
        ebb.receive(bytes);
        for (const char c : bytes) {
            if (c == '\r' || c == '\n') {
                if (!partial.empty()) connections.back().push_back(partial);
                partial.clear();
            } else {
                partial += c;
            }
        }
    }
    std::string advance(double dt) override {
        ebb.advance_to(ebb.now() + dt);
        return ebb.take_output();
    }
    void connect() { connections.emplace_back(); }
    sim::SimEbb& ebb;
    std::string partial;
    std::vector<std::vector<std::string>> connections;
};

/// A plot: set-up, strokes of SM moves (each within 25 k steps/s) between pen down and up, home.
std::vector<std::string> random_ebb_program(unsigned seed, int strokes) {
    std::mt19937 rng(seed);
    std::uniform_int_distribution<int> ms(3, 30), steps(-18, 18), segs(2, 10), travel(-800, 800);
    std::vector<std::string> p = {"EM,1,1", "SC,4,16000", "SC,5,12000", "SP,1,150"};
    auto sm = [&](int d, long a, long b) { p.push_back("SM," + std::to_string(d) + "," + std::to_string(a) + "," + std::to_string(b)); };
    for (int s = 0; s < strokes; ++s) {
        sm(60, travel(rng), travel(rng));
        p.emplace_back("SP,0,120");
        const int n = segs(rng);
        for (int i = 0; i < n; ++i) {
            const int d = ms(rng);
            sm(d, steps(rng) * d, steps(rng) * d);
        }
        if (s % 3 == 1) p.emplace_back("SM,20,0,0");  // a dwell: changes nothing, so it goes alone
        p.emplace_back("SP,1,150");
    }
    p.emplace_back("EM,0,0");
    return p;
}

bool zero_effect(const std::string& c) {
    const auto e = link::ebb_command_effect(c);
    return !e.moves() && !e.pen_up;
}

struct TilingCheck {
    bool ok = true;
    std::string why;
    int repeated_zero_effect = 0;
};

/// Every connection sends a contiguous run of the program; run i + 1 starts where run i ended
/// (or one earlier when that command changes nothing, the one doubt QS cannot settle).
TilingCheck check_tiling(const std::vector<std::vector<std::string>>& connections, const std::vector<std::string>& program) {
    TilingCheck r;
    std::size_t next = 0;
    for (std::size_t ci = 0; ci < connections.size() && r.ok; ++ci) {
        std::vector<std::string> seg;
        for (const auto& l : connections[ci]) {
            if (l == "V" || l == "QM" || l == "QS" || l == "QP" || l == "CS" || l.find(",X") != std::string::npos) continue;
            seg.push_back(l);
        }
        // A resume may begin with the program's own pen lines (pen up, then pen down).
        bool matched = false;
        for (std::size_t skip = 0; skip <= std::min<std::size_t>(2, seg.size()) && !matched; ++skip) {
            bool pen_only = true;
            for (std::size_t i = 0; i < skip; ++i) pen_only = pen_only && seg[i].starts_with("SP,");
            if (!pen_only || (ci == 0 && skip > 0)) continue;
            for (int back = 0; back <= 1 && !matched; ++back) {
                if (back == 1 && (next == 0 || !zero_effect(program[next - 1]))) continue;
                const std::size_t start = next - static_cast<std::size_t>(back);
                bool same = start + (seg.size() - skip) <= program.size();
                for (std::size_t i = skip; same && i < seg.size(); ++i) same = seg[i] == program[start + i - skip];
                if (same) {
                    matched = true;
                    r.repeated_zero_effect += back;
                    next = start + (seg.size() - skip);
                }
            }
        }
        if (!matched) {
            r.ok = false;
            r.why = "connection " + std::to_string(ci) + " does not continue at program command " + std::to_string(next + 1) +
                    (seg.empty() ? std::string(" (it sent nothing)") : " (it sent '" + seg.front() + "' first)");
        }
    }
    if (r.ok && next != program.size()) {
        r.ok = false;
        r.why = "the connections sent " + std::to_string(next) + " of " + std::to_string(program.size()) + " commands";
    }
    return r;
}

}  // namespace

TEST_CASE("EBB command effects, end states and the resume point", "[ebb][resume]") {
    CHECK(link::ebb_command_effect("SM,10,5,-7").steps == std::array<std::int64_t, 2>{5, -7});
    CHECK(link::ebb_command_effect("LM,100,30,0,200,-40,0").steps == std::array<std::int64_t, 2>{30, -40});
    CHECK(link::ebb_command_effect("XM,10,3,1").steps == std::array<std::int64_t, 2>{4, 2});
    CHECK(link::ebb_command_effect("SP,0,150").pen_up == false);
    CHECK_FALSE(link::ebb_command_effect("SC,4,16000").pen_up);
    CHECK(link::ebb_command_effect("SC,4,16000").counted);
    CHECK_FALSE(link::ebb_command_effect("HM,3000").counted);
    CHECK(link::parse_ebb_qs("-12,340") == std::array<std::int64_t, 2>{-12, 340});
    CHECK_FALSE(link::parse_ebb_qs("OK"));
    const std::vector<std::string> p = {"EM,1,1", "SP,1,150", "SM,10,5,5", "SP,0,100", "SM,10,5,-5", "SM,10,-5,5", "SP,1,100"};
    const auto st = link::ebb_end_states(p);
    // QS 10,0 with the pen down: after "SM,10,5,-5" (index 4).
    CHECK(link::ebb_resume_point(st, 2, 6, {{10, 0}, false}) == 4L);
    // QS 5,5: the pen says which of "SM,10,5,5" (up) and "SP,0" (down) and "SM,10,-5,5" (down) … ran last.
    CHECK(link::ebb_resume_point(st, 2, 6, {{5, 5}, true}) == 2L);
    CHECK(link::ebb_resume_point(st, 2, 4, {{5, 5}, false}) == 3L);
    // A board that was reset (or moved by hand) matches nothing in doubt.
    CHECK_FALSE(link::ebb_resume_point(st, 2, 4, {{123, 4}, false}));
    // Equal states (set-up commands change nothing): the first, so none is skipped.
    CHECK(link::ebb_resume_point(st, -1, 1, {{0, 0}, true}) == -1L);
}

TEST_CASE("the EBB session keeps the commands in doubt apart: a command that changes nothing goes alone", "[ebb][resume]") {
    std::vector<link::StreamLine> lines;
    const std::vector<std::string> p = {"EM,1,1", "SC,4,1", "SM,10,5,5", "SM,10,5,5", "SM,10,-5,-5", "SM,10,-5,-5", "SP,0", "SC,5,2"};
    for (std::size_t i = 0; i < p.size(); ++i) lines.push_back({p[i], static_cast<long>(i)});
    link::EbbOptions o;
    o.window = 4;
    link::EbbSession s(lines, o, 0);
    CHECK(s.poll(0) == "V\r");
    s.receive("EBBv13_and_above EB Firmware Version 2.8.1\r\n", 0);
    std::vector<std::string> batches;
    for (int i = 0; i < 12 && !s.finished(); ++i) {
        const std::string out = s.poll(0.01 * i);
        if (out.empty() || out == "QM\r") break;
        batches.push_back(out);
        for (char c : out) {
            if (c == '\r') s.receive("OK\r\n", 0.01 * i);
        }
    }
    REQUIRE(batches.size() == 6);
    CHECK(batches[0] == "EM,1,1\r");  // alone
    CHECK(batches[1] == "SC,4,1\r");  // alone
    // SM 5,5 | 5,5 | −5,−5 reach 5,5 / 10,10 / 5,5: the third waits until the first is acknowledged,
    // though the window has room.
    CHECK(batches[2] == "SM,10,5,5\rSM,10,5,5\r");
    CHECK(batches[3] == "SM,10,-5,-5\rSM,10,-5,-5\r");
    CHECK(batches[4] == "SP,0\r");    // the pen was unknown at 0,0: told apart only once acknowledged
    CHECK(batches[5] == "SC,5,2\r");  // alone
}

TEST_CASE("25 seeded disconnects at random bytes, each resumed from the journal: every EBB command once, in order, steps exact", "[ebb][resume]") {
    test::TempDir dir;
    int disconnects = 0, trials = 0, repeated_zero_effect = 0;
    for (unsigned seed = 1; disconnects < 25; ++seed) {
        REQUIRE(seed < 200);
        ++trials;
        const auto program = random_ebb_program(seed, 4 + seed % 4);
        sim::SimEbb ebb;
        RecordingEbb dev(ebb);
        VirtualClock clock;
        std::mt19937 rng(seed * 7919u);
        std::size_t total_bytes = 0;
        for (const auto& l : program) total_bytes += l.size() + 1;
        const std::string journal = dir.file("ebb" + std::to_string(seed) + ".journal");
        std::optional<Journal> resume;
        const int breaks = 1 + static_cast<int>(seed % 2);
        bool completed = false;
        for (int run = 0; run < 8 && !completed; ++run) {
            LoopbackOptions lo{0.001, 115200.0, {}};
            if (run < breaks) lo.break_after_bytes = 1 + rng() % (total_bytes + 40);
            dev.connect();
            LoopbackTransport t(dev, clock, lo);
            EbbPlotJob job;
            job.lines = program;
            job.journal_path = journal;
            job.header.protocol = "ebb";
            job.header.lines = program;
            job.resume = resume;
            try {
                const PlotResult r = plot_ebb(t, clock, job);
                completed = r.completed;
                REQUIRE(completed);
            } catch (const TransportClosed& e) {
                ++disconnects;
                CHECK(std::string(e.what()).find("--resume " + journal) != std::string::npos);
                resume = read_journal(journal);
            }
        }
        REQUIRE(completed);
        INFO("seed " << seed);
        const TilingCheck tiling = check_tiling(dev.connections, program);
        INFO(tiling.why);
        CHECK(tiling.ok);
        repeated_zero_effect += tiling.repeated_zero_effect;
        // The motors end exactly where the program puts them, and the board ran nothing it rejected
        // except the resumes' flush lines.
        const auto end = link::ebb_end_states(program).back();
        CHECK(ebb.steps() == end.steps);
        CHECK(!ebb.pen_down());
        std::size_t flushes = 0;
        for (const auto& c : dev.connections)
            for (const auto& l : c) flushes += l.find(",X") != std::string::npos;
        CHECK(ebb.errors() == flushes);
    }
    WARN("EBB resume: " << disconnects << " disconnects over " << trials << " plots, " << repeated_zero_effect
                        << " set-up/dwell command(s) sent twice");
    CHECK(disconnects >= 25);
}

TEST_CASE("an EBB plot stopped by ES in mid-move resumes by finishing that move: steps exact, nothing redrawn", "[ebb][resume]") {
    test::TempDir dir;
    int mid_moves = 0;
    for (unsigned seed = 1; seed <= 12; ++seed) {
        auto program = random_ebb_program(100 + seed, 5);
        // While the host streams, the FIFO is full and ES waits behind the blocked move, so it stops
        // at a move boundary; only the last moves run with nothing queued behind them. Even seeds
        // stop inside a long last move (ES cuts it), odd seeds at a random time.
        program.insert(program.end() - 1, "SM,400,4000,-3000");
        double total_s = 0;
        for (const auto& l : program) {
            const auto c1 = l.find(','), c2 = l.find(',', c1 + 1);
            if (l.starts_with("SM,")) total_s += std::stod(l.substr(c1 + 1, c2 - c1 - 1)) / 1000.0;  // SM,ms,…
            if (l.starts_with("SP,")) total_s += std::stod(l.substr(c2 + 1)) / 1000.0;             // SP,v,ms
        }
        sim::SimEbb ebb;
        RecordingEbb dev(ebb);
        VirtualClock clock;
        const std::string journal = dir.file("stop" + std::to_string(seed) + ".journal");
        std::mt19937 rng(seed);
        const double stop_at = seed % 2 == 0 ? total_s - 0.2 : 0.3 + 0.001 * static_cast<double>(rng() % 2000);
        EbbPlotJob job;
        job.lines = program;
        job.journal_path = journal;
        job.header.protocol = "ebb";
        job.header.lines = program;
        PlotHooks hooks;
        hooks.interrupt = [&] { return clock.now() > stop_at ? Interrupt::terminate : Interrupt::none; };
        dev.connect();
        {
            LoopbackTransport t(dev, clock, {0.001, 115200.0, {}});
            const PlotResult r = plot_ebb(t, clock, job, hooks);
            REQUIRE(r.aborted);
        }
        CHECK_FALSE(ebb.pen_down());
        const Journal j = read_journal(journal);
        REQUIRE(j.state.stopped);
        const auto stop = *j.state.stopped;
        CHECK(std::llround(stop.position.x) == ebb.steps()[0]);
        CHECK(std::llround(stop.position.y) == ebb.steps()[1]);
        mid_moves += stop.mid_line;
        dev.connect();
        job.resume = j;
        LoopbackTransport t(dev, clock, {0.001, 115200.0, {}});
        const PlotResult r = plot_ebb(t, clock, job);
        REQUIRE(r.completed);
        INFO("seed " << seed << ", stopped at command " << stop.line + 1 << (stop.mid_line ? " (mid-move)" : ""));
        CHECK(ebb.steps() == link::ebb_end_states(program).back().steps);
        // The resume: pen lines, the rest of the cut move, then the program after it, exactly.
        std::vector<std::string> seg;
        for (const auto& l : dev.connections[1]) {
            if (l == "V" || l == "QM" || l == "QS" || l == "QP" || l.find(",X") != std::string::npos) continue;
            seg.push_back(l);
        }
        const std::size_t first = stop.line + (stop.mid_line ? 1 : 0);
        REQUIRE(seg.size() >= program.size() - first);
        const std::size_t pre = seg.size() - (program.size() - first);
        for (std::size_t i = 0; i < pre; ++i) {
            const bool pen = seg[i].starts_with("SP,");
            const bool rest = stop.mid_line && i + 1 == pre && seg[i].starts_with("SM,");
            CHECK((pen || rest));
        }
        for (std::size_t i = pre; i < seg.size(); ++i) REQUIRE(seg[i] == program[first + i - pre]);
    }
    WARN("EBB ES stops: " << mid_moves << " of 12 inside a move, each finished on resume");
    CHECK(mid_moves >= 6);
}
