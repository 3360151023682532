//! Proppant packs for users: mesh cuts, distributions and mixtures written as users write them,
//! a DEM pack compacted stage by stage, and its records, snapshots and plots. A thin layer over
//! [`rockvox_dem`], shared by `rockvox pack` and the scene's `pack` stage.

use crate::error::{fail, Error, Result};
use crate::units;
use rockvox_dem::compaction::{self, Outcome, Programme, Record};
use rockvox_dem::mesh;
use rockvox_dem::proppant_pack::{self, Amount, Lateral, PackSpec, Placement};
use rockvox_dem::size_distribution::{Component, Diameters};
use rockvox_dem::love_weber::Tensor;
use rockvox_dem::{Law, Material, System};
use rockvox_io::sphere_list::{self, SphereRow};
use std::path::Path;

/// Parse one distribution: `uniform:20/40mesh`, `uniform:0.4mm:0.8mm`, `normal:0.63mm:cov=0.19`,
/// `lognormal:0.63mm:cov=0.2`, `constant:0.63mm`, or a bare mesh cut `20/40mesh`.
pub fn parse_diameters(s: &str) -> Result<Diameters> {
    let t = s.trim();
    if let Some(cut) = t.strip_suffix("mesh") {
        let cut = cut.strip_prefix("uniform:").unwrap_or(cut);
        let (a, b) = cut.split_once('/').ok_or_else(|| Error::Invalid(format!("mesh cut '{s}' must read COARSE/FINEmesh, e.g. 20/40mesh")))?;
        let (a, b): (u32, u32) = (a.trim().parse().map_err(|_| Error::Invalid(format!("'{a}' in '{s}' is not a mesh number")))?, b.trim().parse().map_err(|_| Error::Invalid(format!("'{b}' in '{s}' is not a mesh number")))?);
        let (lo, hi) = mesh::cut_mm(a, b)?;
        return Ok(Diameters::Uniform { min: lo * 1e-3, max: hi * 1e-3 });
    }
    let parts: Vec<&str> = t.split(':').collect();
    let cov = |p: Option<&&str>| -> Result<f64> {
        let p = p.ok_or_else(|| Error::Invalid(format!("'{s}' needs cov=VALUE")))?;
        let v = p.strip_prefix("cov=").ok_or_else(|| Error::Invalid(format!("'{p}' in '{s}' must read cov=VALUE")))?;
        let v: f64 = v.trim_end_matches('%').parse().map_err(|_| Error::Invalid(format!("cov '{v}' is not a number")))?;
        Ok(if p.ends_with('%') { v / 100.0 } else { v })
    };
    let d = match parts[0] {
        "uniform" if parts.len() == 3 => Diameters::Uniform { min: units::parse_length_m(parts[1])?, max: units::parse_length_m(parts[2])? },
        "normal" if parts.len() == 3 => Diameters::Normal { mean: units::parse_length_m(parts[1])?, cov: cov(parts.get(2))? },
        "lognormal" if parts.len() == 3 => Diameters::Lognormal { mean: units::parse_length_m(parts[1])?, cov: cov(parts.get(2))? },
        "constant" if parts.len() == 2 => Diameters::Constant { d: units::parse_length_m(parts[1])? },
        _ => {
            fail!(
                "unknown diameter distribution '{s}': use uniform:20/40mesh, uniform:0.4mm:0.8mm, normal:0.63mm:cov=0.19, lognormal:0.63mm:cov=0.2 or constant:0.63mm"
            )
        }
    };
    d.validate()?;
    Ok(d)
}

/// Parse `--dist`: one distribution, or `mix:A@w1,B@w2,…` with mass weights.
pub fn parse_dist(s: &str) -> Result<Vec<(Diameters, f64)>> {
    match s.strip_prefix("mix:") {
        None => Ok(vec![(parse_diameters(s)?, 1.0)]),
        Some(list) => list
            .split(',')
            .map(|item| {
                let (d, w) = item.rsplit_once('@').ok_or_else(|| Error::Invalid(format!("mixture item '{item}' must read DIST@WEIGHT, e.g. 20/40mesh@1")))?;
                let w: f64 = w.parse().map_err(|_| Error::Invalid(format!("mass weight '{w}' in '{item}' is not a number")))?;
                if !(w > 0.0) {
                    fail!("mass weight {w} in '{item}' must be positive");
                }
                Ok((parse_diameters(d)?, w))
            })
            .collect(),
    }
}

