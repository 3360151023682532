//! Morphological drainage and imbibition (the quasi-static "full morphology" method).
//!
//! **Drainage.** At capillary radius r, the non-wetting phase holds every ball of radius r whose
//! centre has dt ≥ r — anywhere (pure opening: the saturation initialization that puts the
//! non-wetting fluid into the larger pores), or only through centres connected to the inlet face
//! within {dt ≥ r} (invasion; face connectivity, as PoreSpy 3.2's `porosimetry`). A voxel's value
//! is the largest r at which it is non-wetting; P_c = 2σ cos θ / r.
//!
//! **Algorithm.** With integer radii, centre c is reachable at radius r iff a face-connected path
//! from the inlet runs through centres of ⌊dt⌋ ≥ r, so the largest such r is the path's bottleneck:
//! a(c) = max over paths of min ⌊dt⌋ along them, found in one pass of a bucket-queue flood from
//! the inlet (a maximin Dijkstra). The invaded radius of voxel x is then max{ a(c) : |x − c| < a(c) },
//! the ball stamping of [`crate::thickness::stamp_balls`] with radii a(c). So drainage costs one
//! flood and one stamping, not one labelling and one distance map per radius.
//!
//! **Imbibition** (no trapping): the wetting phase fills the smallest pores first, the voxels whose
//! local thickness is below r; its curve follows from the local thickness.

use crate::thickness::{centre_radii, stamp_balls, Radii};
use ndarray::{Array3, ArrayView3};

/// A face of the volume, where the invading fluid enters.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Face {
    XMin,
    XMax,
    YMin,
    YMax,
    ZMin,
    ZMax,
}

/// A face name that is none of `x-`, `x+`, `y-`, `y+`, `z-`, `z+`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ParseFaceError(pub String);

impl std::fmt::Display for ParseFaceError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "face '{}' must be x-, x+, y-, y+, z- or z+", self.0)
    }
}

impl std::error::Error for ParseFaceError {}

impl std::str::FromStr for Face {
    type Err = ParseFaceError;
    fn from_str(s: &str) -> Result<Self, ParseFaceError> {
        Ok(match s {
            "x-" | "xmin" => Face::XMin,
            "x+" | "xmax" => Face::XMax,
            "y-" | "ymin" => Face::YMin,
            "y+" | "ymax" => Face::YMax,
            "z-" | "zmin" => Face::ZMin,
            "z+" | "zmax" => Face::ZMax,
            o => return Err(ParseFaceError(o.to_string())),
        })
    }
}

impl Face {
    /// The face at the low end of `axis` (0 x, 1 y, 2 z): where a flow along it enters.
    pub fn min_of_axis(axis: usize) -> Face {
        [Face::XMin, Face::YMin, Face::ZMin][axis]
    }
    /// The face across the sample from this one: a flow entering here leaves there.
    pub fn opposite(self) -> Face {
        match self {
            Face::XMin => Face::XMax,
            Face::XMax => Face::XMin,
            Face::YMin => Face::YMax,
            Face::YMax => Face::YMin,
            Face::ZMin => Face::ZMax,
            Face::ZMax => Face::ZMin,
        }
    }
    pub fn contains(self, z: usize, y: usize, x: usize, dims: (usize, usize, usize)) -> bool {
        let (nz, ny, nx) = dims;
        match self {
            Face::XMin => x == 0,
            Face::XMax => x == nx - 1,
            Face::YMin => y == 0,
            Face::YMax => y == ny - 1,
            Face::ZMin => z == 0,
            Face::ZMax => z == nz - 1,
        }
    }
}

