#pragma once
// Where ductus finds its data (example drawings, reference drawings, copies of the machine presets)
// at run time: installed next to the binary (PREFIX/bin/ductus → PREFIX/share/ductus), or the source
// tree's data/ when the binary runs from the build tree it was built in. Never the source tree from
// an installed binary, so a package cannot silently depend on a checkout (issue 23).
#include <filesystem>
#include <string>

namespace ductus::cli {

/// The data folder: $DUCTUS_DATA_DIR when set, else as above. WorkError naming the expected folder
/// when there is none (a broken install).
std::filesystem::path data_dir();

/// For `ductus --version`: the data folder, or why there is none.
std::string describe_data_dir();

/// "ductus 0.1.0 (git af35fd0)\ncommit …\ndata: …" (the git lines from configure/build time).
std::string version_text();

}  // namespace ductus::cli
