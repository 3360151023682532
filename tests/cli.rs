//! The command line as a user meets it: the default scene, the tour commands, and errors that are
//! one clear line with a non-zero exit and no partial output.

use std::path::Path;
use std::process::{Command, Output};

fn rockvox(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_rockvox")).current_dir(dir).args(args).output().unwrap()
}

fn ok(dir: &Path, args: &[&str]) -> String {
    let o = rockvox(dir, args);
    assert!(o.status.success(), "rockvox {args:?} failed: {}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8(o.stdout).unwrap()
}

/// Fails with one line naming `needle`, exit code 1.
/// The 32³ random pack (φ 0.6, grains 8–12 voxels, seed 3) that the two-phase tests share, as
/// `pk.tif` in `dir`.
fn pack32(dir: &Path) {
    ok(dir, &["generate", "random-pack", "--size", "32", "--porosity", "0.6", "--diameters", "uniform:8:12", "--seed", "3", "-o", "pk.tif"]);
}

fn fails(dir: &Path, args: &[&str], needle: &str) {
    let o = rockvox(dir, args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "rockvox {args:?}: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "rockvox {args:?}: not one line: {err}");
    assert!(err.contains(needle), "rockvox {args:?}: '{needle}' not in: {err}");
}

/// Arguments that clap refuses (an unknown flag, a value of the wrong type, a missing argument)
/// are errors like every other: one line naming the flag, exit code 1. Help still exits 0.
#[test]
fn refused_arguments_are_one_line_with_exit_code_1() {
    let d = tempfile::tempdir().unwrap();
    fails(d.path(), &["sim", "color", "x.tif", "--no-such-flag"], "--no-such-flag");
    fails(d.path(), &["sim", "color", "x.tif", "--max-steps", "many"], "--max-steps");
    fails(d.path(), &["sim", "color"], "<FILE>");
    fails(d.path(), &["frobnicate"], "frobnicate");
    let o = rockvox(d.path(), &["sim"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("relperm"), "the missing command's list");
    let help = ok(d.path(), &["sim", "color", "--help"]);
    assert!(help.contains("--contact-angle"), "{help}");
}

/// The default scene: a DEM proppant fracture, its conductivity at two stresses.
#[test]
fn default_scene_is_a_proppant_fracture_with_its_conductivity() {
    let d = tempfile::tempdir().unwrap();
    let t = std::time::Instant::now();
    let out = ok(d.path(), &["run"]);
    assert!(out.contains("report written"), "{out}");
    let dir = d.path().join("rockvox-out");
    let html = std::fs::read_to_string(dir.join("report.html")).unwrap();
    for s in ["Porosity", "DEM pack", "K = σ_h/σ_v", "Fracture conductivity", "Two-phase flow", "Relative permeability", "4σ/P_c", "<svg"] {
        assert!(html.contains(s), "report lacks {s}");
    }
    let j: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap()).unwrap();
    // The pack stage: seating and the two stresses, the pack's own files beside the report, and
    // the same grains the conductivity stage flowed through.
    let pk = &j["stages"]["pack"];
    assert_eq!(pk["stages"].as_array().unwrap().len(), 3, "{pk}");
    assert_eq!(pk["grains"], j["stages"]["conductivity"]["points"][0]["grains"], "{pk}");
    for f in ["records.csv", "stages.csv", "pack.json", "snapshot_6000psi.csv", "snapshot_6000psi.vtk", "grain_stress_6000psi.csv", "stress_closure.png"] {
        assert!(dir.join("pack").join(f).is_file(), "pack/{f} missing");
    }
    let pts = j["stages"]["conductivity"]["points"].as_array().unwrap();
    assert_eq!(pts.len(), 2);
    let c: Vec<f64> = pts.iter().map(|p| p["conductivity_md_ft"].as_f64().unwrap()).collect();
    // 20/40 ceramic at 1 lb/ft²: thousands of md-ft, falling with stress as the faces close in.
    assert!(c[0] > 1000.0 && c[1] < c[0], "{c:?}");
    assert!(pts[1]["embedment_mm"][0].as_f64().unwrap() > pts[0]["embedment_mm"][0].as_f64().unwrap());
    // The exported fracture is the volume the stages saw.
    let phi = j["stages"]["porosity"]["total"].as_f64().unwrap();
    let i: serde_json::Value = serde_json::from_str(&ok(d.path(), &["info", "rockvox-out/fracture.tif", "--json"])).unwrap();
    assert!((i["porosity"]["total"].as_f64().unwrap() - phi).abs() < 1e-12);
    // 16 s in a release build on 2 cores (docs/conductivity.md); the bound, for this test build, is for a gross regression
    // with the other tests running beside it.
    assert!(t.elapsed().as_secs() < 300, "{} s", t.elapsed().as_secs());
    ok(d.path(), &["run"]);
    let j2: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap()).unwrap();
    let physics = |j: &serde_json::Value| -> Vec<serde_json::Value> {
        j["stages"]["conductivity"]["points"].as_array().unwrap().iter().map(|p| {
            let mut p = p.clone();
            let o = p.as_object_mut().unwrap();
            o.remove("lbm_seconds");
            o.remove("dem_seconds");
            p
        }).collect()
    };
    assert_eq!(physics(&j), physics(&j2), "deterministic");
}

#[test]
fn random_pack_scene_writes_its_report() {
    let d = tempfile::tempdir().unwrap();
    let scene = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("data-synthetic/scenes/random-pack.toml");
    std::fs::copy(&scene, d.path().join("s.toml")).unwrap();
    let out = ok(d.path(), &["run", "s.toml"]);
    assert!(out.contains("report written"), "{out}");
    let dir = d.path().join("rockvox-out");
    let html = std::fs::read_to_string(dir.join("report.html")).unwrap();
    for s in ["Porosity", "Histogram", "Slices", "<svg", "data:image/png;base64", "Two-phase flow", "Resolution indicator"] {
        assert!(html.contains(s), "report lacks {s}");
    }
    let j: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap()).unwrap();
    assert!(j["stages"]["permeability"]["throats"]["median_width"].as_f64().unwrap() >= 2.0);
    let phi = j["stages"]["porosity"]["total"].as_f64().unwrap();
    let continuum = j["stages"]["input"]["generated"]["analytic_porosity"].as_f64().unwrap();
    // The voxelized pack agrees with its spheres' continuum porosity to the shell bound (< 1 %).
    assert!((phi - continuum).abs() < 0.01, "{phi} vs {continuum}");
    assert!(dir.join("pack.tif").is_file());
    // The exported stack reads back as the same labels.
    let info = ok(d.path(), &["info", "rockvox-out/pack.tif", "--json"]);
    let i: serde_json::Value = serde_json::from_str(&info).unwrap();
    assert!((i["porosity"]["total"].as_f64().unwrap() - phi).abs() < 1e-12);
    assert_eq!(i["metadata"]["voxel_size"]["x"].as_f64(), Some(5.0));
    // Structure, network and REV stages ran; the pore space of a pack of separate spheres has no
    // tunnels, so its Euler characteristic is 1 + the spheres it encloses (≥ 1).
    let st = &j["stages"];
    assert!(st["structure"]["euler"].as_i64().unwrap() >= 1);
    assert!(st["skeleton"]["bodies"].as_u64().unwrap() > 0);
    // The sREV of permeability: windows covering most of the sample average to near its k.
    let k = st["permeability"]["result"]["axes"][0]["k"]["millidarcy"].as_f64().unwrap();
    let last = st["rev-permeability"]["srev"].as_array().unwrap().last().unwrap()["mean"].as_f64().unwrap();
    assert!((last / k - 1.0).abs() < 0.2, "largest window k {last} against {k}");
    // The pack's spheres are known, so the walls are placed at their surfaces.
    assert_eq!(st["permeability"]["result"]["bounce_back"], "interpolated");
    assert!(st["permeability"]["result"]["axes"][0]["interpolated_links"].as_u64().unwrap() > 0);
    // Rerunning (replacing the output, the same numbers) is checked on the default scene.
}

#[test]
fn tour_generate_info_convert() {
    let d = tempfile::tempdir().unwrap();
    let out = ok(d.path(), &["generate", "sphere-array", "--lattice", "fcc", "--cell", "32", "--solid-fraction", "0.5", "-o", "fcc.h5", "--voxel-size", "2um"]);
    assert!(out.contains("porosity 0.5"), "{out}");
    ok(d.path(), &["convert", "fcc.h5", "crop.tif", "--crop", "0:16,0:16,0:8", "--compression", "lzw"]);
    let j: serde_json::Value = serde_json::from_str(&ok(d.path(), &["info", "crop.tif", "--json"])).unwrap();
    assert_eq!(j["shape_xyz"], serde_json::json!([16, 16, 8]));
    assert!(j["metadata"]["provenance"]["operations"].as_array().unwrap().iter().any(|o| o.as_str().unwrap().starts_with("crop")));
    ok(d.path(), &["convert", "crop.tif", "crop.vti"]);
    ok(d.path(), &["convert", "crop.tif", "crop.png", "--slice", "z:3"]);
    // A 0/255 image read with a label map.
    ok(d.path(), &["generate", "blobs", "--size", "24", "--porosity", "0.4", "-o", "b.npy"]);
    let p: serde_json::Value = serde_json::from_str(&ok(d.path(), &["analyze", "porosity", "b.npy", "--json"])).unwrap();
    assert!((p["total"].as_f64().unwrap() - 0.4).abs() < 1e-4);
    ok(d.path(), &["generate", "ct", "b.npy", "--snr", "6", "-o", "ct.tif"]);
    let g: serde_json::Value = serde_json::from_str(&ok(d.path(), &["info", "ct.tif", "--json"])).unwrap();
    assert_eq!(g["sample_type"], "u16");
    assert!(g.get("porosity").is_none());
}

#[test]
fn bad_input_is_one_line_and_writes_nothing() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    std::fs::write(p.join("short.raw"), vec![0u8; 10]).unwrap();
    fails(p, &["convert", "short.raw", "out.tif", "--shape", "4,4,4", "--dtype", "u8"], "short.raw");
    fails(p, &["info", "missing.tif"], "missing.tif");
    ok(p, &["generate", "duct", "--side", "6", "-o", "duct.tif"]);
    fails(p, &["convert", "duct.tif", "out.tif", "--crop", "0:100,0:2,0:2"], "outside the volume");
    fails(p, &["convert", "duct.tif", "out.tif", "--labels", "0=pore"], "unknown label 1");
    fails(p, &["generate", "tube", "--radius", "5um", "-o", "t.tif"], "--voxel-size");
    fails(p, &["generate", "sphere-array", "--cell", "10", "--radius", "6", "-o", "s.tif"], "overlap");
    fails(p, &["generate", "duct", "--side", "6", "-o", "nowhere/duct.tif"], "does not exist");
    assert!(!p.join("out.tif").exists() && !p.join("t.tif").exists() && !p.join("s.tif").exists());
    let leftovers: Vec<_> = std::fs::read_dir(p).unwrap().filter_map(|e| e.ok()).filter(|e| e.file_name().to_string_lossy().contains("partial")).collect();
    assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");
}

