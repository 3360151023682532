//! `rockvox analyze drainage | imbibition | cycle`: capillary-pressure curves and the fluid
//! states they pass through.

use super::{Branch, CapillaryArgs, ReadArgs};
use anyhow::{anyhow, bail, Context, Result};
use rockvox::analysis::pore_size::{self, CapillaryCurve, InvasionResult};
use rockvox::io::{Volume, WriteOptions};
use rockvox::morphology::drainage::Face;
use serde_json::json;
use std::path::Path;

fn parse_faces(list: &[String], flag: &str) -> Result<Vec<Face>> {
    list.iter().map(|f| f.parse().with_context(|| flag.to_string())).collect()
}

/// The parsed shared arguments.
struct Setup {
    vol: Volume,
    pore: ndarray::Array3<bool>,
    invasion: pore_size::InvasionOptions,
}

fn setup(file: &Path, read: &ReadArgs, cap: &CapillaryArgs, default_outlets: &[Face]) -> Result<Setup> {
    let sigma = rockvox::units::parse_tension(&cap.sigma).map_err(|e| anyhow!("--sigma: {e}"))?;
    let theta = rockvox::units::parse_angle(&cap.theta).map_err(|e| anyhow!("--theta: {e}"))?;
    let inlets = parse_faces(&cap.inlet, "--inlet")?;
    let mut outlets = parse_faces(&cap.outlet, "--outlet")?;
    if cap.outlet.is_empty() {
        outlets = default_outlets.to_vec();
    }
    if let Some(sw) = cap.at_sw {
        if !(0.0..=1.0).contains(&sw) {
            bail!("--at-sw {sw} must be between 0 and 1");
        }
        if cap.labels_out.is_none() {
            bail!("--at-sw needs --labels-out FILE");
        }
    }
    let vol = read.read(file)?;
    let pore = rockvox::metrics::pore_mask(&vol).map_err(|e| anyhow!("{}: {e}", file.display()))?;
    let voxel_m = vol.meta.voxel_size.metres().map(|m| m[0]);
    Ok(Setup { vol, pore, invasion: pore_size::InvasionOptions { inlets, outlets, points: cap.points, voxel_m, sigma, theta } })
}

fn write_csv(path: &Path, curves: &[&CapillaryCurve]) -> Result<()> {
    rockvox::io::atomic::write_bytes(path, pore_size::capillary_csv(curves).as_bytes())?;
    Ok(())
}

fn write_plot(path: &Path, curves: &[(&str, &CapillaryCurve)]) -> Result<()> {
    let with_pc = curves.iter().all(|(_, c)| c.points.iter().all(|p| p.pc_pa.is_some()));
    let series: Vec<(&str, Vec<(f64, f64)>)> = curves
        .iter()
        .map(|(name, c)| (*name, c.points.iter().map(|p| (p.s_w, if with_pc { p.pc_pa.unwrap() / 1e3 } else { p.radius_voxels })).collect()))
        .collect();
    let png = if with_pc {
        rockvox::plots::lines_png(&series, "Capillary pressure", "S_w", "P_c (kPa)")
    } else {
        rockvox::plots::lines_png(&series, "Capillary radius (no voxel size known)", "S_w", "capillary radius (voxels)")
    };
    rockvox::io::atomic::write_bytes(path, &png)?;
    Ok(())
}

fn print_table(c: &CapillaryCurve) {
    println!("{} ({}): | step | r (voxels) | r (µm) | S_w | P_c (kPa) | P_c (psi) |\n|---|---|---|---|---|---|", c.process, c.method);
    for p in &c.points {
        println!(
            "| {} | {:.3} | {} | {:.4} | {} | {} |",
            p.step.map(|s| s.to_string()).unwrap_or("—".into()),
            p.radius_voxels,
            p.radius_um.map(|v| format!("{v:.2}")).unwrap_or("—".into()),
            p.s_w,
            p.pc_pa.map(|v| format!("{:.3}", v / 1e3)).unwrap_or("—".into()),
            p.pc_psi.map(|v| format!("{v:.4}")).unwrap_or("—".into())
        );
    }
    if !c.outlets.is_empty() {
        println!("trapped defending fluid: {:.4} of the pore space", c.trapped_fraction);
    }
}

