#!/bin/bash
# The issue-13 path-tracer bound, interleaved: each round renders the kit
# scene with every photonmap binary given (pt, SPP samples, 2 threads),
# then Mitsuba (`peer.py render SCENE 0 --spp SPP`) at the same samples.
# Prints each round's render times (from `render`'s summary line; Mitsuba's
# excludes its JIT the same way) and each binary's ratio to Mitsuba: the
# machine's speed swings between minutes, so compare within rounds.
#
#   scripts/pt-vs-mitsuba.sh SCENE SPP ROUNDS BIN [BIN...]
#   scripts/pt-vs-mitsuba.sh sds 64 5 /tmp/old/photonmap target/pgo/photonmap
#
# Needs the peer venv (`../shared/tools/setup-peer.sh`, in .peer-venv).
set -euo pipefail
if [ $# -lt 4 ]; then
  sed -n 2,13p "$0"
  exit 2
fi
S=$1 SPP=$2 N=$3
shift 3
cd "$(dirname "$0")/.."
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
for _ in $(seq "$N"); do
  line="" times=()
  for b in "$@"; do
    t=$("$b" render "tests/scenes/$S.gltf" --method pt --spp "$SPP" --threads 2 -o "$tmp/x.exr" 2>&1 |
      grep -o 'in [0-9.]* s (' | grep -o '[0-9.]*')
    times+=("$t")
  done
  m=$(.peer-venv/bin/python ../shared/tools/peer.py render "tests/scenes/$S.gltf" 0 --spp "$SPP" 2>&1 |
    grep -o 'wall [0-9.]*' | grep -o '[0-9.]*')
  for i in "${!times[@]}"; do
    line+="${times[$i]} s ($(awk "BEGIN { printf \"%.3f\", ${times[$i]} / $m }")×) | "
  done
  echo "$S $SPP spp: ${line}mitsuba $m s"
done
