//! Contact angles measured on a three-phase image (solid, wetting fluid, non-wetting fluid),
//! such as a micro-CT scan segmented into three classes.
//!
//! **Algorithm.** Two smooth fields replace the voxel staircases:
//! - the solid's signed distance `s` (from the surface half-way between solid and fluid voxel
//!   centres, positive in the fluid), Gaussian-smoothed with σ_s; its gradient is the solid
//!   normal n_s, pointing out of the solid;
//! - the fluid indicator `f` (+1 non-wetting, −1 wetting) smoothed over the fluid alone
//!   (normalised convolution: G∗(f χ)/G∗χ with χ the fluid), so that the solid adds no step of
//!   its own; its gradient is the fluid–fluid normal n_wn, from the wetting into the
//!   non-wetting fluid. The smoothing is blind to the wall from about 3σ_f off it.
//!
//! Every fluid voxel face-adjacent to the solid with both fluids in its 3×3×3 neighbourhood
//! seeds a contact point: projected onto the solid surface (s = 0), where n_s is taken. From
//! there the interface is followed up, a voxel a step along its tangent away from the wall and
//! projected back onto f = 0, and sampled at heights h from 3σ_f on (six samples, a voxel apart).
//! On an interface of constant curvature meeting the wall, cos θ is linear in the height
//! (a sphere: cos θ(h) = cos θ₀ + h/R), so a least-squares line through the samples' cos θ
//! read at h = 0 gives θ₀, the angle through the wetting fluid (a wetting drop of angle θ on a
//! flat solid: n_wn makes the angle θ with n_s at the contact line). A seed is dropped where the
//! interface rises less than 3σ_f + 2 voxels above the wall (too small or too flat a drop to
//! resolve: such angles are missing from the distribution, not wrong in it), where it meets the
//! wall within about 6° of 0° or 180° (it then barely rises: the same censoring), or the point
//! lies within two voxels of a non-periodic face.
//!
//! **Accuracy** (`tests/morphology_validation.rs`, voxelized spherical caps at known angles on
//! a flat and on a spherical solid): the mean is within 4° for drop radii of 10–24 voxels and
//! angles of 45°–160° wherever the cap is resolved; single points spread by 1–9°.
//!
//! ```
//! use ndarray::Array3;
//! use rockvox_morphology::contact_angle::{contact_angles, ContactAngleOptions};
//! // A wetting drop of radius 14 on a flat solid (z < 8) at 60°: its centre sits R cos θ below
//! // the surface plane z = 7.5 (between the last solid and the first fluid voxel).
//! let (r, theta) = (14.0f64, 60f64.to_radians());
//! let cz = 7.5 - r * theta.cos();
//! let labels = Array3::from_shape_fn((32, 40, 40), |(z, y, x)| {
//!     let (dx, dy, dz) = (x as f64 - 19.5, y as f64 - 19.5, z as f64 - cz);
//!     if z < 8 { 1 } else if dx * dx + dy * dy + dz * dz < r * r { 2 } else { 3 }
//! });
//! let m = contact_angles(labels.view(), [1, 2, 3], &ContactAngleOptions::default());
//! assert!(m.angles_deg.len() > 50);
//! assert!((m.mean_deg - 60.0).abs() < 4.0, "{}", m.mean_deg);
//! ```

use crate::distance::squared_distance;
use crate::filters::gaussian;
use ndarray::{Array3, ArrayView3};


/// Settings of [`contact_angles`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactAngleOptions {
    /// Gaussian σ of the fluid indicator (voxels): wider smooths the staircase better and
    /// needs more interface above the wall (samples start at 3σ).
    pub sigma_fluid: f64,
    /// Gaussian σ of the solid's signed distance (voxels).
    pub sigma_solid: f64,
    /// Periodic axes `[x, y, z]`.
    pub periodic: [bool; 3],
}

impl Default for ContactAngleOptions {
    fn default() -> Self {
        Self { sigma_fluid: 1.25, sigma_solid: 1.0, periodic: [false; 3] }
    }
}

