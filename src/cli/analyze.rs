//! `rockvox analyze porosity|thickness|psd|fit|skeleton|structure|rev`, and the local thickness the pore-size commands share.

use super::*;

pub(super) fn analyze_fit(model: rockvox::analysis::fits::Model, a: &FitArgs) -> Result<()> {
    use rockvox::analysis::fits::{fit_relperm, read_points};
    let text = std::fs::read_to_string(&a.points).with_context(|| format!("reading {}", a.points.display()))?;
    let pts = read_points(&text).with_context(|| a.points.display().to_string())?;
    let mut fixed: Vec<(String, f64)> = Vec::new();
    for f in &a.fix {
        let (k, v) = f.split_once('=').ok_or_else(|| anyhow!("--fix {f}: write NAME=VALUE, e.g. s_wir=0.2"))?;
        let v: f64 = v.trim().parse().map_err(|_| anyhow!("--fix {f}: '{v}' is not a number"))?;
        fixed.push((k.trim().to_string(), v));
    }
    let fixed_ref: Vec<(&str, f64)> = fixed.iter().map(|(k, v)| (k.as_str(), *v)).collect();
    let fit = fit_relperm(model, &pts, &fixed_ref).with_context(|| a.points.display().to_string())?;
    if let Some(p) = &a.plot {
        // The fitted curves over the mobile range [S_wir, 1 − S_orw].
        let name = format!("{model:?}");
        let png = rockvox::plots::relperm_png(&pts.iter().map(|p| (p.s_w, p.k_rw, p.k_rn)).collect::<Vec<_>>(), &[(name.as_str(), fit.sampled(200))], &format!("{model:?} fit"));
        rockvox::io::atomic::write_bytes(p, &png)?;
    }
    if a.json {
        let params: serde_json::Map<String, serde_json::Value> = fit.names.iter().enumerate().map(|(i, n)| (n.to_string(), serde_json::json!({ "value": fit.fit.params[i], "std_error": fit.fit.std_errors[i], "fixed": fit.fit.fixed[i] }))).collect();
        println!("{}", serde_json::to_string_pretty(&serde_json::json!({ "model": model, "params": params, "rms_residual": fit.fit.rms_residual, "points": pts.len(), "iterations": fit.fit.iterations, "converged": fit.fit.converged }))?);
    } else {
        println!("{model:?} fit of {} points: rms residual {:.3e}{}", pts.len(), fit.fit.rms_residual, if fit.fit.converged { "" } else { " (NOT converged)" });
        println!("| parameter | value | ± 1σ |\n|---|---|---|");
        for (i, n) in fit.names.iter().enumerate() {
            let e = if fit.fit.fixed[i] { "fixed".to_string() } else { format!("{:.4}", fit.fit.std_errors[i]) };
            println!("| {n} | {:.4} | {e} |", fit.fit.params[i]);
        }
    }
    Ok(())
}

