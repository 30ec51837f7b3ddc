// ductus record -o TAKE.gml [--device D | --from-evemu FILE] [--duration S]: digitise a drawing from a
// pen tablet (or touch screen, or mouse) into GML with times and pressures.
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <iostream>
#include <memory>

#include <nlohmann/json.hpp>

#include "command.hpp"
#include "ductus/drivers/tablet_device.hpp"
#include "ductus/drivers/tablet_evemu.hpp"
#include "ductus/drivers/tablet_state.hpp"
#include "ductus/planner/drawing_io.hpp"
#include "ductus/planner/errors.hpp"
#include "io.hpp"

namespace ductus::cli {
namespace {

using drivers::DeviceKind;
using drivers::TabletStateMachine;

volatile std::sig_atomic_t g_stop_signal = 0;
extern "C" void ductus_record_on_signal(int sig) { g_stop_signal = sig; }

/// SIGINT/SIGTERM end the take instead of the process: the handler only sets a flag, the read loop
/// notices it within one poll period and the take is saved. Without SA_RESTART, poll returns EINTR.
class StopSignals {
public:
    StopSignals() {
        g_stop_signal = 0;
        struct sigaction sa {};
        sa.sa_handler = &ductus_record_on_signal;
        sigemptyset(&sa.sa_mask);
        sigaction(SIGINT, &sa, &old_int_);
        sigaction(SIGTERM, &sa, &old_term_);
    }
    ~StopSignals() {
        sigaction(SIGINT, &old_int_, nullptr);
        sigaction(SIGTERM, &old_term_, nullptr);
    }
    StopSignals(const StopSignals&) = delete;
    StopSignals& operator=(const StopSignals&) = delete;
    [[nodiscard]] static bool raised() { return g_stop_signal != 0; }

private:
    struct sigaction old_int_ {};
    struct sigaction old_term_ {};
};

struct RecordOptions {
    std::string output;
    std::string device;
    std::string from_evemu;
    double duration = 0.0;  // 0 = until Ctrl-C (or the end of the recording)
    double fallback_width_mm = 200.0;
    double mouse_dpi = 1000.0;
    bool list = false;
    bool json = false;
};

/// "3 strokes, 412 points, 12.4 s" on stderr, redrawn at most 10 times a second, only on a terminal.
class LiveCount {
public:
    LiveCount() : enabled_(::isatty(STDERR_FILENO) != 0) {}
    void update(const TabletStateMachine& m, double elapsed_s, bool force = false) {
        if (elapsed_s >= 0) elapsed_ = elapsed_s;
        if (!enabled_) return;
        const auto now = std::chrono::steady_clock::now();
        if (!force && now - last_ < std::chrono::milliseconds(100)) return;
        last_ = now;
        std::fprintf(stderr, "\rrecording: %zu stroke%s, %zu points, %.1f s%s\033[K", m.stroke_count(),
                     m.stroke_count() == 1 ? "" : "s", m.stats().pen_down_frames, elapsed_, m.pen_down() ? " (pen down)" : "");
        std::fflush(stderr);
        drawn_ = true;
    }
    /// Ends the live line with where the take went.
    void saved(const std::string& output, std::size_t strokes) {
        if (!enabled_) return;
        std::fprintf(stderr, "%ssaved %zu stroke%s to %s\n", drawn_ ? "\n" : "", strokes, strokes == 1 ? "" : "s",
                     output == "-" ? "stdout" : output.c_str());
        drawn_ = false;
    }
    ~LiveCount() {
        if (drawn_) std::fputc('\n', stderr);
    }

private:
    bool enabled_;
    bool drawn_ = false;
    double elapsed_ = 0.0;
    std::chrono::steady_clock::time_point last_{};
};

drivers::TabletOptions tablet_options(const RecordOptions& o) {
    drivers::TabletOptions t;
    t.fallback_width_mm = o.fallback_width_mm;
    t.mouse_counts_per_mm = o.mouse_dpi / 25.4;
    return t;
}

void require_drawing_device(const drivers::DeviceInfo& info, const std::string& source) {
    if (info.kind() == DeviceKind::other)
        throw InputError(source + ": device '" + info.name +
                         "' reports neither a pen (BTN_TOOL_PEN or ABS_PRESSURE with ABS_X/ABS_Y), a touch screen nor a mouse");
}

void list_devices() {
    std::vector<std::string> skipped;
    const auto devices = drivers::list_input_devices("/dev/input", &skipped);
    nlohmann::json out = nlohmann::json::array();
    for (const auto& d : devices)
        out.push_back({{"path", d.path}, {"name", d.info.name}, {"kind", drivers::to_string(d.info.kind())}});
    std::cout << out.dump(2) << "\n";
    for (const auto& s : skipped) std::cerr << "ductus: skipped " << s << "\n";
}

void run_record(const RecordOptions& o) {
    if (o.list) {
        list_devices();
        return;
    }
    if (o.output.empty()) throw InputError("record: -o/--output is required");
    StopSignals signals;
    LiveCount live;
    std::string source;
    std::string stopped_by = "end";
    std::unique_ptr<TabletStateMachine> machine;

    if (!o.from_evemu.empty()) {
        source = o.from_evemu;
        const drivers::EvemuRecording rec = drivers::parse_evemu(read_input(o.from_evemu), o.from_evemu == "-" ? "<stdin>" : o.from_evemu);
        require_drawing_device(rec.device, source);
        machine = std::make_unique<TabletStateMachine>(rec.device, tablet_options(o));
        const std::int64_t first = rec.events.front().time_us;
        for (const drivers::InputEvent& e : rec.events) {
            if (o.duration > 0 && static_cast<double>(e.time_us - first) / 1e6 > o.duration) {
                stopped_by = "duration";
                break;
            }
            if (StopSignals::raised()) {
                stopped_by = "signal";
                break;
            }
            machine->feed(e);
        }
    } else {
        std::string path = o.device;
        if (path.empty()) {
            std::vector<std::string> skipped;
            const auto found = drivers::find_drawing_devices("/dev/input", &skipped);
            if (found.empty()) {
                std::string why = "record: no pen, touch screen or mouse found under /dev/input";
                for (const auto& s : skipped) why += "\n  skipped " + s;
                throw WorkError(why + "\n  (use --device /dev/input/eventN or --from-evemu FILE)");
            }
            path = found.front().path;
        }
        source = path;
        drivers::EvdevDevice device(path);
        require_drawing_device(device.info(), path);
        machine = std::make_unique<TabletStateMachine>(device.info(), tablet_options(o));
        machine->seed(device.current_state());  // the pen may already hover or touch
        const auto start = std::chrono::steady_clock::now();
        for (;;) {
            const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
            if (StopSignals::raised()) {
                stopped_by = "signal";
                break;
            }
            if (o.duration > 0 && elapsed >= o.duration) {
                stopped_by = "duration";
                break;
            }
            const int wait_ms = o.duration > 0 ? std::max(1, std::min(100, static_cast<int>((o.duration - elapsed) * 1000.0) + 1)) : 100;
            if (device.pump(*machine, wait_ms) == drivers::EvdevDevice::Status::gone) {
                stopped_by = "unplugged";
                std::cerr << "ductus: " << path << " went away; saving what was drawn\n";
                break;
            }
            live.update(*machine, elapsed);
        }
    }
    machine->finish();
    live.update(*machine, -1.0, true);

    const Trace trace = drivers::to_trace(machine->strokes());
    if (trace.empty()) std::cerr << "ductus: warning: no pen-down strokes were recorded\n";
    write_output(o.output, write_gml(trace));  // atomic: temporary file, then rename
    live.saved(o.output, trace.strokes.size());

    if (o.json) {
        const auto& st = machine->stats();
        double duration_s = 0.0;
        for (const auto& s : machine->strokes())
            if (!s.samples.empty()) duration_s = std::max(duration_s, s.samples.back().t);
        std::cout << nlohmann::json{{"output", o.output},
                                    {"source", source},
                                    {"device", machine->device().name},
                                    {"kind", drivers::to_string(machine->kind())},
                                    {"strokes", trace.strokes.size()},
                                    {"points", point_count(trace)},
                                    {"last_t_s", duration_s},
                                    {"area_mm", {machine->area_mm().x, machine->area_mm().y}},
                                    {"events", st.events},
                                    {"frames", st.frames},
                                    {"dropped", st.dropped},
                                    {"discarded_events", st.discarded_events},
                                    {"stopped_by", stopped_by}}
                         .dump()
                  << "\n";
    }
}

void setup_record(CLI::App& root) {
    auto opts = std::make_shared<RecordOptions>();
    CLI::App* cmd = root.add_subcommand(
        "record", "Digitise a drawing from a pen tablet, touch screen or mouse (or an evemu recording) into GML with t and pressure");
    cmd->add_option("-o,--output", opts->output, "Take to write, GML ('-' for stdout); written when the take ends (Ctrl-C, --duration, end of recording)");
    auto* dev = cmd->add_option("--device", opts->device, "evdev node, e.g. /dev/input/event5 (default: the first pen, then touch screen, then mouse)");
    auto* evemu = cmd->add_option("--from-evemu", opts->from_evemu, "Read an evemu recording (evemu-record's text format) instead of a device ('-' for stdin)");
    dev->excludes(evemu);
    cmd->add_option("--duration", opts->duration, "Stop after S seconds (default: until Ctrl-C or the end of the recording)")
        ->check(CLI::NonNegativeNumber);
    cmd->add_option("--fallback-width", opts->fallback_width_mm, "Width in mm assumed for an absolute X axis whose resolution is 0")
        ->capture_default_str()->check(CLI::PositiveNumber);
    cmd->add_option("--mouse-dpi", opts->mouse_dpi, "Mouse counts per inch")->capture_default_str()->check(CLI::PositiveNumber);
    cmd->add_flag("--list", opts->list, "List the input devices and their kinds (pen, touchscreen, mouse, other) as JSON");
    cmd->add_flag("--json", opts->json, "Print a JSON summary on stdout");
    cmd->callback([opts] { run_record(*opts); });
}

const CommandRegistration registration{80, &setup_record};

}  // namespace
}  // namespace ductus::cli
