//! One solid fraction over many radii (staircase fluctuations): `cargo run --release --example zick_homsy_radius C K R1 R2 ...`
use rockvox::generate::sphere_array::{sphere_array, Lattice, SphereSize};
use rockvox::lbm::permeability::{permeability_tensor, PermeabilityConfig};
fn main() {
    let a: Vec<f64> = std::env::args().skip(1).map(|s| s.parse().unwrap()).collect();
    let (c, kz) = (a[0], a[1]);
    for &r0 in &a[2..] {
        let cell = (r0 * (4.0 * std::f64::consts::PI / (3.0 * c)).cbrt()).round() as usize;
        let (l, r) = sphere_array(Lattice::Sc, cell, [1, 1, 1], SphereSize::SolidFraction(c)).unwrap();
        let cfg = PermeabilityConfig { tol: 1e-7, ..Default::default() };
        let (res, _) = permeability_tensor(&l.mapv(|v| v == 0), &[0], None, &cfg, false).unwrap();
        let k = res.axes[0].k_column[0] / (r * r);
        let kzh = 2.0 / (9.0 * c * kz);
        println!("c={c} r={r:.2} cell={cell}: error {:+.2}% ({} steps, {:.1} s)", (k / kzh - 1.0) * 100.0, res.axes[0].steps, res.axes[0].wall_time_s);
    }
}
