//! # rockvox-morphology
//!
//! Morphology on plain voxel arrays (`ndarray` views indexed `[z][y][x]`, x fastest). This crate
//! knows no file format and no physical unit beyond the voxel sizes a caller passes.
//!
//! - [`connectivity`]: connected components (6/18/26, periodic-aware), percolation along an axis.
//! - [`filters`]: separable Gaussian filter (reflecting or periodic edges).
//! - [`distance`]: exact Euclidean distance transform (anisotropic, periodic, parallel).
//! - [`balls`]: erosion, dilation, opening, closing by balls through distance maps.
//! - [`thickness`]: local thickness (maximal inscribed spheres), integer and exact radii.
//! - [`drainage`]: morphological drainage (free, from an inlet, with trapping) and imbibition curves.
//! - [`invasion`]: drainage and imbibition as invasion sequences (a state at any saturation), trapping.
//! - [`skeleton`]: medial axis by topology-preserving thinning (Lee, Kashyap & Chu 1994).
//! - [`network`]: pore bodies, throats and coordination from the skeleton.
//! - [`minkowski`]: volume, Crofton surface area, mean curvature integral, Euler characteristic.
//! - [`correlation`]: two-point correlation, porosity profiles.
//! - [`rev`]: REV and statistical REV of any per-voxel field.
//! - [`contact_angle`]: contact angles along the three-phase contact line of a three-phase image.

pub mod connectivity;

pub use connectivity::{label, percolates, percolating_mask, Components, Connectivity};
pub mod filters;
pub mod balls;
pub mod distance;
pub mod drainage;
pub mod invasion;
pub mod thickness;
pub mod skeleton;
pub mod network;
pub mod minkowski;
pub mod correlation;
pub mod rev;
pub mod contact_angle;
