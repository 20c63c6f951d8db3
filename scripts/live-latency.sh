#!/bin/bash
# Planning latency of `live` against `fly-sim` at real time (--speed 1), 60 s of vehicle
# time (12 replans), for the 2- and 4-UAV live scenarios. Prints live's summary, whose
# "planning latency" line is the figure in BENCHMARKS.md.
# Usage: scripts/live-latency.sh [BINARY]   (default target/release/spillsense)
set -euo pipefail
bin=${1:-target/release/spillsense}
tmp=$(mktemp -d)
for s in paper four_uavs; do
  sed -e 's/^t_end = 300.0/t_end = 60.0/' -e 's/^snapshot_times = .*/snapshot_times = [0.0, 60.0]/' \
    "scenarios/live/$s.toml" > "$tmp/$s.toml"
  "$bin" live "$tmp/$s.toml" --out "$tmp/$s" > "$tmp/$s.live.txt" 2>&1 &
  live_pid=$!
  sleep 0.5
  "$bin" fly-sim "$tmp/$s.toml" --speed 1 > "$tmp/$s.sim.txt" 2>&1
  wait "$live_pid"
  echo "== $s"; cat "$tmp/$s.live.txt" "$tmp/$s.sim.txt"
done
rm -rf "$tmp"
