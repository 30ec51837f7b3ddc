#!/bin/sh
# ctest fixture: `cmake --install BUILD --prefix PREFIX` into a fresh scratch prefix (issue 23).
set -eu
build=$1 prefix=$2
rm -rf "$prefix"
mkdir -p "$(dirname "$prefix")"
timeout 120 cmake --install "$build" --prefix "$prefix" >"$prefix.log" 2>&1 || { cat "$prefix.log"; exit 1; }
echo "installed into $prefix: $(find "$prefix" -type f | wc -l) files, $(du -sh "$prefix" | cut -f1)"
