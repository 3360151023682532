#!/usr/bin/env bash
# The main job on the embedded default scene: set up, build, run, and say where the report is.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
cargo build --release --quiet
./target/release/rockvox run "$@"
