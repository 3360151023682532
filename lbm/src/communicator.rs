//! How the subdomains of one lattice talk: the few collective operations the decomposed solvers
//! need, behind one trait, so that the same solver runs alone ([`Solo`]), on threads of one
//! process ([`ThreadGroup`], for tests and for machines without MPI) or on MPI ranks
//! (`MpiCommunicator`, feature `mpi`).
//!
//! Messages are bytes: a halo is a packed run of populations whose length both sides know from
//! the geometry, so no type or length travels with it.

use crate::error::{fail, Result};
use std::collections::HashMap;
use std::sync::mpsc::{channel, Receiver, Sender};
use std::sync::Mutex;

/// One process's view of a group of `size` ranks.
///
/// Every rank calls the collective operations in the same order with matching messages; a rank
/// that stops calling them (it failed) makes the others' next call fail or never return,
/// depending on the transport (MPI aborts the whole job).
pub trait Communicator {
    fn rank(&self) -> usize;
    fn size(&self) -> usize;
    /// Send each `(peer, tag, bytes)` of `sends` and fill each `(peer, tag, buffer)` of `recvs`
    /// with the message that `peer` sent this rank under `tag`; returns when all have arrived.
    /// Sends and receives are posted together, so neighbours that exchange both ways cannot
    /// deadlock.
    fn exchange(&self, sends: &[(usize, u32, &[u8])], recvs: &mut [(usize, u32, &mut [u8])]) -> Result<()>;
    /// [`exchange`](Self::exchange), running `work` while the messages travel: the sends and
    /// receives are posted, `work` runs, then the call waits for them. `work` must touch neither
    /// the outgoing bytes nor the receive buffers (the borrows see to it). A transport without
    /// non-blocking messages runs `work` first.
    fn exchange_overlapped(&self, sends: &[(usize, u32, &[u8])], recvs: &mut [(usize, u32, &mut [u8])], work: &mut dyn FnMut()) -> Result<()> {
        work();
        self.exchange(sends, recvs)
    }
    /// Every rank's `mine`, in rank order, on every rank.
    fn all_gather(&self, mine: &[u8]) -> Result<Vec<Vec<u8>>>;
}

/// This process's rank and the job's size as an MPI launcher (mpirun, srun) set them in its
/// environment, or `None` outside one: known before MPI is initialized, and without MPI.
pub fn launched() -> Option<(usize, usize)> {
    let get = |k: &str| std::env::var(k).ok().and_then(|v| v.parse::<usize>().ok());
    [("OMPI_COMM_WORLD_RANK", "OMPI_COMM_WORLD_SIZE"), ("PMIX_RANK", "PMIX_SIZE"), ("PMI_RANK", "PMI_SIZE")]
        .iter()
        .find_map(|&(r, s)| Some((get(r)?, get(s)?)))
}

/// Every rank's values, in rank order, on every rank.
pub fn all_gather_f64(comm: &dyn Communicator, mine: &[f64]) -> Result<Vec<Vec<f64>>> {
    let bytes: Vec<u8> = mine.iter().flat_map(|v| v.to_le_bytes()).collect();
    Ok(comm.all_gather(&bytes)?.iter().map(|b| b.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().unwrap())).collect()).collect())
}

/// Whether any rank says yes (a collective decision, such as writing a checkpoint now).
pub fn any(comm: &dyn Communicator, yes: bool) -> Result<bool> {
    Ok(comm.all_gather(&[yes as u8])?.iter().any(|b| b[0] != 0))
}

/// The only rank: nothing to exchange.
pub struct Solo;

impl Communicator for Solo {
    fn rank(&self) -> usize {
        0
    }
    fn size(&self) -> usize {
        1
    }
    fn exchange(&self, sends: &[(usize, u32, &[u8])], recvs: &mut [(usize, u32, &mut [u8])]) -> Result<()> {
        if !sends.is_empty() || !recvs.is_empty() {
            fail!(Parameter, "a single rank has no neighbour to exchange with");
        }
        Ok(())
    }
    fn all_gather(&self, mine: &[u8]) -> Result<Vec<Vec<u8>>> {
        Ok(vec![mine.to_vec()])
    }
}

/// A message between threads: sender, tag, payload.
type Message = (usize, u32, Vec<u8>);
/// Payloads that arrived before they were asked for, by (sender, tag), oldest first.
type Early = HashMap<(usize, u32), std::collections::VecDeque<Vec<u8>>>;

