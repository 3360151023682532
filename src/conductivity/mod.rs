//! Fracture conductivity of proppant packs: DEM packs compacted between the fracture faces,
//! embedded into the rock, voxelized between the deformed faces and run through the single-phase
//! LBM; k_f W_f in md-ft against areal concentration and stress, with the curve's landmarks.
//!
//! - [`fracture`]: the rock and its embedment, the voxels between the faces, conductivity.
//! - [`sweep`]: concentrations × stresses, resumable point by point.
//! - [`landmarks`]: the partial-monolayer optimum and the full-monolayer trough.
//!
//! The embedment models themselves live with the DEM: [`rockvox_dem::huitt_mcglothlin`] and
//! [`rockvox_dem::half_space`].

pub mod fracture;
pub mod landmarks;
pub mod sweep;