/// Writes the state of a sequence closest to `--at-sw`; returns its JSON description.
fn write_state(s: &Setup, cap: &CapillaryArgs, r: &InvasionResult, what: &str) -> Result<Option<serde_json::Value>> {
    let (Some(target), Some(lo)) = (cap.at_sw, &cap.labels_out) else { return Ok(None) };
    let (l, got, step) = pore_size::invasion_labels_at(&r.sequence, target);
    let mut v = Volume::labels(l, rockvox::io::Legend::fluids(), s.vol.meta.voxel_size);
    v.meta.provenance = s.vol.meta.provenance.clone();
    v.record(format!("{what} (invasion sequence) to S_w = {got:.4} at step {step} (target {target})"));
    rockvox::io::write_volume(lo, &v, &WriteOptions::default())?;
    if (got - target).abs() > 0.005 {
        eprintln!("note: the sequence has no state within 0.005 of S_w = {target}; the closest is {got:.4} (step {step})");
    }
    eprintln!("wrote {} at S_w = {got:.4}", lo.display());
    let r = r.sequence.curve_radius_at(step) as f64;
    let pc = s.invasion.voxel_m.map(|m| 2.0 * s.invasion.sigma * s.invasion.theta.cos() / (r * m));
    Ok(Some(json!({ "target_s_w": target, "s_w": got, "step": step, "radius_voxels": r, "p_c_pa": pc, "file": lo.display().to_string(), "branch": what })))
}

fn write_sequence(s: &Setup, cap: &CapillaryArgs, r: &InvasionResult) -> Result<()> {
    if let Some(p) = &cap.sequence_out {
        let mut v = Volume::new(rockvox::io::VoxelData::F32(r.sequence.sequence_map()), s.vol.meta.clone());
        v.meta.legend = None;
        v.record(format!("{:?} invasion sequence: step per voxel (0 solid, -1 never reached, -2 trapped, -3 held from the start)", r.sequence.process));
        rockvox::io::write_volume(p, &v, &WriteOptions::default())?;
    }
    Ok(())
}

fn finish(cap: &CapillaryArgs, named: &[(&str, &CapillaryCurve)], state: Option<serde_json::Value>, extra: serde_json::Value) -> Result<()> {
    if let Some(o) = &cap.output {
        write_csv(o, &named.iter().map(|(_, c)| *c).collect::<Vec<_>>())?;
    }
    if let Some(p) = &cap.plot {
        write_plot(p, named)?;
    }
    if cap.json {
        let curves: serde_json::Map<String, serde_json::Value> = named.iter().map(|(n, c)| (n.to_string(), serde_json::to_value(c).unwrap())).collect();
        let mut out = json!({ "curves": curves, "state": state });
        if let (Some(o), Some(e)) = (out.as_object_mut(), extra.as_object()) {
            o.extend(e.clone());
        }
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        for (_, c) in named {
            print_table(c);
        }
    }
    Ok(())
}

