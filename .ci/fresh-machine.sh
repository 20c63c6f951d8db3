#!/usr/bin/env bash
# Run the README's Quick start with the system build tools out of reach, as on a fresh
# machine that has only a Rust toolchain (and the C linker rustc needs).
#
#   .ci/fresh-machine.sh            # both Quick start commands from a clean target dir,
#                                   # each timed; then checks the binary's shared libraries
#   .ci/fresh-machine.sh CMD [ARG…] # one command in the same environment
#
# The environment: PATH is a folder of failing shims for cmake, pkg-config, clang,
# llvm-config, nc-config, … followed by the toolchain's folder and /usr/bin:/bin;
# PKG_CONFIG=false, CMAKE=false, LIBCLANG_PATH points nowhere. A shim that is called
# logs its name, and the run fails if any was called, even when the build survived it.
# KEEP_TARGET=1 keeps the clean target dir (its path is printed).
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
cd "$repo"

tmp=$(mktemp -d "${TMPDIR:-/tmp}/spillsense-fresh.XXXXXX")
cleanup() {
  if [ "${KEEP_TARGET:-0}" = 1 ]; then
    echo "fresh-machine: kept $tmp" >&2
  else
    rm -rf "$tmp"
  fi
}
trap cleanup EXIT

shims=$tmp/shims
mkdir -p "$shims"
for tool in cmake cmake3 ctest pkg-config pkgconf x86_64-linux-gnu-pkg-config \
  clang clang++ clang-cpp llvm-config nc-config nf-config h5cc freetype-config; do
  printf '#!/bin/sh\necho "%s $*" >>"%s"\necho "fresh-machine: %s is not installed on a fresh machine" >&2\nexit 127\n' \
    "$tool" "$tmp/shim-calls.log" "$tool" >"$shims/$tool"
  chmod +x "$shims/$tool"
done

cargo_bin=$(dirname "$(command -v cargo)")
rustc_bin=$(dirname "$(command -v rustc)")
fresh_env=(
  env -u PKG_CONFIG_PATH -u NETCDF_DIR -u HDF5_DIR -u BINDGEN_EXTRA_CLANG_ARGS
  "PATH=$shims:$cargo_bin:$rustc_bin:/usr/bin:/bin"
  PKG_CONFIG=false
  CMAKE=false
  LIBCLANG_PATH=/nonexistent
)
for tool in cmake pkg-config clang; do
  found=$("${fresh_env[@]}" sh -c "command -v $tool")
  [ "$found" = "$shims/$tool" ] || { echo "fresh-machine: $tool resolves to $found" >&2; exit 1; }
done

no_shim_called() {
  if [ -s "$tmp/shim-calls.log" ]; then
    echo "fresh-machine: the build called tools a fresh machine lacks:" >&2
    sort -u "$tmp/shim-calls.log" >&2
    exit 1
  fi
}

if [ $# -gt 0 ]; then
  "${fresh_env[@]}" "$@"
  no_shim_called
  exit 0
fi

export CARGO_TARGET_DIR=$tmp/target
out=$tmp/out
timed() {
  local label=$1 t
  shift
  echo "== $label: $*"
  t=$SECONDS
  "${fresh_env[@]}" CARGO_TARGET_DIR="$CARGO_TARGET_DIR" "$@"
  eval "secs_$label=$((SECONDS - t))"
  echo "== $label took $((SECONDS - t)) s"
}
# Quick start, command 1 (its first build, then the run itself), and command 2.
timed build cargo build --release
timed run cargo run --release -- --quiet compare scenarios/paper.toml --out "$out/paper"
[ -s "$out/paper/summary.json" ] || { echo "fresh-machine: no summary.json" >&2; exit 1; }
timed test cargo test
no_shim_called

# The release binary needs no shared library beyond the C runtime.
libs=$(ldd "$CARGO_TARGET_DIR/release/spillsense" | awk '{print $1}')
extra=$(grep -vE '^(linux-vdso\.so|/lib64/ld-linux|/lib/ld-linux|ld-linux|libc\.so|libm\.so|libgcc_s\.so|libpthread\.so|libdl\.so|librt\.so)' <<<"$libs" || true)
if [ -n "$extra" ]; then
  echo "fresh-machine: the binary links more than the C runtime:" >&2
  echo "$extra" >&2
  exit 1
fi

cores=$(nproc)
echo "fresh-machine: on $cores cores, from a clean target dir:" \
  "cargo build --release ${secs_build} s; the compare run ${secs_run} s;" \
  "cargo test ${secs_test} s (build and run); no cmake, pkg-config or clang called;" \
  "binary links only: $(tr '\n' ' ' <<<"$libs")"
