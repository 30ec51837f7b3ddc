#include "io.hpp"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <iterator>
#include <random>
#include <sstream>

#include "ductus/planner/errors.hpp"

namespace ductus::cli {
namespace {

double now_s() {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

}  // namespace

std::string read_input(const std::string& path) {
    if (path == "-") {
        std::ostringstream ss;
        ss << std::cin.rdbuf();
        return ss.str();
    }
    std::error_code ec;
    if (std::filesystem::is_directory(path, ec)) throw InputError(path + ": is a directory, expected a file");
    std::ifstream in(path, std::ios::binary);
    if (!in) throw InputError(path + ": cannot open for reading");
    std::string data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (in.bad()) throw InputError(path + ": read error");
    return data;
}

namespace {

// The temporary file beside `path` that an output is written to before the rename. Checked first
// so the user reads what is wrong with the path (a rename onto a folder reports an errno that
// names nothing), and a mistyped folder is not created.
std::filesystem::path temporary_for(const std::string& path) {
    const std::filesystem::path target(path);
    std::error_code ec;
    if (std::filesystem::is_directory(target, ec)) throw InputError(path + ": is a directory, expected a file name");
    const std::filesystem::path parent = target.parent_path();
    if (!parent.empty() && !std::filesystem::is_directory(parent, ec)) {
        throw InputError(path + ": folder '" + parent.string() + "' " +
                         (std::filesystem::exists(parent, ec) ? "is not a folder" : "does not exist"));
    }
    std::random_device rd;
    return target.string() + ".tmp-" + std::to_string(::getpid()) + "-" + std::to_string(rd());
}

void replace_with(const std::filesystem::path& tmp, const std::string& path) {
    std::error_code ec;
    std::filesystem::rename(tmp, path, ec);
    if (ec) {
        std::filesystem::remove(tmp, ec);
        throw WorkError(path + ": cannot replace: " + ec.message());
    }
}

}  // namespace

void write_output(const std::string& path, std::string_view content) {
    if (path == "-") {
        std::cout.write(content.data(), static_cast<std::streamsize>(content.size()));
        std::cout.flush();
        return;
    }
    std::error_code ec;
    const std::filesystem::path tmp = temporary_for(path);
    {
        std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
        if (!out) throw WorkError(path + ": cannot open for writing");
        out.write(content.data(), static_cast<std::streamsize>(content.size()));
        out.flush();
        if (!out) {
            std::filesystem::remove(tmp, ec);
            throw WorkError(path + ": write failed");
        }
    }
    replace_with(tmp, path);
}

StreamingOutput::StreamingOutput(const std::string& path) : path_(path) {
    if (path == "-") return;
    tmp_ = temporary_for(path);
    file_ = std::make_unique<std::ofstream>(tmp_, std::ios::binary | std::ios::trunc);
    if (!*file_) throw WorkError(path + ": cannot open for writing");
}

StreamingOutput::~StreamingOutput() {
    if (!file_ || committed_) return;
    file_->close();
    std::error_code ec;
    std::filesystem::remove(tmp_, ec);
}

void StreamingOutput::write(std::string_view text) {
    if (!file_) {
        std::cout.write(text.data(), static_cast<std::streamsize>(text.size()));
        return;
    }
    file_->write(text.data(), static_cast<std::streamsize>(text.size()));
}

void StreamingOutput::commit() {
    if (!file_) {
        std::cout.flush();
        return;
    }
    file_->flush();
    const bool ok = static_cast<bool>(*file_);
    file_->close();
    if (!ok) throw WorkError(path_ + ": write failed");  // the destructor removes the temporary
    replace_with(tmp_, path_);
    committed_ = true;
}

std::string extension_of(const std::string& path) {
    std::string ext = std::filesystem::path(path).extension().string();
    if (!ext.empty() && ext.front() == '.') ext.erase(0, 1);
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    return ext;
}

ProgressBar::ProgressBar(std::string label, bool enabled)
    : label_(std::move(label)), enabled_(enabled && ::isatty(STDERR_FILENO) != 0), started_(now_s()) {}

void ProgressBar::update(double fraction, std::string_view detail) {
    if (!enabled_ || finished_) return;
    const double now = now_s();
    if (now - last_draw_ < 0.1 && fraction < 1.0) return;
    last_draw_ = now;
    fraction = std::clamp(fraction, 0.0, 1.0);
    constexpr int width = 30;
    const int filled = static_cast<int>(fraction * width);
    std::string bar(static_cast<std::size_t>(filled), '#');
    bar.append(static_cast<std::size_t>(width - filled), '.');
    const double elapsed = now - started_;
    const double eta = fraction > 1e-6 ? elapsed * (1.0 - fraction) / fraction : 0.0;
    std::fprintf(stderr, "\r%s [%s] %3.0f%% ETA %.0f s %.*s\033[K", label_.c_str(), bar.c_str(), fraction * 100.0, eta,
                 static_cast<int>(detail.size()), detail.data());
    std::fflush(stderr);
}

void ProgressBar::finish() {
    if (!enabled_ || finished_) return;
    update(1.0);
    finished_ = true;
    std::fputc('\n', stderr);
}

ProgressBar::~ProgressBar() { finish(); }

}  // namespace ductus::cli