#[test]
fn scene_errors() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    let write = |name: &str, text: &str| std::fs::write(p.join(name), text).unwrap();
    write("bad_stage.toml", "[input]\ngenerate = { kind = \"duct\", side = 4, length = 4 }\n[stages.permeabilty]\n");
    // A proppant fracture names its errors by field, and refuses what does not apply to it.
    write("prop_crop.toml", "[input]\ncrop = \"0:4,0:4,0:4\"\n[input.proppant]\nconcentration = [\"1lb/ft2\"]\n[stages.conductivity]\n");
    fails(p, &["run", "prop_crop.toml", "-o", "pc"], "smaller `area`");
    write("prop_rock.toml", "[input.proppant]\nconcentration = [\"1lb/ft2\"]\nrock = \"granite\"\n");
    fails(p, &["run", "prop_rock.toml", "-o", "pr"], "rock");
    write("no_fracture.toml", "[input]\ngenerate = { kind = \"duct\", side = 4, length = 4 }\n[stages.conductivity]\n");
    fails(p, &["run", "no_fracture.toml", "-o", "nf"], "[input.proppant]");
    fails(p, &["run", "bad_stage.toml"], "unknown stage 'permeabilty'");
    write("bad_param.toml", "[input]\ngenerate = { kind = \"duct\", side = 4, length = 4 }\n[stages.histogram]\nbins = \"many\"\n");
    fails(p, &["run", "bad_param.toml", "-o", "o1"], "histogram");
    assert!(!p.join("o1").exists(), "a failed run left its output folder");
    // A stage that fails late (needs a CT that was not made) leaves nothing either.
    write("late.toml", "[input]\ngenerate = { kind = \"duct\", side = 4, length = 4 }\n[stages.porosity]\n[stages.histogram]\nof = \"ct\"\n");
    fails(p, &["run", "late.toml", "-o", "o2"], "synthetic-ct");
    assert!(!p.join("o2").exists());
    // Never clobber a folder that is not a rockvox output.
    std::fs::create_dir(p.join("precious")).unwrap();
    std::fs::write(p.join("precious/thesis.tex"), "x").unwrap();
    write("ok.toml", "[input]\ngenerate = { kind = \"duct\", side = 4, length = 4 }\n[stages.porosity]\n");
    fails(p, &["run", "ok.toml", "-o", "precious"], "not a rockvox output folder");
    assert!(p.join("precious/thesis.tex").exists());
    // Input from a file, relative to the scene.
    ok(p, &["generate", "slit", "--aperture", "6", "-o", "slit.tif", "--voxel-size", "1um"]);
    write("file.toml", "[input]\npath = \"slit.tif\"\n[stages.porosity]\n");
    let j: serde_json::Value = serde_json::from_str(&ok(p, &["run", "file.toml", "-o", "o3", "--json"])).unwrap();
    assert!((j["porosity"]["total"].as_f64().unwrap() - 0.75).abs() < 1e-12);
    // A segmented file has no surface below the voxel: interpolated walls are refused, clearly.
    write("ibb.toml", "[input]\npath = \"slit.tif\"\n[stages.permeability]\nbounce_back = \"interpolated\"\n");
    fails(p, &["run", "ibb.toml", "-o", "o4"], "use \"halfway\"");
    assert!(!p.join("o4").exists());
    // A scene replaces its output folder whole, so never the folder it is run in (here a
    // finished output, which `-o .` would otherwise have wiped with the user's files in it),
    // nor one that holds the scene: both are refused and kept.
    std::fs::write(p.join("o3/notes.txt"), "mine").unwrap();
    fails(&p.join("o3"), &["run", "../file.toml", "-o", "."], "is or holds the current folder");
    std::fs::create_dir(p.join("sc")).unwrap();
    std::fs::write(p.join("sc/s.toml"), "[input]\npath = \"../slit.tif\"\n[stages.porosity]\n").unwrap();
    std::fs::write(p.join("sc/report.json"), "{}").unwrap();
    fails(&p.join("o3"), &["run", "../sc/s.toml", "-o", "../sc"], "is or holds the scene's folder");
    assert!(p.join("o3/notes.txt").exists() && p.join("o3/report.json").exists() && p.join("sc/s.toml").exists());
}

#[test]
fn sim_perm_reports_physical_units_and_fields() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    ok(p, &["generate", "duct", "--side", "12", "--length", "4", "-o", "duct.tif", "--voxel-size", "10um"]);
    let out = ok(p, &["sim", "perm", "duct.tif", "--axis", "x", "--fields", "vti,png", "-o", "perm", "--tol", "1e-7"]);
    assert!(out.contains("mD"), "{out}");
    let j: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(p.join("perm/permeability.json")).unwrap()).unwrap();
    let a = &j["permeability"]["axes"][0];
    // Duct k per domain area, in m²: (k_lattice) · (10 µm)²; the lattice value is checked by the
    // validation tests, here the conversion: m² = lattice × 1e-10, mD = m² / 9.869233e-16.
    let kl = a["k"]["lattice"].as_f64().unwrap();
    assert!((a["k"]["m2"].as_f64().unwrap() - kl * 1e-10).abs() < 1e-22);
    assert!((a["k"]["millidarcy"].as_f64().unwrap() - kl * 1e-10 / 9.869233e-16).abs() < 1e-6);
    for f in ["ux.vti", "uy.vti", "uz.vti", "pressure.vti"] {
        assert!(p.join("perm").join(f).is_file(), "{f}");
    }
    assert!(!p.join("perm/checkpoint-x").exists(), "finished run left its checkpoint");
    // No percolating path: a clear error, at once.
    ok(p, &["generate", "sphere-array", "--cell", "10", "--radius", "4", "-o", "closed.tif"]);
    ok(p, &["convert", "closed.tif", "inv.tif", "--labels", "0=solid,1=pore"]);
    fails(p, &["sim", "perm", "inv.tif", "-o", "perm2"], "no pore path");
    assert!(!p.join("perm2").exists(), "a failed run left its output folder");
}

#[test]
fn scene_segments_a_gray_input() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    ok(p, &["generate", "random-pack", "--size", "48", "--porosity", "0.65", "--diameters", "uniform:10:16", "--seed", "2", "-o", "pack.tif", "--voxel-size", "4um"]);
    ok(p, &["generate", "ct", "pack.tif", "--snr", "8", "-o", "ct.tif"]);
    std::fs::write(p.join("s.toml"), "[input]\npath = \"ct.tif\"\n[stages.segment]\ndenoise = [\"median1\"]\n[stages.porosity]\n[stages.histogram]\nof = \"ct\"\n").unwrap();
    let j: serde_json::Value = serde_json::from_str(&ok(p, &["run", "s.toml", "-o", "out", "--json"])).unwrap();
    let truth: serde_json::Value = serde_json::from_str(&ok(p, &["info", "pack.tif", "--json"])).unwrap();
    let (a, b) = (j["porosity"]["total"].as_f64().unwrap(), truth["porosity"]["total"].as_f64().unwrap());
    // The stage plumbing; the accuracy bar is tested in tests/segmentation.rs on resolved media.
    assert!((a - b).abs() < 0.02, "segmented porosity {a} vs truth {b}");
}

/// The pore-analysis commands write their folders (JSON, CSV, PNG) and refuse bad requests in
/// one line, leaving nothing behind.
#[test]
fn analyze_skeleton_structure_rev_and_trapping() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    ok(p, &["generate", "blobs", "--size", "48", "--porosity", "0.4", "--blobiness", "1.5", "--seed", "2", "--voxel-size", "4um", "-o", "b.tif"]);
    let j: serde_json::Value = serde_json::from_str(&ok(p, &["analyze", "skeleton", "b.tif", "-o", "sk", "--json"])).unwrap();
    assert!(j["bodies"].as_u64().unwrap() > 5 && j["mean_coordination"].as_f64().unwrap() > 2.0, "{j}");
    for f in ["skeleton.tif", "bodies.csv", "throats.csv", "network.json", "body_sizes.png", "throat_sizes.png", "coordination.png", "skeleton_overlay.png"] {
        let b = std::fs::read(p.join("sk").join(f)).unwrap_or_else(|_| panic!("{f} missing"));
        if f.ends_with(".png") {
            assert_eq!(&b[1..4], b"PNG", "{f}");
        }
    }
    let j: serde_json::Value = serde_json::from_str(&ok(p, &["analyze", "structure", "b.tif", "-o", "st", "--json"])).unwrap();
    assert!((j["porosity"].as_f64().unwrap() - 0.4).abs() < 0.01);
    assert!(j["surface_um2"].as_f64().unwrap() < j["surface_face_count_um2"].as_f64().unwrap());
    assert!(p.join("st/two_point.png").is_file() && p.join("st/profile.csv").is_file());
    let j: serde_json::Value = serde_json::from_str(&ok(p, &["analyze", "srev", "b.tif", "-o", "rv", "--json"])).unwrap();
    assert!(j["srev"].as_array().unwrap().len() >= 5);
    assert!(p.join("rv/rev.png").is_file() && p.join("rv/rev.csv").is_file());
    ok(p, &["analyze", "rev", "b.tif", "--cube", "--diameters", "8,16,32"]);
    let j: serde_json::Value = serde_json::from_str(&ok(p, &["analyze", "drainage", "b.tif", "--outlet", "x+", "--plot", "dr.png", "--at-sw", "0.5", "--labels-out", "st.tif", "--json"])).unwrap();
    let dr = &j["curves"]["drainage"];
    assert_eq!(dr["method"], "invasion");
    assert!(dr["trapped_fraction"].as_f64().unwrap() > 0.0 && p.join("dr.png").is_file());
    assert!(dr["points"].as_array().unwrap().iter().all(|q| q["s_w"].is_f64() && q["p_c_pa"].is_f64() && q["radius_voxels"].is_f64()));
    // The invasion sequence has a state at S_w = 0.5 (within 0.005), which sim color can start from.
    assert!((j["state"]["s_w"].as_f64().unwrap() - 0.5).abs() < 0.005, "{}", j["state"]);
    let st = rockvox::io::read_volume(&p.join("st.tif"), &Default::default()).unwrap();
    let l = st.label_data().unwrap();
    let (w, n) = (l.iter().filter(|&&v| v == 2).count() as f64, l.iter().filter(|&&v| v == 3).count() as f64);
    assert!((w / (w + n) - j["state"]["s_w"].as_f64().unwrap()).abs() < 1e-9);
    let j: serde_json::Value = serde_json::from_str(&ok(p, &["analyze", "drainage", "b.tif", "--method", "sweep", "--json"])).unwrap();
    assert_eq!(j["curves"]["drainage"]["method"], "sweep");
    let j: serde_json::Value = serde_json::from_str(&ok(p, &["analyze", "cycle", "b.tif", "--plot", "cy.png", "-o", "cy.csv", "--json"])).unwrap();
    let s_nr = j["s_nr"].as_f64().unwrap();
    assert!(s_nr > 0.0 && s_nr < 1.0 && p.join("cy.png").is_file(), "S_nr = {s_nr}");
    assert_eq!(j["curves"].as_object().unwrap().len(), 3);
    let j: serde_json::Value = serde_json::from_str(&ok(p, &["analyze", "imbibition", "b.tif", "--outlet", "x+", "--json"])).unwrap();
    assert!(j["residual_non_wetting"].as_f64().unwrap() > 0.0);
    fails(p, &["analyze", "drainage", "b.tif", "--at-sw", "1.5", "--labels-out", "x.tif"], "between 0 and 1");
    ok(p, &["analyze", "psd", "b.tif", "--plot", "psd.png"]);
    assert!(p.join("psd.png").is_file());
    fails(p, &["analyze", "rev", "b.tif", "--diameters", "80", "-o", "bad"], "does not fit");
    ok(p, &["generate", "slit", "--aperture", "4", "--length", "6", "--width", "6", "-o", "slit.tif"]);
    ok(p, &["convert", "slit.tif", "solid.tif", "--crop", "0:6,0:6,0:1"]);
    fails(p, &["analyze", "structure", "solid.tif", "-o", "bad"], "all one phase");
    assert!(!p.join("bad").exists());
    ok(p, &["generate", "blobs", "--size", "40", "--porosity", "0.4", "-o", "small.tif"]);
    fails(p, &["analyze", "srev", "b.tif", "--field", "small.tif", "-o", "bad"], "must match");
    assert!(!p.join("bad").exists());
}

