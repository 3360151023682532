//! Validation of the fines-migration tracker (issue: flow analyses, fines migration).

use ndarray::Array3;
use rockvox::transport::fines_migration::*;

const DX: f64 = 1e-6;

/// An empty periodic box of n³ voxels at rest.
fn empty(n: usize) -> (Array3<[f32; 3]>, Array3<f32>) {
    let pore = Array3::from_elem((n, n, n), true);
    (Array3::from_elem((n, n, n), [0.0f32; 3]), wall_distance(pore.view(), DX, [true; 3]))
}

fn one_micron() -> Particle {
    Particle { diameter_m: 1e-6, density_kg_m3: 2650.0 }
}

/// Brownian motion alone: ⟨|Δx|²⟩ = 6Dt. With 10⁴ particles the estimate's relative standard
/// error is √(6)/(3·100) = 0.8 %, so 2 % is 2.4 of them.
#[test]
fn brownian_motion_alone_has_a_mean_square_displacement_of_6dt() {
    let (u, wd) = empty(8);
    let m = Medium { velocity: u.view(), wall_distance: wd.view(), voxel_m: DX, periodic: [true; 3] };
    let f = Fluid::default();
    let p = one_micron();
    let d = brownian_diffusivity(&p, &f);
    let t = 40.0;
    let cfg = TrackConfig { injection: Injection::Uniform, settling: false, max_time_s: Some(t), ..Default::default() };
    let out = track(&m, &p, &f, &cfg).unwrap();
    assert!(out.iter().all(|o| o.fate == Fate::TimedOut && (o.time_s - t).abs() < 1e-9 * t));
    let msd = out.iter().map(|o| o.displacement_m.iter().map(|c| c * c).sum::<f64>()).sum::<f64>() / out.len() as f64;
    eprintln!("MSD / 6Dt = {:.4}", msd / (6.0 * d * t));
    assert!((msd / (6.0 * d * t) - 1.0).abs() < 0.02, "MSD {msd:.4e} against 6Dt {:.4e}", 6.0 * d * t);
    // The same seed gives the same outcomes on one thread.
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap().install(|| track(&m, &p, &f, &cfg).unwrap());
    assert!(one.iter().zip(&out).all(|(a, b)| a.displacement_m == b.displacement_m));
}

/// Settling alone: every particle moves at v_s along gravity.
#[test]
fn settling_alone_moves_at_the_stokes_speed() {
    let (u, wd) = empty(8);
    let m = Medium { velocity: u.view(), wall_distance: wd.view(), voxel_m: DX, periodic: [true; 3] };
    let f = Fluid::default();
    let p = Particle { diameter_m: 5e-6, density_kg_m3: 2650.0 };
    let t = 2.0;
    let cfg = TrackConfig { particles: 100, injection: Injection::Uniform, brownian: false, max_time_s: Some(t), ..Default::default() };
    let vs = settling_speed(&p, &f, 9.81);
    for o in track(&m, &p, &f, &cfg).unwrap() {
        assert!((o.displacement_m[2] / (-vs * t) - 1.0).abs() < 1e-9 && o.displacement_m[0] == 0.0 && o.displacement_m[1] == 0.0);
    }
}

/// A slit between solid planes at z = 0 and z = h + 1 (h pore voxels), periodic in x and y,
/// with plane Poiseuille flow u_x(z) of mean `mean` sampled at the voxel centres.
fn slit(nx: usize, h: usize, mean: f64) -> (Array3<bool>, Array3<[f32; 3]>, impl Fn(f64) -> f64) {
    let nz = h + 2;
    let pore = Array3::from_shape_fn((nz, 2, nx), |(z, _, _)| (1..=h).contains(&z));
    // Height above the lower wall (the face at z = 1), in voxels.
    let profile = move |zc: f64| {
        let s = (zc - 1.0) / h as f64;
        if (0.0..=1.0).contains(&s) { 6.0 * mean * s * (1.0 - s) } else { 0.0 }
    };
    let u = Array3::from_shape_fn((nz, 2, nx), |(z, _, _)| [if (1..=h).contains(&z) { profile(z as f64 + 0.5) as f32 } else { 0.0 }, 0.0, 0.0]);
    (pore, u, profile)
}

