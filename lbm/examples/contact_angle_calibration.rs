//! Measures the contact angle of 2D sessile drops across the wall phase value φ_s, the table
//! behind `rockvox_lbm::contact_angle::CALIBRATION`.
//!
//! `cargo run --release -p rockvox-lbm --example contact_angle_calibration [RADIUS] [mrt|trt] [PHI_S,…]`
//! (default φ_s: −0.9, −0.8 … 0.8, 0.9)
use rockvox_lbm::color_gradient::{ColorParams, Relaxation};
use rockvox_lbm::contact_angle::simulate_sessile_drop;

fn main() {
    let r: f64 = std::env::args().nth(1).map(|v| v.parse().expect("radius")).unwrap_or(20.0);
    let max_steps: u64 = std::env::var("MAX_STEPS").ok().map(|v| v.parse().expect("MAX_STEPS")).unwrap_or(60_000);
    let relaxation: Relaxation = std::env::args().nth(2).map(|v| v.parse().expect("mrt or trt")).unwrap_or_default();
    let p = ColorParams { relaxation, ..ColorParams::default() };
    println!("# radius {r}, alpha {}, beta {}, tau 1, {}", p.alpha, p.beta, relaxation.name());
    println!("phi_s,theta_deg,steps,seconds");
    let phis: Vec<f64> = match std::env::args().nth(3) {
        Some(l) => l.split(',').map(|v| v.parse().expect("phi_s")).collect(),
        None => std::iter::once(-0.9).chain((0..=8).map(|i| -0.8 + 0.2 * i as f64)).chain(std::iter::once(0.9)).collect(),
    };
    for phi_s in phis {
        let t = std::time::Instant::now();
        match simulate_sessile_drop::<f64>(phi_s, p, r, max_steps) {
            Ok((a, steps)) => println!("{phi_s:.2},{a:.2},{steps},{:.1}", t.elapsed().as_secs_f64()),
            Err(e) => println!("{phi_s:.2},NaN,0,0 # {e}"),
        }
    }
}
