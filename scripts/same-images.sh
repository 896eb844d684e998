#!/bin/bash
# Do two photonmap binaries render the same bytes? Every kit scene in
# tests/scenes × pt, pm, ptc, same seed, a few passes at the scene's own
# size, 2 threads; prints one line per render and exits non-zero when any
# pair of EXRs differs. What a change that should not move a pixel
# (a refactor, a speed-up of bit-identical arithmetic) is checked with.
#
#   scripts/same-images.sh BIN_A BIN_B [SPP [render args...]]
#   scripts/same-images.sh /tmp/old/photonmap target/release/photonmap 4 --width 160 --height 120
set -euo pipefail
if [ $# -lt 2 ]; then
  sed -n 2,9p "$0"
  exit 2
fi
A=$1 B=$2 SPP=${3:-4}
shift $(($# < 3 ? 2 : 3))
dir=$(cd "$(dirname "$0")/.." && pwd)/tests/scenes
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
differ=0
for scene in "$dir"/*.gltf; do
  s=$(basename "$scene" .gltf)
  for m in pt pm ptc; do
    "$A" render "$scene" --method "$m" --spp "$SPP" --seed 7 --threads 2 "$@" -o "$tmp/a.exr" 2>/dev/null
    "$B" render "$scene" --method "$m" --spp "$SPP" --seed 7 --threads 2 "$@" -o "$tmp/b.exr" 2>/dev/null
    if cmp -s "$tmp/a.exr" "$tmp/b.exr"; then
      echo "$s $m: identical"
    else
      echo "$s $m: DIFFER"
      differ=1
    fi
  done
done
exit $differ