/// Advection alone: tracers keep their height and move at the analytic profile's speed, up to
/// the error of interpolating it linearly between voxel centres: at most |u''|/8 = 1.5 Ū/H²
/// (voxel spacing 1), 0.6 % of Ū across 16 voxels. Checked for every tracer between the first
/// and last pore-voxel centres (outside them the solid voxel's 0 enters).
#[test]
fn advected_tracers_follow_the_poiseuille_profile() {
    let (h, mean) = (16, 1e-4);
    let (pore, u, profile) = slit(8, h, mean);
    let wd = wall_distance(pore.view(), DX, [true, true, false]);
    let m = Medium { velocity: u.view(), wall_distance: wd.view(), voxel_m: DX, periodic: [true, true, false] };
    let t = 0.5;
    let cfg = TrackConfig { particles: 2000, injection: Injection::Uniform, brownian: false, settling: false, deposition: false, max_time_s: Some(t), ..Default::default() };
    let out = track(&m, &one_micron(), &Fluid::default(), &cfg).unwrap();
    let bound = 1.5 * mean / (h * h) as f64;
    let mut worst: f64 = 0.0;
    let mut checked = 0;
    for o in &out {
        let zc = o.start_m[2] / DX;
        assert!(o.displacement_m[2] == 0.0 && o.displacement_m[1] == 0.0);
        if (1.5..=h as f64 + 0.5).contains(&zc) {
            worst = worst.max((o.displacement_m[0] / t - profile(zc)).abs() / bound);
            checked += 1;
        }
    }
    eprintln!("{checked} tracers: worst speed error {worst:.3} of the interpolation bound");
    // The field is stored in f32: 10⁻⁷ of Ū is 2·10⁻⁵ of the bound.
    assert!(checked > 1500 && worst <= 1.0 + 1e-4, "worst speed error {worst} of the bound");
}

/// Settling in a laminar parallel-plate channel of length L and height H, fed in proportion to
/// the flux: a particle entering at height z₀ reaches the floor before the outlet when
/// ∫₀^{z₀} u dz ≤ v_s L, so the captured fraction is v_s L/(Ū H) whatever the profile.
#[test]
fn settling_in_a_plate_channel_captures_the_geometric_fraction() {
    let (h, nx) = (16usize, 64usize);
    let dx = 10e-6;
    let f = Fluid::default();
    let p = Particle { diameter_m: 2e-6, density_kg_m3: 2650.0 };
    let vs = settling_speed(&p, &f, 9.81);
    let want = 0.5;
    let mean = vs * (nx as f64 * dx) / (want * h as f64 * dx);
    let (pore, u, _) = slit(nx, h, mean);
    let wd = wall_distance(pore.view(), dx, [false, true, false]);
    let m = Medium { velocity: u.view(), wall_distance: wd.view(), voxel_m: dx, periodic: [false, true, false] };
    let cfg = TrackConfig { brownian: false, ..Default::default() };
    let out = track(&m, &p, &f, &cfg).unwrap();
    let captured = out.iter().filter(|o| o.fate == Fate::Deposited).count() as f64 / out.len() as f64;
    // The particle radius (1/160 of H) and the linear interpolation near the walls shift it by
    // under 2 %; the count's standard error is 0.5 %.
    eprintln!("captured {captured:.4} against {want}");
    assert!((captured / want - 1.0).abs() < 0.03, "captured {captured}, geometric {want}");
    assert!(out.iter().all(|o| o.fate != Fate::TimedOut));
}

/// The deposition rate's estimator recovers λ from exponential depths with censoring.
#[test]
fn deposition_rate_recovers_an_exponential_law() {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let (lambda, lmax) = (200.0, 0.01);
    let out: Vec<Outcome> = (0..20_000)
        .map(|_| {
            let x = -(1.0 - rng.random::<f64>()).ln() / lambda;
            let (fate, d) = if x < lmax { (Fate::Deposited, x) } else { (Fate::Passed, lmax) };
            Outcome { fate, start_m: [0.0; 3], displacement_m: [d, 0.0, 0.0], time_s: 0.0, steps: 0 }
        })
        .collect();
    let (l, se) = deposition_rate(&out, 0).unwrap();
    eprintln!("λ {l:.2} ± {se:.2} against {lambda}");
    assert!((l - lambda).abs() < 3.0 * se, "λ {l} ± {se} against {lambda}");
}
