//! Fracture conductivity against geometry whose answer is known: an open slit between faces at
//! arbitrary heights (C = W³/12), a square monolayer of equal spheres between plates converging
//! with resolution, and embedment lowering conductivity.

use rockvox::conductivity::fracture::{conductivity, faces, voxelize, Faces, Rock};
use rockvox::proppant::Stage;
use rockvox_dem::compaction::Record;
use rockvox_dem::Material;
use rockvox_io::sphere_list::SphereRow;
use rockvox_lbm::permeability::{PermeabilityConfig, Precision};

fn cfg() -> PermeabilityConfig {
    PermeabilityConfig {
        tol: 1e-7,
        auto_tau: true,
        precision: Precision::F64,
        ..Default::default()
    }
}

fn flat(n: [usize; 2], bottom: f64, top: f64) -> Faces {
    Faces {
        n,
        bottom_mm: vec![bottom; n[0] * n[1]],
        top_mm: vec![top; n[0] * n[1]],
        embedment_mm: [0.0; 2],
        interaction_mm: 0.0,
        closed: None,
    }
}

/// Plane Poiseuille flow: per unit width the slit carries W³/12 · (−∇p)/μ, so C = W³/12 exactly.
/// The faces sit 0.3 and 0.7 voxel off the voxel centres; interpolated bounce-back with TRT's
/// Λ = 3/16 places them to second order, so 1 % at 20 voxels across is a loose bound.
#[test]
fn an_open_slit_conducts_w_cubed_over_twelve() {
    let v = 0.01;
    let f = flat([4, 4], 0.013, 0.213);
    let vox = voxelize(&[], [0.04, 0.04], true, &f, v).unwrap();
    assert_eq!(vox.pore.dim().0, 22);
    let w = f.width_mm();
    assert!((w - 0.2).abs() < 1e-12);
    let c = conductivity(&vox, w, false, &cfg()).unwrap();
    let exact = (w * 1e-3).powi(3) / 12.0;
    for a in 0..2 {
        assert!(
            (c.c_m3[a] / exact - 1.0).abs() < 0.01,
            "axis {a}: C {:e} vs W³/12 {exact:e}",
            c.c_m3[a]
        );
    }
    // And in the units users read: k_f = W²/12 in darcy, C in md-ft.
    let k_d = (w * 1e-3).powi(2) / 12.0 / rockvox::units::DARCY_M2;
    assert!((c.k_darcy[0] / k_d - 1.0).abs() < 0.01);
    assert!((c.c_md_ft[0] / (exact / rockvox::units::MD_FT_M3) - 1.0).abs() < 0.01);
}

/// A square monolayer of spheres of diameter D at pitch 1.25 D, the plates tangent to them
/// (W_f = D). Conductivity at D = 16, 24 and 36 voxels (the pitch a whole number of voxels): the differences shrink geometrically at
/// an observed order between 1 and 3 (interpolated walls: 2 expected, voxelization noise of the
/// sphere's staircase is what keeps it from exactly 2), and the Richardson limit is within 2 %
/// of the finest.
#[test]
fn a_square_monolayer_between_plates_converges_with_resolution() {
    let d = 0.6;
    let pitch = 1.25 * d;
    let rows = vec![SphereRow {
        centre_mm: [0.5 * pitch, 0.5 * pitch, 0.5 * d],
        radius_mm: 0.5 * d,
        material: "ceramic".into(),
    }];
    let mut c = Vec::new();
    for per_d in [16.0, 24.0, 36.0] {
        let v = d / per_d;
        let n = [(pitch / v).round() as usize; 2];
        let f = flat(n, 0.0, d);
        let vox = voxelize(&rows, [pitch, pitch], true, &f, v).unwrap();
        let r = conductivity(&vox, f.width_mm(), false, &cfg()).unwrap();
        assert!(
            (r.c_m3[0] / r.c_m3[1] - 1.0).abs() < 1e-6,
            "square symmetry: {:?}",
            r.c_m3
        );
        c.push(r.c_m3[0]);
    }
    let (e1, e2) = (c[1] - c[0], c[2] - c[1]);
    let ratio = e1 / e2;
    let order = ratio.abs().ln() / 1.5f64.ln();
    assert!(
        e1.signum() == e2.signum() && (1.0..3.0).contains(&order),
        "C {c:?}: order {order}"
    );
    let limit = c[2] + e2 / (1.5f64.powf(order) - 1.0);
    eprintln!("square monolayer C (m³) at D/Δx 16, 24, 36: {c:?}; order {order:.2}; limit {limit:e} = {:.1} md-ft", limit / rockvox::units::MD_FT_M3);
    assert!(
        (limit / c[2] - 1.0).abs() < 0.02,
        "C {c:?}, limit {limit:e}"
    );
    // The grains block flow: well below the open slit's W³/12, well above zero.
    let slit = (d * 1e-3f64).powi(3) / 12.0;
    assert!(
        limit > 0.05 * slit && limit < 0.6 * slit,
        "limit {limit:e} vs slit {slit:e}"
    );
}

