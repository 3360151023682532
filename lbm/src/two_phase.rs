//! One two-phase simulation from a given fluid distribution: the protocol around
//! [`ColorSolver`](crate::color_solver::ColorSolver) (parameters from user quantities, checks, steady state, divergence, results).
//! The relative-permeability protocol builds on this.
//!
//! ```
//! use ndarray::Array3;
//! use rockvox_lbm::two_phase::{simulate, TwoPhaseConfig};
//! // A slit between walls normal to z, fully water-wet, oil in the middle third.
//! let pore = Array3::from_shape_fn((32, 2, 2), |(z, _, _)| (1..31).contains(&z));
//! let oil = Array3::from_shape_fn((32, 2, 2), |(z, _, _)| (11..21).contains(&z));
//! let cfg = TwoPhaseConfig { contact_angle_deg: 0.0, force: [1e-6, 0.0, 0.0], periodic: [true, true, false], max_steps: 4000, ..Default::default() };
//! let r = simulate(pore.view(), oil.view(), &cfg, |_| {}).unwrap();
//! let last = r.checks.last().unwrap();
//! assert!((last.s_w - 2.0 / 3.0).abs() < 1e-3);          // each fluid's volume is kept
//! // The oil core moves faster than the water films on the walls.
//! assert!(last.q_n[0] / (1.0 - last.s_w) > last.q_w[0] / last.s_w);
//! ```

use crate::error::{fail, Error, ParseError, Result};
use crate::collision::Real;
use crate::color_gradient::{ColorParams, Relaxation, ViscosityMixing, SIGMA_PER_ALPHA};
use crate::color_solver::{PhaseSums, Wetting};
use crate::communicator::{Communicator, Solo};
use crate::domain_decomposition::DecomposedColor;
use crate::contact_angle::{angle_for_phi_s, phi_s_for_angle};
use crate::permeability::{aitken, Convergence, Precision};
use crate::slab_input::PoreLayers;
use ndarray::{Array3, ArrayView3};
use serde::Serialize;
use std::time::Instant;

/// A two-phase run's settings, in lattice units except the contact angle.
#[derive(Clone, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct TwoPhaseConfig {
    /// Interfacial tension parameter (σ = [`SIGMA_PER_ALPHA`]·α).
    pub alpha: f64,
    /// Segregation parameter β ∈ (0, 1].
    pub beta: f64,
    /// Relaxation time of the wetting fluid.
    pub tau_w: f64,
    /// M = μ_n/μ_w.
    pub viscosity_ratio: f64,
    pub mixing: ViscosityMixing,
    /// Contact angle through the wetting fluid, degrees (0 water-wet … 180 oil-wet), turned into
    /// the wall value φ_s by the calibration ([`crate::contact_angle`]).
    pub contact_angle_deg: f64,
    /// Mixed wettability: angles drawn uniformly from this range instead of the one angle,
    /// per solid grain or per solid voxel ([`MixedWettability`]).
    #[serde(default)]
    pub mixed: Option<MixedWettability>,
    /// Body force on both fluids, x y z.
    pub force: [f64; 3],
    /// The momentum collision: MRT (the default, as the seed's model) or TRT (faster; its own
    /// contact-angle calibration, [`crate::contact_angle::calibration`]).
    #[serde(default)]
    pub relaxation: Relaxation,
    pub periodic: [bool; 3],
    pub max_steps: u64,
    pub check_interval: u64,
    /// Steady when S_w and each phase's flux along the force (without a force: the largest
    /// velocity) change by less than `tol` (fluxes relative to the total) over each of three
    /// consecutive check intervals; 0: run `max_steps`.
    pub tol: f64,
    pub precision: Precision,
    /// Capillary-number control: `force` is the starting force (its direction is kept) and is
    /// adjusted between checks until Ca reaches the target ([`crate::ca_control`]); the run is
    /// steady only once it has.
    #[serde(default)]
    pub ca_control: Option<crate::ca_control::CaControl>,
    /// `plain`: the steady test on the measured fluxes. `extrapolated`: also on their Aitken
    /// limits (three checks, a monotone contracting approach with a gap under 1 %), whichever
    /// passes first, the point's fluxes then taken from the limits ([`TwoPhaseResult::extrapolated`]).
    #[serde(default = "plain")]
    pub convergence: Convergence,
}

fn plain() -> Convergence {
    Convergence::Plain
}

/// [`aitken`]'s limit of three equally spaced values, kept when it lies within `max_gap` (of
/// `scale`) of the last.
fn aitken3(a: f64, b: f64, c: f64, scale: f64, max_gap: f64) -> Option<f64> {
    aitken(a, b, c).filter(|e| (e - c).abs() < max_gap * scale)
}

/// The phase fluxes along the force extrapolated to steady state, and the gap from the last
/// measured ones (relative to the total flux).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct ExtrapolatedFlux {
    pub q_w: f64,
    pub q_n: f64,
    pub gap: f64,
}

impl Default for TwoPhaseConfig {
    fn default() -> Self {
        TwoPhaseConfig {
            alpha: 5e-3,
            beta: 0.95,
            tau_w: 1.0,
            viscosity_ratio: 1.0,
            mixing: ViscosityMixing::Harmonic,
            contact_angle_deg: 90.0,
            mixed: None,
            force: [0.0; 3],
            relaxation: Relaxation::Mrt,
            periodic: [true; 3],
            max_steps: 20_000,
            check_interval: 500,
            tol: 1e-4,
            precision: Precision::F64,
            ca_control: None,
            convergence: Convergence::Plain,
        }
    }
}

/// A mixed-wet solid: one contact angle per solid grain (6-connected solid component) or per
/// solid voxel, from `source`. Each draw is a hash of the seed and the grain or voxel index, so
/// the map is the same on any thread count.
#[derive(Clone, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct MixedWettability {
    pub source: AngleSource,
    pub per: WettabilityUnit,
    pub seed: u64,
}

/// Where a mixed-wet map's angles come from.
#[derive(Clone, Debug, PartialEq, Serialize, serde::Deserialize)]
#[serde(tag = "from", rename_all = "lowercase")]
pub enum AngleSource {
    /// Drawn uniformly from `[min_deg, max_deg]` (e.g. the seed's measured 8.6°–104.2°).
    Uniform { min_deg: f64, max_deg: f64 },
    /// Measured at points of the same grid, e.g. along the contact line of a segmented
    /// three-phase CT (`rockvox analyze contact-angle`'s `contact_points.csv`).
    Measured(MeasuredAngles),
    /// A dense map: an angle per voxel of the same grid.
    Map(AngleMap),
}

/// A contact angle per voxel of the simulated grid, degrees, C order (z, y, x) with `shape`
/// (nz, ny, nx). A value outside 0–180° (NaN, or 255 in a byte image) means none.
///
/// Per voxel, every wall voxel (a solid voxel next to the pore space, 26-neighbours) takes its own
/// value and must have one. Per grain, a grain takes the mean of its solid voxels' values, and a
/// grain without any draws one of the map's values. Solid voxels away from the pore space touch no
/// fluid; they take the mean.
///
/// Serialized as a summary (shape, count of values, mean and a fingerprint), which keys a
/// checkpoint; it cannot be read back from that summary.
#[derive(Clone, Debug, PartialEq)]
pub struct AngleMap {
    pub shape: [usize; 3],
    pub angles_deg: Vec<f32>,
}

