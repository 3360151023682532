#!/usr/bin/env bash
# Set up, then run every test of the workspace (unit, integration and doc tests).
# Release mode: the physics tests run solvers to convergence (faster optimized), and
# scripts/demo.sh then reuses the same build instead of compiling the workspace a second time.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
cargo test --workspace --release "$@"
# The same permeability on 1-4 MPI ranks (`rockvox sim perm` under mpirun): the `mpi` build.
cargo test --release --features mpi --test mpi "$@"
