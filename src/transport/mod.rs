//! Transport in a pore-scale flow field: fines migration by Monte Carlo tracking, and the
//! empirical deposition rate it is compared with.
//!
//! - [`fines_migration`]: particles advected, settling and diffusing through a velocity field
//!   on the voxel grid (from this LBM or any solver), depositing on contact;
//! - [`rajagopalan_tien`]: the single-collector correlation for the same deposition rate;
//! - [`deposition_sweep`]: both swept over particle diameter, with the diameter of least
//!   deposition.

pub mod deposition_sweep;
pub mod fines_migration;
pub mod rajagopalan_tien;
