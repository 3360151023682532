//! The DEM side of the peer comparison in docs/dem.md: a seated pack snapshot (`rockvox pack`'s
//! sphere CSV) compressed between its two walls, the top one moving down at a constant speed,
//! with the contact law and damping a LIGGGHTS input can state as well (Hertz–Mindlin with the
//! history shear spring, a viscous dashpot from a restitution coefficient, no local damping).
//! Prints `step,closure_mm,stress_top_psi,stress_bottom_psi,porosity` every `STEPS/100` steps, and
//! the time step and the grain-steps per second on stderr.
//!
//! `cargo run --release --example dem_peer_compress SNAPSHOT.csv CLOSURE_MM STEPS RESTITUTION`
//!
//! Grains are ceramic (E 100 GPa, ν 0.25, μ 0.4, 3200 kg/m³), walls rock (E 20 GPa, ν 0.25,
//! μ 0.5); the grain–wall friction is the smaller, 0.4.

use rockvox::dem::{Domain, Law, Material, Settings, System, Wall};
use rockvox::io::sphere_list::read_csv;

fn main() {
    let a: Vec<String> = std::env::args().collect();
    if a.len() != 5 {
        eprintln!("usage: dem_peer_compress SNAPSHOT.csv CLOSURE_MM STEPS RESTITUTION");
        std::process::exit(2);
    }
    let (rows, bx) = read_csv(std::path::Path::new(&a[1])).expect("snapshot");
    let bx = bx.expect("the snapshot's # box_mm line");
    let closure = a[2].parse::<f64>().expect("closure, mm") * 1e-3;
    let steps: u64 = a[3].parse().expect("steps");
    let e: f64 = a[4].parse().expect("restitution");
    let [lx, ly, h] = [bx.size_mm[0] * 1e-3, bx.size_mm[1] * 1e-3, bx.size_mm[2] * 1e-3];
    let domain = Domain { lo: [0.0; 3], hi: [lx, ly, h], periodic: [bx.periodic[0], bx.periodic[1], false] };
    let settings = Settings { law: Law::HertzMindlin, local_damping: 0.0, restitution: e, skin: 0.4, ..Settings::default() };
    let mut sys = System::new(domain, vec![Material::named("ceramic").unwrap(), Material::named("rock").unwrap()], settings).unwrap();
    for r in &rows {
        sys.add_grain([r.centre_mm[0] * 1e-3, r.centre_mm[1] * 1e-3, r.centre_mm[2] * 1e-3], r.radius_mm * 1e-3, 0).unwrap();
    }
    let bottom = sys.add_wall(Wall::horizontal(0.0, true, 1)).unwrap();
    let top = sys.add_wall(Wall::horizontal(h, false, 1)).unwrap();
    let dt = sys.dt();
    let v = closure / (steps as f64 * dt);
    sys.walls[top].velocity = v;
    let solid: f64 = rows.iter().map(|r| 4.0 / 3.0 * std::f64::consts::PI * (r.radius_mm * 1e-3).powi(3)).sum();
    let psi = |pa: f64| pa / 6_894.757_293_168;
    eprintln!("dt {dt:e} s, wall speed {v:e} m/s, {} grains", rows.len());
    println!("step,closure_mm,stress_top_psi,stress_bottom_psi,porosity");
    let every = (steps / 100).max(1);
    let t = std::time::Instant::now();
    for k in 0..=steps {
        if k % every == 0 {
            let ht = sys.walls[top].position() - sys.walls[bottom].position();
            let st = psi(sys.wall_force(top)[2].abs() / (lx * ly));
            let sb = psi(sys.wall_force(bottom)[2].abs() / (lx * ly));
            println!("{k},{},{st},{sb},{}", (h - ht) * 1e3, 1.0 - solid / (lx * ly * ht));
        }
        if k < steps {
            sys.step().unwrap();
        }
    }
    let s = t.elapsed().as_secs_f64();
    eprintln!("{steps} steps in {s:.2} s: {:.3e} grain-steps/s", rows.len() as f64 * steps as f64 / s);
}
