//! Presenting flow results: the permeability table in physical units for reports and the
//! terminal, and velocity/pressure fields written as VTI, HDF5 and PNG slice maps.

use crate::lbm::permeability::{Fields, PermeabilityResult};
use crate::report::{Figure, Section, Table};
use anyhow::{bail, Result};
use ndarray::Array3;
use rockvox_io::{Axis, Metadata, Volume, VoxelData, WriteOptions};
use std::path::Path;

const AXES: [&str; 3] = ["x", "y", "z"];

/// The voxel edge in metres, refusing anisotropic or unit-less voxels where physics needs them.
pub fn voxel_metres(meta: &Metadata) -> Result<Option<f64>> {
    let vs = meta.voxel_size;
    if !vs.is_isotropic() {
        bail!("the lattice needs cubic voxels, but the voxel size is {vs}; resample the volume first");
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
        let f = voxel_m.map(|dx| dx * dx / crate::units::DARCY_M2 * 1e3).unwrap_or(1.0);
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
            o => bail!("field format '{o}': use vti, h5 or png"),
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
