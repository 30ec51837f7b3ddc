// ductus-avr-harness: runs an AVR firmware ELF (ATmega328P, 16 MHz) under simavr in real time, bridges
// its UART0 to a pseudo-terminal (raw mode; the host opens the slave with termios like any pty) with
// bytes paced at the wire's baud rate, and logs the pulses on PB1/PB2/PD7 (the arm firmware's q1, q2
// and pen servos) to a CSV: `t_s,pin,width_us` (t_s the rising edge in simulated time). The same log
// holds the firmware's executed reports as it transmitted them: `t_s,EXECUTED,index` (the index of the
// last set-point whose time had come; before the wire, so a cut line hides none of them).
//
//   ductus-avr-harness FIRMWARE.elf --pulses OUT.csv [--baud 115200] [--wire-buffer 128]
//                      [--drop P] [--corrupt P] [--duplicate P] [--seed N] [--disconnect AT_S,FOR_S]
// prints the pty's path on its first line, runs until SIGTERM/SIGINT, then prints a JSON summary.
//
// The wire: bytes from the host reach the UART one every 10 bit times (8N1) at the baud rate, with no
// flow control, as on an Arduino: when the firmware leaves them unread, the UART overruns and drops
// them. Before the wire sits a bounded buffer (a USB-serial adapter's, 128 bytes by default): the
// harness reads the pty only while it has room, so a host that writes faster than the line carries
// waits in the kernel's pty buffer and its write() blocks, as with a real port.
// Faults (per byte, both directions, from a seeded generator): --drop P loses a byte, --corrupt P
// flips one of its bits, --duplicate P sends it twice; --disconnect AT,FOR cuts the line both ways
// for FOR seconds from AT seconds of simulated time (the firmware keeps running).
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <termios.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <deque>
#include <string>
#include <thread>
#include <vector>

extern "C" {
#include <simavr/avr_ioport.h>
#include <simavr/avr_uart.h>
#include <simavr/sim_avr.h>
#include <simavr/sim_elf.h>
}

#include "ductus/firmware_link/framing.h"

namespace {

constexpr const char* kUsage =
    "usage: ductus-avr-harness FIRMWARE.elf --pulses OUT.csv [--baud N] [--wire-buffer BYTES] [--drop P] [--corrupt P]\n"
    "                          [--duplicate P] [--seed N] [--disconnect AT_S,FOR_S]\n";

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int /*sig*/) { g_stop = 1; }

struct Harness {
    avr_t* avr = nullptr;
    int master = -1;
    std::FILE* csv = nullptr;
    std::deque<std::uint8_t> to_avr;    // bytes from the host, waiting for their slot on the wire
    std::vector<std::uint8_t> to_host;  // bytes the firmware transmitted
    avr_cycle_count_t cycles_per_byte = 0;
    bool uart_ready = true;             // simavr's XON/XOFF: room in its input FIFO
    bool byte_timer_armed = false;
    std::array<avr_cycle_count_t, 8> rise{};
    std::array<bool, 8> high{};
    long pulses = 0;
    long bytes_in = 0;
    long bytes_out = 0;
    long overruns = 0;       // byte slots simavr's receiver FIFO was full (XOFF)
    std::size_t wire_buffer = 128;
    // Faults
    double p_drop = 0, p_corrupt = 0, p_duplicate = 0;
    double cut_at_s = -1, cut_for_s = 0;
    std::uint64_t rng = 0x9E3779B97F4A7C15ULL;
    long dropped = 0, corrupted = 0, duplicated = 0, cut = 0;
    dl_parser reports{};  // the firmware's transmitted frames, for the executed reports in the log
};

Harness g;  // simavr's callbacks carry a void*, but one harness per process keeps them simple

double uniform() {  // xorshift64*: deterministic for a seed
    g.rng ^= g.rng >> 12;
    g.rng ^= g.rng << 25;
    g.rng ^= g.rng >> 27;
    return static_cast<double>((g.rng * 0x2545F4914F6CDD1DULL) >> 11) * 0x1.0p-53;
}

bool line_cut() {
    const double t = static_cast<double>(g.avr->cycle) / static_cast<double>(g.avr->frequency);
    return g.cut_at_s >= 0 && t >= g.cut_at_s && t < g.cut_at_s + g.cut_for_s;
}

