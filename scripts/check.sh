#!/usr/bin/env bash
# What CI runs (via .ci/run): formatting, lints, tests, docs. Run it before pushing.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo fmt --all -- --check
cargo clippy --workspace --all-targets --locked -- -D warnings
cargo test --workspace --locked
# The library's docs (the binaries document themselves with --help); the
# GUI crates' docs would cost CI minutes for a crate nobody links against.
RUSTDOCFLAGS="-D warnings" cargo doc -p photonmap --no-deps --locked
