//! # rockvox-morphology
//!
//! Morphology on plain voxel arrays (`ndarray` views indexed `[z][y][x]`, x fastest). This crate
//! knows no file format and no physical unit beyond the voxel sizes a caller passes.
//!
//! - [`connectivity`]: connected components (6/18/26, periodic-aware), percolation along an axis.
//! - [`filters`]: separable Gaussian filter (reflecting or periodic edges).

pub mod connectivity;

pub use connectivity::{label, percolates, percolating_mask, Components, Connectivity};
pub mod filters;