pub(super) fn analyze_skeleton(file: &Path, read: &ReadArgs, out: &Path, json: bool) -> Result<()> {
    let vol = read.read(file)?;
    let (_, unit) = rockvox::analysis::spacing_um(&vol);
    let net = rockvox::progress::step("skeleton and network", || rockvox::on_volume::skeleton(&vol)).with_context(|| file.display().to_string())?;
    let files = rockvox::io::atomic::OutputDir::create(out)?;
    let mut sk = Volume::labels(net.skeleton.mapv(|v| if v { 0u8 } else { 1u8 }), rockvox::io::Legend::default(), vol.meta.voxel_size);
    sk.meta.provenance = vol.meta.provenance.clone();
    sk.record("skeleton of the pore space (label 0), Lee-Kashyap-Chu thinning".to_string());
    rockvox::io::write_volume(&files.path("skeleton.tif"), &sk, &WriteOptions::default())?;
    files.write("bodies.csv", net.bodies_csv().as_bytes())?;
    files.write("throats.csv", net.throats_csv().as_bytes())?;
    files.write("network.json", serde_json::to_string_pretty(&net.report)?.as_bytes())?;
    let r = &net.report;
    files.write("body_sizes.png", &rockvox::plots::bars_png(&rockvox::plots::centres_of_upper_edges(&r.body_radius_um), &r.body_number_fraction, "Pore-body radius (maximal inscribed sphere)", &format!("radius ({unit})"), "fraction of bodies"))?;
    files.write("throat_sizes.png", &rockvox::plots::bars_png(&rockvox::plots::centres_of_upper_edges(&r.throat_radius_um), &r.throat_number_fraction, "Throat radius (narrowest along the branch)", &format!("radius ({unit})"), "fraction of throats"))?;
    let (zc, zf, over) = r.coordination_fractions();
    let zcap = over.map(|c| format!(" (last bar: {c} or more)")).unwrap_or_default();
    files.write("coordination.png", &rockvox::plots::bars_png(&zc, &zf, "Coordination number", &format!("throats per body{zcap}"), "fraction of bodies"))?;
    let pore = rockvox::metrics::pore_mask(&vol)?;
    files.write("skeleton_overlay.png", &net.overlay_png(&pore, 3))?;
    files.commit()?;
    if json {
        println!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        println!("{} bodies, {} throats (+{} to faces), mean coordination {:.2}; mean body radius {:.2} {unit}, mean throat radius {:.2} {unit}; written to {}", r.bodies, r.throats, r.boundary_throats, r.mean_coordination, r.mean_body_radius_um, r.mean_throat_radius_um, out.display());
    }
    Ok(())
}

pub(super) fn analyze_structure(file: &Path, read: &ReadArgs, max_lag: Option<usize>, out: Option<&Path>, json: bool) -> Result<()> {
    let vol = read.read(file)?;
    let (_, unit) = rockvox::analysis::spacing_um(&vol);
    let st = rockvox::progress::step("structure metrics", || rockvox::on_volume::structure(&vol, max_lag)).with_context(|| file.display().to_string())?;
    if let Some(o) = out {
        let files = rockvox::io::atomic::OutputDir::create(o)?;
        files.write("structure.json", serde_json::to_string_pretty(&st)?.as_bytes())?;
        let mut csv = String::from("lag_voxels,s2_x,s2_y,s2_z,s2_mean\n");
        for (i, &l) in st.two_point_lag_voxels.iter().enumerate() {
            csv += &format!("{l},{},{},{},{}\n", st.two_point[0][i], st.two_point[1][i], st.two_point[2][i], st.two_point_mean[i]);
        }
        files.write("two_point.csv", csv.as_bytes())?;
        let mut csv = String::from("axis,slice,porosity\n");
        for (a, name) in ["x", "y", "z"].iter().enumerate() {
            for (i, v) in st.profile[a].iter().enumerate() {
                csv += &format!("{name},{i},{v}\n");
            }
        }
        files.write("profile.csv", csv.as_bytes())?;
        files.write("two_point.png", &rockvox::plots::lines_png(&st.two_point_series(), "Two-point correlation of the pore phase", &format!("lag ({unit})"), "S₂"))?;
        files.write("profile.png", &rockvox::plots::lines_png(&st.profile_series(), "Porosity profiles", &format!("position ({unit})"), "slice porosity"))?;
        files.commit()?;
    }
    if json {
        println!("{}", serde_json::to_string_pretty(&st)?);
    } else {
        println!("porosity {:.5}; S (Crofton) {:.4e} {unit}² (faces {:.4e}); S_V {:.5} 1/{unit}; D_e {:.3} {unit}; M {:.4e} {unit}; Euler χ {} ({:.3e} per {unit}³)", st.porosity, st.surface_um2, st.surface_face_count_um2, st.specific_surface_per_um, st.equivalent_diameter_um, st.mean_curvature_integral_um, st.euler, st.euler_density_per_um3);
    }
    Ok(())
}

