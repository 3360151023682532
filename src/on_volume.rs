//! One entry point per purpose, each taking a labelled [`Volume`]: what a Rust user calls to get
//! the number a CLI command prints, without assembling masks, distance maps and unit conversions.
//!
//! Each function reads the pore phase from the volume's legend and the voxel size from its
//! metadata (physical units where the volume has them, voxels otherwise), and hands off to the
//! purpose module that holds the algorithm ([`crate::metrics`], [`crate::analysis`],
//! [`crate::lbm`]); the CLI commands and the scene stages call the same modules. The options are
//! the modules' own structs, with defaults.
//!
//! | purpose | function | algorithm |
//! |---|---|---|
//! | gray CT → labels | [`segment`] | denoise, global threshold (Otsu, multi-Otsu, manual, hysteresis) |
//! | porosity | [`porosity`] | voxel count; 6-connected clusters for the connected porosity |
//! | pore sizes | [`pore_sizes`] | exact Euclidean distance map, local thickness (maximal inscribed spheres) |
//! | capillary drainage | [`drainage`] | invasion sequence of inscribed spheres from the inlet faces |
//! | pore network | [`skeleton`] | Lee–Kashyap–Chu thinning, bodies at the skeleton's junctions |
//! | structure | [`structure`] | two-point correlation, porosity profiles, specific surface |
//! | REV | [`rev`] | porosity in growing windows (REV) and its spread over many windows (sREV) |
//! | permeability | [`permeability`] | D3Q19 lattice Boltzmann, body force, Darcy's law |
//!
//! ```
//! use rockvox::generate::GeneratorSpec;
//! use rockvox::io::{LengthUnit, VoxelSize};
//! // A 6-voxel tube through solid, 2 µm voxels.
//! let spec = GeneratorSpec::Tube { radius: 6.0, length: 8, wall: 1 };
//! let (vol, _) = spec.generate(VoxelSize::isotropic(2.0, LengthUnit::Um)).unwrap();
//! let phi = rockvox::on_volume::porosity(&vol).unwrap();
//! let sizes = rockvox::on_volume::pore_sizes(&vol, Default::default()).unwrap();
//! assert!(phi.total > 0.3 && sizes.distribution.mean_radius_voxels > 2.0);
//! ```

use crate::analysis::network::Network;
use crate::analysis::pore_size::{self, InvasionOptions, InvasionResult, PoreSizeDistribution};
use crate::analysis::rev::{RevOptions, RevStudy};
use crate::analysis::structure::Structure;
use crate::error::{fail, Result};
use crate::metrics::Porosity;
use ndarray::Array3;
use rockvox_io::{LengthUnit, Volume};
use rockvox_lbm::permeability::{PermeabilityConfig, PermeabilityResult};
use rockvox_morphology::thickness::Radii;

pub use crate::segment::segment;

/// The pore mask, refused when the volume holds no pore voxel (`what` names the analysis).
fn pore_of(vol: &Volume, what: &str) -> Result<Array3<bool>> {
    let pore = crate::metrics::pore_mask(vol)?;
    if !pore.iter().any(|&p| p) {
        fail!("no pore voxel in the volume: nothing for {what}; check the label map (--labels)");
    }
    Ok(pore)
}

/// Total, connected and face-connected porosity, cluster count and phase fractions.
///
/// Algorithm: the pore voxels over all voxels; 6-connected labelling of the pore space for the
/// clusters that span each axis and those that touch any face.
///
/// ```
/// use rockvox::io::{Legend, Volume, VoxelSize};
/// // A slab of pore (label 0) between two solid layers (label 1): φ = 1/2, and it spans x and y.
/// let labels = ndarray::Array3::from_shape_fn((4, 5, 5), |(z, _, _)| if z == 1 || z == 2 { 0u8 } else { 1 });
/// let vol = Volume::labels(labels, Legend::default(), VoxelSize::default());
/// let p = rockvox::on_volume::porosity(&vol).unwrap();
/// assert_eq!(p.total, 0.5);
/// assert_eq!(p.connected, [0.5, 0.5, 0.0]);
/// ```
pub fn porosity(vol: &Volume) -> Result<Porosity> {
    let pore = crate::metrics::pore_mask(vol)?;
    let comps = crate::metrics::pore_components(&pore);
    Ok(crate::metrics::porosity(vol, &comps)?)
}

/// The local thickness map and the volume-weighted pore-size distribution it gives.
#[derive(Clone, Debug)]
pub struct PoreSizes {
    /// Per voxel, the radius (voxels) of the largest inscribed sphere that covers it; 0 in solid.
    pub thickness: Array3<f32>,
    pub distribution: PoreSizeDistribution,
}