/// Everything a pack run needs.
#[derive(Clone, Debug)]
pub struct PackRun {
    pub spec: PackSpec,
    pub programme: Programme,
}

/// A finished pack run.
#[derive(Clone, Debug)]
pub struct PackResult {
    pub outcome: Outcome,
    pub grains: usize,
    pub monolayer: bool,
    /// Per stage end, the grains and their loads on the faces (snapshots, embedment).
    pub snapshots: Vec<Stage>,
    pub seconds: f64,
    pub steps: u64,
    /// Lateral sides periodic.
    pub periodic: bool,
}

/// The state at the end of a compaction stage that the later chain needs.
#[derive(Clone, Debug)]
pub struct Stage {
    pub record: Record,
    /// Grains, mm, z measured from the bottom face.
    pub rows: Vec<SphereRow>,
    /// Per face (bottom, top): each touching grain and the normal force it presses with, N.
    pub faces: [Vec<(usize, f64)>; 2],
    /// Per grain (the order of `rows`), its Love–Weber moment tensor M_p, N·m, compression
    /// positive: a window's stress tensor is the sum over the grains in it over its volume.
    pub moments: Vec<Tensor>,
}

/// Capture a stage's end state of `sys` in `cell`.
pub fn stage(sys: &System, cell: &rockvox_dem::compaction::Cell, record: &Record) -> Stage {
    let mut faces = [Vec::new(), Vec::new()];
    for (g, w, f) in sys.wall_contacts() {
        let side = if w == cell.bottom { 0 } else if w == cell.top { 1 } else { continue };
        faces[side].push((g, f.dot(&sys.walls[w].n()).abs()));
    }
    let z0 = sys.walls[cell.bottom].position() * 1e3;
    let mut rows = rows(sys);
    rows.iter_mut().for_each(|r| r.centre_mm[2] -= z0);
    let moments = rockvox_dem::love_weber::grain_moments(sys);
    Stage { record: record.clone(), rows, faces, moments }
}

pub fn rows(sys: &System) -> Vec<SphereRow> {
    let g = &sys.grains;
    (0..g.len())
        .map(|i| SphereRow {
            centre_mm: [g.pos[i][0] * 1e3, g.pos[i][1] * 1e3, g.pos[i][2] * 1e3],
            radius_mm: g.radius[i] * 1e3,
            material: sys.materials[g.material[i] as usize].name.clone(),
        })
        .collect()
}

/// Build, seat and compact a pack. `progress(stage text, fraction)`.
pub fn run(job: &PackRun, mut progress: impl FnMut(&str)) -> Result<PackResult> {
    let t0 = std::time::Instant::now();
    job.programme.validate()?;
    let mut pack = proppant_pack::build(&job.spec, job.programme.seating, |what, f| progress(&format!("{what} {:.0} %", 100.0 * f)))?;
    let mut snapshots = Vec::new();
    let cell = pack.cell;
    let outcome = compaction::compact(
        &mut pack.system,
        &cell,
        &job.programme,
        |r| progress(&format!("{:.0} psi of {:.0} psi, height {:.4} mm", r.stress_top / 6894.757, r.target / 6894.757, r.height * 1e3)),
        |sys, r| snapshots.push(stage(sys, &cell, r)),
    )?;
    let steps = pack.system.steps;
    Ok(PackResult { periodic: job.spec.lateral == Lateral::Periodic, grains: pack.draw.len(), monolayer: pack.monolayer, outcome, snapshots, seconds: t0.elapsed().as_secs_f64(), steps })
}

