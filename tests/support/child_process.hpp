#pragma once
// A child process for end-to-end tests (a simulator, a plot): fork/exec, stdin from a pipe we keep,
// stdout/stderr to files (Child), or stdout read line by line (PipedChild); stopped by PID, every
// wait bounded.
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <catch2/catch.hpp>

#include <chrono>
#include <functional>
#include <string>
#include <thread>
#include <vector>

namespace ductus::test {

class Child {
public:
    Child(const Child&) = delete;
    Child& operator=(const Child&) = delete;
    /// argv[0] is the binary; stdin from a pipe we keep, stdout/stderr to files.
    Child(std::vector<std::string> args, const std::string& out, const std::string& err) {
        int p[2];
        REQUIRE(::pipe(p) == 0);
        pid_ = ::fork();
        REQUIRE(pid_ >= 0);
        if (pid_ == 0) {
            ::dup2(p[0], 0);
            ::close(p[1]);
            const int o = ::open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
            const int e = ::open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
            ::dup2(o, 1);
            ::dup2(e, 2);
            std::vector<char*> argv;
            for (auto& a : args) argv.push_back(a.data());
            argv.push_back(nullptr);
            ::signal(SIGINT, SIG_DFL);
            ::signal(SIGTERM, SIG_DFL);
            ::execv(argv[0], argv.data());
            ::_exit(127);
        }
        ::close(p[0]);
        stdin_ = p[1];
    }
    ~Child() {
        if (stdin_ >= 0) ::close(stdin_);
        if (!done_) {
            ::kill(pid_, SIGKILL);
            ::waitpid(pid_, nullptr, 0);
        }
    }
    void say(const std::string& s) { REQUIRE(::write(stdin_, s.data(), s.size()) == static_cast<ssize_t>(s.size())); }
    void signal(int sig) { ::kill(pid_, sig); }
    /// Exit code, or −1 if it did not end within timeout_s.
    int wait(double timeout_s) {
        const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
        while (std::chrono::steady_clock::now() < end) {
            int status = 0;
            if (::waitpid(pid_, &status, WNOHANG) == pid_) {
                done_ = true;
                return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
            }
            std::this_thread::sleep_for(std::chrono::milliseconds(10));
        }
        return -1;
    }

private:
    pid_t pid_ = -1;
    int stdin_ = -1;
    bool done_ = false;
};

/// A server that talks on stdout (a simulator printing its pty path first and a JSON summary on
/// the way out): stdout piped to us, stderr to /dev/null.
class PipedChild {
public:
    PipedChild(const PipedChild&) = delete;
    PipedChild& operator=(const PipedChild&) = delete;
    /// argv[0] is the binary.
    explicit PipedChild(std::vector<std::string> args) {
        int out[2];
        REQUIRE(::pipe(out) == 0);
        pid_ = ::fork();
        REQUIRE(pid_ >= 0);
        if (pid_ == 0) {
            ::dup2(out[1], STDOUT_FILENO);
            ::close(out[0]);
            ::close(out[1]);
            const int null = ::open("/dev/null", O_WRONLY);
            if (null >= 0) ::dup2(null, STDERR_FILENO);
            std::vector<char*> argv;
            for (auto& a : args) argv.push_back(a.data());
            argv.push_back(nullptr);
            ::execv(argv[0], argv.data());
            ::_exit(127);
        }
        ::close(out[1]);
        fd_ = out[0];
    }
    ~PipedChild() {
        if (pid_ > 0) {
            ::kill(pid_, SIGKILL);
            ::waitpid(pid_, nullptr, 0);
        }
        if (fd_ >= 0) ::close(fd_);
    }
    /// The next line of its stdout, without the newline (what came, if it did not end within timeout_s).
    std::string read_line(double timeout_s) {
        std::string line;
        const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
        while (std::chrono::steady_clock::now() < end) {
            pollfd p{fd_, POLLIN, 0};
            if (::poll(&p, 1, 50) <= 0) continue;
            char c = 0;
            if (::read(fd_, &c, 1) != 1) break;
            if (c == '\n') return line;
            line.push_back(c);
        }
        return line;
    }
    /// SIGTERM, the line it prints on the way out, and its exit within 10 s (SIGKILL otherwise).
    std::string stop() {
        if (pid_ <= 0) return {};
        ::kill(pid_, SIGTERM);
        std::string last = read_line(10.0);
        for (int i = 0; i < 1000 && pid_ > 0; ++i) {
            if (::waitpid(pid_, nullptr, WNOHANG) == pid_) pid_ = -1;
            else std::this_thread::sleep_for(std::chrono::milliseconds(10));
        }
        if (pid_ > 0) {
            ::kill(pid_, SIGKILL);
            ::waitpid(pid_, nullptr, 0);
            pid_ = -1;
        }
        return last;
    }

private:
    pid_t pid_ = -1;
    int fd_ = -1;
};

inline bool wait_for(const std::function<bool()>& cond, double timeout_s) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (std::chrono::steady_clock::now() < end) {
        if (cond()) return true;
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return false;
}

}  // namespace ductus::test
