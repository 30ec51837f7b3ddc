// Fuzz target: SimEbb as a device: the input is what a host sent (EBB commands ending in CR),
// fed in chunks with virtual time advancing between them; output is drained.
#include "ductus/sim/sim_ebb.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    ductus::sim::SimEbbOptions options;
    options.log = false;
    ductus::sim::SimEbb ebb(options);
    const std::string_view text = ductus::fuzz::as_text(data, size);
    double t = 0.0;
    for (std::size_t at = 0; at < text.size(); at += 32) {
        ebb.receive(text.substr(at, 32));
        t += 0.05;
        ebb.advance_to(t);
        (void)ebb.take_output();
    }
    ebb.advance_to(t + 1.0);
    (void)ebb.take_output();
    return 0;
}
