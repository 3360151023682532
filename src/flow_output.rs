//! Presenting flow results: the permeability table in physical units for reports and the
//! terminal, and velocity/pressure fields written as VTI, HDF5 and PNG slice maps.

use crate::error::{fail, Error, Result};
use crate::lbm::forchheimer::{ForchheimerPoint, ForchheimerResult};
use crate::lbm::permeability::{Fields, PermeabilityResult};
use crate::report::{Figure, Section, Table};
use ndarray::Array3;
use rockvox_io::{Axis, Metadata, Volume, VoxelData, WriteOptions};
use std::path::Path;

const AXES: [&str; 3] = ["x", "y", "z"];

/// The voxel edge in metres, refusing anisotropic or unit-less voxels where physics needs them.
pub fn voxel_metres(meta: &Metadata) -> Result<Option<f64>> {
    let vs = meta.voxel_size;
    if !vs.is_isotropic() {
        fail!("the lattice needs cubic voxels, but the voxel size is {vs}; resample the volume first");
    }
    Ok(vs.metres().map(|m| m[0]))
}

/// The permeability section of a report.
pub fn permeability_section(r: &PermeabilityResult, voxel_m: Option<f64>) -> Section {
    let mut s = Section::new("Permeability (single-phase LBM)");
    let c = &r.config;
    s.paragraphs.push(format!(
        "D3Q19 {} τ = {:.3}{}, {} precision, body force {:.1e} (lattice), tolerance {:.0e} per {} steps ({}); domain {} × {} × {} voxels{}{}; {}; {:.0} B per fluid node.",
        c.operator.name(),
        c.operator.tau(),
        if c.auto_tau { " (chosen from the geometry)" } else { "" },
        match c.precision { crate::lbm::permeability::Precision::F32 => "f32", _ => "f64" },
        c.force.unwrap_or(f64::NAN),
        c.tol,
        c.check_interval,
        if r.axes.iter().any(|a| a.extrapolated) {
            "met by the Aitken-extrapolated limit of the Darcy velocity, from which k is taken"
        } else {
            "mean of the last ten checks"
        },
        r.shape_xyz[0],
        r.shape_xyz[1],
        r.shape_xyz[2],
        if c.mirror { ", mirrored along the flow axis" } else { "" },
        if c.walls { ", walls on the lateral faces" } else { ", periodic" },
        match r.bounce_back {
            "interpolated" => format!(
                "solid walls by interpolated bounce-back (Bouzidi, linear) on {} links, placed at the generated spheres' surfaces",
                r.axes.iter().map(|a| a.interpolated_links).max().unwrap_or(0)
            ),
            _ => "solid walls by halfway bounce-back".to_string(),
        },
        r.bytes_per_node
    ));
    let mut t = Table::new(&["axis", "k (lattice, voxel²)", "k (m²)", "k (mD)", "steps", "residual", "converged", "time (s)", "MLUPS", "max Mach", "Re", "fluid nodes"]);
    for a in &r.axes {
        t.row(vec![
            AXES[a.axis].into(),
            format!("{:.6e}", a.k.lattice),
            if voxel_m.is_some() { format!("{:.4e}", a.k.m2) } else { "—".into() },
            if voxel_m.is_some() { format!("{:.2}", a.k.millidarcy) } else { "—".into() },
            a.steps.to_string(),
            format!("{:.1e}", a.residual),
            a.converged.to_string(),
            format!("{:.2}", a.wall_time_s),
            format!("{:.1}", a.mlups),
            format!("{:.2e}", a.max_mach),
            format!("{:.2e}", a.reynolds),
            a.fluid_nodes.to_string(),
        ]);
    }
    s.tables.push(t);
    if let Some(k) = r.tensor {
        let mut t = Table::new(&["k_ij (mD)", "x", "y", "z"]);
        let f = voxel_m.map(|dx| crate::units::m2_to_md(dx * dx)).unwrap_or(1.0);
        for i in 0..3 {
            t.row(vec![AXES[i].into(), format!("{:.3}", k[i][0] * f), format!("{:.3}", k[i][1] * f), format!("{:.3}", k[i][2] * f)]);
        }
        if voxel_m.is_none() {
            t.header[0] = "k_ij (voxel²)".into();
        }
        s.tables.push(t);
    }
    let mut g = Table::new(&["quantity", "value"]);
    g.row(vec![
        format!("expected convergence error{}", r.config.fidelity.map(|f| format!(" (fidelity {f:?})")).unwrap_or_default()),
        format!("{:.0e} relative (resolution error not included: see docs/lbm.md)", r.expected_convergence_error),
    ]);
    g.row(vec!["porosity (total)".into(), format!("{:.5}", r.porosity_total)]);
    for (a, p) in r.axes.iter().zip(&r.porosity_connected) {
        g.row(vec![format!("porosity percolating along {}", AXES[a.axis]), format!("{p:.5}")]);
    }
    g.row(vec!["equivalent diameter D_e = 6(1−φ)V/S (voxels, S by face count)".into(), format!("{:.3}", r.equivalent_diameter)]);
    for (a, v) in r.axes.iter().zip(&r.k_over_de2) {
        g.row(vec![format!("k/D_e² along {}", AXES[a.axis]), format!("{v:.4e}")]);
    }
    s.tables.push(g);
    s
}

