//! The engine against closed-form answers: collision times, restitution, energy conservation and
//! a lattice under uniaxial compression. Tolerances are stated with their reason at each test.

use rockvox_dem::contact::{damping_ratio, PairProps};
use rockvox_dem::love_weber;
use rockvox_dem::{hertz_mindlin, linear, Domain, Law, Material, Settings, System, Wall, V3};

fn sand() -> Material {
    Material::named("sand").unwrap()
}

fn open_box(l: f64) -> Domain {
    Domain { lo: [-l; 3], hi: [l; 3], periodic: [false; 3] }
}

/// Two equal grains approaching head-on at `v` each: (contact duration, exit speed / entry speed).
fn collide(law: Law, restitution: f64, v: f64, dt: f64) -> (f64, f64) {
    let r = 3e-4;
    let settings = Settings { law, local_damping: 0.0, restitution, dt, ..Settings::default() };
    let mut sys = System::new(open_box(1e-2), vec![sand()], settings).unwrap();
    sys.add_grain([-r - 1e-6, 0.0, 0.0], r, 0).unwrap();
    sys.add_grain([r + 1e-6, 0.0, 0.0], r, 0).unwrap();
    sys.grains.vel[0] = V3::new(v, 0.0, 0.0);
    sys.grains.vel[1] = V3::new(-v, 0.0, 0.0);
    sys.refresh().unwrap();
    // Overlap is linear in time between steps: find its zero crossings by interpolation.
    let overlap = |s: &System| 2.0 * r - (s.grains.pos[1] - s.grains.pos[0]).norm();
    let (mut t_in, mut t_out) = (None, None);
    let mut prev = (sys.time, overlap(&sys));
    for _ in 0..1_000_000 {
        sys.step().unwrap();
        let now = (sys.time, overlap(&sys));
        if prev.1 <= 0.0 && now.1 > 0.0 && t_in.is_none() {
            t_in = Some(prev.0 + (now.0 - prev.0) * (-prev.1) / (now.1 - prev.1));
        }
        if t_in.is_some() && prev.1 > 0.0 && now.1 <= 0.0 {
            t_out = Some(prev.0 + (now.0 - prev.0) * prev.1 / (prev.1 - now.1));
            break;
        }
        prev = now;
    }
    // A few more steps so the velocities are free-flight ones.
    sys.run(3).unwrap();
    let vout = (sys.grains.vel[1][0] - sys.grains.vel[0][0]) / (2.0 * v);
    (t_out.expect("the grains separate") - t_in.unwrap(), vout)
}

fn pair(law_r: f64) -> PairProps {
    let m = sand();
    let mass = m.density * 4.0 / 3.0 * std::f64::consts::PI * law_r.powi(3);
    PairProps::grains(law_r, mass, &m, law_r, mass, &m)
}

/// Linear law: the contact is half a period of the spring, π√(m*/k_n). With 100 steps per
/// contact velocity Verlet's phase error is (ωΔt)²/24 ≈ 4·10⁻⁵, so 1 % is far outside the
/// integrator's error yet catches any mistake in the stiffness (a factor 2 in k_n is 41 %).
#[test]
fn linear_collision_lasts_half_a_period() {
    let p = pair(3e-4);
    let tc = linear::collision_time(&p);
    let (t, e) = collide(Law::Linear, 1.0, 0.1, tc / 100.0);
    assert!((t / tc - 1.0).abs() < 0.01, "duration {t:e} s, expected {tc:e} s");
    assert!((e - 1.0).abs() < 1e-3, "an elastic collision keeps its speed, e = {e}");
}

/// Hertz: duration 2.9433 δ_m/v. The force is not linear in δ, so the time step's error is
/// larger near first touch; 400 steps per contact keep it under 0.2 %.
#[test]
fn hertz_collision_time() {
    let p = pair(3e-4);
    // `v` is the speed of approach; each grain moves at v/2.
    for v in [0.05, 0.5] {
        let tc = hertz_mindlin::collision_time(&p, v);
        let (t, e) = collide(Law::HertzMindlin, 1.0, 0.5 * v, tc / 400.0);
        assert!((t / tc - 1.0).abs() < 0.01, "v = {v}: duration {t:e} s, expected {tc:e} s");
        assert!((e - 1.0).abs() < 1e-3, "e = {e}");
    }
}

/// A linear dashpot of damping ratio β gives restitution e = exp(−βπ/√(1 − β²)): the set e
/// comes back to 1 %, and the damped contact lasts π/(ω√(1 − β²)).
#[test]
fn dashpot_restitution() {
    let p = pair(3e-4);
    let tc = linear::collision_time(&p);
    for e_set in [0.9, 0.5, 0.2] {
        let (t, e) = collide(Law::Linear, e_set, 0.1, tc / 200.0);
        assert!((e / e_set - 1.0).abs() < 0.01, "set {e_set}, got {e}");
        let b = damping_ratio(e_set);
        let td = tc / (1.0 - b * b).sqrt();
        assert!((t / td - 1.0).abs() < 0.01, "set {e_set}: lasted {t:e}, expected {td:e}");
    }
}

