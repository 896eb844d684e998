#!/usr/bin/env bash
# A profile-guided (PGO) release build of the `photonmap` CLI, the binary
# some of our speed figures come from (docs/performance.md, "The PGO
# build"): the same images bit for bit as `cargo build --release`,
# less time on the kit scenes (sds pt 0.89 of it with PGO alone, ≈ 0.87
# with the host flag below). The compiler learns from
# training renders which branches are hot and lays out and inlines for
# them.
#
#   scripts/pgo/build.sh            -> target/pgo/photonmap
#
# Steps: an instrumented build (target/pgo/gen), short renders of every
# method on the kit scenes and on scripts/pgo/textured.glb (textures,
# normal maps, alpha masks, vertex colours, absorbing glass, an
# environment map: what the kit scenes lack, so those paths are not
# treated as cold), `llvm-profdata merge`, then the optimised build
# (target/pgo/use). Needs rustup's llvm-tools component (installed here
# if missing). About twice a release build's time.
#
# Both builds add PGO_RUSTFLAGS, by default `-C target-cpu=native`: the
# binary is for the machine that measures (as Mitsuba's LLVM back end
# compiles its kernels for the host), and will not run on an older CPU.
# Same images (Rust never contracts `a*b+c` into FMA); on this project's
# Zen 3 VM 9.6 % fewer instructions than PGO alone on sds pt, wall time
# 0.89-0.97 of it (docs/performance.md, "The PGO build"). PGO_RUSTFLAGS=
# (empty) builds a portable binary.
set -euo pipefail
cd "$(dirname "$0")/../.."
root=$PWD
host=$(rustc -vV | sed -n 's/^host: //p')
profdata=$(rustc --print sysroot)/lib/rustlib/$host/bin/llvm-profdata
if [ ! -x "$profdata" ]; then
  rustup component add llvm-tools
fi
work=$root/target/pgo
extra=${PGO_RUSTFLAGS--C target-cpu=native}
# No stale binary left behind if a build below fails.
rm -rf "$work/profiles" "$work/photonmap"
mkdir -p "$work/profiles"
echo "== instrumented build" >&2
RUSTFLAGS="-Cprofile-generate=$work/profiles $extra" \
  cargo build --release --locked -p photonmap-cli --target-dir "$work/gen"
bin=$work/gen/release/photonmap
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
train() { "$bin" render "$@" --threads 2 -o "$out/train.exr" >/dev/null 2>&1; }
echo "== training renders" >&2
for s in cornell-diffuse cornell-glass sds point-caustic; do
  scene=tests/scenes/$s.gltf
  train "$scene" --method pt --spp 4
  train "$scene" --method ptc --passes 3
  train "$scene" --method pm --passes 3
done
textured=scripts/pgo/textured.glb
"$bin" render tests/scenes/cornell-diffuse.gltf --method pt --spp 1 --width 64 --height 32 \
  --threads 2 -o "$out/env.exr" >/dev/null 2>&1
for m in "pt --spp 8" "ptc --passes 3" "pm --passes 3"; do
  # shellcheck disable=SC2086 # $m is two words on purpose
  train "$textured" --method $m
  # shellcheck disable=SC2086
  train "$textured" --method $m --env "$out/env.exr"
done
"$profdata" merge -o "$work/merged.profdata" "$work/profiles"
echo "== optimised build" >&2
RUSTFLAGS="-Cprofile-use=$work/merged.profdata $extra" \
  cargo build --release --locked -p photonmap-cli --target-dir "$work/use"
cp "$work/use/release/photonmap" "$work/photonmap"
echo "built $work/photonmap" >&2
