// Fuzz target: plot journals (`ductus plot --resume FILE`): read_journal on the bytes, then the
// resume computations on the program it holds (gcode_states, locate_resume_point, resume_preamble),
// as the GRBL session does before it streams anything.
#include <unistd.h>

#include <cstdio>
#include <string>

#include "ductus/drivers/journal.hpp"
#include "ductus/firmware_link/gcode_state.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    // read_journal takes a path: one scratch file per process, rewritten for each input.
    static const std::string path = "/tmp/fuzz_journal." + std::to_string(::getpid());
    if (std::FILE* f = std::fopen(path.c_str(), "wb")) {
        if (size) std::fwrite(data, 1, size, f);
        std::fclose(f);
    } else {
        return 0;
    }
    return ductus::fuzz::accept_input_errors([&] {
        const auto j = ductus::drivers::read_journal(path);
        const auto& lines = j.header.lines;
        if (lines.size() > 2000) return;  // the resume search is linear per line; keep inputs fast
        const auto states = ductus::link::gcode_states(lines);
        const std::size_t n = lines.size();
        const auto clamp = [&](long v) { return static_cast<std::size_t>(v < 0 ? 0 : (static_cast<std::size_t>(v) > n ? n : v)); };
        const std::size_t lo = clamp(j.state.acked + 1), hi = clamp(j.state.sent + 1);
        ductus::link::GrblPosition device{states[hi].x, states[hi].y, states[hi].z};
        if (j.state.stopped) device = j.state.stopped->position;
        if (auto at = ductus::link::locate_resume_point(lines, states, std::min(lo, hi), hi, device, states[hi].spindle)) {
            (void)ductus::link::resume_preamble(lines, states, *at);
        }
        if (j.state.stopped && j.state.stopped->line < n) (void)ductus::link::resume_preamble(lines, states, *j.state.stopped);
    });
}
