// Fuzz target: the studio's JSON API (tools/ductus/studio/studio_api.cpp) as the HTTP server calls it.
// The first byte picks the request (every POST endpoint but /api/plot/*, which starts a plotting
// thread, plus GETs of pages and paths), the rest is the body. The API must answer every request
// with a reply (4xx for bad ones): a 500 (an unexpected exception inside) is a finding. No style model is
// loaded, so /api/stylise stops at its field checks.
#include <array>
#include <cstdio>
#include <string>
#include <string_view>

#include "ductus/motion/machine.hpp"
#include "fuzz_support.hpp"
#include "studio/studio_api.hpp"
#include "studio/studio_assets.hpp"

namespace ductus::cli {
// The page's files are generated into the ductus build; the API only looks them up.
std::span<const StudioAsset> studio_assets() {
    static const std::array<StudioAsset, 1> assets{{{"/index.html", "text/html", "<!doctype html>"}}};
    return assets;
}
}  // namespace ductus::cli

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    using namespace ductus;
    static const motion::MachineProfile machine = motion::load_machine("grbl-servo");
    if (size == 0) return 0;
    static constexpr std::array<std::pair<std::string_view, std::string_view>, 10> requests{{
        {"POST", "/api/trajectory"}, {"POST", "/api/stylise"}, {"POST", "/api/compile"}, {"POST", "/api/load"},
        {"POST", "/api/export/plan"}, {"POST", "/api/export/svg"}, {"GET", "/api/config"}, {"GET", "/"},
        {"GET", "/api/plot/status"}, {"PUT", "/api/trajectory"}}};
    const auto& [method, path] = requests[data[0] % requests.size()];
    cli::StudioConfig config;
    config.machine = machine;
    cli::StudioApi api(std::move(config));
    const cli::StudioReply r = api.handle(method, path, fuzz::as_text(data + 1, size - 1));
    // 500 is the API's "unexpected exception" reply: something in our code threw what it should not.
    if (r.status == 500 || r.status < 200 || r.status > 599) {
        std::fprintf(stderr, "status %d: %s\n", r.status, r.body.c_str());
        __builtin_trap();
    }
    api.shutdown();
    return 0;
}