/// The angles at the contact points, with their statistics.
#[derive(Clone, Debug)]
pub struct ContactAngles {
    /// One angle per contact point, degrees through the wetting fluid.
    pub angles_deg: Vec<f32>,
    /// The contact points, `[x, y, z]` voxels.
    pub points: Vec<[f32; 3]>,
    pub count: usize,
    pub mean_deg: f64,
    pub median_deg: f64,
    pub std_deg: f64,
    /// The 10th and 90th percentiles.
    pub p10_deg: f64,
    pub p90_deg: f64,
}

impl ContactAngles {
    /// Counts in `bins` equal bins over 0–180°, with their centres.
    pub fn histogram(&self, bins: usize) -> (Vec<f64>, Vec<u64>) {
        let w = 180.0 / bins as f64;
        let mut c = vec![0u64; bins];
        for &a in &self.angles_deg {
            c[((a as f64 / w) as usize).min(bins - 1)] += 1;
        }
        ((0..bins).map(|i| (i as f64 + 0.5) * w).collect(), c)
    }
}

/// Trilinear sample of `a` at `p` (array index space: z, y, x), clamped (or wrapped on the
/// periodic axes, given as array axes) at the faces.
fn sample(a: &Array3<f32>, p: [f64; 3], per: [bool; 3]) -> f64 {
    let dim = a.dim();
    let n = [dim.0, dim.1, dim.2];
    let mut i0 = [0usize; 3];
    let mut i1 = [0usize; 3];
    let mut t = [0f64; 3];
    for k in 0..3 {
        let f = p[k].floor();
        t[k] = p[k] - f;
        let (a0, a1) = (f as i64, f as i64 + 1);
        let idx = |v: i64| if per[k] { v.rem_euclid(n[k] as i64) as usize } else { v.clamp(0, n[k] as i64 - 1) as usize };
        i0[k] = idx(a0);
        i1[k] = idx(a1);
    }
    let mut v = 0.0;
    for c in 0..8 {
        let pick = |k: usize| if c >> k & 1 == 1 { (i1[k], t[k]) } else { (i0[k], 1.0 - t[k]) };
        let ((z, wz), (y, wy), (x, wx)) = (pick(0), pick(1), pick(2));
        v += wz * wy * wx * a[[z, y, x]] as f64;
    }
    v
}

