//! The stages a scene can run, in dependency order. Each parses its own parameters (unknown keys
//! are errors), reads what it needs from the [`Context`] and adds a section to the report.

use crate::error::{fail, Error, Result, Within};
use super::Context;
use crate::generate::synthetic_ct::{synthetic_ct, CtParams};
use crate::report::{Figure, Report, Section, Table};
use rockvox_io::{Axis, Colormap, SampleType, Volume, WriteOptions};
use serde::Deserialize;

/// A stage: its name in scene files, what it does, and how it runs.
pub struct StageDef {
    pub name: &'static str,
    pub about: &'static str,
    pub run: fn(&mut Context, &toml::Value, &mut Report) -> Result<()>,
}

/// All stages, in the order they run.
pub const STAGES: &[StageDef] = &[
    StageDef { name: "segment", about: "segment a gray input into labels (runs first)", run: segment_stage },
    StageDef { name: "porosity", about: "total, connected and per-phase porosity", run: porosity },
    StageDef { name: "synthetic-ct", about: "a CT-like gray image of the labels (blur, noise, artefacts)", run: synthetic_ct_stage },
    StageDef { name: "histogram", about: "gray-level or label histogram", run: histogram },
    StageDef { name: "pore-size", about: "pore-size distribution from local thickness", run: pore_size },
    StageDef { name: "drainage", about: "drainage and imbibition (invasion sequences or radius sweep): S_w against P_c", run: drainage },
    StageDef { name: "imbibition", about: "imbibition as an invasion sequence, with trapping: S_w against P_c, residual", run: imbibition },
    StageDef { name: "cycle", about: "primary drainage, imbibition, secondary drainage: hysteresis, S_wi, S_nr", run: cycle },
    StageDef { name: "structure", about: "Minkowski functionals, Crofton specific surface, D_e, two-point correlation, porosity profiles", run: structure },
    StageDef { name: "skeleton", about: "medial axis and pore network: bodies, throats, coordination", run: skeleton },
    StageDef { name: "permeability", about: "single-phase LBM permeability (axis or full tensor)", run: permeability },
    StageDef { name: "forchheimer", about: "non-Darcy flow: single-phase runs at rising Re, β and k_app/D_e² against Re", run: forchheimer },
    StageDef { name: "velocity", about: "pore-velocity and transit-time statistics of the permeability stage's flow field", run: velocity },
    StageDef { name: "fines", about: "Monte Carlo fines migration in the permeability stage's flow field: λ against particle diameter", run: fines },
    StageDef { name: "pack", about: "the DEM pack of a proppant input: stress against closure, porosity, coordination, K, the grain stress sREV; its files in pack/", run: pack },
    StageDef { name: "conductivity", about: "fracture conductivity (md-ft) of a proppant input at each of its stresses", run: conductivity },
    StageDef { name: "two-phase", about: "one two-phase colour-gradient LBM run from a morphological state at a target S_w", run: two_phase },
    StageDef { name: "relperm", about: "steady-state relative permeability: one two-phase point per target S_w, k_rw, k_rn, P_c, Corey fit", run: relperm },
    StageDef { name: "rev", about: "REV and sREV of the porosity, or of the permeability from the flow field", run: rev },
    StageDef { name: "slices", about: "PNG pictures of middle slices", run: slices },
    StageDef { name: "export", about: "write the volume (and gray image) to files", run: export },
];

fn params<T: for<'de> Deserialize<'de>>(v: &toml::Value) -> Result<T> {
    v.clone().try_into::<T>().within(|| "parameters".into())
}