pub(super) fn analyze_rev(a: &RevArgs, srev_first: bool) -> Result<()> {
    use rockvox::analysis::rev::{rev_study, RevOptions};
    let vol = a.read.read(&a.file)?;
    let (sp, unit) = rockvox::analysis::spacing_um(&vol);
    let (field, quantity) = match &a.field {
        None => (rockvox::metrics::pore_mask(&vol).with_context(|| a.file.display().to_string())?.mapv(|p| p as u8 as f32), "porosity".to_string()),
        Some(f) => {
            let fv = read_volume(f, &ReadOptions { dataset: a.field_dataset.clone(), ..Default::default() })?;
            if fv.shape() != vol.shape() {
                bail!("{}: the field is {:?} (z, y, x) but {} is {:?}; they must match", f.display(), fv.shape(), a.file.display(), vol.shape());
            }
            let arr = match fv.data {
                rockvox::io::VoxelData::F32(x) => x,
                rockvox::io::VoxelData::U16(x) => x.mapv(|v| v as f32),
                rockvox::io::VoxelData::U8(x) => x.mapv(|v| v as f32),
            };
            if let Some(((z, y, x), v)) = arr.indexed_iter().find(|(_, v)| !v.is_finite()) {
                bail!("{}: non-finite value {v} at voxel (x={x}, y={y}, z={z})", f.display());
            }
            (arr, format!("mean of {}", f.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default()))
        }
    };
    let o = RevOptions { diameters: a.diameters.clone(), window: if a.cube { rockvox::morphology::rev::Window::Cube } else { rockvox::morphology::rev::Window::Sphere }, per_axis: a.per_axis, threshold: a.threshold };
    let st = rockvox::progress::step("REV / sREV", || rev_study(field.view(), &o, sp[0])).map_err(|e| anyhow!("--diameters/--per-axis/--threshold: {e}"))?;
    if let Some(out) = &a.output {
        let files = rockvox::io::atomic::OutputDir::create(out)?;
        files.write("rev.csv", st.csv().as_bytes())?;
        files.write("rev.json", serde_json::to_string_pretty(&st)?.as_bytes())?;
        files.write("rev.png", &st.plot(&quantity, unit == "µm").0)?;
        files.commit()?;
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&st)?);
        return Ok(());
    }
    if srev_first {
        println!("| diameter ({unit}) | mean | std | std/mean | windows |\n|---|---|---|---|---|");
        for p in &st.srev {
            println!("| {:.1} | {:.5} | {:.5} | {:.4} | {} |", p.diameter_um, p.mean, p.std, if p.mean != 0.0 { p.std / p.mean.abs() } else { 0.0 }, p.windows);
        }
        match st.srev_diameter_um {
            Some(d) => println!("sREV: {d:.1} {unit} (std/mean < {})", st.threshold),
            None => println!("sREV not reached: std/mean stays ≥ {} up to the largest window; a larger sample is needed", st.threshold),
        }
    } else {
        println!("| diameter ({unit}) | {quantity} (centred window) |\n|---|---|");
        for p in &st.rev {
            println!("| {:.1} | {:.5} |", p.diameter_um, p.mean);
        }
    }
    Ok(())
}

/// Read a label volume and compute its local thickness (the shared part of `analyze thickness|psd`).
pub(super) fn thickness_of(
    file: &Path,
    read: &ReadArgs,
    exact: bool,
) -> Result<(Volume, ndarray::Array3<bool>, ndarray::Array3<f32>, rockvox::morphology::thickness::Radii)> {
    let vol = read.read(file)?;
    let pore = rockvox::metrics::pore_mask(&vol).with_context(|| file.display().to_string())?;
    let d2 = rockvox::analysis::pore_size::solid_distance2(&pore);
    let radii = if exact { rockvox::morphology::thickness::Radii::Exact } else { rockvox::morphology::thickness::Radii::Integer };
    let lt = rockvox::progress::step("local thickness", || rockvox::analysis::pore_size::thickness(&pore, &d2, radii));
    Ok((vol, pore, lt, radii))
}

