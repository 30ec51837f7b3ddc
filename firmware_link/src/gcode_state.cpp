#include "ductus/firmware_link/gcode_state.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "ductus/planner/errors.hpp"

namespace ductus::link {
namespace {

std::string fmt(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.3f", v);
    std::string s(buf);
    while (s.size() > 1 && s.back() == '0') s.pop_back();
    if (s.back() == '.') s.pop_back();
    if (s == "-0") s = "0";
    return s;
}

std::string word(std::string_view prefix, double v) {
    std::string s(prefix);
    s += fmt(v);
    return s;
}

bool pen_differs(const GcodeState& a, const GcodeState& b) {
    return std::abs(a.spindle - b.spindle) > 1e-9 || std::abs(a.z - b.z) > 1e-6;
}

bool is_motion_line(std::string_view line) {
    for (const GcodeWord& w : gcode_words(line)) {
        if (w.letter == 'X' || w.letter == 'Y' || w.letter == 'Z') return true;
    }
    return false;
}

bool is_dwell(std::string_view line) {
    for (const GcodeWord& w : gcode_words(line)) {
        if (w.letter == 'G' && std::abs(w.value - 4) < 1e-9) return true;
    }
    return false;
}

}  // namespace

std::vector<GcodeWord> gcode_words(std::string_view line) {
    // Numbers by hand: strtod would read "0X0" as hexadecimal and swallow the next word.
    const std::string s = grbl_canonical_length_text(line);
    std::vector<GcodeWord> out;
    std::size_t i = 0;
    while (i < s.size()) {
        const char c = s[i++];
        if (!std::isalpha(static_cast<unsigned char>(c))) continue;
        std::size_t j = i;
        if (j < s.size() && (s[j] == '-' || s[j] == '+')) ++j;
        const std::size_t digits_from = j;
        while (j < s.size() && (std::isdigit(static_cast<unsigned char>(s[j])) || s[j] == '.')) ++j;
        if (j == digits_from) continue;
        out.push_back({c, std::strtod(s.substr(i, j - i).c_str(), nullptr)});
        i = j;
    }
    return out;
}

bool gcode_is_motion(std::string_view line) { return is_motion_line(line); }

bool GcodeState::same_place(const GcodeState& o, double tol_mm) const {
    return std::abs(x - o.x) <= tol_mm && std::abs(y - o.y) <= tol_mm && std::abs(z - o.z) <= tol_mm &&
           std::abs(spindle - o.spindle) <= 1e-6;
}

void apply_gcode_line(GcodeState& st, std::string_view line) {
    const auto words = gcode_words(line);
    double nx = st.x, ny = st.y, nz = st.z;
    bool axis = false, g92 = false, spindle_on = false, spindle_off = false, dwell = false;
    std::optional<double> s_word;
    for (const GcodeWord& w : words) {
        const double scale = st.inches ? 25.4 : 1.0;
        switch (w.letter) {
        case 'G': {
            const int g10 = static_cast<int>(std::lround(w.value * 10));
            if (g10 == 900) st.absolute = true;
            else if (g10 == 910) st.absolute = false;
            else if (g10 == 200) st.inches = true;
            else if (g10 == 210) st.inches = false;
            else if (g10 == 920) g92 = true;
            else if (g10 == 40) dwell = true;
            break;
        }
        case 'X': nx = st.absolute ? w.value * scale : st.x + w.value * scale; axis = true; break;
        case 'Y': ny = st.absolute ? w.value * scale : st.y + w.value * scale; axis = true; break;
        case 'Z': nz = st.absolute ? w.value * scale : st.z + w.value * scale; axis = true; break;
        case 'F': st.feed = w.value * scale; break;
        case 'S': s_word = w.value; break;
        case 'M': {
            const int m = static_cast<int>(std::lround(w.value));
            if (m == 3 || m == 4) spindle_on = true;
            if (m == 5 || m == 2 || m == 30) spindle_off = true;
            break;
        }
        default: break;
        }
    }
    (void)dwell;
    if (g92) {
        st.tracked = false;  // coordinate offsets: machine and program positions part ways
        return;
    }
    if (axis) {
        if (!st.absolute) st.tracked = false;
        st.x = nx;
        st.y = ny;
        st.z = nz;
    }
    // GRBL keeps S modal; M3 turns the spindle on with the last S, M5 off.
    if (s_word) st.s_word = *s_word;
    if (spindle_off) st.spindle = 0;
    if (spindle_on) st.spindle = st.s_word;
    else if (s_word && st.spindle > 0) st.spindle = *s_word;
}

std::vector<GcodeState> gcode_states(std::span<const std::string> lines, GcodeState initial) {
    std::vector<GcodeState> states;
    states.reserve(lines.size() + 1);
    states.push_back(initial);
    for (const auto& l : lines) {
        GcodeState s = states.back();
        apply_gcode_line(s, l);
        states.push_back(s);
    }
    return states;
}

std::optional<ResumePoint> locate_resume_point(std::span<const std::string> lines, std::span<const GcodeState> states,
                                               std::size_t lo, std::size_t hi, const GrblPosition& device,
                                               double spindle, double tol_mm) {
    hi = std::min(hi, lines.size());
    GcodeState probe;
    probe.x = device.x;
    probe.y = device.y;
    probe.z = device.z;
    probe.spindle = spindle;
    // The latest line end that matches: the streamer keeps the candidates in flight distinct.
    for (std::size_t k = hi + 1; k-- > lo;) {
        if (states[k].same_place(probe, tol_mm)) return ResumePoint{k, false, device};
    }
    // Otherwise a point on a motion line (a feed hold or a reset stopped the machine mid-segment).
    for (std::size_t k = lo; k < hi; ++k) {
        if (!is_motion_line(lines[k])) continue;
        const GcodeState& a = states[k];
        const GcodeState& b = states[k + 1];
        const double dx = b.x - a.x, dy = b.y - a.y, dz = b.z - a.z;
        const double len2 = dx * dx + dy * dy + dz * dz;
        double u = len2 > 0 ? ((device.x - a.x) * dx + (device.y - a.y) * dy + (device.z - a.z) * dz) / len2 : 0;
        u = std::clamp(u, 0.0, 1.0);
        const double ex = a.x + u * dx - device.x, ey = a.y + u * dy - device.y, ez = a.z + u * dz - device.z;
        if (std::sqrt(ex * ex + ey * ey + ez * ez) <= tol_mm) return ResumePoint{k, true, device};
    }
    return std::nullopt;
}

std::vector<std::string> resume_preamble(std::span<const std::string> lines, std::span<const GcodeState> states,
                                         const ResumePoint& at) {
    if (at.line > lines.size()) throw InputError("resume point past the end of the program");
    const GcodeState& here = states[at.line];
    if (!here.tracked) {
        throw InputError("cannot resume: the program uses relative moves or G92 offsets before line " +
                         std::to_string(at.line + 1));
    }
    // Pen up is the pen state of the first travel move with X or Y (programs start with the pen up).
    GcodeState up = states.front();
    for (std::size_t k = 0; k < lines.size(); ++k) {
        const auto& l = lines[k];
        if (is_motion_line(l) && (states[k + 1].x != states[k].x || states[k + 1].y != states[k].y)) {
            up = states[k];
            break;
        }
    }
    std::vector<std::string> out;
    out.push_back(here.inches ? "G20 G90" : "G21 G90");
    // The program's own pen-up line (the last one before the resume point), else a synthesised one.
    std::optional<std::size_t> up_line, down_line;
    for (std::size_t k = at.line; k-- > 0;) {
        if (!pen_differs(states[k], states[k + 1])) continue;
        if (!up_line && !pen_differs(states[k + 1], up) && !is_motion_line(lines[k])) up_line = k;
        if (!down_line && !pen_differs(states[k + 1], here)) down_line = k;
        if (up_line && down_line) break;
    }
    auto with_dwell = [&](std::size_t k) {
        out.push_back(lines[k]);
        if (k + 1 < lines.size() && is_dwell(lines[k + 1])) out.push_back(lines[k + 1]);
    };
    if (up_line) {
        with_dwell(*up_line);
    } else if (up.spindle > 0) {
        out.push_back(word("M3 S", up.spindle));
    } else {
        out.push_back("M5");
    }
    const double ux = here.inches ? 1 / 25.4 : 1.0;
    if (std::abs(up.z - here.z) > 1e-6) out.push_back(word("G0 Z", up.z * ux));
    const double tx = at.mid_line ? at.position.x : here.x;
    const double ty = at.mid_line ? at.position.y : here.y;
    out.push_back(word("G0 X", tx * ux) + word(" Y", ty * ux));
    if (pen_differs(here, up)) {
        if (down_line) {
            with_dwell(*down_line);
        } else {
            if (here.spindle > 0) out.push_back(word("M3 S", here.spindle));
            if (std::abs(here.z - up.z) > 1e-6) out.push_back(word("G1 Z", here.z * ux) + " F300");
        }
    }
    if (here.feed > 0) out.push_back(word("F", here.feed * (here.inches ? 1 / 25.4 : 1.0)));
    return out;
}

}  // namespace ductus::link