/// |u| and p maps of the middle slice normal to `axis`, each with a colour bar. |u| on a log
/// scale relative to its mean over the fluid (a linear scale shows one hot spot and nothing else);
/// the pressure with the driving body force `drive` = (axis, force density) added back as its
/// equivalent pressure drop, p − F·x, so the map shows the drop a pressure-driven experiment
/// would (p alone, in a body-force run, holds only the local deviations). Grey: solid and pore
/// space outside the flow.
pub fn field_figures(f: &Fields, axis: Axis, drive: Option<(usize, f64)>) -> Result<Vec<(String, Vec<u8>)>> {
    use crate::plots::field_map::{field_map_png, Scale};
    let (nz, ny, nx) = f.pressure.dim();
    let mid = match axis {
        Axis::X => nx / 2,
        Axis::Y => ny / 2,
        Axis::Z => nz / 2,
    };
    // (w, h) and the voxel of each slice pixel, row-major with row 0 at the top.
    let (w, h) = match axis {
        Axis::Z => (nx, ny),
        Axis::Y => (nx, nz),
        Axis::X => (ny, nz),
    };
    let at = |u: usize, v: usize| -> (usize, usize, usize) {
        match axis {
            Axis::Z => (mid, v, u),
            Axis::Y => (v, mid, u),
            Axis::X => (v, u, mid),
        }
    };
    let fluid = |z: usize, y: usize, x: usize| f.pressure[[z, y, x]].is_finite();
    let speed = |z: usize, y: usize, x: usize| {
        let u = f.velocity[[z, y, x]];
        ((u[0] * u[0] + u[1] * u[1] + u[2] * u[2]) as f64).sqrt()
    };
    let (mut sum, mut n) = (0.0, 0usize);
    for ((z, y, x), p) in f.pressure.indexed_iter() {
        if p.is_finite() {
            sum += speed(z, y, x);
            n += 1;
        }
    }
    let mean = if n > 0 && sum > 0.0 { sum / n as f64 } else { 1.0 };
    let mut u_map = Vec::with_capacity(w * h);
    let mut p_map = Vec::with_capacity(w * h);
    for v in 0..h {
        for u in 0..w {
            let (z, y, x) = at(u, v);
            if !fluid(z, y, x) {
                u_map.push(f64::NAN);
                p_map.push(f64::NAN);
                continue;
            }
            u_map.push(speed(z, y, x) / mean);
            let pos = [x as f64, y as f64, z as f64];
            let drop = drive.map(|(a, force)| -force * (pos[a] - [nx, ny, nz][a] as f64 / 2.0)).unwrap_or(0.0);
            p_map.push(f.pressure[[z, y, x]] as f64 + drop);
        }
    }
    let slice = format!("{:?} = {mid}", axis).to_lowercase();
    let p_label = if drive.is_some() { "p − F·x (lattice units; the body force as its pressure drop)" } else { "p − p̄ (lattice units)" };
    Ok(vec![
        (format!("velocity_magnitude_{:?}{mid}.png", axis).to_lowercase(), field_map_png(&u_map, w, h, &format!("|u| / mean |u|, slice {slice}"), "|u| relative to its mean over the fluid", Scale::Log)),
        (format!("pressure_{:?}{mid}.png", axis).to_lowercase(), field_map_png(&p_map, w, h, &format!("pressure, slice {slice}"), p_label, Scale::Linear)),
    ])
}

