//! The relative-permeability protocol on the layered slit: wetting films on both walls, a
//! non-wetting core, given as a fluid state (the layered state that an opening cannot make).
//! Analytic (co-current Poiseuille layers): k_rw = S_w²(3 − S_w)/2,
//! k_rn = S_n[3M/2 + S_n²(1 − 3M/2)], within the 3 %. Measured at 48 nodes across: 0.4 %
//! (M = 1, S_w 0.5) and 0.7 % (M = 0.25, S_w 0.67); the diffuse interface's error falls at second
//! order with the width (docs/color.md), so a thinner slit would approach the bound.

use ndarray::Array3;
use rockvox::analysis::relperm::{point, reference};
use rockvox::lbm::two_phase::TwoPhaseConfig;

#[test]
fn layered_slit_through_the_protocol() {
    let h = 48;
    let shape = (h + 2, 2, 2);
    let pore = Array3::from_shape_fn(shape, |(z, _, _)| z >= 1 && z <= h);
    for (film, m) in [(12usize, 1.0f64), (16, 0.25)] {
        let cfg = TwoPhaseConfig {
            contact_angle_deg: 0.0,
            viscosity_ratio: m,
            force: [1e-6, 0.0, 0.0],
            periodic: [true, true, false],
            max_steps: 300_000,
            check_interval: 1000,
            tol: 1e-7,
            ..Default::default()
        };
        let rf = reference(&pore, &cfg).unwrap();
        assert!(rf.converged);
        let core = Array3::from_shape_fn(shape, |(z, _, _)| z > film && z <= h - film);
        let p = point(&pore, &core, &cfg, &rf, None, "layers", |_| {}).unwrap();
        let sw = p.s_w;
        let (ew, en) = (sw * sw * (3.0 - sw) / 2.0, (1.0 - sw) * (1.5 * m + (1.0 - sw).powi(2) * (1.0 - 1.5 * m)));
        eprintln!("M {m} S_w {sw:.4}: k_rw {:.4} ({ew:.4}), k_rn {:.4} ({en:.4}), {} steps, converged {}", p.k_rw, p.k_rn, p.steps, p.converged);
        assert!(p.converged, "not steady in {} steps", p.steps);
        assert!((p.k_rw - ew).abs() / ew < 0.03, "k_rw {} vs {ew}", p.k_rw);
        assert!((p.k_rn - en).abs() / en < 0.03, "k_rn {} vs {en}", p.k_rn);
    }
}

/// Capillary-number control on the layered slit: started at 4× the force that gives the target
/// Ca, the controller settles the flow, steps the force down and holds it; the point is steady
/// (the test fires before the step cap) with the k_r of the run made at the target's force.
#[test]
fn capillary_number_control_reaches_the_target_and_keeps_k_r() {
    use rockvox::lbm::ca_control::CaControl;
    let h = 32;
    let shape = (h + 2, 2, 2);
    let pore = Array3::from_shape_fn(shape, |(z, _, _)| z >= 1 && z <= h);
    let core = Array3::from_shape_fn(shape, |(z, _, _)| z > 8 && z <= h - 8);
    let base = TwoPhaseConfig {
        contact_angle_deg: 0.0,
        viscosity_ratio: 0.5,
        force: [1e-6, 0.0, 0.0],
        periodic: [true, true, false],
        max_steps: 400_000,
        check_interval: 1000,
        tol: 1e-6,
        ..Default::default()
    };
    let rf = reference(&pore, &base).unwrap();
    let plain = point(&pore, &core, &base, &rf, None, "layers", |_| {}).unwrap();
    assert!(plain.converged && plain.ca_status.is_none());
    let controlled = TwoPhaseConfig { force: [4e-6, 0.0, 0.0], ca_control: Some(CaControl { target: plain.ca, tolerance: 0.01, ..Default::default() }), ..base.clone() };
    let mut forces = Vec::new();
    let p = point(&pore, &core, &controlled, &rf, None, "layers", |c| forces.push(c.force[0])).unwrap();
    forces.dedup();
    eprintln!("target Ca {:.4e}: reached {:.4e} at force {:.4e} after forces {forces:?}, {} steps (plain {}); k_rw {:.5} / {:.5}, k_rn {:.5} / {:.5}", plain.ca, p.ca, p.force_lattice, p.steps, plain.steps, p.k_rw, plain.k_rw, p.k_rn, plain.k_rn);
    assert_eq!(p.ca_status.as_deref(), Some("reached"));
    assert!(p.converged, "not steady in {} steps", p.steps);
    assert!((p.force_lattice / 1e-6 - 1.0).abs() < 0.02, "force {}", p.force_lattice);
    assert!(forces.len() <= 6, "the force changed {} times: {forces:?}", forces.len() - 1);
    // The same point at the same force: k_r agree to the steady tolerance's effect.
    assert!((p.k_rw / plain.k_rw - 1.0).abs() < 0.01 && (p.k_rn / plain.k_rn - 1.0).abs() < 0.01, "{} {} vs {} {}", p.k_rw, p.k_rn, plain.k_rw, plain.k_rn);
}

