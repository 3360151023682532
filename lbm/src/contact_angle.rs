//! Contact angles of the colour model: measuring them on sessile drops, and the calibration
//! θ ↔ φ_s that turns a user's angle into the wall's phase value.
//!
//! **Convention.** θ is measured through the wetting fluid (φ = −1): θ < 90° means the solid
//! prefers it. φ_s = −1 spreads it (θ → 0°), φ_s = +1 repels it (θ → 180°).
//!
//! **Measurement.** A 2D drop (a cylindrical cap, periodic along y) of the wetting fluid on a flat
//! wall at z = 0 relaxes to a circular arc. Its φ = 0 contour is found by linear interpolation
//! between nodes, the points more than [`WALL_BAND`] from the wall are fitted with a circle
//! (algebraic least squares, Kåsa 1976), and the angle where that circle meets the wall is
//! θ = arccos(−z_c/R) for a centre at height z_c. A fitted cap is used rather than
//! θ = 2 atan(2h/L): the base width L is blurred by the diffuse interface at the wall itself.
//!
//! **Calibration.** [`CALIBRATION`] holds θ measured at a set of φ_s
//! (`cargo run --release -p rockvox-lbm --example contact_angle_calibration RADIUS`, recorded in
//! docs/color.md); [`phi_s_for_angle`] inverts it by monotone linear interpolation. It is close
//! to, but not, the cos θ = −φ_s often assumed: 40° against 37° at φ_s = −0.8, 128.6° against
//! 126.9° at 0.6.

use crate::color_gradient::Relaxation;
use crate::error::{fail, Error, Result};

/// Contour points closer than this to the wall (lattice units) are left out of the circle fit.
pub const WALL_BAND: f64 = 2.5;

/// (φ_s, θ in degrees) with the default α = 0.005, β = 0.95, τ = 1: the large-drop limit of
/// sessile drops of radius 12 and 20, θ∞ = (20 θ₂₀ − 12 θ₁₂)/8, since the measured angle grows
/// as θ∞ + [`FINITE_SIZE_SHIFT`]/R (docs/color.md has both series). At ±0.9 the R 12 caps are
/// too flat (6.5 nodes high) or nearly detached to extrapolate from, so those rows are the R 20
/// drop less the shift, θ₂₀ − 50/20, good to a few degrees. The end points are the
/// complete-wetting limits, where no drop stays to be measured: between them and ±0.9 the table
/// interpolates without a measurement.
pub const CALIBRATION: &[(f64, f64)] = &[
    (-1.0, 0.0),
    (-0.9, 29.7),
    (-0.8, 40.1),
    (-0.6, 53.6),
    (-0.4, 65.5),
    (-0.2, 78.1),
    (0.0, 89.5),
    (0.2, 101.7),
    (0.4, 114.4),
    (0.6, 128.6),
    (0.8, 144.1),
    (0.9, 160.2),
    (1.0, 180.0),
];

/// [`CALIBRATION`] for TRT (Λ = 3/16), measured the same way (radii 12 and 20, docs/color.md):
/// within 0.4° of MRT's from φ_s −0.4 up, 1.2° and 3° more wetting at −0.6 and −0.8.
pub const CALIBRATION_TRT: &[(f64, f64)] = &[
    (-1.0, 0.0),
    (-0.9, 24.6),
    (-0.8, 37.1),
    (-0.6, 52.4),
    (-0.4, 65.7),
    (-0.2, 78.3),
    (0.0, 89.9),
    (0.2, 102.3),
    (0.4, 114.8),
    (0.6, 128.8),
    (0.8, 144.4),
    (0.9, 165.1),
    (1.0, 180.0),
];

/// A drop of radius R (lattice units) shows θ∞ + FINITE_SIZE_SHIFT/R degrees: measured as
/// 50 ± 5 °·voxel on radii 12 and 20 over φ_s −0.6…0.6 (it makes θ(φ_s) + θ(−φ_s) = 180°
/// hold for θ∞ within 0.3° from −0.4 to 0.4, and 2° at ±0.6).
pub const FINITE_SIZE_SHIFT: f64 = 50.0;

