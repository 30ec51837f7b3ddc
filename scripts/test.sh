#!/usr/bin/env bash
# The whole test suite: set-up, build, then every test under ctest. The studio's real-browser test
# also needs Debian's chromium and playwright-core from npm (tests/browser); they are installed here
# when possible (DUCTUS_SKIP_BROWSER=1 skips that), and the test is registered only when present.
# Then clang-tidy's default checks over every source (scripts/tidy.sh; DUCTUS_SKIP_TIDY=1 skips it),
# and the suite runs again under ASan + UBSan (scripts/sanitize.sh; DUCTUS_SKIP_SANITIZE=1 skips it).
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/setup.sh
if [ "${DUCTUS_SKIP_BROWSER:-0}" != "1" ]; then
  browser_packages=()
  dpkg-query -W -f='${Status}' chromium 2>/dev/null | grep -q "install ok installed" || browser_packages+=(chromium)
  command -v node >/dev/null 2>&1 || browser_packages+=(nodejs npm)
  if [ ${#browser_packages[@]} -gt 0 ]; then
    SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO="sudo"
    export DEBIAN_FRONTEND=noninteractive
    { timeout 600 $SUDO apt-get install -y -q --no-install-recommends "${browser_packages[@]}" ||
      { timeout 300 $SUDO apt-get update -q && timeout 600 $SUDO apt-get install -y -q --no-install-recommends "${browser_packages[@]}"; }; } \
      >/dev/null 2>&1 || echo "test.sh: could not install ${browser_packages[*]}; the browser test will be skipped" >&2
  fi
  if command -v npm >/dev/null 2>&1 && [ ! -d tests/browser/node_modules/playwright-core ]; then
    (cd tests/browser && timeout 300 npm ci --no-audit --no-fund >/dev/null 2>&1) ||
      echo "test.sh: npm ci failed in tests/browser; the browser test will be skipped" >&2
  fi
  cmake -S . -B "${BUILD_DIR:-build}" >/dev/null  # registers the browser test once its tools are present
fi
ctest --test-dir "${BUILD_DIR:-build}" --output-on-failure -j "$(nproc)" --timeout 600
echo "test.sh: build and tests took ${SECONDS} s"
if [ "${DUCTUS_SKIP_TIDY:-0}" != "1" ]; then
  started=$SECONDS
  BUILD_DIR="${BUILD_DIR:-build}" ./scripts/tidy.sh
  echo "test.sh: clang-tidy took $((SECONDS - started)) s"
fi
# Last pass: the suite under ASan + UBSan in build-sanitize/ (scripts/sanitize.sh).
if [ "${DUCTUS_SKIP_SANITIZE:-0}" != "1" ]; then
  started=$SECONDS
  ./scripts/sanitize.sh
  echo "test.sh: the sanitizer pass took $((SECONDS - started)) s (total ${SECONDS} s)"
fi
