#!/bin/bash
# `live` on the 5 km area (scenarios/live/large_area.toml, 10^4 nodes, 4 UAVs on one UDP
# endpoint) against `fly-sim --speed 2`, serving the running mission; then `run` on the
# same scenario. Prints what BENCHMARKS.md ("Live at real size") reports: live's peak
# memory and largest single write, its planning latency and replans, /api/state's
# latency while it flies, and θ̂ at the end from live and from run.
# Usage: scripts/live-large-area.sh [BINARY [SPEED]]   (default target/release/spillsense, 2)
set -euo pipefail
bin=${1:-target/release/spillsense}
speed=${2:-2}
scen=scenarios/live/large_area.toml
out=$(mktemp -d)
trap 'kill $(jobs -p) 2>/dev/null || true; rm -rf "$out"' EXIT
addr=127.0.0.1:${SERVE_PORT:-8765}

/usr/bin/time -v "$bin" live "$scen" --out "$out/live" --serve "$addr" \
  > "$out/live.txt" 2> "$out/live.time" &
live_pid=$!
# fly-sim starts once live has bound its UDP port.
"$(dirname "$0")/wait-for-live.sh" "$scen"
"$bin" fly-sim "$scen" --speed "$speed" --truth "$out/truth.csv" > "$out/sim.txt" 2>&1 &
sim_pid=$!

# /api/state every 10 s of wall time while the mission flies (the page reloads it on
# every update): curl's total time per request.
: > "$out/state_ms.txt"
while kill -0 "$sim_pid" 2>/dev/null; do
  sleep 10
  ts=$(curl -s "http://$addr/api/state?strategy=live" -o /dev/null -w '%{time_total} %{size_download}' || true)
  [ -n "$ts" ] && echo "$ts" >> "$out/state_ms.txt"
done
wait "$sim_pid" || true
# live keeps serving after the mission ends until stopped: once it has said where its
# outputs are, stop it (its child of /usr/bin/time; a script's background job ignores
# SIGINT, so SIGTERM).
for _ in $(seq 600); do grep -q 'outputs in' "$out/live.txt" 2>/dev/null && break; sleep 1; done
pkill -TERM -P "$live_pid" 2>/dev/null || true
wait "$live_pid" || true

echo "== live"; cat "$out/live.txt"
grep -E 'Maximum resident|Elapsed' "$out/live.time" || true
echo "== fly-sim"; tail -5 "$out/sim.txt"
echo "== replans (plans.csv: times of UAV 1's rows)"
awk -F, 'NR > 1 && $2 == 1 {n++; t = $1} END {print n " replans, last at t = " t " s"}' "$out/live/live/plans.csv" 2>/dev/null \
  || awk -F, 'NR > 1 && $2 == 1 {n++; t = $1} END {print n " replans, last at t = " t " s"}' "$out/live/plans.csv"
echo "== /api/state: time (ms), bytes"
awk '{printf "%.1f ms, %d bytes\n", $1 * 1000, $2}' "$out/state_ms.txt"
awk '{print $1 * 1000}' "$out/state_ms.txt" | sort -n | awk '{a[NR] = $1} END {
  if (NR) printf "median %.1f ms, worst %.1f ms over %d requests\n", a[int((NR + 1) / 2)], a[NR], NR }'

echo "== run (same scenario)"
/usr/bin/time -v "$bin" --quiet run "$scen" --strategy adaptive --out "$out/run" > "$out/run.txt" 2> "$out/run.time"
grep -E 'Maximum resident|Elapsed' "$out/run.time" || true
for f in "$out/run/adaptive/timeseries.csv" "$out"/live/live/timeseries.csv "$out"/live/timeseries.csv; do
  [ -f "$f" ] || continue
  echo "θ̂ at the end, $f:"
  python3 - "$f" <<'PY'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
last = rows[-1]
print("  t =", last["t"], " theta_hat =", [float(last[k]) for k in last if k.startswith("theta_hat_")])
PY
done
