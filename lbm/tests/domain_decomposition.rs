//! The decomposed lattice against the whole one: the same populations bit for bit after many
//! steps, and the same permeability (to round-off of the sums' order), on 1–4 ranks run as
//! threads of this process ([`ThreadGroup`]; the MPI transport runs the same code).

use ndarray::Array3;
use rockvox_lbm::collision::{Bgk, Mrt, Trt};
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
fn populations<C: rockvox_lbm::collision::Collide<f32> + Sync>(op: &C, pore: &Array3<bool>, periodic: [bool; 3], walls: Option<&SphereWalls>, parts: usize, pairs: usize) -> Vec<Vec<u32>> {
    on_ranks(parts, |comm| {
        let (sub, lat) = Subdomain::new(pore.view(), periodic, comm.rank(), comm.size()).unwrap();
        let curved = walls.map(|w| CurvedLinks::build(&lat, &sub.walls(w)));
        let mut d = DecomposedSolver::<f32>::new(sub, lat, comm).unwrap();
        d.solver.set_curved(curved);
        for _ in 0..pairs {
            d.step_pair(op, [2e-5, 1e-5, -3e-5], false).unwrap();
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
    let (trt, mrt, bgk) = (Trt::new(0.8, 3.0 / 16.0), Mrt::new(0.8), Bgk::new(0.8));
    for (periodic, w) in [([true; 3], None), ([true, true, false], None), ([true; 3], Some(&walls))] {
        let whole = [populations(&trt, &pore, periodic, w, 1, 60), populations(&mrt, &pore, periodic, w, 1, 60), populations(&bgk, &pore, periodic, w, 1, 60)];
        for parts in 2..=4 {
            let cut = [populations(&trt, &pore, periodic, w, parts, 60), populations(&mrt, &pore, periodic, w, parts, 60), populations(&bgk, &pore, periodic, w, parts, 60)];
            for (o, name) in ["TRT", "MRT", "BGK"].iter().enumerate() {
                assert!(whole[o] == cut[o], "{name}, {parts} slabs, periodic {periodic:?}, interpolated {}: populations differ", w.is_some());
            }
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

/// The colour model cut in 2–4 slabs: φ bit for bit equal to the whole lattice's after 10⁴
/// steps, and the saturation, each fluid's flux and its mass (sums in another order) equal to
/// round-off, with a driven flow, a wetting map and walls across z.
#[test]
fn color_model_is_the_same_on_any_number_of_slabs() {
    use rockvox_lbm::color_gradient::ColorParams;
    use rockvox_lbm::color_solver::Wetting;
    use rockvox_lbm::domain_decomposition::DecomposedColor;
    let (pore, _) = pack(16, 12, 5);
    // Non-wetting fluid in a slab across the flow; solid voxels alternate between two
    // affinities (a mixed-wet map).
    let nw = Array3::from_shape_fn(pore.dim(), |(_, _, x)| (4..10).contains(&x));
    let phi_s: Vec<f32> = (0..pore.len()).map(|v| if v % 3 == 0 { -0.6 } else { 0.4 }).collect();
    let params = ColorParams { force: [1e-5, 0.0, 3e-6], tau_n: 0.8, ..Default::default() };
    let steps = 10_000;
    let run = |parts: usize, periodic: [bool; 3]| {
        let wet = Wetting::PerVoxel { phi_s: phi_s.clone(), face: 0.2 };
        on_ranks(parts, |comm| {
            let mut d = DecomposedColor::<f32>::new(pore.view(), nw.view(), periodic, &wet, params, comm).unwrap();
            let mut sums = None;
            for s in 0..steps {
                sums = d.step(s + 1 == steps).unwrap();
            }
            let (_, phi) = d.phase_field().unwrap();
            (phi.iter().map(|v| v.to_bits()).collect::<Vec<u32>>(), sums.unwrap(), d.masses().unwrap())
        })
        .remove(0)
    };
    for periodic in [[true; 3], [true, true, false]] {
        let (phi1, s1, m1) = run(1, periodic);
        assert!(s1.finite && s1.flux_n[0].abs() > 0.0);
        for parts in 2..=4 {
            let (phi, s, m) = run(parts, periodic);
            if phi != phi1 {
                let bad: Vec<(usize, f32, f32)> = (0..phi.len()).filter(|&i| phi[i] != phi1[i]).map(|i| (i, f32::from_bits(phi[i]), f32::from_bits(phi1[i]))).take(5).collect();
                let nbad = (0..phi.len()).filter(|&i| phi[i] != phi1[i]).count();
                panic!("{parts} slabs, periodic {periodic:?}: φ differs at {nbad} of {} nodes, first {bad:?}", phi.len());
            }
            let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs().max(1e-30);
            assert!(close(s.volume_n, s1.volume_n) && close(m.0, m1.0) && close(m.1, m1.1), "{parts} slabs: saturation or mass");
            let scale = s1.flux_n.iter().chain(&s1.flux_w).fold(0.0f64, |m, v| m.max(v.abs()));
            for a in 0..3 {
                let ok = (s.flux_n[a] - s1.flux_n[a]).abs() <= 1e-12 * scale && (s.flux_w[a] - s1.flux_w[a]).abs() <= 1e-12 * scale;
                assert!(ok, "{parts} slabs: fluxes {s:?} against {s1:?}");
            }
        }
    }
}

/// The two-phase protocol (checks, steady-state test, Ca control) on 2 and 3 slabs gives the
/// checks of the whole lattice: the same steps, saturations and phase fluxes to round-off; on
/// 3, each rank reads only its own layers of the pore space and of the initial fluid.
#[test]
fn two_phase_protocol_is_the_same_on_any_number_of_slabs() {
    use rockvox_lbm::two_phase::{simulate_on, TwoPhaseConfig};
    let (pore, _) = pack(16, 12, 9);
    let nw = Array3::from_shape_fn(pore.dim(), |(z, _, _)| (5..11).contains(&z));
    let cfg = TwoPhaseConfig { force: [0.0, 0.0, 1e-5], max_steps: 3000, check_interval: 500, tol: 1e-3, ..Default::default() };
    let run = |parts: usize| on_ranks(parts, |comm| simulate_on(pore.view(), nw.view(), &cfg, None, comm, |_| {}).unwrap()).remove(0);
    // Each rank reading only its own layers of both volumes.
    let layered = |parts: usize| {
        let runs = on_ranks(parts, |comm| {
            let (p, n) = (Counted { pore: &pore, reads: Default::default() }, Counted { pore: &nw, reads: Default::default() });
            let r = rockvox_lbm::two_phase::simulate_layers(&p, &n, &cfg, None, comm, true, |_| {}).unwrap();
            let widest = p.reads.into_inner().unwrap().iter().chain(&n.reads.into_inner().unwrap()).map(|z| z.len()).max().unwrap();
            assert!(widest < 16, "a rank read the whole image");
            r
        });
        runs.into_iter().next().unwrap()
    };
    let whole = run(1);
    for parts in [2, 3] {
        let cut = if parts == 3 { layered(parts) } else { run(parts) };
        assert_eq!(cut.steps, whole.steps, "{parts} slabs");
        assert_eq!(cut.checks.len(), whole.checks.len());
        for (a, b) in cut.checks.iter().zip(&whole.checks) {
            let scale = b.q_n.iter().chain(&b.q_w).fold(0.0f64, |m, v| m.max(v.abs()));
            assert!((a.s_w - b.s_w).abs() < 1e-12, "{parts} slabs, step {}: S_w {} against {}", a.step, a.s_w, b.s_w);
            for i in 0..3 {
                assert!((a.q_n[i] - b.q_n[i]).abs() <= 1e-12 * scale && (a.q_w[i] - b.q_w[i]).abs() <= 1e-12 * scale, "{parts} slabs, step {}: fluxes", a.step);
            }
        }
        let (fa, fb) = (cut.fields.unwrap(), whole.fields.as_ref().unwrap().phi.clone());
        assert!(fa.phi.iter().zip(fb.iter()).all(|(x, y)| x.to_bits() == y.to_bits()), "{parts} slabs: φ field");
    }
}

/// A pore mask that records which layers each read asked for.
struct Counted<'a> {
    pore: &'a Array3<bool>,
    reads: std::sync::Mutex<Vec<std::ops::Range<usize>>>,
}

impl rockvox_lbm::slab_input::PoreLayers for Counted<'_> {
    fn shape(&self) -> (usize, usize, usize) {
        self.pore.dim()
    }
    fn layers(&self, z: std::ops::Range<usize>) -> rockvox_lbm::Result<Array3<bool>> {
        self.reads.lock().unwrap().push(z.clone());
        Ok(self.pore.slice(ndarray::s![z, .., ..]).to_owned())
    }
}

#[test]
fn ranks_reading_only_their_own_layers_get_the_whole_image_k() {
    // A pack whose porosity falls along z, so the balanced slabs differ from the even cut the
    // clusters are first found on; driven along x (in the slabs' plane) and z (across them).
    let (mut pore, _) = pack(28, 40, 11);
    for ((z, y, x), p) in pore.indexed_iter_mut() {
        if z > 18 && (x + y + z) % 3 == 0 {
            *p = false;
        }
    }
    let cfg = PermeabilityConfig { tol: 1e-5, ..Default::default() };
    let whole = permeability_tensor_on(&pore, None, &[0, 2], None, &cfg, false, &rockvox_lbm::communicator::Solo).unwrap().0;
    for parts in [2, 3] {
        let got = on_ranks(parts, |comm| {
            let src = Counted { pore: &pore, reads: Default::default() };
            let r = permeability_tensor_on(&src, None, &[0, 2], None, &cfg, false, comm).unwrap().0;
            (r, src.reads.into_inner().unwrap())
        });
        for (rank, (r, reads)) in got.iter().enumerate() {
            for (a, b) in whole.axes.iter().zip(&r.axes) {
                assert_eq!(a.steps, b.steps);
                let scale = a.k_column.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                for i in 0..3 {
                    assert!((a.k_column[i] - b.k_column[i]).abs() <= 1e-12 * scale, "{parts} ranks: {:?} against {:?}", a.k_column, b.k_column);
                }
                assert!(b.imbalance < 1.1, "balanced by percolating nodes: {}", b.imbalance);
            }
            assert_eq!(r.porosity_connected, whole.porosity_connected);
            // Every read is one rank's slab or a ghost layer: never the whole image.
            let widest = reads.iter().map(|z| z.len()).max().unwrap();
            assert!(widest <= 28 / parts + 28 / 4, "rank {rank} of {parts} read {widest} layers at once: {reads:?}");
            assert!(reads.iter().all(|z| z.len() < 28), "rank {rank} of {parts} read the whole image");
        }
    }
    // Mirrored along the driven z: each rank reads its layers of the doubled domain, some of
    // them reflected.
    let cfg = PermeabilityConfig { mirror: true, ..cfg };
    let whole = permeability_tensor_on(&pore, None, &[2], None, &cfg, false, &rockvox_lbm::communicator::Solo).unwrap().0;
    for parts in [3, 4] {
        let got = on_ranks(parts, |comm| permeability_tensor_on(&Counted { pore: &pore, reads: Default::default() }, None, &[2], None, &cfg, false, comm).unwrap().0);
        let (a, b) = (&whole.axes[0], &got[0].axes[0]);
        assert_eq!(a.steps, b.steps);
        assert!((a.k_column[2] - b.k_column[2]).abs() <= 1e-12 * a.k_column[2].abs(), "mirrored, {parts} ranks: {:?} against {:?}", a.k_column, b.k_column);
    }
}

#[test]
fn interior_nodes_come_first_and_read_no_ghost() {
    let (pore, _) = pack(24, 30, 5);
    for parts in [2, 3] {
        for rank in 0..parts {
            let (_, lat) = Subdomain::new(pore.view(), [true; 3], rank, parts).unwrap();
            let (n, b, st) = (lat.len(), lat.interior(), lat.stride());
            assert_eq!(b % rockvox_lbm::collision::LANES, 0);
            assert!(b > n / 2, "a slab of {} layers is mostly interior: {b} of {n}", 24 / parts);
            let reads_ghost = |k: usize| (1..19).any(|j| lat.table().slot(j, k) as usize % st >= n);
            assert!((0..b).all(|k| !reads_ghost(k)), "{parts} slabs, rank {rank}: an interior node reads a ghost");
            assert!((b..n).any(reads_ghost), "the boundary nodes are the ones that read ghosts");
        }
    }
}

/// A checkpoint written on 2 ranks resumes on 1, 2 and 3: the run ends with the populations of
/// the uninterrupted run on the resuming rank count, so with its k.
#[test]
fn a_checkpoint_resumes_on_another_number_of_ranks() {
    use rockvox_lbm::permeability::CheckpointConfig;
    let (pore, _) = pack(20, 24, 3);
    let dir = tempfile::tempdir().unwrap();
    let cfg = |max_steps: u64, path: &std::path::Path, resume: bool| PermeabilityConfig {
        tol: 1e-12,
        max_steps,
        check_interval: 50,
        checkpoint: Some(CheckpointConfig { path: path.to_path_buf(), every_s: 1e9, every_steps: Some(100), resume }),
        ..Default::default()
    };
    let run = |parts: usize, c: &PermeabilityConfig| on_ranks(parts, |comm| permeability_tensor_on(&pore, None, &[2], None, c, true, comm).unwrap()).remove(0);
    for parts in [1, 2, 3] {
        let base = dir.path().join(format!("to{parts}")).join("checkpoint");
        std::fs::create_dir_all(base.parent().unwrap()).unwrap();
        // Stopped at 300 steps (its last checkpoint) on 2 ranks, then on `parts` to 600.
        run(2, &cfg(300, &base, false));
        assert!(base.with_file_name("checkpoint-z-rank1of2").is_file(), "a file per rank");
        let (resumed, fr) = run(parts, &cfg(600, &base, true));
        let (plain, fp) = run(parts, &cfg(600, &dir.path().join(format!("plain{parts}")), false));
        let bits = |f: &rockvox_lbm::permeability::Fields| -> Vec<u32> { f.velocity.iter().flat_map(|u| u.map(f32::to_bits)).collect() };
        assert_eq!(bits(&fr.unwrap()), bits(&fp.unwrap()), "{parts} ranks: the velocity field, bit for bit");
        let (a, b) = (&resumed.axes[0], &plain.axes[0]);
        assert_eq!(a.resumed_from, 300, "{parts} ranks resumed from the 2-rank checkpoint");
        assert_eq!(a.steps, b.steps);
        // The same populations; the convergence history before step 300 was summed on 2 ranks,
        // so k (read through it) agrees to round-off.
        for i in 0..3 {
            assert!((a.k_column[i] - b.k_column[i]).abs() <= 1e-12 * b.k_column[2].abs(), "{parts} ranks: {:?} against {:?}", a.k_column, b.k_column);
        }
    }
}