/// `sim color` from a morphological state on a small pack; bad input is one line and leaves no
/// output folder.
#[test]
fn sim_color_runs_and_refuses_bad_input() {
    let d = tempfile::tempdir().unwrap();
    ok(d.path(), &["generate", "random-pack", "--size", "32", "--porosity", "0.6", "--diameters", "uniform:8:12", "--seed", "3", "-o", "slit.tif"]);
    let out = ok(d.path(), &["sim", "color", "slit.tif", "--sw", "0.6", "--max-steps", "400", "--check-interval", "100", "--fields", "png,vti", "--json", "-o", "c"]);
    let j: serde_json::Value = serde_json::from_str(&out).unwrap();
    let checks = j["two_phase"]["checks"].as_array().unwrap();
    assert_eq!(checks.len(), 4);
    let sw = checks[3]["s_w"].as_f64().unwrap();
    // The invasion sequence starts within 0.005 of the target (the opening, integer radii, would
    // reach only 0.323 on this pack); each phase keeps its volume.
    let s0 = j["initial_state"]["s_w"].as_f64().unwrap();
    assert!((s0 - 0.6).abs() < 0.005, "initial {s0}");
    assert!((sw - s0).abs() < 0.01, "{sw} from {s0}");
    for f in ["checks.csv", "two_phase.json", "phi.vti", "pressure.vti"] {
        assert!(d.path().join("c").join(f).is_file(), "{f} missing");
    }
    let j: serde_json::Value = serde_json::from_str(&ok(d.path(), &["sim", "color", "slit.tif", "--sw", "0.6", "--init", "opening", "--max-steps", "100", "--check-interval", "100", "--json", "-o", "op"])).unwrap();
    assert!((j["initial_state"]["s_w"].as_f64().unwrap() - 0.323).abs() < 0.005, "{}", j["initial_state"]);
    // TRT runs at 45° through its own calibration: another φ_s for the same angle.
    let t: serde_json::Value = serde_json::from_str(&ok(d.path(), &["sim", "color", "slit.tif", "--sw", "0.6", "--collision", "trt", "--contact-angle", "45", "--max-steps", "100", "--check-interval", "100", "--json", "-o", "trt"])).unwrap();
    let m: serde_json::Value = serde_json::from_str(&ok(d.path(), &["sim", "color", "slit.tif", "--sw", "0.6", "--contact-angle", "45", "--max-steps", "100", "--check-interval", "100", "--json", "-o", "mrt"])).unwrap();
    let (tp, mp) = (t["two_phase"]["phi_s"].as_f64().unwrap(), m["two_phase"]["phi_s"].as_f64().unwrap());
    assert!(tp > mp + 0.02, "TRT φ_s {tp} against MRT {mp} at 45°");
    assert!((t["two_phase"]["calibrated_angle_deg"].as_f64().unwrap() - 45.0).abs() < 1e-9);
    assert_eq!(t["two_phase"]["config"]["relaxation"], "trt");
    fails(d.path(), &["sim", "color", "slit.tif", "--sw", "1.5", "-o", "bad"], "--sw 1.5");
    fails(d.path(), &["sim", "color", "slit.tif", "-o", "bad"], "no non-wetting label");
    fails(d.path(), &["sim", "color", "slit.tif", "--sw", "0.5", "--contact-angle", "200", "-o", "bad"], "contact angle 200");
    fails(d.path(), &["sim", "color", "slit.tif", "--sw", "0.5", "--contact-angle-range", "10:x", "-o", "bad"], "--contact-angle-range: contact-angle range '10:x': 'x' is not a number");
    fails(d.path(), &["sim", "color", "slit.tif", "--sw", "0.5", "--contact-angle-points", "none.csv", "-o", "bad"], "--contact-angle-points none.csv: cannot read");
    // A run that diverges says which parameter to change and leaves no output folder.
    fails(d.path(), &["sim", "color", "slit.tif", "--sw", "0.6", "--force", "0.2", "--check-interval", "50", "-o", "bad"], "lower the force");
    assert!(!d.path().join("bad").exists());
    fails(d.path(), &["pack", "--count", "10", "--stress", "3000psi,1000psi", "-o", "bad"], "must rise");
    assert!(!d.path().join("bad").exists());
}

/// `analyze corey|let` on points from a known Corey model: the parameters come back; bad input
/// is one line.
#[test]
fn analyze_corey_and_let_fit_points() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    let mut csv = String::from("s_w,k_rw,k_ro\n");
    for i in 0..10 {
        let s_w = 0.25 + 0.06 * i as f64;
        let s = (s_w - 0.2) / 0.65;
        csv += &format!("{s_w},{},{}\n", 0.4 * s.powf(2.5), 0.9 * (1.0 - s).powf(1.8));
    }
    std::fs::write(p.join("pts.csv"), csv).unwrap();
    let j: serde_json::Value = serde_json::from_str(&ok(p, &["analyze", "corey", "pts.csv", "--fix", "s_wir=0.2,s_orw=0.15", "--plot", "fit.png", "--json"])).unwrap();
    assert!((j["params"]["n_w"]["value"].as_f64().unwrap() - 2.5).abs() < 1e-5, "{j}");
    assert!((j["params"]["n_n"]["value"].as_f64().unwrap() - 1.8).abs() < 1e-5, "{j}");
    assert_eq!(j["params"]["s_wir"]["fixed"], true);
    assert!(p.join("fit.png").is_file());
    let j: serde_json::Value = serde_json::from_str(&ok(p, &["analyze", "let", "pts.csv", "--fix", "s_wir=0.2,s_orw=0.15", "--json"])).unwrap();
    assert!(j["rms_residual"].as_f64().unwrap() < 1e-3, "{j}");
    fails(p, &["analyze", "corey", "pts.csv", "--fix", "n_q=2"], "no parameter 'n_q'");
    fails(p, &["analyze", "corey", "missing.csv"], "missing.csv");
}

