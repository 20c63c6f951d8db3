#!/bin/bash
# Planning latency of `live` against `fly-sim` at real time (--speed 1): for the paper
# grid (2, 4 and 8 UAVs) 60 s of vehicle time, 12 replans at D_t = 5 s; for the 5 km area
# (4 UAVs on one endpoint) 250 s, 10 replans at D_t = 25 s. Prints live's summary, whose
# "planning latency" line is the figure in BENCHMARKS.md.
# Usage: scripts/live-latency.sh [BINARY [SCENARIO...]]
#   (default target/release/spillsense; paper four_uavs eight_uavs large_area)
set -euo pipefail
bin=${1:-target/release/spillsense}
shift || true
scenarios=("$@")
[ ${#scenarios[@]} -gt 0 ] || scenarios=(paper four_uavs eight_uavs large_area)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
here=$(cd "$(dirname "$0")/.." && pwd)
for s in "${scenarios[@]}"; do
  t=60.0
  [ "$s" = large_area ] && t=250.0
  # The copy sits beside the original, so its relative forcing paths still resolve.
  copy="$here/scenarios/live/.latency-$s.toml"
  sed -e "s/^t_end = .*/t_end = $t/" -e "s/^snapshot_times = .*/snapshot_times = [0.0, $t]/" \
    "$here/scenarios/live/$s.toml" > "$copy"
  "$bin" live "$copy" --out "$tmp/$s" > "$tmp/$s.live.txt" 2>&1 &
  live_pid=$!
  # fly-sim starts once live listens; a vehicle's clock starts when fly-sim does.
  "$here/scripts/wait-for-live.sh" "$copy"
  "$bin" fly-sim "$copy" --speed 1 > "$tmp/$s.sim.txt" 2>&1 || true
  wait "$live_pid" || true
  rm -f "$copy"
  echo "== $s"; cat "$tmp/$s.live.txt" "$tmp/$s.sim.txt"
done