/// The slit is the same seen from −x: driven the other way, its k_r (signed fluxes over the
/// signed reference flux) are the same to round-off.
#[test]
fn reversed_drive_gives_the_same_k_r() {
    let h = 24;
    let shape = (h + 2, 2, 2);
    let pore = Array3::from_shape_fn(shape, |(z, _, _)| z >= 1 && z <= h);
    let core = Array3::from_shape_fn(shape, |(z, _, _)| z > 6 && z <= h - 6);
    let run = |f: f64| {
        let cfg = TwoPhaseConfig { contact_angle_deg: 0.0, viscosity_ratio: 0.5, force: [f, 0.0, 0.0], periodic: [true, true, false], max_steps: 20_000, check_interval: 1000, tol: 0.0, ..Default::default() };
        let rf = reference(&pore, &cfg).unwrap();
        point(&pore, &core, &cfg, &rf, None, "layers", |_| {}).unwrap()
    };
    let (a, b) = (run(1e-6), run(-1e-6));
    assert!(a.k_rw > 0.2 && a.k_rn > 0.1, "{} {}", a.k_rw, a.k_rn);
    assert!((a.k_rw - b.k_rw).abs() < 1e-9 && (a.k_rn - b.k_rn).abs() < 1e-9, "+x {} {}, −x {} {}", a.k_rw, a.k_rn, b.k_rw, b.k_rn);
}

/// Extrapolated convergence on the layered slit (48 nodes, M 0.25, the film of the first test):
/// the steady test on the fluxes' Aitken limits fires before the test on the measured fluxes,
/// and the limits give the k_r of a run converged ten times tighter.
#[test]
fn extrapolated_steady_state_is_sooner_and_as_close() {
    use rockvox::lbm::permeability::Convergence;
    let h = 48;
    let shape = (h + 2, 2, 2);
    let pore = Array3::from_shape_fn(shape, |(z, _, _)| z >= 1 && z <= h);
    let core = Array3::from_shape_fn(shape, |(z, _, _)| z > 16 && z <= h - 16);
    let cfg = |tol: f64, convergence| TwoPhaseConfig {
        contact_angle_deg: 0.0,
        viscosity_ratio: 0.25,
        force: [1e-6, 0.0, 0.0],
        periodic: [true, true, false],
        max_steps: 400_000,
        check_interval: 500,
        tol,
        convergence,
        ..Default::default()
    };
    let base = cfg(1e-5, Convergence::Plain);
    let rf = reference(&pore, &base).unwrap();
    let plain = point(&pore, &core, &base, &rf, None, "layers", |_| {}).unwrap();
    let extra = point(&pore, &core, &cfg(1e-5, Convergence::Extrapolated), &rf, None, "layers", |_| {}).unwrap();
    let tight = point(&pore, &core, &cfg(1e-6, Convergence::Plain), &rf, None, "layers", |_| {}).unwrap();
    let err = |p: &rockvox::analysis::relperm::PointResult| ((p.k_rw / tight.k_rw - 1.0).abs()).max((p.k_rn / tight.k_rn - 1.0).abs());
    eprintln!(
        "plain {} steps (k_r off by {:.2e}), extrapolated {} steps (off by {:.2e}, gap {:?}), tight {} steps",
        plain.steps, err(&plain), extra.steps, err(&extra), extra.extrapolation_gap, tight.steps
    );
    assert!(plain.converged && extra.converged && tight.converged);
    assert!(extra.steps < plain.steps, "extrapolated {} steps against plain {}", extra.steps, plain.steps);
    assert!(err(&extra) <= err(&plain).max(1e-4), "extrapolated k_r off by {} against plain {}", err(&extra), err(&plain));
}