/// `sim relperm`: a point per target from the invasion states, against the one-fluid reference;
/// files and JSON; bad targets are one line and leave no folder.
#[test]
fn sim_relperm_runs_points() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    pack32(p);
    let o = rockvox(p, &["sim", "relperm", "pk.tif", "--voxel-size", "5um", "--sw", "0.4,0.7", "--max-steps", "600", "--check-interval", "200", "--json", "-o", "rp"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    // How the run went, on stderr even when it is not a terminal (stdout keeps the JSON).
    let said = String::from_utf8_lossy(&o.stderr);
    let lines: Vec<&str> = said.lines().collect();
    assert!(lines.len() == 3 && lines[0].contains("one-fluid reference: k =") && lines[0].contains("mD"), "{said}");
    let s_w = |l: &str| l.split("S_w ").nth(1).and_then(|t| t.split(' ').next()).and_then(|v| v.parse::<f64>().ok()).unwrap_or(f64::NAN);
    assert!(lines[1].contains("point 1/2:") && lines[1].contains("ETA") && lines[2].contains("point 2/2:"), "{said}");
    assert!((s_w(lines[1]) - 0.4).abs() < 0.01 && (s_w(lines[2]) - 0.7).abs() < 0.01, "{said}");
    let pts = j["points"].as_array().unwrap();
    assert_eq!(pts.len(), 2);
    for (q, t) in pts.iter().zip([0.4, 0.7]) {
        assert!((q["s_w_start"].as_f64().unwrap() - t).abs() < 0.005, "{q}");
        // Short runs (not steady) can still carry the transient, so only finite values here; the
        // accuracy test is tests/relperm_protocol.rs.
        assert!(q["k_rw"].as_f64().unwrap().is_finite() && q["k_rn"].as_f64().unwrap().is_finite(), "{q}");
        // P_c in Pa = (p_c / σ) lattice · σ / Δx with the default 30 mN/m and 5 µm voxels.
        let pa = q["p_c_lattice"].as_f64().unwrap() / q["sigma_lattice"].as_f64().unwrap() * 0.03 / 5e-6;
        assert!((q["p_c_pa"].as_f64().unwrap() - pa).abs() <= 1e-9 * pa.abs(), "{q}");
    }
    assert!(j["reference"]["k_lattice"].as_f64().unwrap() > 0.0 && j["k_md"].as_f64().unwrap() > 0.0);
    for f in ["points.csv", "relperm.json", "convergence.png", "point1_phases.png", "point2_phases.png"] {
        assert!(p.join("rp").join(f).is_file(), "{f}");
    }
    // Every check is in the point's history, at the check interval.
    let h = pts[0]["history"].as_array().unwrap();
    assert_eq!(h.iter().map(|r| r[0].as_f64().unwrap()).collect::<Vec<_>>(), [200.0, 400.0, 600.0]);
    fails(p, &["sim", "relperm", "pk.tif", "--sw", "0.2:1.4:0.2", "-o", "bad"], "S_w 1.2 must lie between 0 and 1");
    fails(p, &["sim", "relperm", "pk.tif", "--ca=0", "-o", "bad"], "must be positive");
    // A run that fails in its reference leaves no output folder behind.
    fails(p, &["sim", "relperm", "pk.tif", "--sw", "0.6", "--force", "0.5", "-o", "bad"], "lower the body force");
    assert!(!p.join("bad").exists());
    // With a target Ca the points carry the controller's force and status.
    let j: serde_json::Value = serde_json::from_str(&ok(p, &["sim", "relperm", "pk.tif", "--sw", "0.5", "--ca", "1e-3", "--max-steps", "600", "--check-interval", "200", "--json", "-o", "rc"])).unwrap();
    let q = &j["points"][0];
    assert_eq!(q["ca_target"].as_f64(), Some(1e-3));
    assert!(q["ca_status"].is_string() && q["force_lattice"].as_f64().unwrap() > 0.0, "{q}");
    // Directions and sub-volumes: a curve per (slab, direction), each state drained from the
    // face its flow enters by; −x runs at a negative force. (Points this short can carry the
    // capillary transient, even against the force, so only finite k_r are checked.)
    let j: serde_json::Value = serde_json::from_str(&ok(p, &["sim", "relperm", "pk.tif", "--sw", "0.6", "--directions", "+x,-x", "--subvolumes", "2", "--max-steps", "400", "--check-interval", "200", "--json", "-o", "rd"])).unwrap();
    let cases = j["cases"].as_array().unwrap();
    let names: Vec<&str> = cases.iter().map(|c| c["case"].as_str().unwrap()).collect();
    assert_eq!(names, ["z 0:16, +x", "z 0:16, −x", "z 16:32, +x", "z 16:32, −x"]);
    for c in cases {
        let q = &c["points"][0];
        assert!(c["reference"]["k_lattice"].as_f64().unwrap() > 0.0, "{c}");
        assert!((q["s_w_start"].as_f64().unwrap() - 0.6).abs() < 0.01, "{q}");
        assert!(q["force_lattice"].as_f64().unwrap().abs() > 0.0 && q["k_rw"].as_f64().unwrap().is_finite(), "{q}");
    }
    assert!(cases[1]["points"][0]["force_lattice"].as_f64().unwrap() < 0.0);
    assert!(p.join("rd/relperm_cases.png").is_file() && p.join("rd/points_z_0_16__px.csv").is_file());
    assert!(p.join("rd/z_0_16__px_point1_phases.png").is_file() && p.join("rd/z_0_16__px_convergence.png").is_file());
    fails(p, &["sim", "relperm", "pk.tif", "--subvolumes", "2", "-o", "bad"], "--subvolumes needs --sw");
    // The imbibition branch with trapping, points in the order written: each state from the
    // imbibition after a primary drainage, both trapping toward x+; a target beyond the
    // trapped residual is refused before any simulation, with the range it reaches.
    let j: serde_json::Value = serde_json::from_str(&ok(p, &["sim", "relperm", "pk.tif", "--sw", "0.6:0.4:0.2", "--reverse", "--trapping", "--max-steps", "200", "--check-interval", "200", "--json", "-o", "ri"])).unwrap();
    let pts = j["points"].as_array().unwrap();
    assert_eq!(pts.len(), 2);
    for (q, t) in pts.iter().zip([0.6, 0.4]) {
        assert!((q["s_w_start"].as_f64().unwrap() - t).abs() < 0.02, "{q}");
        let how = q["initial_state"].as_str().unwrap();
        assert!(how.contains("imbibition from [XMin] after a primary drainage, trapping toward [XMax]"), "{how}");
    }
    fails(p, &["sim", "relperm", "pk.tif", "--sw", "0.999", "--reverse", "--trapping", "-o", "bad"], "or drop the trapping");
    // Mirrored along the flow: twice the voxels, so another reference k, and the points'
    // states made on the mirrored sample.
    let jm: serde_json::Value = serde_json::from_str(&ok(p, &["sim", "relperm", "pk.tif", "--sw", "0.6", "--mirror", "--max-steps", "200", "--check-interval", "200", "--json", "-o", "rm"])).unwrap();
    assert_eq!(jm["mirrored"], true);
    let (km, k) = (jm["reference"]["k_lattice"].as_f64().unwrap(), j["reference"]["k_lattice"].as_f64().unwrap());
    assert!(km > 0.0 && (km / k - 1.0).abs() > 1e-3, "mirrored k {km} against {k}");
    assert!((jm["points"][0]["s_w_start"].as_f64().unwrap() - 0.6).abs() < 0.02);
    fails(p, &["sim", "relperm", "pk.tif", "--mirror", "--compare-ct", "pk.tif", "-o", "bad"], "--mirror");
    fails(p, &["sim", "relperm", "pk.tif", "--sw", "0.6", "--mirror", "--directions", "+x,-x", "-o", "bad"], "give the same curve");
    fails(p, &["sim", "relperm", "pk.tif", "--trapping", "-o", "bad"], "add --sw, or drop them");
    fails(p, &["sim", "color", "pk.tif", "--reverse", "-o", "bad"], "add --sw, or drop them");
    fails(p, &["sim", "color", "pk.tif", "--sw", "0.5", "--contact-angle", "maps/none.tif", "-o", "bad"], "a file that exists");
    fails(p, &["sim", "color", "pk.tif", "--sw", "0.5", "--contact-angle", "NaN", "-o", "bad"], "between 0 and 180");
    fails(p, &["sim", "relperm", "pk.tif", "--sw", "0.5", "--init", "opening", "--trapping", "-o", "bad"], "use them with --init invasion");
    assert!(!p.join("bad").exists());
    fails(p, &["sim", "relperm", "pk.tif", "--sw", "0.5", "--directions", "up", "-o", "bad"], "--directions");
}

#[test]
fn pack_compacts_and_writes_records_snapshots_and_plots() {
    let d = tempfile::tempdir().unwrap();
    let out = ok(d.path(), &["pack", "--dist", "20/40mesh", "--material", "ceramic", "--concentration", "1lb/ft2", "--area", "3mmx3mm", "--stress", "1000psi,3000psi", "-o", "pk", "--json"]);
    let j: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert!(j["grains"].as_u64().unwrap() > 50);
    let stages = j["stages"].as_array().unwrap();
    assert_eq!(stages.len(), 3, "seating and two stresses");
    let s1 = stages[1]["stress_psi"].as_f64().unwrap();
    assert!((s1 / 1000.0 - 1.0).abs() < 0.01, "reached {s1} psi");
    assert!(stages[2]["porosity"].as_f64().unwrap() < stages[1]["porosity"].as_f64().unwrap());
    assert!(stages[2]["closure_mm"].as_f64().unwrap() > stages[1]["closure_mm"].as_f64().unwrap());
    for f in ["records.csv", "stages.csv", "pack.json", "snapshot_3000psi.csv", "snapshot_3000psi.vtk", "stress_closure.png", "porosity_stress.png", "coordination.png"] {
        assert!(d.path().join("pk").join(f).is_file(), "missing {f}");
    }
    // Love–Weber over the box between the walls is the wall stress once the pack is at rest (the
    // stage ends with the unbalanced force ratio below 2·10⁻³ and the stress within 0.5 %), and
    // the spread of σ_zz over windows falls as they grow.
    let sr = j["stress_rev"].as_array().unwrap();
    assert_eq!(sr.len(), 3, "one stress REV per stage");
    for s in sr {
        let (lw, wall) = (s["love_weber_stress_zz_psi"].as_f64().unwrap(), s["wall_stress_psi"].as_f64().unwrap());
        assert!((lw / wall - 1.0).abs() < 0.01, "Love–Weber {lw} psi against the walls' {wall} psi");
        // The whole tensor. Uniaxial compaction between periodic sides leaves the grains pressing
        // sideways too, less than down (K between 0 and 1; granular packs under uniaxial strain
        // sit near Jaky's 1 − sin φ, about 0.4–0.6), with no shear on the axes of the cell. The
        // tensor is symmetric to the out-of-balance moments of a pack at rest.
        let t: Vec<Vec<f64>> = s["love_weber_stress_psi"].as_array().unwrap().iter().map(|r| r.as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect()).collect();
        assert!((t[2][2] / lw - 1.0).abs() < 1e-5, "{t:?} against {lw}");
        let k = s["lateral_stress_ratio"].as_f64().unwrap();
        assert!(k > 0.1 && k < 1.0, "K = {k}: {t:?}");
        for (i, j) in [(0, 1), (1, 2), (0, 2)] {
            assert!(t[i][j].abs() < 0.1 * lw && (t[i][j] - t[j][i]).abs() < 0.01 * lw, "shear {i}{j}: {t:?}");
        }
        // Each component's box stress from its deposit field is the tensor's (f32 field storage).
        assert!((s["components"]["xx"]["box_stress_psi"].as_f64().unwrap() / t[0][0] - 1.0).abs() < 1e-5);
        let p = s["components"]["p"]["box_stress_psi"].as_f64().unwrap();
        assert!((p / ((t[0][0] + t[1][1] + t[2][2]) / 3.0) - 1.0).abs() < 1e-5);
    }
    let rev = std::fs::read_to_string(d.path().join("pk/stress_rev.csv")).unwrap();
    let spread: Vec<f64> = rev.lines().filter(|l| l.starts_with("3000,srev,zz,") || l.starts_with("2999") && l.contains(",srev,zz,")).map(|l| {
        let c: Vec<f64> = l.split(',').filter_map(|x| x.parse().ok()).collect();
        c[4] / c[3]
    }).collect();
    assert!(spread.len() >= 3 && spread.last().unwrap() < &(0.5 * spread[0]), "std/mean of σ_zz by window size: {spread:?}");
    // Per grain: the six components, p and q; the grains' stresses summed over their volumes
    // are the pack's moment, so their volume-weighted zz over the box volume is σ_zz.
    let gs = std::fs::read_to_string(d.path().join("pk/grain_stress_3000psi.csv")).unwrap();
    assert_eq!(gs.lines().count() as u64, j["grains"].as_u64().unwrap() + 1);
    let h = stages[2]["height_mm"].as_f64().unwrap();
    let szz: f64 = gs.lines().skip(1).map(|l| {
        let c: Vec<&str> = l.split(',').collect();
        let r: f64 = c[3].parse().unwrap();
        c[7].parse::<f64>().unwrap() * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3)
    }).sum::<f64>() / (3.0 * 3.0 * h);
    let lw3 = sr[2]["love_weber_stress_zz_psi"].as_f64().unwrap();
    assert!((szz / lw3 - 1.0).abs() < 1e-5, "grains {szz} psi, box {lw3} psi (f32 field)");
    assert!(std::fs::read_to_string(d.path().join("pk/snapshot_3000psi.vtk")).unwrap().contains("TENSORS stress_psi double"));
    assert!(d.path().join("pk/stress_srev.png").is_file());
    // A ceramic/sand mixture by mass, 1:1: both materials in the snapshot, each about half the
    // mass (to one grain).
    ok(d.path(), &["pack", "--dist", "mix:20/40mesh@1,20/40mesh@1", "--material", "ceramic,sand", "--concentration", "1lb/ft2", "--area", "3mmx3mm", "--stress", "1000psi", "-o", "mixed"]);
    let m = std::fs::read_to_string(d.path().join("mixed/snapshot_1000psi.csv")).unwrap();
    let mass = |name: &str, rho: f64| -> f64 { m.lines().skip(2).filter(|l| l.ends_with(name)).map(|l| rho * 4.0 / 3.0 * std::f64::consts::PI * l.split(',').nth(3).unwrap().parse::<f64>().unwrap().powi(3)).sum() };
    let (mc, ms) = (mass(",ceramic", 3200.0), mass(",sand", 2650.0));
    let grain = 3200.0 * std::f64::consts::PI / 6.0 * 0.85f64.powi(3);
    assert!(mc > 0.0 && ms > 0.0 && (mc - ms).abs() < grain, "ceramic {mc} against sand {ms} (kg·mm³/m³)");
    fails(d.path(), &["pack", "--dist", "mix:20/40mesh@1,20/40mesh@1", "--material", "ceramic,sand,sand", "--count", "10", "-o", "bad"], "one per mixture component");
    let snap = std::fs::read_to_string(d.path().join("pk/snapshot_3000psi.csv")).unwrap();
    assert_eq!(snap.lines().count() as u64, j["grains"].as_u64().unwrap() + 2, "box line, header, one row per grain");
    // The snapshot voxelized: one solid layer per wall; the pack between them keeps the DEM's
    // porosity to the voxelization error (a grain is ≥ 17 voxels across at 25 µm).
    let g: serde_json::Value = serde_json::from_str(&ok(d.path(), &["generate", "dem-pack", "pk/snapshot_3000psi.csv", "--voxel-size", "25um", "-o", "pack.tif", "--json"])).unwrap();
    let nz = g["shape_xyz"][2].as_f64().unwrap();
    let phi_pack = g["porosity"].as_f64().unwrap() * nz / (nz - 2.0);
    let phi_dem = stages[2]["porosity"].as_f64().unwrap();
    assert!((phi_pack - phi_dem).abs() < 0.01, "voxels {phi_pack} vs DEM {phi_dem}");
    fails(d.path(), &["generate", "dem-pack", "pk/snapshot_3000psi.csv", "-o", "x.tif"], "--voxel-size");
    // A scene takes the snapshot as its input.
    std::fs::write(d.path().join("s.toml"), "[input]\npath = \"pk/snapshot_3000psi.csv\"\nvoxel_size = \"25um\"\n[stages.porosity]\n").unwrap();
    ok(d.path(), &["run", "s.toml", "-o", "rep"]);
    let rep: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(d.path().join("rep/report.json")).unwrap()).unwrap();
    let phi_scene = rep["stages"]["porosity"]["total"].as_f64().unwrap();
    assert!((phi_scene - g["porosity"].as_f64().unwrap()).abs() < 1e-12, "scene {phi_scene}");
    // Bad input: one clear line, exit 1, no output folder.
    let bad = rockvox(d.path(), &["pack", "--dist", "19/40mesh", "--count", "10", "-o", "bad"]);
    assert_eq!(bad.status.code(), Some(1));
    let msg = String::from_utf8_lossy(&bad.stderr);
    assert!(msg.contains("--dist") && msg.contains("ASTM"), "{msg}");
    assert!(!d.path().join("bad").exists());
    fails(d.path(), &["pack", "--count", "10", "--prep-friction", "-0.1", "-o", "bad"], "--prep-friction");
    fails(d.path(), &["pack", "--count", "10", "--placement", "heap", "-o", "bad"], "--placement");
    // Periodic sides narrower than four grains: deposition says so and names the way out.
    fails(d.path(), &["pack", "--count", "100", "--area", "2mmx2mm", "--placement", "deposition", "-o", "bad"], "widen the area or place by growth");
    assert!(!d.path().join("bad").exists());
}

#[test]
fn bench_dem_reports_step_rates() {
    let d = tempfile::tempdir().unwrap();
    let j: serde_json::Value = serde_json::from_str(&ok(d.path(), &["bench", "dem", "--grains", "300", "--ratio", "1,2", "--steps", "50", "--json"])).unwrap();
    let rows = j.as_array().unwrap();
    assert_eq!(rows.len(), 2);
    for r in rows {
        assert!(r["grain_steps_per_s"].as_f64().unwrap() > 0.0 && r["contacts_per_grain"].as_f64().unwrap() > 2.0, "{r}");
    }
}

/// `bench relperm` runs its curve at both resolutions and reports steps, time and speed (the
/// cost figures themselves are docs/relperm.md's, from the full-size run).
#[test]
fn bench_relperm_reports_cost_at_two_resolutions() {
    let d0 = tempfile::tempdir().unwrap();
    fails(d0.path(), &["bench", "relperm", "--size", "25", "--scales", "1,0.5"], "whole edge");
    let d = tempfile::tempdir().unwrap();
    let j: serde_json::Value = serde_json::from_str(&ok(d.path(), &["bench", "relperm", "--size", "24", "--radius", "3", "--sw", "0.6", "--max-steps", "200", "--check-interval", "100", "--scales", "1,0.5", "--json"])).unwrap();
    let runs = j["runs"].as_array().unwrap();
    assert_eq!(runs.iter().map(|r| r["edge"].as_u64().unwrap()).collect::<Vec<_>>(), [24, 12]);
    // The half resolution runs at 4× the force: the same capillary number.
    assert!((runs[1]["force"].as_f64().unwrap() / runs[0]["force"].as_f64().unwrap() - 4.0).abs() < 1e-12);
    for r in runs {
        assert_eq!(r["steps"].as_u64(), Some(200), "{r}");
        assert!(r["mlups"].as_f64().unwrap() > 0.0 && r["pore_nodes"].as_u64().unwrap() > 0, "{r}");
        assert!((r["points"][0]["s_w_start"].as_f64().unwrap() - 0.6).abs() < 0.02, "{r}");
    }
}

