#!/usr/bin/env bash
# The map page in a real browser: build spillsense, make a short simulated run, start
# `spillsense serve`, open the page in headless Chromium through ChromeDriver
# (Selenium) and check it (tests/browser/check.py). Installs nothing: it expects
# Debian's chromium and chromium-driver (/usr/bin/chromium, /usr/bin/chromedriver) and
# Python's selenium. Without them it skips with a notice, unless
# BROWSER_TEST_REQUIRED is set (CI's stage 2), when it fails.
#
#   tests/browser/run.sh                    # a 20 s run of the paper scenario
#   SCENARIO=scenarios/paper.toml T_END=300 SCREENSHOT=docs/serve-paper.png tests/browser/run.sh
#                                           # the README's screenshot, full paper run
#
# The screenshot goes to $SCREENSHOT (default: target/browser-test/serve.png).
set -euo pipefail
cd "$(dirname "$0")/../.."
root=$PWD
skip() {
  if [ -n "${BROWSER_TEST_REQUIRED:-}" ]; then
    echo "browser test FAILED: $1 (BROWSER_TEST_REQUIRED is set)" >&2
    exit 1
  fi
  echo "browser test SKIPPED: $1 (apt-get install chromium chromium-driver; pip install selenium)"
  exit 0
}
[ -x /usr/bin/chromium ] || skip "/usr/bin/chromium is missing"
[ -x /usr/bin/chromedriver ] || skip "/usr/bin/chromedriver is missing"
python3 -c 'import selenium' 2>/dev/null || skip "python3 selenium is missing"

scenario=${SCENARIO:-scenarios/paper.toml}
t_end=${T_END:-20}
strategy=${STRATEGY:-adaptive}
out=${BROWSER_TEST_DIR:-$root/target/browser-test}
shot=${SCREENSHOT:-$out/serve.png}
case "$shot" in /*) ;; *) shot=$root/$shot ;; esac
mkdir -p "$out"
work=$(mktemp -d "$out/run.XXXXXX")
server=
cleanup() {
  if [ -n "$server" ]; then kill "$server" 2>/dev/null || true; wait "$server" 2>/dev/null || true; fi
  rm -rf "$work"
}
trap cleanup EXIT

# The test profile (opt-level 2) is what `cargo test` builds anyway.
cargo build --quiet --profile test --bin spillsense
bin=$root/target/debug/spillsense

# The scenario with a shorter final time (and snapshots inside it).
sed -e "s/^t_end = .*/t_end = $t_end/" \
    -e "s/^snapshot_times = .*/snapshot_times = [0.0, $t_end]/" "$scenario" >"$work/scenario.toml"
n_uavs=$(grep -c '^\[\[uavs\]\]' "$work/scenario.toml")
echo "== run: $scenario to t = $t_end s, strategy $strategy, N = $n_uavs UAVs"
"$bin" --quiet run "$work/scenario.toml" --strategy "$strategy" --out "$work/run" >"$work/run.log"

"$bin" serve "$work/run" --addr 127.0.0.1:0 >"$work/serve.log" 2>&1 &
server=$!
url=
for _ in $(seq 100); do
  url=$(sed -n 's/^serving .* on \(http:[^ ]*\)$/\1/p' "$work/serve.log")
  [ -n "$url" ] && break
  kill -0 "$server" 2>/dev/null || { cat "$work/serve.log" >&2; echo "browser test FAILED: serve exited" >&2; exit 1; }
  sleep 0.1
done
[ -n "$url" ] || { echo "browser test FAILED: serve did not print its address" >&2; exit 1; }
echo "== serve: $url"
python3 tests/browser/check.py "$url" "$work/run" "$n_uavs" "$shot"