pub(super) fn drainage(file: &Path, read: &ReadArgs, sweep: bool, free: bool, cap: &CapillaryArgs) -> Result<()> {
    let s = setup(file, read, cap, &[])?;
    let d2 = pore_size::solid_distance2(&s.pore);
    if sweep {
        if cap.sequence_out.is_some() {
            bail!("--sequence-out needs --method invasion (a radius sweep has no sequence)");
        }
        let inlets = if free { Vec::new() } else { s.invasion.inlets.clone() };
        let (inv, curve) = rockvox::progress::step("drainage (radius sweep)", || pore_size::drainage_curve_with_outlets(&s.pore, &d2, &inlets, &s.invasion.outlets, s.invasion.voxel_m, s.invasion.sigma, s.invasion.theta))?;
        let mut state = None;
        if let (Some(sw), Some(lo)) = (cap.at_sw, &cap.labels_out) {
            let (l, got) = pore_size::labels_at_saturation(&s.pore, &inv, sw);
            let mut v = Volume::labels(l, rockvox::io::Legend::fluids(), s.vol.meta.voxel_size);
            v.meta.provenance = s.vol.meta.provenance.clone();
            v.record(format!("morphological drainage (radius sweep) to S_w = {got:.4} (target {sw})"));
            rockvox::io::write_volume(lo, &v, &WriteOptions::default())?;
            eprintln!("wrote {} at S_w = {got:.4}", lo.display());
            state = Some(json!({ "target_s_w": sw, "s_w": got, "file": lo.display().to_string() }));
        }
        return finish(cap, &[("drainage", &curve)], state, json!({}));
    }
    let t = std::time::Instant::now();
    let r = rockvox::progress::step("drainage (invasion sequence)", || pore_size::invasion_drainage(&s.pore, &d2, None, &s.invasion))?;
    let secs = t.elapsed().as_secs_f64();
    write_sequence(&s, cap, &r)?;
    let state = write_state(&s, cap, &r, "drainage")?;
    finish(cap, &[("drainage", &r.curve)], state, json!({ "steps": r.sequence.nonempty_steps(), "seconds": secs }))
}

pub(super) fn imbibition(file: &Path, read: &ReadArgs, cap: &CapillaryArgs) -> Result<()> {
    let s = setup(file, read, cap, &[])?;
    let d2 = pore_size::solid_distance2(&s.pore);
    let lt = pore_size::thickness(&s.pore, &d2, rockvox::morphology::thickness::Radii::Exact);
    let r = rockvox::progress::step("imbibition (invasion sequence)", || pore_size::invasion_imbibition(&s.pore, &lt, None, &s.invasion))?;
    write_sequence(&s, cap, &r)?;
    let state = write_state(&s, cap, &r, "imbibition")?;
    finish(cap, &[("imbibition", &r.curve)], state, json!({ "steps": r.sequence.nonempty_steps(), "residual_non_wetting": r.sequence.trapped_voxels() as f64 / r.sequence.pore_voxels().max(1) as f64 }))
}

pub(super) fn cycle(file: &Path, read: &ReadArgs, cap: &CapillaryArgs, branch: Branch) -> Result<()> {
    let s = setup(file, read, cap, &[Face::XMax])?;
    if cap.sequence_out.is_some() {
        bail!("--sequence-out writes one sequence: use analyze drainage or imbibition");
    }
    let d2 = pore_size::solid_distance2(&s.pore);
    let lt = pore_size::thickness(&s.pore, &d2, rockvox::morphology::thickness::Radii::Exact);
    let c = rockvox::progress::step("drainage–imbibition cycle", || pore_size::capillary_cycle(&s.pore, &d2, &lt, &s.invasion))?;
    let chosen = match branch {
        Branch::Primary => &c.primary,
        Branch::Imbibition => &c.imbibition,
        Branch::Secondary => &c.secondary,
    };
    let name = match branch {
        Branch::Primary => "primary drainage",
        Branch::Imbibition => "imbibition",
        Branch::Secondary => "secondary drainage",
    };
    let state = write_state(&s, cap, chosen, name)?;
    if !cap.json {
        println!("residual wetting after primary drainage S_wi = {:.4}; residual non-wetting after imbibition S_nr = {:.4}", c.s_wi, c.s_nr);
    }
    finish(
        cap,
        &[("primary drainage", &c.primary.curve), ("imbibition", &c.imbibition.curve), ("secondary drainage", &c.secondary.curve)],
        state,
        json!({ "s_wi": c.s_wi, "s_nr": c.s_nr }),
    )
}