fn psi(pa: f64) -> f64 {
    pa / 6_894.757_293_168
}

/// The per-stage summary users read: stress, porosity, height, closure, coordination.
pub fn stage_json(r: &Record) -> serde_json::Value {
    serde_json::json!({
        "target_psi": psi(r.target),
        "stress_psi": psi(r.stress_top),
        "stress_bottom_psi": psi(r.stress_bottom),
        "porosity": r.porosity,
        "height_mm": r.height * 1e3,
        "closure_mm": r.closure * 1e3,
        "coordination": r.coordination,
        "step": r.step,
    })
}

/// Write records.csv, stages.csv, pack.json, snapshots (CSV + VTK) and plots into `dir` as one
/// unit (all or nothing).
pub fn write_outputs(dir: &Path, job: &PackRun, res: &PackResult) -> Result<serde_json::Value> {
    let out = rockvox_io::atomic::OutputDir::create(dir)?;
    let mut csv = String::from("step,time_s,target_psi,height_mm,closure_mm,stress_top_psi,stress_bottom_psi,porosity,coordination,unbalanced_force_ratio,inertial_number,kinetic_energy_j\n");
    for r in &res.outcome.records {
        csv += &format!(
            "{},{},{},{},{},{},{},{},{},{},{},{}\n",
            r.step,
            r.time,
            psi(r.target),
            r.height * 1e3,
            r.closure * 1e3,
            psi(r.stress_top),
            psi(r.stress_bottom),
            r.porosity,
            r.coordination,
            r.unbalanced_force_ratio,
            r.inertial_number,
            r.kinetic_energy
        );
    }
    out.write("records.csv", csv.as_bytes())?;
    let mut stages = String::from("target_psi,stress_psi,porosity,height_mm,closure_mm,coordination\n");
    for r in &res.outcome.stages {
        stages += &format!("{},{},{},{},{},{}\n", psi(r.target), psi(r.stress_top), r.porosity, r.height * 1e3, r.closure * 1e3, r.coordination);
    }
    out.write("stages.csv", stages.as_bytes())?;
    let mut files = Vec::new();
    for st in &res.snapshots {
        let (r, rows) = (&st.record, &st.rows);
        let name = format!("snapshot_{:.0}psi", psi(r.target));
        let bx = sphere_list::SphereBox { size_mm: [job.spec.area[0] * 1e3, job.spec.area[1] * 1e3, r.height * 1e3], periodic: [res.periodic, res.periodic, false] };
        sphere_list::write_csv(&out.path(&format!("{name}.csv")), rows, Some(&bx))?;
        let stresses = grain_stresses_psi(st);
        sphere_list::write_vtk(&out.path(&format!("{name}.vtk")), rows, &format!("rockvox pack at {:.0} psi", psi(r.target)), Some(("stress_psi", &stresses)))?;
        out.write(&format!("grain_stress_{:.0}psi.csv", psi(r.target)), grain_stress_csv(rows, &stresses).as_bytes())?;
        files.push(name);
    }
    let (stress_csv, stress_json, stress_png) = stress_revs(job, res)?;
    if let Some(png) = stress_png {
        out.write("stress_rev.csv", stress_csv.as_bytes())?;
        out.write("stress_srev.png", &png)?;
    }
    let sc: Vec<(f64, f64)> = res.outcome.records.iter().filter(|r| r.closure > 0.0 || r.step == 0).map(|r| (r.closure * 1e3, psi(r.stress_top))).collect();
    out.write("stress_closure.png", &crate::plots::lines_png(&[("wall stress", sc)], "Stress against closure", "closure (mm)", "effective stress (psi)"))?;
    let ps: Vec<(f64, f64)> = res.outcome.stages.iter().map(|r| (psi(r.stress_top), r.porosity)).collect();
    out.write("porosity_stress.png", &crate::plots::lines_png(&[("porosity", ps)], "Porosity against stress", "effective stress (psi)", "porosity"))?;
    let zs: Vec<(f64, f64)> = res.outcome.stages.iter().map(|r| (psi(r.stress_top), r.coordination)).collect();
    out.write("coordination.png", &crate::plots::lines_png(&[("contacts per grain", zs)], "Coordination number against stress", "effective stress (psi)", "contacts per grain"))?;
    let summary = serde_json::json!({
        "grains": res.grains,
        "monolayer": res.monolayer,
        "area_mm": [job.spec.area[0] * 1e3, job.spec.area[1] * 1e3],
        "law": job.spec.law,
        "lateral": job.spec.lateral,
        "placement": job.spec.placement,
        "prep_friction": job.spec.prep_friction,
        "seed": job.spec.seed,
        "inertial_number_max": job.programme.inertial_number,
        "seating_psi": psi(job.programme.seating),
        "materials": job.spec.materials,
        "wall": job.spec.wall,
        "stages": res.outcome.stages.iter().map(stage_json).collect::<Vec<_>>(),
        "snapshots": files,
        "stress_rev": stress_json,
        "steps": res.steps,
        "seconds": res.seconds,
    });
    out.write("pack.json", serde_json::to_string_pretty(&summary).unwrap().as_bytes())?;
    out.commit()?;
    Ok(summary)
}

