#!/usr/bin/env bash
# Runs the loader fuzz target (cargo-fuzz, libFuzzer) for SECONDS (default 300).
# The machine's toolchain is stable; cargo-fuzz needs nightly flags, which
# RUSTC_BOOTSTRAP=1 allows. New corpus entries go to target/fuzz-corpus
# (the committed seeds in fuzz/seeds/ and past crashes in fuzz/regressions/
# are read, not written). A crash lands in fuzz/artifacts/: fix it, then copy
# it to fuzz/regressions/ (crates/core/tests/loader_mutations.rs checks them).
set -euo pipefail
cd "$(dirname "$0")/../fuzz"
SECONDS_TO_RUN="${1:-300}"
mkdir -p ../target/fuzz-corpus
RUSTC_BOOTSTRAP=1 cargo fuzz run load_gltf ../target/fuzz-corpus seeds regressions -- \
    -max_total_time="$SECONDS_TO_RUN" -max_len=65536 -rss_limit_mb=2048
