#!/bin/bash
# Renders every model of a Khronos glTF-Sample-Models `2.0/` folder (its
# `glTF/` variant) as a user would, and prints one line per model: exit
# status, image mean, non-finite pixels, warnings; with ImageMagick's
# `montage`, a contact sheet of the renders too. The models stay outside
# the repository (e.g. the snapshot `github:katagis/glTF-Sample-Models`).
#
#   scripts/khronos-sheet.sh SAMPLES/2.0 OUT [BIN] [SECONDS] [SIZE]
#   scripts/khronos-sheet.sh /tmp/khronos/2.0 /tmp/sheet target/release/photonmap 5 256
set -uo pipefail
if [ $# -lt 2 ]; then
  sed -n 2,9p "$0"
  exit 2
fi
SRC=$1 OUT=$2 BIN=${3:-target/release/photonmap} T=${4:-5} S=${5:-256}
mkdir -p "$OUT"
for dir in "$SRC"/*/; do
  m=$(basename "$dir")
  f=$(ls "$dir"glTF/*.gltf 2>/dev/null | head -1)
  [ -n "$f" ] || { f=$(ls "$dir"glTF-Binary/*.glb 2>/dev/null | head -1); }
  [ -n "$f" ] || continue
  "$BIN" render "$f" --time "$T" --width "$S" --height "$S" --threads 2 -o "$OUT/$m.exr" >/dev/null 2>"$OUT/$m.log"
  rc=$?
  line="$m rc=$rc warnings=$(grep -c '^warning' "$OUT/$m.log")"
  if [ $rc -eq 0 ]; then
    "$BIN" convert "$OUT/$m.exr" "$OUT/$m.png" >/dev/null 2>&1
    line="$line $("$BIN" compare "$OUT/$m.exr" "$OUT/$m.exr" 2>/dev/null | grep '^mean:')"
  else
    line="$line $(grep -m1 '^error' "$OUT/$m.log")"
  fi
  echo "$line"
done | tee "$OUT/summary.txt"
# The contact sheet: each model's render beside its own screenshot
# (`MODEL/screenshot/screenshot.*`, what the Khronos viewers show), two
# pairs to a row.
if command -v montage >/dev/null; then
  pairs=()
  for png in "$OUT"/*.png; do
    m=$(basename "$png" .png)
    [ "$m" = sheet ] && continue
    shot=$(ls "$SRC/$m"/screenshot/screenshot.* 2>/dev/null | head -1)
    pairs+=("$png" "${shot:+$shot[0]}")
    [ -n "$shot" ] || pairs[-1]="null:"
  done
  montage "${pairs[@]}" -tile 4x -geometry 112x112+2+2 -background white "$OUT/sheet.png" 2>/dev/null \
    && echo "contact sheet (ours | the model's screenshot): $OUT/sheet.png"
fi
