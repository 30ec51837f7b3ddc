// Fuzz target: SimArm's two host protocols as a device: the first byte picks the line protocol
// (checksummed text) or the framed binary one, the rest is what the host sent, in chunks with
// virtual time advancing between them.
#include <memory>

#include "ductus/sim/sim_arm.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    if (size == 0) return 0;
    ductus::sim::SimArmOptions options;
    options.log = false;
    std::unique_ptr<ductus::sim::ArmProtocol> protocol;
    if (data[0] & 1) {
        protocol = std::make_unique<ductus::sim::ArmFramedProtocol>();
    } else {
        protocol = std::make_unique<ductus::sim::ArmLineProtocol>();
    }
    ductus::sim::SimArm arm(options, std::move(protocol));
    const std::string_view text = ductus::fuzz::as_text(data + 1, size - 1);
    double t = 0.0;
    for (std::size_t at = 0; at < text.size(); at += 24) {
        arm.receive(text.substr(at, 24));
        t += 0.01;
        arm.advance_to(t);
        (void)arm.take_output();
    }
    arm.advance_to(t + 1.0);
    (void)arm.take_output();
    return 0;
}
