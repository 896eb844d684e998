#!/bin/bash
# Interleaved A/B timing of two photonmap binaries on one kit scene: the
# machine's speed swings by ±25 % between minutes, so alternate the two and
# compare medians. Prints each wall time (from `render`'s summary line),
# the medians and B/A, and whether the last two images are identical.
#
#   scripts/ab-render.sh BIN_A BIN_B SCENE N [render args...]
#   scripts/ab-render.sh /tmp/old/photonmap target/release/photonmap sds 5 --method pt --spp 16
set -euo pipefail
if [ $# -lt 4 ]; then
  sed -n 2,8p "$0"
  exit 2
fi
A=$1 B=$2 S=$3 N=$4
shift 4
dir=$(cd "$(dirname "$0")/.." && pwd)/tests/scenes
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
wall() { "$1" render "$dir/$S.gltf" "${@:3}" --threads 2 -o "$2" 2>&1 | grep -o 'in [0-9.]* s (' | grep -o '[0-9.]*'; }
ta=() tb=()
for _ in $(seq "$N"); do
  ta+=("$(wall "$A" "$tmp/a.exr" "$@")")
  tb+=("$(wall "$B" "$tmp/b.exr" "$@")")
done
median() { printf '%s\n' "$@" | sort -n | sed -n "$((($# + 1) / 2))p"; }
ma=$(median "${ta[@]}") mb=$(median "${tb[@]}")
echo "$S A: ${ta[*]} | B: ${tb[*]} | median A $ma B $mb | B/A $(awk "BEGIN { printf \"%.3f\", $mb / $ma }")"
if cmp -s "$tmp/a.exr" "$tmp/b.exr"; then echo "images identical"; else echo "images differ"; fi
