//! A performance model of the decomposed lattice ([`crate::domain_decomposition`]): the time
//! of one step on P ranks from a measured update rate per rank, the halo a slab interface
//! carries (measured too) and a stated network, for strong and weak scaling.
//!
//! One step on a rank: its nodes at the measured rate, then its halo. The two exchanges of a
//! step pair each post one message per side and wait, so a step costs on average one latency
//! and the rank's halo bytes over the link bandwidth (sends and receives overlap, both ways of
//! a link at once). The convergence sums add an all-gather every check interval (`log₂ P`
//! latencies). The interior step does not yet overlap the exchange: the model adds them.
//!
//! ```
//! use rockvox_lbm::scaling_model::ScalingModel;
//! // 2000³ at porosity 0.2; rates and halo as measured on Berea 400³ (docs/mpi.md).
//! let m = ScalingModel { pore_nodes: 1.6e9, layers: 2000, area: 4e6, mlups_per_rank: 40.0,
//!     halo_bytes_per_area: 1.0, bandwidth: 25e9, latency: 2e-6, check_interval: 100 };
//! let (one, many) = (m.step(1), m.step(1000));
//! assert!(one.compute > 39.0 && many.compute < 0.05);
//! assert!(m.efficiency(1000) > 0.9);
//! ```

use serde::Serialize;

/// The inputs of the model (SI units but the rate).
#[derive(Clone, Debug, Serialize)]
pub struct ScalingModel {
    /// Fluid nodes of the whole lattice.
    pub pore_nodes: f64,
    /// Voxel layers along the slab axis (z) and voxels per layer.
    pub layers: usize,
    pub area: f64,
    /// Measured pore-node updates per second of one rank, millions.
    pub mlups_per_rank: f64,
    /// Halo bytes one rank sends per step per voxel of each of its two interfaces (measured:
    /// a run's `halo_bytes_per_step` / (2 × ranks × area) on a periodic slab split).
    pub halo_bytes_per_area: f64,
    /// Network bandwidth per rank (bytes/s) and latency per message (s).
    pub bandwidth: f64,
    pub latency: f64,
    pub check_interval: u64,
}

/// One step's time on one rank, seconds.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct StepTime {
    pub ranks: usize,
    pub compute: f64,
    pub halo: f64,
    pub reduction: f64,
}

impl StepTime {
    pub fn total(&self) -> f64 {
        self.compute + self.halo + self.reduction
    }
}

impl ScalingModel {
    /// The step time on `ranks` slabs of the whole lattice (strong scaling). Slabs need a layer
    /// each: beyond `layers` ranks the model stops at `layers`.
    pub fn step(&self, ranks: usize) -> StepTime {
        let p = ranks.clamp(1, self.layers);
        self.step_with(p, self.pore_nodes / p as f64)
    }

    /// The step time with `nodes_per_rank` on each of `ranks` slabs of this cross-section
    /// (weak scaling: the sample grows along the slab axis).
    pub fn step_with(&self, ranks: usize, nodes_per_rank: f64) -> StepTime {
        let compute = nodes_per_rank / (self.mlups_per_rank * 1e6);
        let (halo, reduction) = if ranks > 1 {
            let bytes = 2.0 * self.area * self.halo_bytes_per_area;
            (self.latency + bytes / self.bandwidth, (ranks as f64).log2().ceil() * self.latency / self.check_interval as f64)
        } else {
            (0.0, 0.0)
        };
        StepTime { ranks, compute, halo, reduction }
    }

    /// Strong-scaling parallel efficiency on `ranks`: t(1) / (P · t(P)).
    pub fn efficiency(&self, ranks: usize) -> f64 {
        let p = ranks.clamp(1, self.layers);
        self.step(1).total() / (p as f64 * self.step(p).total())
    }
}