/// Pore sizes by maximal inscribed spheres.
///
/// Algorithm: the exact squared Euclidean distance to the solid (separable, Felzenszwalb–
/// Huttenlocher), then the local thickness: every pore voxel takes the largest sphere centred in
/// the pore space that covers it ([`Radii::Exact`] radii, or the faster integer radii). The
/// distribution is by volume, in voxels and, with a physical voxel size, in µm.
///
/// ```
/// use rockvox::io::{Legend, Volume, VoxelSize};
/// use rockvox::morphology::thickness::Radii;
/// // A slit 6 voxels wide: the inscribed spheres have radius 3 everywhere.
/// let labels = ndarray::Array3::from_shape_fn((8, 16, 16), |(z, _, _)| if (1..7).contains(&z) { 0u8 } else { 1 });
/// let vol = Volume::labels(labels, Legend::default(), VoxelSize::default());
/// let s = rockvox::on_volume::pore_sizes(&vol, Radii::Exact).unwrap();
/// assert!((s.distribution.median_radius_voxels - 3.0).abs() <= 0.5);
/// ```
pub fn pore_sizes(vol: &Volume, radii: Radii) -> Result<PoreSizes> {
    let pore = pore_of(vol, "pore sizes")?;
    let d2 = pore_size::solid_distance2(&pore);
    let thickness = pore_size::thickness(&pore, &d2, radii);
    let um = vol.meta.voxel_size.in_unit(LengthUnit::Um).map(|v| v.x);
    let distribution = pore_size::pore_size_distribution(&thickness, &pore, um, radii);
    Ok(PoreSizes { thickness, distribution })
}

/// Primary drainage as an invasion sequence: the capillary-pressure curve and the state of every
/// step.
///
/// Algorithm: the non-wetting fluid enters from `o.inlets` and takes, at each pressure, every pore
/// voxel covered by an inscribed sphere of the matching radius that it can reach through
/// spheres at least as large; wetting fluid cut off from every `o.outlets` face is trapped.
/// P_c = 2σ cos θ / r. `o.voxel_m` unset: the volume's voxel size is used where it is physical
/// (cubic voxels only: the distance map is in voxels).
///
/// ```
/// use rockvox::io::{Legend, Volume, VoxelSize, LengthUnit};
/// use rockvox::analysis::pore_size::InvasionOptions;
/// // A channel 5 voxels square along x, 10 µm voxels: drained at the entry pressure of its
/// // inscribed radius.
/// let labels = ndarray::Array3::from_shape_fn((9, 9, 12), |(z, y, _)| if (2..7).contains(&z) && (2..7).contains(&y) { 0u8 } else { 1 });
/// let vol = Volume::labels(labels, Legend::default(), VoxelSize::isotropic(10.0, LengthUnit::Um));
/// let r = rockvox::on_volume::drainage(&vol, &InvasionOptions::default()).unwrap();
/// let last = r.curve.points.last().unwrap();
/// assert!(last.s_w < 0.5 && last.pc_pa.unwrap() > 0.0);
/// ```
pub fn drainage(vol: &Volume, o: &InvasionOptions) -> Result<InvasionResult> {
    let pore = pore_of(vol, "a drainage")?;
    let d2 = pore_size::solid_distance2(&pore);
    let mut o = o.clone();
    if o.voxel_m.is_none() {
        o.voxel_m = crate::flow_output::voxel_metres(&vol.meta)?;
    }
    pore_size::invasion_drainage(&pore, &d2, None, &o)
}

/// The pore network: a skeleton of the pore space, its bodies and throats with their radii.
///
/// Algorithm: Lee–Kashyap–Chu 3D thinning to a one-voxel skeleton; pore bodies (maximal
/// inscribed spheres) where its branches meet, throats at the narrowest point of each branch.
///
/// ```
/// use rockvox::io::{Legend, Volume, VoxelSize};
/// // Two 7 × 7 channels crossing in the middle: one body, joined by four throats to the faces.
/// let labels = ndarray::Array3::from_shape_fn((9, 31, 31), |(z, y, x)| {
///     if (1..8).contains(&z) && ((12..19).contains(&y) || (12..19).contains(&x)) { 0u8 } else { 1 }
/// });
/// let vol = Volume::labels(labels, Legend::default(), VoxelSize::default());
/// let net = rockvox::on_volume::skeleton(&vol).unwrap();
/// assert_eq!(net.report.bodies, 1);
/// assert_eq!(net.report.coordination_counts[4], 1);
/// ```
pub fn skeleton(vol: &Volume) -> Result<Network> {
    let pore = pore_of(vol, "a skeleton")?;
    let (sp, _) = crate::analysis::spacing_um(vol);
    Ok(crate::analysis::network::network(&pore, sp))
}