/// A circle (x_c, z_c, R) fitted to points (x, z) by algebraic least squares: minimise
/// Σ (x² + z² + D x + E z + F)², then x_c = −D/2, z_c = −E/2, R² = x_c² + z_c² − F.
pub fn fit_circle(points: &[[f64; 2]]) -> Option<(f64, f64, f64)> {
    if points.len() < 3 {
        return None;
    }
    // Normal equations of the 3-parameter linear problem, centred for conditioning.
    let n = points.len() as f64;
    let (mx, mz) = (points.iter().map(|p| p[0]).sum::<f64>() / n, points.iter().map(|p| p[1]).sum::<f64>() / n);
    let mut a = [[0.0f64; 3]; 3];
    let mut b = [0.0f64; 3];
    for p in points {
        let (x, z) = (p[0] - mx, p[1] - mz);
        let row = [x, z, 1.0];
        let rhs = -(x * x + z * z);
        for i in 0..3 {
            for j in 0..3 {
                a[i][j] += row[i] * row[j];
            }
            b[i] += row[i] * rhs;
        }
    }
    let s = solve3(a, b)?;
    let (xc, zc) = (-s[0] / 2.0, -s[1] / 2.0);
    let r2 = xc * xc + zc * zc - s[2];
    (r2 > 0.0).then(|| (xc + mx, zc + mz, r2.sqrt()))
}

/// Gaussian elimination with partial pivoting of a 3×3 system.
fn solve3(mut a: [[f64; 3]; 3], mut b: [f64; 3]) -> Option<[f64; 3]> {
    for c in 0..3 {
        let p = (c..3).max_by(|&i, &j| a[i][c].abs().total_cmp(&a[j][c].abs()))?;
        if a[p][c].abs() < 1e-300 {
            return None;
        }
        a.swap(c, p);
        b.swap(c, p);
        for r in c + 1..3 {
            let f = a[r][c] / a[c][c];
            for k in c..3 {
                a[r][k] -= f * a[c][k];
            }
            b[r] -= f * b[c];
        }
    }
    let mut x = [0.0; 3];
    for r in (0..3).rev() {
        let s: f64 = (r + 1..3).map(|k| a[r][k] * x[k]).sum();
        x[r] = (b[r] - s) / a[r][r];
    }
    Some(x)
}

/// The contact angle (degrees, through the wetting fluid) of a 2D sessile drop from its phase
/// field `phi[z][x]` (one y plane, z = 0 the first node above the wall, which lies half a node
/// below it). `None` when no arc is found.
pub fn sessile_angle(phi: &[Vec<f32>]) -> Option<f64> {
    let mut pts = Vec::new();
    let nz = phi.len();
    let nx = phi.first()?.len();
    let zc = |k: usize| k as f64 + 0.5;
    for z in 0..nz {
        for x in 0..nx {
            let v = phi[z][x] as f64;
            // Crossings towards +x and +z (the drop does not wrap around x).
            if x + 1 < nx {
                let w = phi[z][x + 1] as f64;
                if (v < 0.0) != (w < 0.0) {
                    pts.push([x as f64 + 0.5 + v / (v - w), zc(z)]);
                }
            }
            if z + 1 < nz {
                let w = phi[z + 1][x] as f64;
                if (v < 0.0) != (w < 0.0) {
                    pts.push([x as f64 + 0.5, zc(z) + v / (v - w)]);
                }
            }
        }
    }
    pts.retain(|p| p[1] > WALL_BAND);
    let (_, zc, r) = fit_circle(&pts)?;
    Some((-zc / r).clamp(-1.0, 1.0).acos().to_degrees())
}

/// The calibration of a collision operator: the angle depends on it (TRT wets about 2° more
/// than MRT at φ_s −0.6), so each has its own table, measured the same way.
pub fn calibration(relaxation: Relaxation) -> &'static [(f64, f64)] {
    match relaxation {
        Relaxation::Mrt => CALIBRATION,
        Relaxation::Trt => CALIBRATION_TRT,
    }
}

/// The angle that the calibration of `relaxation` gives a wall value φ_s (linear between table
/// points).
pub fn angle_for_phi_s(relaxation: Relaxation, phi_s: f64) -> f64 {
    interpolate(calibration(relaxation).iter().map(|&(p, t)| (p, t)), phi_s.clamp(-1.0, 1.0))
}

/// The wall value φ_s for a contact angle θ (degrees, 0–180) by the calibration of `relaxation`.
pub fn phi_s_for_angle(relaxation: Relaxation, theta_deg: f64) -> Result<f64> {
    if !(0.0..=180.0).contains(&theta_deg) {
        fail!(Parameter, "contact angle {theta_deg}°: must lie between 0 and 180 degrees");
    }
    Ok(interpolate(calibration(relaxation).iter().map(|&(p, t)| (t, p)), theta_deg))
}