/// Continuation's state: from a drainage state at S_w 0.7 of an overlapping-sphere pack, a drier
/// target keeps every non-wetting voxel and adds the change next to it (drainage from the
/// interfaces), a wetter one only removes non-wetting voxels (imbibition from the interfaces),
/// and each reaches its target to within the invasion's step.
#[test]
fn continued_state_places_only_the_change_of_saturation() {
    use rockvox::analysis::two_phase::{continued_state, initial_states, InitMethod};
    let (labels, _) = rockvox::generate::porous_media::overlapping_spheres([40, 40, 40], 5.0, 0.4, 7).unwrap();
    let pore = labels.mapv(|v| v == 0);
    let start = initial_states(&pore, &[0.7], &InitMethod::drainage(rockvox_morphology::drainage::Face::XMin, false), None).unwrap().remove(0);
    let n = pore.iter().filter(|&&p| p).count() as f64;
    let s_w = |m: &Array3<bool>| 1.0 - m.iter().zip(pore.iter()).filter(|(&w, &p)| w && p).count() as f64 / n;
    for target in [0.5, 0.85, 0.7] {
        let c = continued_state(&pore, &start.nonwetting, target, None, None).unwrap();
        let got = s_w(&c.nonwetting);
        assert!((got - target).abs() < 0.005, "target {target}: S_w {got}");
        let removed = start.nonwetting.iter().zip(c.nonwetting.iter()).filter(|(&a, &b)| a && !b).count();
        let added = start.nonwetting.iter().zip(c.nonwetting.iter()).filter(|(&a, &b)| !a && b).count();
        if target < 0.7 {
            assert_eq!(removed, 0, "drainage removed non-wetting voxels");
        } else if target > 0.7 {
            assert_eq!(added, 0, "imbibition added non-wetting voxels");
        }
        // What changed is the change of saturation (no voxel swapped both ways).
        assert!(((removed + added) as f64 / n - (got - start.s_w).abs()).abs() < 1e-9, "target {target}: {removed} removed, {added} added");
        assert!(c.method.starts_with("continued"), "{}", c.method);
    }
}

/// Continuation that cannot reach its target falls back to the point's own state: after a point
/// at S_w 1 there is no non-wetting fluid to grow from, so the S_w 0.6 point starts from its
/// drainage state; the next one (0.4) continues from the 0.6 point's fluids.
#[test]
fn continuation_falls_back_where_it_cannot_reach() {
    use rockvox::analysis::relperm::{curve_with, Continuation, CurveOptions};
    use rockvox::analysis::two_phase::{initial_states, InitMethod};
    let (labels, _) = rockvox::generate::porous_media::overlapping_spheres([20, 20, 20], 3.0, 0.45, 2).unwrap();
    let pore = labels.mapv(|v| v == 0);
    let targets = [1.0, 0.6, 0.4];
    let states: Vec<_> = targets.iter().copied().map(Some).zip(initial_states(&pore, &targets, &InitMethod::drainage(rockvox_morphology::drainage::Face::XMin, false), None).unwrap()).collect();
    let cfg = TwoPhaseConfig { force: [1e-5, 0.0, 0.0], periodic: [true; 3], max_steps: 200, check_interval: 100, tol: 0.0, precision: rockvox::lbm::permeability::Precision::F32, ..Default::default() };
    let c = curve_with(&pore, &states, &cfg, &CurveOptions { continuation: Continuation::Previous, ..CurveOptions::new(None, 0.03) }, |_, _, _| Ok(())).unwrap();
    let how: Vec<&str> = c.points.iter().map(|p| p.initial_state.as_str()).collect();
    assert!(!how[1].starts_with("continued") && how[2].starts_with("continued"), "{how:?}");
    assert!((c.points[1].s_w_start - 0.6).abs() < 0.01 && (c.points[2].s_w_start - 0.4).abs() < 0.01, "{:?}", c.points.iter().map(|p| p.s_w_start).collect::<Vec<_>>());
    assert!(c.last_nonwetting.is_some() && c.phase_slices.iter().all(|s| s.is_some()));
}