#[test]
fn sim_conductivity_sweeps_resumes_and_refuses_other_settings() {
    let d = tempfile::tempdir().unwrap();
    let base = ["sim", "conductivity", "--area", "2mmx2mm", "--stress", "2000psi,6000psi", "--resolution", "0.05mm"];
    let run = |extra: &[&str]| -> serde_json::Value {
        let mut a: Vec<&str> = base.to_vec();
        a.extend_from_slice(extra);
        a.push("--json");
        serde_json::from_str(&ok(d.path(), &a)).unwrap()
    };
    let j = run(&["--concentration", "0.1lb/ft2,0.5lb/ft2", "-o", "c"]);
    let pts = j["points"].as_array().unwrap();
    assert_eq!(pts.len(), 4);
    let at = |pts: &[serde_json::Value], c: f64, s: f64| pts.iter().find(|p| (p["concentration_lb_ft2"].as_f64().unwrap() - c).abs() < 1e-9 && p["stress_psi"].as_f64().unwrap().round() == s).cloned().unwrap();
    for c in [0.1, 0.5] {
        let (lo, hi) = (at(pts, c, 2000.0), at(pts, c, 6000.0));
        for q in ["conductivity_md_ft", "width_mm"] {
            assert!(hi[q].as_f64().unwrap() < lo[q].as_f64().unwrap(), "{c} lb/ft²: {q} does not fall with stress");
        }
        assert!(lo["conductivity_md_ft"].as_f64().unwrap() > 100.0);
        // The same conductivity in darcy-metres: 1 md-ft = 10⁻³ D × 0.3048 m.
        let (mdft, dm) = (lo["conductivity_md_ft"].as_f64().unwrap(), lo["conductivity_d_m"].as_f64().unwrap());
        assert!((dm / (mdft * 3.048e-4) - 1.0).abs() < 1e-12, "{dm} D·m against {mdft} md-ft");
    }
    for f in ["points.csv", "conductivity.json", "conductivity_concentration.png", "width_concentration.png", "conductivity_stress.png", "k_de2_stress.png"] {
        assert!(d.path().join("c").join(f).is_file(), "missing {f}");
    }
    assert_eq!(j["landmarks"].as_array().unwrap().len(), 2);
    // Resumed with one more concentration: the four earlier points are kept bit for bit.
    let k = run(&["--concentration", "0.1lb/ft2,0.5lb/ft2,0.3lb/ft2", "-o", "c"]);
    let kp = k["points"].as_array().unwrap();
    assert_eq!(kp.len(), 6);
    for p in pts {
        assert!(kp.contains(p), "earlier point changed on resume: {p}");
    }
    // Elastic sandstone faces embed and lower conductivity of the same pack.
    let e = run(&["--concentration", "0.5lb/ft2", "--rock", "sandstone", "-o", "e"]);
    let ep = e["points"].as_array().unwrap();
    let (rigid, soft) = (at(pts, 0.5, 6000.0), at(ep, 0.5, 6000.0));
    assert!(soft["embedment_mm"][0].as_f64().unwrap() > 0.001);
    assert!(soft["conductivity_md_ft"].as_f64().unwrap() < rigid["conductivity_md_ft"].as_f64().unwrap());
    let mut other: Vec<&str> = base.to_vec();
    other.extend_from_slice(&["--concentration", "0.1lb/ft2", "--rock", "shale", "-o", "c"]);
    fails(d.path(), &other, "other settings");
    let mut bad: Vec<&str> = base.to_vec();
    bad.extend_from_slice(&["--concentration", "0.1lb/ft2", "--rock", "granite", "-o", "g"]);
    fails(d.path(), &bad, "--rock");
    assert!(!d.path().join("g").exists(), "a refused run leaves no folder");
    // The two sweeps overlaid, named by what differs (the rock): every point of each.
    let cmp: serde_json::Value = serde_json::from_str(&ok(d.path(), &["analyze", "conductivity", "c", "e", "-o", "cmp", "--json"])).unwrap();
    let names: Vec<&str> = cmp["sweeps"].as_array().unwrap().iter().map(|s| s["name"].as_str().unwrap()).collect();
    assert_eq!(names, ["rock=steel", "rock=sandstone"], "{cmp}");
    let csv = std::fs::read_to_string(d.path().join("cmp/compare.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 6 + 2, "{csv}");
    for f in ["conductivity_stress.png", "conductivity_concentration.png", "width_concentration.png", "k_de2_stress.png", "compare.json"] {
        assert!(d.path().join("cmp").join(f).is_file(), "missing {f}");
    }
    fails(d.path(), &["analyze", "conductivity", "c", "nowhere", "-o", "cmp2"], "nowhere");
    assert!(!d.path().join("cmp2").exists());
}

#[test]
fn sim_forchheimer_fits_beta_and_writes_its_plots() {
    let d = tempfile::tempdir().unwrap();
    ok(d.path(), &["generate", "--voxel-size", "10um", "-o", "sc.tif", "sphere-array", "--cell", "12", "--solid-fraction", "0.3"]);
    let out = ok(d.path(), &["sim", "forchheimer", "sc.tif", "--re", "0.2:10", "--points", "4", "-o", "nd"]);
    assert!(out.contains("β = ") && out.contains("1/m"), "{out}");
    for f in ["points.csv", "forchheimer.json", "k_app_re.png", "non_darcy_re.png", "forchheimer_fit.png"] {
        assert!(d.path().join("nd").join(f).exists(), "{f} missing");
    }
    let j: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(d.path().join("nd/forchheimer.json")).unwrap()).unwrap();
    assert!(j["beta_per_m"].as_f64().unwrap() > 0.0);
    assert_eq!(j["forchheimer"]["points"].as_array().unwrap().len(), 4);
    fails(d.path(), &["sim", "forchheimer", "sc.tif", "--re", "10:0.1", "-o", "bad"], "ascending");
    fails(d.path(), &["sim", "forchheimer", "sc.tif", "--re", "fast", "-o", "bad"], "FROM:TO");
    assert!(!d.path().join("bad").exists());
}

#[test]
fn sim_fines_sweeps_diameters_against_the_correlation() {
    let d = tempfile::tempdir().unwrap();
    ok(d.path(), &["generate", "--voxel-size", "20um", "-o", "sc.tif", "sphere-array", "--cell", "12", "--solid-fraction", "0.4"]);
    let out = ok(d.path(), &["sim", "fines", "sc.tif", "--diameters", "0.1um:10um", "--count", "3", "--particles", "300", "-o", "f"]);
    assert!(out.contains("least deposition at"), "{out}");
    for f in ["fines.csv", "fines.json", "lambda_diameter.png", "migration_cdf.png"] {
        assert!(d.path().join("f").join(f).exists(), "{f} missing");
    }
    let j: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(d.path().join("f/fines.json")).unwrap()).unwrap();
    let pts = j["fines"]["points"].as_array().unwrap();
    assert_eq!(pts.len(), 3);
    assert!(pts.iter().all(|p| p["correlation"]["lambda_per_m"].as_f64().unwrap() > 0.0));
    // Another solver's field (here `sim perm`'s, written to files): the same flow, so the same
    // tracks (same seed) up to the two runs' convergence: λ within a few per cent.
    ok(d.path(), &["sim", "perm", "sc.tif", "--fields", "h5", "-o", "perm", "--tol", "1e-7"]);
    ok(d.path(), &["sim", "fines", "sc.tif", "--diameters", "0.1um:10um", "--count", "3", "--particles", "300", "--field", "perm", "-o", "g"]);
    let g: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(d.path().join("g/fines.json")).unwrap()).unwrap();
    assert!(g["field"].as_str().unwrap().ends_with("perm"));
    for (a, b) in pts.iter().zip(g["fines"]["points"].as_array().unwrap()) {
        let (la, lb) = (a["lambda_mc_per_m"].as_f64().unwrap(), b["lambda_mc_per_m"].as_f64().unwrap());
        assert!((la / lb - 1.0).abs() < 0.05, "λ {la} (own run) against {lb} (field read)");
    }
    ok(d.path(), &["generate", "--voxel-size", "20um", "-o", "other.tif", "sphere-array", "--cell", "10", "--solid-fraction", "0.4"]);
    fails(d.path(), &["sim", "fines", "other.tif", "--field", "perm", "-o", "bad"], "differs from");
    fails(d.path(), &["sim", "fines", "sc.tif", "--diameters", "10um:1um", "-o", "bad"], "ascending");
    fails(d.path(), &["sim", "fines", "sc.tif", "--particles", "0", "-o", "bad"], "must be positive");
    ok(d.path(), &["generate", "-o", "novox.tif", "sphere-array", "--cell", "12", "--solid-fraction", "0.4"]);
    fails(d.path(), &["sim", "fines", "novox.tif", "-o", "bad"], "voxel size");
    assert!(!d.path().join("bad").exists());
}

#[test]
fn analyze_velocity_reads_a_written_field() {
    let d = tempfile::tempdir().unwrap();
    ok(d.path(), &["generate", "-o", "sc.tif", "sphere-array", "--cell", "16", "--solid-fraction", "0.3"]);
    ok(d.path(), &["sim", "perm", "sc.tif", "--fields", "h5", "-o", "perm"]);
    let out = ok(d.path(), &["analyze", "velocity", "perm", "-o", "vel"]);
    assert!(out.contains("α ="), "{out}");
    for f in ["velocity.json", "speed_pdf.png", "components_pdf.png", "transit_pdf.png", "speed_slice.png"] {
        assert!(d.path().join("vel").join(f).exists(), "{f} missing");
    }
    let j: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(d.path().join("vel/velocity.json")).unwrap()).unwrap();
    let phi = j["velocity"]["pore_voxels"].as_f64().unwrap() / 4096.0;
    assert!((phi - 0.7).abs() < 0.01, "pore fraction {phi} from the pressure mask");
    fails(d.path(), &["analyze", "velocity", "sc.tif", "-o", "bad"], "not a folder");
}

/// The scene stages of the flow analyses: Forchheimer, velocity statistics and fines from the
/// permeability run's field, in the report and its JSON.
#[test]
fn flow_analysis_scene_stages_report_beta_velocity_and_fines() {
    let d = tempfile::tempdir().unwrap();
    let scene = r#"
[input]
voxel_size = "20um"
generate = { kind = "sphere-array", lattice = "sc", cell = 12, solid_fraction = 0.4 }
[stages.permeability]
axis = "x"
[stages.forchheimer]
re = "0.2:10"
points = 4
[stages.velocity]
[stages.fines]
diameters = "0.1um:10um"
count = 3
particles = 300
"#;
    std::fs::write(d.path().join("s.toml"), scene).unwrap();
    ok(d.path(), &["run", "s.toml"]);
    let dir = d.path().join("rockvox-out");
    let html = std::fs::read_to_string(dir.join("report.html")).unwrap();
    for s in ["Non-Darcy (Forchheimer) flow", "Pore-velocity statistics", "Fines migration (Monte Carlo)", "Rajagopalan"] {
        assert!(html.contains(s), "report lacks {s}");
    }
    let j: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap()).unwrap();
    let st = &j["stages"];
    assert!(st["forchheimer"]["beta_per_m"].as_f64().unwrap() > 0.0, "an SC array has inertial loss");
    assert_eq!(st["forchheimer"]["points"].as_array().unwrap().len(), 4);
    // The velocity statistics see the pore voxels of the volume (φ 0.6 of 12³).
    let n = st["velocity"]["pore_voxels"].as_f64().unwrap();
    assert!((n / 1728.0 - 0.6).abs() < 0.02, "{n} pore voxels");
    assert!(st["velocity"]["mean_velocity"][0].as_f64().unwrap() > 0.0);
    assert_eq!(st["fines"]["result"]["points"].as_array().unwrap().len(), 3);
    for f in ["forchheimer.csv", "fines.csv"] {
        assert!(dir.join(f).is_file(), "{f} missing");
    }
    // Without the permeability stage, velocity and fines say what they need.
    std::fs::write(d.path().join("t.toml"), "[input]\nvoxel_size = \"20um\"\ngenerate = { kind = \"sphere-array\", lattice = \"sc\", cell = 12, solid_fraction = 0.4 }\n[stages.velocity]\n").unwrap();
    fails(d.path(), &["run", "t.toml", "-o", "bad"], "add [stages.permeability]");
    assert!(!d.path().join("bad").exists());
}

/// The shipped flow-analyses scene parses, with every stage it names known.
#[test]
fn flow_analyses_scene_parses() {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("data-synthetic/scenes/flow-analyses.toml");
    let text = std::fs::read_to_string(&p).unwrap();
    let s = rockvox::scene::Scene::parse(&text, "flow-analyses.toml").unwrap();
    for k in ["forchheimer", "velocity", "fines"] {
        assert!(s.stages.contains_key(k));
    }
}

