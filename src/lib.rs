//! # rockvox
//!
//! Digital rock physics from voxel volumes: read and segment CT stacks, generate synthetic media
//! and DEM proppant packs, measure porosity and pore sizes, and simulate single- and two-phase
//! flow, fracture conductivity and fines migration. The CLI `rockvox` is a thin layer over this
//! library.
//!
//! The API is grouped by purpose; [`on_volume`] holds one entry point per purpose, each taking a
//! labelled [`io::Volume`] (porosity, pore sizes, drainage, skeleton, structure, REV,
//! permeability, segmentation):
//! - [`io`] (the `rockvox-io` crate): the volume model and its file formats;
//! - [`morphology`] (the `rockvox-morphology` crate): algorithms on plain arrays;
//! - [`lbm`] (the `rockvox-lbm` crate): the lattice Boltzmann engine and its models
//!   (single-phase permeability, Forchheimer, colour-gradient two-phase);
//! - [`dem`] (the `rockvox-dem` crate): grains, contact laws, walls and compaction;
//! - [`analysis`]: pore sizes and capillary pressure, networks, structure, REV, resolution
//!   studies, two-phase initial states, relative permeability and its fits, velocity statistics;
//! - [`segment`]: gray CT to labels;
//! - [`generate`]: synthetic geometries with known answers, voxelized DEM packs, synthetic CT;
//! - [`proppant`]: proppant size distributions, materials and packs in field units;
//! - [`conductivity`]: fracture conductivity of a proppant pack against closure stress;
//! - [`transport`]: fines migration and deposition (Monte Carlo against Rajagopalan–Tien);
//! - [`metrics`]: histograms and porosities;
//! - [`flow_output`], [`plots`], [`report`]: what the flow runs write, figures, the HTML report;
//! - [`scene`]: a whole run described in TOML and its stages;
//! - [`bench`](mod@bench): the benchmark drivers behind `rockvox bench`;
//! - [`progress`]: progress lines on stderr;
//! - [`units`]: physical units at the boundaries;
//! - [`error`]: the library's one error type, [`Error`].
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
pub use rockvox_dem as dem;
pub use rockvox_lbm as lbm;
pub use rockvox_morphology as morphology;

pub mod analysis;
pub mod bench;
pub mod conductivity;
pub mod error;
pub mod flow_output;
pub mod generate;
pub mod metrics;
pub mod on_volume;
pub mod plots;
pub mod pore_layers;
pub mod progress;
pub mod proppant;
pub mod report;
pub mod scene;
pub mod segment;
pub mod transport;
pub mod units;

pub use error::{Error, Result};
