#!/bin/sh
# An external CMake project (tests/install/consumer) against an installed prefix (issue 23):
# configures with only CMAKE_PREFIX_PATH=PREFIX, builds and runs it. Usage: consumer.sh PREFIX SRC WORK
set -eu
prefix=$(cd "$1" && pwd) src=$2 work=$3
rm -rf "$work"
mkdir -p "$work"
log=$work/log
# No package registry, no ductus_DIR: the prefix is the only way to find ductus.
timeout 120 cmake -S "$src" -B "$work/build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH="$prefix" \
  -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF >"$log" 2>&1 || { cat "$log"; exit 1; }
found=$(sed -n 's/^ductus_DIR:PATH=//p' "$work/build/CMakeCache.txt")
[ "$found" = "$prefix/lib/cmake/ductus" ] || { echo "consumer: found ductus in '$found', not in $prefix" >&2; exit 1; }
timeout 300 cmake --build "$work/build" -j 2 >>"$log" 2>&1 || { cat "$log"; exit 1; }
(cd "$work" && timeout 120 ./build/consumer)
