// Ttys and ptys through POSIX termios: raw mode, poll() timeouts, DTR/RTS best effort (DESIGN §8).
#include <fcntl.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <string>

#include "ductus/drivers/discovery.hpp"
#include "ductus/drivers/transport.hpp"

namespace ductus::drivers {
namespace {

speed_t speed_of(int baud) {
    switch (baud) {
    case 9600: return B9600;
    case 19200: return B19200;
    case 38400: return B38400;
    case 57600: return B57600;
    case 115200: return B115200;
    case 230400: return B230400;
    case 460800: return B460800;
    case 921600: return B921600;
    case 1000000: return B1000000;
    case 2000000: return B2000000;
    default: throw InputError("unsupported baud rate " + std::to_string(baud) + " (9600…2000000, standard rates)");
    }
}

class TermiosTransport final : public Transport {
public:
    TermiosTransport(std::string path, int baud) : path_(std::move(path)) {
        fd_ = ::open(path_.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
        if (fd_ < 0) {
            const int e = errno;
            // Permissions: the cause and the fix, as `ductus ports` words them (issue 23).
            if (e == EACCES || e == EPERM) throw WorkError("cannot open the port: " + describe_port_access(path_, e, node_access_context(path_)).message());
            throw WorkError("cannot open " + path_ + ": " + std::strerror(e));
        }
        termios tio{};
        if (::tcgetattr(fd_, &tio) != 0) {
            const int e = errno;
            ::close(fd_);
            throw WorkError(path_ + " is not a terminal: " + std::strerror(e));
        }
        ::cfmakeraw(&tio);
        tio.c_cflag |= CLOCAL | CREAD;
        tio.c_cflag &= ~static_cast<tcflag_t>(CRTSCTS | CSTOPB | PARENB);
        tio.c_iflag &= ~static_cast<tcflag_t>(IXON | IXOFF | IXANY);
        tio.c_cc[VMIN] = 0;
        tio.c_cc[VTIME] = 0;
        const speed_t sp = speed_of(baud);
        ::cfsetispeed(&tio, sp);
        ::cfsetospeed(&tio, sp);
        if (::tcsetattr(fd_, TCSANOW, &tio) != 0) {
            const int e = errno;
            ::close(fd_);
            throw WorkError("cannot configure " + path_ + ": " + std::strerror(e));
        }
        // Raise DTR and RTS where the driver has modem lines; ptys do not, which is fine.
        int bits = TIOCM_DTR | TIOCM_RTS;
        real_modem_lines_ = ::ioctl(fd_, TIOCMBIS, &bits) == 0;
    }
    ~TermiosTransport() override { close(); }

    std::size_t read(std::span<char> buf, double timeout_s) override {
        if (fd_ < 0) throw TransportClosed(path_ + ": read after close");
        pollfd p{fd_, POLLIN, 0};
        const int ms = timeout_s <= 0 ? 0 : static_cast<int>(timeout_s * 1000.0 + 0.999);
        const int r = ::poll(&p, 1, ms);
        if (r < 0) {
            if (errno == EINTR) return 0;
            throw TransportClosed(path_ + ": poll failed: " + std::strerror(errno));
        }
        if (r == 0) return 0;
        const ssize_t n = ::read(fd_, buf.data(), buf.size());
        if (n > 0) return static_cast<std::size_t>(n);
        if (n < 0 && (errno == EAGAIN || errno == EINTR)) return 0;
        // EOF, EIO or a hang-up: the other side is gone (unplugged device, closed pty).
        throw TransportClosed("the device went away: " + path_ + (n < 0 ? std::string(": ") + std::strerror(errno) : ": hang-up"));
    }

    void write(std::string_view bytes) override {
        if (fd_ < 0) throw TransportClosed(path_ + ": write after close");
        std::size_t done = 0;
        int stalls = 0;
        while (done < bytes.size()) {
            const ssize_t n = ::write(fd_, bytes.data() + done, bytes.size() - done);
            if (n > 0) {
                done += static_cast<std::size_t>(n);
                stalls = 0;
                continue;
            }
            if (n < 0 && errno == EINTR) continue;
            if (n < 0 && errno == EAGAIN) {
                pollfd p{fd_, POLLOUT, 0};
                if (::poll(&p, 1, 1000) == 0 && ++stalls >= 5) {
                    throw WorkError(path_ + ": cannot write for 5 s (the device is not reading)");
                }
                if (p.revents & (POLLHUP | POLLERR)) throw TransportClosed("the device went away: " + path_ + ": hang-up");
                continue;
            }
            throw TransportClosed("the device went away: " + path_ + ": " + std::strerror(errno));
        }
    }

    void close() override {
        if (fd_ >= 0) {
            ::close(fd_);
            fd_ = -1;
        }
    }
    [[nodiscard]] std::string describe() const override { return path_; }
    // A real port with modem lines (not a pty) may be an Arduino that resets when DTR rises.
    [[nodiscard]] bool resets_on_open() const override { return real_modem_lines_; }

private:
    std::string path_;
    int fd_ = -1;
    bool real_modem_lines_ = false;
};

}  // namespace

std::unique_ptr<Transport> open_termios(const std::string& path, int baud) {
    return std::make_unique<TermiosTransport>(path, baud);
}

}  // namespace ductus::drivers