/// Ranks as threads of one process, joined by channels: the decomposed solvers' test bed
/// (`cargo test` runs 1–4 "ranks" without MPI) and their fallback where MPI is absent. Each
/// rank's [`Communicator`] moves into its own thread.
///
/// ```
/// use rockvox_lbm::communicator::{all_gather_f64, Communicator, ThreadGroup};
/// let sums: Vec<f64> = std::thread::scope(|s| {
///     let handles: Vec<_> = ThreadGroup::new(3).into_iter().map(|c| {
///         s.spawn(move || all_gather_f64(&c, &[c.rank() as f64]).unwrap().concat().iter().sum::<f64>())
///     }).collect();
///     handles.into_iter().map(|h| h.join().unwrap()).collect()
/// });
/// assert_eq!(sums, vec![3.0; 3]);
/// ```
pub struct ThreadGroup {
    rank: usize,
    peers: Vec<Sender<Message>>,
    inbox: Receiver<Message>,
    early: Mutex<Early>,
    /// Collective calls made so far, which tags each all-gather apart from the one before.
    collectives: Mutex<u32>,
}

/// Tags at and above this are the all-gathers' (halo tags stay below).
const GATHER_TAG: u32 = 1 << 30;

impl ThreadGroup {
    /// `size` connected ranks, rank r at index r.
    pub fn new(size: usize) -> Vec<ThreadGroup> {
        let (tx, rx): (Vec<_>, Vec<_>) = (0..size).map(|_| channel::<Message>()).unzip();
        rx.into_iter()
            .enumerate()
            .map(|(rank, inbox)| ThreadGroup { rank, peers: tx.clone(), inbox, early: Mutex::new(HashMap::new()), collectives: Mutex::new(0) })
            .collect()
    }

    fn send(&self, peer: usize, tag: u32, bytes: &[u8]) -> Result<()> {
        match self.peers.get(peer) {
            Some(p) => p.send((self.rank, tag, bytes.to_vec())).or_else(|_| fail!(Parameter, "rank {peer} has stopped: the run cannot go on")),
            None => fail!(Parameter, "no rank {peer} in a group of {}", self.peers.len()),
        }
    }

    fn receive(&self, peer: usize, tag: u32) -> Result<Vec<u8>> {
        if let Some(m) = self.early.lock().unwrap().get_mut(&(peer, tag)).and_then(|q| q.pop_front()) {
            return Ok(m);
        }
        loop {
            // Ranks that stopped drop their senders; the others' clones keep the channel open,
            // so a dead peer shows as a long silence rather than a closed channel.
            match self.inbox.recv_timeout(std::time::Duration::from_secs(600)) {
                Ok((from, t, m)) if from == peer && t == tag => return Ok(m),
                Ok((from, t, m)) => self.early.lock().unwrap().entry((from, t)).or_default().push_back(m),
                Err(_) => fail!(Parameter, "rank {} waited 10 minutes for rank {peer}: it has stopped", self.rank),
            }
        }
    }
}

impl Communicator for ThreadGroup {
    fn rank(&self) -> usize {
        self.rank
    }
    fn size(&self) -> usize {
        self.peers.len()
    }
    fn exchange(&self, sends: &[(usize, u32, &[u8])], recvs: &mut [(usize, u32, &mut [u8])]) -> Result<()> {
        self.exchange_overlapped(sends, recvs, &mut || {})
    }
    fn exchange_overlapped(&self, sends: &[(usize, u32, &[u8])], recvs: &mut [(usize, u32, &mut [u8])], work: &mut dyn FnMut()) -> Result<()> {
        // Channels never block a sender: the messages are on their way while `work` runs.
        for &(peer, tag, bytes) in sends {
            self.send(peer, tag, bytes)?;
        }
        work();
        for (peer, tag, buf) in recvs.iter_mut() {
            let m = self.receive(*peer, *tag)?;
            if m.len() != buf.len() {
                fail!(Parameter, "rank {} expected {} bytes from rank {peer} (tag {tag}), got {}", self.rank, buf.len(), m.len());
            }
            buf.copy_from_slice(&m);
        }
        Ok(())
    }
    fn all_gather(&self, mine: &[u8]) -> Result<Vec<Vec<u8>>> {
        let tag = {
            let mut c = self.collectives.lock().unwrap();
            *c = c.wrapping_add(1);
            GATHER_TAG | (*c & (GATHER_TAG - 1))
        };
        for peer in (0..self.size()).filter(|&p| p != self.rank) {
            self.send(peer, tag, mine)?;
        }
        (0..self.size()).map(|peer| if peer == self.rank { Ok(mine.to_vec()) } else { self.receive(peer, tag) }).collect()
    }
}