/// The bottleneck radius a(c) of every voxel from the inlet faces (0 where unreachable).
pub fn access_radii(r: &Array3<f32>, inlets: &[Face]) -> Array3<f32> {
    let dims = r.dim();
    let (nz, ny, nx) = dims;
    let rs = r.as_standard_layout();
    let rv = rs.as_slice().unwrap();
    let rmax = rv.iter().cloned().fold(0.0f32, f32::max) as usize;
    let mut a = vec![0u16; rv.len()];
    let mut buckets: Vec<Vec<u32>> = vec![Vec::new(); rmax + 1];
    for z in 0..nz {
        for y in 0..ny {
            for x in 0..nx {
                let i = (z * ny + y) * nx + x;
                let ri = rv[i] as usize;
                if ri > 0 && inlets.iter().any(|f| f.contains(z, y, x, dims)) && a[i] < ri as u16 {
                    a[i] = ri as u16;
                    buckets[ri].push(i as u32);
                }
            }
        }
    }
    for level in (1..=rmax).rev() {
        while let Some(i) = buckets[level].pop() {
            let i = i as usize;
            if a[i] as usize != level {
                continue; // stale entry
            }
            crate::connectivity::for_face_neighbours(i, dims, |j| {
                let cand = (rv[j] as usize).min(level) as u16;
                if cand > a[j] {
                    a[j] = cand;
                    buckets[cand as usize].push(j as u32);
                }
            });
        }
    }
    Array3::from_shape_vec(dims, a.into_iter().map(|v| v as f32).collect()).unwrap()
}

/// Drainage with integer radii: each pore voxel's invasion radius (voxels; 0 = never invaded).
/// With `inlets` empty, no access restriction (pure opening, equal to the integer local thickness).
///
/// ```
/// use ndarray::Array3;
/// use rockvox_morphology::{distance::squared_distance, drainage::{drainage, Face}};
/// // A wide pore (x 4..12) reached from x = 0 only through a narrow throat (x 0..4).
/// let pore = Array3::from_shape_fn((13, 13, 12), |(z, y, x)| {
///     let (dz, dy) = (z as i32 - 6, y as i32 - 6);
///     if x < 4 { dz.abs() <= 1 && dy.abs() <= 1 } else { dz * dz + dy * dy <= 25 }
/// });
/// let d2 = squared_distance(pore.mapv(|p| !p).view(), [1.0; 3], [false; 3]);
/// let free = drainage(pore.view(), &d2, &[]);
/// let invaded = drainage(pore.view(), &d2, &[Face::XMin]);
/// // The big pore alone takes radius ≥ 3 balls, but through the throat (3 × 3 voxels, whose
/// // centre lies 2 voxels from solid) only radius-2 balls get in.
/// assert!(free[[6, 6, 8]] >= 3.0);
/// assert_eq!(invaded[[6, 6, 8]], 2.0);
/// ```
pub fn drainage(pore: ArrayView3<bool>, dist2: &Array3<f32>, inlets: &[Face]) -> Array3<f32> {
    let r = centre_radii(pore, dist2, Radii::Integer);
    let a = if inlets.is_empty() { r } else { access_radii(&r, inlets) };
    stamp_balls(pore, a, [false; 3])
}

/// Wetting saturation against radius from a per-voxel radius map (local thickness or invasion
/// radii): for drainage S_w(r) = 1 − fraction of pore voxels with value ≥ r; for imbibition without
/// trapping, from the local thickness, the same expression read as the wetting phase holding the
/// voxels below r. Returns (r, S_w) for r = rmax down to 1.
pub fn saturation_curve(values: &Array3<f32>, pore: ArrayView3<bool>) -> Vec<(f32, f64)> {
    let n = pore.iter().filter(|&&p| p).count().max(1) as f64;
    let rmax = values.iter().cloned().fold(0.0f32, f32::max).ceil() as usize;
    let mut counts = vec![0u64; rmax + 2];
    for (v, &p) in values.iter().zip(pore.iter()) {
        if p && *v > 0.0 {
            counts[v.floor() as usize] += 1;
        }
    }
    let mut out = Vec::new();
    let mut above = 0u64;
    for r in (1..=rmax).rev() {
        above += counts[r];
        out.push((r as f32, 1.0 - above as f64 / n));
    }
    out
}

/// Drainage with trapping of the wetting phase: the invasion radius of each pore voxel (0 where
/// never invaded) and the voxels where wetting fluid was trapped.
pub struct TrappedDrainage {
    pub radius: Array3<f32>,
    pub trapped: Array3<bool>,
}