/// The sREV threshold on std/mean of the window stress.
pub const STRESS_SREV_THRESHOLD: f64 = 0.05;

/// Each grain's stress, its moment tensor over its own volume 4/3 π r³ (the per-particle
/// Love–Weber stress), psi, row-major.
pub fn grain_stresses_psi(st: &Stage) -> Vec<[[f64; 3]; 3]> {
    st.moments
        .iter()
        .zip(&st.rows)
        .map(|(m, r)| {
            let v = 4.0 / 3.0 * std::f64::consts::PI * (r.radius_mm * 1e-3).powi(3);
            std::array::from_fn(|i| std::array::from_fn(|j| psi(m[(i, j)] / v)))
        })
        .collect()
}

/// Mean stress p = tr σ/3 and the von Mises deviatoric stress q = √(3/2 s:s), s = σ − p I.
pub fn invariants(t: &[[f64; 3]; 3]) -> (f64, f64) {
    let p = (t[0][0] + t[1][1] + t[2][2]) / 3.0;
    let mut ss = 0.0;
    for i in 0..3 {
        for j in 0..3 {
            let s = t[i][j] - if i == j { p } else { 0.0 };
            ss += s * s;
        }
    }
    (p, (1.5 * ss).sqrt())
}

/// `grain_stress_<stress>psi.csv`: per grain its centre and radius (mm), material, the six
/// components of its stress (psi, compression positive), p and q.
fn grain_stress_csv(rows: &[SphereRow], stresses: &[[[f64; 3]; 3]]) -> String {
    let mut csv = String::from("x_mm,y_mm,z_mm,r_mm,material,sxx_psi,syy_psi,szz_psi,sxy_psi,syz_psi,sxz_psi,p_psi,q_psi\n");
    for (r, t) in rows.iter().zip(stresses) {
        let (p, q) = invariants(t);
        // The symmetric part: Love–Weber is symmetric only at equilibrium, to the out-of-balance moments.
        let sym = |i: usize, j: usize| 0.5 * (t[i][j] + t[j][i]);
        csv += &format!("{},{},{},{},{},{},{},{},{},{},{},{},{}\n", r.centre_mm[0], r.centre_mm[1], r.centre_mm[2], r.radius_mm, r.material, t[0][0], t[1][1], t[2][2], sym(0, 1), sym(1, 2), sym(0, 2), p, q);
    }
    csv
}

/// The tensor components whose REV and sREV a pack reports: the three normal stresses and the
/// mean stress p (shear components average to about zero, so std/mean means nothing for them).
pub const STRESS_REV_COMPONENTS: [&str; 4] = ["zz", "xx", "yy", "p"];

fn component(m: &Tensor, c: &str) -> f64 {
    match c {
        "xx" => m[(0, 0)],
        "yy" => m[(1, 1)],
        "zz" => m[(2, 2)],
        "p" => m.trace() / 3.0,
        _ => unreachable!("component {c}"),
    }
}

