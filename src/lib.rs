//! # rockvox
//!
//! Digital rock physics from voxel volumes: read and segment CT stacks, generate synthetic media,
//! measure porosity and pore sizes, and simulate single- and two-phase flow. The CLI `rockvox` is a
//! thin layer over this library.
//!
//! The API is grouped by purpose:
//! - [`io`] (the `rockvox-io` crate): the volume model and its file formats;
//! - [`morphology`] (the `rockvox-morphology` crate): algorithms on plain arrays;
//! - [`lbm`] (the `rockvox-lbm` crate): the lattice Boltzmann engine and its models;
//! - [`analysis`]: pore sizes, networks, structure, REV, two-phase initial states, in physical units;
//! - [`segment`]: gray CT to labels;
//! - [`generate`]: synthetic geometries with known answers, and synthetic CT images;
//! - [`metrics`]: histograms and porosities;
//! - [`scene`]: a whole run described in TOML, its stages, and the [`report`] they write;
//! - [`units`]: physical units at the boundaries.
//!
//! ```
//! use rockvox::generate::GeneratorSpec;
//! use rockvox::io::{VoxelSize, LengthUnit};
//! let spec = GeneratorSpec::Tube { radius: 6.0, length: 4, wall: 1 };
//! let (vol, info) = spec.generate(VoxelSize::isotropic(2.0, LengthUnit::Um)).unwrap();
//! let phi = vol.porosity().unwrap();
//! assert!((phi - info.analytic_porosity.unwrap()).abs() < 0.03);
//! ```

pub use rockvox_io as io;
pub use rockvox_lbm as lbm;
pub use rockvox_morphology as morphology;

pub mod analysis;
pub mod bench;
pub mod conductivity;
pub mod flow_output;
pub mod generate;
pub mod metrics;
pub mod plots;
pub mod progress;
pub mod proppant;
pub mod report;
pub mod scene;
pub mod segment;
pub mod transport;
pub mod units;