/// A curve keeps its one-fluid reference in its progress as soon as it has it, and a resumed
/// curve takes it from there instead of running it again: with the kept flux doubled, the
/// resumed curve's first point is the kept one and its second has half the k_r. While it runs
/// it reports the reference's checks, the reference, and every check of a point (k_r as the
/// point's history has them), and keeps
/// its finished points as CSV beside the progress.
#[test]
fn a_resumed_curve_takes_its_reference_from_the_progress() {
    use rockvox::analysis::relperm::{curve_with, CurveCheckpoint, CurveEvent, CurveOptions};
    use rockvox::analysis::two_phase::{initial_states, InitMethod};
    let (labels, _) = rockvox::generate::porous_media::overlapping_spheres([16, 16, 16], 3.0, 0.45, 4).unwrap();
    let pore = labels.mapv(|v| v == 0);
    let targets = [0.7, 0.5];
    let states: Vec<_> = targets.iter().copied().map(Some).zip(initial_states(&pore, &targets, &InitMethod::drainage(rockvox_morphology::drainage::Face::XMin, false), None).unwrap()).collect();
    let cfg = TwoPhaseConfig { force: [1e-5, 0.0, 0.0], periodic: [true; 3], max_steps: 200, check_interval: 100, tol: 0.0, precision: rockvox::lbm::permeability::Precision::F32, ..Default::default() };
    let dir = tempfile::tempdir().unwrap();
    let cp = |resume| CurveCheckpoint { dir: dir.path().to_path_buf(), tag: String::new(), every_s: f64::INFINITY, resume };
    let progress = dir.path().join("relperm-progress.json");
    // No points yet: the progress holds the reference alone.
    let none = curve_with(&pore, &[], &cfg, &CurveOptions { checkpoint: Some(cp(false)), ..CurveOptions::new(None, 0.03) }, |_, _, _| Ok(())).unwrap();
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&progress).unwrap()).unwrap();
    assert_eq!(v["points"].as_array().map(Vec::len), Some(0));
    assert_eq!(v["reference"]["flux"].as_f64(), Some(none.reference.flux));
    // The running curve reports its reference once and every check of each point, in order.
    let events = std::cell::RefCell::new(Vec::new());
    let reference_checks = std::cell::RefCell::new(Vec::new());
    let log = |e: &CurveEvent| {
        events.borrow_mut().push(match e {
            CurveEvent::Reference { from_progress, kept_points, .. } => (0, u64::from(*from_progress), *kept_points as f64),
            CurveEvent::ReferenceCheck { step, residual } => {
                reference_checks.borrow_mut().push((*step, *residual));
                return;
            }
            CurveEvent::Check { point, of, check, k_rw, .. } => {
                assert_eq!(*of, 2);
                (*point, check.step, *k_rw)
            }
        })
    };
    let full = curve_with(&pore, &states, &cfg, &CurveOptions { checkpoint: Some(cp(false)), on_event: Some(&log), ..CurveOptions::new(None, 0.03) }, |_, _, _| Ok(())).unwrap();
    let ev = events.borrow().clone();
    // The reference's checks come before it is known, every check interval, until its test holds.
    let rc = reference_checks.borrow().clone();
    assert!(rc.len() >= 2 && rc.windows(2).all(|w| w[1].0 > w[0].0), "{rc:?}");
    assert_eq!(rc.last().unwrap().0, full.reference.steps);
    assert!(rc.last().unwrap().1 < rockvox::analysis::relperm::REFERENCE_TOL, "{rc:?}");
    let of_point = |i: usize| ev.iter().filter(|e| e.0 == i).map(|e| (e.1, e.2)).collect::<Vec<_>>();
    assert_eq!(ev[0].0, 0, "the reference comes first: {ev:?}");
    assert_eq!(ev.iter().filter(|e| e.0 == 0).map(|e| e.1).collect::<Vec<_>>(), vec![0], "one reference, run now: {ev:?}");
    for (i, p) in full.points.iter().enumerate() {
        // The events' k_r are the history's (the measured fluxes at each check).
        let got: Vec<(u64, f64)> = of_point(i + 1);
        let want: Vec<(u64, f64)> = p.history.iter().map(|h| (h[0] as u64, h[2])).collect();
        assert_eq!(got, want, "point {}", i + 1);
    }
    // The finished points as CSV beside the progress, for reading while the curve runs.
    let csv = std::fs::read_to_string(dir.path().join("relperm-progress.csv")).unwrap();
    assert_eq!(csv, rockvox::analysis::relperm::Curve::csv(&full.points));
    // Cut the progress back to its first point, with the reference's flux doubled.
    let mut v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&progress).unwrap()).unwrap();
    v["points"].as_array_mut().unwrap().truncate(1);
    v["reference"]["flux"] = serde_json::json!(2.0 * full.reference.flux);
    std::fs::write(&progress, v.to_string()).unwrap();
    events.borrow_mut().clear();
    reference_checks.borrow_mut().clear();
    let resumed = curve_with(&pore, &states, &cfg, &CurveOptions { checkpoint: Some(cp(true)), on_event: Some(&log), ..CurveOptions::new(None, 0.03) }, |_, _, _| Ok(())).unwrap();
    let ev = events.borrow().clone();
    assert_eq!((ev[0].0, ev[0].1, ev[0].2), (0, 1, 1.0), "the resumed curve's reference is the kept one, with one kept point: {ev:?}");
    assert!(reference_checks.borrow().is_empty(), "the kept reference ran again");
    let again: Vec<(u64, f64)> = ev.iter().skip(1).map(|e| (e.1, e.2)).collect();
    assert!(ev.iter().skip(1).all(|e| e.0 == 2), "only the second point runs again: {ev:?}");
    assert_eq!(again, resumed.points[1].history.iter().map(|h| (h[0] as u64, h[2])).collect::<Vec<_>>());
    assert!(!again.is_empty());
    assert_eq!(resumed.reference.flux, 2.0 * full.reference.flux, "the reference was run again");
    assert_eq!(resumed.points[0].k_rw, full.points[0].k_rw);
    for (a, b) in [(resumed.points[1].k_rw, full.points[1].k_rw), (resumed.points[1].k_rn, full.points[1].k_rn)] {
        assert!((a - 0.5 * b).abs() <= 1e-12 * b.abs().max(1e-30), "{a} against half of {b}");
    }
}

