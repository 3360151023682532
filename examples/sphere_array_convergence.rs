//! Voxelized porosity of SC/BCC/FCC sphere arrays against the cell resolution, with the rigorous
//! shell bound. Run: `cargo run --release --example sphere_array_convergence`.

use rockvox::generate::sphere_array::{sphere_array, Lattice, SphereSize};

fn main() {
    println!("| lattice | c | a (voxels) | r (voxels) | φ voxel | φ exact | error | bound |");
    println!("|---|---|---|---|---|---|---|---|");
    let h = 3f64.sqrt() / 2.0;
    for lattice in [Lattice::Sc, Lattice::Bcc, Lattice::Fcc] {
        let c = 0.3;
        for a in [8usize, 16, 32, 64, 128] {
            let (l, r) = sphere_array(lattice, a, [1, 1, 1], SphereSize::SolidFraction(c)).unwrap();
            let phi = l.iter().filter(|&&v| v == 0).count() as f64 / l.len() as f64;
            let m = lattice.basis().len() as f64;
            let bound = m * 4.0 / 3.0 * std::f64::consts::PI * ((r + h).powi(3) - (r - h).max(0.0).powi(3)) / (a as f64).powi(3);
            println!("| {lattice:?} | {c} | {a} | {r:.3} | {phi:.6} | {:.6} | {:+.2e} | {bound:.2e} |", 1.0 - c, phi - (1.0 - c));
        }
    }
}
