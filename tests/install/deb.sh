#!/bin/sh
# The Debian package (issue 23): cpack builds it from BUILD, its Depends come from dpkg-shlibdeps,
# `dpkg -x` unpacks it into a scratch root outside the source tree, and the unpacked binary runs
# --version, machines, compile and sim run there on its own data; without that data it says so
# rather than reading the source tree. Usage: deb.sh BUILD WORK
set -eu
build=$(cd "$1" && pwd) work=$2
fail() { echo "deb: $*" >&2; exit 1; }
rm -rf "$work"
mkdir -p "$work"
start=$(date +%s)
timeout 400 cpack -G DEB --config "$build/CPackConfig.cmake" -B "$work/packages" >"$work/cpack.log" 2>&1 ||
  { cat "$work/cpack.log"; fail "cpack failed"; }
deb=$(ls "$work"/packages/ductus_*.deb)
dev=$(ls "$work"/packages/libductus-dev_*.deb)
echo "packages in $(($(date +%s) - start)) s: $(du -h "$deb" | cut -f1) $(basename "$deb"), $(du -h "$dev" | cut -f1) $(basename "$dev")"
depends=$(dpkg-deb -f "$deb" Depends)
echo "Depends: $depends"
for lib in libc6 libstdc++6 libserialport0 libusb-1.0-0 libevdev2; do
  echo "$depends" | grep -q "$lib" || fail "Depends lacks $lib: $depends"
done
contents=$(dpkg-deb -c "$deb")  # whole listings: grep -q on the pipe would cut dpkg-deb short
for f in ./usr/bin/ductus ./usr/lib/udev/rules.d/70-ductus.rules ./usr/share/man/man1/ductus.1 \
         ./usr/share/man/man1/ductus-sim-run.1 ./usr/share/bash-completion/completions/ductus \
         ./usr/share/ductus/examples/loops.plan.json; do
  echo "$contents" | grep -q " $f\$" || fail "the package lacks $f"
done
dev_contents=$(dpkg-deb -c "$dev")
echo "$dev_contents" | grep -q ' ./usr/lib/cmake/ductus/ductusConfig.cmake$' || fail "libductus-dev lacks the CMake package"

# Unpack outside the source tree and run from there.
root=$(mktemp -d)
trap 'rm -rf "$root"' EXIT
dpkg -x "$deb" "$root/fs"
bin=$root/fs/usr/bin/ductus
cd "$root"
unset DUCTUS_DATA_DIR
timeout 30 "$bin" --version | tee version.txt
grep -qx "data: $root/fs/usr/share/ductus (installed)" version.txt || fail "--version does not name the unpacked data"
timeout 30 "$bin" machines | tee machines.txt
grep -q '^axidraw ' machines.txt && grep -q '^grbl-servo ' machines.txt || fail "machines"
timeout 120 "$bin" compile "$root/fs/usr/share/ductus/examples/loops.plan.json" --machine grbl-servo -o loops.gcode --no-progress
timeout 120 "$bin" sim run loops.gcode --machine grbl-servo --json --no-progress >sim.json
cat sim.json
grep -q '"duration_ratio"' sim.json || fail "sim run printed no fidelity report"
grep -q '"errors":0' sim.json || fail "sim run had errors"
# No installed data: the binary says where it expected it, and does not fall back on the sources.
mv "$root/fs/usr/share/ductus" "$root/fs/usr/share/ductus.away"
timeout 30 "$bin" --version | tee version.txt
grep -qx "data: missing: expected $root/fs/usr/share/ductus (reinstall ductus, or set DUCTUS_DATA_DIR)" version.txt ||
  fail "without its data the unpacked binary did not say so"
echo "deb: ok"