impl AngleMap {
    fn has(a: f32) -> bool {
        (0.0..=180.0).contains(&a)
    }
    fn values(&self) -> impl Iterator<Item = f64> + '_ {
        self.angles_deg.iter().filter(|a| Self::has(**a)).map(|&a| a as f64)
    }
    fn check(&self) -> Result<()> {
        if self.shape.iter().product::<usize>() != self.angles_deg.len() {
            fail!(Parameter, "contact-angle map: {} values for a {} × {} × {} grid", self.angles_deg.len(), self.shape[2], self.shape[1], self.shape[0]);
        }
        if self.values().next().is_none() {
            fail!(Parameter, "contact-angle map: no voxel holds an angle in 0–180°");
        }
        Ok(())
    }
}

impl AngleMap {
    /// The part of the map at `range` along `axis` (0 x, 1 y, 2 z): the map of a sub-volume cut
    /// from its grid.
    pub fn slab(&self, axis: usize, range: std::ops::Range<usize>) -> Result<AngleMap> {
        let len = [self.shape[2], self.shape[1], self.shape[0]][axis.min(2)];
        if axis > 2 || range.start >= range.end || range.end > len {
            fail!(Parameter, "contact-angle map: slab {}..{} along axis {axis} of a {} × {} × {} grid", range.start, range.end, self.shape[2], self.shape[1], self.shape[0]);
        }
        let a = ndarray::ArrayView3::from_shape((self.shape[0], self.shape[1], self.shape[2]), &self.angles_deg).expect("the map's shape");
        let cut = a.slice_axis(ndarray::Axis(2 - axis), ndarray::Slice::from(range)).as_standard_layout().into_owned();
        let (nz, ny, nx) = cut.dim();
        Ok(AngleMap { shape: [nz, ny, nx], angles_deg: cut.into_raw_vec_and_offset().0 })
    }
}

impl Serialize for AngleMap {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct;
        let (mut sum, mut n) = (0.0, 0usize);
        for a in self.values() {
            sum += a;
            n += 1;
        }
        let mut h = 0xcbf29ce484222325u64;
        for b in self.shape.iter().flat_map(|d| (*d as u64).to_le_bytes()).chain(self.angles_deg.iter().flat_map(|a| a.to_le_bytes())) {
            h = (h ^ b as u64).wrapping_mul(0x100000001b3);
        }
        let mut st = s.serialize_struct("AngleMap", 4)?;
        st.serialize_field("shape_xyz", &[self.shape[2], self.shape[1], self.shape[0]])?;
        st.serialize_field("count", &n)?;
        st.serialize_field("mean_deg", &(sum / n.max(1) as f64))?;
        st.serialize_field("fingerprint", &format!("{h:016x}"))?;
        st.end()
    }
}

impl<'de> serde::Deserialize<'de> for AngleMap {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        serde::de::IgnoredAny::deserialize(d)?;
        Err(serde::de::Error::custom("a contact-angle map is stored as a summary: read the map again"))
    }
}

/// Contact angles measured at points: `points[i]` (voxel coordinates x, y, z of the simulated
/// grid, on or next to the solid surface) has angle `angles_deg[i]`.
///
/// Per grain, a grain with measured points takes their mean; per voxel, each solid voxel that
/// borders the pore space takes the angle of the nearest measured point (nearest within the
/// grid: distances do not wrap across periodic faces). A grain without points
/// (per grain) draws its angle from the measured values, so the map keeps the measured
/// distribution where the CT saw no contact line.
///
/// Serialized as a summary (count, mean and a fingerprint of the values), which is what keys a
/// checkpoint; it cannot be read back from that summary.
#[derive(Clone, Debug, PartialEq)]
pub struct MeasuredAngles {
    pub points: Vec<[f64; 3]>,
    pub angles_deg: Vec<f64>,
}

impl MeasuredAngles {
    /// FNV-1a over the points' and angles' bits.
    fn fingerprint(&self) -> u64 {
        let mut h = 0xcbf29ce484222325u64;
        for v in self.points.iter().flatten().chain(&self.angles_deg) {
            for b in v.to_le_bytes() {
                h = (h ^ b as u64).wrapping_mul(0x100000001b3);
            }
        }
        h
    }
    fn check(&self) -> Result<()> {
        if self.points.is_empty() || self.points.len() != self.angles_deg.len() {
            fail!(Parameter, "measured contact angles: {} points and {} angles; give at least one point, each with its angle", self.points.len(), self.angles_deg.len());
        }
        if let Some(a) = self.angles_deg.iter().find(|a| !(0.0..=180.0).contains(*a)) {
            fail!(Parameter, "measured contact angle {a}°: angles lie in 0–180°");
        }
        Ok(())
    }
}

impl Serialize for MeasuredAngles {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct;
        let mean = self.angles_deg.iter().sum::<f64>() / self.angles_deg.len().max(1) as f64;
        let mut st = s.serialize_struct("MeasuredAngles", 3)?;
        st.serialize_field("count", &self.angles_deg.len())?;
        st.serialize_field("mean_deg", &mean)?;
        st.serialize_field("fingerprint", &format!("{:016x}", self.fingerprint()))?;
        st.end()
    }
}

impl<'de> serde::Deserialize<'de> for MeasuredAngles {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        serde::de::IgnoredAny::deserialize(d)?;
        Err(serde::de::Error::custom("measured contact angles are stored as a summary: read the points file again"))
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum WettabilityUnit {
    Grain,
    Voxel,
}

impl std::str::FromStr for WettabilityUnit {
    type Err = ParseError;
    fn from_str(s: &str) -> Result<Self, ParseError> {
        match s {
            "grain" => Ok(WettabilityUnit::Grain),
            "voxel" => Ok(WettabilityUnit::Voxel),
            o => Err(ParseError(format!("wettability unit '{o}': use grain or voxel"))),
        }
    }
}

/// A uniform number in [0, 1) from a seed and an index (splitmix64).
fn unit_hash(seed: u64, i: u64) -> f64 {
    let mut z = seed.wrapping_add(i.wrapping_mul(0x9e3779b97f4a7c15)).wrapping_add(0x9e3779b97f4a7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58476d1ce4e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d049bb133111eb);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64
}

impl MixedWettability {
    /// Uniform angles in `[min_deg, max_deg]`.
    pub fn uniform(min_deg: f64, max_deg: f64, per: WettabilityUnit, seed: u64) -> Self {
        MixedWettability { source: AngleSource::Uniform { min_deg, max_deg }, per, seed }
    }

    fn check(&self) -> Result<()> {
        match &self.source {
            AngleSource::Uniform { min_deg, max_deg } => {
                if !(0.0..=180.0).contains(min_deg) || !(0.0..=180.0).contains(max_deg) || min_deg > max_deg {
                    fail!(Parameter, "contact-angle range {min_deg}–{max_deg}°: needs 0 ≤ min ≤ max ≤ 180");
                }
                Ok(())
            }
            AngleSource::Measured(m) => m.check(),
            AngleSource::Map(m) => m.check(),
        }
    }

    /// The angle of every solid voxel of `pore`'s grid (degrees, C order; pore voxels 0).
    fn angles(&self, pore: ArrayView3<bool>, periodic: [bool; 3]) -> Result<Vec<f64>> {
        self.check()?;
        let solid = pore.mapv(|p| !p);
        let labels = match self.per {
            WettabilityUnit::Grain => Some(rockvox_morphology::connectivity::label(solid.view(), rockvox_morphology::connectivity::Connectivity::Six, periodic).labels),
            WettabilityUnit::Voxel => None,
        };
        let labels = labels.map(|l| l.as_standard_layout().into_owned());
        let lm = labels.as_ref().map(|l| l.as_slice().expect("standard layout"));
        let solid = solid.as_standard_layout();
        let sm = solid.as_slice().unwrap();
        let key = |i: usize| match lm {
            Some(l) => l[i] as u64,
            None => i as u64,
        };
        Ok(match &self.source {
            AngleSource::Uniform { min_deg, max_deg } => {
                (0..sm.len()).map(|i| if sm[i] { min_deg + (max_deg - min_deg) * unit_hash(self.seed, key(i)) } else { 0.0 }).collect()
            }
            AngleSource::Measured(m) => measured_angles(m, pore, sm, lm, periodic, self.seed)?,
            AngleSource::Map(m) => mapped_angles(m, pore, sm, lm, periodic, self.seed)?,
        })
    }