/// Write fields to `dir` in the formats asked (`vti`, `h5`, `png`).
pub fn write_fields(dir: &Path, f: &Fields, meta: &Metadata, formats: &[String], drive: Option<(usize, f64)>, report: Option<&mut Section>) -> Result<Vec<String>> {
    let mut written = Vec::new();
    let mut m = meta.clone();
    m.legend = None;
    let comp = |c: usize| -> Array3<f32> { f.velocity.mapv(|u| u[c]) };
    for fmt in formats {
        match fmt.as_str() {
            "vti" | "h5" => {
                for (name, arr) in [("ux", comp(0)), ("uy", comp(1)), ("uz", comp(2)), ("pressure", f.pressure.clone())] {
                    let file = format!("{name}.{fmt}");
                    let mut v = Volume::new(VoxelData::F32(arr), m.clone());
                    v.record(format!("lbm field {name} (lattice units)"));
                    rockvox_io::write_volume(&dir.join(&file), &v, &WriteOptions { dataset: Some(name.into()), ..Default::default() })?;
                    written.push(file);
                }
            }
            "png" => {}
            o => fail!("field format '{o}': use vti, h5 or png"),
        }
    }
    if formats.iter().any(|f| f == "png") || report.is_some() {
        let figs = field_figures(f, Axis::Z, drive)?;
        let mut sec = report;
        for (name, png) in figs {
            if formats.iter().any(|f| f == "png") {
                rockvox_io::atomic::write_bytes(&dir.join(&name), &png)?;
                written.push(name.clone());
            }
            if let Some(s) = sec.as_deref_mut() {
                s.figures.push(Figure::Png { caption: name.trim_end_matches(".png").replace('_', " "), png });
            }
        }
    }
    Ok(written)
}

/// A velocity field on the voxel grid, read from files: `[z][y][x]` vectors (x y z) and the pore
/// mask they live in.
pub struct VelocityField {
    pub velocity: Array3<[f32; 3]>,
    /// From the pressure volume where it is there (NaN in solid, as `sim perm --fields h5` writes
    /// it); otherwise where |u| > 0.
    pub pore: Array3<bool>,
}

