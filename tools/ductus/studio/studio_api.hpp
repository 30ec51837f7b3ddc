#pragma once
// The studio's JSON API (docs/studio.md), independent of the HTTP library: one call per request,
// (method, path, body) in, (status, content type, body) out. Thread-safe: the HTTP server calls it
// from its worker threads. Every failure is a JSON reply; nothing a client sends can crash it.
#include <cstddef>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <vector>

#include "ductus/motion/machine.hpp"
#include "ductus/planner/plan.hpp"
#include "ductus/planner/rmdn_model.hpp"

namespace ductus::cli {

class PlotSession;

/// Limits on what one request may ask for.
inline constexpr std::size_t kStudioMaxBodyBytes = 4 * 1024 * 1024;
inline constexpr std::size_t kStudioMaxTargets = 10'000;
inline constexpr double kStudioMaxSamples = 200'000;
/// A drawing longer than this is refused: compiling or previewing hours of motion would hold a
/// worker for minutes (fuzz_studio_api: one stroke of dt 4·10⁴ s took 44 s of CPU).
inline constexpr double kStudioMaxSeconds = 600;

struct StudioModel {
    std::string name;  ///< as the page lists it (file name without folders)
    std::shared_ptr<rmdn::Model> model;
    std::shared_ptr<std::mutex> lock = std::make_shared<std::mutex>();  ///< prediction is not re-entrant
};

struct StudioPrime {
    std::string name;
    Plan plan;
};

struct StudioConfig {
    std::vector<StudioModel> models;
    std::vector<StudioPrime> primes;
    motion::MachineProfile machine;
    std::string port = "sim:grbl";
    double sim_speed = 1.0;  ///< simulated devices: virtual seconds per wall second (0 = as fast as possible)
};

struct StudioReply {
    int status = 200;
    std::string content_type = "application/json";
    std::string body;
};

/// A request the API refuses: 400 (or `status`) with {"error": message, "field": field}.
struct ApiError {
    int status = 400;
    std::string field;
    std::string message;
};

class StudioApi {
public:
    explicit StudioApi(StudioConfig config);
    ~StudioApi();
    StudioApi(const StudioApi&) = delete;
    StudioApi& operator=(const StudioApi&) = delete;

    /// Static files (GET /, /studio.js, /studio.css) and the API under /api/.
    StudioReply handle(std::string_view method, std::string_view path, std::string_view body);

    /// Stops a running plot safely (pen up, park) and waits for it; for shutdown.
    void shutdown();

    [[nodiscard]] const StudioConfig& config() const { return config_; }

private:
    StudioReply dispatch(std::string_view method, std::string_view path, std::string_view body);

    StudioConfig config_;
    std::unique_ptr<PlotSession> plot_;
};

/// {"error": message, "field": field} with the given status.
StudioReply error_reply(const ApiError& e);

}  // namespace ductus::cli
