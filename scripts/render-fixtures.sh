#!/usr/bin/env bash
# Renders every scene in tests/scenes and the default scene with fixed seeds
# (pt, pm with --aov, a pm pass range, a custom pm camera and settings) plus
# `info`, into OUT with the `photonmap` binary BIN. Run it with an old and a
# new build and `cmp` the two folders to check that a refactor left the
# images bit-identical (43 files; scripts/same-images.sh is the quicker check).
#   scripts/render-fixtures.sh OLD_BIN /tmp/old; scripts/render-fixtures.sh target/release/photonmap /tmp/new
#   diff -r /tmp/old /tmp/new && echo identical
set -euo pipefail
B=$1; OUT=$2; mkdir -p "$OUT"
S="$(cd "$(dirname "$0")/.." && pwd)/tests/scenes"
for sc in cornell-diffuse cornell-glass point-caustic sds default; do
  if [ $sc = default ]; then f=""; else f=$S/$sc.gltf; fi
  $B render $f --method pt --spp 20 --width 80 --height 60 --threads 2 --seed 3 -o "$OUT/$sc-pt.exr" 2>/dev/null
  $B render $f --method pm --passes 3 --width 80 --height 60 --threads 2 --seed 3 -o "$OUT/$sc-pm.exr" --aov "$OUT/$sc-aov" 2>/dev/null
  $B render $f --method pm --pass-range 2..4 --width 80 --height 60 --threads 1 --seed 5 -o "$OUT/$sc-pm-range.exr" 2>/dev/null
done
$B render $S/cornell-glass.gltf --method pm --passes 2 --width 64 --height 48 --global-photons 30000 --caustic-photons 20000 \
  --gather-rays 3 --alpha 0.5 --irradiance-stride 0 --look-from 0,1,3 --look-at 0,1,0 --fov 50 --seed 9 -o "$OUT/custom-pm.exr" 2>/dev/null
$B info $S/sds.gltf > "$OUT/info-sds.txt"
$B info > "$OUT/info-default.txt"
