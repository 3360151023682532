use rockvox_dem::packing::{mean_stress, solid_volume};
use rockvox_dem::placement::rsa;
use rockvox_dem::size_distribution::{draw, Component, Diameters};
use rockvox_dem::{linear, Domain, Material, Settings, System};
fn main() {
    let friction: f64 = std::env::args().nth(1).map(|s| s.parse().unwrap()).unwrap_or(0.0);
    let rate: f64 = std::env::args().nth(2).map(|s| s.parse().unwrap()).unwrap_or(2e-4);
    let mut m = Material::named("sand").unwrap();
    m.friction = friction;
    let diameters = Diameters::Constant { d: 6.3e-4 };
    let comp = [Component { diameters, material: 0, mass_share: 1.0 }];
    let dm = 6.3e-4;
    let gm = m.density * std::f64::consts::PI / 6.0 * diameters.mean_cube();
    let dr = draw(&comp, &[m.density], 500.0 * gm, 1).unwrap();
    let solid: f64 = dr.diameters.iter().map(|d| std::f64::consts::PI / 6.0 * d.powi(3)).sum();
    let l = (solid / 0.64).cbrt();
    let small: Vec<f64> = dr.diameters.iter().map(|d| d * 0.6).collect();
    let pos = rsa(&small, [0.0; 3], [l; 3], [true; 3], None, 1, 10_000).unwrap();
    let e: f64 = std::env::args().nth(3).map(|s| s.parse().unwrap()).unwrap_or(1.0);
    let mut sys = System::new(Domain { lo: [0.0; 3], hi: [l; 3], periodic: [true; 3] }, vec![m.clone()], Settings { restitution: e, ..Settings::default() }).unwrap();
    for (p, d) in pos.iter().zip(&small) { sys.add_grain(*p, 0.5 * d, 0).unwrap(); }
    let kn = linear::stiffness(0.5 * dm, &m, 0.5 * dm, &m).0;
    let target = 1e-4 * kn / dm;
    sys.refresh().unwrap();
    let vol = l * l * l;
    let t0 = std::time::Instant::now();
    let g = rockvox_dem::packing::Growth { pressure: target, rate, balance: 1e-2, ..Default::default() };
    let r = { let mut k = 0u64; rockvox_dem::packing::grow_to_pressure(&mut sys, vol, &g, |f, p, u| { k += 1; if k % 500 == 0 { println!("block {k} factor {f:.6} p/p* {:.4} ufr {u:.2e} t {:.1}", p / target, t0.elapsed().as_secs_f64()) } }) };
    println!("{r:?} {:.1}s, p/p* {:.3}, rebuilds {}", t0.elapsed().as_secs_f64(), mean_stress(&sys, vol)/target, sys.rebuilds());
    let _ = solid_volume(&sys);
}