/// A jostling periodic crowd of frictionless grains, no damping.
fn crowd(friction: f64, safety: f64) -> System {
    let mut m = sand();
    m.friction = friction;
    let l = 4e-3;
    let domain = Domain { lo: [0.0; 3], hi: [l; 3], periodic: [true; 3] };
    let settings = Settings { local_damping: 0.0, safety, ..Settings::default() };
    let mut sys = System::new(domain, vec![m], settings).unwrap();
    // A 6³ simple-cubic arrangement of slightly oversized grains, so every grain starts in contact,
    // plus random velocities from a fixed sequence.
    let a = l / 6.0;
    let mut seed = 12345u64;
    let mut rnd = || {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
    };
    for k in 0..6 {
        for j in 0..6 {
            for i in 0..6 {
                let x = [(i as f64 + 0.5) * a + 0.1 * a * rnd(), (j as f64 + 0.5) * a + 0.1 * a * rnd(), (k as f64 + 0.5) * a + 0.1 * a * rnd()];
                let g = sys.add_grain(x, 0.52 * a * (1.0 + 0.1 * rnd()), 0).unwrap();
                sys.grains.vel[g] = V3::new(rnd(), rnd(), rnd()) * 0.05;
                sys.grains.omega[g] = V3::new(rnd(), rnd(), rnd()) * 200.0;
            }
        }
    }
    sys.refresh().unwrap();
    sys
}

/// Largest relative departure of the energy balance from its start over `steps` steps.
fn worst_drift(sys: &mut System, steps: u64) -> f64 {
    let e0 = sys.energy().balance();
    let mut worst: f64 = 0.0;
    for _ in 0..steps / 10 {
        sys.run(10).unwrap();
        worst = worst.max((sys.energy().balance() / e0 - 1.0).abs());
    }
    worst
}

/// Zero damping, no friction: kinetic + elastic energy is conserved. Velocity Verlet conserves a
/// shadow energy exactly and the true one to O((ωΔt)²): the error must fall fourfold when the
/// step halves, and at 0.002 of the critical step stay below 10⁻⁶ over 10⁴ steps. (At the default
/// 0.2 it is 5·10⁻³ in this crowd, whose elastic energy is 40 % of the total; see docs/dem.md.)
#[test]
fn energy_is_conserved_without_damping_or_friction() {
    let coarse = worst_drift(&mut crowd(0.0, 0.01), 20_000);
    let fine = worst_drift(&mut crowd(0.0, 0.005), 40_000);
    let order = (coarse / fine).log2();
    assert!((order - 2.0).abs() < 0.3, "error {coarse:e} → {fine:e} is not second order ({order:.2})");
    let mut sys = crowd(0.0, 0.002);
    let worst = worst_drift(&mut sys, 10_000);
    let (c, _) = sys.contact_counts();
    assert!(c > 100, "the crowd keeps colliding ({c} contacts)");
    assert!(worst < 1e-6, "energy drifted by {worst:e}");
}

/// With friction the books close: kinetic + elastic energy + the slip work stays constant. Half
/// the energy goes to friction here; the balance, second order in Δt like the motion, closes to
/// 10⁻⁴ at 0.01 of the critical step (it is 1.2·10⁻² at the default 0.2).
#[test]
fn friction_dissipation_closes_the_energy_balance() {
    let mut sys = crowd(0.5, 0.01);
    let e0 = sys.energy().balance();
    sys.run(20_000).unwrap();
    let e = sys.energy();
    assert!(e.friction > 0.3 * e0, "friction dissipated {:e} of {:e}", e.friction, e0);
    assert!((e.balance() / e0 - 1.0).abs() < 1e-4, "balance off by {:e} (friction {:e})", e.balance() / e0 - 1.0, e.friction / e0);
}