/// Two-point correlation along each axis up to `max_lag` voxels (default a quarter of the
/// smallest side), porosity profiles and the specific surface.
///
/// ```
/// use rockvox::io::{Legend, Volume, VoxelSize};
/// // Alternating pore and solid layers along z, 2 voxels each: S₂ along z returns to φ at lag 4.
/// let labels = ndarray::Array3::from_shape_fn((16, 8, 8), |(z, _, _)| ((z / 2) % 2) as u8);
/// let vol = Volume::labels(labels, Legend::default(), VoxelSize::default());
/// let s = rockvox::on_volume::structure(&vol, Some(4)).unwrap();
/// assert!((s.two_point[2][4] - 0.5).abs() < 1e-9);
/// ```
pub fn structure(vol: &Volume, max_lag: Option<usize>) -> Result<Structure> {
    let pore = crate::metrics::pore_mask(vol)?;
    if !pore.iter().any(|&p| p) || pore.iter().all(|&p| p) {
        fail!("the volume is all one phase; structure metrics need both pore and solid");
    }
    let (nz, ny, nx) = pore.dim();
    let lag = max_lag.unwrap_or((nx.min(ny).min(nz) / 4).max(1));
    let (sp, _) = crate::analysis::spacing_um(vol);
    Ok(crate::analysis::structure::structure(&pore, sp, lag))
}

/// The porosity REV and sREV: the porosity of centred windows of growing diameter, and the mean
/// and spread over many windows of each diameter, with the diameter where the spread (std/mean)
/// falls below `o.threshold`.
///
/// ```
/// use rockvox::io::{Legend, Volume, VoxelSize};
/// use rockvox::analysis::rev::RevOptions;
/// // A fine checkerboard is homogeneous at every window size: φ = 1/2 throughout.
/// let labels = ndarray::Array3::from_shape_fn((24, 24, 24), |(z, y, x)| ((x + y + z) % 2) as u8);
/// let vol = Volume::labels(labels, Legend::default(), VoxelSize::default());
/// let st = rockvox::on_volume::rev(&vol, &RevOptions { diameters: vec![6, 12], ..Default::default() }).unwrap();
/// assert!(st.srev.iter().all(|p| (p.mean - 0.5).abs() < 0.05));
/// ```
pub fn rev(vol: &Volume, o: &RevOptions) -> Result<RevStudy> {
    let pore = crate::metrics::pore_mask(vol)?;
    let (sp, _) = crate::analysis::spacing_um(vol);
    crate::analysis::rev::rev_study(pore.mapv(|p| p as u8 as f32).view(), o, sp[0])
}

/// Absolute permeability along `axes` (0 x, 1 y, 2 z; all three give the tensor).
///
/// Algorithm: single-phase D3Q19 lattice Boltzmann (TRT by default) on the percolating pore
/// cluster of each axis, periodic faces, a body force along the axis, halfway bounce-back;
/// run to a steady flux and converted by Darcy's law. k is in m² and mD where the voxel size is
/// physical, in voxels² otherwise (non-cubic voxels are refused); its convergence error is reported
/// (`expected_convergence_error`), the resolution error comes on top (docs/flow.md).
///
/// ```
/// use rockvox::io::{Legend, Volume, VoxelSize, LengthUnit};
/// use rockvox::lbm::permeability::PermeabilityConfig;
/// // A slit 8 voxels wide between walls normal to z, 1 µm voxels: k = h²/12 per pore voxel.
/// let labels = ndarray::Array3::from_shape_fn((10, 2, 2), |(z, _, _)| if (1..9).contains(&z) { 0u8 } else { 1 });
/// let vol = Volume::labels(labels, Legend::default(), VoxelSize::isotropic(1.0, LengthUnit::Um));
/// let r = rockvox::on_volume::permeability(&vol, &[0], &PermeabilityConfig::default()).unwrap();
/// let k_m2 = r.axes[0].k.m2 * 10.0 / 8.0; // per pore voxel
/// let exact = 64e-12 / 12.0;
/// assert!((k_m2 - exact).abs() / exact < 0.01);
/// ```
pub fn permeability(vol: &Volume, axes: &[usize], cfg: &PermeabilityConfig) -> Result<PermeabilityResult> {
    let pore = pore_of(vol, "a flow")?;
    let voxel_m = crate::flow_output::voxel_metres(&vol.meta)?;
    let (r, _) = rockvox_lbm::permeability::permeability_tensor(&pore, axes, voxel_m, cfg, false)?;
    Ok(r)
}
