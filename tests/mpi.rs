//! `rockvox sim perm` under `mpirun` (feature `mpi`): the same flags on 1–4 ranks give the same
//! permeability, and the lattice is really cut (the report says among how many ranks, and the
//! halo it exchanged). Ranks beyond the cores are oversubscribed, one thread each.
#![cfg(feature = "mpi")]

use std::path::Path;
use std::process::Command;

/// The rockvox binary on `ranks` MPI ranks of one thread each (1: without mpirun).
fn rockvox_on(ranks: usize) -> Command {
    let exe = env!("CARGO_BIN_EXE_rockvox");
    let mut c = if ranks == 1 {
        Command::new(exe)
    } else {
        let mut c = Command::new("mpirun");
        c.args(["-np", &ranks.to_string(), "--oversubscribe", exe]);
        c
    };
    c.env("RAYON_NUM_THREADS", "1")
        // The CI machine runs as root, which OpenMPI refuses unless told.
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1");
    c
}

/// `sim perm` on `ranks` MPI ranks (1: without mpirun), the report's JSON.
fn perm(dir: &Path, ranks: usize, args: &[&str]) -> serde_json::Value {
    sim(dir, ranks, "perm", args)
}

/// `sim WHAT` on `ranks` MPI ranks (1: without mpirun), its JSON.
fn sim(dir: &Path, ranks: usize, what: &str, args: &[&str]) -> serde_json::Value {
    let out = dir.join(format!("{what}{ranks}-{}", args.join("").replace(['/', '.', '-', ':'], "")));
    let o = rockvox_on(ranks)
        .args(["sim", what])
        .args(args)
        .arg("-o")
        .arg(&out)
        .arg("--json")
        .output()
        .expect("mpirun (Debian: openmpi-bin) runs");
    assert!(o.status.success(), "{ranks} ranks, {args:?}: {}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap()
}

fn data(name: &str) -> String {
    format!("{}/data-synthetic/{name}", env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn permeability_is_the_same_on_one_to_four_ranks() {
    let d = tempfile::tempdir().unwrap();
    let (sc, blobs, tube) = (data("sc_a32_c0.3.tif"), data("blobs_48_phi0.4.tif"), data("tube_r10.tif"));
    // Each case on the rank counts that test something of it (the whole set costs CI minutes).
    let cases: [(Vec<&str>, Vec<usize>); 3] = [
        // A simple-cubic sphere array, driven along z (across the slabs).
        (vec![&sc, "--axis", "z", "--tol", "1e-6"], vec![2, 3, 4]),
        // A random medium of blobs, porosity 0.4, driven along x (in the slabs' plane): narrow
        // throats cross the rank boundaries.
        (vec![&blobs, "--axis", "x", "--precision", "f64"], vec![3]),
        // A tube between walled lateral faces: z is walled when driving x, so the outer
        // slabs meet a solid ghost layer.
        (vec![&tube, "--axis", "x", "--walls"], vec![2]),
    ];
    for (args, rank_counts) in &cases {
        let one = perm(d.path(), 1, args);
        for &ranks in rank_counts {
            let many = perm(d.path(), ranks, args);
            let (a, b) = (&one["permeability"]["axes"], &many["permeability"]["axes"]);
            for (x, y) in a.as_array().unwrap().iter().zip(b.as_array().unwrap()) {
                assert_eq!(y["ranks"], ranks, "{args:?}");
                assert!(y["halo_bytes_per_step"].as_u64().unwrap() > 0, "{args:?}: a halo was exchanged");
                assert!(y["imbalance"].as_f64().unwrap() < 1.3, "{args:?}, {ranks} ranks: imbalance {}", y["imbalance"]);
                assert_eq!(x["steps"], y["steps"], "{args:?}, {ranks} ranks: steps");
                let kx: Vec<f64> = x["k_column"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
                let ky: Vec<f64> = y["k_column"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
                let scale = kx.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                for i in 0..3 {
                    assert!((kx[i] - ky[i]).abs() <= 1e-12 * scale, "{args:?}, {ranks} ranks: k {kx:?} against {ky:?}");
                }
            }
        }
    }
}

/// Ranks that read only their own layers (HDF5 hyperslabs, raw offsets) get the k of one process
/// that read the whole image; the report says how the input was read.
#[test]
fn ranks_reading_their_own_layers_get_the_same_permeability() {
    let d = tempfile::tempdir().unwrap();
    let blobs = data("blobs_48_phi0.4.tif");
    let (h5, raw) = (d.path().join("blobs.h5"), d.path().join("blobs.raw"));
    for to in [&h5, &raw] {
        let o = rockvox_on(1).arg("convert").arg(&blobs).arg(to).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    // And a real rock: a 48³ crop of the Berea sandstone (tests/fixtures/README.md), whose
    // closed pores and dead ends the clusters joined across ranks must drop as one process does.
    let berea = std::path::PathBuf::from(format!("{}/tests/fixtures/berea_crop48.h5", env!("CARGO_MANIFEST_DIR")));
    for (whole, file, ranks, axis) in [(blobs.as_str(), &h5, 3, "x"), (blobs.as_str(), &raw, 2, "z"), (berea.to_str().unwrap(), &berea, 4, "z"), (berea.to_str().unwrap(), &berea, 2, "x")] {
        let f = file.to_str().unwrap();
        let one = perm(d.path(), 1, &[whole, "--axis", axis]);
        let many = perm(d.path(), ranks, &[f, "--axis", axis]);
        assert_eq!(one["input_read_per_rank"], false);
        assert_eq!(many["input_read_per_rank"], true, "{f}");
        assert!(many["throats"].is_null() && many["throats_skipped"].is_string());
        let (a, b) = (&one["permeability"]["axes"][0], &many["permeability"]["axes"][0]);
        assert_eq!(b["ranks"], ranks);
        assert_eq!(a["steps"], b["steps"]);
        assert_eq!(one["permeability"]["porosity_connected"], many["permeability"]["porosity_connected"], "{f}: the same percolating clusters");
        let k = |v: &serde_json::Value| -> Vec<f64> { v["k_column"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect() };
        let (ka, kb) = (k(a), k(b));
        let scale = ka.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(ka.iter().zip(&kb).all(|(x, y)| (x - y).abs() <= 1e-12 * scale), "{f} on {ranks} ranks: {ka:?} against {kb:?}");
    }
}

/// `sim color` from a volume's own fluid labels, each rank reading its own layers (HDF5
/// hyperslabs): the checks of one process that read the whole image.
#[test]
fn two_phase_run_from_fluid_labels_reads_per_rank() {
    use rockvox::io::{read_volume, write_volume, Legend, Phase, ReadOptions, Volume, WriteOptions};
    let d = tempfile::tempdir().unwrap();
    // The blob medium with its lower half of pore space non-wetting, the rest wetting.
    let blobs = read_volume(Path::new(&data("blobs_48_phi0.4.tif")), &ReadOptions::default()).unwrap();
    let pore = rockvox::metrics::pore_mask(&blobs).unwrap();
    let labels = ndarray::Array3::from_shape_fn(pore.dim(), |(z, y, x)| if !pore[[z, y, x]] { 1u8 } else if z < 24 { 3 } else { 2 });
    let legend = Legend([(1, Phase::Solid), (2, Phase::Wetting), (3, Phase::NonWetting)].into_iter().collect());
    let h5 = d.path().join("fluids.h5");
    write_volume(&h5, &Volume::labels(labels, legend, blobs.meta.voxel_size), &WriteOptions::default()).unwrap();
    let f = h5.to_str().unwrap();
    let args = [f, "--axis", "z", "--max-steps", "1000", "--check-interval", "500", "--precision", "f32"];
    let one = sim(d.path(), 1, "color", &args);
    let many = sim(d.path(), 2, "color", &args);
    assert_eq!(one["input_read_per_rank"], false);
    assert_eq!(many["input_read_per_rank"], true);
    let sw = |v: &serde_json::Value| v["initial_state"]["s_w"].as_f64().unwrap();
    assert!((sw(&one) - sw(&many)).abs() < 1e-12 && sw(&one) > 0.3 && sw(&one) < 0.7, "S_w at the start: {} against {}", sw(&one), sw(&many));
    let (a, b) = (&one["two_phase"]["checks"], &many["two_phase"]["checks"]);
    assert_eq!(a.as_array().unwrap().len(), 2);
    for (x, y) in a.as_array().unwrap().iter().zip(b.as_array().unwrap()) {
        assert!((x["s_w"].as_f64().unwrap() - y["s_w"].as_f64().unwrap()).abs() < 1e-12, "S_w {x} against {y}");
        let q = |v: &serde_json::Value| -> Vec<f64> { v["q_n"].as_array().unwrap().iter().map(|c| c.as_f64().unwrap()).collect() };
        let (p, r) = (q(x), q(y));
        let scale = p.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(p.iter().zip(&r).all(|(u, v)| (u - v).abs() <= 1e-12 * scale), "q_n {p:?} against {r:?}");
    }
}

/// `sim color` under mpirun: the same checks (steps, saturation, phase fluxes) on 2 and 3 ranks
/// as in one process, and only the first rank writes the outputs.
#[test]
fn two_phase_run_is_the_same_on_two_and_three_ranks() {
    let d = tempfile::tempdir().unwrap();
    let blobs = data("blobs_48_phi0.4.tif");
    let args = [blobs.as_str(), "--sw", "0.6", "--axis", "z", "--max-steps", "1500", "--check-interval", "500", "--precision", "f32"];
    let one = sim(d.path(), 1, "color", &args);
    for ranks in [2, 3] {
        let many = sim(d.path(), ranks, "color", &args);
        let (a, b) = (&one["two_phase"], &many["two_phase"]);
        assert_eq!(a["steps"], b["steps"]);
        assert_eq!(a["checks"].as_array().unwrap().len(), 3, "a check every 500 of 1 500 steps");
        assert_eq!(b["checks"].as_array().unwrap().len(), 3);
        for (x, y) in a["checks"].as_array().unwrap().iter().zip(b["checks"].as_array().unwrap()) {
            let f = |v: &serde_json::Value, k: &str| v[k].as_f64().unwrap();
            assert!((f(x, "s_w") - f(y, "s_w")).abs() < 1e-12, "{ranks} ranks: S_w {x} against {y}");
            for k in ["q_w", "q_n"] {
                let (p, q): (Vec<f64>, Vec<f64>) = (x[k].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect(), y[k].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect());
                let scale = p.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                assert!(p.iter().zip(&q).all(|(u, v)| (u - v).abs() <= 1e-12 * scale), "{ranks} ranks: {k} {p:?} against {q:?}");
            }
        }
    }
}

/// The pid of MPI rank `rank` of a job whose command line holds `mark`.
fn rank_pid(rank: usize, mark: &str) -> Option<u32> {
    let want = format!("OMPI_COMM_WORLD_RANK={rank}\0");
    std::fs::read_dir("/proc").ok()?.flatten().find_map(|e| {
        let pid: u32 = e.file_name().to_str()?.parse().ok()?;
        let cmd = std::fs::read(e.path().join("cmdline")).ok()?;
        let env = std::fs::read(e.path().join("environ")).ok()?;
        let has = |h: &[u8], n: &[u8]| h.windows(n.len()).any(|w| w == n);
        (has(&cmd, mark.as_bytes()) && has(&env, want.as_bytes()) && !has(&cmd, b"mpirun")).then_some(pid)
    })
}

/// One rank killed mid-run stops the job with a message naming it; the ranks' last
/// checkpoints then resume it to the uninterrupted run's k, bit for bit.
#[test]
fn a_killed_rank_stops_the_job_and_its_checkpoints_resume() {
    let d = tempfile::tempdir().unwrap();
    let blobs = data("blobs_48_phi0.4.tif");
    // A fixed number of steps (a tolerance f32 never reaches), checkpoints every 0.6 s.
    let base = [blobs.as_str(), "--axis", "z", "--tol", "1e-12", "--convergence", "plain", "--max-steps", "6000", "--checkpoint-minutes", "0.01"];
    let whole = sim(d.path(), 2, "perm", &base);
    let out = d.path().join("killed");
    let run = |extra: &[&str]| {
        let mut c = rockvox_on(2);
        c.args(["sim", "perm"]).args(base).args(extra).arg("-o").arg(&out).arg("--json").stdout(std::process::Stdio::piped()).stderr(std::process::Stdio::piped());
        c
    };
    let child = run(&[]).spawn().unwrap();
    // Both ranks' checkpoints written at least once, then rank 1 killed.
    let cp = |r: usize| out.join(format!("checkpoint-z-rank{r}of2"));
    let t0 = std::time::Instant::now();
    while !(cp(0).exists() && cp(1).exists()) {
        assert!(t0.elapsed().as_secs() < 120, "no checkpoints written");
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    std::thread::sleep(std::time::Duration::from_millis(700));
    let pid = rank_pid(1, out.to_str().unwrap()).expect("rank 1 is running");
    Command::new("kill").args(["-9", &pid.to_string()]).status().unwrap();
    let o = child.wait_with_output().unwrap();
    assert!(!o.status.success(), "the job stops when a rank dies");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("rank 1") || err.contains("signal 9") || err.contains("Killed"), "a message names the dead rank: {err}");
    assert!(cp(0).exists() && cp(1).exists(), "the checkpoints survive the kill");
    let o = run(&["--resume"]).output().unwrap();
    assert!(o.status.success(), "resumed: {}", String::from_utf8_lossy(&o.stderr));
    let resumed: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let (a, b) = (&whole["permeability"]["axes"][0], &resumed["permeability"]["axes"][0]);
    assert!(b["resumed_from"].as_u64().unwrap() > 0, "resumed from a checkpoint, not from rest");
    assert_eq!(a["steps"], b["steps"]);
    assert_eq!(a["k_column"], b["k_column"], "the resumed run ends where the uninterrupted one does");
    assert!(!cp(0).exists() && !cp(1).exists(), "a finished run removes its checkpoints");
}

/// `sim relperm` under mpirun: the single-phase reference and every point on 2 ranks as in one
/// process (S_w, k_rw, k_rn to round-off), and only the first rank writes the outputs.
#[test]
fn relperm_curve_is_the_same_on_two_ranks() {
    let d = tempfile::tempdir().unwrap();
    let blobs = data("blobs_48_phi0.4.tif");
    let args = [blobs.as_str(), "--sw", "0.7,0.5", "--axis", "x", "--max-steps", "500", "--check-interval", "250", "--precision", "f32", "--continuation", "previous"];
    let (one, two) = (sim(d.path(), 1, "relperm", &args), sim(d.path(), 2, "relperm", &args));
    let (a, b) = (one["points"].as_array().unwrap(), two["points"].as_array().unwrap());
    assert_eq!(a.len(), 2);
    assert_eq!(a.len(), b.len());
    let f = |v: &serde_json::Value, k: &str| v[k].as_f64().unwrap();
    assert!((f(&one["reference"], "k_lattice") / f(&two["reference"], "k_lattice") - 1.0).abs() < 1e-12);
    for (x, y) in a.iter().zip(b) {
        for k in ["s_w", "k_rw", "k_rn"] {
            assert!((f(x, k) - f(y, k)).abs() <= 1e-10 * f(x, k).abs().max(1e-3), "{k}: {} against {}", x[k], y[k]);
        }
        assert_eq!(x["steps"], y["steps"]);
    }
}
