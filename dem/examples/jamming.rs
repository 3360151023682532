//! Packing fractions of frictionless packs grown to 10⁻⁴ k_n/D against Desmond & Weeks,
//! φ = 0.634 + 0.0658 δ + 0.0857 S δ². `cargo run --release -p rockvox-dem --example jamming [N]
//! [RATE] [f|0|all] [BALANCE] [DAMPING] [RESTITUTION] [KAPPA] [PREP] [SEED]`: RATE the growth per step far from the
//! target (default 2·10⁻⁵), `f` or `0` the frictional or frictionless cases only, BALANCE the
//! unbalanced-force ratio at rest (10⁻³), DAMPING the local damping (0.7), RESTITUTION the contact
//! dashpot's (1: none), KAPPA the ratio k_n/k_s (the material's, from ν, by default), PREP the
//! friction while growing (the material's by default; see `Growth::friction`), SEED the draw and
//! placement's (1). KAPPA 0 keeps the material's.
use rockvox_dem::packing::{grow_to_pressure, Growth};
use rockvox_dem::placement::rsa;
use rockvox_dem::size_distribution::{draw, Component, Diameters};
use rockvox_dem::{linear, Domain, Material, Settings, System};

fn main() {
    let n: f64 = std::env::args().nth(1).map(|s| s.parse().unwrap()).unwrap_or(400.0);
    let rate: f64 = std::env::args().nth(2).map(|s| s.parse().unwrap()).unwrap_or(Growth::default().rate);
    // Third argument: `f` for the frictional case only, `0` for the frictionless ones only.
    let only = std::env::args().nth(3).unwrap_or_default();
    let balance: f64 = std::env::args().nth(4).map(|s| s.parse().unwrap()).unwrap_or(Growth::default().balance);
    let damping: f64 = std::env::args().nth(5).map(|s| s.parse().unwrap()).unwrap_or(Settings::default().local_damping);
    let restitution: f64 = std::env::args().nth(6).map(|s| s.parse().unwrap()).unwrap_or(Settings::default().restitution);
    let kappa: Option<f64> = std::env::args().nth(7).map(|s| s.parse().unwrap()).filter(|k: &f64| *k > 0.0);
    let prep: Option<f64> = std::env::args().nth(8).map(|s| s.parse().unwrap());
    let seed: u64 = std::env::args().nth(9).map(|s| s.parse().unwrap()).unwrap_or(1);
    let settings = Settings { local_damping: damping, restitution, ..Settings::default() };
    println!("| distribution | μ | N | φ | δ (COV) | S | Desmond–Weeks | steps | s |\n|---|---|---|---|---|---|---|---|---|");
    for (d, mu) in [
        (Diameters::Constant { d: 6.3e-4 }, 0.0),
        (Diameters::Constant { d: 6.3e-4 }, 0.5),
        (Diameters::Normal { mean: 6.3e-4, cov: 0.1 }, 0.0),
        (Diameters::Normal { mean: 6.3e-4, cov: 0.25 }, 0.0),
        (Diameters::Lognormal { mean: 6.3e-4, cov: 0.25 }, 0.0),
    ] {
        if (only == "f" && mu == 0.0) || (only == "0" && mu != 0.0) {
            continue;
        }
        let t0 = std::time::Instant::now();
        let mut m = Material::named("sand").unwrap();
        m.friction = mu;
        if let Some(k) = kappa {
            m.stiffness_ratio = k;
        }
        let comp = [Component { diameters: d, material: 0, mass_share: 1.0 }];
        let dm = d.mean_cube().cbrt();
        let gm = m.density * std::f64::consts::PI / 6.0 * d.mean_cube();
        let dr = draw(&comp, &[m.density], n * gm, seed).unwrap();
        let (_, cov, skew) = dr.moments();
        let solid: f64 = dr.diameters.iter().map(|x| std::f64::consts::PI / 6.0 * x.powi(3)).sum();
        let l = (solid / 0.64).cbrt();
        let small: Vec<f64> = dr.diameters.iter().map(|x| x * 0.6).collect();
        let pos = rsa(&small, [0.0; 3], [l; 3], [true; 3], None, seed, 10_000).unwrap();
        let mut sys = System::new(Domain { lo: [0.0; 3], hi: [l; 3], periodic: [true; 3] }, vec![m.clone()], settings.clone()).unwrap();
        for (p, x) in pos.iter().zip(&small) {
            sys.add_grain(*p, 0.5 * x, 0).unwrap();
        }
        let kn = linear::stiffness(0.5 * dm, &m, 0.5 * dm, &m).0;
        let g = Growth { pressure: 1e-4 * kn / dm, rate, balance, max_steps: 20_000_000, friction: prep, ..Growth::default() };
        let r = grow_to_pressure(&mut sys, l * l * l, &g, |_, _, _| {}).unwrap();
        let dw = 0.634 + 0.0658 * cov + 0.0857 * skew * cov * cov;
        println!("| {d:?} | {mu} | {} | {:.4} | {cov:.3} | {skew:.2} | {dw:.4} | {} | {:.0} |", dr.len(), r.solid_fraction, r.steps, t0.elapsed().as_secs_f64());
    }
}