#[test]
fn sim_perm_refine_extrapolates_the_resolution_error() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    ok(p, &["generate", "duct", "--side", "3", "--length", "2", "-o", "duct.tif", "--voxel-size", "10um"]);
    let out = ok(p, &["sim", "perm", "duct.tif", "--refine", "2,3", "-o", "perm", "--tol", "1e-8"]);
    assert!(out.contains("extrapolated to zero voxel size") && out.contains("observed"), "{out}");
    let j: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(p.join("perm/permeability.json")).unwrap()).unwrap();
    let r = &j["refinement"];
    assert_eq!(r["runs"].as_array().unwrap().len(), 3);
    // The native run is reused, not run again.
    assert_eq!(r["runs"][0]["steps"], j["permeability"]["axes"][0]["steps"]);
    assert!(r["k_extrapolated_m2"].as_f64().unwrap() > 0.0);
    // Every run reports its resolution indicator: a duct 3 voxels wide has no pore under 3.
    assert_eq!(j["throats"]["narrow_fraction"].as_f64().unwrap(), 0.0);
    assert_eq!(j["throats"]["median_width"].as_f64().unwrap(), 4.0);
    fails(p, &["sim", "perm", "duct.tif", "--refine", "3,2", "-o", "bad"], "ascending");
    // A binary image as the gray (solid fraction 0 or 1): every wall is at the halfway point, so
    // the walls from the image give the halfway k.
    let out = ok(p, &["sim", "perm", "duct.tif", "--gray", "duct.tif", "--gray-levels", "0:1", "-o", "pv", "--tol", "1e-8", "--json"]);
    let g: serde_json::Value = serde_json::from_str(&out).unwrap();
    let (kg, kh) = (g["permeability"]["axes"][0]["k_column"][0].as_f64().unwrap(), j["permeability"]["axes"][0]["k_column"][0].as_f64().unwrap());
    assert!((kg / kh - 1.0).abs() < 1e-6, "binary gray {kg} against halfway {kh}");
    // Levels 0:2 make the solid voxels half solid (s = ½): the walls move to the solid voxels'
    // centres (q = 1), the duct widens by a voxel, and k rises.
    let out = ok(p, &["sim", "perm", "duct.tif", "--gray", "duct.tif", "--gray-levels", "0:2", "-o", "pv2", "--tol", "1e-8", "--json"]);
    let g2: serde_json::Value = serde_json::from_str(&out).unwrap();
    let kw = g2["permeability"]["axes"][0]["k_column"][0].as_f64().unwrap();
    assert!(kw > 1.3 * kh && g2["permeability"]["axes"][0]["interpolated_links"].as_u64().unwrap() > 0, "walls at q = 1: {kw} against halfway {kh}");
    fails(p, &["sim", "perm", "duct.tif", "--gray", "duct.tif", "-o", "bad"], "--gray-levels");
    ok(p, &["generate", "duct", "--side", "3", "--length", "4", "-o", "long.tif"]);
    fails(p, &["sim", "perm", "duct.tif", "--gray", "long.tif", "--gray-levels", "0:1", "-o", "bad"], "differs from");
    assert!(!p.join("bad").exists());
    // A refinement that cannot fit is refused before it is allocated.
    let o = Command::new(env!("CARGO_BIN_EXE_rockvox")).current_dir(p).env("ROCKVOX_MEMORY_LIMIT", "2000000").args(["sim", "perm", "duct.tif", "--refine", "40", "-o", "big"]).output().unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("refining"), "{}", String::from_utf8_lossy(&o.stderr));
}

/// A relative-permeability curve killed (SIGKILL) at several moments and resumed ends with the
/// uninterrupted curve's points, bit for bit (finished points kept, the running one or the running
/// one-fluid reference resumed from its checkpoint), and its progress files are gone once the
/// curve is written. With continuation
/// the second point starts from the first's last state (here by imbibition, S_w 0.4 → 0.7), so a
/// resumed curve must also find that state on disk.
#[test]
fn sim_relperm_killed_and_resumed_is_bit_identical() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    pack32(p);
    for continuation in ["fresh", "previous"] {
        let args = ["sim", "relperm", "pk.tif", "--sw", "0.4,0.7", "--max-steps", "600", "--check-interval", "100", "--precision", "f32", "--continuation", continuation, "--json"];
        let physics = |s: &str| -> Vec<serde_json::Value> {
            let j: serde_json::Value = serde_json::from_str(s).unwrap();
            j["points"].as_array().unwrap().iter().map(|q| {
                let mut q = q.clone();
                q.as_object_mut().unwrap().remove("seconds");
                q
            }).collect()
        };
        let full = physics(&ok(p, &[&args[..], &["-o", &format!("full-{continuation}")]].concat()));
        assert_eq!(full[1]["initial_state"].as_str().unwrap().starts_with("continued"), continuation == "previous", "{}", full[1]["initial_state"]);
        let saved = |out: &str| -> Vec<String> {
            std::fs::read_dir(p.join(out)).map(|r| r.map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).filter(|n| n.starts_with("relperm-") || n.starts_with("checkpoint-")).collect()).unwrap_or_default()
        };
        let mut interrupted = 0;
        let mut in_reference = 0;
        // Kill the first run when its first point has a checkpoint, the second once the first point
        // is finished (its progress on disk), the third at a fixed moment, the fourth while the
        // one-fluid reference has a checkpoint.
        for k in 0..4 {
            let out = format!("killed-{continuation}-{k}");
            let cp = ["--checkpoint-minutes", "0.00001", "-o", out.as_str()];
            let mut child = Command::new(env!("CARGO_BIN_EXE_rockvox")).current_dir(p).args([&args[..], &cp[..]].concat()).stdout(std::process::Stdio::null()).stderr(std::process::Stdio::null()).spawn().unwrap();
            let t = std::time::Instant::now();
            loop {
                let s = saved(&out);
                let due = match k {
                    0 => s.iter().any(|n| n.starts_with("checkpoint-point")),
                    1 => s.iter().any(|n| n == "relperm-progress.json"),
                    2 => t.elapsed().as_millis() > 1500,
                    _ => s.iter().any(|n| n.starts_with("checkpoint-reference")),
                };
                if due || t.elapsed().as_secs() > 60 || child.try_wait().unwrap().is_some() {
                    break;
                }
                std::thread::sleep(std::time::Duration::from_millis(10));
            }
            let after_ms = t.elapsed().as_millis();
            let _ = child.kill();
            let _ = child.wait();
            assert!(!p.join(&out).join("relperm.json").exists() || p.join(&out).join("points.csv").exists(), "no half-written result");
            interrupted += usize::from(!saved(&out).is_empty());
            let killed_in_reference = k == 3 && saved(&out).iter().any(|n| n.starts_with("checkpoint-reference"));
            in_reference += usize::from(killed_in_reference);
            let text = ok(p, &[&args[..], &cp[..], &["--resume"]].concat());
            if killed_in_reference {
                let j: serde_json::Value = serde_json::from_str(&text).unwrap();
                assert!(j["reference"]["resumed_from"].as_u64() > Some(0), "the reference ran again from rest: {}", j["reference"]);
            }
            let resumed = physics(&text);
            assert_eq!(resumed, full, "killed after {after_ms} ms and resumed");
            assert!(saved(&out).is_empty(), "left behind: {:?}", saved(&out));
        }
        assert!(interrupted > 0, "no kill landed while a checkpoint was on disk: the test did not test resuming");
        assert!(in_reference > 0, "the kill meant for the reference landed after it: the test did not test resuming it");
    }
}

/// `analyze contact-angle`: a wetting drop at 135° on a flat solid, voxelized, written with the
/// fluids' legend, measures 135° within the validation's 4° (tests/morphology_validation.rs), and
/// writes its points and histogram; a volume without fluid labels is refused with the fix. The
/// points then set `sim color`'s wettability (`--contact-angle-points`).
#[test]
fn analyze_contact_angle_of_a_cap() {
    use rockvox::io::{write_volume, Legend, Volume, VoxelSize, WriteOptions};
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    let (r, t) = (16.0f64, 135f64.to_radians());
    let cz = 7.5 - r * t.cos();
    let labels = ndarray::Array3::from_shape_fn((36, 44, 44), |(z, y, x)| {
        let (dx, dy, dz) = (x as f64 - 21.5, y as f64 - 21.5, z as f64 - cz);
        if z < 8 { 1u8 } else if dx * dx + dy * dy + dz * dz < r * r { 2 } else { 3 }
    });
    write_volume(&p.join("cap.tif"), &Volume::labels(labels, Legend::fluids(), VoxelSize::default()), &WriteOptions::default()).unwrap();
    let j: serde_json::Value = serde_json::from_str(&ok(p, &["analyze", "contact-angle", "cap.tif", "--json", "-o", "ca"])).unwrap();
    let mean = j["mean_deg"].as_f64().unwrap();
    assert!((mean - 135.0).abs() < 4.0 && j["count"].as_u64().unwrap() > 50, "{j}");
    for f in ["contact_angle.json", "contact_points.csv", "contact_angle.png"] {
        assert!(p.join("ca").join(f).is_file(), "{f}");
    }
    ok(p, &["generate", "slit", "--aperture", "6", "--length", "8", "-o", "slit.tif"]);
    fails(p, &["analyze", "contact-angle", "slit.tif", "-o", "bad"], "--labels 0=nonwetting,1=wetting,2=solid");
    assert!(!p.join("bad").exists());
    // The measured points seed the colour model's wettability: the one solid grain takes their
    // mean, which the run reports through the calibration (its round trip is within 0.5°).
    let run = |pts: &str, out: &str| -> Vec<String> {
        ["sim", "color", "cap.tif", "--contact-angle-points", pts, "--max-steps", "40", "--check-interval", "20", "--precision", "f32", "--json", "-o", out].iter().map(|s| s.to_string()).collect()
    };
    let a = run("ca/contact_points.csv", "col");
    let c: serde_json::Value = serde_json::from_str(&ok(p, &a.iter().map(|s| s.as_str()).collect::<Vec<_>>())).unwrap();
    let theta = c["two_phase"]["calibrated_angle_deg"].as_f64().unwrap();
    assert!((theta - mean).abs() < 0.5, "run at {theta}°, measured mean {mean}°");
    // The same from a scene, its points file relative to the scene file.
    std::fs::create_dir(p.join("sc")).unwrap();
    std::fs::write(
        p.join("sc/s.toml"),
        "[input]\npath = \"../cap.tif\"\n[output]\nfolder = \"out\"\n[stages.two-phase]\ncontact_angle_points = \"../ca/contact_points.csv\"\nmax_steps = 40\ncheck_interval = 20\nprecision = \"f32\"\n",
    )
    .unwrap();
    ok(&p.join("sc"), &["run", "s.toml"]);
    let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(p.join("sc/out/report.json")).unwrap()).unwrap();
    let st = r["stages"]["two_phase"]["result"]["calibrated_angle_deg"].as_f64().unwrap();
    assert_eq!(st, theta, "the scene and the CLI run the same wettability");
    std::fs::write(p.join("bad.csv"), "x,y,angle\n1,2,30\n").unwrap();
    let b = run("bad.csv", "colbad");
    fails(p, &b.iter().map(|s| s.as_str()).collect::<Vec<_>>(), "no column 'z'");
    assert!(!p.join("colbad").exists());
    // A dense map (a byte image, 255 for none): the solid's surface at 60° on one half and 120°
    // on the other, its bottom face (which borders the pore across the periodic z) at 90°. Per
    // voxel, each wall voxel takes its value, so the solid's mean angle is 90° (unmapped inner
    // voxels take the mapped mean), which the run reports through the calibration.
    let write_map = |name: &str, shape: (usize, usize, usize), f: &dyn Fn(usize, usize, usize) -> u8| {
        let m = ndarray::Array3::from_shape_fn(shape, |(z, y, x)| f(z, y, x));
        write_volume(&p.join(name), &Volume::new(rockvox::io::VoxelData::U8(m), Default::default()), &WriteOptions::default()).unwrap();
    };
    write_map("map.tif", (36, 44, 44), &|z, _, x| match z {
        7 if x < 22 => 60,
        7 => 120,
        0 => 90,
        _ => 255,
    });
    let map_run = |map: &str, per: &str, out: &str| -> Vec<String> {
        ["sim", "color", "cap.tif", "--contact-angle-map", map, "--wettability-per", per, "--max-steps", "40", "--check-interval", "20", "--precision", "f32", "--json", "-o", out].iter().map(|s| s.to_string()).collect()
    };
    for per in ["voxel", "grain"] {
        let a = map_run("map.tif", per, &format!("map-{per}"));
        let c: serde_json::Value = serde_json::from_str(&ok(p, &a.iter().map(|s| s.as_str()).collect::<Vec<_>>())).unwrap();
        let theta = c["two_phase"]["calibrated_angle_deg"].as_f64().unwrap();
        assert!((theta - 90.0).abs() < 0.5, "per {per}: run at {theta}°, the map's mean 90°");
    }
    // A map of another grid, or one that leaves a wall voxel without an angle (per voxel), is
    // refused, naming the flag, and nothing is written.
    write_map("small.tif", (36, 44, 40), &|_, _, _| 90);
    let b = map_run("small.tif", "voxel", "mapbad");
    fails(p, &b.iter().map(|s| s.as_str()).collect::<Vec<_>>(), "contact-angle map is 40 × 44 × 36 voxels, the simulated image 44 × 44 × 36");
    write_map("holes.tif", (36, 44, 44), &|z, _, x| if z == 7 && x == 5 { 255 } else { 90 });
    let b = map_run("holes.tif", "voxel", "mapbad");
    fails(p, &b.iter().map(|s| s.as_str()).collect::<Vec<_>>(), "wall voxel (5, 0, 7) has no angle");
    assert!(!p.join("mapbad").exists());
    // --contact-angle takes a map, a points CSV or a range where it takes one angle: the same
    // runs as the dedicated flags.
    let short = |angle: &str, out: &str| -> serde_json::Value {
        serde_json::from_str(&ok(p, &["sim", "color", "cap.tif", "--contact-angle", angle, "--wettability-per", "voxel", "--max-steps", "40", "--check-interval", "20", "--precision", "f32", "--json", "-o", out])).unwrap()
    };
    let angle = |v: &serde_json::Value| v["two_phase"]["calibrated_angle_deg"].as_f64().unwrap();
    let by_map = map_run("map.tif", "voxel", "map-again");
    let by_map: serde_json::Value = serde_json::from_str(&ok(p, &by_map.iter().map(|s| s.as_str()).collect::<Vec<_>>())).unwrap();
    assert_eq!(angle(&short("map.tif", "ca-map")), angle(&by_map));
    let by_pts: serde_json::Value = serde_json::from_str(&ok(p, &["sim", "color", "cap.tif", "--contact-angle-points", "ca/contact_points.csv", "--wettability-per", "voxel", "--max-steps", "40", "--check-interval", "20", "--precision", "f32", "--json", "-o", "pts-v"])).unwrap();
    assert_eq!(angle(&short("ca/contact_points.csv", "ca-pts")), angle(&by_pts));
    let by_range: serde_json::Value = serde_json::from_str(&ok(p, &["sim", "color", "cap.tif", "--contact-angle-range", "40:140", "--wettability-per", "voxel", "--max-steps", "40", "--check-interval", "20", "--precision", "f32", "--json", "-o", "rng-v"])).unwrap();
    assert_eq!(angle(&short("40:140", "ca-rng")), angle(&by_range));
    fails(p, &["sim", "color", "cap.tif", "--contact-angle", "40:140", "--contact-angle-range", "40:140", "-o", "bad"], "given twice");
    fails(p, &["sim", "color", "cap.tif", "--contact-angle", "steep", "-o", "bad"], "not an angle in degrees, a MIN:MAX range, or a file");
    assert!(!p.join("bad").exists());
}

