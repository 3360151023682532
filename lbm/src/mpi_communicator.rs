//! [`Communicator`] on MPI ranks (feature `mpi`, the `mpi` crate over the system's MPI).
//!
//! Only the thread that initialized MPI calls it (MPI_THREAD_FUNNELED): the solvers' rayon
//! threads compute between the calls and never communicate.

use crate::communicator::Communicator;
use crate::error::{fail, Result};
use mpi::datatype::PartitionMut;
use mpi::topology::SimpleCommunicator;
use mpi::traits::{Communicator as _, CommunicatorCollectives, Destination, Source};
use mpi::Count;

/// The world of an MPI job. Dropping it finalizes MPI, so it lives as long as the run.
pub struct MpiCommunicator {
    // Declared before the universe: dropped first.
    world: SimpleCommunicator,
    _universe: mpi::environment::Universe,
}

impl MpiCommunicator {
    /// Initialize MPI (once per process) and take its world.
    pub fn init() -> Result<MpiCommunicator> {
        let Some((universe, level)) = mpi::initialize_with_threading(mpi::Threading::Funneled) else {
            fail!(Parameter, "MPI is already initialized in this process");
        };
        if level < mpi::Threading::Funneled {
            fail!(Parameter, "this MPI library does not let a multi-threaded process call it from its main thread (MPI_THREAD_FUNNELED)");
        }
        Ok(MpiCommunicator { world: universe.world(), _universe: universe })
    }

    /// Stop every rank of the job (after an error on this one: the others would wait for it).
    pub fn abort(&self, code: i32) -> ! {
        self.world.abort(code)
    }
}

impl Communicator for MpiCommunicator {
    fn rank(&self) -> usize {
        self.world.rank() as usize
    }
    fn size(&self) -> usize {
        self.world.size() as usize
    }
    fn exchange(&self, sends: &[(usize, u32, &[u8])], recvs: &mut [(usize, u32, &mut [u8])]) -> Result<()> {
        self.exchange_overlapped(sends, recvs, &mut || {})
    }
    fn exchange_overlapped(&self, sends: &[(usize, u32, &[u8])], recvs: &mut [(usize, u32, &mut [u8])], work: &mut dyn FnMut()) -> Result<()> {
        if sends.is_empty() && recvs.is_empty() {
            work();
            return Ok(());
        }
        mpi::request::scope(|scope| {
            let mut rs = Vec::with_capacity(recvs.len());
            for (peer, tag, buf) in recvs.iter_mut() {
                rs.push(self.world.process_at_rank(*peer as i32).immediate_receive_into_with_tag(scope, &mut **buf, *tag as i32));
            }
            let mut ss = Vec::with_capacity(sends.len());
            for &(peer, tag, bytes) in sends {
                ss.push(self.world.process_at_rank(peer as i32).immediate_send_with_tag(scope, bytes, tag as i32));
            }
            // Only this thread calls MPI (FUNNELED): the library moves what it can of the
            // messages now, the rest when the waits below drive it.
            work();
            for r in rs {
                r.wait();
            }
            for s in ss {
                s.wait();
            }
        });
        Ok(())
    }
    fn all_gather(&self, mine: &[u8]) -> Result<Vec<Vec<u8>>> {
        let p = self.size();
        let Ok(n) = Count::try_from(mine.len()) else {
            fail!(Parameter, "a message of {} bytes is beyond MPI's 32-bit counts: gather less (fewer fields) or use more ranks", mine.len());
        };
        let mut counts = vec![0 as Count; p];
        self.world.all_gather_into(&n, &mut counts[..]);
        let displs: Vec<Count> = counts.iter().scan(0, |acc, &c| {
            let d = *acc;
            *acc += c;
            Some(d)
        }).collect();
        let total: usize = counts.iter().map(|&c| c as usize).sum();
        if total > Count::MAX as usize {
            fail!(Parameter, "gathering {total} bytes on every rank is beyond MPI's 32-bit offsets: gather less (fewer fields)");
        }
        let mut buf = vec![0u8; total];
        {
            let mut part = PartitionMut::new(&mut buf[..], &counts[..], &displs[..]);
            self.world.all_gather_varcount_into(mine, &mut part);
        }
        Ok((0..p).map(|r| buf[displs[r] as usize..(displs[r] + counts[r]) as usize].to_vec()).collect())
    }
}
