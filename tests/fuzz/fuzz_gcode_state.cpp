// Fuzz target: the host's G-code modal tracking (firmware_link/gcode_state.cpp) on arbitrary program
// text, as `ductus plot FILE.gcode` and a resume run it: states per line, the resume point of every
// line end and of a point half-way along each motion line, and the resume preamble there.
#include <string>
#include <vector>

#include "ductus/firmware_link/gcode_state.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    std::vector<std::string> lines;
    std::string cur;
    for (const char c : ductus::fuzz::as_text(data, size)) {
        if (c == '\n') {
            lines.push_back(std::move(cur));
            cur.clear();
        } else {
            cur += c;
        }
    }
    if (!cur.empty()) lines.push_back(std::move(cur));
    if (lines.size() > 300) lines.resize(300);
    return ductus::fuzz::accept_input_errors([&] {
        const auto states = ductus::link::gcode_states(lines);
        for (std::size_t k = 0; k < lines.size(); ++k) {
            (void)ductus::link::gcode_is_motion(lines[k]);
            const auto& a = states[k];
            const auto& b = states[k + 1];
            const ductus::link::GrblPosition mid{(a.x + b.x) / 2, (a.y + b.y) / 2, (a.z + b.z) / 2};
            for (const auto& p : {ductus::link::GrblPosition{b.x, b.y, b.z}, mid}) {
                if (auto at = ductus::link::locate_resume_point(lines, states, k, k + 1, p, b.spindle)) {
                    (void)ductus::link::resume_preamble(lines, states, *at);
                }
            }
        }
    });
}