/// `mirrored` puts a sample's mirror image after it. A sample that is its own mirror image,
/// mirrored again, is two periods of itself along the flow: the same periodic flow, so the
/// same reference k (measured equal to 10⁻¹⁵; the bound is the steady test's 10⁻⁶ scale). Mirroring a sample
/// whose faces differ changes it, and its k.
#[test]
fn a_mirrored_sample_is_periodic_along_the_flow() {
    use rockvox::analysis::relperm::mirrored;
    let centres = [(3.0, 4.0, 2.0), (9.0, 11.0, 7.5), (5.0, 12.0, 11.0), (12.0, 3.0, 13.0)];
    let q = Array3::from_shape_fn((16, 16, 16), |(z, y, x)| centres.iter().all(|&(cz, cy, cx)| (z as f64 - cz).powi(2) + (y as f64 - cy).powi(2) + (x as f64 - cx).powi(2) > 16.0));
    let s = mirrored(&q, 0);
    assert_eq!(s.dim(), (16, 16, 32));
    assert_eq!(s.slice(ndarray::s![.., .., 16..;-1]), q);
    let twice = mirrored(&s, 0);
    assert_eq!(twice.slice(ndarray::s![.., .., ..32]), s);
    assert_eq!(twice.slice(ndarray::s![.., .., 32..]), s);
    let cfg = TwoPhaseConfig { force: [1e-5, 0.0, 0.0], ..Default::default() };
    let (kq, ks, kt) = (reference(&q, &cfg).unwrap(), reference(&s, &cfg).unwrap(), reference(&twice, &cfg).unwrap());
    assert!(kq.converged && ks.converged && kt.converged);
    let rel = (kt.k_lattice / ks.k_lattice - 1.0).abs();
    eprintln!("k: sample {:.6e}, mirrored {:.6e}, mirrored twice {:.6e} ({rel:.1e})", kq.k_lattice, ks.k_lattice, kt.k_lattice);
    assert!(rel < 1e-4, "two periods of a periodic sample: k {} against {}", kt.k_lattice, ks.k_lattice);
    assert!((ks.k_lattice / kq.k_lattice - 1.0).abs() > 1e-3, "mirroring left k unchanged: {} against {}", ks.k_lattice, kq.k_lattice);
}

