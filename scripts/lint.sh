#!/usr/bin/env bash
# The house checks: clippy on every target with warnings as errors, and the docs without
# warnings (broken intra-doc links included), with and without the dense benchmark layout. Run before a commit that touches many files.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo clippy --workspace --all-targets -- -D warnings
# The benchmark-only dense layout is off by default; check it still builds.
cargo clippy --workspace --all-targets --features dense-reference -- -D warnings
cargo clippy --workspace --all-targets --features mpi -- -D warnings
RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps
