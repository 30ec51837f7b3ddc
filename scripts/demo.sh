#!/usr/bin/env bash
# The main job: a real drawing (a TEMPT1 graffiti tag, EyeWriter GML) is reconstructed as a ΣΛ plan,
# compiled for the grbl-servo plotter, and streamed over a real pseudo-terminal to the built-in
# simulated GRBL (`ductus sim serve grbl`). Timing log, planned and executed SVGs and a summary land in out/.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/setup.sh

DUCTUS=./build/tools/ductus
DRAWING=data/reference/gml/temptTag-2010_6_7_14_52_1.gml
MACHINE=grbl-servo
OUT=out
mkdir -p "$OUT"
rm -f "$OUT/grbl.pty"

echo "== plan: $DRAWING"
$DUCTUS reconstruct "$DRAWING" -o "$OUT/tag.plan.json" --svg "$OUT/tag.reconstruction.svg"
$DUCTUS render "$OUT/tag.plan.json" -o "$OUT/tag.plan.svg"

echo "== compile for $MACHINE"
$DUCTUS compile "$OUT/tag.plan.json" --machine "$MACHINE" --format gcode -o "$OUT/tag.gcode" \
  --report "$OUT/tag.compile.json" --svg "$OUT/tag.planned.svg"

echo "== stream to the simulated GRBL over a pty (real time)"
# $10=3: status reports with buffer data (Bf:), so that the plot can report the planner's occupancy.
$DUCTUS sim serve grbl --machine "$MACHINE" --speed 1 --setting 10=3 --link "$OUT/grbl.pty" --log "$OUT/tag.timing.csv" --json \
  > "$OUT/sim-serve.json" &
SERVER=$!
stop_server() { kill -TERM "$SERVER" 2>/dev/null || true; wait "$SERVER" 2>/dev/null || true; }
trap stop_server EXIT
for _ in $(seq 1 100); do [ -e "$OUT/grbl.pty" ] && break; sleep 0.1; done
[ -e "$OUT/grbl.pty" ] || { echo "demo: the simulator did not come up" >&2; exit 1; }
$DUCTUS plot "$OUT/tag.gcode" --machine "$MACHINE" --port "$OUT/grbl.pty" --journal "$OUT/tag.journal" \
  --no-progress --json > "$OUT/tag.plot.json"
stop_server
trap - EXIT

echo "== dry run in virtual time: planned versus executed"
$DUCTUS sim run "$OUT/tag.gcode" --machine "$MACHINE" --svg "$OUT/tag.executed.svg" --report "$OUT/tag.sim.json" \
  --log "$OUT/tag.sim-timing.csv" > /dev/null

echo
echo "== summary"
echo "plot (pty, real time): $(cat "$OUT/tag.plot.json")"
echo "compile report:        $(tr -d '\n ' < "$OUT/tag.compile.json" | cut -c1-300)"
echo "dry-run fidelity:      $(tr -d '\n ' < "$OUT/tag.sim.json" | cut -c1-300)"
echo "files: $(cd "$OUT" && ls | tr '\n' ' ')"
