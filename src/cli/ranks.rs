//! The ranks a command runs among: MPI's world when `mpirun` (or another launcher) started this
//! process as one of several ranks and the build has the `mpi` feature; otherwise alone.

use anyhow::Result;
use rockvox::lbm::communicator::{launched, Communicator, Solo};

/// Whether this process is the first rank (or alone): the one that writes the outputs.
pub(super) fn is_first() -> bool {
    launched().is_none_or(|(r, _)| r == 0)
}

pub(super) enum World {
    Solo(Solo),
    #[cfg(feature = "mpi")]
    Mpi(rockvox::lbm::mpi_communicator::MpiCommunicator),
}

impl World {
    /// MPI's world for a job of several ranks, else this process alone.
    pub(super) fn get() -> Result<World> {
        match launched() {
            Some((_, size)) if size > 1 => {
                #[cfg(feature = "mpi")]
                return Ok(World::Mpi(rockvox::lbm::mpi_communicator::MpiCommunicator::init()?));
                #[cfg(not(feature = "mpi"))]
                anyhow::bail!("started as one of {size} MPI ranks, but this rockvox was built without MPI: build it with `cargo build --release --features mpi` (Debian: apt install libopenmpi-dev openmpi-bin libclang-dev), or run it without mpirun")
            }
            _ => Ok(World::Solo(Solo)),
        }
    }

    pub(super) fn comm(&self) -> &dyn Communicator {
        match self {
            World::Solo(s) => s,
            #[cfg(feature = "mpi")]
            World::Mpi(m) => m,
        }
    }

    /// Run `f`; an error on one of several ranks stops them all (the others would wait for it
    /// at the next exchange), after printing it.
    pub(super) fn run<R>(&self, f: impl FnOnce(&dyn Communicator) -> Result<R>) -> Result<R> {
        let r = f(self.comm());
        #[cfg(feature = "mpi")]
        if let (Err(e), World::Mpi(m)) = (&r, self) {
            if rockvox::lbm::communicator::Communicator::size(m) > 1 {
                let msg = format!("{e:#}").split_whitespace().collect::<Vec<_>>().join(" ");
                eprintln!("rockvox: error on rank {}: {msg}", rockvox::lbm::communicator::Communicator::rank(m));
                m.abort(1);
            }
        }
        r
    }
}
