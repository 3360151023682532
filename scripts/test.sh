#!/usr/bin/env bash
# Set up, then run every test of the workspace (unit, integration and doc tests).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
cargo test --workspace "$@"