/// `sim relperm --subvolumes` with a contact-angle map of the whole image: each slab runs at the
/// angles its own voxels have there (60° in the bottom half, 120° in the top), which each case's
/// point reports back through the calibration.
#[test]
fn sim_relperm_slabs_keep_the_maps_angles() {
    use rockvox::io::{write_volume, Volume, WriteOptions};
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    pack32(p);
    let map = ndarray::Array3::from_shape_fn((32, 32, 32), |(z, _, _)| if z < 16 { 60u8 } else { 120 });
    write_volume(&p.join("map.tif"), &Volume::new(rockvox::io::VoxelData::U8(map), Default::default()), &WriteOptions::default()).unwrap();
    let j: serde_json::Value = serde_json::from_str(&ok(
        p,
        &["sim", "relperm", "pk.tif", "--sw", "0.6", "--subvolumes", "2", "--contact-angle-map", "map.tif", "--wettability-per", "voxel", "--max-steps", "200", "--check-interval", "100", "--precision", "f32", "--json", "-o", "slabs"],
    ))
    .unwrap();
    let cases = j["cases"].as_array().unwrap();
    for (c, want) in cases.iter().zip([60.0, 120.0]) {
        let theta = c["points"][0]["calibrated_angle_deg"].as_f64().unwrap();
        assert!((theta - want).abs() < 0.5, "{}: run at {theta}°, its half of the map at {want}°", c["case"]);
    }
    assert_eq!(cases.len(), 2);
}

/// `sim relperm --compare-ct`: an "image" made by the same drainage (`analyze drainage --at-sw`,
/// from x−, as `--init invasion` along x) gives one point at its S_w that starts from the image's
/// own distribution, so after a short run the two still overlap closely; an image made by
/// imbibition overlaps it far less, and closely again from the imbibition states; the comparison
/// files are written, and a mismatched image or an --sw beside it is refused.
#[test]
fn sim_relperm_compares_with_an_image() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    pack32(p);
    ok(p, &["analyze", "drainage", "pk.tif", "--at-sw", "0.6", "--labels-out", "ct3.tif"]);
    let j: serde_json::Value = serde_json::from_str(&ok(p, &["sim", "relperm", "pk.tif", "--compare-ct", "ct3.tif", "--max-steps", "300", "--check-interval", "100", "--json", "-o", "cmp"])).unwrap();
    let c = &j["compare_ct"];
    assert!((c["s_w_ct"].as_f64().unwrap() - 0.6).abs() < 0.01, "{c}");
    assert!((j["points"][0]["s_w_start"].as_f64().unwrap() - c["s_w_ct"].as_f64().unwrap()).abs() < 1e-9, "{c}");
    assert!(c["dice_nonwetting"].as_f64().unwrap() > 0.8 && c["dice_wetting"].as_f64().unwrap() > 0.8, "{c}");
    assert!(!c["occupancy"].as_array().unwrap().is_empty());
    for f in ["compare_ct.json", "compare_ct.png", "compare_ct_occupancy.png"] {
        assert!(p.join("cmp").join(f).is_file(), "{f}");
    }
    // The comparison tells distributions apart: an image made by imbibition at the same S_w
    // overlaps the drainage start far less (measured Dice 0.61 against 0.90 non-wetting), and
    // as well again once the point starts from the imbibition states (--reverse: 0.90).
    ok(p, &["analyze", "imbibition", "pk.tif", "--at-sw", "0.6", "--labels-out", "im3.tif"]);
    let dice = |extra: &[&str], out: &str| -> f64 {
        let j: serde_json::Value = serde_json::from_str(&ok(p, &[&["sim", "relperm", "pk.tif", "--compare-ct", "im3.tif", "--max-steps", "300", "--check-interval", "100", "--json", "-o", out][..], extra].concat())).unwrap();
        j["compare_ct"]["dice_nonwetting"].as_f64().unwrap()
    };
    let (crossed, matched) = (dice(&[], "cmp-im"), dice(&["--reverse"], "cmp-im-rev"));
    let same = c["dice_nonwetting"].as_f64().unwrap();
    assert!(crossed < same - 0.15 && crossed < matched - 0.15 && matched > 0.8, "Dice: drainage image {same}, imbibition image {crossed}, from imbibition states {matched}");
    ok(p, &["generate", "random-pack", "--size", "24", "--porosity", "0.6", "--diameters", "uniform:8:12", "-o", "small.tif"]);
    fails(p, &["sim", "relperm", "small.tif", "--compare-ct", "ct3.tif", "-o", "bad"], "must be the same sample");
    fails(p, &["sim", "relperm", "pk.tif", "--compare-ct", "ct3.tif", "--sw", "0.5", "-o", "bad"], "drop --sw");
    assert!(!p.join("bad").exists());
}

/// `sim perm` killed with SIGKILL at 20 moments spread over an uninterrupted run's duration
/// (seeded, so the same moments every time) and resumed each time gives the uninterrupted k bit
/// for bit; `permeability.json` is never visible half-written (it is absent or whole), and no
/// checkpoint is left once the run has finished.
#[test]
fn sim_perm_killed_twenty_times_and_resumed_is_bit_identical() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    ok(p, &["generate", "random-pack", "--size", "40", "--porosity", "0.6", "--diameters", "uniform:8:12", "--seed", "5", "-o", "pk.tif"]);
    let args = ["sim", "perm", "pk.tif", "--axis", "x", "--tol", "1e-7", "--precision", "f32", "--json"];
    let k_of = |s: &str| -> Vec<serde_json::Value> {
        let j: serde_json::Value = serde_json::from_str(s).unwrap();
        j["permeability"]["axes"].as_array().unwrap().iter().map(|a| serde_json::json!([a["k_column"], a["steps"]])).collect()
    };
    let t = std::time::Instant::now();
    let full = k_of(&ok(p, &[&args[..], &["-o", "full"]].concat()));
    let run_ms = t.elapsed().as_millis() as u64;
    let checkpoints = |out: &str| -> Vec<String> {
        std::fs::read_dir(p.join(out)).map(|r| r.map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).filter(|n| n.starts_with("checkpoint")).collect()).unwrap_or_default()
    };
    let mut interrupted = 0;
    let mut s: u64 = 17;
    for k in 0..20 {
        s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        let at = run_ms * (5 + (s >> 33) % 90) / 100;
        let out = format!("killed{k}");
        // A cadence in steps: the clock's (at least 0.6 s) leaves no checkpoint where the whole
        // run is shorter, as on a fast machine (about 0.5 s).
        let cp = ["--checkpoint-steps", "100", "-o", out.as_str()];
        let mut child = Command::new(env!("CARGO_BIN_EXE_rockvox")).current_dir(p).args([&args[..], &cp[..]].concat()).stdout(std::process::Stdio::null()).stderr(std::process::Stdio::null()).spawn().unwrap();
        std::thread::sleep(std::time::Duration::from_millis(at));
        let _ = child.kill();
        let _ = child.wait();
        let result = p.join(&out).join("permeability.json");
        if result.exists() {
            let text = std::fs::read_to_string(&result).unwrap();
            assert!(serde_json::from_str::<serde_json::Value>(&text).is_ok(), "half-written result after a kill at {at} ms");
        }
        interrupted += usize::from(!checkpoints(&out).is_empty());
        let resumed = k_of(&ok(p, &[&args[..], &cp[..], &["--resume"]].concat()));
        assert_eq!(resumed, full, "killed at {at} ms of {run_ms} and resumed");
        assert!(checkpoints(&out).is_empty(), "left behind: {:?}", checkpoints(&out));
    }
    assert!(interrupted >= 5, "only {interrupted} of 20 kills left a checkpoint: the test hardly tested resuming");
    fails(p, &[&args[..], &["--checkpoint-steps", "0", "-o", "zero"]].concat(), "--checkpoint-steps 0");
    assert!(!p.join("zero").exists(), "a refused run leaves no folder");
}

/// Every file under `dir`, by relative path: bytes, with the fields of JSON and CSV files that
/// measure the machine rather than the result removed. Named exactly: a pattern such as `_s`
/// would also drop physical times, velocities in m/s and the solid affinity φ_s.
fn outputs(dir: &Path) -> std::collections::BTreeMap<String, Vec<u8>> {
    let timing = |k: &str| matches!(k, "seconds" | "mlups" | "threads");
    fn strip(v: &mut serde_json::Value, timing: &dyn Fn(&str) -> bool) {
        match v {
            serde_json::Value::Object(o) => {
                o.retain(|k, _| !timing(k));
                o.values_mut().for_each(|v| strip(v, timing));
            }
            serde_json::Value::Array(a) => a.iter_mut().for_each(|v| strip(v, timing)),
            _ => {}
        }
    }
    let mut m = std::collections::BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
                continue;
            }
            let mut bytes = std::fs::read(&p).unwrap();
            if p.extension().is_some_and(|e| e == "json") {
                let mut v: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
                strip(&mut v, &timing);
                bytes = v.to_string().into_bytes();
            }
            if p.extension().is_some_and(|e| e == "csv") {
                let text = String::from_utf8(bytes).unwrap();
                let keep: Vec<bool> = text.lines().next().unwrap_or("").split(',').map(|h| !timing(h)).collect();
                bytes = text.lines().map(|l| l.split(',').zip(&keep).filter(|(_, &k)| k).map(|(c, _)| c).collect::<Vec<_>>().join(",") + "\n").collect::<String>().into_bytes();
            }
            m.insert(p.strip_prefix(dir).unwrap().display().to_string(), bytes);
        }
    }
    m
}