/// A byte through the faulty wire: how many copies arrive (0, 1 or 2), possibly with a bit flipped.
int through_wire(std::uint8_t& b) {
    if (line_cut()) {
        ++g.cut;
        return 0;
    }
    if (g.p_drop > 0 && uniform() < g.p_drop) {
        ++g.dropped;
        return 0;
    }
    if (g.p_corrupt > 0 && uniform() < g.p_corrupt) {
        b = static_cast<std::uint8_t>(b ^ (1u << static_cast<unsigned>(uniform() * 8.0)));
        ++g.corrupted;
    }
    if (g.p_duplicate > 0 && uniform() < g.p_duplicate) {
        ++g.duplicated;
        return 2;
    }
    return 1;
}

void uart_out(avr_irq_t* /*irq*/, uint32_t value, void* /*param*/) {
    ++g.bytes_out;
    auto b = static_cast<std::uint8_t>(value);
    // The firmware's executed reports, as it sent them (before the wire, so a cut line hides none).
    if (dl_parser_feed(&g.reports, b) == DL_PARSE_FRAME) {
        dl_executed e{};
        if (dl_executed_decode(dl_parser_payload(&g.reports), dl_parser_payload_len(&g.reports), &e) != 0) {
            std::fprintf(g.csv, "%.7f,EXECUTED,%lu\n", static_cast<double>(g.avr->cycle) / static_cast<double>(g.avr->frequency),
                         static_cast<unsigned long>(e.index));
        }
    }
    for (int n = through_wire(b); n > 0; --n) g.to_host.push_back(b);
}
void uart_xon(avr_irq_t* /*irq*/, uint32_t /*value*/, void* /*param*/) { g.uart_ready = true; }
void uart_xoff(avr_irq_t* /*irq*/, uint32_t /*value*/, void* /*param*/) { g.uart_ready = false; }

// One byte onto the wire every 10 bit times (8N1), as a real serial line delivers them.
// simavr's receiver paces itself from UBRR and holds a 64-byte FIFO; it says XOFF when that is full.
// Its pacing and ours at the nominal baud differ slightly (UBRR 16 with U2X is 117647 baud), so a byte
// waits in the adapter's buffer for XON rather than being counted as a chip overrun that the real
// UART, drained by the firmware's RX interrupt, would not have.
avr_cycle_count_t feed_byte(avr_t* avr, avr_cycle_count_t /*when*/, void* /*param*/) {
    if (g.to_avr.empty()) {
        g.byte_timer_armed = false;
        return 0;
    }
    if (!g.uart_ready) {
        ++g.overruns;  // counted as "xoff_waits": byte slots the receiver could not take
        return avr->cycle + g.cycles_per_byte;
    }
    std::uint8_t b = g.to_avr.front();
    g.to_avr.pop_front();
    ++g.bytes_in;
    const int copies = through_wire(b);
    if (copies > 0) {
        avr_raise_irq(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT), b);
        if (copies == 2) g.to_avr.push_front(b);  // the duplicate takes the next slot on the wire
    }
    return avr->cycle + g.cycles_per_byte;
}

void arm_feed() {
    if (g.byte_timer_armed || g.to_avr.empty()) return;
    g.byte_timer_armed = true;
    avr_cycle_timer_register(g.avr, g.cycles_per_byte, feed_byte, nullptr);
}

// The logged pins: q1 (OC1A), q2 (OC1B) and the pen.
constexpr std::array<std::pair<char, int>, 3> kPins{{{'B', 1}, {'B', 2}, {'D', 7}}};

// Timer1's compare registers in data space (ATmega328P): OCR1A 0x88/0x89, OCR1B 0x8A/0x8B.
std::uint16_t data16(unsigned lo) { return static_cast<std::uint16_t>(g.avr->data[lo] | (g.avr->data[lo + 1] << 8)); }

void pin_change(avr_irq_t* /*irq*/, uint32_t value, void* param) {
    const auto pin = static_cast<std::size_t>(reinterpret_cast<std::uintptr_t>(param));  // index into kPins
    const bool level = value != 0;
    if (level == g.high[pin]) return;
    g.high[pin] = level;
    if (pin < 2) return;  // the joints: see below
    if (level) {
        // The joints' hardware PWM. simavr 1.6 keeps the fast-PWM compare times it computed when the
        // timer was configured, so a later OCR1x write never moves OC1A/OC1B's falling edge on its
        // pins. The harness therefore emulates the chip's output-compare unit: each period's pulse
        // starts at BOTTOM with the double-buffered OCR1x latched there and lasts OCR1x + 1 ticks.
        // BOTTOM is taken from the pen pin, which the firmware raises in Timer1's overflow interrupt
        // (a few cycles after BOTTOM); the firmware writes OCR1x only later in the period.
        const double f = static_cast<double>(g.avr->frequency);
        const double t = static_cast<double>(g.avr->cycle) / f;
        const double tick_us = 8e6 / f;  // prescaler 8 (the firmware's Timer1 setting)
        std::fprintf(g.csv, "%.7f,PB1,%.3f\n%.7f,PB2,%.3f\n", t, (data16(0x88) + 1) * tick_us, t, (data16(0x8A) + 1) * tick_us);
        g.pulses += 2;
    }
    if (level) {
        g.rise[pin] = g.avr->cycle;
        return;
    }
    const double f = static_cast<double>(g.avr->frequency);
    std::fprintf(g.csv, "%.7f,P%c%d,%.3f\n", static_cast<double>(g.rise[pin]) / f, kPins[pin].first, kPins[pin].second,
                 static_cast<double>(g.avr->cycle - g.rise[pin]) * 1e6 / f);
    ++g.pulses;
}