/// Per snapshot, the REV and sREV of σ_zz, σ_xx, σ_yy and the mean stress p by Love–Weber
/// ([`crate::analysis::stress_rev`]) on a deposit grid of a quarter mean grain diameter, cube
/// windows: the CSV rows, the JSON summary (with the whole pack's stress tensor and its lateral
/// stress ratio K = (σ_xx + σ_yy)/(2 σ_zz)) and a plot of std/mean of σ_zz against window size.
/// A pack too thin for four deposit voxels (a monolayer) has none.
pub fn stress_revs(job: &PackRun, res: &PackResult) -> Result<(String, Vec<serde_json::Value>, Option<Vec<u8>>)> {
    use crate::analysis::rev::RevOptions;
    use crate::analysis::stress_rev::stress_rev;
    let mut csv = String::from("target_psi,kind,component,diameter_mm,diameter_grains,mean_psi,std_psi,p10_psi,p90_psi,windows\n");
    let mut json = Vec::new();
    let mut curves = Vec::new();
    let o = RevOptions { window: rockvox_morphology::rev::Window::Cube, threshold: STRESS_SREV_THRESHOLD, ..Default::default() };
    for st in &res.snapshots {
        if st.rows.is_empty() {
            continue;
        }
        let d_mean = 2e-3 * st.rows.iter().map(|r| r.radius_mm).sum::<f64>() / st.rows.len() as f64;
        let centres: Vec<[f64; 3]> = st.rows.iter().map(|r| [r.centre_mm[0] * 1e-3, r.centre_mm[1] * 1e-3, r.centre_mm[2] * 1e-3]).collect();
        let hi = [job.spec.area[0], job.spec.area[1], st.record.height];
        let voxel = 0.25 * d_mean;
        if hi.iter().any(|&l| (l / voxel).round() < 4.0) {
            // A monolayer (or a strip narrower than one grain): no window holds a grain whole.
            continue;
        }
        let t = psi(st.record.target);
        let mut by_component = serde_json::Map::new();
        let mut zz = None;
        for c in STRESS_REV_COMPONENTS {
            let values: Vec<f64> = st.moments.iter().map(|m| component(m, c)).collect();
            let r = stress_rev(c, &centres, &values, [0.0; 3], hi, voxel, &o)?;
            for (kind, pts) in [("rev", &r.study.rev), ("srev", &r.study.srev)] {
                for p in pts {
                    csv += &format!("{t},{kind},{c},{},{},{},{},{},{},{}\n", p.diameter_um * 1e-3, p.diameter_um * 1e-6 / d_mean, psi(p.mean), psi(p.std), psi(p.p10), psi(p.p90), p.windows);
                }
            }
            by_component.insert(
                c.into(),
                serde_json::json!({
                    "box_stress_psi": psi(r.box_stress_pa),
                    "srev_mm": r.study.srev_diameter_um.map(|u| u * 1e-3),
                    "srev_grains": r.study.srev_diameter_um.map(|u| u * 1e-6 / d_mean),
                }),
            );
            if c == "zz" {
                zz = Some(r);
            }
        }
        let r = zz.expect("zz is a component");
        curves.push((format!("{t:.0} psi"), r.study.srev.iter().map(|p| (p.diameter_um * 1e-6 / d_mean, p.std / p.mean)).collect::<Vec<_>>()));
        // The whole pack's tensor: every grain's moment over the volume between the walls.
        let total: Tensor = st.moments.iter().sum::<Tensor>() / (hi[0] * hi[1] * hi[2]);
        let tensor: Vec<Vec<f64>> = (0..3).map(|i| (0..3).map(|j| psi(total[(i, j)])).collect()).collect();
        json.push(serde_json::json!({
            "target_psi": t,
            "love_weber_stress_zz_psi": psi(r.box_stress_pa),
            "love_weber_stress_psi": tensor,
            "lateral_stress_ratio": (total[(0, 0)] + total[(1, 1)]) / (2.0 * total[(2, 2)]),
            "wall_stress_psi": psi(0.5 * (st.record.stress_top + st.record.stress_bottom)),
            "srev_threshold": r.study.threshold,
            "srev_mm": r.study.srev_diameter_um.map(|u| u * 1e-3),
            "srev_grains": r.study.srev_diameter_um.map(|u| u * 1e-6 / d_mean),
            "components": by_component,
            "deposit_voxel_mm": [r.voxel_m[0] * 1e3, r.voxel_m[1] * 1e3, r.voxel_m[2] * 1e3],
        }));
    }
    if curves.is_empty() {
        return Ok((csv, json, None));
    }
    let series: Vec<(&str, Vec<(f64, f64)>)> = curves.iter().map(|(n, c)| (n.as_str(), c.clone())).collect();
    let png = crate::plots::lines_png(&series, "sREV of the grain stress σ_zz (Love–Weber)", "cube window side (mean grain diameters)", "std/mean of σ_zz over windows");
    Ok((csv, json, Some(png)))
}