fn interpolate(table: impl Iterator<Item = (f64, f64)>, x: f64) -> f64 {
    let t: Vec<(f64, f64)> = table.collect();
    for w in t.windows(2) {
        let ((x0, y0), (x1, y1)) = (w[0], w[1]);
        if x >= x0 && x <= x1 {
            return if x1 > x0 { y0 + (y1 - y0) * (x - x0) / (x1 - x0) } else { y0 };
        }
    }
    if x < t[0].0 { t[0].1 } else { t[t.len() - 1].1 }
}

/// Relax a 2D sessile drop of the wetting fluid (radius `radius` at 90°) on a wall of phase value
/// `phi_s` and return its contact angle (degrees) and the steps taken: blocks of 1 000 steps
/// until the angle moves by less than 0.1° (at most `max_steps`).
pub fn simulate_sessile_drop<T: crate::collision::Real>(phi_s: f64, params: crate::color_gradient::ColorParams, radius: f64, max_steps: u64) -> Result<(f64, u64)> {
    use crate::color_solver::{ColorSolver, Wetting};
    let nx = (6.0 * radius) as usize;
    let nz = (2.5 * radius) as usize;
    let shape = (nz, 2, nx);
    let fluid = ndarray::Array3::from_elem(shape, true);
    let c = nx as f64 / 2.0;
    let outside = ndarray::Array3::from_shape_fn(shape, |(z, _, x)| (x as f64 + 0.5 - c).hypot(z as f64 + 0.5) >= radius);
    let p = crate::color_gradient::ColorParams { force: [0.0; 3], ..params };
    let mut s = ColorSolver::<T>::new(fluid.view(), outside.view(), [true, true, false], &Wetting::Uniform(phi_s), p)?;
    let angle = |s: &ColorSolver<T>| -> Option<f64> {
        let f = s.fields();
        let lat = s.lattice();
        let mut phi = vec![vec![0f32; nx]; nz];
        for (k, &v) in lat.nodes.iter().enumerate() {
            let v = v as usize;
            let (x, y, z) = (v % nx, (v / nx) % 2, v / (2 * nx));
            if y == 0 {
                phi[z][x] = f.phi[k];
            }
        }
        sessile_angle(&phi)
    };
    let mut last = f64::NAN;
    while s.steps() < max_steps {
        for _ in 0..1000 {
            s.step(false);
        }
        let a = angle(&s).ok_or_else(|| Error::Diverged(format!("φ_s = {phi_s}: no drop contour found after {} steps (the drop spread or detached)", s.steps())))?;
        if (a - last).abs() < 0.1 {
            return Ok((a, s.steps()));
        }
        last = a;
    }
    Ok((last, s.steps()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn circle_fit_recovers_a_circle() {
        let pts: Vec<[f64; 2]> = (0..40).map(|i| {
            let a = 0.3 + 2.5 * i as f64 / 39.0;
            [10.0 + 7.0 * a.cos(), -3.0 + 7.0 * a.sin()]
        }).collect();
        let (x, z, r) = fit_circle(&pts).unwrap();
        assert!((x - 10.0).abs() < 1e-9 && (z + 3.0).abs() < 1e-9 && (r - 7.0).abs() < 1e-9);
    }

    /// A voxelized cap of known angle is measured within 1° (the contour interpolation on a
    /// sharp tanh profile of width ~2, as the model's).
    #[test]
    fn sessile_angle_of_a_synthetic_cap() {
        for theta in [40.0f64, 90.0, 130.0] {
            let r = 20.0;
            let t = theta.to_radians();
            let (xc, zc) = (60.0, -r * t.cos());
            let phi: Vec<Vec<f32>> = (0..50)
                .map(|z| (0..120).map(|x| {
                    let d = ((x as f64 + 0.5 - xc).powi(2) + (z as f64 + 0.5 - zc).powi(2)).sqrt() - r;
                    (d / 1.5).tanh() as f32
                }).collect())
                .collect();
            let m = sessile_angle(&phi).unwrap();
            assert!((m - theta).abs() < 1.0, "{theta}: measured {m}");
        }
    }

    #[test]
    fn calibration_is_monotone_and_inverts() {
        for rx in [Relaxation::Mrt, Relaxation::Trt] {
            for w in calibration(rx).windows(2) {
                assert!(w[1].0 > w[0].0 && w[1].1 > w[0].1, "{w:?}");
            }
            for &(p, t) in calibration(rx) {
                assert!((phi_s_for_angle(rx, t).unwrap() - p).abs() < 1e-12);
                assert!((angle_for_phi_s(rx, p) - t).abs() < 1e-12);
            }
            assert!(phi_s_for_angle(rx, 181.0).is_err());
        }
    }
}
