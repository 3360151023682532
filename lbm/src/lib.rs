//! `rockvox-lbm`: the lattice Boltzmann engine of rockvox, and its models.
//!
//! The method and the machinery are kept apart (the LBPM split):
//! - [`stencil`]: velocity sets as types ([`stencil::D3Q19`], [`stencil::D3Q7`], whose moving
//!   directions are D3Q19's first six, so one neighbour table serves both);
//! - [`d3q19`]: the D3Q19 constants the single-phase kernels are written against;
//! - [`geometry`]: spheres and tubes, and where a link meets their surface;
//! - [`collision`]: BGK, TRT and MRT collision with Guo forcing (the method);
//! - [`sparse_lattice`]: fluid-node list and neighbour table encoding bounce-back (the geometry);
//! - [`interpolated_bounce_back`]: walls at their true distance along each link, where the
//!   geometry knows it (generated media);
//! - [`aa_solver`]: in-place AA streaming, parallel (the loop that makes it fast);
//! - [`lane_io`]: a batch's populations moved through the table: contiguous runs or gathers;
//! - `dense_solver` (feature `dense-reference`): the same streaming on the whole box,
//!   index-free, kept as the benchmark reference for the sparse lattice;
//! - [`permeability`]: the protocol (driving, convergence, Darcy's law) and its report;
//! - [`forchheimer`]: non-Darcy flow, β from runs at rising Reynolds number;
//! - [`lattice_units`]: lattice ↔ physical units;
//! - [`color_gradient`]: the two-phase colour-gradient model at one node (D3Q19 MRT momentum
//!   with the interfacial stress, two D3Q7 mass lattices);
//! - [`color_solver`]: its loop, on the same sparse lattice and table, AA in place;
//! - [`contact_angle`]: sessile-drop angles and the θ ↔ φ_s calibration;
//! - [`domain_decomposition`]: the lattice cut in slabs balanced by fluid nodes, with ghost
//!   layers and the halo exchange of the AA step, over a [`communicator`] (threads or MPI);
//! - [`scaling_model`]: its time per step on many ranks, from measured rates and halos;
//! - [`slab_input`]: each rank's own layers of the input and the percolating clusters through
//!   them, found without any rank holding the whole image;
//! - [`two_phase`]: one two-phase run (checks, steady state, divergence, results);
//! - [`error`]: the crate's one error type, [`Error`].
//!
//! ```
//! use ndarray::Array3;
//! use rockvox_lbm::permeability::{permeability_tensor, PermeabilityConfig};
//! // A slit 8 voxels wide between walls normal to z, periodic in x and y.
//! let pore = Array3::from_shape_fn((10, 2, 2), |(z, _, _)| z >= 1 && z <= 8);
//! let (r, _) = permeability_tensor(&pore, &[0], None, &PermeabilityConfig::default(), false).unwrap();
//! let k_nodes = r.axes[0].k_column[0] * 10.0 / 8.0; // per pore node, not per voxel
//! let exact = 64.0 / 12.0 * (1.0 + 1.0 / (2.0 * 64.0)); // node average of the parabola
//! assert!((k_nodes - exact).abs() / exact < 1e-3);
//! ```

pub mod aa_solver;
pub mod ca_control;
pub mod checkpoint;
pub mod collision;
pub mod color_gradient;
pub mod color_solver;
pub mod communicator;
pub mod contact_angle;
pub mod d3q19;
#[cfg(feature = "dense-reference")]
pub mod dense_solver;
pub mod domain_decomposition;
pub mod error;
pub mod forchheimer;
pub mod geometry;
pub mod interpolated_bounce_back;
pub mod lane_io;
pub mod lattice_units;
#[cfg(feature = "mpi")]
pub mod mpi_communicator;
pub mod mrt_moments;
pub mod permeability;
pub mod scaling_model;
pub mod slab_input;
pub mod sparse_lattice;
pub mod stencil;
pub mod two_phase;

pub use error::{Error, Result};
