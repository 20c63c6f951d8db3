#!/bin/bash
# Wait (up to 60 s) until `spillsense live` has bound the first UDP port of SCENARIO's
# `udpin:` connections, so that a fly-sim started next is heard from its first message:
# /proc/net/udp lists every bound socket's local address as ip:PORT in hex.
# Usage: scripts/wait-for-live.sh SCENARIO
set -euo pipefail
port=$(grep -m1 -o 'udpin:[0-9.]*:[0-9]*' "$1" | sed 's/.*://')
hex=$(printf ':%04X ' "$port")
for _ in $(seq 600); do grep -q "$hex" /proc/net/udp && exit 0; sleep 0.1; done
echo "wait-for-live: nothing bound UDP port $port within 60 s" >&2
exit 1