fn record(height_m: f64, stress: f64) -> Record {
    Record {
        step: 0,
        time: 0.0,
        target: stress,
        height: height_m,
        closure: 0.0,
        stress_top: stress,
        stress_bottom: stress,
        porosity: 0.5,
        coordination: 2.0,
        unbalanced_force_ratio: 0.0,
        inertial_number: 0.0,
        kinetic_energy: 0.0,
    }
}

/// The same monolayer loaded at 6 000 psi: embedment closes the fracture and lowers conductivity,
/// more for the softer rock; Huitt–McGlothlin's faces sit at (D − W_f)/2 from the planes.
#[test]
fn embedment_lowers_conductivity_more_in_softer_rock() {
    let (d, pitch, v) = (0.6, 0.75, 0.6 / 12.0);
    let rows = vec![SphereRow {
        centre_mm: [0.375, 0.375, 0.3],
        radius_mm: 0.3,
        material: "ceramic".into(),
    }];
    let stress = 6000.0 * 6894.757;
    let force = stress * (pitch * 1e-3f64).powi(2);
    let st = Stage {
        record: record(d * 1e-3, stress),
        rows: rows.clone(),
        faces: [vec![(0, force)], vec![(0, force)]],
        moments: vec![{
            let mut m = rockvox_dem::love_weber::Tensor::zeros();
            m[(2, 2)] = force * 2.0 * 0.3e-3;
            m
        }],
    };
    let grains = [Material::named("ceramic").unwrap()];
    let n = [(pitch / v).round() as usize; 2];
    let mut last = f64::INFINITY;
    let mut embedment = Vec::new();
    for rock in ["steel", "sandstone", "shale"] {
        let rock = Rock::parse(rock).unwrap();
        let f = faces(&rock, &st, &grains, [pitch, pitch], true, n).unwrap();
        let vox = voxelize(&rows, [pitch, pitch], true, &f, v).unwrap();
        let c = conductivity(&vox, f.width_mm(), false, &cfg()).unwrap();
        assert!(
            c.c_m3[0] < last,
            "{rock:?}: {:e} not below {last:e}",
            c.c_m3[0]
        );
        last = c.c_m3[0];
        embedment.push(f.embedment_mm[0]);
    }
    assert_eq!(embedment[0], 0.0);
    assert!(
        embedment[2] > 2.0 * embedment[1] && embedment[1] > 0.0,
        "{embedment:?}"
    );
    let hm = Rock::parse("B=2.92e-5,m=0.555").unwrap();
    let f = faces(&hm, &st, &grains, [pitch, pitch], true, n).unwrap();
    let x = rockvox_dem::huitt_mcglothlin::HuittMcGlothlin::load_per_grain_area(
        stress,
        1.0 / (pitch * 1e-3f64).powi(2),
        d * 1e-3,
    );
    let wf = d * rockvox_dem::huitt_mcglothlin::HuittMcGlothlin::TIGHT_SANDSTONE.width_ratio(x);
    assert!(
        (f.width_mm() - wf).abs() < 1e-9,
        "width {} vs {wf}",
        f.width_mm()
    );
    // Beyond the burial limit (X = 148 MPa here, 30 000 psi on this monolayer gives 323 MPa) the
    // law leaves no width: the faces are marked closed, each embedded by D/2, and a sweep records
    // the point as closed, with zero width and conductivity and no flow run.
    let heavy = force * 5.0;
    let buried = Stage { record: record(d * 1e-3, 30_000.0 * 6894.757), faces: [vec![(0, heavy)], vec![(0, heavy)]], ..st.clone() };
    let f = faces(&hm, &buried, &grains, [pitch, pitch], true, n).unwrap();
    let why = f.closed.as_deref().expect("closed");
    assert!(why.contains("buries the grains") && why.contains("30000 psi"), "{why}");
    assert!((f.embedment_mm[0] - 0.5 * d).abs() < 1e-12 && (f.embedment_mm[1] - 0.5 * d).abs() < 1e-12);
    let spec: rockvox::conductivity::spec::SweepSpec = toml::from_str("concentration = [\"0.1lb/ft2\"]\nrock = \"B=2.92e-5,m=0.555\"\nresolution = \"0.05mm\"").unwrap();
    let mut sw = spec.resolve().unwrap();
    sw.spec.area = [pitch * 1e-3; 2];
    sw.spec.components[0].material = 0;
    sw.spec.materials = grains.to_vec();
    let facts = rockvox::conductivity::sweep::PackFacts { grains: 1, monolayer: true, dem_seconds: 0.0 };
    let p = rockvox::conductivity::sweep::point(&sw, &sw.spec, &buried, &facts).unwrap();
    assert!(p.closed && p.width_mm == 0.0 && p.conductivity_md_ft == 0.0 && p.voxels == 0, "{p:?}");
    assert!(rockvox::conductivity::sweep::fracture(&sw, &sw.spec, &buried).err().expect("refused").to_string().contains("no fracture left"));
    // Below the limit the same call flows through the fracture.
    let open = rockvox::conductivity::sweep::point(&sw, &sw.spec, &st, &facts).unwrap();
    assert!(!open.closed && open.conductivity_md_ft > 0.0 && (open.width_mm - wf).abs() < 1e-9, "{open:?}");
    assert!(
        Rock::parse("granite").is_err()
            && Rock::parse("E=1GPa").is_err()
            && Rock::parse("B=-1,m=0.5").is_err()
    );
}

