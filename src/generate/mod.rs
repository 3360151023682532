//! Generators: synthetic geometries with known answers, and synthetic CT images of them.
//!
//! | generator | what | known answer |
//! |---|---|---|
//! | [`channels::slit`], [`channels::square_duct`], [`channels::circular_tube`] | straight channels | Poiseuille k |
//! | [`sphere_array::sphere_array`] | periodic SC/BCC/FCC arrays | porosity 1 − c; Zick & Homsy drag |
//! | [`random_pack::random_pack`] | non-overlapping polydisperse spheres (RSA), seeded | porosity of the sphere list |
//! | [`porous_media::overlapping_spheres`], [`porous_media::blobs`] | random media at a target porosity | porosity |
//! | [`synthetic_ct::synthetic_ct`] | CT-like gray image of labels (blur, noise, rings, cupping) | the labels |
//!
//! All return label arrays `[z][y][x]` with 0 = pore, 1 = solid. Random ones take a seed and are
//! deterministic (ChaCha8).

pub mod channels;
pub mod dem_pack;
pub mod porous_media;
pub mod random_pack;
pub mod sphere_array;
pub mod synthetic_ct;
pub mod voxelize;
pub mod spec;

pub use spec::{GeneratedInfo, GeneratorSpec, SphereSurface};
