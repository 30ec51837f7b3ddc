// Real serial ports through libserialport (DESIGN §8: it cannot open ptys; open_transport falls
// back to termios for those).
#include <libserialport.h>

#include <cerrno>
#include <string>

#include "ductus/drivers/discovery.hpp"
#include "ductus/drivers/transport.hpp"

namespace ductus::drivers {
namespace {

std::string sp_error_text() {
    char* msg = sp_last_error_message();
    std::string s = msg ? msg : "unknown error";
    sp_free_error_message(msg);
    return s;
}

class SerialPortTransport final : public Transport {
public:
    SerialPortTransport(std::string path, int baud) : path_(std::move(path)) {
        if (sp_get_port_by_name(path_.c_str(), &port_) != SP_OK) throw WorkError("no serial port " + path_ + ": " + sp_error_text());
        if (sp_open(port_, SP_MODE_READ_WRITE) != SP_OK) {
            const int code = sp_last_error_code();
            const std::string e = sp_error_text();
            sp_free_port(port_);
            port_ = nullptr;
            // Permissions: the cause and the fix, as `ductus ports` words them (issue 23).
            if (code == EACCES || code == EPERM)
                throw WorkError("cannot open the port: " + describe_port_access(path_, code, node_access_context(path_)).message());
            throw WorkError("cannot open " + path_ + ": " + e);
        }
        sp_set_baudrate(port_, baud);
        sp_set_bits(port_, 8);
        sp_set_parity(port_, SP_PARITY_NONE);
        sp_set_stopbits(port_, 1);
        sp_set_flowcontrol(port_, SP_FLOWCONTROL_NONE);
        sp_set_dtr(port_, SP_DTR_ON);
        sp_set_rts(port_, SP_RTS_ON);
        int vid = 0, pid = 0;
        usb_ = sp_get_port_transport(port_) == SP_TRANSPORT_USB && sp_get_port_usb_vid_pid(port_, &vid, &pid) == SP_OK;
    }
    ~SerialPortTransport() override { close(); }

    std::size_t read(std::span<char> buf, double timeout_s) override {
        if (!port_) throw TransportClosed(path_ + ": read after close");
        const unsigned ms = timeout_s <= 0 ? 1u : static_cast<unsigned>(timeout_s * 1000.0 + 0.999);
        // Return as soon as anything arrives: sp_blocking_read would wait for the whole buffer or the
        // timeout, delaying every `ok` (and so the next line in send-response mode) by up to timeout_s.
        const sp_return r = sp_blocking_read_next(port_, buf.data(), buf.size(), ms);
        if (r < 0) throw TransportClosed("the device went away: " + path_ + ": " + sp_error_text());
        // libserialport cannot tell a silent port from an unplugged one on a timeout; a removed USB
        // device shows as an error on the next call.
        return static_cast<std::size_t>(r);
    }

    void write(std::string_view bytes) override {
        if (!port_) throw TransportClosed(path_ + ": write after close");
        const sp_return r = sp_blocking_write(port_, bytes.data(), bytes.size(), 5000);
        if (r < 0) throw TransportClosed("the device went away: " + path_ + ": " + sp_error_text());
        if (static_cast<std::size_t>(r) < bytes.size()) throw WorkError(path_ + ": cannot write for 5 s (the device is not reading)");
    }

    void close() override {
        if (port_) {
            sp_close(port_);
            sp_free_port(port_);
            port_ = nullptr;
        }
    }
    [[nodiscard]] std::string describe() const override { return path_; }
    [[nodiscard]] bool resets_on_open() const override { return usb_; }

private:
    std::string path_;
    sp_port* port_ = nullptr;
    bool usb_ = false;
};

}  // namespace

std::unique_ptr<Transport> open_serialport(const std::string& path, int baud) {
    return std::make_unique<SerialPortTransport>(path, baud);
}

}  // namespace ductus::drivers