/// Central-difference gradient of the trilinear field at `p` (array index space).
fn gradient(a: &Array3<f32>, p: [f64; 3], per: [bool; 3]) -> [f64; 3] {
    let mut g = [0.0; 3];
    for k in 0..3 {
        let (mut lo, mut hi) = (p, p);
        lo[k] -= 0.5;
        hi[k] += 0.5;
        g[k] = sample(a, hi, per) - sample(a, lo, per);
    }
    g
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

/// The contact angles of a three-phase label volume: `codes` are the labels of the solid, the
/// wetting fluid and the non-wetting fluid (other labels count as neither fluid nor solid and
/// seed no point). See the module docs for the algorithm.
pub fn contact_angles(labels: ArrayView3<u8>, codes: [u8; 3], opts: &ContactAngleOptions) -> ContactAngles {
    let [solid, wet, nonwet] = codes;
    let dim = labels.dim();
    let per = opts.periodic;
    // Array axes (z, y, x) against the [x, y, z] of the options.
    let per_a = [per[2], per[1], per[0]];
    let is_solid = labels.mapv(|v| v == solid);
    let is_fluid = labels.mapv(|v| v == wet || v == nonwet);
    // The solid's signed distance, smoothed.
    let to_solid = squared_distance(is_solid.view(), [1.0; 3], per);
    let to_fluid = squared_distance(is_fluid.view(), [1.0; 3], per);
    // Distances run between voxel centres and the surface lies half a voxel from each side.
    let sd = Array3::from_shape_fn(dim, |i| if is_solid[i] { 0.5 - to_fluid[i].sqrt() } else { to_solid[i].sqrt() - 0.5 });
    drop((to_solid, to_fluid));
    let sd = gaussian(&sd, [opts.sigma_solid; 3], per);
    // The fluid indicator smoothed over the fluid alone (normalised convolution), so that the
    // solid adds no step of its own: blind to the wall from about 3σ off it.
    let ind = labels.mapv(|v| if v == nonwet { 1.0f32 } else if v == wet { -1.0 } else { 0.0 });
    let num = gaussian(&ind, [opts.sigma_fluid; 3], per);
    let den = gaussian(&is_fluid.mapv(f32::from), [opts.sigma_fluid; 3], per);
    let f = ndarray::Zip::from(&num).and(&den).map_collect(|&a, &b| if b > 1e-3 { a / b } else { 0.0 });
    drop((num, den, ind));
    let (nz, ny, nx) = dim;
    let n = [nz as i64, ny as i64, nx as i64];
    let at = |z: i64, y: i64, x: i64| -> Option<u8> {
        let mut q = [z, y, x];
        for k in 0..3 {
            if per_a[k] {
                q[k] = q[k].rem_euclid(n[k]);
            } else if q[k] < 0 || q[k] >= n[k] {
                return None;
            }
        }
        Some(labels[[q[0] as usize, q[1] as usize, q[2] as usize]])
    };
    let inside = |p: [f64; 3]| (0..3).all(|k| per_a[k] || (p[k] >= 2.0 && p[k] <= n[k] as f64 - 3.0));
    let unit = |g: [f64; 3]| {
        let l = norm(g);
        (l > 1e-9).then(|| g.map(|v| v / l))
    };
    // Onto the level set {field = 0} along the gradient.
    let project = |field: &Array3<f32>, mut p: [f64; 3], iters: usize| -> [f64; 3] {
        for _ in 0..iters {
            let g = gradient(field, p, per_a);
            let g2 = dot(g, g);
            if g2 < 1e-12 {
                break;
            }
            let v = sample(field, p, per_a);
            for k in 0..3 {
                p[k] -= v * g[k] / g2;
            }
        }
        p
    };
    let mut angles = Vec::new();
    let mut points = Vec::new();
    for z in 0..nz as i64 {
        for y in 0..ny as i64 {
            for x in 0..nx as i64 {
                let c = labels[[z as usize, y as usize, x as usize]];
                if c != wet && c != nonwet {
                    continue;
                }
                let (mut has_s, mut has_w, mut has_n) = (false, false, false);
                for dz in -1..=1 {
                    for dy in -1..=1 {
                        for dx in -1..=1 {
                            match at(z + dz, y + dy, x + dx) {
                                Some(v) if v == solid => has_s |= dx * dx + dy * dy + dz * dz == 1,
                                Some(v) if v == wet => has_w = true,
                                Some(v) if v == nonwet => has_n = true,
                                _ => {}
                            }
                        }
                    }
                }
                if !(has_s && has_w && has_n) {
                    continue;
                }
                if let Some((theta, p0)) = angle_at([z as f64, y as f64, x as f64], &sd, &f, opts.sigma_fluid, per_a, &project, &unit) {
                    if inside(p0) {
                        angles.push(theta as f32);
                        points.push([p0[2] as f32, p0[1] as f32, p0[0] as f32]);
                    }
                }
            }
        }
    }
    summarise(angles, points)
}

/// The interface samples lie this many σ of the fluid smoothing and more above the wall (where
/// the smoothing is blind to it), one voxel apart.
const FIRST_HEIGHT_SIGMAS: f64 = 3.0;
const SAMPLES: usize = 6;

/// The angle at the contact line next to `seed` (array index space), with the contact point.
/// The interface is followed up from the wall and sampled from FIRST_HEIGHT_SIGMAS·σ on, where
/// its normals are unbiased; with θᵢ = ∠(n_s, nᵢ) and hᵢ the samples' heights, a least-squares
/// line cos θ = c₀ + b h read at h = 0 gives cos θ₀. A spherical interface against a flat wall
/// has exactly that form (cos θ(h) = cos θ₀ + h/R for a wetting drop of radius R, cos θ₀ − h/R
/// for a non-wetting one: the fit takes either).
fn angle_at(
    seed: [f64; 3],
    sd: &Array3<f32>,
    f: &Array3<f32>,
    sigma_fluid: f64,
    per: [bool; 3],
    project: &impl Fn(&Array3<f32>, [f64; 3], usize) -> [f64; 3],
    unit: &impl Fn([f64; 3]) -> Option<[f64; 3]>,
) -> Option<(f64, [f64; 3])> {
    let p0 = project(sd, seed, 2);
    if norm([p0[0] - seed[0], p0[1] - seed[1], p0[2] - seed[2]]) > 2.0 {
        return None;
    }
    let ns = unit(gradient(sd, p0, per))?;
    // March up the interface from the seed, a voxel a step along its tangent away from the wall
    // (projected back onto it each time), and keep the samples from FIRST_HEIGHT_SIGMAS·σ on.
    // (position, height, angle) of the samples, in order of height.
    let mut got: Vec<([f64; 3], f64, f64)> = Vec::new();
    let mut p = seed;
    let mut h_prev = f64::NEG_INFINITY;
    for _ in 0..(4.0 * FIRST_HEIGHT_SIGMAS * sigma_fluid) as usize + 2 * SAMPLES {
        let nf = unit(gradient(f, p, per))?;
        let c = dot(ns, nf);
        let u = unit([ns[0] - c * nf[0], ns[1] - c * nf[1], ns[2] - c * nf[2]])?;
        let next = project(f, [p[0] + u[0], p[1] + u[1], p[2] + u[2]], 4);
        if sample(f, next, per).abs() > 0.05 || norm([next[0] - p[0], next[1] - p[1], next[2] - p[2]]) > 2.0 {
            break;
        }
        let h = sample(sd, next, per);
        // Past the top of the interface (a drop's apex) or back towards the wall.
        if h < h_prev + 0.1 {
            break;
        }
        (p, h_prev) = (next, h);
        if h >= FIRST_HEIGHT_SIGMAS * sigma_fluid {
            let nq = unit(gradient(f, p, per))?;
            got.push((p, h, dot(ns, nq).clamp(-1.0, 1.0).acos()));
            if got.len() == SAMPLES {
                break;
            }
        }
    }
    // Too little interface above the wall to fit (a drop lower than about 3σ + 2 voxels).
    if got.len() < 3 || got[got.len() - 1].1 - got[0].1 < 1.5 {
        return None;
    }
    // cos θ is linear in the height on an interface of constant curvature against a flat wall
    // (a sphere: cos θ(h) = cos θ₀ + h/R): a least-squares line, read at h = 0.
    let m = got.len() as f64;
    let (hm, cm) = (got.iter().map(|g| g.1).sum::<f64>() / m, got.iter().map(|g| g.2.cos()).sum::<f64>() / m);
    let sxx: f64 = got.iter().map(|g| (g.1 - hm).powi(2)).sum();
    let sxy: f64 = got.iter().map(|g| (g.1 - hm) * (g.2.cos() - cm)).sum();
    let c0 = cm - sxy / sxx * hm;
    // A fit just past ±1 is an angle at the end of the range, not a failed point.
    (c0.abs() <= 1.05).then(|| (c0.clamp(-1.0, 1.0).acos().to_degrees(), p0))
}

fn summarise(angles: Vec<f32>, points: Vec<[f32; 3]>) -> ContactAngles {
    let count = angles.len();
    let mut s: Vec<f64> = angles.iter().map(|&a| a as f64).collect();
    s.sort_by(f64::total_cmp);
    let q = |p: f64| if s.is_empty() { f64::NAN } else { s[((p * (s.len() - 1) as f64).round() as usize).min(s.len() - 1)] };
    let mean = if count > 0 { s.iter().sum::<f64>() / count as f64 } else { f64::NAN };
    let std = if count > 1 { (s.iter().map(|a| (a - mean).powi(2)).sum::<f64>() / (count - 1) as f64).sqrt() } else { f64::NAN };
    ContactAngles { count, mean_deg: mean, median_deg: q(0.5), std_deg: std, p10_deg: q(0.1), p90_deg: q(0.9), angles_deg: angles, points }
}