/// `rockvox analyze porosity`.
#[derive(Args)]
pub(super) struct PorosityArgs {
    pub(super) file: PathBuf,
    #[command(flatten)]
    pub(super) read: ReadArgs,
    #[arg(long)]
    pub(super) json: bool,
}

pub(super) fn porosity(a: PorosityArgs) -> Result<()> {
    let PorosityArgs { file, read, json } = a;
    let vol = read.read(&file)?;
    let p = rockvox::on_volume::porosity(&vol).with_context(|| file.display().to_string())?;
    if json {
        println!("{}", serde_json::to_string_pretty(&p)?);
    } else {
        println!("total porosity      {:.5}", p.total);
        println!("connected x, y, z   {:.5}, {:.5}, {:.5}", p.connected[0], p.connected[1], p.connected[2]);
        println!("face-connected      {:.5}", p.face_connected);
        println!("pore clusters       {}", p.clusters);
    }
    Ok(())
}

/// `rockvox analyze thickness`.
#[derive(Args)]
pub(super) struct ThicknessArgs {
    pub(super) file: PathBuf,
    #[command(flatten)]
    pub(super) read: ReadArgs,
    /// Sub-voxel radii instead of whole voxels.
    #[arg(long)]
    pub(super) exact: bool,
    /// Output volume (f32 radii in voxels).
    #[arg(short, long)]
    pub(super) output: PathBuf,
}

pub(super) fn thickness(a: ThicknessArgs) -> Result<()> {
    let ThicknessArgs { file, read, exact, output } = a;
    let (vol, _, lt, _) = thickness_of(&file, &read, exact)?;
    let mut meta = vol.meta.clone();
    meta.legend = None;
    meta.provenance.operations.push(format!("local thickness ({} radii, voxels)", if exact { "exact" } else { "integer" }));
    rockvox::io::write_volume(&output, &Volume::new(rockvox::io::VoxelData::F32(lt), meta), &WriteOptions::default())?;
    println!("wrote {}", output.display());
    Ok(())
}

/// `rockvox analyze psd`.
#[derive(Args)]
pub(super) struct PsdArgs {
    pub(super) file: PathBuf,
    #[command(flatten)]
    pub(super) read: ReadArgs,
    /// Local thickness radii: `exact` (sub-voxel, bins of half a voxel) or `integer` (one
    /// bin per radius).
    #[arg(long, value_enum, default_value = "exact")]
    pub(super) radii: RadiiArg,
    /// CSV output (radius, fraction).
    #[arg(short, long)]
    pub(super) output: Option<PathBuf>,
    /// PNG of the pore-size histogram.
    #[arg(long)]
    pub(super) plot: Option<PathBuf>,
    #[arg(long)]
    pub(super) json: bool,
}

pub(super) fn psd(a: PsdArgs) -> Result<()> {
    let PsdArgs { file, read, radii, output, plot, json } = a;
    let (vol, pore, lt, radii) = thickness_of(&file, &read, radii == RadiiArg::Exact)?;
    let um = vol.meta.voxel_size.in_unit(rockvox::io::LengthUnit::Um).map(|v| v.x);
    let psd = rockvox::analysis::pore_size::pore_size_distribution(&lt, &pore, um, radii);
    if let Some(o) = &output {
        rockvox::io::atomic::write_bytes(o, psd.csv().as_bytes())?;
    }
    if let Some(p) = &plot {
        rockvox::io::atomic::write_bytes(p, &psd.bars_png(um))?;
    }
    if json {
        println!("{}", serde_json::to_string_pretty(&psd)?);
    } else {
        println!("mean radius {:.2} voxels, median {:.2} voxels{}", psd.mean_radius_voxels, psd.median_radius_voxels, um.map(|u| format!(" ({:.2} µm mean)", psd.mean_radius_voxels * u)).unwrap_or_default());
    }
    Ok(())
}
