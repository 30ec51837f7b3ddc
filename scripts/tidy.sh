#!/usr/bin/env bash
# clang-tidy with its default checks (clang-analyzer-*, clang-diagnostic-*) over every source of
# the project, our headers included, using the compile database of ${BUILD_DIR:-build} (run
# scripts/setup.sh first). Installs Debian's clang-tidy when it is missing. Fails when any of our
# files gets a warning or an error; the whole report is in ${BUILD_DIR:-build}/clang-tidy.log.
# DUCTUS_SKIP_TIDY=1 skips this pass in scripts/test.sh.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
root_re=$(printf '%s' "$root" | sed 's/[][\\.*^$+?(){}|]/\\&/g')  # the path as a literal in a regex
build=${BUILD_DIR:-build}
if ! command -v run-clang-tidy >/dev/null 2>&1; then
  SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  export DEBIAN_FRONTEND=noninteractive
  echo "tidy: installing clang-tidy"
  $SUDO apt-get install -y -q --no-install-recommends clang-tidy >/dev/null ||
    { $SUDO apt-get update -q >/dev/null && $SUDO apt-get install -y -q --no-install-recommends clang-tidy >/dev/null; }
fi
[ -f "$build/compile_commands.json" ] || { echo "tidy: $build/compile_commands.json is missing: run scripts/setup.sh" >&2; exit 2; }
modules='(planner|motion|firmware_link|drivers|sim|tools|tests)'
log="$build/clang-tidy.log"
# run-clang-tidy exits 0 on warnings; the verdict comes from the report.
run-clang-tidy -j "$(nproc)" -p "$build" -quiet -header-filter="^$root_re/$modules/" \
  "^$root_re/$modules/.*\.(cpp|c)$" >"$log" 2>&1 || true
# Strip colours, keep diagnostics that point into the project.
findings=$(sed 's/\x1b\[[0-9;]*m//g' "$log" | grep -E "^$root_re/.*: (warning|error):" | sort -u || true)
files=$(grep -c "^clang-tidy" "$log" || true)
if [ "${files:-0}" -eq 0 ]; then
  echo "tidy: clang-tidy checked no file (report: $log)" >&2
  exit 1
fi
if [ -n "$findings" ]; then
  echo "$findings"
  echo "tidy: $(echo "$findings" | wc -l) finding(s) in $files files (report: $log)" >&2
  exit 1
fi
echo "tidy: $files files, no findings"