    /// The angles this wettability gives `pore`'s grid, as a map of that grid: each solid voxel
    /// its angle, pore voxels none. Cut by [`AngleMap::slab`] and taken per voxel, it gives a
    /// sub-volume the angles its voxels have in the whole image (a grain cut by the slab keeps
    /// its whole grain's angle, a draw is not drawn again).
    ///
    /// ```
    /// use rockvox_lbm::two_phase::{AngleSource, MixedWettability, WettabilityUnit};
    /// let pore = ndarray::Array3::from_shape_fn((8, 6, 6), |(z, y, x)| (x + y + z) % 3 != 0);
    /// let m = MixedWettability::uniform(20.0, 100.0, WettabilityUnit::Grain, 7);
    /// let whole = m.angle_map(pore.view(), [true; 3]).unwrap();
    /// let top = MixedWettability { source: AngleSource::Map(whole.slab(2, 4..8).unwrap()), per: WettabilityUnit::Voxel, seed: 7 };
    /// let slab = pore.slice(ndarray::s![4..8, .., ..]).to_owned();
    /// let (phi_s, mean_deg) = top.phi_s_map(slab.view(), [true; 3], Default::default()).unwrap();
    /// assert_eq!(phi_s.len(), slab.len());
    /// assert!((20.0..=100.0).contains(&mean_deg));
    /// ```
    pub fn angle_map(&self, pore: ArrayView3<bool>, periodic: [bool; 3]) -> Result<AngleMap> {
        let angles = self.angles(pore, periodic)?;
        let (nz, ny, nx) = pore.dim();
        let pore = pore.as_standard_layout();
        let pm = pore.as_slice().unwrap();
        Ok(AngleMap { shape: [nz, ny, nx], angles_deg: angles.iter().zip(pm).map(|(&a, &p)| if p { f32::NAN } else { a as f32 }).collect() })
    }