/// The opening section: what the input is.
pub(super) fn input_section(ctx: &Context, report: &mut Report) {
    let v = &ctx.volume;
    let [nz, ny, nx] = v.shape();
    let mut s = Section::new("Input");
    let mut t = Table::new(&["property", "value"]);
    t.row(vec!["shape (x × y × z)".into(), format!("{nx} × {ny} × {nz}")]);
    t.row(vec!["sample type".into(), v.data.sample_type().to_string()]);
    t.row(vec!["voxel size".into(), v.meta.voxel_size.to_string()]);
    t.row(vec!["source".into(), v.meta.provenance.source.clone().unwrap_or_default()]);
    for op in &v.meta.provenance.operations {
        t.row(vec!["operation".into(), op.clone()]);
    }
    if let Some(i) = &ctx.generated {
        if let Some(p) = i.analytic_porosity {
            t.row(vec!["porosity of the generated geometry (continuum)".into(), format!("{p:.5}")]);
        }
        if let Some(n) = i.spheres {
            t.row(vec!["spheres".into(), n.to_string()]);
        }
    }
    s.tables.push(t);
    report.sections.push(s);
    report.json.insert(
        "input".into(),
        serde_json::json!({
            "shape_xyz": [nx, ny, nz],
            "sample_type": v.data.sample_type(),
            "metadata": v.meta,
            "generated": ctx.generated,
        }),
    );
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct NoParams {}

fn porosity(ctx: &mut Context, p: &toml::Value, report: &mut Report) -> Result<()> {
    let _: NoParams = params(p)?;
    ctx.components()?;
    let comps = ctx.components.as_ref().unwrap();
    let r = crate::metrics::porosity(&ctx.volume, comps)?;
    let mut s = Section::new("Porosity");
    let mut t = Table::new(&["quantity", "value"]);
    t.row(vec!["total porosity".into(), format!("{:.5}", r.total)]);
    for (i, ax) in ["x", "y", "z"].iter().enumerate() {
        t.row(vec![format!("connected porosity, spanning along {ax} (6-connected)"), format!("{:.5}", r.connected[i])]);
    }
    t.row(vec!["porosity connected to any face".into(), format!("{:.5}", r.face_connected)]);
    t.row(vec!["pore clusters (6-connected)".into(), r.clusters.to_string()]);
    s.tables.push(t);
    let mut f = Table::new(&["label", "phase", "volume fraction"]);
    for (l, name, frac) in &r.phase_fractions {
        f.row(vec![l.to_string(), name.clone(), format!("{frac:.5}")]);
    }
    s.tables.push(f);
    report.sections.push(s);
    report.json.insert("porosity".into(), serde_json::to_value(&r)?);
    Ok(())
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CtStage {
    #[serde(default = "d_snr")]
    snr: f64,
    #[serde(default = "d_blur")]
    blur: f64,
    #[serde(default)]
    rings: f64,
    #[serde(default)]
    beam_hardening: f64,
    #[serde(default)]
    seed: u64,
}
fn d_snr() -> f64 {
    10.0
}
fn d_blur() -> f64 {
    0.8
}

fn synthetic_ct_stage(ctx: &mut Context, p: &toml::Value, report: &mut Report) -> Result<()> {
    let c: CtStage = params(p)?;
    let labels = ctx.volume.label_data()?;
    let cp = CtParams { blur_sigma: c.blur, snr: c.snr, ring_amplitude: c.rings, beam_hardening: c.beam_hardening, seed: c.seed, output: SampleType::U16, ..Default::default() };
    let g = synthetic_ct(labels, &cp)?;
    let mut s = Section::new("Synthetic CT image");
    s.paragraphs.push(format!(
        "Gray levels per phase {:?}, partial-volume blur σ = {} voxels, SNR = {}, ring amplitude {}, beam hardening {} (u16).",
        cp.levels, c.blur, c.snr, c.rings, c.beam_hardening
    ));
    report.sections.push(s);
    report.json.insert("synthetic-ct".into(), serde_json::json!({"snr": c.snr, "blur_sigma_voxels": c.blur, "rings": c.rings, "beam_hardening": c.beam_hardening, "seed": c.seed}));
    ctx.gray = Some(g);
    Ok(())
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct HistStage {
    /// "input" or "ct".
    #[serde(default = "d_of")]
    of: String,
    #[serde(default = "d_bins")]
    bins: usize,
}
fn d_of() -> String {
    "input".into()
}
fn d_bins() -> usize {
    128
}

fn histogram(ctx: &mut Context, p: &toml::Value, report: &mut Report) -> Result<()> {
    let h: HistStage = params(p)?;
    let data = match h.of.as_str() {
        "input" => &ctx.volume.data,
        "ct" => ctx.gray.as_ref().ok_or_else(|| Error::Invalid("of = \"ct\" needs the synthetic-ct stage in the scene".to_string()))?,
        o => return Err(Error::Invalid(format!("of = \"{o}\": use \"input\" or \"ct\""))),
    };
    let hist = crate::metrics::histogram(data, h.bins);
    let (centres, counts): (Vec<f64>, Vec<u64>) = if let rockvox_io::VoxelData::U8(_) = data {
        // Labels: only the values present.
        hist.centres().into_iter().zip(hist.counts.iter().copied()).filter(|(_, n)| *n > 0).unzip()
    } else {
        (hist.centres(), hist.counts.clone())
    };
    let mut s = Section::new(format!("Histogram ({})", h.of));
    s.figures.push(Figure::Svg {
        caption: format!("Histogram of the {} volume, {} bins", h.of, hist.counts.len()),
        svg: crate::plots::histogram_svg(&centres, &counts, "gray-level histogram", "gray value", false),
    });
    report.sections.push(s);
    report.json.insert("histogram".into(), serde_json::to_value(&hist)?);
    Ok(())
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SliceStage {
    #[serde(default = "d_axes")]
    axes: Vec<String>,
}
fn d_axes() -> Vec<String> {
    vec!["z".into()]
}

fn slices(ctx: &mut Context, p: &toml::Value, report: &mut Report) -> Result<()> {
    let sp: SliceStage = params(p)?;
    let mut s = Section::new("Slices");
    let mut files = Vec::new();
    for a in &sp.axes {
        let axis: Axis = a.parse().map_err(Error::from)?;
        let [nz, ny, nx] = ctx.volume.shape();
        let mid = match axis { Axis::X => nx / 2, Axis::Y => ny / 2, Axis::Z => nz / 2 };
        let mut pics = vec![("labels", &ctx.volume, Colormap::Gray)];
        let gray_vol;
        if let Some(g) = &ctx.gray {
            gray_vol = Volume::new(g.clone(), rockvox_io::Metadata { voxel_size: ctx.volume.meta.voxel_size, ..Default::default() });
            pics.push(("ct", &gray_vol, Colormap::Gray));
        }
        for (what, vol, cmap) in pics {
            let img = rockvox_io::png_slice::render_slice(vol, axis, mid, cmap)?;
            let png = rockvox_io::png_slice::png_bytes(&img);
            let name = format!("slice_{what}_{a}{mid}.png");
            rockvox_io::atomic::write_bytes(&ctx.out.join(&name), &png)?;
            files.push(name.clone());
            s.figures.push(Figure::Png { caption: format!("{what}, {a} = {mid}"), png });
        }
    }
    report.sections.push(s);
    report.json.insert("slices".into(), serde_json::json!({ "files": files }));
    Ok(())
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ExportStage {
    files: Vec<String>,
    #[serde(default)]
    ct_files: Vec<String>,
}

fn export(ctx: &mut Context, p: &toml::Value, report: &mut Report) -> Result<()> {
    let e: ExportStage = params(p)?;
    let mut s = Section::new("Files");
    let mut t = Table::new(&["file", "content"]);
    for f in &e.files {
        check_plain_name(f)?;
        rockvox_io::write_volume(&ctx.out.join(f), &ctx.volume, &WriteOptions::default())?;
        t.row(vec![f.clone(), "volume".into()]);
    }
    if !e.ct_files.is_empty() {
        let g = ctx.gray.clone().ok_or_else(|| Error::Invalid("ct_files needs the synthetic-ct stage".to_string()))?;
        let mut meta = ctx.volume.meta.clone();
        meta.legend = None;
        meta.provenance.operations.push("synthetic-ct".into());
        let gv = Volume::new(g, meta);
        for f in &e.ct_files {
            check_plain_name(f)?;
            rockvox_io::write_volume(&ctx.out.join(f), &gv, &WriteOptions::default())?;
            t.row(vec![f.clone(), "synthetic CT".into()]);
        }
    }
    s.tables.push(t);
    report.sections.push(s);
    report.json.insert("export".into(), serde_json::json!({ "files": e.files, "ct_files": e.ct_files }));
    Ok(())
}

/// Exported files go inside the output folder, never elsewhere.
fn check_plain_name(f: &str) -> Result<()> {
    let p = std::path::Path::new(f);
    if p.components().count() != 1 || p.is_absolute() {
        return Err(Error::Invalid(format!("export file '{f}' must be a plain file name inside the output folder")));
    }
    Ok(())
}

fn permeability(ctx: &mut Context, p: &toml::Value, report: &mut Report) -> Result<()> {
    use crate::lbm::permeability::{permeability_tensor_with_walls, PermOptions};
    let o: PermOptions = params(p)?;
    let axes = o.axes()?;
    let cfg = o.config()?;
    let surface = ctx.generated.as_ref().and_then(|g| g.surface.as_ref());
    let walls = match surface {
        Some(s) if o.interpolated(true)? => Some(s.walls()?),
        Some(_) => None,
        None => o.interpolated(false).map(|_| None)?,
    };
    let union = walls.as_ref().map(|w| w.union());
    let voxel_m = crate::flow_output::voxel_metres(&ctx.volume.meta)?;
    let meta = ctx.volume.meta.clone();
    let out = ctx.out.clone();
    let mask = ctx.pore_mask()?;
    let (res, fields) = permeability_tensor_with_walls(mask, union.as_ref().map(|u| u as &dyn crate::lbm::geometry::WallDistance), &axes, voxel_m, &cfg, true)?;
    if let (Some(f), Some(last)) = (&fields, res.axes.last()) {
        let a = last.axis;
        ctx.flow = Some(super::FlowField { axis: a, velocity: f.velocity.clone(), k_md: last.k.millidarcy, k_lattice: last.k.lattice });
    }
    let mut s = crate::flow_output::permeability_section(&res, voxel_m);
    let throats = match (&fields, res.axes.last()) {
        (Some(f), Some(last)) => {
            let a = last.axis;
            let periodic = if res.config.walls { let mut p = [false; 3]; p[a] = true; p } else { [true; 3] };
            let (pore, _, lt) = ctx.pore_distance_thickness(rockvox_morphology::thickness::Radii::Integer)?;
            let flux = pore.iter().zip(f.velocity.iter()).enumerate().filter(|(_, (&p, _))| p).map(|(i, (_, v))| (i, v[a]));
            let t = crate::analysis::resolution::throat_indicator(pore.view(), periodic, Some(lt), flux);
            s.paragraphs.push(format!(
                "Resolution indicator: half the flux passes pores under {} voxels wide (local thickness), half the viscous resistance lies in pores under {}; under {} voxels lie {:.1} % of the flux and {:.1} % of the resistance; {:.1} % of the flux passes voxels that touch another pore voxel only along an edge.{}",
                t.median_width, t.median_resistance_width, crate::analysis::resolution::NARROW_VOXELS, 100.0 * t.narrow_fraction, 100.0 * t.narrow_resistance_fraction, 100.0 * t.edge_contact_fraction, t.warning.as_ref().map(|w| format!(" Warning: {w}.")).unwrap_or_default()
            ));
            Some(t)
        }
        _ => None,
    };
    let mut files = Vec::new();
    if let Some(f) = &fields {
        let drive = res.axes.last().zip(res.config.force).map(|(a, force)| (a.axis, force));
        files = crate::flow_output::write_fields(&out, f, &meta, &o.fields, drive, Some(&mut s))?;
    }
    report.sections.push(s);
    report.json.insert("permeability".into(), serde_json::json!({ "result": res, "throats": throats, "field_files": files }));
    Ok(())
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct TwoPhaseStage {
    /// Target wetting saturation of the initial state; omitted: the volume's fluid labels (2
    /// wetting, 3 non-wetting).
    sw: Option<f64>,
    /// How `sw` makes its state: "sequence" (the invasion sequence of the last drainage,
    /// imbibition or cycle stage; the default when there is one), "invasion" (drainage from the
    /// axis's inlet face) or "opening" (integer radii, coarse).
    init: Option<String>,
    #[serde(default = "d_angle")]
    contact_angle: f64,
    /// Mixed wettability: angles drawn uniformly from "MIN:MAX" degrees instead of `contact_angle`.
    contact_angle_range: Option<String>,
    /// Mixed wettability from measured angles: a CSV of x, y, z, theta_deg (voxels of this
    /// volume), e.g. `analyze contact-angle`'s contact_points.csv; relative to the scene file.
    contact_angle_points: Option<std::path::PathBuf>,
    /// Mixed wettability from a map: a volume of this grid with an angle per voxel (degrees;
    /// above 180 means none); relative to the scene file.
    contact_angle_map: Option<std::path::PathBuf>,
    /// "grain" (default) or "voxel": the unit that takes one angle.
    #[serde(default = "d_grain")]
    wettability_per: crate::lbm::two_phase::WettabilityUnit,
    /// Seed of the mixed-wettability draw.
    #[serde(default = "d_seed1")]
    seed: u64,
    #[serde(default = "d_one")]
    viscosity_ratio: f64,
    #[serde(default = "d_force")]
    force: f64,
    #[serde(default = "d_axis")]
    axis: String,
    alpha: Option<f64>,
    beta: Option<f64>,
    tau_w: Option<f64>,
    max_steps: Option<u64>,
    check_interval: Option<u64>,
    tol: Option<f64>,
    precision: Option<crate::lbm::permeability::Precision>,
    /// Momentum collision: "mrt" (default) or "trt".
    #[serde(default)]
    collision: crate::lbm::color_gradient::Relaxation,
    #[serde(default)]
    fields: Vec<String>,
}
fn d_angle() -> f64 {
    45.0
}
fn d_grain() -> crate::lbm::two_phase::WettabilityUnit {
    crate::lbm::two_phase::WettabilityUnit::Grain
}
fn d_seed1() -> u64 {
    1
}
/// A stage's mixed wettability, its points file and map (`files`) relative to the scene file.
fn stage_wettability(ctx: &Context, range: Option<&str>, files: [Option<&std::path::Path>; 2], per: crate::lbm::two_phase::WettabilityUnit, seed: u64, stage: &str) -> Result<Option<crate::lbm::two_phase::MixedWettability>> {
    let [points, map] = files.map(|f| f.map(|p| if p.is_absolute() { p.to_path_buf() } else { ctx.base.join(p) }));
    let input = crate::analysis::two_phase::WettabilityInput { range, points: points.as_deref(), map: map.as_deref() };
    crate::analysis::two_phase::mixed_wettability(input, per, seed).within(|| stage.into())
}
fn d_one() -> f64 {
    1.0
}
fn d_force() -> f64 {
    1e-5
}
fn d_axis() -> String {
    "x".into()
}

fn two_phase(ctx: &mut Context, p: &toml::Value, report: &mut Report) -> Result<()> {
    use crate::analysis::two_phase::{initial_state, phase_slice_png, write_two_phase};
    use crate::lbm::two_phase::{simulate, TwoPhaseConfig};
    let o: TwoPhaseStage = params(p)?;
    let a = crate::units::parse_axis(&o.axis).within(|| "two-phase".into())?;
    let d = TwoPhaseConfig::default();
    let mut force = [0.0; 3];
    force[a] = o.force;
    let cfg = TwoPhaseConfig {
        alpha: o.alpha.unwrap_or(d.alpha),
        beta: o.beta.unwrap_or(d.beta),
        tau_w: o.tau_w.unwrap_or(d.tau_w),
        viscosity_ratio: o.viscosity_ratio,
        contact_angle_deg: o.contact_angle,
        mixed: stage_wettability(ctx, o.contact_angle_range.as_deref(), [o.contact_angle_points.as_deref(), o.contact_angle_map.as_deref()], o.wettability_per, o.seed, "two-phase")?,
        force,
        max_steps: o.max_steps.unwrap_or(d.max_steps),
        check_interval: o.check_interval.unwrap_or(d.check_interval),
        tol: o.tol.unwrap_or(d.tol),
        precision: o.precision.unwrap_or(d.precision),
        relaxation: o.collision,
        ..d
    };
    let init = match o.sw {
        None => {
            ctx.pore_mask()?;
            crate::analysis::two_phase::labelled_state(&ctx.volume, ctx.pore_mask.as_ref().unwrap())?
        }
        Some(sw) => {
            let kind = o.init.clone().unwrap_or_else(|| if ctx.invasion.is_some() { "sequence".into() } else { "invasion".into() });
            match kind.as_str() {
                "sequence" => {
                    let Some((what, seq)) = &ctx.invasion else { fail!("two-phase: init = \"sequence\" needs an earlier drainage, imbibition or cycle stage") };
                    crate::analysis::two_phase::state_from_sequence(seq, sw, what)
                }
                k => {
                    let method = match k {
                        "invasion" => crate::analysis::two_phase::InitMethod::drainage(rockvox_morphology::drainage::Face::min_of_axis(a), false),
                        "opening" => crate::analysis::two_phase::InitMethod::Opening,
                        v => fail!("two-phase: init '{v}': use sequence, invasion or opening"),
                    };
                    ctx.solid_distance2()?;
                    initial_state(&ctx.volume, ctx.pore_mask.as_ref().unwrap(), Some(sw), &method, ctx.solid_distance2.as_ref())?
                }
            }
        }
    };
    let pore = ctx.pore_mask.as_ref().unwrap();
    let r = crate::progress::step("two-phase flow", || simulate(pore.view(), init.nonwetting.view(), &cfg, |_| {})).within(|| "two-phase".into())?;
    let out = ctx.out.join("two-phase");
    std::fs::create_dir_all(&out).map_err(|e| Error::file(&out, e))?;
    let files = write_two_phase(&out, &r, &ctx.volume.meta, &o.fields, serde_json::json!({ "initial_state": init }))?;
    let last = r.checks.last().expect("a check");
    let mut s = Section::new("Two-phase flow (colour-gradient LBM)");
    s.paragraphs.push(format!(
        "Initial state: {}. D3Q19 {} momentum with two D3Q7 mass lattices (McClure et al. 2014); α = {}, σ = {:.4} (lattice), β = {}, M = μ_n/μ_w = {}, θ = {:.1}° through the wetting fluid (φ_s = {:.3}), body force {:.1e} along {}; {} precision. {} steps in {:.1} s ({:.1} MLUPS, {:.0} B per pore node){}.",
        init.method,
        cfg.params().relaxation.name(),
        cfg.alpha,
        r.sigma,
        cfg.beta,
        cfg.viscosity_ratio,
        r.calibrated_angle_deg,
        r.phi_s,
        o.force,
        o.axis,
        if cfg.precision == crate::lbm::permeability::Precision::F32 { "f32" } else { "f64" },
        r.steps,
        r.seconds,
        r.mlups,
        r.bytes_per_node,
        if r.steady { ", steady" } else { "; not steady at the step limit: the numbers below are of the last check, not of a steady state" }
    ));
    let mut t = Table::new(&["quantity", "value (lattice units)"]);
    t.row(vec!["S_w".into(), format!("{:.4} (start {:.4})", last.s_w, init.s_w)]);
    t.row(vec![format!("superficial velocity, wetting ({})", o.axis), format!("{:.4e}", last.q_w[a])]);
    t.row(vec![format!("superficial velocity, non-wetting ({})", o.axis), format!("{:.4e}", last.q_n[a])]);
    t.row(vec!["P_c = p_n − p_w (bulk)".into(), format!("{:.4e}", last.p_c)]);
    t.row(vec!["capillary number μ_n u_t/σ".into(), format!("{:.3e}", last.ca)]);
    t.row(vec!["max |u|".into(), format!("{:.3e}", last.max_u)]);
    s.tables.push(t);
    let series = |f: &dyn Fn(&crate::lbm::two_phase::Check) -> f64| r.checks.iter().map(|c| (c.step as f64, f(c))).collect::<Vec<_>>();
    s.figures.push(Figure::Svg {
        caption: "each phase's superficial velocity along the force, per check".into(),
        svg: crate::plots::lines_svg(&[("wetting", series(&|c| c.q_w[a])), ("non-wetting", series(&|c| c.q_n[a]))], "phase fluxes", "step", "superficial velocity (lattice)"),
    });
    if let Some((mid, png)) = phase_slice_png(&r, &ctx.volume.meta)? {
        s.figures.push(Figure::Png { caption: format!("phases at z = {mid} (grey solid, blue wetting, red non-wetting)"), png });
    }
    report.sections.push(s);
    report.json.insert("two_phase".into(), serde_json::json!({ "result": r, "initial_state": init, "files": files }));
    Ok(())
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct StructureStage {
    /// Largest two-point correlation lag, voxels (default a quarter of the smallest side).
    max_lag: Option<usize>,
}

fn structure(ctx: &mut Context, p: &toml::Value, report: &mut Report) -> Result<()> {
    let o: StructureStage = params(p)?;
    let (sp, unit) = crate::analysis::spacing_um(&ctx.volume);
    let pore = ctx.pore_mask()?;
    let (nz, ny, nx) = pore.dim();
    let lag = o.max_lag.unwrap_or((nx.min(ny).min(nz) / 4).max(1));
    let st = crate::analysis::structure::structure(pore, sp, lag);
    let mut s = Section::new("Structure: Minkowski functionals, specific surface, two-point correlation");
    s.paragraphs.push("Surface area by Crofton's formula on 13 lattice directions (the face count, shown for comparison, overestimates curved interfaces by about 1.5×); integral of mean curvature by Crofton over slices; Euler characteristic of the pore space (26-connected) as V − E + F − C of its voxel complex; D_e = 6(1 − φ)V/S.".into());
    let mut t = Table::new(&["quantity", "value"]);
    t.row(vec!["porosity".into(), format!("{:.5}", st.porosity)]);
    t.row(vec![format!("interface area, Crofton ({unit}²)"), format!("{:.4e}", st.surface_um2)]);
    t.row(vec![format!("interface area, face count ({unit}²)"), format!("{:.4e}", st.surface_face_count_um2)]);
    t.row(vec![format!("specific surface S_V (1/{unit})"), format!("{:.5}", st.specific_surface_per_um)]);
    t.row(vec![format!("equivalent diameter D_e ({unit})"), format!("{:.3}", st.equivalent_diameter_um)]);
    t.row(vec![format!("integral of mean curvature ({unit})"), format!("{:.4e}", st.mean_curvature_integral_um)]);
    t.row(vec!["Euler characteristic χ".into(), st.euler.to_string()]);
    s.tables.push(t);
    s.figures.push(Figure::Svg { caption: "two-point correlation S₂ of the pore phase along each axis".into(), svg: crate::plots::lines_svg(&st.two_point_series(), "two-point correlation", &format!("lag ({unit})"), "S₂") });
    s.figures.push(Figure::Svg { caption: "porosity of each slice along x, y and z".into(), svg: crate::plots::lines_svg(&st.profile_series(), "porosity profiles", &format!("position ({unit})"), "porosity") });
    report.sections.push(s);
    report.json.insert("structure".into(), serde_json::to_value(&st)?);
    Ok(())
}

fn skeleton(ctx: &mut Context, p: &toml::Value, report: &mut Report) -> Result<()> {
    let _: NoParams = params(p)?;
    let (sp, unit) = crate::analysis::spacing_um(&ctx.volume);
    ctx.solid_distance2()?;
    let pore = ctx.pore_mask.as_ref().unwrap();
    let dist = ctx.solid_distance2.as_ref().unwrap().mapv(f32::sqrt);
    let sk = rockvox_morphology::skeleton::skeletonize(pore.view());
    let net = crate::analysis::network::from_skeleton(sk, &dist, sp[0]);
    let r = &net.report;
    let mut s = Section::new("Medial axis and pore network");
    s.paragraphs.push(format!(
        "Skeleton by topology-preserving thinning (Lee, Kashyap & Chu 1994); junctions (≥ 3 skeleton neighbours) clustered into pore bodies, whose radius is the maximal inscribed sphere there; throats are the branches between bodies, with the narrowest radius along each. {} bodies, {} throats between bodies and {} to the faces, {} dead ends; mean coordination {:.2}.",
        r.bodies, r.throats, r.boundary_throats, r.dead_ends, r.mean_coordination
    ));
    let (zc, zf, over) = r.coordination_fractions();
    let zcap = over.map(|c| format!(" (last bar: {c} or more)")).unwrap_or_default();
    s.figures.push(Figure::Svg { caption: "pore-body radius (number-weighted)".into(), svg: crate::plots::bars_svg(&crate::plots::centres_of_upper_edges(&r.body_radius_um), &r.body_number_fraction, "pore-body radius", &format!("radius ({unit})"), "fraction of bodies") });
    s.figures.push(Figure::Svg { caption: "throat radius (number-weighted)".into(), svg: crate::plots::bars_svg(&crate::plots::centres_of_upper_edges(&r.throat_radius_um), &r.throat_number_fraction, "throat radius", &format!("radius ({unit})"), "fraction of throats") });
    s.figures.push(Figure::Svg { caption: format!("coordination number{zcap}"), svg: crate::plots::bars_svg(&zc, &zf, "coordination number", &format!("throats per body{zcap}"), "fraction of bodies") });
    s.figures.push(Figure::Png { caption: "middle z-slice (pore light), skeleton of ±3 slices in red, pore bodies in blue".into(), png: net.overlay_png(pore, 3) });
    report.sections.push(s);
    report.json.insert("skeleton".into(), serde_json::to_value(r)?);
    Ok(())
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RevStage {
    /// "porosity" (default) and/or "permeability" (from the permeability stage's flow field).
    #[serde(default = "d_rev_fields")]
    fields: Vec<String>,
    #[serde(default)]
    diameters: Vec<usize>,
    #[serde(default)]
    cube: bool,
    #[serde(default = "d_per_axis")]
    per_axis: usize,
    #[serde(default = "d_threshold")]
    threshold: f64,
}
fn d_rev_fields() -> Vec<String> {
    vec!["porosity".into()]
}
fn d_per_axis() -> usize {
    6
}
fn d_threshold() -> f64 {
    0.03
}

fn rev(ctx: &mut Context, p: &toml::Value, report: &mut Report) -> Result<()> {
    let o: RevStage = params(p)?;
    for f in &o.fields {
        rev_of(ctx, &o, f, report)?;
    }
    Ok(())
}

fn rev_of(ctx: &mut Context, o: &RevStage, field_name: &str, report: &mut Report) -> Result<()> {
    use crate::analysis::rev::{rev_study, RevOptions};
    let (sp, unit) = crate::analysis::spacing_um(&ctx.volume);
    let (field, quantity, scale) = match field_name {
        "porosity" => (ndarray::CowArray::from(ctx.pore_mask()?.mapv(|p| p as u8 as f32)), "porosity".to_string(), 1.0),
        "permeability" => {
            let f = ctx.flow.as_ref().ok_or_else(|| Error::Invalid("rev: field = \"permeability\" needs the permeability stage in the scene".to_string()))?;
            let ua = f.velocity.mapv(|v| v[f.axis]);
            let mean = ua.iter().map(|&v| v as f64).sum::<f64>() / ua.len().max(1) as f64;
            let (k, u) = if f.k_md.is_finite() { (f.k_md, "mD") } else { (f.k_lattice, "voxels²") };
            let ax = ["x", "y", "z"][f.axis];
            (ndarray::CowArray::from(ua), format!("k_{ax}{ax} ({u})"), k / mean)
        }
        o => fail!("rev: field = '{o}': use \"porosity\" or \"permeability\""),
    };
    let ro = RevOptions { diameters: o.diameters.clone(), window: if o.cube { rockvox_morphology::rev::Window::Cube } else { rockvox_morphology::rev::Window::Sphere }, per_axis: o.per_axis, threshold: o.threshold };
    let mut st = rev_study(field.view(), &ro, sp[0]).within(|| "rev".into())?;
    for p in st.rev.iter_mut().chain(st.srev.iter_mut()) {
        p.mean *= scale;
        p.std *= scale.abs();
    }
    let mut s = Section::new(format!("REV and sREV of {quantity}"));
    s.paragraphs.push(format!(
        "REV: the {w} window centred in the domain, of growing diameter. sREV: {w} windows of each diameter on a grid of up to {n}³ centres over the whole domain: their mean, std and (the band) 10th–90th percentiles; the sREV size is the smallest diameter from which on std/mean < {t}. {res}{extra}",
        w = st.window,
        n = o.per_axis,
        t = o.threshold,
        res = match st.srev_diameter_um { Some(d) => format!("sREV: {d:.1} {unit}."), None => "The sREV is not reached within this sample: a larger sample is needed.".into() },
        extra = if field_name == "permeability" { " Window permeability: k · ⟨u⟩_window / ⟨u⟩_sample, the Darcy velocity of the window at the sample's force (the window is not simulated on its own)." } else { "" }
    ));
    let (_, svg) = st.plot(&quantity, unit == "µm");
    s.figures.push(Figure::Svg { caption: format!("REV and sREV of {quantity}"), svg });
    let mut t = Table::new(&[&format!("diameter ({unit})"), "REV (centred)", "sREV mean", "sREV std", "std/mean"]);
    for (a, b) in st.rev.iter().zip(&st.srev) {
        t.row(vec![format!("{:.1}", a.diameter_um), format!("{:.5}", a.mean), format!("{:.5}", b.mean), format!("{:.5}", b.std), format!("{:.4}", if b.mean != 0.0 { b.std / b.mean.abs() } else { 0.0 })]);
    }
    s.tables.push(t);
    report.sections.push(s);
    let key = if field_name == "porosity" { "rev".to_string() } else { format!("rev-{field_name}") };
    report.json.insert(key, serde_json::to_value(&st)?);
    Ok(())
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PoreSizeStage {
    /// "exact" (sub-voxel radii, bins of half a voxel) or "integer" (one bin per radius).
    #[serde(default = "d_exact")]
    radii: String,
}
fn d_exact() -> String {
    "exact".into()
}

fn pore_size(ctx: &mut Context, p: &toml::Value, report: &mut Report) -> Result<()> {
    use rockvox_morphology::thickness::Radii;
    let o: PoreSizeStage = params(p)?;
    let radii = match o.radii.as_str() {
        "exact" => Radii::Exact,
        "integer" => Radii::Integer,
        v => fail!("pore-size: radii '{v}': use exact or integer"),
    };
    let um = ctx.volume.meta.voxel_size.in_unit(rockvox_io::LengthUnit::Um).map(|v| v.x);
    let (pore, _, lt) = ctx.pore_distance_thickness(radii)?;
    let psd = crate::analysis::pore_size::pore_size_distribution(lt, pore, um, radii);
    let mut s = Section::new("Pore-size distribution (local thickness)");
    s.paragraphs.push(format!(
        "Maximal inscribed sphere radius covering each pore voxel ({} radii, Hildebrand & Rüegsegger; bins of {} voxel). Mean {:.2} voxels, median {:.2} voxels{}.",
        psd.radii,
        psd.bin_width_voxels,
        psd.mean_radius_voxels,
        psd.median_radius_voxels,
        um.map(|u| format!(" (mean {:.2} µm)", psd.mean_radius_voxels * u)).unwrap_or_default()
    ));
    let w = psd.bin_width_voxels;
    let (xs, unit): (Vec<f64>, &str) = match um {
        Some(u) => (psd.radius_voxels.iter().map(|r| (r + w / 2.0) * u).collect(), "radius (µm)"),
        None => (psd.radius_voxels.iter().map(|r| r + w / 2.0).collect(), "radius (voxels)"),
    };
    let bin = match um {
        Some(u) => format!("{:.2} µm", w * u),
        None => format!("{w} voxel"),
    };
    s.figures.push(Figure::Svg {
        caption: format!("volume-weighted pore-size distribution: fraction of the pore volume in each radius bin ({bin} wide)"),
        svg: crate::plots::bars_svg(&xs, &psd.volume_fraction, "pore-size distribution", unit, "fraction of pore volume"),
    });
    report.sections.push(s);
    report.json.insert("pore-size".into(), serde_json::to_value(&psd)?);
    Ok(())
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CapillaryStage {
    #[serde(default = "d_inlet")]
    inlet: Vec<String>,
    /// Outlet faces: defending fluid cut off from all of them is trapped (none: no trapping;
    /// the cycle's default is x+).
    outlet: Option<Vec<String>>,
    /// Drainage only: "invasion" (a sequence) or "sweep" (one state per integer radius).
    #[serde(default = "d_invasion")]
    method: String,
    /// Drainage sweep only: no access restriction (the pure opening).
    #[serde(default)]
    free: bool,
    /// Points of each curve in the table (evenly in log P_c).
    #[serde(default = "d_points")]
    points: usize,
    #[serde(default = "d_sigma")]
    sigma: String,
    #[serde(default = "d_theta")]
    theta: String,
    /// Cycle only: the branch whose states a later two-phase stage starts from.
    #[serde(default = "d_branch")]
    state: String,
}
fn d_inlet() -> Vec<String> {
    vec!["x-".into()]
}
fn d_invasion() -> String {
    "invasion".into()
}
fn d_points() -> usize {
    12
}
fn d_branch() -> String {
    "imbibition".into()
}
fn d_sigma() -> String {
    "72mN/m".into()
}
fn d_theta() -> String {
    "0deg".into()
}


fn capillary_setup(ctx: &Context, d: &CapillaryStage, default_outlets: &[&str]) -> Result<crate::analysis::pore_size::InvasionOptions> {
    let faces = |v: &[String], what: &str| -> Result<Vec<rockvox_morphology::drainage::Face>> { v.iter().map(|f| f.parse().within(|| what.to_string())).collect() };
    let outlets = match &d.outlet {
        Some(o) => faces(o, "outlet")?,
        None => faces(&default_outlets.iter().map(|s| s.to_string()).collect::<Vec<_>>(), "outlet")?,
    };
    Ok(crate::analysis::pore_size::InvasionOptions {
        inlets: faces(&d.inlet, "inlet")?,
        outlets,
        points: d.points,
        voxel_m: ctx.volume.meta.voxel_size.metres().map(|m| m[0]),
        sigma: crate::units::parse_tension(&d.sigma).within(|| "sigma".into())?,
        theta: crate::units::parse_angle(&d.theta).within(|| "theta".into())?,
    })
}

/// The figure and table of one or more capillary-pressure curves.
fn capillary_section(title: &str, intro: String, curves: &[(&str, &crate::analysis::pore_size::CapillaryCurve)], voxel_m: Option<f64>) -> Section {
    let mut s = Section::new(title);
    s.paragraphs.push(intro);
    let pc_axis = voxel_m.is_some();
    let series: Vec<(&str, Vec<(f64, f64)>)> = curves
        .iter()
        .map(|(n, c)| (*n, c.points.iter().filter(|p| p.radius_voxels > 0.0).map(|p| (p.s_w, if pc_axis { p.pc_pa.unwrap() / 1e3 } else { 1.0 / p.radius_voxels })).collect()))
        .collect();
    s.figures.push(Figure::Svg {
        caption: if pc_axis { "wetting saturation S_w against capillary pressure P_c (kPa)".into() } else { "wetting saturation S_w against 1/r (the voxel size is unknown, so no P_c)".into() },
        svg: crate::plots::lines_svg(&series, "capillary pressure", "S_w", if pc_axis { "P_c (kPa)" } else { "1/r (1/voxel)" }),
    });
    let mut t = Table::new(&["curve", "method", "r (voxels)", "r (µm)", "P_c (kPa)", "S_w"]);
    for (n, c) in curves {
        for p in &c.points {
            t.row(vec![
                n.to_string(),
                c.method.to_string(),
                format!("{:.3}", p.radius_voxels),
                p.radius_um.map(|v| format!("{v:.2}")).unwrap_or("—".into()),
                p.pc_pa.map(|v| format!("{:.3}", v / 1e3)).unwrap_or("—".into()),
                format!("{:.4}", p.s_w),
            ]);
        }
    }
    s.tables.push(t);
    s
}

fn drainage(ctx: &mut Context, p: &toml::Value, report: &mut Report) -> Result<()> {
    use crate::analysis::pore_size::{drainage_curve_with_outlets, imbibition_curve, invasion_drainage, invasion_imbibition};
    use rockvox_morphology::thickness::Radii;
    let d: CapillaryStage = params(p)?;
    let c = capillary_setup(ctx, &d, &[])?;
    let sweep = match d.method.as_str() {
        "sweep" => true,
        "invasion" => false,
        v => fail!("drainage: method '{v}': use invasion or sweep"),
    };
    if d.free && !sweep {
        fail!("drainage: free = true is the radius sweep's opening; set method = \"sweep\"");
    }
    let (dr, im, intro) = if sweep {
        let (pore, d2, lt) = ctx.pore_distance_thickness(Radii::Integer)?;
        let inlets = if d.free { Vec::new() } else { c.inlets.clone() };
        let (_, dr) = drainage_curve_with_outlets(pore, d2, &inlets, &c.outlets, c.voxel_m, c.sigma, c.theta)?;
        let im = imbibition_curve(pore, lt, c.voxel_m, c.sigma, c.theta);
        let intro = format!(
            "Radius sweep (one state per integer radius: fast, coarse). Drainage {}; imbibition without trapping from the local thickness. σ = {} N/m, θ = {:.1}°, P_c = 2σ cos θ / r.",
            if inlets.is_empty() { "without access restriction (pure opening)".to_string() } else { format!("from {inlets:?}") },
            c.sigma,
            c.theta.to_degrees()
        );
        (dr, im, intro)
    } else {
        let (pore, d2, lt) = ctx.pore_distance_thickness(Radii::Exact)?;
        let dr = invasion_drainage(pore, d2, None, &c)?;
        let im = invasion_imbibition(pore, lt, None, &c)?;
        let intro = format!(
            "Invasion sequences from {:?}{}: drainage takes the accessible front voxels of largest inscribed ball (exact distance map) and fills their balls, {} steps; imbibition (from a pore space full of non-wetting fluid) the accessible voxels of smallest exact local thickness, {} steps. Curves: pressure raised (drainage) or lowered (imbibition) step by step. σ = {} N/m, θ = {:.1}°, P_c = 2σ cos θ / r.",
            c.inlets,
            if c.outlets.is_empty() { String::new() } else { format!(", trapping at {:?} (trapped: {:.4} wetting after drainage, {:.4} non-wetting after imbibition)", c.outlets, dr.curve.trapped_fraction, im.curve.trapped_fraction) },
            dr.sequence.nonempty_steps(),
            im.sequence.nonempty_steps(),
            c.sigma,
            c.theta.to_degrees()
        );
        let (dc, ic) = (dr.curve, im.curve);
        ctx.invasion = Some(("drainage (scene stage)".into(), dr.sequence));
        (dc, ic, intro)
    };
    report.sections.push(capillary_section("Capillary pressure (drainage and imbibition)", intro, &[("drainage", &dr), ("imbibition", &im)], c.voxel_m));
    report.json.insert("drainage".into(), serde_json::json!({ "drainage": dr, "imbibition": im }));
    Ok(())
}

fn imbibition(ctx: &mut Context, p: &toml::Value, report: &mut Report) -> Result<()> {
    let d: CapillaryStage = params(p)?;
    let c = capillary_setup(ctx, &d, &[])?;
    let (pore, _, lt) = ctx.pore_distance_thickness(rockvox_morphology::thickness::Radii::Exact)?;
    let im = crate::analysis::pore_size::invasion_imbibition(pore, lt, None, &c)?;
    let intro = format!(
        "Imbibition as an invasion sequence from {:?} into a pore space full of non-wetting fluid: the accessible voxels of smallest exact local thickness first, {} steps{}. σ = {} N/m, θ = {:.1}°.",
        c.inlets,
        im.sequence.nonempty_steps(),
        if c.outlets.is_empty() { String::new() } else { format!("; non-wetting fluid cut off from {:?} trapped: residual S_nr = {:.4}", c.outlets, im.curve.trapped_fraction) },
        c.sigma,
        c.theta.to_degrees()
    );
    report.sections.push(capillary_section("Capillary pressure (imbibition)", intro, &[("imbibition", &im.curve)], c.voxel_m));
    report.json.insert("imbibition".into(), serde_json::to_value(&im.curve)?);
    ctx.invasion = Some(("imbibition (scene stage)".into(), im.sequence));
    Ok(())
}

fn cycle(ctx: &mut Context, p: &toml::Value, report: &mut Report) -> Result<()> {
    let d: CapillaryStage = params(p)?;
    let c = capillary_setup(ctx, &d, &["x+"])?;
    let (pore, d2, lt) = ctx.pore_distance_thickness(rockvox_morphology::thickness::Radii::Exact)?;
    let cy = crate::analysis::pore_size::capillary_cycle(pore, d2, lt, &c)?;
    let intro = format!(
        "Primary drainage, imbibition and secondary drainage as invasion sequences, each from the end state of the one before: fluids enter at {:?} and leave at {:?}, where the defending fluid cut off from every outlet is trapped. Left after primary drainage S_wi = {:.4}; residual non-wetting after imbibition S_nr = {:.4}. The gap between the drainage and imbibition curves is the hysteresis (throats control drainage, bodies imbibition).",
        c.inlets, c.outlets, cy.s_wi, cy.s_nr
    );
    report.sections.push(capillary_section(
        "Capillary-pressure cycle (hysteresis)",
        intro,
        &[("primary drainage", &cy.primary.curve), ("imbibition", &cy.imbibition.curve), ("secondary drainage", &cy.secondary.curve)],
        c.voxel_m,
    ));
    report.json.insert("cycle".into(), serde_json::json!({ "primary_drainage": cy.primary.curve, "imbibition": cy.imbibition.curve, "secondary_drainage": cy.secondary.curve, "s_wi": cy.s_wi, "s_nr": cy.s_nr }));
    let (name, seq) = match d.state.as_str() {
        "primary" => ("primary drainage", cy.primary.sequence),
        "imbibition" => ("imbibition", cy.imbibition.sequence),
        "secondary" => ("secondary drainage", cy.secondary.sequence),
        v => fail!("cycle: state '{v}': use primary, imbibition or secondary"),
    };
    ctx.invasion = Some((format!("the cycle's {name} (scene stage)"), seq));
    Ok(())
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SegmentStage {
    #[serde(default)]
    denoise: Vec<String>,
    #[serde(default = "d_method")]
    method: String,
    #[serde(default)]
    min_cluster: usize,
    #[serde(default = "d_keep")]
    keep: String,
    #[serde(default)]
    remove_floating_solid: bool,
    /// "crop" (to the largest box inside a cylindrical core along z), "mask" (its outside), or none.
    #[serde(default)]
    core: Option<String>,
}
fn d_method() -> String {
    "otsu".into()
}
fn d_keep() -> String {
    "all".into()
}

fn segment_stage(ctx: &mut Context, p: &toml::Value, report: &mut Report) -> Result<()> {
    let sp: SegmentStage = params(p)?;
    // A segmented (or cropped) volume is no longer the exact voxelization of the generated
    // spheres: their surface must not place walls any more.
    if let Some(g) = ctx.generated.as_mut() {
        g.surface = None;
    }
    use crate::segment::CoreRegion;
    let how = match sp.core.as_deref() {
        None => CoreRegion::Whole,
        Some("crop") => CoreRegion::Crop,
        Some("mask") => CoreRegion::Mask,
        Some(o) => fail!("segment: core = '{o}': use \"crop\" or \"mask\""),
    };
    let applied = crate::segment::apply_core(&ctx.volume, how)?;
    let core_mask = applied.mask();
    if let Some((cropped, _)) = applied.cropped {
        ctx.volume = cropped;
    }
    let params = crate::segment::SegmentParams {
        denoise: sp.denoise.iter().map(|d| d.parse().within(|| "denoise".into())).collect::<Result<_>>()?,
        method: sp.method.parse().within(|| "method".into())?,
        min_pore_cluster: sp.min_cluster,
        keep: sp.keep.parse().within(|| "keep".into())?,
        remove_floating_solid: sp.remove_floating_solid,
        core_mask,
        ..Default::default()
    };
    let (labels, rep) = crate::segment::segment(&ctx.volume, &params)?;
    let mut s = Section::new("Segmentation");
    let mut t = Table::new(&["quantity", "value"]);
    t.row(vec!["method".into(), sp.method.clone()]);
    t.row(vec!["thresholds (gray)".into(), format!("{:?}", rep.thresholds)]);
    t.row(vec!["porosity".into(), format!("{:.5}", rep.porosity_total)]);
    if let Some((w, nw)) = rep.saturation {
        t.row(vec!["S_w, S_nw".into(), format!("{w:.4}, {nw:.4}")]);
    }
    for st in &rep.steps {
        t.row(vec!["step".into(), st.clone()]);
    }
    s.tables.push(t);
    report.sections.push(s);
    report.json.insert("segment".into(), serde_json::to_value(&rep)?);
    // The gray image stays available (as a CT picture) to later stages; the labels replace the input.
    ctx.gray = Some(std::mem::replace(&mut ctx.volume, labels).data);
    Ok(())
}

fn pack(ctx: &mut Context, p: &toml::Value, report: &mut Report) -> Result<()> {
    let _: NoParams = params(p)?;
    let fr = ctx.generated.as_ref().and_then(|g| g.fracture.clone()).ok_or_else(|| Error::Invalid("[stages.pack] needs a proppant fracture as input ([input.proppant]); for a pack alone use `rockvox pack`".to_string()))?;
    let (job, res) = (&fr.job, &fr.result);
    // The pack's own files, as `rockvox pack` writes them.
    let summary = crate::proppant::write_outputs(&ctx.out.join("pack"), job, res)?;
    let psi = crate::units::pa_to_psi;
    let mut s = Section::new("DEM pack");
    s.paragraphs.push(format!(
        "{} grains{} of {} on {:.1} × {:.1} mm, {} contacts, {} sides; seated at {:.0} psi, then compacted stage by stage with the top wall servo-controlled (inertial number ≤ {:.0e}); {} steps, {:.1} s. Records, snapshots (CSV, VTK with each grain's stress) and the stress REV are in pack/ (docs/dem.md).",
        res.grains,
        if res.monolayer { " (one layer)" } else { "" },
        job.spec.materials.iter().map(|m| m.name.as_str()).collect::<Vec<_>>().join(", "),
        job.spec.area[0] * 1e3,
        job.spec.area[1] * 1e3,
        match job.spec.law {
            rockvox_dem::Law::Linear => "linear",
            rockvox_dem::Law::HertzMindlin => "Hertz–Mindlin",
        },
        if res.periodic { "periodic" } else { "walled" },
        psi(job.programme.seating),
        job.programme.inertial_number,
        res.steps,
        res.seconds
    ));
    let lateral: Vec<Option<(f64, Option<f64>)>> = res
        .outcome
        .stages
        .iter()
        .map(|r| {
            summary["stress_rev"].as_array().and_then(|a| a.iter().find(|v| v["target_psi"].as_f64() == Some(psi(r.target)))).map(|v| (v["lateral_stress_ratio"].as_f64().unwrap_or(f64::NAN), v["srev_grains"].as_f64()))
        })
        .collect();
    let mut t = Table::new(&["target (psi)", "reached (psi)", "porosity", "height (mm)", "closure (mm)", "contacts per grain", "K = σ_h/σ_v", "σ_zz sREV (grains)"]);
    for (r, l) in res.outcome.stages.iter().zip(&lateral) {
        t.row(vec![
            format!("{:.0}", psi(r.target)),
            format!("{:.0}", psi(r.stress_top)),
            format!("{:.4}", r.porosity),
            format!("{:.4}", r.height * 1e3),
            format!("{:.4}", r.closure * 1e3),
            format!("{:.2}", r.coordination),
            l.map_or("–".into(), |(k, _)| format!("{k:.2}")),
            l.and_then(|(_, g)| g).map_or("not reached".into(), |g| format!("{g:.1}")),
        ]);
    }
    s.tables.push(t);
    let sc: Vec<(f64, f64)> = res.outcome.records.iter().filter(|r| r.closure > 0.0).map(|r| (r.closure * 1e3, psi(r.stress_top))).collect();
    s.figures.push(Figure::Svg { caption: "effective stress against closure".into(), svg: crate::plots::lines_svg(&[("wall stress", sc)], "stress–closure", "closure (mm)", "effective stress (psi)") });
    let ps: Vec<(f64, f64)> = res.outcome.stages.iter().map(|r| (psi(r.stress_top), r.porosity)).collect();
    s.figures.push(Figure::Svg { caption: "porosity against stress".into(), svg: crate::plots::lines_svg(&[("porosity", ps)], "porosity", "effective stress (psi)", "porosity") });
    report.sections.push(s);
    report.json.insert("pack".into(), summary);
    Ok(())
}

fn conductivity(ctx: &mut Context, p: &toml::Value, report: &mut Report) -> Result<()> {
    let _: NoParams = params(p)?;
    let fr = ctx.generated.as_ref().and_then(|g| g.fracture.clone()).ok_or_else(|| Error::Invalid("[stages.conductivity] needs a proppant fracture as input ([input.proppant])".to_string()))?;
    let mut points = Vec::new();
    for st in fr.result.snapshots.iter().skip(1) {
        let pt = crate::progress::step(&format!("conductivity at {:.0} psi", crate::units::pa_to_psi(st.record.target)), || crate::conductivity::sweep::point(&fr.sweep, &fr.job.spec, st, &fr.facts))?;
        points.push(pt);
    }
    let mut s = Section::new("Fracture conductivity");
    s.paragraphs.push(format!(
        "{} grains, {}; voxels {:.4} mm; LBM along x and y with interpolated walls on grains and faces. C = k_f W_f (docs/conductivity.md).",
        fr.facts.grains,
        fr.sweep.rock.label(),
        points.first().map_or(fr.sweep.voxel_mm, |p| p.voxel_mm)
    ));
    let mut t = Table::new(&["stress (psi)", "width W_f (mm)", "embedment per face (µm)", "porosity", "k_f x, y (D)", "C x, y (md-ft)", "C (md-ft)", "LBM (s)"]);
    for p in &points {
        t.row(vec![
            format!("{:.0}", p.stress_psi),
            format!("{:.4}", p.width_mm),
            format!("{:.1}, {:.1}", p.embedment_mm[0] * 1e3, p.embedment_mm[1] * 1e3),
            format!("{:.4}", p.porosity),
            format!("{:.1}, {:.1}", p.k_darcy[0], p.k_darcy[1]),
            format!("{:.0}, {:.0}", p.conductivity_xy_md_ft[0], p.conductivity_xy_md_ft[1]),
            format!("{:.0}", p.conductivity_md_ft),
            format!("{:.1}", p.lbm_seconds),
        ]);
    }
    s.tables.push(t);
    let series = vec![("conductivity", points.iter().map(|p| (p.stress_psi, p.conductivity_md_ft)).collect::<Vec<_>>())];
    s.figures.push(Figure::Svg { caption: "conductivity against closure stress".into(), svg: crate::plots::lines_svg(&series, "conductivity", "closure stress (psi)", "C (md-ft)") });
    report.sections.push(s);
    report.json.insert("conductivity".into(), serde_json::json!({ "points": points, "rock": fr.sweep.rock.label() }));
    Ok(())
}

fn forchheimer(ctx: &mut Context, p: &toml::Value, report: &mut Report) -> Result<()> {
    use crate::lbm::forchheimer::{forchheimer as sweep, ForchheimerOptions};
    let o: ForchheimerOptions = params(p)?;
    let cfg = o.config()?;
    let voxel_m = crate::flow_output::voxel_metres(&ctx.volume.meta)?;
    let r = sweep(ctx.pore_mask()?, None, voxel_m, &cfg)?;
    let de = r.equivalent_diameter;
    let mut s = Section::new("Non-Darcy (Forchheimer) flow");
    let fit = match &r.fit {
        Some(f) => {
            let phys = match (r.k, r.beta_per_m) {
                (Some(k), Some(b)) => format!(" In physical units k = {:.4e} m² ({:.1} mD), β = {:.4e} 1/m.", k.m2, k.millidarcy, b),
                _ => " The volume has no voxel size, so β and k stay in voxel units.".into(),
            };
            format!("Fit 1/k_app = 1/k + βρ|v|/μ over {} runs: β = {:.4e} ± {:.1e} per voxel, k = {:.5e} voxel², β√k = {:.4}, R² {:.4}.{phys}", f.points, f.beta, f.beta_stderr, f.k, f.beta_sqrt_k, f.r2)
        }
        None => "No fit: fewer than 3 usable runs.".into(),
    };
    s.paragraphs.push(format!(
        "Single-phase runs at {} target Reynolds numbers from {} to {} along {} (Re = ρ D_e |v|/μ, D_e = 6(1 − φ)V/S = {de:.3} voxels, v superficial), {} collision in {}, each from the previous run's state. {fit}{}{}",
        cfg.points, cfg.reynolds[0], cfg.reynolds[1], ["x", "y", "z"][cfg.axis], cfg.run.operator.name(), if cfg.run.precision == crate::lbm::permeability::Precision::F64 { "f64" } else { "f32" },
        r.onset_reynolds.map(|o| format!(" k_app falls 1 % below the first run's at Re {o:.3}.")).unwrap_or_default(),
        r.stopped.as_ref().map(|m| format!(" The sweep stopped early: {m}.")).unwrap_or_default(),
    ));
    let mut t = Table::new(&["Re", "τ", "k_app/D_e²", "k/k₀", "E", "inertial exponent", "peak Mach", "Δρ/ρ", "steps", "fitted"]);
    for p in &r.points {
        t.row(vec![
            format!("{:.4}", p.reynolds), format!("{:.4}", p.tau), format!("{:.5e}", p.k_apparent_over_de2), format!("{:.5}", p.k_ratio), format!("{:.4}", p.non_darcy),
            p.inertial_exponent.map(|e| format!("{e:.2}")).unwrap_or_default(), format!("{:.3}", p.max_mach), format!("{:.1e}", p.density_variation), p.steps.to_string(), if p.fitted { "yes" } else { "no" }.into(),
        ]);
    }
    s.tables.push(t);
    for (name, png) in crate::flow_output::forchheimer_figures(&r) {
        s.figures.push(Figure::Png { caption: name.trim_end_matches(".png").replace('_', " "), png });
    }
    rockvox_io::atomic::write_bytes(&ctx.out.join("forchheimer.csv"), crate::flow_output::forchheimer_csv(&r.points, de, voxel_m).as_bytes())?;
    s.paragraphs.push("The runs are in forchheimer.csv.".into());
    report.sections.push(s);
    report.json.insert("forchheimer".into(), serde_json::to_value(&r)?);
    Ok(())
}

fn flow_of<'a>(ctx: &'a Context, stage: &str) -> Result<&'a super::FlowField> {
    ctx.flow.as_ref().ok_or_else(|| Error::Invalid(format!("{stage} needs the flow field of the permeability stage: add [stages.permeability] to the scene")))
}

fn velocity(ctx: &mut Context, p: &toml::Value, report: &mut Report) -> Result<()> {
    let _: NoParams = params(p)?;
    ctx.pore_mask()?;
    let f = flow_of(ctx, "velocity")?;
    let pore = ctx.pore_mask.as_ref().unwrap();
    let st = crate::analysis::velocity::velocity_statistics(f.velocity.view(), pore.view());
    let mut s = Section::new("Pore-velocity statistics");
    s.paragraphs.push(format!(
        "The flow field of the permeability run along {ax}: {n} pore voxels ({st0} stagnant). PDFs of |u| and of each component normalized by ⟨|u|⟩, and of the transit time t* = ⟨|u|⟩/|u| per voxel (t = δx/|u| in units of δx/⟨|u|⟩). {tail}",
        ax = ["x", "y", "z"][f.axis], n = st.pore_voxels, st0 = st.stagnant_voxels,
        tail = match &st.transit_tail {
            Some(t) => format!("Its power-law tail φ(t*) ∝ t*^−α (maximum likelihood above t_min chosen by the Kolmogorov–Smirnov distance): α = {:.3} ± {:.3} above t* = {:.3} ({} voxels, KS {:.3}); the seed reports α ≈ 2.38–2.55 for compacted proppant packs.", t.alpha, t.alpha_stderr, t.t_min, t.count, t.ks),
            None => "Too few voxels to fit the transit-time tail.".into(),
        }
    ));
    for (name, png) in crate::flow_output::velocity_figures(&st, f.velocity.view(), pore.view()) {
        s.figures.push(Figure::Png { caption: name.trim_end_matches(".png").replace('_', " "), png });
    }
    report.sections.push(s);
    report.json.insert("velocity".into(), serde_json::to_value(&st)?);
    Ok(())
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FinesStage {
    /// "FROM:TO" with units, spaced geometrically.
    #[serde(default = "d_diameters")]
    diameters: String,
    #[serde(default = "d_count")]
    count: usize,
    #[serde(default = "d_particles")]
    particles: usize,
    /// m/s.
    #[serde(default = "d_darcy")]
    darcy_velocity: f64,
    #[serde(default = "d_rho_p")]
    particle_density: f64,
    #[serde(default = "d_hamaker")]
    hamaker: f64,
    #[serde(default = "d_lengths")]
    lengths: f64,
    #[serde(default = "d_seed")]
    seed: u64,
}
fn d_diameters() -> String {
    "0.01um:10um".into()
}
fn d_count() -> usize {
    9
}
fn d_particles() -> usize {
    10_000
}
fn d_darcy() -> f64 {
    1e-4
}
fn d_rho_p() -> f64 {
    2650.0
}
fn d_hamaker() -> f64 {
    1e-20
}
fn d_lengths() -> f64 {
    10.0
}
fn d_seed() -> u64 {
    1
}

fn fines(ctx: &mut Context, p: &toml::Value, report: &mut Report) -> Result<()> {
    use crate::transport::deposition_sweep::{geometric_diameters, scale_to_darcy, sweep, SweepConfig};
    use crate::transport::fines_migration::{wall_distance, Medium, TrackConfig};
    let o: FinesStage = params(p)?;
    let (a, b) = o.diameters.split_once(':').ok_or_else(|| Error::Invalid(format!("fines: diameters '{}' must be FROM:TO with units, e.g. \"0.01um:10um\"", o.diameters)))?;
    let len = |t: &str| crate::units::parse_length_m(t).map_err(|e| Error::Invalid(format!("fines: diameters '{}': {e}", o.diameters)));
    let (a, b) = (len(a)?, len(b)?);
    if !(a > 0.0 && b >= a) || o.count == 0 || o.particles == 0 || !(o.darcy_velocity > 0.0) || !(o.lengths > 0.0) {
        fail!("fines: diameters must be positive and ascending, and count, particles, darcy_velocity and lengths positive");
    }
    let voxel_m = crate::flow_output::voxel_metres(&ctx.volume.meta)?.ok_or_else(|| Error::Invalid("fines need physical lengths: give [input] voxel_size, e.g. \"5um\"".to_string()))?;
    ctx.pore_mask()?;
    let f = flow_of(ctx, "fines")?;
    let pore = ctx.pore_mask.as_ref().unwrap();
    let grain = crate::transport::deposition_sweep::collector_diameter(pore, voxel_m).within(|| "fines".into())?;
    let axis = f.axis;
    let velocity = scale_to_darcy(f.velocity.view(), axis, o.darcy_velocity)?;
    let wd = wall_distance(pore.view(), voxel_m, [true; 3]);
    let medium = Medium { velocity: velocity.view(), wall_distance: wd.view(), voxel_m, periodic: [true; 3] };
    let cfg = SweepConfig {
        diameters_m: geometric_diameters(a, b, o.count),
        particle_density_kg_m3: o.particle_density,
        hamaker_j: o.hamaker,
        darcy_velocity_m_s: o.darcy_velocity,
        lengths: o.lengths,
        track: TrackConfig { particles: o.particles, flow_axis: axis, seed: o.seed, ..Default::default() },
        ..Default::default()
    };
    let r = sweep(&medium, pore.view(), grain, &cfg)?;
    let mut s = Section::new("Fines migration (Monte Carlo)");
    s.paragraphs.push(format!(
        "{n} particles of each diameter injected on the {ax}− face in proportion to the local flux of the permeability run's field, scaled to a Darcy velocity of {u:e} m/s (water at 20 °C, particles of {rho} kg/m³, gravity along −z), advected, settling and diffusing until their surface touches a grain or they have travelled {l} sample lengths ({lm:.3} mm). λ is the maximum-likelihood rate of C = C₀e^(−λx) with the passed particles censored; the correlation is Rajagopalan–Tien (seed eq. 7.13) with d_m = D_e = {dm:.1} µm, φ = {phi:.4}, A = {h:e} J. {min}", phi = r.porosity,
        n = o.particles, ax = ["x", "y", "z"][axis], u = o.darcy_velocity, rho = o.particle_density, l = o.lengths, lm = r.sample_length_m * o.lengths * 1e3, dm = grain * 1e6, h = o.hamaker,
        min = match (r.minimum_deposition_diameter_m, r.minimum_correlation_diameter_m) {
            (Some(m), Some(c)) => format!("Least deposition at d_p = {:.3} µm (correlation: {:.3} µm), on the diameters swept.", m * 1e6, c * 1e6),
            _ => "No particle of some diameter deposited, so no minimum is given.".into(),
        }
    ));
    let mut t = Table::new(&["d_p (µm)", "λ Monte Carlo (1/m)", "λ Rajagopalan–Tien (1/m)", "deposited", "mean distance (mm)", "timed out"]);
    for q in &r.points {
        t.row(vec![
            format!("{:.4}", q.diameter_m * 1e6),
            match (q.lambda_mc_per_m, q.lambda_mc_stderr_per_m) { (Some(l), Some(e)) => format!("{l:.4e} ± {e:.1e}"), _ => "—".into() },
            format!("{:.4e}", q.correlation.lambda_per_m), format!("{:.1} %", 100.0 * q.deposited_fraction), format!("{:.3}", q.mean_distance_m * 1e3), q.timed_out.to_string(),
        ]);
    }
    s.tables.push(t);
    for (name, png) in r.figures() {
        s.figures.push(Figure::Png { caption: name.trim_end_matches(".png").replace('_', " "), png });
    }
    rockvox_io::atomic::write_bytes(&ctx.out.join("fines.csv"), r.csv().as_bytes())?;
    s.paragraphs.push("The sweep is in fines.csv.".into());
    report.sections.push(s);
    report.json.insert("fines".into(), serde_json::json!({ "config": cfg, "result": r }));
    Ok(())
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RelpermStage {
    /// Targets "FROM:TO:STEP" or "A,B,C".
    sw: String,
    /// "sequence" (the last capillary stage's invasion sequence, the default when there is one)
    /// or "invasion" (drainage from the axis's inlet face).
    init: Option<String>,
    #[serde(default = "d_angle")]
    contact_angle: f64,
    /// Mixed wettability: angles drawn uniformly from "MIN:MAX" degrees instead of `contact_angle`.
    contact_angle_range: Option<String>,
    /// Mixed wettability from measured angles: a CSV of x, y, z, theta_deg (voxels of this
    /// volume), e.g. `analyze contact-angle`'s contact_points.csv; relative to the scene file.
    contact_angle_points: Option<std::path::PathBuf>,
    /// Mixed wettability from a map: a volume of this grid with an angle per voxel (degrees;
    /// above 180 means none); relative to the scene file.
    contact_angle_map: Option<std::path::PathBuf>,
    /// "grain" (default) or "voxel": the unit that takes one angle.
    #[serde(default = "d_grain")]
    wettability_per: crate::lbm::two_phase::WettabilityUnit,
    /// Seed of the mixed-wettability draw.
    #[serde(default = "d_seed1")]
    seed: u64,
    #[serde(default = "d_one")]
    viscosity_ratio: f64,
    #[serde(default = "d_force")]
    force: f64,
    /// Target capillary number (the force is then the start).
    ca: Option<f64>,
    #[serde(default = "d_axis")]
    axis: String,
    /// Interfacial tension with its unit, for P_c in Pa.
    #[serde(default = "d_sigma_relperm")]
    sigma: String,
    alpha: Option<f64>,
    beta: Option<f64>,
    tau_w: Option<f64>,
    max_steps: Option<u64>,
    check_interval: Option<u64>,
    tol: Option<f64>,
    precision: Option<crate::lbm::permeability::Precision>,
    /// Momentum collision: "mrt" (default) or "trt".
    #[serde(default)]
    collision: crate::lbm::color_gradient::Relaxation,
    /// "extrapolated" (default) or "plain".
    #[serde(default = "d_extrapolated")]
    convergence: crate::lbm::permeability::Convergence,
    /// "fresh" (default: each point from its own state) or "previous" (from the previous
    /// point's steady distribution).
    #[serde(default)]
    continuation: crate::analysis::relperm::Continuation,
    /// More curves beside the stage's own: "all" (±x, ±y, ±z) or a list such as "+x,-x", each
    /// drained from the face its flow enters by.
    directions: Option<String>,
    /// And on N slabs along `subvolume_axis` (3: bottom, middle and top thirds), for each
    /// direction (default: the stage's axis).
    subvolumes: Option<usize>,
    #[serde(default = "d_z")]
    subvolume_axis: String,
}
fn d_z() -> String {
    "z".into()
}
fn d_extrapolated() -> crate::lbm::permeability::Convergence {
    crate::lbm::permeability::Convergence::Extrapolated
}
fn d_sigma_relperm() -> String {
    "30mN/m".into()
}

fn relperm(ctx: &mut Context, p: &toml::Value, report: &mut Report) -> Result<()> {
    use crate::analysis::relperm::{curve_with, parse_targets, Continuation, Curve, CurveOptions};
    use crate::lbm::two_phase::TwoPhaseConfig;
    let o: RelpermStage = params(p)?;
    let targets = parse_targets(&o.sw).map_err(|e| Error::Invalid(format!("relperm: sw {e}")))?;
    let a = crate::units::parse_axis(&o.axis).within(|| "relperm".into())?;
    let sigma = crate::units::parse_tension(&o.sigma).within(|| "relperm: sigma".into())?;
    let d = TwoPhaseConfig::default();
    let mut force = [0.0; 3];
    force[a] = o.force;
    let cfg = TwoPhaseConfig {
        alpha: o.alpha.unwrap_or(d.alpha),
        beta: o.beta.unwrap_or(d.beta),
        tau_w: o.tau_w.unwrap_or(d.tau_w),
        viscosity_ratio: o.viscosity_ratio,
        contact_angle_deg: o.contact_angle,
        mixed: stage_wettability(ctx, o.contact_angle_range.as_deref(), [o.contact_angle_points.as_deref(), o.contact_angle_map.as_deref()], o.wettability_per, o.seed, "relperm")?,
        force,
        max_steps: o.max_steps.unwrap_or(d.max_steps),
        check_interval: o.check_interval.unwrap_or(d.check_interval),
        tol: o.tol.unwrap_or(d.tol),
        precision: o.precision.unwrap_or(d.precision),
        relaxation: o.collision,
        ca_control: o.ca.map(|target| crate::lbm::ca_control::CaControl { target, ..Default::default() }),
        convergence: o.convergence,
        ..d
    };
    cfg.check().within(|| "relperm".into())?;
    let kind = o.init.clone().unwrap_or_else(|| if ctx.invasion.is_some() { "sequence".into() } else { "invasion".into() });
    ctx.pore_mask()?;
    let states: Vec<(Option<f64>, crate::analysis::two_phase::InitialState)> = match kind.as_str() {
        "sequence" => {
            let Some((what, seq)) = &ctx.invasion else { fail!("relperm: init = \"sequence\" needs an earlier drainage, imbibition or cycle stage") };
            let st = crate::analysis::two_phase::states_from_sequence(seq, &targets, what, "relperm: sw", "give targets within it")?;
            targets.iter().copied().map(Some).zip(st).collect()
        }
        "invasion" => {
            let method = crate::analysis::two_phase::InitMethod::drainage(rockvox_morphology::drainage::Face::min_of_axis(a), false);
            ctx.solid_distance2()?;
            let st = crate::analysis::two_phase::initial_states(ctx.pore_mask.as_ref().unwrap(), &targets, &method, ctx.solid_distance2.as_ref())?;
            targets.iter().copied().map(Some).zip(st).collect()
        }
        v => fail!("relperm: init '{v}': use sequence or invasion"),
    };
    let voxel_m = crate::flow_output::voxel_metres(&ctx.volume.meta)?;
    // The cases by direction and slab are checked and their states made before any curve runs.
    let cases = if o.directions.is_some() || o.subvolumes.is_some() { relperm_case_states(ctx, &o, &kind, &cfg, &targets)? } else { Vec::new() };
    let c = if o.continuation == Continuation::Fresh {
        curve_with(ctx.pore_mask.as_ref().unwrap(), &states, &cfg, &CurveOptions::new(voxel_m, sigma), |_, _, _| Ok(()))
    } else {
        // Continuation invades from each steady state: the scene's maps serve it.
        let (pore, d2, lt) = ctx.pore_distance_thickness(rockvox_morphology::thickness::Radii::Exact)?;
        curve_with(pore, &states, &cfg, &CurveOptions { continuation: o.continuation, dist2: Some(d2), thickness: Some(lt), ..CurveOptions::new(voxel_m, sigma) }, |_, _, _| Ok(()))
    }
    .within(|| "relperm".into())?;
    let mut s = Section::new("Relative permeability (steady state)");
    let steady = c.points.iter().filter(|p| p.converged).count();
    s.paragraphs.push(format!(
        "One colour-gradient run per target S_w from the {} state, fully periodic, body force along {} on both fluids{}; k_ri = μ_i q_i/(k F) against a one-fluid run of the same model on the same voxels (k = {:.4e} voxel²{}), so the operator and the resolution error of k cancel. θ = {}° through the wetting fluid, M = μ_n/μ_w = {}, α = {}. {steady} of {} points steady (tolerance {:e} over three checks of {} steps){}.",
        kind, o.axis,
        o.ca.map(|t| format!(", adjusted between checks to Ca = {t:.1e}")).unwrap_or_else(|| format!(" of {:.1e} (lattice)", o.force)),
        c.reference.k_lattice, c.k_md.map(|k| format!(", {k:.1} mD")).unwrap_or_default(),
        o.contact_angle, o.viscosity_ratio, cfg.alpha, c.points.len(), cfg.tol, cfg.check_interval,
        if steady < c.points.len() { "; a point that is not steady gives its last check, which can still carry the capillary transient" } else { "" }
    ));
    let (scale, unit) = match voxel_m { Some(d) => (d * 1e6, "µm"), None => (1.0, "voxels") };
    let mut t = Table::new(&["target S_w", "S_w", "k_rw", "k_rn", "P_c (kPa)", &format!("4σ/P_c ({unit})"), "Ca", "steps", "steady"]);
    for q in &c.points {
        t.row(vec![
            q.target_s_w.map(|v| format!("{v:.3}")).unwrap_or_default(), format!("{:.4}", q.s_w), format!("{:.4}", q.k_rw), format!("{:.4}", q.k_rn),
            q.p_c_pa.map(|v| format!("{:.3}", v / 1e3)).unwrap_or("—".into()),
            q.effective_diameter_voxels.map(|v| format!("{:.1}", v * scale)).unwrap_or("—".into()),
            format!("{:.2e}{}", q.ca, q.ca_status.as_ref().map(|s| format!(" ({s})")).unwrap_or_default()), q.steps.to_string(), if q.converged { "yes" } else { "no" }.into(),
        ]);
    }
    s.tables.push(t);
    for (model, m) in [("Corey", crate::analysis::fits::Model::Corey), ("LET", crate::analysis::fits::Model::Let)] {
        if let Some(f) = c.fit(m) {
            let mut t = Table::new(&[&format!("{model} parameter"), "value", "standard error"]);
            for (i, n) in f.names.iter().enumerate() {
                t.row(vec![n.to_string(), format!("{:.4}", f.fit.params[i]), format!("{:.4}", f.fit.std_errors[i])]);
            }
            s.tables.push(t);
        }
    }
    s.figures.push(Figure::Png { caption: "k_rw and k_rn against S_w, with the Corey (solid) and LET (dashed) fits where there are enough points (4 and 6)".into(), png: c.figure() });
    if let Some(png) = c.pc_figure() {
        s.figures.push(Figure::Png { caption: "capillary pressure against S_w: the mean pressure of the bulk non-wetting fluid less the bulk wetting fluid's (voxels away from the interface), at each point's last check".into(), png });
    }
    // 4σ/P_c against the pore sizes (seed Fig. 2.12).
    let pts: Vec<(f64, f64)> = c.points.iter().filter_map(|q| Some((q.effective_diameter_voxels? * scale, 1.0 - q.s_w))).collect();
    if !pts.is_empty() {
        let (pore, _, lt) = ctx.pore_distance_thickness(rockvox_morphology::thickness::Radii::Exact)?;
        let wider: Vec<(f64, f64)> = crate::analysis::relperm::wider_than(lt, pore, 100).into_iter().map(|(d, f)| (d * scale, f)).collect();
        let png = crate::plots::lines_png(&[("pore volume in pores wider than d (local thickness)", wider), ("LBM points: S_n at d = 4σ/P_c", pts)], "Capillary pressure against pore size", &format!("pore diameter d ({unit})"), "fraction of the pore volume");
        s.figures.push(Figure::Png { caption: "each point's 4σ/P_c and non-wetting saturation beside the share of the pore volume in wider pores: drainage at P_c fills the pores wider than 4σ/P_c, so the points lie on the curve where the LBM and the morphology agree".into(), png });
    }
    s.figures.push(Figure::Png { caption: "each point's k_rw and k_rn at every check (measured fluxes; an extrapolated point reports the limit of the last checks)".into(), png: c.convergence_figure() });
    for (q, png) in c.points.iter().zip(&c.phase_slices) {
        if let Some(png) = png {
            s.figures.push(Figure::Png { caption: format!("S_w {:.3} ({}): the phases on the middle z slice at the last check, grey solid, blue wetting, red non-wetting; started from {}", q.s_w, if q.converged { "steady" } else { "not steady" }, q.initial_state), png: png.clone() });
        }
    }
    rockvox_io::atomic::write_bytes(&ctx.out.join("relperm.csv"), Curve::csv(&c.points).as_bytes())?;
    s.paragraphs.push("The points are in relperm.csv.".into());
    report.sections.push(s);
    let cases = if cases.is_empty() { serde_json::Value::Null } else { relperm_cases(ctx, &o, cases, voxel_m, sigma, &c, report)? };
    report.json.insert("relperm".into(), serde_json::json!({ "config": cfg, "curve": c, "cases": cases }));
    Ok(())
}

/// One case of the `relperm` stage by direction and slab: its name, its pore space (None: the
/// whole sample driven along the stage's own axis, whose curve is the stage's own), its
/// settings and its states.
type RelpermCase = (String, Option<ndarray::Array3<bool>>, crate::lbm::two_phase::TwoPhaseConfig, Vec<(Option<f64>, crate::analysis::two_phase::InitialState)>);

/// The `relperm` stage's cases by direction and sub-volume (seed chapter 6): each slab and
/// direction with its settings and its states, drained from the face its flow enters by; bad
/// options and unreachable targets fail here, before any curve runs.
fn relperm_case_states(ctx: &mut Context, o: &RelpermStage, kind: &str, cfg: &crate::lbm::two_phase::TwoPhaseConfig, targets: &[f64]) -> Result<Vec<RelpermCase>> {
    use crate::analysis::relperm::{parse_directions, subvolume_wettability, subvolumes, Direction};
    let a = crate::units::parse_axis(&o.axis).within(|| "relperm".into())?;
    let dirs = match &o.directions {
        Some(d) => parse_directions(d).within(|| "relperm: directions".into())?,
        None => vec![Direction { axis: a, positive: true }],
    };
    let pore = ctx.pore_mask.clone().expect("the stage made the pore mask");
    let sub_axis = crate::units::parse_axis(&o.subvolume_axis).within(|| "relperm: subvolume_axis".into())?;
    let pieces: Vec<(String, ndarray::Array3<bool>)> = match o.subvolumes {
        Some(n) => subvolumes(&pore, n, sub_axis).within(|| "relperm: subvolumes".into())?,
        None => vec![(String::new(), pore.clone())],
    };
    let slab_mixed = match (o.subvolumes, &cfg.mixed) {
        (Some(n), Some(m)) => Some(subvolume_wettability(m, &pore, cfg.periodic, n, sub_axis).within(|| "relperm: subvolumes".into())?),
        _ => None,
    };
    let fmag = cfg.force.iter().map(|f| f * f).sum::<f64>().sqrt();
    let mut cases = Vec::new();
    for (i, (pname, piece)) in pieces.iter().enumerate() {
        for d in &dirs {
            let name = if pname.is_empty() { d.name() } else { format!("{pname}, {}", d.name()) };
            // The whole sample along the stage's own axis from its own states is the stage's curve.
            let own = o.subvolumes.is_none() && d.axis == a && d.positive && kind == "invasion";
            let mixed = slab_mixed.as_ref().map_or_else(|| cfg.mixed.clone(), |s| Some(s[i].clone()));
            let c = crate::lbm::two_phase::TwoPhaseConfig { force: d.force(fmag), mixed, ..cfg.clone() };
            if own {
                cases.push((name, None, c, Vec::new()));
                continue;
            }
            let method = crate::analysis::two_phase::InitMethod::drainage(d.inlet(), false);
            let st = crate::analysis::two_phase::initial_states(piece, targets, &method, None).within(|| format!("relperm ({name})"))?;
            cases.push((name, Some(piece.clone()), c, targets.iter().copied().map(Some).zip(st).collect()));
        }
    }
    Ok(cases)
}

/// The `relperm` stage's curves by direction and sub-volume beside its own curve `main`, each
/// with its own reference and the stage's continuation: a section with the curves overlaid,
/// their points and their fits side by side (`relperm_cases.csv`, `relperm_corey_fits.csv`,
/// `relperm_let_fits.csv`). Returns the cases for the report's JSON.
fn relperm_cases(ctx: &mut Context, o: &RelpermStage, cases: Vec<RelpermCase>, voxel_m: Option<f64>, sigma: f64, main: &crate::analysis::relperm::Curve, report: &mut Report) -> Result<serde_json::Value> {
    use crate::analysis::relperm::{curve_with, fits_csv, Curve, CurveOptions};
    let mut curves: Vec<(String, Curve)> = Vec::new();
    for (name, piece, c, states) in cases {
        let cv = match piece {
            None => main.clone(),
            Some(piece) => curve_with(&piece, &states, &c, &CurveOptions { continuation: o.continuation, ..CurveOptions::new(voxel_m, sigma) }, |_, _, _| Ok(())).within(|| format!("relperm ({name})"))?,
        };
        curves.push((name, cv));
    }
    let mut s = Section::new("Relative permeability by direction and sub-volume");
    s.paragraphs.push(format!(
        "{} curves beside the one above, each on its {} with the body force along its direction and each state drained from the face its flow enters by (a drainage invasion sequence), each with its own one-fluid reference. Where the sample is heterogeneous the directions and slabs differ in their states and their flow.",
        curves.len(),
        if o.subvolumes.is_some() { "slab" } else { "whole sample" }
    ));
    let mut t = Table::new(&["case", "k (voxel²)", "k (mD)", "S_w", "k_rw", "k_rn", "steady"]);
    for (name, cv) in &curves {
        for q in &cv.points {
            t.row(vec![name.clone(), format!("{:.4e}", cv.reference.k_lattice), cv.k_md.map(|k| format!("{k:.1}")).unwrap_or("—".into()), format!("{:.4}", q.s_w), format!("{:.4}", q.k_rw), format!("{:.4}", q.k_rn), if q.converged { "yes" } else { "no" }.into()]);
        }
    }
    s.tables.push(t);
    for (model, m, names) in [("Corey", crate::analysis::fits::Model::Corey, &crate::analysis::fits::corey::NAMES[..]), ("LET", crate::analysis::fits::Model::Let, &crate::analysis::fits::let_model::NAMES[..])] {
        let rows: Vec<(&str, &crate::analysis::fits::RelpermFit)> = curves.iter().filter_map(|(n, c)| Some((n.as_str(), c.fit(m)?))).collect();
        if rows.is_empty() {
            continue;
        }
        let head: Vec<String> = std::iter::once(format!("{model}: case")).chain(names.iter().map(|n| n.to_string())).collect();
        let mut t = Table::new(&head.iter().map(|h| h.as_str()).collect::<Vec<_>>());
        for (case, f) in rows {
            t.row(std::iter::once(case.to_string()).chain(names.iter().map(|n| format!("{:.3} ± {:.3}", f.value(n), f.std_error(n)))).collect());
        }
        s.tables.push(t);
    }
    let mut series = vec![(format!("k_rw {}", "above"), main.points.iter().map(|q| (q.s_w, q.k_rw)).collect::<Vec<_>>()), (format!("k_rn {}", "above"), main.points.iter().map(|q| (q.s_w, q.k_rn)).collect::<Vec<_>>())];
    for (name, cv) in &curves {
        series.push((format!("k_rw {name}"), cv.points.iter().map(|q| (q.s_w, q.k_rw)).collect()));
        series.push((format!("k_rn {name}"), cv.points.iter().map(|q| (q.s_w, q.k_rn)).collect()));
    }
    let refs: Vec<(&str, Vec<(f64, f64)>)> = series.iter().map(|(n, v)| (n.as_str(), v.clone())).collect();
    s.figures.push(Figure::Png { caption: "k_rw and k_rn of every case overlaid, with the stage's own curve (\"above\")".into(), png: crate::plots::lines_png(&refs, "relative permeability by direction and sub-volume", "S_w", "k_r") });
    let mut csv = String::new();
    for (name, cv) in &curves {
        let body = Curve::csv(&cv.points);
        let mut lines = body.lines();
        if csv.is_empty() {
            csv.push_str(&format!("case,{}\n", lines.next().unwrap_or("")));
        } else {
            lines.next();
        }
        for l in lines {
            csv.push_str(&format!("\"{name}\",{l}\n"));
        }
    }
    rockvox_io::atomic::write_bytes(&ctx.out.join("relperm_cases.csv"), csv.as_bytes())?;
    let named: Vec<(&str, &Curve)> = curves.iter().map(|(n, c)| (n.as_str(), c)).collect();
    let mut written = Vec::new();
    for (model, file) in [(crate::analysis::fits::Model::Corey, "relperm_corey_fits.csv"), (crate::analysis::fits::Model::Let, "relperm_let_fits.csv")] {
        let fits = fits_csv(&named, model);
        if !fits.is_empty() {
            rockvox_io::atomic::write_bytes(&ctx.out.join(file), fits.as_bytes())?;
            written.push(file);
        }
    }
    s.paragraphs.push(format!("The cases' points are in relperm_cases.csv{}.", if written.is_empty() { String::new() } else { format!(", their fits in {}", written.join(" and ")) }));
    report.sections.push(s);
    Ok(serde_json::Value::Array(curves.iter().map(|(n, c)| serde_json::json!({ "case": n, "curve": c })).collect()))
}