/// Materials for the components: one named material (with overrides) for all.
pub fn components(dist: &[(Diameters, f64)], material: usize) -> Vec<Component> {
    dist.iter().map(|&(diameters, w)| Component { diameters, material, mass_share: w }).collect()
}

/// The grain materials of a distribution: `list` names one material for every component, or one
/// per component of a mixture in its order (`ceramic,sand` for `mix:20/40mesh@5,20/40mesh@5`),
/// each with the same overrides (density kg/m³, E, ν, μ). Returns the distinct materials and the
/// components pointing into them.
pub fn grain_materials(list: &str, dist: &[(Diameters, f64)], density: Option<f64>, youngs: Option<&str>, poisson: Option<f64>, friction: Option<f64>) -> Result<(Vec<Material>, Vec<Component>)> {
    let names: Vec<&str> = list.split(',').map(str::trim).collect();
    if names.len() != 1 && names.len() != dist.len() {
        fail!("{} materials '{list}' for {} size components: give one material, or one per mixture component in its order", names.len(), dist.len());
    }
    let mut materials: Vec<Material> = Vec::new();
    let mut components = Vec::new();
    for (k, &(diameters, w)) in dist.iter().enumerate() {
        let name = names[if names.len() == 1 { 0 } else { k }];
        let index = match materials.iter().position(|m| m.name == name) {
            Some(i) => i,
            None => {
                materials.push(material(name, density, youngs, poisson, friction)?);
                materials.len() - 1
            }
        };
        components.push(Component { diameters, material: index, mass_share: w });
    }
    Ok((materials, components))
}

/// The amount from exactly one of the flags.
pub fn amount(count: Option<usize>, concentration: Option<&str>, height: Option<&str>, mass: Option<&str>) -> Result<Amount> {
    let given = count.is_some() as u8 + concentration.is_some() as u8 + height.is_some() as u8 + mass.is_some() as u8;
    if given != 1 {
        fail!("give exactly one of --count, --concentration, --height or --mass");
    }
    Ok(if let Some(n) = count {
        Amount::Count(n)
    } else if let Some(c) = concentration {
        Amount::Concentration(units::parse_concentration(c)?)
    } else if let Some(h) = height {
        Amount::Height(units::parse_length_m(h)?)
    } else {
        let m = mass.unwrap();
        let (v, u) = m.trim().split_at(m.trim().find(|c: char| c.is_alphabetic()).unwrap_or(m.len()));
        let v: f64 = v.trim().parse().map_err(|_| Error::Invalid(format!("mass '{m}' must be a number with a unit (g, kg)")))?;
        Amount::Mass(match u {
            "g" => v * 1e-3,
            "kg" => v,
            _ => fail!("mass '{m}': use g or kg"),
        })
    })
}