    /// The wall value φ_s of every voxel of `pore`'s grid (solid voxels get their angle's φ_s by
    /// the calibration of `relaxation`; pore voxels 0, unused), and the mean angle over the
    /// solid voxels.
    pub fn phi_s_map(&self, pore: ArrayView3<bool>, periodic: [bool; 3], relaxation: Relaxation) -> Result<(Vec<f32>, f64)> {
        let angles = self.angles(pore, periodic)?;
        let pore = pore.as_standard_layout();
        let (mut sum, mut count) = (0.0, 0usize);
        let mut map = vec![0f32; angles.len()];
        for (i, &is_pore) in pore.as_slice().unwrap().iter().enumerate() {
            if !is_pore {
                sum += angles[i];
                count += 1;
                map[i] = phi_s_for_angle(relaxation, angles[i])? as f32;
            }
        }
        Ok((map, if count > 0 { sum / count as f64 } else { f64::NAN }))
    }
}

/// Per solid voxel of the grid (C order, `solid`), the angle [`MeasuredAngles`] assigns it: per
/// grain (`labels`) the mean of the grain's points, else a draw from the measured values; per
/// voxel the nearest point's angle where the voxel borders the pore space, else the mean.
fn measured_angles(m: &MeasuredAngles, pore: ArrayView3<bool>, solid: &[bool], labels: Option<&[u32]>, periodic: [bool; 3], seed: u64) -> Result<Vec<f64>> {
    let (nz, ny, nx) = pore.dim();
    let dims = [nx, ny, nz];
    let at = |x: usize, y: usize, z: usize| (z * ny + y) * nx + x;
    let step = |c: usize, d: i64, ax: usize| axis_step(c, d, dims[ax], periodic[ax]);
    for (p, a) in m.points.iter().zip(&m.angles_deg) {
        if (0..3).any(|ax| !(p[ax] >= -0.5 && p[ax] < dims[ax] as f64 - 0.5)) {
            fail!(Parameter, "measured contact angle {a}° at ({}, {}, {}): outside the {nx} × {ny} × {nz} grid; the points must be voxel coordinates x, y, z of the simulated image", p[0], p[1], p[2]);
        }
    }
    let mean = m.angles_deg.iter().sum::<f64>() / m.angles_deg.len() as f64;
    let mut out = vec![0.0; solid.len()];
    match labels {
        Some(l) => {
            // Each point goes to the grain of its nearest solid voxel in the 3³ block around it.
            let mut acc: std::collections::HashMap<u32, (f64, usize)> = std::collections::HashMap::new();
            for (p, a) in m.points.iter().zip(&m.angles_deg) {
                let c = [p[0].round() as usize, p[1].round() as usize, p[2].round() as usize];
                let mut best: Option<(f64, usize)> = None;
                for dz in -1..=1 {
                    for dy in -1..=1 {
                        for dx in -1..=1 {
                            let (Some(x), Some(y), Some(z)) = (step(c[0], dx, 0), step(c[1], dy, 1), step(c[2], dz, 2)) else { continue };
                            let i = at(x, y, z);
                            let d2 = (c[0] as f64 + dx as f64 - p[0]).powi(2) + (c[1] as f64 + dy as f64 - p[1]).powi(2) + (c[2] as f64 + dz as f64 - p[2]).powi(2);
                            if solid[i] && best.is_none_or(|b| d2 < b.0) {
                                best = Some((d2, i));
                            }
                        }
                    }
                }
                if let Some((_, i)) = best {
                    let e = acc.entry(l[i]).or_insert((0.0, 0));
                    e.0 += a;
                    e.1 += 1;
                }
            }
            grain_angles(&acc, l, solid, m.angles_deg.clone(), seed, &mut out);
        }
        None => {
            use kiddo::{KdTree, SquaredEuclidean};
            let mut tree: KdTree<f64, 3> = KdTree::with_capacity(m.points.len());
            for (k, p) in m.points.iter().enumerate() {
                tree.add(p, k as u64);
            }
            for z in 0..nz {
                for y in 0..ny {
                    for x in 0..nx {
                        let i = at(x, y, z);
                        if !solid[i] {
                            continue;
                        }
                        out[i] = if borders_pore(solid, dims, periodic, [x, y, z]) { m.angles_deg[tree.nearest_one::<SquaredEuclidean>(&[x as f64, y as f64, z as f64]).item as usize] } else { mean };
                    }
                }
            }
        }
    }
    Ok(out)
}

/// Per solid voxel, its grain's mean angle where `sums` holds the grain (sum, count), else a
/// seeded draw of one of `values` (the measured or mapped angles), written into `out`.
fn grain_angles(sums: &std::collections::HashMap<u32, (f64, usize)>, labels: &[u32], solid: &[bool], mut values: Vec<f64>, seed: u64, out: &mut [f64]) {
    values.sort_by(f64::total_cmp);
    let draw = |k: u64| values[((unit_hash(seed, k) * values.len() as f64) as usize).min(values.len() - 1)];
    for i in 0..solid.len() {
        if solid[i] {
            out[i] = match sums.get(&labels[i]) {
                Some(&(s, n)) => s / n as f64,
                None => draw(labels[i] as u64),
            };
        }
    }
}

/// The coordinate `c + d` along an axis of `n` voxels, wrapped where `periodic`, `None` off a
/// closed face.
fn axis_step(c: usize, d: i64, n: usize, periodic: bool) -> Option<usize> {
    let v = c as i64 + d;
    if v >= 0 && v < n as i64 {
        Some(v as usize)
    } else if periodic {
        Some(v.rem_euclid(n as i64) as usize)
    } else {
        None
    }
}

/// Whether the voxel at `c` (x, y, z) of a grid of `dims` (nx, ny, nz) has a pore voxel among its
/// 26 neighbours (wrapped where periodic).
fn borders_pore(solid: &[bool], dims: [usize; 3], periodic: [bool; 3], c: [usize; 3]) -> bool {
    let step = |v: usize, d: i64, ax: usize| axis_step(v, d, dims[ax], periodic[ax]);
    for dz in -1..=1 {
        for dy in -1..=1 {
            for dx in -1..=1 {
                if let (Some(a), Some(b), Some(z)) = (step(c[0], dx, 0), step(c[1], dy, 1), step(c[2], dz, 2)) {
                    if !solid[(z * dims[1] + b) * dims[0] + a] {
                        return true;
                    }
                }
            }
        }
    }
    false
}

/// Per solid voxel of the grid, the angle an [`AngleMap`] assigns it (see there).
fn mapped_angles(m: &AngleMap, pore: ArrayView3<bool>, solid: &[bool], labels: Option<&[u32]>, periodic: [bool; 3], seed: u64) -> Result<Vec<f64>> {
    let (nz, ny, nx) = pore.dim();
    if m.shape != [nz, ny, nx] {
        fail!(Parameter, "contact-angle map is {} × {} × {} voxels, the simulated image {nx} × {ny} × {nz}: give a map of the same grid", m.shape[2], m.shape[1], m.shape[0]);
    }
    let (sum, count) = m.values().fold((0.0, 0usize), |(s, n), a| (s + a, n + 1));
    let mean = sum / count as f64;
    let mut out = vec![0.0; solid.len()];
    match labels {
        Some(l) => {
            let mut acc: std::collections::HashMap<u32, (f64, usize)> = std::collections::HashMap::new();
            for (i, &a) in m.angles_deg.iter().enumerate() {
                if solid[i] && AngleMap::has(a) {
                    let e = acc.entry(l[i]).or_insert((0.0, 0));
                    e.0 += a as f64;
                    e.1 += 1;
                }
            }
            grain_angles(&acc, l, solid, m.values().collect(), seed, &mut out);
        }
        None => {
            for z in 0..nz {
                for y in 0..ny {
                    for x in 0..nx {
                        let i = (z * ny + y) * nx + x;
                        if !solid[i] {
                            continue;
                        }
                        let a = m.angles_deg[i];
                        out[i] = if AngleMap::has(a) {
                            a as f64
                        } else if borders_pore(solid, [nx, ny, nz], periodic, [x, y, z]) {
                            fail!(Parameter, "contact-angle map: wall voxel ({x}, {y}, {z}) has no angle ({a}); per voxel every solid voxel next to the pore space needs one (or use per grain)");
                        } else {
                            mean
                        };
                    }
                }
            }
        }
    }
    Ok(out)
}

impl TwoPhaseConfig {
    /// A clear message for settings that cannot run, before anything is computed.
    pub fn check(&self) -> Result<()> {
        if self.check_interval == 0 || self.max_steps == 0 {
            fail!(Parameter, "max_steps {} and check_interval {} must both be positive", self.max_steps, self.check_interval);
        }
        if !(self.viscosity_ratio > 0.0 && self.viscosity_ratio.is_finite()) {
            fail!(Parameter, "viscosity ratio {}: must be positive", self.viscosity_ratio);
        }
        phi_s_for_angle(self.relaxation, self.contact_angle_deg)?;
        if !(self.alpha > 0.0) {
            fail!(Parameter, "alpha = {}: a two-phase run needs an interfacial tension, alpha > 0", self.alpha);
        }
        if let Some(c) = &self.ca_control {
            c.check()?;
            if self.force.iter().all(|&f| f == 0.0) {
                fail!(Parameter, "capillary-number control needs a starting force (its direction is kept)");
            }
        }
        if let Some(m) = &self.mixed {
            m.check()?;
        }
        self.params().check().map_err(|e| Error::Parameter(format!("{e} (τ_n = 0.5 + M (τ_w − 0.5): for M = {} adjust tau_w)", self.viscosity_ratio)))
    }
    pub fn params(&self) -> ColorParams {
        ColorParams { alpha: self.alpha, beta: self.beta, force: self.force, mixing: self.mixing, relaxation: self.relaxation, ..ColorParams::default().with_viscosity_ratio(self.tau_w, self.viscosity_ratio) }
    }
}

/// JSON has no NaN (serde writes it as null): read null back as NaN, so a checkpoint whose checks
/// hold a NaN (a phase with no bulk node has no pressure) resumes.
fn nan_if_null<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(<Option<f64> as serde::Deserialize>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// The state at one check (lattice units; fluxes are superficial: per voxel of the whole box).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct Check {
    pub step: u64,
    /// Wetting saturation by volume, Σ(1 − φ)/2 over pore nodes.
    #[serde(deserialize_with = "nan_if_null")]
    pub s_w: f64,
    pub q_w: [f64; 3],
    pub q_n: [f64; 3],
    /// Mean pressure of each phase's bulk (|φ| > 0.9) and their difference P_c = p_n − p_w.
    #[serde(deserialize_with = "nan_if_null")]
    pub p_w: f64,
    #[serde(deserialize_with = "nan_if_null")]
    pub p_n: f64,
    #[serde(deserialize_with = "nan_if_null")]
    pub p_c: f64,
    #[serde(deserialize_with = "nan_if_null")]
    pub max_u: f64,
    /// Capillary number μ_n u_t/σ with u_t the total superficial velocity along the force.
    #[serde(deserialize_with = "nan_if_null")]
    pub ca: f64,
    #[serde(deserialize_with = "nan_if_null")]
    pub mass_n: f64,
    #[serde(deserialize_with = "nan_if_null")]
    pub mass_w: f64,
    /// The body force during the interval that ended here (x y z).
    #[serde(default)]
    pub force: [f64; 3],
}

/// Dense fields at the end (`[z][y][x]`; φ is NaN in solid).
#[derive(Clone, Debug)]
pub struct TwoPhaseFields {
    pub phi: Array3<f32>,
    pub pressure: Array3<f32>,
    pub velocity: Array3<[f32; 3]>,
}

#[derive(Clone, Debug, Serialize)]
pub struct TwoPhaseResult {
    pub config: TwoPhaseConfig,
    /// The wall value used (with mixed wettability: that of the mean angle) and the angle the
    /// calibration gives it back.
    pub phi_s: f64,
    pub calibrated_angle_deg: f64,
    pub sigma: f64,
    pub checks: Vec<Check>,
    pub steady: bool,
    /// The capillary-number controller at the end (its force, updates, and whether the target
    /// was found unreachable); `None` without control.
    pub ca_control: Option<crate::ca_control::Controller>,
    /// With extrapolated convergence, the fluxes' limits at the last check where valid.
    pub extrapolated: Option<ExtrapolatedFlux>,
    pub steps: u64,
    pub seconds: f64,
    /// Million pore-node updates per second.
    pub mlups: f64,
    pub pore_nodes: usize,
    pub bytes_per_node: f64,
    #[serde(skip)]
    pub fields: Option<TwoPhaseFields>,
}

/// Where and how often a run saves its state, and whether it starts from the saved one.
#[derive(Clone, Debug)]
pub struct ColorCheckpoint {
    pub path: std::path::PathBuf,
    /// Save at the first check this many steps after the last save (None: by time only).
    pub every_steps: Option<u64>,
    /// Save at the first check this many seconds after the last save.
    pub every_s: f64,
    pub resume: bool,
}

/// Run one simulation from `nonwetting` (true: non-wetting fluid; the rest of `pore` wetting),
/// calling `on_check` at every check. Errors name the parameter to change: a diverging run stops
/// within one check interval.
pub fn simulate(pore: ArrayView3<bool>, nonwetting: ArrayView3<bool>, cfg: &TwoPhaseConfig, on_check: impl FnMut(&Check)) -> Result<TwoPhaseResult> {
    simulate_with(pore, nonwetting, cfg, None, on_check)
}

/// [`simulate`] with checkpoints: a resumed run continues bit for bit as the uninterrupted one
/// (the populations, the checks and the steady-state counter are saved; φ and the densities are
/// recomputed from the populations). A checkpoint is keyed by the geometry, the initial state and
/// every setting except `max_steps`, so a run may be resumed with a higher step limit.
pub fn simulate_with(pore: ArrayView3<bool>, nonwetting: ArrayView3<bool>, cfg: &TwoPhaseConfig, checkpoint: Option<&ColorCheckpoint>, on_check: impl FnMut(&Check)) -> Result<TwoPhaseResult> {
    simulate_on(pore, nonwetting, cfg, checkpoint, &Solo, on_check)
}

/// [`simulate_with`] with the lattice cut among the ranks of `comm` (slabs along z, see
/// [`crate::domain_decomposition`]): every rank calls it with the same arguments and gets the
/// same result, its fields gathered. Checkpoints are per rank (`PATH-rankRofP`).
pub fn simulate_on(pore: ArrayView3<bool>, nonwetting: ArrayView3<bool>, cfg: &TwoPhaseConfig, checkpoint: Option<&ColorCheckpoint>, comm: &dyn Communicator, on_check: impl FnMut(&Check)) -> Result<TwoPhaseResult> {
    if pore.dim() != nonwetting.dim() {
        fail!(Geometry, "phase volume {:?} differs from the pore volume {:?}", nonwetting.dim(), pore.dim());
    }
    simulate_layers(&pore, &nonwetting, cfg, checkpoint, comm, true, on_check)
}

/// [`simulate_on`] with each rank reading only its own layers of the pore space and of the
/// initial non-wetting fluid (a label volume's own fluids, read by layers: no rank holds the
/// whole image). The fields are gathered, on every rank, only when `fields` is set (they are the
/// whole domain's); a mixed-wet map (`cfg.mixed`) is drawn on the whole pore space, which every
/// rank then reads.
pub fn simulate_layers(pore: &dyn PoreLayers, nonwetting: &dyn PoreLayers, cfg: &TwoPhaseConfig, checkpoint: Option<&ColorCheckpoint>, comm: &dyn Communicator, fields: bool, mut on_check: impl FnMut(&Check)) -> Result<TwoPhaseResult> {
    simulate_dyn(pore, nonwetting, cfg, checkpoint, comm, fields, &mut on_check)
}

/// The body of [`simulate_layers`], not generic: the solver is compiled once, here, instead of
/// once more in every crate (and for every callback type) that runs a simulation.
#[inline(never)]
fn simulate_dyn(pore: &dyn PoreLayers, nonwetting: &dyn PoreLayers, cfg: &TwoPhaseConfig, checkpoint: Option<&ColorCheckpoint>, comm: &dyn Communicator, fields: bool, on_check: &mut dyn FnMut(&Check)) -> Result<TwoPhaseResult> {
    match cfg.precision {
        Precision::F32 => run::<f32>(pore, nonwetting, cfg, checkpoint, comm, fields, on_check),
        Precision::F64 => run::<f64>(pore, nonwetting, cfg, checkpoint, comm, fields, on_check),
    }
}

/// The checkpoint key: the geometry, the initial state and every setting but `max_steps`. Each
/// layer is hashed apart and the layers' hashes in order, so every rank computes the key from
/// its own layers and the key does not depend on how they are shared out.
fn run_key(pore: &dyn PoreLayers, nonwetting: &dyn PoreLayers, owned: std::ops::Range<usize>, cfg: &TwoPhaseConfig, comm: &dyn Communicator) -> Result<String> {
    let (p, n) = (pore.layers(owned.clone())?, nonwetting.layers(owned)?);
    let mine: Vec<u8> = p
        .outer_iter()
        .zip(n.outer_iter())
        .flat_map(|(pl, nl)| {
            let mut h = crate::checkpoint::RunKey::new();
            for (&a, &b) in pl.iter().zip(nl.iter()) {
                h.byte(a as u8 | (b as u8) << 1);
            }
            h.value().to_le_bytes()
        })
        .collect();
    let mut h = crate::checkpoint::RunKey::new();
    let (nz, ny, nx) = pore.shape();
    for d in [nz, ny, nx] {
        h.u64(d as u64);
    }
    for b in comm.all_gather(&mine)? {
        h.bytes(&b);
    }
    let c = TwoPhaseConfig { max_steps: 0, ..cfg.clone() };
    // The settings, the calibration that turns angles into φ_s, and the checkpoint's layout.
    h.json(&serde_json::json!({ "config": c, "calibration": crate::contact_angle::calibration(cfg.relaxation), "layout": 2 }));
    Ok(h.finish("colour"))
}

#[allow(clippy::too_many_arguments)]
fn run<T: Real>(pore: &dyn PoreLayers, nonwetting: &dyn PoreLayers, cfg: &TwoPhaseConfig, checkpoint: Option<&ColorCheckpoint>, comm: &dyn Communicator, want_fields: bool, mut on_check: impl FnMut(&Check)) -> Result<TwoPhaseResult> {
    cfg.check()?;
    let rx = cfg.relaxation;
    let mut phi_s = phi_s_for_angle(rx, cfg.contact_angle_deg)?;
    let params = cfg.params();
    let (nz, ny, nx) = pore.shape();
    let wetting = match &cfg.mixed {
        None => Wetting::Uniform(phi_s),
        Some(m) => {
            let (map, mean) = m.phi_s_map(pore.layers(0..nz)?.view(), cfg.periodic, rx)?;
            // No solid voxel: only the faces, at the uniform angle.
            if mean.is_finite() {
                phi_s = phi_s_for_angle(rx, mean)?;
            }
            // Links through a non-periodic face see the mean.
            Wetting::PerVoxel { phi_s: map, face: phi_s }
        }
    };
    let mut d = DecomposedColor::<T>::from_layers(pore, nonwetting, cfg.periodic, &wetting, params, comm)?;
    let voxels = (nz * ny * nx) as f64;
    // Every node of the whole domain; `s` is this rank's part.
    let n_local = d.solver.lattice().len();
    let n = d.global_nodes();
    let nodes = n as f64;
    // One checkpoint file per rank (`PATH-rankRofP`), resumable on any number of ranks.
    let cp_path = checkpoint.map(|c| c.path.clone());
    let node_voxels = if checkpoint.is_some() { d.sub.global_voxels(d.solver.lattice()) } else { Vec::new() };
    let sigma = SIGMA_PER_ALPHA * cfg.alpha;
    let mu_n = (params.tau_n - 0.5) / 3.0;
    let fmag = cfg.force.iter().map(|f| f * f).sum::<f64>().sqrt();
    let dir = if fmag > 0.0 { cfg.force.map(|f| f / fmag) } else { [0.0; 3] };
    let mut checks: Vec<Check> = Vec::new();
    let mut calm = 0;
    let mut control = cfg.ca_control.map(|c| crate::ca_control::Controller::new(c, fmag));
    let key = run_key(pore, nonwetting, d.sub.z.clone(), cfg, comm)?;
    if let (Some(cp), Some(path)) = (checkpoint.filter(|c| c.resume), cp_path.as_ref()) {
        let stride = d.solver.lattice().stride();
        let s = &mut d.solver;
        let mut state = s.state();
        if let Some((step, _, extra)) = crate::checkpoint::load_nodes::<T>(path, &key, &mut state, stride, &node_voxels, comm)? {
            s.restore(step, &state)?;
            checks = serde_json::from_value(extra["checks"].clone()).map_err(|e| Error::Checkpoint { path: cp.path.clone(), why: format!("checkpoint checks unreadable ({e}); remove it or drop --resume") })?;
            calm = extra["calm"].as_u64().unwrap_or(0) as usize;
            if control.is_some() {
                let c: crate::ca_control::Controller = serde_json::from_value(extra["controller"].clone()).map_err(|e| Error::Checkpoint { path: cp.path.clone(), why: format!("checkpoint controller unreadable ({e}); remove it or drop --resume") })?;
                s.set_force(dir.map(|d| d * c.force));
                control = Some(c);
            }
        }
        let steps = crate::communicator::all_gather_f64(comm, &[s.steps() as f64])?;
        if steps.iter().any(|v| v[0] != s.steps() as f64) {
            fail!(Parameter, "the ranks' checkpoints are at different steps ({:?}): remove them, or resume with the files of one run", steps.iter().map(|v| v[0]).collect::<Vec<_>>());
        }
    }
    let s = &mut d;
    let (mut saved_step, mut saved_at) = (s.solver.steps(), Instant::now());
    let first_step = s.solver.steps();
    let t0 = Instant::now();
    let mut steady = calm >= 3;
    while !steady && s.solver.steps() < cfg.max_steps {
        // Checks stay on the grid of check_interval, so a run resumed with a higher step limit
        // checks where an uninterrupted one does.
        let todo = (cfg.check_interval - s.solver.steps() % cfg.check_interval).min(cfg.max_steps - s.solver.steps());
        for _ in 0..todo - 1 {
            s.step(false)?;
        }
        let sums: PhaseSums = s.step(true)?.unwrap();
        let max_u = sums.max_u2.sqrt();
        if !sums.finite || max_u > 0.3 {
            let what = if sums.finite { format!("max |u| = {max_u:.3}, lattice units") } else { "the velocity is no longer finite".to_string() };
            let force = control.as_ref().map_or(fmag, |c| c.force);
            fail!(Diverged, "diverged by step {} ({what}): {}", s.solver.steps(), divergence_advice(force, cfg));
        }
        let f = s.solver.fields();
        let (mut pw, mut nw, mut pn, mut nn) = (0.0, 0usize, 0.0, 0usize);
        for k in 0..n_local {
            let p = f.phi[k];
            if p > 0.9 {
                pn += f.pressure[k] as f64;
                nn += 1;
            } else if p < -0.9 {
                pw += f.pressure[k] as f64;
                nw += 1;
            }
        }
        if comm.size() > 1 {
            let all = crate::communicator::all_gather_f64(comm, &[pn, nn as f64, pw, nw as f64])?;
            (pn, nn, pw, nw) = all.iter().fold((0.0, 0, 0.0, 0), |a, v| (a.0 + v[0], a.1 + v[1] as usize, a.2 + v[2], a.3 + v[3] as usize));
        }
        let (p_n, p_w) = (if nn > 0 { pn / nn as f64 } else { f64::NAN }, if nw > 0 { pw / nw as f64 } else { f64::NAN });
        let q_n = sums.flux_n.map(|v| v / voxels);
        let q_w = sums.flux_w.map(|v| v / voxels);
        let ut: f64 = (0..3).map(|a| (q_n[a] + q_w[a]) * dir[a]).sum();
        let c = Check {
            step: s.solver.steps(),
            s_w: 1.0 - sums.volume_n / nodes,
            q_w,
            q_n,
            p_w,
            p_n,
            p_c: p_n - p_w,
            max_u,
            ca: mu_n * ut / sigma,
            mass_n: sums.mass_n,
            mass_w: sums.mass_w,
            force: s.solver.params().force,
        };
        if cfg.tol > 0.0 {
            if let Some(prev) = checks.last() {
                let along = |q: &[f64; 3]| (0..3).map(|a| q[a] * dir[a]).sum::<f64>();
                let scale = (along(&c.q_n).abs() + along(&c.q_w).abs()).max(1e-300);
                let dq = ((along(&c.q_n) - along(&prev.q_n)).abs() / scale).max((along(&c.q_w) - along(&prev.q_w)).abs() / scale);
                // Without a force nothing flows through: the relaxing interface is followed by
                // its largest velocity instead.
                let mut moving = if fmag > 0.0 { dq } else { (c.max_u - prev.max_u).abs() / c.max_u.max(1e-300) };
                if cfg.convergence == Convergence::Extrapolated && fmag > 0.0 {
                    if let Some((e, e0)) = limits(&checks, &c, &dir).zip(checks.len().checked_sub(1).and_then(|m| limits(&checks[..m], &checks[m], &dir))) {
                        moving = moving.min(((e.q_w - e0.q_w).abs().max((e.q_n - e0.q_n).abs())) / scale);
                    }
                }
                calm = if moving < cfg.tol && (c.s_w - prev.s_w).abs() < cfg.tol { calm + 1 } else { 0 };
            }
        }
        if let Some(ctl) = control.as_mut() {
            use crate::ca_control::Decision;
            let ut = c.ca * sigma / mu_n;
            let settled = checks.last().is_some_and(|p| {
                let ut0 = p.ca * sigma / mu_n;
                (ut - ut0).abs() <= ctl.control.settle * ut.abs().max(1e-300)
            });
            match ctl.update(c.ca, settled) {
                Decision::Force(f) => {
                    s.solver.set_force(dir.map(|d| d * f));
                    calm = 0;
                }
                Decision::Wait => calm = 0,
                Decision::Reached | Decision::Unreachable => {}
            }
        }
        on_check(&c);
        checks.push(c);
        steady = calm >= 3;
        if let (Some(cp), Some(path)) = (checkpoint, cp_path.as_ref()) {
            let due = cp.every_steps.is_some_and(|n| s.solver.steps() - saved_step >= n) || saved_at.elapsed().as_secs_f64() >= cp.every_s;
            // The first rank's clock decides for all, so that their checkpoints are of one step.
            if crate::communicator::any(comm, due && !steady && comm.rank() == 0)? {
                let extra = serde_json::json!({ "checks": checks, "calm": calm, "controller": control });
                crate::checkpoint::save_nodes(path, &key, s.solver.steps(), &[], extra, &s.solver.state(), s.solver.lattice().stride(), &node_voxels, comm)?;
                (saved_step, saved_at) = (s.solver.steps(), Instant::now());
            }
        }
    }
    let seconds = t0.elapsed().as_secs_f64();
    let extrapolated = match (cfg.convergence, checks.split_last()) {
        (Convergence::Extrapolated, Some((last, rest))) if fmag > 0.0 => limits(rest, last, &dir),
        _ => None,
    };
    let fields = if want_fields { Some(gathered_fields(s, (nz, ny, nx))?) } else { None };
    Ok(TwoPhaseResult {
        config: cfg.clone(),
        phi_s,
        calibrated_angle_deg: angle_for_phi_s(rx, phi_s),
        sigma,
        checks,
        steady,
        ca_control: control,
        extrapolated,
        steps: s.solver.steps(),
        seconds,
        mlups: nodes * (s.solver.steps() - first_step) as f64 / seconds.max(1e-9) / 1e6,
        pore_nodes: n,
        bytes_per_node: s.solver.bytes_per_node(),
        fields,
    })
}

/// The final fields of the whole domain, gathered from every rank.
fn gathered_fields<T: Real>(s: &DecomposedColor<T>, (nz, ny, nx): (usize, usize, usize)) -> Result<TwoPhaseFields> {
    let f = s.solver.fields();
    let (voxels_of, phi) = s.gather(&f.phi, 1)?;
    let (_, pressure) = s.gather(&f.pressure, 1)?;
    let (_, u) = s.gather(&f.velocity.iter().flatten().copied().collect::<Vec<f32>>(), 3)?;
    let dense = |fill: f32, v: &[f32]| {
        let mut out = ndarray::Array3::from_elem((nz, ny, nx), fill);
        let o = out.as_slice_mut().unwrap();
        for (&i, &x) in voxels_of.iter().zip(v) {
            o[i as usize] = x;
        }
        out
    };
    let mut velocity = ndarray::Array3::from_elem((nz, ny, nx), [0.0f32; 3]);
    let vs = velocity.as_slice_mut().unwrap();
    for (&i, c) in voxels_of.iter().zip(u.chunks_exact(3)) {
        vs[i as usize] = [c[0], c[1], c[2]];
    }
    Ok(TwoPhaseFields { phi: dense(f32::NAN, &phi), pressure: dense(f32::NAN, &pressure), velocity })
}

/// What to change after a divergence, the likeliest cause first, from the stability limits
/// measured in docs/color.md: a force above ~3·10⁻³ (the flow itself passes |u| 0.3 by 10⁻²);
/// the less viscous fluid's τ near 1/2 (τ_n = 0.5 + M (τ_w − 0.5): τ_w 0.51 at M 0.1 breaks);
/// a strong interface in a nearly inviscid fluid, α/(τ − 1/2) above ~3 (α 0.05 at τ 0.505
/// breaks, α 0.005 at τ 0.505 holds).
fn divergence_advice(force: f64, cfg: &TwoPhaseConfig) -> String {
    let tau_n = 0.5 + cfg.viscosity_ratio * (cfg.tau_w - 0.5);
    let tau_min = cfg.tau_w.min(tau_n);
    let lower_force = format!("lower the force (now {force:.2e})");
    let raise_tau = format!("raise tau_w (now {}; the less viscous fluid relaxes at τ {tau_min:.4} with viscosity ratio {})", cfg.tau_w, cfg.viscosity_ratio);
    let lower_alpha = format!("lower alpha (now {})", cfg.alpha);
    let strong = cfg.alpha / (tau_min - 0.5) > 3.0;
    let ordered = if force > 3e-3 {
        [lower_force, raise_tau, lower_alpha]
    } else if tau_min < 0.52 && !(strong && cfg.alpha > 0.02) {
        [raise_tau, lower_alpha, lower_force]
    } else if strong || cfg.alpha > 0.05 {
        [lower_alpha, raise_tau, lower_force]
    } else {
        [lower_force, raise_tau, lower_alpha]
    };
    format!("most likely {}; otherwise {} or {}", ordered[0], ordered[1], ordered[2])
}

/// The Aitken limits of both phase fluxes along `dir` from the last two checks of `before` and
/// `c`; `None` unless both are valid and the force did not change over the three.
fn limits(before: &[Check], c: &Check, dir: &[f64; 3]) -> Option<ExtrapolatedFlux> {
    let [.., a, b] = before else { return None };
    if a.force != c.force || b.force != c.force {
        return None;
    }
    let along = |q: &[f64; 3]| (0..3).map(|k| q[k] * dir[k]).sum::<f64>();
    let scale = (along(&c.q_n).abs() + along(&c.q_w).abs()).max(1e-300);
    let q_w = aitken3(along(&a.q_w), along(&b.q_w), along(&c.q_w), scale, 1e-2)?;
    let q_n = aitken3(along(&a.q_n), along(&b.q_n), along(&c.q_n), scale, 1e-2)?;
    let gap = (q_w - along(&c.q_w)).abs().max((q_n - along(&c.q_n)).abs()) / scale;
    Some(ExtrapolatedFlux { q_w, q_n, gap })
}

impl TwoPhaseResult {
    /// The checks as CSV (lattice units).
    pub fn checks_csv(&self) -> String {
        let mut s = String::from("step,s_w,q_w_x,q_w_y,q_w_z,q_n_x,q_n_y,q_n_z,p_w,p_n,p_c,max_u,ca,mass_w,mass_n\n");
        for c in &self.checks {
            s += &format!(
                "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
                c.step, c.s_w, c.q_w[0], c.q_w[1], c.q_w[2], c.q_n[0], c.q_n[1], c.q_n[2], c.p_w, c.p_n, c.p_c, c.max_u, c.ca, c.mass_w, c.mass_n
            );
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Per grain, each solid component takes one angle; per voxel, the angles vary within a grain;
    /// all lie in the range, and the same seed gives the same map.
    #[test]
    fn mixed_wettability_maps() {
        // Two walls (z = 0 and z = 9) as separate grains, pore between.
        let pore = Array3::from_shape_fn((10, 6, 6), |(z, _, _)| (1..9).contains(&z));
        let m = MixedWettability::uniform(8.6, 104.2, WettabilityUnit::Grain, 7);
        let (map, mean) = m.phi_s_map(pore.view(), [true, true, false], Relaxation::Mrt).unwrap();
        let (lo, hi) = (phi_s_for_angle(Relaxation::Mrt, 8.6).unwrap() as f32, phi_s_for_angle(Relaxation::Mrt, 104.2).unwrap() as f32);
        let bottom: Vec<f32> = map[..36].to_vec();
        let top: Vec<f32> = map[9 * 36..].to_vec();
        assert!(bottom.iter().all(|&v| v == bottom[0]) && top.iter().all(|&v| v == top[0]));
        assert_ne!(bottom[0], top[0]);
        assert!(map.iter().zip(pore.iter()).all(|(&v, &p)| p || (v >= lo && v <= hi)));
        assert!(mean > 8.6 && mean < 104.2);
        assert_eq!(m.phi_s_map(pore.view(), [true, true, false], Relaxation::Mrt).unwrap().0, map);
        let v = MixedWettability { per: WettabilityUnit::Voxel, ..m.clone() };
        let (vmap, _) = v.phi_s_map(pore.view(), [true, true, false], Relaxation::Mrt).unwrap();
        assert!(vmap[..36].iter().any(|&x| x != vmap[0]));
        assert!(MixedWettability::uniform(120.0, 60.0, WettabilityUnit::Grain, 7).phi_s_map(pore.view(), [true; 3], Relaxation::Mrt).is_err());
    }

    /// Measured angles: per grain, a grain with points takes their mean and a grain without
    /// draws one of the measured values; per voxel, each wall voxel takes its nearest point's
    /// angle; points off the grid and angles outside 0–180° are refused.
    #[test]
    fn measured_wettability_maps() {
        let pore = Array3::from_shape_fn((10, 6, 6), |(z, _, _)| (1..9).contains(&z));
        let phi = |a: f64| phi_s_for_angle(Relaxation::Mrt, a).unwrap() as f32;
        // Points on the bottom wall's surface (z = 0.5): θ 30 at x < 3, θ 40 at x ≥ 3.
        let points: Vec<[f64; 3]> = (0..6).flat_map(|x| (0..6).map(move |y| [x as f64, y as f64, 0.5])).collect();
        let angles_deg: Vec<f64> = points.iter().map(|p| if p[0] < 2.5 { 30.0 } else { 40.0 }).collect();
        let source = AngleSource::Measured(MeasuredAngles { points: points.clone(), angles_deg: angles_deg.clone() });
        let g = MixedWettability { source: source.clone(), per: WettabilityUnit::Grain, seed: 3 };
        let (map, _) = g.phi_s_map(pore.view(), [true, true, false], Relaxation::Mrt).unwrap();
        assert!(map[..36].iter().all(|&v| v == phi(35.0)), "the bottom grain takes the mean of its points");
        let top = map[9 * 36];
        assert!(map[9 * 36..].iter().all(|&v| v == top) && (top == phi(30.0) || top == phi(40.0)), "the top grain draws a measured value");
        let v = MixedWettability { source, per: WettabilityUnit::Voxel, seed: 3 };
        let (vmap, _) = v.phi_s_map(pore.view(), [true, true, false], Relaxation::Mrt).unwrap();
        for y in 0..6 {
            for x in 0..6 {
                let want = if x < 3 { phi(30.0) } else { phi(40.0) };
                assert_eq!(vmap[y * 6 + x], want, "bottom wall voxel x {x} y {y}");
            }
        }
        let off = MeasuredAngles { points: vec![[0.0, 0.0, 12.0]], angles_deg: vec![30.0] };
        let e = MixedWettability { source: AngleSource::Measured(off), per: WettabilityUnit::Grain, seed: 3 }.phi_s_map(pore.view(), [true; 3], Relaxation::Mrt).unwrap_err();
        assert!(e.to_string().contains("outside the 6 × 6 × 10 grid"), "{e}");
        let bad = MeasuredAngles { points: vec![[0.0, 0.0, 0.5]], angles_deg: vec![200.0] };
        assert!(MixedWettability { source: AngleSource::Measured(bad), per: WettabilityUnit::Grain, seed: 3 }.phi_s_map(pore.view(), [true; 3], Relaxation::Mrt).is_err());
        // The summary that keys a checkpoint changes with the values.
        let a = serde_json::to_string(&MeasuredAngles { points: points.clone(), angles_deg: angles_deg.clone() }).unwrap();
        let mut other = angles_deg;
        other[0] = 31.0;
        assert_ne!(a, serde_json::to_string(&MeasuredAngles { points, angles_deg: other }).unwrap());
    }

    /// A dense angle map: per voxel each wall voxel takes its own value, and one without a value
    /// is refused; per grain a grain takes its voxels' mean or, with none, draws a mapped value;
    /// a map of another grid is refused.
    #[test]
    fn angle_map_wettability() {
        let pore = Array3::from_shape_fn((10, 6, 6), |(z, _, _)| (1..9).contains(&z));
        let phi = |a: f64| phi_s_for_angle(Relaxation::Mrt, a).unwrap() as f32;
        // The bottom wall: 30° at x < 3, 40° at x ≥ 3; the top wall and the pore without values.
        let angles = Array3::from_shape_fn((10, 6, 6), |(z, _, x)| if z == 0 { if x < 3 { 30.0 } else { 40.0 } } else { f32::NAN });
        let map = AngleMap { shape: [10, 6, 6], angles_deg: angles.iter().cloned().collect() };
        let g = MixedWettability { source: AngleSource::Map(map.clone()), per: WettabilityUnit::Grain, seed: 3 };
        let (gm, _) = g.phi_s_map(pore.view(), [true, true, false], Relaxation::Mrt).unwrap();
        assert!(gm[..36].iter().all(|&v| v == phi(35.0)), "the bottom grain takes its voxels' mean");
        assert!(gm[9 * 36..].iter().all(|&v| v == gm[9 * 36]) && (gm[9 * 36] == phi(30.0) || gm[9 * 36] == phi(40.0)), "the top grain draws a mapped value");
        let v = MixedWettability { per: WettabilityUnit::Voxel, ..g.clone() };
        let e = v.phi_s_map(pore.view(), [true, true, false], Relaxation::Mrt).unwrap_err();
        assert!(e.to_string().contains("wall voxel (0, 0, 9) has no angle"), "{e}");
        let mut full = angles.clone();
        full.slice_mut(ndarray::s![9, .., ..]).fill(120.0);
        let fm = AngleMap { shape: [10, 6, 6], angles_deg: full.iter().cloned().collect() };
        let v = MixedWettability { source: AngleSource::Map(fm.clone()), per: WettabilityUnit::Voxel, seed: 3 };
        let (vm, mean) = v.phi_s_map(pore.view(), [true, true, false], Relaxation::Mrt).unwrap();
        for (i, &p) in pore.iter().enumerate() {
            if !p {
                assert_eq!(vm[i], phi(full.as_slice().unwrap()[i] as f64), "voxel {i}");
            }
        }
        assert!((mean - (18.0 * 30.0 + 18.0 * 40.0 + 36.0 * 120.0) / 72.0).abs() < 1e-9, "{mean}");
        let small = AngleMap { shape: [10, 6, 5], angles_deg: vec![45.0; 300] };
        let e = MixedWettability { source: AngleSource::Map(small), per: WettabilityUnit::Voxel, seed: 3 }.phi_s_map(pore.view(), [true; 3], Relaxation::Mrt).unwrap_err();
        assert!(e.to_string().contains("5 × 6 × 10 voxels, the simulated image 6 × 6 × 10"), "{e}");
        assert!(MixedWettability { source: AngleSource::Map(AngleMap { shape: [10, 6, 6], angles_deg: vec![f32::NAN; 360] }), per: WettabilityUnit::Grain, seed: 3 }.check().is_err());
        // The summary that keys a checkpoint changes with the values.
        let a = serde_json::to_string(&fm).unwrap();
        let mut other = fm.clone();
        other.angles_deg[0] = 31.0;
        assert_ne!(a, serde_json::to_string(&other).unwrap());
    }

    /// A slab cut from the whole image's angle map and taken per voxel has the whole image's
    /// φ_s at every solid voxel: for a draw per grain (grains cut by the slab keep their whole
    /// grain's angle) and per voxel, and for measured points per grain. A slab off the grid is
    /// refused.
    #[test]
    fn slabs_keep_the_whole_images_angles() {
        // Columns of solid along z (grains that every z-slab cuts) and a floor.
        let pore = Array3::from_shape_fn((12, 8, 8), |(z, y, x)| z > 0 && !((x == 2 || x == 5) && y % 4 == 1));
        let periodic = [true; 3];
        let points = vec![[2.0, 1.0, 3.0], [5.0, 5.0, 9.0], [4.0, 4.0, 0.0]];
        let sources = [
            MixedWettability::uniform(10.0, 110.0, WettabilityUnit::Grain, 5),
            MixedWettability::uniform(10.0, 110.0, WettabilityUnit::Voxel, 5),
            MixedWettability { source: AngleSource::Measured(MeasuredAngles { points, angles_deg: vec![20.0, 70.0, 130.0] }), per: WettabilityUnit::Grain, seed: 5 },
        ];
        for m in sources {
            let (whole, _) = m.phi_s_map(pore.view(), periodic, Relaxation::Mrt).unwrap();
            let whole = Array3::from_shape_vec((12, 8, 8), whole).unwrap();
            let map = m.angle_map(pore.view(), periodic).unwrap();
            for (a, b) in [(0, 4), (4, 8), (8, 12)] {
                let cut = MixedWettability { source: AngleSource::Map(map.slab(2, a..b).unwrap()), per: WettabilityUnit::Voxel, seed: m.seed };
                let slab = pore.slice(ndarray::s![a..b, .., ..]).to_owned();
                let (got, _) = cut.phi_s_map(slab.view(), periodic, Relaxation::Mrt).unwrap();
                let want = whole.slice(ndarray::s![a..b, .., ..]);
                for ((g, w), p) in got.iter().zip(want.iter()).zip(slab.iter()) {
                    assert!(*p || (g - w).abs() < 1e-6, "{:?} slab z {a}..{b}: φ_s {g} against the whole image's {w}", m.source);
                }
            }
        }
        let map = MixedWettability::uniform(10.0, 110.0, WettabilityUnit::Voxel, 1).angle_map(pore.view(), periodic).unwrap();
        assert!(map.slab(2, 10..13).is_err() && map.slab(0, 3..3).is_err() && map.slab(3, 0..1).is_err());
    }
}