/// Read a velocity field written by `rockvox sim perm --fields h5`, or by another solver:
/// - a folder holding `ux`, `uy`, `uz` (and optionally `pressure`) as `.h5` (dataset of the same
///   name) or `.tif` volumes of f32 samples; or
/// - one HDF5 file holding datasets `ux`, `uy`, `uz` (and optionally `pressure`).
pub fn read_velocity_field(path: &Path) -> Result<VelocityField> {
    use rockvox_io::{read_volume, ReadOptions};
    let single = path.is_file() && path.extension().is_some_and(|e| e == "h5" || e == "hdf5");
    if !single && !path.is_dir() {
        fail!("{}: not a folder or an HDF5 file; give the folder `rockvox sim perm --fields h5` wrote (ux.h5, uy.h5, uz.h5), or one .h5 file with datasets ux, uy, uz", path.display());
    }
    let component = |name: &str| -> Result<Option<Array3<f32>>> {
        let read = |p: &Path, dataset: Option<String>| -> Result<Array3<f32>> {
            let v = read_volume(p, &ReadOptions { dataset, ..Default::default() })?;
            match v.data {
                VoxelData::F32(a) => Ok(a),
                _ => fail!("{}: {name} must hold f32 samples (velocity in any consistent unit)", p.display()),
            }
        };
        if single {
            let has = rockvox_io::hdf5_file::dataset_names(path)?.iter().any(|d| d == name);
            return if has { read(path, Some(name.into())).map(Some) } else { Ok(None) };
        }
        for ext in ["h5", "tif", "tiff"] {
            let p = path.join(format!("{name}.{ext}"));
            if p.exists() {
                return read(&p, (ext == "h5").then(|| name.to_string())).map(Some);
            }
        }
        Ok(None)
    };
    let get = |n: &str| component(n)?.ok_or_else(|| Error::Invalid(format!("{}: no {n} ({}); write the field with `rockvox sim perm --fields h5`", path.display(), if single { "dataset" } else { "file .h5 or .tif" })));
    let (ux, uy, uz) = (get("ux")?, get("uy")?, get("uz")?);
    if ux.dim() != uy.dim() || ux.dim() != uz.dim() {
        fail!("{}: ux {:?}, uy {:?} and uz {:?} differ in shape", path.display(), ux.dim(), uy.dim(), uz.dim());
    }
    let velocity = ndarray::Zip::from(&ux).and(&uy).and(&uz).map_collect(|&a, &b, &c| [a, b, c]);
    if velocity.iter().any(|u| u.iter().any(|c| !c.is_finite())) {
        fail!("{}: the velocity holds NaN or infinite values; solid voxels must hold 0", path.display());
    }
    let pore = match component("pressure")? {
        Some(p) if p.dim() == ux.dim() => p.mapv(|v| v.is_finite()),
        _ => velocity.mapv(|v| v != [0.0; 3]),
    };
    Ok(VelocityField { velocity, pore })
}

/// The velocity-statistics figures: PDFs of |u| and of each component, the transit-time PDF with
/// its fitted tail, and |u| on the middle z slice (log scale).
pub fn velocity_figures(st: &crate::analysis::velocity::VelocityStats, velocity: ndarray::ArrayView3<[f32; 3]>, pore: ndarray::ArrayView3<bool>) -> Vec<(&'static str, Vec<u8>)> {
    use crate::analysis::velocity::Pdf;
    use crate::plots::field_map::{field_map_png, Scale};
    let series = |p: &Pdf, log: bool| -> Vec<(f64, f64)> {
        p.centres().into_iter().zip(&p.density).filter(|(_, &d)| !log || d > 0.0).map(|(x, &d)| if log { (x.log10(), d.log10()) } else { (x, d) }).collect()
    };
    let comps: Vec<(&str, Vec<(f64, f64)>)> = ["u_x", "u_y", "u_z"].iter().zip(&st.components).map(|(n, p)| (*n, series(p, false))).collect();
    let mut transit = vec![("φ(t*)", series(&st.transit, true))];
    if let Some(t) = &st.transit_tail {
        // The fitted tail drawn through the histogram's density at t_min.
        let pts = &transit[0].1;
        let lt = t.t_min.log10();
        if let Some(&(_, d0)) = pts.iter().min_by(|a, b| (a.0 - lt).abs().total_cmp(&(b.0 - lt).abs())) {
            let xmax = pts.iter().map(|p| p.0).fold(lt, f64::max);
            transit.push(("fitted tail t*^−α", vec![(lt, d0), (xmax, d0 - t.alpha * (xmax - lt))]));
        }
    }
    let (nz, ny, nx) = velocity.dim();
    let z = nz / 2;
    let vals: Vec<f64> = (0..ny)
        .rev()
        .flat_map(|y| (0..nx).map(move |x| (x, y)))
        .map(|(x, y)| if pore[[z, y, x]] { let v = velocity[[z, y, x]]; ((v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) as f64).sqrt() } else { f64::NAN })
        .collect();
    vec![
        ("speed_pdf.png", crate::plots::lines_png(&[("|u|/⟨|u|⟩", series(&st.speed, false))], "Pore-velocity magnitude", "|u| / ⟨|u|⟩", "probability density")),
        ("components_pdf.png", crate::plots::lines_png(&comps, "Velocity components", "u_i / ⟨|u|⟩", "probability density")),
        ("transit_pdf.png", crate::plots::lines_png(&transit, "Transit time t* = ⟨|u|⟩/|u| per voxel", "log10 t*", "log10 probability density")),
        ("speed_slice.png", field_map_png(&vals, nx, ny, &format!("|u| on slice z = {z}"), "|u| (field units)", Scale::Log)),
    ]
}

