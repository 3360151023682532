#!/usr/bin/env bash
# The lattice crate's unsafe paths under Miri (undefined-behaviour checker): the shared
# population arrays of the three solvers, the AA steps through the compressed table, the
# first-touch allocation and the portable lane moves. Only rockvox-lbm holds `unsafe`; its unit
# tests shrink to a few steps under cfg(miri). The AVX-512 paths are not interpreted by Miri
# (it sees no such CPU): the portable path they are tested equal to is what runs.
# Needs the nightly toolchain with its miri component (added here when missing). About 40 min
# on 2 cores (the two sparse-lattice table tests take most of it).
set -euo pipefail
cd "$(dirname "$0")/.."
rustup component list --toolchain nightly --installed 2>/dev/null | grep -q '^miri' \
  || rustup component add --toolchain nightly miri rust-src
# Isolation off: rayon asks the OS for the CPU count. Two threads, so the parallel writes
# through the shared pointers really interleave. Tree Borrows, because rayon's crossbeam-epoch
# fails Stacked Borrows inside its own thread registration (a retag of its `Local` entry, before
# any rockvox code runs); under Tree Borrows it passes and our code is checked. Ignoring leaks,
# because rayon's global pool threads are still running when the test binary returns: Miri
# reports that as an error after every test has passed.
export MIRIFLAGS="${MIRIFLAGS:--Zmiri-disable-isolation -Zmiri-tree-borrows -Zmiri-ignore-leaks}"
export RAYON_NUM_THREADS=2
cargo +nightly miri test -p rockvox-lbm --lib --features dense-reference -- \
  lane_io::tests::portable lane_io::tests::split_rows sparse_lattice:: dense_solver:: color_solver:: \
  collision::tests::batch_equals_single_node color_gradient::tests::batch_equals_single_node \
  mrt_moments:: "$@"
