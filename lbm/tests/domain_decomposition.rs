//! The decomposed lattice against the whole one: the same populations bit for bit after many
//! steps, and the same permeability (to round-off of the sums' order), on 1–4 ranks run as
//! threads of this process ([`ThreadGroup`]; the MPI transport runs the same code).

use ndarray::Array3;
use rockvox_lbm::collision::Trt;
use rockvox_lbm::communicator::{Communicator, ThreadGroup};
use rockvox_lbm::domain_decomposition::{DecomposedSolver, Subdomain};
use rockvox_lbm::geometry::{Sphere, SphereWalls, WallDistance};
use rockvox_lbm::interpolated_bounce_back::CurvedLinks;
use rockvox_lbm::permeability::{permeability_tensor_on, PermeabilityConfig, PermeabilityResult};

/// Run `f` on each of `parts` thread ranks and collect what they return, in rank order.
fn on_ranks<R: Send>(parts: usize, f: impl Fn(&dyn Communicator) -> R + Sync) -> Vec<R> {
    std::thread::scope(|s| {
        let f = &f;
        let hs: Vec<_> = ThreadGroup::new(parts).into_iter().map(|c| s.spawn(move || f(&c))).collect();
        hs.into_iter().map(|h| h.join().unwrap()).collect()
    })
}

/// A seeded random pack of overlapping spheres (porosity about 0.45) in an `n³` periodic box.
fn pack(n: usize, count: usize, seed: u64) -> (Array3<bool>, Vec<Sphere>) {
    let mut r = seed;
    let mut next = || {
        r = r.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (r >> 11) as f64 / (1u64 << 53) as f64
    };
    let spheres: Vec<Sphere> = (0..count).map(|_| Sphere { centre: [next() * n as f64, next() * n as f64, next() * n as f64], radius: 2.0 + 2.5 * next() }).collect();
    let pore = Array3::from_shape_fn((n, n, n), |(z, y, x)| {
        let p = [x as f64 + 0.5, y as f64 + 0.5, z as f64 + 0.5];
        // Solid where the voxel centre is inside a sphere (nearest periodic image).
        !spheres.iter().any(|s| {
            let d2: f64 = (0..3).map(|a| { let d = (p[a] - s.centre[a]).abs(); d.min(n as f64 - d).powi(2) }).sum();
            d2 < s.radius * s.radius
        })
    });
    (pore, spheres)
}

/// Populations of every fluid node after `pairs` step pairs (natural order), in the whole
/// lattice's node order, gathered from `parts` ranks; with interpolated links when `walls`.
fn populations(pore: &Array3<bool>, periodic: [bool; 3], walls: Option<&SphereWalls>, parts: usize, pairs: usize) -> Vec<Vec<u32>> {
    let op = Trt::new(0.8, 3.0 / 16.0);
    on_ranks(parts, |comm| {
        let (sub, lat) = Subdomain::new(pore.view(), periodic, comm.rank(), comm.size()).unwrap();
        let curved = walls.map(|w| CurvedLinks::build(&lat, &sub.walls(w)));
        let mut d = DecomposedSolver::<f32>::new(sub, lat, comm).unwrap();
        d.solver.set_curved(curved);
        for _ in 0..pairs {
            d.step_pair(&op, [2e-5, 1e-5, -3e-5], false).unwrap();
        }
        let n = d.solver.lattice().len();
        let st = d.solver.lattice().stride();
        let f = d.solver.populations();
        // Each direction's values, gathered as the bits of f32s.
        (0..19)
            .map(|i| {
                let col: Vec<f32> = f[i * st..i * st + n].to_vec();
                d.gather(&col, 1).unwrap().1.iter().map(|v| v.to_bits()).collect()
            })
            .collect::<Vec<Vec<u32>>>()
    })
    .remove(0)
}

#[test]
fn populations_are_bit_identical_on_any_number_of_slabs() {
    let (pore, spheres) = pack(24, 40, 7);
    let walls = SphereWalls::new(spheres, [24.0; 3], [true; 3]);
    for (periodic, w) in [([true; 3], None), ([true, true, false], None), ([true; 3], Some(&walls))] {
        let whole = populations(&pore, periodic, w, 1, 60);
        for parts in 2..=4 {
            let cut = populations(&pore, periodic, w, parts, 60);
            assert!(whole == cut, "{parts} slabs, periodic {periodic:?}, interpolated {}: populations differ", w.is_some());
        }
    }
}

/// The slabs are balanced by fluid nodes: a sample dense at one end gets a thin slab there.
#[test]
fn slabs_balance_fluid_nodes_not_thickness() {
    let pore = Array3::from_shape_fn((40, 12, 12), |(z, y, x)| if z < 10 { true } else { (x + y) % 4 == 0 });
    let (sub, _) = Subdomain::new(pore.view(), [true; 3], 0, 2).unwrap();
    assert!(sub.slabs[0].len() < 12, "the dense end is a thin slab: {:?}", sub.slabs);
    assert!(sub.imbalance < 1.05, "imbalance {}", sub.imbalance);
}

fn k_on(pore: &Array3<bool>, walls: Option<&dyn WallDistance>, parts: usize, cfg: &PermeabilityConfig) -> PermeabilityResult {
    let runs = on_ranks(parts, |comm| permeability_tensor_on(pore, walls, &[0, 2], None, cfg, false, comm).unwrap().0);
    for r in &runs[1..] {
        for (a, b) in r.axes.iter().zip(&runs[0].axes) {
            assert_eq!(a.k_column, b.k_column, "every rank reports the same k");
        }
    }
    runs.into_iter().next().unwrap()
}

/// k on 2–4 slabs equals k on the whole lattice to round-off, with the same number of steps:
/// the populations are the same bit for bit, and the Darcy velocity sums in another order.
#[test]
fn permeability_is_the_same_on_any_number_of_slabs() {
    let (pore, spheres) = pack(24, 40, 11);
    let walls = SphereWalls::new(spheres, [24.0; 3], [true; 3]);
    // A duct: walls on the four lateral faces, driven along x and z.
    let duct = Array3::from_elem((20, 9, 9), true);
    let cfg = PermeabilityConfig { tol: 1e-6, ..Default::default() };
    let duct_cfg = PermeabilityConfig { walls: true, ..cfg.clone() };
    for (pore, w, cfg, name) in [(&pore, None, &cfg, "pack"), (&pore, Some(&walls as &dyn WallDistance), &cfg, "pack, interpolated"), (&duct, None, &duct_cfg, "duct")] {
        let whole = k_on(pore, w, 1, cfg);
        for parts in 2..=4 {
            let cut = k_on(pore, w, parts, cfg);
            for (a, b) in cut.axes.iter().zip(&whole.axes) {
                assert_eq!(a.steps, b.steps, "{name}, {parts} slabs: steps");
                for i in 0..3 {
                    let (x, y) = (a.k_column[i], b.k_column[i]);
                    assert!((x - y).abs() <= 1e-12 * b.k_column[b.axis].abs(), "{name}, {parts} slabs, axis {}: k_{i} {x} against {y}", a.axis);
                }
                assert!(a.converged && a.k_column[a.axis] > 0.0);
            }
        }
    }
}
