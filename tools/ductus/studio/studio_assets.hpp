#pragma once
// The studio's page (tools/studio/web/*), compiled into the binary by tools/studio/embed.cmake so
// the studio needs no files beside it and no network at run time.
#include <span>
#include <string_view>

namespace ductus::cli {

struct StudioAsset {
    std::string_view path;          ///< "/index.html", "/studio.js", …
    std::string_view content_type;
    std::string_view body;
};

std::span<const StudioAsset> studio_assets();

}  // namespace ductus::cli