/// Two-way elastic faces: every grain on a face sits in the pit the voxelized surface shows there,
/// its bottom below the surface by its own share of the Hertz approach only. One-way (the grains
/// meet the face planes), the grains float above or sink below the surface by the depression
/// their neighbours' loads cause, which the surface has and the DEM does not.
#[test]
fn two_way_faces_hold_each_grain_in_the_pit_the_surface_shows() {
    let mismatch = |coupling: &str| -> (f64, f64) {
        let text = format!("concentration = [\"0.12lb/ft2\"]\narea = \"2mmx2mm\"\nstress = [\"6000psi\"]\nrock = \"shale\"\nresolution = \"0.05mm\"\ncoupling = \"{coupling}\"");
        let spec: rockvox::conductivity::spec::SweepSpec = toml::from_str(&text).unwrap();
        let sw = spec.resolve().unwrap();
        assert_eq!(sw.programme.elastic_faces, coupling == "two-way");
        let (res, job) = rockvox::conductivity::sweep::pack(&sw, sw.concentrations[0], |_| {}).unwrap();
        let st = res.snapshots.last().unwrap();
        // A fine column grid, so that the surface is read at the pit bottoms (0.004 mm).
        let n = [500, 500];
        let f = faces(&sw.rock, st, &job.spec.materials, [2.0, 2.0], true, n).unwrap();
        let rock = match &sw.rock {
            Rock::Elastic(m) => m.clone(),
            o => panic!("{o:?}"),
        };
        let grain = &job.spec.materials[0];
        let c = |m: &Material| (1.0 - m.poisson_ratio * m.poisson_ratio) / m.youngs_modulus;
        let e_star = 1.0 / (c(grain) + c(&rock));
        let (mut worst, mut count) = (0.0f64, 0);
        for &(g, force) in &st.faces[0] {
            let r = &st.rows[g];
            // Hertz approach of the grain–rock contact, and the grain's own share of it.
            let delta = (3.0 * force / (4.0 * e_star * (r.radius_mm * 1e-3).sqrt())).powf(2.0 / 3.0) * 1e3;
            let own = delta * c(grain) / (c(grain) + c(&rock));
            let (i, j) = ((r.centre_mm[0].rem_euclid(2.0) / 2.0 * n[0] as f64) as usize, (r.centre_mm[1].rem_euclid(2.0) / 2.0 * n[1] as f64) as usize);
            let face = f.bottom_mm[j.min(n[1] - 1) * n[0] + i.min(n[0] - 1)];
            let bottom = r.centre_mm[2] - r.radius_mm;
            worst = worst.max((bottom - face + own).abs());
            count += 1;
        }
        assert!(count >= 3, "{count} grains on the face");
        (worst, f.interaction_mm)
    };
    let (two, inter) = mismatch("two-way");
    let (one, _) = mismatch("one-way");
    eprintln!("grain bottom against the face: two-way {two:.2e} mm, one-way {one:.2e} mm; neighbours' share {inter:.2e} mm");
    // The grid samples a pit within 0.002 mm of its bottom: about 1e-5 mm of depth there.
    assert!(one > 1e-3, "one-way mismatch {one} mm (neighbours' share {inter} mm)");
    assert!(two < 0.05 * one, "two-way mismatch {two} mm against one-way {one} mm");
}
