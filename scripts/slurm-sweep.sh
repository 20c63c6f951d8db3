#!/usr/bin/env bash
# Run `spillsense sweep` on a Slurm cluster: one job-array task per shard, then a
# dependent job that merges the shards into exactly the output of an unsharded sweep.
#
#   scripts/slurm-sweep.sh SCENARIO --seeds N --shards K --out DIR [sweep flags…]
#
# Task i (0 ≤ i < K) runs
#   spillsense --quiet sweep SCENARIO --seeds N --shard $((i+1))/K --out DIR/shard-i [flags]
# and, once every task has succeeded (afterok), one job runs
#   spillsense --quiet sweep-merge DIR/shard-0 … DIR/shard-(K-1) --out DIR
# Prints `array_job=ID` and `merge_job=ID`. Batch scripts and logs go to DIR/slurm/.
#
# Environment:
#   SPILLSENSE   the binary (default: `spillsense` on PATH, else target/release/spillsense
#                of this repository); it must be reachable from the compute nodes, as
#                must SCENARIO and DIR (absolute paths are passed to the jobs).
#   SBATCH_OPTS  extra sbatch options for both jobs, split on spaces, e.g.
#                "--partition=short --time=02:00:00 --cpus-per-task=8". sbatch's own
#                input variables (SBATCH_PARTITION, SBATCH_TIMELIMIT, …) work as well.
# A task uses SLURM_CPUS_PER_TASK threads (RAYON_NUM_THREADS) when that is set.
set -euo pipefail

usage() {
  sed -n '2,/^set -euo/p' "$0" | sed '$d; s/^# \{0,1\}//' >&2
  exit 2
}
die() {
  echo "slurm-sweep: $*" >&2
  exit 2
}
abspath() {
  case "$1" in
    /*) printf '%s\n' "$1" ;;
    *) printf '%s/%s\n' "$PWD" "$1" ;;
  esac
}

scenario="" seeds="" shards="" out=""
flags=()
while [ $# -gt 0 ]; do
  case "$1" in
    -h | --help) usage ;;
    --seeds) [ $# -ge 2 ] || die "--seeds needs a value"; seeds=$2; shift 2 ;;
    --seeds=*) seeds=${1#*=}; shift ;;
    --shards) [ $# -ge 2 ] || die "--shards needs a value"; shards=$2; shift 2 ;;
    --shards=*) shards=${1#*=}; shift ;;
    --out) [ $# -ge 2 ] || die "--out needs a value"; out=$2; shift 2 ;;
    --out=*) out=${1#*=}; shift ;;
    --shard | --shard=*) die "--shard is set per task; give --shards K" ;;
    -*)
      # A sweep flag, with its value unless the next word is another flag.
      flags+=("$1")
      if [ $# -ge 2 ] && [[ $1 != *=* ]] && [[ $2 != -* || $2 =~ ^-[0-9.] ]]; then
        flags+=("$2")
        shift
      fi
      shift
      ;;
    *)
      [ -z "$scenario" ] || die "one SCENARIO only (got \`$scenario\` and \`$1\`)"
      scenario=$1
      shift
      ;;
  esac
done
[ -n "$scenario" ] && [ -n "$seeds" ] && [ -n "$shards" ] && [ -n "$out" ] || usage
[[ $seeds =~ ^[1-9][0-9]*$ ]] || die "--seeds must be a positive integer, got \`$seeds\`"
[[ $shards =~ ^[1-9][0-9]*$ ]] || die "--shards must be a positive integer, got \`$shards\`"
[ -f "$scenario" ] || die "no scenario file \`$scenario\`"
command -v sbatch >/dev/null 2>&1 || die "sbatch not found: this needs a Slurm cluster"

repo=$(cd "$(dirname "$0")/.." && pwd)
if [ -n "${SPILLSENSE:-}" ]; then
  bin=$SPILLSENSE
elif command -v spillsense >/dev/null 2>&1; then
  bin=$(command -v spillsense)
else
  bin=$repo/target/release/spillsense
fi
case "$bin" in */*) bin=$(abspath "$bin") ;; *) bin=$(command -v "$bin" || true) ;; esac
[ -n "$bin" ] && [ -x "$bin" ] || die "no spillsense binary (build it with \`cargo build --release\` or set SPILLSENSE)"

scenario=$(abspath "$scenario")
out=$(abspath "$out")
mkdir -p "$out/slurm"

# The jobs' scripts, with every argument quoted as given.
q() { printf ' %q' "$@"; }
threads='if [ -n "${SLURM_CPUS_PER_TASK:-}" ]; then export RAYON_NUM_THREADS=$SLURM_CPUS_PER_TASK; fi'
{
  echo '#!/usr/bin/env bash'
  echo 'set -euo pipefail'
  echo "$threads"
  echo 'i=$SLURM_ARRAY_TASK_ID'
  echo "exec$(q "$bin" --quiet sweep "$scenario" --seeds "$seeds") --shard \$((i + 1))/$shards --out$(q "$out")/shard-\$i$(q ${flags[@]+"${flags[@]}"})"
} >"$out/slurm/shard.sh"
shard_dirs=()
for ((i = 0; i < shards; i++)); do shard_dirs+=("$out/shard-$i"); done
{
  echo '#!/usr/bin/env bash'
  echo 'set -euo pipefail'
  echo "$threads"
  echo "exec$(q "$bin" --quiet sweep-merge "${shard_dirs[@]}" --out "$out")"
} >"$out/slurm/merge.sh"

# shellcheck disable=SC2206 # SBATCH_OPTS is split on spaces on purpose
extra=(${SBATCH_OPTS:-})
name=spillsense-$(basename "$scenario" .toml)
array=$(sbatch --parsable ${extra[@]+"${extra[@]}"} --job-name="$name" --array=0-$((shards - 1)) \
  --output="$out/slurm/shard-%a.log" "$out/slurm/shard.sh")
array=${array%%;*}
[[ $array =~ ^[0-9]+$ ]] || die "sbatch returned \`$array\`, not a job id"
merge=$(sbatch --parsable ${extra[@]+"${extra[@]}"} --job-name="$name-merge" \
  --dependency=afterok:"$array" --kill-on-invalid-dep=yes \
  --output="$out/slurm/merge.log" "$out/slurm/merge.sh")
merge=${merge%%;*}
[[ $merge =~ ^[0-9]+$ ]] || die "sbatch returned \`$merge\`, not a job id"

echo "array_job=$array"
echo "merge_job=$merge"
echo "slurm-sweep: $shards shard tasks write $out/shard-0 … $out/shard-$((shards - 1)); job $merge merges them into $out once all succeed" >&2
