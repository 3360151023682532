//! Dense random packs against the published packing fractions.

use rockvox_dem::packing::{grow_to_pressure, Growth};
use rockvox_dem::placement::rsa;
use rockvox_dem::size_distribution::{draw, Component, Diameters};
use rockvox_dem::{linear, Domain, Material, Settings, System};

/// A periodic cube holding `n`-ish grains of `diameters` at a loose solid fraction, grown until the
/// mean stress at rest is 10⁻⁴ k_n/D within a factor 1.5 (overlaps about 10⁻⁴ D, so the solid
/// fraction is within 10⁻³ of its zero-pressure limit): returns (solid fraction, COV, skewness).
/// 300 grains: the jamming fraction of a periodic pack of N grains differs from the large-N value
/// by about 0.3/N^{1/2}·10⁻¹ (O'Hern et al. 2003), below the 0.01 bands.
/// `prep`: the friction while growing ([`Growth::friction`]), `friction` restored once at rest.
fn jam(diameters: Diameters, friction: f64, prep: Option<f64>, n: usize, seed: u64) -> (f64, f64, f64) {
    let mut m = Material::named("sand").unwrap();
    m.friction = friction;
    let comp = [Component { diameters, material: 0, mass_share: 1.0 }];
    let dm = diameters.mean_cube().cbrt();
    let grain_mass = m.density * std::f64::consts::PI / 6.0 * diameters.mean_cube();
    let dr = draw(&comp, &[m.density], n as f64 * grain_mass, seed).unwrap();
    let (mean, cov, skew) = dr.moments();
    // Place at 0.6 of the final size (RSA reaches φ ≈ 0.3 easily; 0.6³ · φ_J ≈ 0.14).
    let shrink = 0.6;
    let solid: f64 = dr.diameters.iter().map(|d| std::f64::consts::PI / 6.0 * d.powi(3)).sum();
    let l = (solid / 0.64).cbrt();
    let small: Vec<f64> = dr.diameters.iter().map(|d| d * shrink).collect();
    let pos = rsa(&small, [0.0; 3], [l; 3], [true; 3], None, seed, 10_000).unwrap();
    let domain = Domain { lo: [0.0; 3], hi: [l; 3], periodic: [true; 3] };
    let mut sys = System::new(domain, vec![m.clone()], Settings::default()).unwrap();
    for (p, d) in pos.iter().zip(&small) {
        sys.add_grain(*p, 0.5 * d, 0).unwrap();
    }
    let kn = linear::stiffness(0.5 * dm, &m, 0.5 * dm, &m).0;
    let g = Growth { pressure: 1e-4 * kn / dm, friction: prep, ..Growth::default() };
    let rep = grow_to_pressure(&mut sys, l * l * l, &g, |_, _, _| {}).unwrap();
    assert_eq!(sys.materials[0].friction, friction, "the material's own friction holds at the end");
    eprintln!("{diameters:?} μ={friction} (grown at {prep:?}): φ = {:.4} after {} steps, factor {:.4}, mean {mean:.3e} cov {cov:.3} skew {skew:.3}", rep.solid_fraction, rep.steps, rep.factor);
    (rep.solid_fraction, cov, skew)
}

// Equal spheres with and without friction; the polydisperse sweep against Desmond & Weeks is
// `cargo run --release -p rockvox-dem --example jamming` (docs/dem.md), too long for CI (0.4–1.9 M
// steps a pack). The continuous growth protocol stops when the pack carries the target at an
// unbalanced-force ratio of 10⁻³. At 10⁻² it stopped while the pack still crept, 0.01 below random
// close packing (0.6236 at N = 400); at 10⁻³ equal frictionless spheres reach 0.632–0.634, and the
// polydisperse packs lie 0.002–0.006 below Desmond & Weeks (docs/dem.md).

#[test]
fn random_close_packing_and_friction() {
    let (mono, cov, skew) = jam(Diameters::Constant { d: 6.3e-4 }, 0.0, None, 300, 1);
    // Desmond & Weeks: φ = 0.634 + 0.0658 δ + 0.0857 S δ² (0.634 for equal spheres), the issue's ±0.01.
    let dw = 0.634 + 0.0658 * cov + 0.0857 * skew * cov * cov;
    assert!((mono - dw).abs() <= 0.01, "frictionless equal spheres: φ {mono:.4} against Desmond & Weeks' {dw:.4}");
    let (rough, _, _) = jam(Diameters::Constant { d: 6.3e-4 }, 0.5, None, 300, 2);
    assert!(rough < mono - 0.04 && rough > 0.53, "μ = 0.5 jams looser: φ {rough:.4} vs {mono:.4}");
    // The frictional band, porosity 0.40–0.42 (φ 0.58–0.60): grains of μ 0.5 grown at
    // 0.12 and brought to rest again at 0.5. Six seeds at N = 300 gave 0.586–0.600 (docs/dem.md;
    // 0.1 gave 0.584–0.602, 0.15 0.577–0.592), so the band holds the whole seed-to-seed spread.
    let prepared = jam(Diameters::Constant { d: 6.3e-4 }, 0.5, Some(0.12), 300, 2);
    assert!((0.58..=0.60).contains(&prepared.0), "μ 0.5 prepared at 0.12: φ {:.4}, the issue's 0.58–0.60", prepared.0);
}
