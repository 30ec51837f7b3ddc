#!/usr/bin/env bash
# The test suite again under AddressSanitizer + UndefinedBehaviorSanitizer (issue 11), in a second
# build directory (${SANITIZE_BUILD_DIR:-build-sanitize}): -DDUCTUS_SANITIZE=ON at -O1. UB aborts
# (-fno-sanitize-recover), leaks fail. Every test runs but the browser test (a real Chromium driving
# the studio; the studio API itself runs here through tests/tools). The ML training tests (ctest
# label "training": Catch tags [train], [slow], [oneshot]) are left to the normal pass by default:
# their statistical thresholds are tuned on the Release build's arithmetic, and the -O1 sanitizer
# build trains to slightly different models (the VTP statistics test missed one tolerance here).
# The emulated-firmware tests (label "avr") are left out too: simavr must keep up with real time
# at 115200 baud and a 50 Hz servo frame, which an instrumented host and harness do not promise.
# SANITIZE_CTEST_ARGS="" runs them all.
# DUCTUS_SKIP_SANITIZE=1 skips this pass in scripts/test.sh.
set -euo pipefail
cd "$(dirname "$0")/.."
dir=${SANITIZE_BUILD_DIR:-build-sanitize}
cmake -S . -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=None -DDUCTUS_SANITIZE=ON \
  -DCMAKE_CXX_FLAGS="-O1 -g1" -DCMAKE_C_FLAGS="-O1 -g1" >/dev/null
cmake --build "$dir" -j "$(nproc)"
# verify_asan_link_order=0: umockdev-run LD_PRELOADs its library ahead of the ASan runtime.
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:strict_string_checks=1:check_initialization_order=1:verify_asan_link_order=0}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
ctest --test-dir "$dir" --output-on-failure -j "$(nproc)" --timeout 900 -E "^browser:" ${SANITIZE_CTEST_ARGS--LE training|avr}
