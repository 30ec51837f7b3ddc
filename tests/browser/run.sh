#!/bin/sh
# The studio in a real browser: trains a tiny style model, starts `ductus studio` on a free loopback
# port (PID recorded, killed by PID at the end), and runs studio.test.mjs in headless Chromium.
# Usage: run.sh DUCTUS_BINARY OUT_DIR   (needs node, /usr/bin/chromium and `npm ci` done here)
set -eu
here=$(cd "$(dirname "$0")" && pwd)
ductus=${1:?usage: run.sh DUCTUS_BINARY OUT_DIR}
out=${2:?usage: run.sh DUCTUS_BINARY OUT_DIR}
data="$here/../../data/reference/handwriting/jules"
mkdir -p "$out"
if [ ! -d "$here/node_modules/playwright-core" ]; then
  (cd "$here" && timeout 300 npm ci --no-audit --no-fund)
fi
work=$(mktemp -d)
pid=""
cleanup() {
  if [ -n "$pid" ] && kill -0 "$pid" 2>/dev/null; then
    kill -TERM "$pid" 2>/dev/null || true
    i=0
    while kill -0 "$pid" 2>/dev/null && [ $i -lt 50 ]; do sleep 0.1; i=$((i + 1)); done
    kill -KILL "$pid" 2>/dev/null || true
  fi
  rm -rf "$work"
}
trap cleanup EXIT INT TERM

# A tiny style: two letters, small network, a few epochs (seconds on one core).
timeout 120 "$ductus" train dpp "$data/A.gml" "$data/N.gml" -o "$work/jules.dpp" \
  --augment 12 --layers 2 --hidden 16 --mixtures 3 --epochs 4 --seq 8 --batch 8 --seed 3 -q >/dev/null 2>"$work/train.err" || {
  cat "$work/train.err" >&2; exit 1; }

# And a tiny shape model, for generating a tag.
timeout 120 "$ductus" train vtp "$data/A.gml" "$data/N.gml" -o "$work/shapes.vtp" \
  --augment 6 --layers 1 --hidden 16 --mixtures 3 --seq 10 --epochs 2 --seed 3 -q >/dev/null 2>"$work/train.err" || {
  cat "$work/train.err" >&2; exit 1; }

"$ductus" studio --model "$work/jules.dpp" --model "$work/shapes.vtp" --prime "$data/A.gml" --machine grbl-servo --port sim:grbl \
  --sim-speed 8 --listen 127.0.0.1:0 >"$work/studio.out" 2>"$work/studio.err" &
pid=$!
echo "$pid" >"$out/studio.pid"
i=0
until grep -q "http://" "$work/studio.out" 2>/dev/null; do
  if ! kill -0 "$pid" 2>/dev/null || [ $i -ge 200 ]; then
    echo "run.sh: ductus studio did not start" >&2; cat "$work/studio.err" >&2; exit 1
  fi
  sleep 0.1; i=$((i + 1))
done
url=$(grep -o "http://[^ ]*" "$work/studio.out" | head -n 1)
echo "run.sh: studio at $url (PID $pid)"
timeout 180 node "$here/studio.test.mjs" "$url" "$out"