/// Drainage from `inlets` in which wetting fluid cut off from every `outlets` face is trapped
/// and never invaded (integer radii).
///
/// **Algorithm.** For r from the largest centre radius down to 1: the admissible centres are the
/// untrapped voxels with integer centre radius ≥ r, face-connected to an inlet among themselves;
/// the non-wetting phase takes the balls of radius r around them (through the distance map of
/// the centres, |x − c| < r, as [`drainage`] stamps); then the wetting phase (pore, not invaded)
/// is labelled and its components that touch no outlet face become trapped. One labelling and
/// two distance maps per radius, so this costs tens of times [`drainage`] without trapping.
///
/// ```
/// use ndarray::Array3;
/// use rockvox_morphology::{distance::squared_distance, drainage::{drainage_with_trapping, Face}};
/// // A 10 × 10 channel along x with a closed 3 × 3 × 11 side pocket: once the channel is invaded the
/// // pocket's brine cannot reach the outlet and stays.
/// let pore = Array3::from_shape_fn((20, 27, 40), |(z, y, x)| {
///     ((5..15).contains(&z) && (5..15).contains(&y)) || ((9..12).contains(&z) && (15..26).contains(&y) && (19..22).contains(&x))
/// });
/// let d2 = squared_distance(pore.mapv(|p| !p).view(), [1.0; 3], [false; 3]);
/// let t = drainage_with_trapping(pore.view(), &d2, &[Face::XMin], &[Face::XMax]);
/// assert!(t.trapped[[10, 24, 20]]);
/// assert_eq!(t.radius[[10, 24, 20]], 0.0);
/// ```
pub fn drainage_with_trapping(pore: ArrayView3<bool>, dist2: &Array3<f32>, inlets: &[Face], outlets: &[Face]) -> TrappedDrainage {
    use crate::connectivity::{label, Connectivity};
    use crate::distance::squared_distance;
    let dims = pore.dim();
    let rc = centre_radii(pore, dist2, Radii::Integer);
    let rmax = rc.iter().cloned().fold(0.0f32, f32::max) as usize;
    let mut radius = Array3::<f32>::zeros(dims);
    let mut trapped = Array3::from_elem(dims, false);
    let on = |faces: &[Face], z: usize, y: usize, x: usize| faces.iter().any(|f| f.contains(z, y, x, dims));
    for r in (1..=rmax).rev() {
        let centres = ndarray::Zip::from(&rc).and(&trapped).map_collect(|&c, &t| !t && c as usize >= r);
        let c = label(centres.view(), Connectivity::Six, [false; 3]);
        let mut reach = vec![false; c.count + 1];
        for ((z, y, x), &l) in c.labels.indexed_iter() {
            if l > 0 && on(inlets, z, y, x) {
                reach[l as usize] = true;
            }
        }
        // Distance to the nearest admissible centre (the centres are the "background" here).
        let centre = c.labels.mapv(|l| l > 0 && reach[l as usize]);
        if !centre.iter().any(|&v| v) {
            continue;
        }
        let d = squared_distance(centre.view(), [1.0; 3], [false; 3]);
        let r2 = (r * r) as f32;
        ndarray::Zip::from(&mut radius).and(&d).and(&pore).and(&trapped).for_each(|v, &dd, &p, &t| {
            if p && !t && *v == 0.0 && dd < r2 {
                *v = r as f32;
            }
        });
        let wetting = ndarray::Zip::from(&pore).and(&radius).map_collect(|&p, &v| p && v == 0.0);
        let w = label(wetting.view(), Connectivity::Six, [false; 3]);
        let mut out = vec![false; w.count + 1];
        for ((z, y, x), &l) in w.labels.indexed_iter() {
            if l > 0 && on(outlets, z, y, x) {
                out[l as usize] = true;
            }
        }
        ndarray::Zip::from(&mut trapped).and(&w.labels).for_each(|t, &l| {
            if l > 0 && !out[l as usize] {
                *t = true;
            }
        });
    }
    TrappedDrainage { radius, trapped }
}
