#!/bin/bash
# Do two builds write the same files? Both run, into their own folders:
#   1. `compare scenarios/paper.toml` (every strategy, Figs 2-6, summary.json);
#   2. `replay` of one live flight of scenarios/live/paper.toml (60 s, 12 replans),
#      flown once by the first build against its own `fly-sim --speed 10`;
#   3. a sweep of the paper scenario, 2 seeds of random_cost and lawnmower.
# Then every file is compared byte for byte, except the wall-clock figures (how long a
# plan or a run took), which no two runs share: the columns `plan_seconds` and
# `cost_seconds` of the CSV files, the keys `wall_seconds` and `plan_seconds_*` of
# summary.json, and timing.csv. Those are compared with the wall-clock values blanked.
# Prints each file that differs and exits 1 if any does.
# With SAME_OUTPUT_ADDED=1, a column of a CSV file or a key of a JSON or TOML file that only the
# new build writes is listed, not counted as a difference: the rest of the file (the
# old build's columns, in its order, and its keys) must still be identical.
# Usage: [SAME_OUTPUT_ADDED=1] scripts/same-output.sh OLD_BINARY NEW_BINARY [WORK_DIR]
set -euo pipefail
old=$(realpath "$1")
new=$(realpath "$2")
work=${3:-$(mktemp -d)}
here=$(cd "$(dirname "$0")/.." && pwd)
cd "$here"
mkdir -p "$work"

# The live flight, recorded once by the old build.
copy="$here/scenarios/live/.same-output.toml"
sed -e "s/^t_end = .*/t_end = 60.0/" -e "s/^snapshot_times = .*/snapshot_times = [0.0, 60.0]/" \
  scenarios/live/paper.toml > "$copy"
trap 'rm -f "$copy"' EXIT
"$old" live "$copy" --out "$work/flight" > "$work/flight.txt" 2>&1 &
live_pid=$!
"$here/scripts/wait-for-live.sh" "$copy"
"$old" fly-sim "$copy" --speed 10 > "$work/fly-sim.txt" 2>&1 || true
wait "$live_pid"

for side in old new; do
  bin=${!side}
  mkdir -p "$work/$side"
  "$bin" compare scenarios/paper.toml --out "$work/$side/compare" > "$work/$side/compare.txt"
  "$bin" replay "$work/flight/log.jsonl" --out "$work/$side/replay" > "$work/$side/replay.txt"
  "$bin" sweep scenarios/paper.toml --seeds 2 --strategies random_cost,lawnmower \
    --out "$work/$side/sweep" > "$work/$side/sweep.txt"
done

python3 - "$work/old" "$work/new" "${SAME_OUTPUT_ADDED:-0}" <<'EOF'
import csv, io, json, pathlib, sys, tomllib
old, new = map(pathlib.Path, sys.argv[1:3])
allow_added = sys.argv[3] == "1"
WALL_COLS = {"plan_seconds", "cost_seconds", "wall_seconds", "plan_seconds_mean", "plan_seconds_max"}
added = {}
def masked(p, like=None):
    """The file without wall-clock figures; with `like` (the old build's file) and
    SAME_OUTPUT_ADDED=1, also without what only this one writes, in the old order."""
    b = p.read_bytes()
    if p.suffix == ".csv":
        rows = list(csv.reader(io.StringIO(b.decode())))
        if rows:
            header = rows[0]
            if like is not None and allow_added:
                ref = next(csv.reader(io.StringIO(like.read_bytes().decode())), [])
                extra = [h for h in header if h not in ref]
                if extra:
                    added[str(p.relative_to(new))] = extra
                order = [header.index(h) for h in ref if h in header]
            else:
                order = range(len(header))
            keep = [i for i in order if header[i] not in WALL_COLS]
            b = "\n".join(",".join(r[i] for i in keep if i < len(r)) for r in rows).encode()
    elif p.suffix in (".json", ".toml"):
        load = json.loads if p.suffix == ".json" else (lambda b: tomllib.loads(b.decode()))
        ref = load(like.read_bytes()) if like is not None and allow_added else None
        def strip(v, r, path):
            if isinstance(v, dict):
                if isinstance(r, dict):
                    extra = [k for k in v if k not in r]
                    if extra:
                        added.setdefault(str(p.relative_to(new)), []).extend(path + k for k in extra)
                    return {k: strip(x, r[k], path + k + ".") for k, x in v.items()
                            if k in r and k not in WALL_COLS}
                return {k: strip(x, None, path) for k, x in v.items() if k not in WALL_COLS}
            if isinstance(v, list):
                rs = r if isinstance(r, list) and len(r) == len(v) else [None] * len(v)
                return [strip(x, y, path) for x, y in zip(v, rs)]
            return v
        try:
            b = json.dumps(strip(load(b), ref, ""), sort_keys=True).encode()
        except ValueError:
            pass
    return b
files = sorted(p.relative_to(old) for p in old.rglob("*") if p.is_file() and p.suffix != ".txt")
bad, exact = [], 0
for f in files:
    q = new / f
    if not q.exists():
        bad.append(f"{f}: missing from the new build's outputs")
    elif (old / f).read_bytes() == q.read_bytes():
        exact += 1
    elif masked(old / f, old / f) != masked(q, old / f):
        bad.append(f"{f}: differs")
extra = sorted(p.relative_to(new) for p in new.rglob("*") if p.is_file() and p.suffix != ".txt"
               and not (old / p.relative_to(new)).exists())
bad += [f"{f}: only in the new build's outputs" for f in extra]
print(f"{len(files)} files: {exact} byte-identical, {len(files) - exact - len(bad) + len(extra)} identical "
      f"apart from wall-clock figures, {len(bad)} different")
for b in bad:
    print("  " + b)
for f, cols in sorted(added.items()):
    shown = ", ".join(sorted(set(cols))[:12]) + (" …" if len(set(cols)) > 12 else "")
    print(f"  {f}: only the new build writes {shown}")
sys.exit(1 if bad else 0)
EOF