/// A resume refused because its progress belongs to another curve says what changed: the
/// settings by name, the initial states, or the geometry.
#[test]
fn a_refused_resume_names_what_changed() {
    use rockvox::analysis::relperm::{curve_with, CurveCheckpoint, CurveOptions};
    use rockvox::analysis::two_phase::{initial_states, InitMethod};
    use rockvox_morphology::drainage::Face;
    let (labels, _) = rockvox::generate::porous_media::overlapping_spheres([16, 16, 16], 3.0, 0.45, 4).unwrap();
    let pore = labels.mapv(|v| v == 0);
    let states = |trapping: bool| -> Vec<_> { [0.6].iter().copied().map(Some).zip(initial_states(&pore, &[0.6], &InitMethod::drainage(Face::XMin, trapping), None).unwrap()).collect() };
    let cfg = TwoPhaseConfig { force: [1e-5, 0.0, 0.0], periodic: [true; 3], max_steps: 100, check_interval: 100, tol: 0.0, precision: rockvox::lbm::permeability::Precision::F32, ..Default::default() };
    let dir = tempfile::tempdir().unwrap();
    let cp = |resume| CurveCheckpoint { dir: dir.path().to_path_buf(), tag: String::new(), every_s: f64::INFINITY, resume };
    let run = |pore: &Array3<bool>, states: &[_], cfg: &TwoPhaseConfig, resume: bool| curve_with(pore, states, cfg, &CurveOptions { checkpoint: Some(cp(resume)), ..CurveOptions::new(None, 0.03) }, |_, _, _| Ok(()));
    run(&pore, &states(false), &cfg, false).unwrap();
    // The same curve resumes from its progress.
    assert!(run(&pore, &states(false), &cfg, true).is_ok());
    let e = run(&pore, &states(false), &TwoPhaseConfig { tol: 1e-3, alpha: 0.004, ..cfg.clone() }, true).unwrap_err().to_string();
    assert!(e.contains("the settings") && e.contains("tol") && e.contains("alpha") && !e.contains("geometry") && !e.contains("initial states"), "{e}");
    let other: Vec<_> = [0.5].iter().copied().map(Some).zip(initial_states(&pore, &[0.5], &InitMethod::drainage(Face::XMin, false), None).unwrap()).collect();
    let e = run(&pore, &other, &cfg, true).unwrap_err().to_string();
    assert!(e.contains("the initial states") && !e.contains("the settings"), "{e}");
    let mirrored = rockvox::analysis::relperm::mirrored(&pore, 0);
    let e = run(&mirrored, &[], &cfg, true).unwrap_err().to_string();
    assert!(e.contains("the geometry") && e.contains("remove it or drop --resume"), "{e}");
}
