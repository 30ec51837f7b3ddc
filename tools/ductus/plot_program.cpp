#include "plot_program.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <string_view>

#include "ductus/drivers/setpoint_plot.hpp"
#include "ductus/firmware_link/gcode_state.hpp"
#include "ductus/motion/firmware_model.hpp"
#include "ductus/planner/errors.hpp"
#include "io.hpp"
#include "motion_cli.hpp"

namespace ductus::cli {

void estimate_gcode_times(PlotProgram& p, const motion::MachineProfile& m) {
    // Runs of motion lines between synchronising ones (G4, M codes, S changes) are timed with the
    // model of GRBL's planner the compiler picks feeds with.
    const motion::FirmwareLimits limits = motion::firmware_limits(m);
    link::GcodeState st;
    st.z = m.pen.kind == motion::PenKind::z_axis ? m.pen.up : 0.0;
    double t = 0;
    p.planned_end_s.assign(p.lines.size(), 0.0);
    std::vector<motion::FirmwareBlock> run;
    std::vector<std::size_t> run_lines;  // line index of each block
    std::size_t next_unset = 0;          // lines up to here have their end time
    bool moved = true;                   // since the last dwell (which pays the start latency)
    auto flush = [&](std::size_t upto) {
        motion::plan_firmware_run(run, limits);
        for (std::size_t k = 0; k < run.size(); ++k) {
            while (next_unset < run_lines[k]) p.planned_end_s[next_unset++] = t;
            t += run[k].duration;
            p.planned_end_s[next_unset++] = t;
        }
        while (next_unset < upto) p.planned_end_s[next_unset++] = t;
        run.clear();
        run_lines.clear();
    };
    for (std::size_t i = 0; i < p.lines.size(); ++i) {
        const std::string& l = p.lines[i];
        const std::string c = link::grbl_canonical_length_text(l);
        link::GcodeState next = st;
        link::apply_gcode_line(next, l);
        const bool sync = c.find("G4") != std::string::npos || c.find('M') != std::string::npos || c.find('S') != std::string::npos;
        if (sync) flush(i);
        motion::FirmwareBlock b = motion::firmware_block({st.x, st.y, st.z}, {next.x, next.y, next.z}, limits);
        if (b.length > 0.0 && link::gcode_is_motion(l)) {
            moved = true;
            const bool g0 = c.starts_with("G0") && !c.starts_with("G01") && (c.size() < 3 || !std::isdigit(static_cast<unsigned char>(c[2])));
            b.feed = g0 || next.feed <= 0 ? 1e300 : next.feed / 60.0;
            run.push_back(b);
            run_lines.push_back(i);
        }
        if (const auto g4 = c.find("G4P"); g4 != std::string::npos) {
            flush(i);
            t += motion::firmware_dwell_s(m.gcode, std::atof(c.c_str() + g4 + 3), moved);
            moved = false;
        }
        st = next;
    }
    flush(p.lines.size());
    p.estimated_s = t;
}

namespace {

/// M0 (program pause) or M1 (optional stop, which GRBL treats alike), in any spelling GRBL accepts.
bool is_program_pause(const std::string& line) {
    const std::string c = link::grbl_canonical_length_text(line);
    for (std::size_t i = 0; i < c.size(); ++i) {
        if (c[i] != 'M') continue;
        std::size_t j = i + 1;
        while (j < c.size() && c[j] == '0') ++j;
        const bool digits_follow = j < c.size() && std::isdigit(static_cast<unsigned char>(c[j]));
        if (!digits_follow && j > i + 1) return true;                                    // M0, M00
        if (digits_follow && c[j] == '1' && (j + 1 == c.size() || !std::isdigit(static_cast<unsigned char>(c[j + 1])))) return true;  // M1
    }
    return false;
}

/// "; pause (KIND): MESSAGE" as Program::text() writes it (or "; pause: MESSAGE").
std::optional<drivers::PlotPause> pause_comment(std::string_view line) {
    constexpr std::string_view mark = "; pause";
    if (!line.starts_with(mark)) return std::nullopt;
    std::string_view rest = line.substr(mark.size());
    drivers::PlotPause p;
    if (rest.starts_with(" (")) {
        const auto close = rest.find("):");
        if (close == std::string_view::npos) return std::nullopt;
        p.kind = std::string(rest.substr(2, close - 2));
        rest.remove_prefix(close + 1);
    }
    if (!rest.starts_with(':')) return std::nullopt;
    rest.remove_prefix(1);
    while (!rest.empty() && rest.front() == ' ') rest.remove_prefix(1);
    p.message = std::string(rest);
    return p;
}

/// An EBB command's name (upper case) and its numeric fields; nullopt for a field that is no integer.
std::string ebb_fields(std::string_view command, std::vector<std::optional<double>>& args) {
    args.clear();
    const auto comma = command.find(',');
    std::string name(command.substr(0, comma));
    for (char& c : name) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
    while (!name.empty() && name.back() == ' ') name.pop_back();
    std::string_view rest = comma == std::string_view::npos ? std::string_view() : command.substr(comma + 1);
    while (comma != std::string_view::npos) {
        const auto next = rest.find(',');
        std::string_view f = rest.substr(0, next);
        while (!f.empty() && f.front() == ' ') f.remove_prefix(1);
        while (!f.empty() && f.back() == ' ') f.remove_suffix(1);
        if (!f.empty() && f.front() == '+') f.remove_prefix(1);
        long long v = 0;
        const auto r = std::from_chars(f.data(), f.data() + f.size(), v);
        args.push_back(!f.empty() && r.ec == std::errc() && r.ptr == f.data() + f.size() ? std::optional<double>(static_cast<double>(v))
                                                                                        : std::nullopt);
        if (next == std::string_view::npos) break;
        rest.remove_prefix(next + 1);
    }
    return name;
}

constexpr double kEbbTick = 1.0 / 25000.0;  // the board's motion interrupt, s
constexpr double kEbbRateOne = 2147483648.0;  // LM/LT rate (and accumulator) units per step: 2^31

/// Ticks an LM axis needs for `steps` at `rate` per tick, `accel` added to the rate every tick: the
/// accumulated rate n·rate + accel·n(n−1)/2 reaches steps·2^31 (or the rate runs down to zero).
double lm_axis_ticks(double rate, double steps, double accel) {
    const double need = std::fabs(steps) * kEbbRateOne;
    if (need == 0) return 0;
    if (accel == 0) return rate > 0 ? std::ceil(need / rate) : 0;
    const double b = rate - accel / 2, disc = b * b + 2 * accel * need;
    if (disc < 0) return rate > 0 ? std::ceil(rate / -accel) : 0;  // decelerates to a stop first
    return std::max(0.0, std::ceil((-b + std::sqrt(disc)) / accel));
}

}  // namespace

void estimate_ebb_times(PlotProgram& p, const motion::MachineProfile& m, const std::string& source) {
    // Every command lasts what it tells the board: SM/XM their milliseconds, SP its delay (the
    // profile's settle time when it has none), LM/LT/T3 their ticks; set-up and queries nothing.
    p.planned_end_s.assign(p.lines.size(), 0.0);
    p.untimed = 0;
    double t = 0;
    std::vector<std::optional<double>> a;
    for (std::size_t i = 0; i < p.lines.size(); ++i) {
        const std::string name = ebb_fields(p.lines[i], a);
        auto field = [&](std::size_t k, const char* what) {
            if (k < a.size() && a[k]) return *a[k];
            throw InputError(source + ": command " + std::to_string(i + 1) + " '" + p.lines[i] + "': " + what +
                             (k < a.size() ? " is not a whole number" : " is missing"));
        };
        auto optional = [&](std::size_t k) { return k < a.size() && a[k] ? *a[k] : 0.0; };
        if (name == "SM" || name == "XM") {
            t += std::max(0.0, field(0, "the duration (ms)")) * 1e-3;
        } else if (name == "SP") {
            const bool up = field(0, "the pen state") != 0;
            t += a.size() > 1 ? std::max(0.0, field(1, "the delay (ms)")) * 1e-3 : up ? m.pen.lift_s : m.pen.lower_s;
        } else if (name == "LM") {
            const double n = std::max(lm_axis_ticks(field(0, "rate 1"), field(1, "steps 1"), optional(2)),
                                      lm_axis_ticks(field(3, "rate 2"), field(4, "steps 2"), optional(5)));
            t += n * kEbbTick;
        } else if (name == "LT" || name == "T3") {
            t += std::max(0.0, field(0, "the intervals")) * kEbbTick;
        } else if (name == "HM" || name == "L3") {
            ++p.untimed;  // their time depends on where the motors are, or on a third-order integration
        }
        p.planned_end_s[i] = t;
    }
    p.estimated_s = t;
}

std::string file_protocol(const std::string& path) {
    const std::string ext = extension_of(path);
    if (ext == "gcode" || ext == "nc" || ext == "ngc" || ext == "g" || ext == "txt") return "grbl";
    return ext == "ebb" ? "ebb" : "";
}

std::string machine_protocol(const motion::MachineProfile& m) {
    return m.dialect == motion::Dialect::ebb ? "ebb" : m.dialect == motion::Dialect::setpoints ? "setpoints" : "grbl";
}

std::optional<std::string> gcode_compiled_for(std::string_view gcode) {
    // Only the first line: a comment further down could be anyone's.
    const std::string_view first = gcode.substr(0, gcode.find_first_of("\r\n"));
    constexpr std::string_view mark = "; ductus ";
    if (!first.starts_with(mark)) return std::nullopt;
    const std::string_view rest = first.substr(mark.size());
    const auto space = rest.find(" (");
    if (space == std::string_view::npos || space == 0) return std::nullopt;
    return std::string(rest.substr(0, space));
}

PlotProgram load_plot_program(const std::string& path, const motion::MachineProfile& m, const LayoutFlags& layout,
                              const GeometryFlags& geometry) {
    PlotProgram p;
    if (const std::string protocol = file_protocol(path); !protocol.empty()) {
        const std::string text = read_input(path);
        p.protocol = protocol;
        std::string line;
        std::size_t lineno = 0;
        std::optional<drivers::PlotPause> prompt;  // from a "; pause (KIND): …" comment, for the next pause
        auto flush = [&] {
            ++lineno;
            while (!line.empty() && (line.back() == ' ' || line.back() == '\t')) line.pop_back();
            if (auto comment = pause_comment(line)) {
                prompt = std::move(comment);
                // EBB has no pause command: the comment is the pause, before the next command.
                if (p.protocol == "ebb") {
                    prompt->line = p.lines.size();
                    p.pauses.push_back(*std::exchange(prompt, std::nullopt));
                }
            }
            if (p.protocol == "grbl" && link::grbl_canonical_length_text(line).empty()) {
                line.clear();
                return;  // blank or comment-only: nothing for the device
            }
            if (p.protocol == "ebb" && (line.empty() || line.front() == ';')) {
                line.clear();
                return;  // blank line or our comment
            }
            if (p.protocol == "grbl" && is_program_pause(line)) {
                drivers::PlotPause pause = prompt.value_or(drivers::PlotPause{0, "program pause (" + line + "): continue when ready", "M0"});
                pause.line = p.lines.size();
                p.pauses.push_back(std::move(pause));
                prompt.reset();
            }
            if (p.protocol == "grbl" && link::grbl_canonical_length_text(line).size() > 79) {
                throw InputError(path + ":" + std::to_string(lineno) + ": line longer than GRBL's 79 characters");
            }
            p.lines.push_back(line);
            line.clear();
        };
        // Lines end in LF, CRLF or CR (older .ebb files); the link adds the ending the device wants.
        for (std::size_t i = 0; i < text.size(); ++i) {
            const char ch = text[i];
            if (ch == '\n' || ch == '\r') {
                flush();
                if (ch == '\r' && i + 1 < text.size() && text[i + 1] == '\n') ++i;
            } else {
                line.push_back(ch);
            }
        }
        if (!line.empty()) flush();
        if (p.lines.empty()) throw InputError(path + ": no commands");
        std::erase_if(p.pauses, [&](const drivers::PlotPause& x) { return x.line >= p.lines.size(); });  // a pause at the very end waits for nothing
        if (p.protocol == "grbl") estimate_gcode_times(p, m);
        else estimate_ebb_times(p, m, path);
        return p;
    }
    // A drawing: compile it for the machine; every command then carries its planned time.
    const motion::OutputFormat format = motion::native_format(m);
    const motion::Program program = compile_input(path, m, format, layout, geometry, 1000.0).program;
    p.protocol = format == motion::OutputFormat::ebb ? "ebb" : format == motion::OutputFormat::setpoints ? "setpoints" : "grbl";
    std::size_t next_pause = 0;
    for (std::size_t i = 0; i < program.commands.size(); ++i) {
        const auto& c = program.commands[i];
        // A pause stands before the line that comes next (G-code: the M0 itself).
        for (; next_pause < program.pauses.size() && program.pauses[next_pause].command <= i; ++next_pause)
            p.pauses.push_back({p.lines.size(), program.pauses[next_pause].message, std::string(motion::to_string(program.pauses[next_pause].kind))});
        const double end = c.start_s + c.duration_s;
        if (format == motion::OutputFormat::setpoints) {
            p.lines.push_back(drivers::format_setpoint_line(end, c.joints[0], c.joints[1], c.pen_down));
        } else if (!c.text.empty()) {
            p.lines.push_back(c.text);
        } else {
            continue;
        }
        p.planned_end_s.push_back(end);
    }
    p.estimated_s = program.duration();
    if (p.lines.empty()) throw InputError(path + ": nothing to plot");
    std::erase_if(p.pauses, [&](const drivers::PlotPause& x) { return x.line >= p.lines.size(); });
    return p;
}

std::vector<std::string> grbl_stop_lines(const motion::MachineProfile& m) {
    std::vector<std::string> l;
    char buf[80];
    if (m.pen.kind == motion::PenKind::z_axis) {
        std::snprintf(buf, sizeof buf, "G0 Z%.3f", m.pen.up);
        l.emplace_back(buf);
    } else if (m.pen.up > 0) {
        std::snprintf(buf, sizeof buf, "M3 S%.0f", m.pen.up);
        l.emplace_back(buf);
    } else {
        l.emplace_back("M5");
    }
    std::snprintf(buf, sizeof buf, "G0 X%.3f Y%.3f", m.home.x, m.home.y);
    l.emplace_back(buf);
    return l;
}

}  // namespace ductus::cli
