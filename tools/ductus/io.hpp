#pragma once
// File helpers for the CLI: `-` is stdin/stdout; outputs are written atomically (temporary file,
// then rename), so a failed command never leaves a partial or corrupted file behind.
#include <filesystem>
#include <string>
#include <string_view>

namespace ductus::cli {

/// Whole file (or stdin for "-"). InputError naming the path when it cannot be read.
std::string read_input(const std::string& path);

/// Writes `content` to `path` atomically, or to stdout for "-". InputError when `path` is a folder
/// or its folder does not exist (folders are not created: a typo would silently make one).
void write_output(const std::string& path, std::string_view content);

/// Lower-case extension without the dot ("" when none).
std::string extension_of(const std::string& path);

/// Progress on stderr when it is a terminal: "label [#####.....] 42% ETA 3 s".
class ProgressBar {
public:
    explicit ProgressBar(std::string label, bool enabled = true);
    void update(double fraction, std::string_view detail = {});
    void finish();
    ~ProgressBar();
    ProgressBar(const ProgressBar&) = delete;
    ProgressBar& operator=(const ProgressBar&) = delete;

private:
    std::string label_;
    bool enabled_;
    bool finished_ = false;
    double started_;
    double last_draw_ = -1.0;
};

}  // namespace ductus::cli