int open_pty(std::string& path) {
    const int m = ::posix_openpt(O_RDWR | O_NOCTTY);
    if (m < 0 || ::grantpt(m) != 0 || ::unlockpt(m) != 0) return -1;
    const char* name = ::ptsname(m);
    if (name == nullptr) return -1;
    path = name;
    // Raw mode on the slave (the line discipline lives there): no echo of the firmware's bytes back
    // into it before a host has opened the port.
    const int s = ::open(name, O_RDWR | O_NOCTTY);
    if (s >= 0) {
        termios tio{};
        if (::tcgetattr(s, &tio) == 0) {
            ::cfmakeraw(&tio);
            ::tcsetattr(s, TCSANOW, &tio);
        }
        ::close(s);
    }
    ::fcntl(m, F_SETFL, ::fcntl(m, F_GETFL) | O_NONBLOCK);
    return m;
}

}  // namespace

int main(int argc, char** argv) {
    std::string elf;
    std::string csv_path;
    long baud = 115200;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        if (a == "--pulses" && i + 1 < argc) {
            csv_path = argv[++i];
        } else if (a == "--baud" && i + 1 < argc) {
            baud = std::strtol(argv[++i], nullptr, 10);
        } else if (a == "--wire-buffer" && i + 1 < argc) {
            g.wire_buffer = static_cast<std::size_t>(std::max(1L, std::strtol(argv[++i], nullptr, 10)));
        } else if (a == "--drop" && i + 1 < argc) {
            g.p_drop = std::strtod(argv[++i], nullptr);
        } else if (a == "--corrupt" && i + 1 < argc) {
            g.p_corrupt = std::strtod(argv[++i], nullptr);
        } else if (a == "--duplicate" && i + 1 < argc) {
            g.p_duplicate = std::strtod(argv[++i], nullptr);
        } else if (a == "--seed" && i + 1 < argc) {
            g.rng = 0x9E3779B97F4A7C15ULL ^ std::strtoull(argv[++i], nullptr, 10);
            if (g.rng == 0) g.rng = 1;
        } else if (a == "--disconnect" && i + 1 < argc) {
            if (std::sscanf(argv[++i], "%lf,%lf", &g.cut_at_s, &g.cut_for_s) != 2 || g.cut_at_s < 0 || g.cut_for_s <= 0) {
                std::fprintf(stderr, "avr-harness: --disconnect wants AT_S,FOR_S (both positive), not '%s'\n", argv[i]);
                return 2;
            }
        } else if (elf.empty() && !a.starts_with("-")) {
            elf = a;
        } else {
            std::fprintf(stderr, "avr-harness: unknown or incomplete option '%s'\n%s", a.c_str(), kUsage);
            return 2;
        }
    }
    if (elf.empty() || csv_path.empty() || baud <= 0) {
        std::fprintf(stderr, "%s", kUsage);
        return 2;
    }
    // simavr prints "Loaded …" on stdout while loading: send it to stderr, so that the pty path is
    // the first line a parent reads.
    std::fflush(stdout);
    const int saved_stdout = ::dup(STDOUT_FILENO);
    ::dup2(STDERR_FILENO, STDOUT_FILENO);
    elf_firmware_t fw{};
    const int read_rc = elf_read_firmware(elf.c_str(), &fw);
    if (read_rc != 0) {
        std::fprintf(stderr, "avr-harness: cannot read %s\n", elf.c_str());
        return 1;
    }
    g.avr = avr_make_mcu_by_name("atmega328p");
    if (g.avr == nullptr) {
        std::fprintf(stderr, "avr-harness: simavr has no atmega328p\n");
        return 1;
    }
    avr_init(g.avr);
    g.avr->log = LOG_NONE;  // simavr's "Loaded …" lines would precede the pty path on stdout
    avr_load_firmware(g.avr, &fw);
    g.avr->frequency = 16000000;
    std::fflush(stdout);
    ::dup2(saved_stdout, STDOUT_FILENO);
    ::close(saved_stdout);
    g.cycles_per_byte = static_cast<avr_cycle_count_t>(10LL * 16000000 / baud);

    g.csv = std::fopen(csv_path.c_str(), "w");
    if (g.csv == nullptr) {
        std::fprintf(stderr, "avr-harness: cannot write %s\n", csv_path.c_str());
        return 1;
    }
    std::fprintf(g.csv, "t_s,pin,width_us\n");
    dl_parser_init(&g.reports);
    std::string pty;
    g.master = open_pty(pty);
    if (g.master < 0) {
        std::fprintf(stderr, "avr-harness: cannot open a pty\n");
        return 1;
    }

    avr_irq_register_notify(avr_io_getirq(g.avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT), uart_out, nullptr);
    avr_irq_register_notify(avr_io_getirq(g.avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XON), uart_xon, nullptr);
    avr_irq_register_notify(avr_io_getirq(g.avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XOFF), uart_xoff, nullptr);
    for (std::uintptr_t i = 0; i < kPins.size(); ++i) {
        avr_irq_register_notify(avr_io_getirq(g.avr, AVR_IOCTL_IOPORT_GETIRQ(kPins[i].first), kPins[i].second), pin_change,
                                reinterpret_cast<void*>(i));
    }
    std::signal(SIGTERM, on_signal);
    std::signal(SIGINT, on_signal);
    std::signal(SIGPIPE, SIG_IGN);
    std::printf("%s\n", pty.c_str());
    std::fflush(stdout);

    // Real time: simulate in 1 ms slices and sleep (polling the pty) while ahead of the wall clock.
    const auto start = std::chrono::steady_clock::now();
    const avr_cycle_count_t slice = 16000;
    int state = cpu_Running;
    long lag_slices = 0;
    while (g_stop == 0 && state != cpu_Done && state != cpu_Crashed) {
        const avr_cycle_count_t until = g.avr->cycle + slice;
        while (g.avr->cycle < until && state != cpu_Done && state != cpu_Crashed) state = avr_run(g.avr);
        if (!g.to_host.empty()) {
            const ssize_t n = ::write(g.master, g.to_host.data(), g.to_host.size());
            // No reader (EIO) or a full pty: the wire drops the bytes, as a real one would.
            (void)n;
            g.to_host.clear();
        }
        const double sim_s = static_cast<double>(g.avr->cycle) / 16e6;
        const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        const int wait_ms = sim_s > wall_s ? static_cast<int>((sim_s - wall_s) * 1000.0) : 0;
        if (sim_s < wall_s - 0.01) ++lag_slices;
        // Read the pty only while the adapter's buffer has room; otherwise just keep time.
        const std::size_t room = g.to_avr.size() < g.wire_buffer ? g.wire_buffer - g.to_avr.size() : 0;
        pollfd pfd{g.master, static_cast<short>(room > 0 ? POLLIN : 0), 0};
        if (::poll(&pfd, 1, wait_ms) > 0 && (pfd.revents & POLLIN) != 0) {
            std::array<std::uint8_t, 512> buf{};
            const ssize_t n = ::read(g.master, buf.data(), std::min(room, buf.size()));
            if (n > 0) g.to_avr.insert(g.to_avr.end(), buf.begin(), buf.begin() + n);
        } else if (wait_ms > 0) {
            std::this_thread::sleep_for(std::chrono::microseconds(200));  // HUP with no client: do not spin
        }
        // Never ahead of the wall clock: with bytes waiting, poll returns at once, and a busy line
        // would let the device's clock outrun the host's (a plot's set-points then arrive late).
        const auto sim_time = start + std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(sim_s));
        if (sim_time > std::chrono::steady_clock::now()) std::this_thread::sleep_until(sim_time);
        arm_feed();
    }
    std::fflush(g.csv);
    std::fclose(g.csv);
    std::printf("{\"sim_s\":%.6f,\"bytes_in\":%ld,\"bytes_out\":%ld,\"pulses\":%ld,\"lag_slices\":%ld,\"state\":%d,"
                "\"xoff_waits\":%ld,\"dropped\":%ld,\"corrupted\":%ld,\"duplicated\":%ld,\"cut\":%ld}\n",
                static_cast<double>(g.avr->cycle) / 16e6, g.bytes_in, g.bytes_out, g.pulses, lag_slices, state, g.overruns,
                g.dropped, g.corrupted, g.duplicated, g.cut);
    std::fflush(stdout);
    avr_terminate(g.avr);
    ::close(g.master);
    return state == cpu_Crashed ? 1 : 0;
}
