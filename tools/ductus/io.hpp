#pragma once
// File helpers for the CLI: `-` is stdin/stdout; outputs are written atomically (temporary file,
// then rename), so a failed command never leaves a partial or corrupted file behind.
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <string_view>

namespace ductus::cli {

/// Whole file (or stdin for "-"). InputError naming the path when it cannot be read.
std::string read_input(const std::string& path);

/// Writes `content` to `path` atomically, or to stdout for "-". InputError when `path` is a folder
/// or its folder does not exist (folders are not created: a typo would silently make one).
void write_output(const std::string& path, std::string_view content);

/// An output written piece by piece (e.g. a long log, without holding it), as atomically as
/// write_output: into a temporary file renamed onto `path` by commit(), removed instead when the
/// object goes away uncommitted (a failed command leaves no file). "-" writes to stdout.
class StreamingOutput {
public:
    explicit StreamingOutput(const std::string& path);
    ~StreamingOutput();
    StreamingOutput(const StreamingOutput&) = delete;
    StreamingOutput& operator=(const StreamingOutput&) = delete;
    void write(std::string_view text);
    void commit();

private:
    std::string path_;
    std::filesystem::path tmp_;
    std::unique_ptr<std::ofstream> file_;  ///< null for stdout
    bool committed_ = false;
};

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
