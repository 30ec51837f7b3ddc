#!/usr/bin/env bash
# Installs what ductus needs to build and test (Debian 12, as root; idempotent: packages already
# present are not touched), then configures and builds into ${BUILD_DIR:-build}.
set -euo pipefail
cd "$(dirname "$0")/.."

PACKAGES=(
  g++ cmake ninja-build pkg-config git
  libeigen3-dev libcli11-dev nlohmann-json3-dev catch2 libpugixml-dev
  libserialport-dev libusb-1.0-0-dev libevdev-dev libcpp-httplib-dev
  dpkg-dev  # dpkg-shlibdeps: the Debian package's Depends (cmake/DuctusInstall.cmake)
  hershey-fonts-data umockdev
  gcc-avr avr-libc simavr libsimavr-dev libelf-dev
)

missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}"
  SUDO=""
  [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -q
  $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
fi

BUILD_DIR=${BUILD_DIR:-build}
BUILD_TYPE=${BUILD_TYPE:-Release}
cmake -S . -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE="$BUILD_TYPE" ${CMAKE_EXTRA_ARGS:-} >/dev/null
cmake --build "$BUILD_DIR" -j "$(nproc)"