/// One row per Forchheimer run.
pub fn forchheimer_csv(points: &[ForchheimerPoint], de: f64, voxel_m: Option<f64>) -> String {
    let mut s = String::from("target_re,re,tau,force_lattice,darcy_velocity_lattice,k_app_voxel2,k_app_m2,k_app_over_de2,k_ratio,non_darcy_e,inertial_exponent,max_mach,density_variation,steps,converged,fitted,seconds\n");
    for p in points {
        let m2 = voxel_m.map(|d| (p.k_apparent * d * d).to_string()).unwrap_or_default();
        s += &format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
            p.target_reynolds, p.reynolds, p.tau, p.force, p.darcy_velocity, p.k_apparent, m2, p.k_apparent / (de * de), p.k_ratio, p.non_darcy,
            p.inertial_exponent.map(|e| e.to_string()).unwrap_or_default(), p.max_mach, p.density_variation, p.steps, p.converged, p.fitted, p.wall_time_s
        );
    }
    s
}

/// The seed's three plots (Figs. 3.11–3.13): k_app/D_e² and E against Re, and the fit in its own axes.
pub fn forchheimer_figures(r: &ForchheimerResult) -> Vec<(&'static str, Vec<u8>)> {
    let lre = |p: &ForchheimerPoint| p.reynolds.log10();
    let kd: Vec<(f64, f64)> = r.points.iter().map(|p| (lre(p), p.k_apparent_over_de2)).collect();
    let e: Vec<(f64, f64)> = r.points.iter().filter(|p| p.non_darcy.is_finite()).map(|p| (lre(p), p.non_darcy)).collect();
    // The fit in its own axes: F/(μv) against ρ|v|/μ, points and line.
    let de = r.equivalent_diameter;
    let pts: Vec<(f64, f64)> = r.points.iter().filter(|p| p.fitted).map(|p| (p.reynolds / de, 1.0 / p.k_apparent)).collect();
    let mut series = vec![("runs", pts.clone())];
    let line: Vec<(f64, f64)>;
    if let Some(f) = &r.fit {
        let xmax = pts.iter().map(|p| p.0).fold(0.0, f64::max);
        line = (0..=20).map(|i| xmax * i as f64 / 20.0).map(|x| (x, 1.0 / f.k + f.beta * x)).collect();
        series.push(("1/k + βρ|v|/μ", line));
    }
    vec![
        ("k_app_re.png", crate::plots::lines_png(&[("k_app / D_e²", kd)], "Apparent permeability against Reynolds number", "log10 Re (D_e, superficial velocity)", "k_app / D_e²")),
        ("non_darcy_re.png", crate::plots::lines_png(&[("E", e)], "Non-Darcy share E = βρv|v|/(−∇p)", "log10 Re (D_e, superficial velocity)", "E")),
        ("forchheimer_fit.png", crate::plots::lines_png(&series, "Forchheimer fit", "ρ|v|/μ (1/voxel)", "F/(μv) = 1/k_app (1/voxel²)")),
    ]
}

