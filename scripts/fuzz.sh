#!/usr/bin/env bash
# Runs the loader fuzz target (cargo-fuzz, libFuzzer) for SECONDS (default 300).
# The machine's toolchain is stable; cargo-fuzz needs nightly flags, which
# RUSTC_BOOTSTRAP=1 allows. New corpus entries go to target/fuzz-corpus
# (the committed seeds in fuzz/seeds/ are read, not written).
set -euo pipefail
cd "$(dirname "$0")/../fuzz"
SECONDS_TO_RUN="${1:-300}"
mkdir -p ../target/fuzz-corpus
RUSTC_BOOTSTRAP=1 cargo fuzz run load_gltf ../target/fuzz-corpus seeds -- \
    -max_total_time="$SECONDS_TO_RUN" -max_len=65536 -rss_limit_mb=2048