/// A simple-cubic column of n grains of diameter D, periodic laterally, pressed between two walls
/// of the same material (so every spring, grain–grain or grain–wall, has the same k_n): at rest
/// σ_zz = K_n ε / D, with ε the strain of the grain centres. Both the wall stress and the
/// Love–Weber stress of the grains must match to 10⁻⁶ (the equilibrium reached), and the lateral
/// stresses stay zero.
#[test]
fn simple_cubic_lattice_under_uniaxial_compression() {
    let m = sand();
    let r = 3e-4;
    let d = 2.0 * r;
    let (n_lat, n_z) = (4, 6);
    let l = n_lat as f64 * d;
    let h = n_z as f64 * d;
    let domain = Domain { lo: [0.0, 0.0, 0.0], hi: [l, l, h], periodic: [true, true, false] };
    let mut sys = System::new(domain, vec![m.clone()], Settings { local_damping: 0.7, ..Settings::default() }).unwrap();
    for k in 0..n_z {
        for j in 0..n_lat {
            for i in 0..n_lat {
                sys.add_grain([(i as f64 + 0.5) * d, (j as f64 + 0.5) * d, (k as f64 + 0.5) * d], r, 0).unwrap();
            }
        }
    }
    sys.add_wall(Wall::horizontal(0.0, true, 0)).unwrap();
    let top = sys.add_wall(Wall::horizontal(h, false, 0)).unwrap();
    let dt = sys.dt();
    let closure = 1e-3 * h;
    let steps = 4000;
    sys.walls[top].velocity = closure / (steps as f64 * dt);
    sys.run(steps).unwrap();
    sys.walls[top].velocity = 0.0;
    for _ in 0..200 {
        sys.run(500).unwrap();
        if sys.unbalanced_force_ratio() < 1e-9 {
            break;
        }
    }
    let kn = linear::stiffness(r, &m, r, &m).0;
    let zs: Vec<f64> = sys.grains.pos.iter().map(|p| p[2]).collect();
    let (zmin, zmax) = zs.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &z| (a.min(z), b.max(z)));
    let eps = 1.0 - (zmax - zmin) / ((n_z - 1) as f64 * d);
    let expected = kn * eps / d;
    let area = l * l;
    let wall = sys.wall_force(top)[2].abs() / area;
    assert!((wall / expected - 1.0).abs() < 1e-6, "wall σ {wall:e} Pa, K_n ε/D = {expected:e} Pa");
    let top_pos = sys.walls[top].position();
    let moments = love_weber::grain_moments(&sys);
    let s = love_weber::stress_in_box(&sys, &moments, [0.0, 0.0, 0.0], [l, l, top_pos]);
    assert!((s[(2, 2)] / expected - 1.0).abs() < 1e-6, "Love–Weber σ_zz {:e}, expected {expected:e}", s[(2, 2)]);
    assert!(s[(0, 0)].abs() < 1e-9 * expected && s[(1, 1)].abs() < 1e-9 * expected, "lateral stress {s}");
    // The closure is shared by n_z + 1 equal springs.
    let per_spring = (h - top_pos) / (n_z + 1) as f64;
    assert!((eps * d / per_spring - 1.0).abs() < 1e-6);
}

/// Same inputs, same bits, on one thread or two.
#[test]
fn deterministic_on_any_thread_count() {
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let mut sys = crowd(0.5, 0.2);
            sys.settings.local_damping = 0.3;
            sys.run(2000).unwrap();
            (sys.grains.pos.clone(), sys.energy())
        })
    };
    let (a, ea) = run(1);
    let (b, eb) = run(2);
    assert!(a == b, "positions differ between 1 and 2 threads");
    assert_eq!(ea, eb);
}

/// A wall shift moves where a grain meets the wall and nothing else: a grain resting on a floor
/// under gravity (local damping brings it to rest) settles with the same overlap, lower by the
/// shift; its neighbour without a shift stays where it was; the Love–Weber contact point follows.
#[test]
fn a_wall_shift_lowers_the_grain_it_is_set_for_by_the_shift() {
    let r = 3e-4;
    let settings = Settings { law: Law::HertzMindlin, gravity: [0.0, 0.0, -1e4], ..Settings::default() };
    let rest = |shift: f64| -> (f64, f64, f64) {
        let mut sys = System::new(open_box(1e-2), vec![sand()], settings.clone()).unwrap();
        sys.add_grain([0.0, 0.0, r], r, 0).unwrap();
        sys.add_grain([3.0 * r, 0.0, r], r, 0).unwrap();
        let floor = sys.add_wall(Wall::horizontal(0.0, true, 0)).unwrap();
        sys.set_wall_shifts(floor, &[shift, 0.0]).unwrap();
        sys.run(60_000).unwrap();
        let m = love_weber::grain_moments(&sys);
        (sys.grains.pos[0][2], sys.grains.pos[1][2], m[0][(2, 2)])
    };
    let (z0, n0, m0) = rest(0.0);
    let s = 2e-6;
    let (z1, n1, m1) = rest(s);
    assert!(((z0 - z1) / s - 1.0).abs() < 1e-6, "lowered by {:e} for a shift of {s:e}", z0 - z1);
    assert!((n0 - n1).abs() < 1e-15, "the other grain moved by {:e}", n1 - n0);
    // The moment is the weight times the centre's height above the contact: r less the overlap.
    assert!((m1 / m0 - 1.0).abs() < 1e-6, "{m1:e} against {m0:e}");
    let mut sys = System::new(open_box(1e-2), vec![sand()], settings).unwrap();
    sys.add_grain([0.0; 3], r, 0).unwrap();
    let w = sys.add_wall(Wall::horizontal(-r, true, 0)).unwrap();
    assert!(sys.set_wall_shifts(w, &[0.0, 0.0]).is_err() && sys.set_wall_shifts(w + 1, &[0.0]).is_err() && sys.set_wall_shifts(w, &[f64::NAN]).is_err());
}
