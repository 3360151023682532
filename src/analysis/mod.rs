//! Pore-space analyses built on the morphology crate, in physical units. Each takes the maps it
//! needs (distance map, mask) so that a caller computes them once.
//!
//! - [`pore_size`]: pore-size distributions from local thickness; drainage and imbibition curves.
//! - [`network`]: skeleton, pore bodies, throats, coordination.
//! - [`structure`]: Minkowski functionals, specific surface, D_e, two-point correlation, profiles.
//! - [`rev`]: REV and sREV of the porosity or of any per-voxel field.
//! - [`two_phase`]: initial fluid distributions and the files of a two-phase run.
//! - [`fits`]: Corey and LET fits of relative-permeability points (Levenberg–Marquardt).
//! - [`relperm`]: steady-state relative-permeability points from two-phase runs.
//! - [`resolution`]: the resolution error of k, by refining the labels and extrapolating.
//! - [`velocity`]: PDFs of pore velocity and transit time, with the power-law tail exponent.

pub mod fits;
pub mod network;
pub mod pore_size;
pub mod relperm;
pub mod resolution;
pub mod rev;
pub mod stress_rev;
pub mod structure;
pub mod two_phase;
pub mod velocity;

/// Voxel spacing `[x, y, z]` in µm and the unit lengths are printed in: "µm", or spacing 1 and
/// "voxels" where the volume carries no physical voxel size.
pub fn spacing_um(v: &rockvox_io::Volume) -> ([f64; 3], &'static str) {
    match v.meta.voxel_size.in_unit(rockvox_io::LengthUnit::Um) {
        Some(s) => ([s.x, s.y, s.z], "µm"),
        None => ([1.0; 3], "voxels"),
    }
}
