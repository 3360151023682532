//! `rockvox sim perm` under `mpirun` (feature `mpi`): the same flags on 1–4 ranks give the same
//! permeability, and the lattice is really cut (the report says among how many ranks, and the
//! halo it exchanged). Ranks beyond the cores are oversubscribed, one thread each.
#![cfg(feature = "mpi")]

use std::path::Path;
use std::process::Command;

/// `sim perm` on `ranks` MPI ranks (1: without mpirun), the report's JSON.
fn perm(dir: &Path, ranks: usize, args: &[&str]) -> serde_json::Value {
    let out = dir.join(format!("out{ranks}-{}", args.join("").replace(['/', '.', '-'], "")));
    let exe = env!("CARGO_BIN_EXE_rockvox");
    let mut cmd = if ranks == 1 {
        Command::new(exe)
    } else {
        let mut c = Command::new("mpirun");
        c.args(["-np", &ranks.to_string(), "--oversubscribe", exe]);
        c
    };
    let o = cmd
        .env("RAYON_NUM_THREADS", "1")
        // The CI machine runs as root, which OpenMPI refuses unless told.
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .args(["sim", "perm"])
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
    let cases: [Vec<&str>; 3] = [
        // A simple-cubic sphere array, driven along x and z (across the slabs).
        vec![&sc, "--axis", "all", "--tol", "1e-6"],
        // A random medium of blobs, porosity 0.4: narrow throats cross the rank boundaries.
        vec![&blobs, "--axis", "z", "--precision", "f64"],
        // A tube between walled lateral faces: z is walled when driving x, so the outer
        // slabs meet a solid ghost layer.
        vec![&tube, "--axis", "x", "--walls"],
    ];
    for args in &cases {
        let one = perm(d.path(), 1, args);
        for ranks in 2..=4 {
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