pub fn law(s: &str) -> Result<Law> {
    match s {
        "linear" => Ok(Law::Linear),
        "hertz" | "hertz-mindlin" => Ok(Law::HertzMindlin),
        o => Err(Error::Invalid(format!("unknown contact law '{o}': linear or hertz"))),
    }
}

pub fn lateral(s: &str) -> Result<Lateral> {
    match s {
        "periodic" => Ok(Lateral::Periodic),
        "walls" => Ok(Lateral::Walls),
        o => Err(Error::Invalid(format!("unknown lateral boundary '{o}': periodic or walls"))),
    }
}

/// A placement by name (`None`: growth).
pub fn placement(s: Option<&str>) -> Result<Placement> {
    match s {
        None | Some("growth") => Ok(Placement::Growth),
        Some("deposition") => Ok(Placement::Deposition),
        Some(o) => Err(Error::Invalid(format!("unknown placement '{o}': growth or deposition"))),
    }
}

/// A named material with optional overrides (density kg/m³, E, ν, μ).
pub fn material(name: &str, density: Option<f64>, youngs: Option<&str>, poisson: Option<f64>, friction: Option<f64>) -> Result<Material> {
    let mut m = Material::named(name)?;
    if let Some(d) = density {
        m.density = d;
    }
    if let Some(e) = youngs {
        m.youngs_modulus = units::parse_pressure(e)?;
    }
    if let Some(n) = poisson {
        m.poisson_ratio = n;
        m.stiffness_ratio = (2.0 - n) / (2.0 * (1.0 - n));
    }
    if let Some(f) = friction {
        m.friction = f;
    }
    m.validate()?;
    Ok(m)
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn distributions_parse() {
        assert_eq!(parse_diameters("20/40mesh").unwrap(), Diameters::Uniform { min: 0.425e-3, max: 0.850e-3 });
        assert_eq!(parse_diameters("uniform:20/40mesh").unwrap(), Diameters::Uniform { min: 0.425e-3, max: 0.850e-3 });
        match parse_diameters("normal:0.63mm:cov=0.19").unwrap() {
            Diameters::Normal { mean, cov } => assert!((mean - 0.63e-3).abs() < 1e-15 && cov == 0.19),
            o => panic!("{o:?}"),
        }
        let mix = parse_dist("mix:20/40mesh@1,40/70mesh@9").unwrap();
        assert_eq!(mix.len(), 2);
        assert_eq!(mix[1], (Diameters::Uniform { min: 0.212e-3, max: 0.425e-3 }, 9.0));
        assert!(parse_diameters("40/20mesh").unwrap_err().to_string().contains("coarse"));
        assert!(parse_diameters("19/40mesh").unwrap_err().to_string().contains("ASTM"));
        assert!(parse_diameters("normal:0.63mm").is_err());
        assert!(amount(Some(10), Some("1lb/ft2"), None, None).is_err());
    }

    /// One material for every component, or one per component; a name given twice is one
    /// material; a count that fits neither is refused.
    #[test]
    fn mixtures_take_a_material_per_component() {
        let mix = parse_dist("mix:20/40mesh@5,20/40mesh@5").unwrap();
        let (m, c) = grain_materials("ceramic,sand", &mix, None, None, None, Some(0.3)).unwrap();
        assert_eq!(m.iter().map(|m| m.name.as_str()).collect::<Vec<_>>(), ["ceramic", "sand"]);
        assert_eq!(c.iter().map(|c| c.material).collect::<Vec<_>>(), [0, 1]);
        assert!(m.iter().all(|m| m.friction == 0.3));
        let (m, c) = grain_materials("sand", &mix, None, None, None, None).unwrap();
        assert_eq!((m.len(), c[1].material), (1, 0));
        let (m, _) = grain_materials("sand,sand", &mix, None, None, None, None).unwrap();
        assert_eq!(m.len(), 1);
        assert!(grain_materials("ceramic,sand,sand", &mix, None, None, None, None).unwrap_err().to_string().contains("one per mixture component"));
        assert!(grain_materials("ceramic,granite", &mix, None, None, None, None).is_err());
    }
}