/// Every command that takes a seed writes the same bytes on two runs, on one thread and on two
/// (timings aside): the generators, the synthetic CT, the DEM pack, a mixed-wettability
/// two-phase run and the fines Monte Carlo.
#[test]
fn seeded_commands_give_the_same_bytes_on_one_and_two_threads() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    ok(p, &["generate", "blobs", "--size", "20", "--porosity", "0.5", "--seed", "3", "-o", "base.tif"]);
    ok(p, &["generate", "--voxel-size", "20um", "-o", "sc.tif", "sphere-array", "--cell", "12", "--solid-fraction", "0.4"]);
    ok(p, &["generate", "random-pack", "--size", "24", "--porosity", "0.6", "--diameters", "uniform:6:9", "--seed", "3", "-o", "pk.tif"]);
    let cases: &[&[&str]] = &[
        &["generate", "blobs", "--size", "24", "--porosity", "0.4", "--blobiness", "1.5", "--seed", "9", "-o", "OUT/b.tif"],
        &["generate", "overlapping-spheres", "--size", "24", "--radius", "4", "--porosity", "0.5", "--seed", "9", "-o", "OUT/o.tif"],
        &["generate", "random-pack", "--size", "32", "--porosity", "0.6", "--diameters", "normal:8:2", "--seed", "9", "-o", "OUT/r.tif"],
        &["generate", "ct", "base.tif", "--snr", "6", "--blur", "1", "--rings", "0.1", "--seed", "9", "-o", "OUT/ct.tif"],
        &["pack", "--dist", "20/40mesh", "--material", "ceramic", "--count", "60", "--area", "2mmx2mm", "--stress", "1000psi", "--seed", "9", "-o", "OUT"],
        &["pack", "--dist", "20/40mesh", "--count", "60", "--area", "2mmx2mm", "--stress", "1000psi", "--prep-friction", "0.12", "--seed", "9", "-o", "OUT"],
        &["pack", "--dist", "20/40mesh", "--count", "60", "--area", "4mmx4mm", "--stress", "1000psi", "--placement", "deposition", "--seed", "9", "-o", "OUT"],
        &["sim", "color", "pk.tif", "--sw", "0.6", "--contact-angle-range", "20:120", "--wettability-per", "voxel", "--seed", "9", "--max-steps", "200", "--check-interval", "100", "-o", "OUT"],
        &["sim", "fines", "sc.tif", "--diameters", "0.1um:10um", "--count", "2", "--particles", "200", "--seed", "9", "-o", "OUT"],
        &["sim", "relperm", "pk.tif", "--sw", "0.7,0.5", "--contact-angle-range", "30:120", "--seed", "9", "--max-steps", "200", "--check-interval", "100", "--checkpoint-minutes", "0", "-o", "OUT"],
    ];
    for (i, args) in cases.iter().enumerate() {
        let mut first = None;
        for (run, threads) in ["1", "2", "2"].iter().enumerate() {
            let out = format!("c{i}-{run}");
            let a: Vec<String> = args.iter().map(|s| s.replace("OUT", &out)).collect();
            let a: Vec<&str> = a.iter().map(|s| s.as_str()).collect();
            if a.contains(&"generate") {
                std::fs::create_dir(p.join(&out)).unwrap();
            }
            let o = Command::new(env!("CARGO_BIN_EXE_rockvox")).current_dir(p).args(&a).env("RAYON_NUM_THREADS", threads).output().unwrap();
            assert!(o.status.success(), "rockvox {a:?}: {}", String::from_utf8_lossy(&o.stderr));
            let files = outputs(&p.join(&out));
            assert!(!files.is_empty(), "{a:?} wrote nothing");
            match &first {
                None => first = Some(files),
                Some(f) => {
                    assert_eq!(f.keys().collect::<Vec<_>>(), files.keys().collect::<Vec<_>>(), "{args:?}: other files");
                    for (k, v) in f {
                        assert!(*v == files[k], "{args:?}: {k} differs between run 0 (1 thread) and run {run} ({threads} threads)");
                    }
                }
            }
        }
    }
}

/// Two runs given one output folder: while the first runs, the second is refused with one line
/// (exit 1) and writes nothing; the first finishes whole. After it, the folder is free again.
#[test]
fn a_second_run_into_a_busy_output_folder_is_refused() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    ok(p, &["generate", "random-pack", "--size", "40", "--porosity", "0.6", "--diameters", "uniform:8:12", "--seed", "5", "-o", "pk.tif"]);
    let args = ["sim", "perm", "pk.tif", "--axis", "x", "--tol", "1e-7", "--precision", "f32", "--json", "-o", "same"];
    let first = Command::new(env!("CARGO_BIN_EXE_rockvox")).current_dir(p).args(args).stdout(std::process::Stdio::piped()).stderr(std::process::Stdio::piped()).spawn().unwrap();
    // The lock file appears as soon as the first run has parsed its arguments.
    let t = std::time::Instant::now();
    while !p.join(".same.lock").exists() {
        assert!(t.elapsed().as_secs() < 30, "the first run took no lock");
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    // The file exists a moment before it is locked; the run itself lasts seconds.
    std::thread::sleep(std::time::Duration::from_millis(300));
    fails(p, &["sim", "perm", "pk.tif", "--axis", "x", "-o", "same"], "another rockvox run is writing this output");
    let o = first.wait_with_output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let written: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(p.join("same/permeability.json")).unwrap()).unwrap();
    assert!(j["permeability"]["axes"][0]["k_column"].is_array(), "{j}");
    assert_eq!(written["permeability"]["axes"][0]["k_column"], j["permeability"]["axes"][0]["k_column"]);
    assert!(!p.join(".same.lock").exists(), "the lock outlived its run");
    ok(p, &["sim", "perm", "pk.tif", "--axis", "x", "--tol", "1e-3", "-o", "same"]);
}

/// Runs `args` with `full/` a 64 KiB filesystem and `ro/` a read-only one, in a private mount
/// namespace (`unshare`, so no root is needed and nothing outlives the test). Returns the exit
/// code, stderr and what was left on both mounts; `None` where namespaces are not allowed.
fn on_small_mounts(dir: &Path, args: &[&str]) -> Option<(i32, String, String)> {
    std::fs::create_dir_all(dir.join("full")).unwrap();
    std::fs::create_dir_all(dir.join("ro")).unwrap();
    let script = "mount -t tmpfs -o size=64k tmpfs full && mount -t tmpfs -o ro,size=64k tmpfs ro || exit 99; \"$@\" 2>err; echo $? >rc; ls -A full ro >left";
    let st = Command::new("unshare").current_dir(dir).args(["-rm", "sh", "-c", script, "sh", env!("CARGO_BIN_EXE_rockvox")]).args(args).status().ok()?;
    if !st.success() {
        return None;
    }
    let read = |f: &str| std::fs::read_to_string(dir.join(f)).unwrap();
    Some((read("rc").trim().parse().unwrap(), read("err"), read("left")))
}

/// A full disk and a read-only folder: one clear line naming the path, exit 1, and nothing
/// partial left on either (no staging folder, temporary file or lock).
#[test]
fn full_disk_and_read_only_folders_fail_cleanly() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    ok(p, &["generate", "sphere-array", "--cell", "24", "--solid-fraction", "0.4", "-o", "sc.tif"]);
    let cases: &[(&[&str], &str, &str)] = &[
        (&["generate", "blobs", "--size", "64", "--porosity", "0.5", "-o", "full/b.tif"], "full/b.tif", "No space left"),
        (&["sim", "perm", "sc.tif", "--tol", "1e-3", "--fields", "vti", "-o", "full/perm"], "full/perm", "No space left"),
        (&["generate", "blobs", "--size", "16", "--porosity", "0.5", "-o", "ro/b.tif"], "ro/b.tif", "Read-only"),
        (&["sim", "perm", "sc.tif", "--tol", "1e-3", "-o", "ro/perm"], "ro/perm", "Read-only"),
    ];
    for (args, path, what) in cases {
        let Some((rc, err, left)) = on_small_mounts(p, args) else {
            eprintln!("skipped: this machine allows no private mount namespace (unshare -rm), so no small or read-only filesystem can be made");
            return;
        };
        assert_eq!(rc, 1, "{args:?}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
        assert!(err.contains(path) && err.contains(what), "{args:?}: {err}");
        assert!(left.lines().all(|l| l.is_empty() || l.ends_with(':')), "{args:?} left: {left}");
    }
}

/// The scene's `relperm` stage with `directions` and `subvolumes`: a curve per (slab,
/// direction) beside the stage's own, in the report (a section with the curves overlaid and
/// their points) and its JSON, and `relperm_cases.csv` with a row per case and point.
#[test]
fn scene_relperm_by_direction_and_subvolume() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    pack32(p);
    std::fs::write(
        p.join("s.toml"),
        "[input]\npath = \"pk.tif\"\nvoxel_size = \"5um\"\n[output]\nfolder = \"out\"\n[stages.relperm]\nsw = \"0.6\"\ndirections = \"+x,-x\"\nsubvolumes = 2\nmax_steps = 200\ncheck_interval = 100\nprecision = \"f32\"\n",
    )
    .unwrap();
    ok(p, &["run", "s.toml"]);
    let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(p.join("out/report.json")).unwrap()).unwrap();
    let cases = r["stages"]["relperm"]["cases"].as_array().unwrap_or_else(|| panic!("{}", r["stages"]["relperm"]));
    let names: Vec<&str> = cases.iter().map(|c| c["case"].as_str().unwrap()).collect();
    assert_eq!(names, ["z 0:16, +x", "z 0:16, −x", "z 16:32, +x", "z 16:32, −x"]);
    for c in cases {
        let q = &c["curve"]["points"][0];
        assert!(c["curve"]["reference"]["k_lattice"].as_f64().unwrap() > 0.0 && (q["s_w_start"].as_f64().unwrap() - 0.6).abs() < 0.02, "{c}");
    }
    assert!(cases[1]["curve"]["points"][0]["force_lattice"].as_f64().unwrap() < 0.0);
    let csv = std::fs::read_to_string(p.join("out/relperm_cases.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 4, "{csv}");
    assert!(csv.starts_with("case,") && csv.lines().nth(2).unwrap().starts_with("\"z 0:16, −x\","), "{csv}");
    let html = std::fs::read_to_string(p.join("out/report.html")).unwrap();
    assert!(html.contains("Relative permeability by direction and sub-volume"));
    // Without slabs, +x is the stage's own curve (not run again); bad options fail before any
    // curve runs, and leave no output.
    let scene = |dirs: &str, out: &str| format!("[input]\npath = \"pk.tif\"\nvoxel_size = \"5um\"\n[output]\nfolder = \"{out}\"\n[stages.relperm]\nsw = \"0.6\"\ndirections = \"{dirs}\"\nmax_steps = 200\ncheck_interval = 100\nprecision = \"f32\"\n");
    std::fs::write(p.join("d.toml"), scene("+x,-x", "out2")).unwrap();
    ok(p, &["run", "d.toml"]);
    let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(p.join("out2/report.json")).unwrap()).unwrap();
    let rp = &r["stages"]["relperm"];
    assert_eq!(rp["cases"][0]["curve"]["points"], rp["curve"]["points"]);
    assert_eq!(rp["cases"].as_array().unwrap().len(), 2);
    std::fs::write(p.join("bad.toml"), scene("up", "out3")).unwrap();
    fails(p, &["run", "bad.toml"], "directions");
    assert!(!p.join("out3").exists());
}

/// A flow solve that cannot fit the memory available is refused before its populations are
/// allocated: one line naming the file, the node count and the bytes, exit 1, no output. The
/// limit stands in for a small machine (`ROCKVOX_MEMORY_LIMIT`).
#[test]
fn flow_solves_too_large_for_memory_are_refused() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    pack32(p);
    for (args, what) in [
        (&["sim", "perm", "pk.tif", "-o", "out"][..], "the flow solve's populations"),
        (&["sim", "color", "pk.tif", "--sw", "0.5", "-o", "out"][..], "the colour model's populations"),
        (&["sim", "relperm", "pk.tif", "--sw", "0.5", "-o", "out"][..], "the flow solve's populations"),
    ] {
        let o = Command::new(env!("CARGO_BIN_EXE_rockvox")).current_dir(p).env("ROCKVOX_MEMORY_LIMIT", "1000000").args(args).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {err}");
        assert!(err.trim_end().lines().count() == 1 && err.contains("pk.tif") && err.contains(what) && err.contains("pore nodes") && err.contains("of memory is available"), "{args:?}: {err}");
        assert!(!p.join("out").exists(), "{args:?} left its output folder");
    }
}
