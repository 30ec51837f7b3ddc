// What the EiBotBoard receives: every command ends in CR alone, whatever line ending the program's
// commands carried (files are written with LF; older ones, or edited ones, have CR or CRLF).
#include <catch2/catch.hpp>

#include <string>
#include <vector>

#include "ductus/drivers/ebb_plot.hpp"
#include "ductus/drivers/loopback.hpp"
#include "ductus/sim/sim_ebb.hpp"

using namespace ductus;
using namespace ductus::drivers;

namespace {

/// The simulated board behind the loopback, keeping every byte it was sent.
struct ByteRecordingEbb : LoopbackDevice {
    explicit ByteRecordingEbb(sim::SimEbb& b) : ebb(b) {}
    void receive(std::string_view bytes) override {
        ebb.receive(bytes);
        received += bytes;
    }
    std::string advance(double dt) override {
        ebb.advance_to(ebb.now() + dt);
        return ebb.take_output();
    }
    sim::SimEbb& ebb;
    std::string received;
};

}  // namespace

TEST_CASE("EBB commands go to the board ending in CR only, whatever ending they came with", "[ebb][plot]") {
    const std::vector<std::string> program = {"EM,1,1\r\n", "SP,0,50\n", "SM,100,80,80\r", "SM,100,-80,-80", "SP,1,50\r\n", "EM,0,0\n"};
    sim::SimEbb ebb;
    ByteRecordingEbb dev(ebb);
    VirtualClock clock;
    LoopbackTransport t(dev, clock, LoopbackOptions{0.001, 115200.0, {}});
    EbbPlotJob job;
    job.lines = program;
    const PlotResult r = plot_ebb(t, clock, job);
    INFO(r.failure);
    REQUIRE(r.completed);
    CHECK(ebb.errors() == 0);
    CHECK(dev.received.find('\n') == std::string::npos);
    CHECK(dev.received.find("\r\r") == std::string::npos);
    CHECK(dev.received.back() == '\r');
    std::size_t at = 0;
    for (std::string c : program) {
        while (c.back() == '\r' || c.back() == '\n') c.pop_back();
        // In order, each as its own CR-ended command.
        const std::size_t k = dev.received.find("\r" + c + "\r", at == 0 ? 0 : at - 1);
        INFO(c);
        REQUIRE(k != std::string::npos);
        at = k + c.size() + 2;
    }
    CHECK(ebb.steps() == std::array<std::int64_t, 2>{0, 0});
}
