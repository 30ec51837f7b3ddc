#include "setpoint_frames.hpp"

#include <cmath>
#include <cstdint>
#include <limits>

#include "ductus/planner/errors.hpp"

namespace ductus::cli {

std::vector<dl_setpoint> program_setpoints(const motion::Program& program) {
    std::vector<dl_setpoint> out;
    out.reserve(program.commands.size());
    auto micro = [](double v, std::size_t index) {
        const double m = std::round(v * 1e6);
        if (!(std::abs(m) <= static_cast<double>(std::numeric_limits<std::int32_t>::max())))
            throw WorkError("set-point " + std::to_string(index) + ": joint value " + std::to_string(v) +
                            " does not fit the frame's 32-bit micro-units");
        return static_cast<std::int32_t>(m);
    };
    for (const motion::Command& c : program.commands) {
        dl_setpoint sp{};
        sp.index = static_cast<std::uint32_t>(out.size());
        const double t_us = std::round((c.start_s + c.duration_s) * 1e6);
        if (!(t_us >= 0.0 && t_us <= 4294967295.0)) throw WorkError("set-point time beyond the frame's 32-bit µs clock");
        sp.t_us = static_cast<std::uint32_t>(t_us);
        sp.pen = c.pen_down ? 1 : 0;
        sp.joints = 2;
        sp.q[0] = micro(c.joints[0], out.size());
        sp.q[1] = micro(c.joints[1], out.size());
        out.push_back(sp);
    }
    return out;
}

std::string encode_setpoint_frames(const std::vector<dl_setpoint>& setpoints) {
    std::string out;
    std::uint8_t payload[DL_MAX_PAYLOAD];
    std::uint8_t frame[DL_MAX_PAYLOAD + DL_FRAME_OVERHEAD];
    out.reserve(setpoints.size() * (DL_FRAME_OVERHEAD + 12 + 4 * 2));
    std::uint8_t seq = 0;
    for (const dl_setpoint& sp : setpoints) {
        const std::size_t n = dl_setpoint_encode(&sp, payload, sizeof payload);
        const std::size_t f = dl_encode(seq++, payload, n, frame, sizeof frame);
        if (n == 0 || f == 0) throw WorkError("set-point " + std::to_string(sp.index) + " does not fit a frame");
        out.append(reinterpret_cast<const char*>(frame), f);
    }
    return out;
}

}  // namespace ductus::cli
