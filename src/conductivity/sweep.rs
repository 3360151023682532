//! A conductivity sweep: per areal concentration one DEM pack, compacted once through the stress
//! list; at each stress the faces are embedded, the fracture voxelized and its conductivity
//! computed. Points already computed (from an earlier, interrupted run) are passed in and kept; a
//! concentration whose stresses are all done is not packed again.

use crate::error::{Result, Within};
use rockvox_io::ParseError;
use super::fracture::{conductivity, faces, grid, voxelize, Faces, Rock, Voxels};
use super::landmarks::{landmarks, Landmarks};
use crate::proppant::{self, PackResult, PackRun, Stage};
use crate::units::{pa_to_psi, LB_PER_FT2_KG_M2};
use rockvox_dem::compaction::Programme;
use rockvox_dem::proppant_pack::{full_monolayer_concentration, Amount, Lateral, PackSpec};
use rockvox_lbm::permeability::PermeabilityConfig;
use serde::{Deserialize, Serialize};

/// What a sweep runs.
#[derive(Clone, Debug)]
pub struct Sweep {
    /// The pack; its amount is replaced by each concentration and its face material by the rock's.
    pub spec: PackSpec,
    /// Areal concentrations, kg/m².
    pub concentrations: Vec<f64>,
    /// Seating and the stresses, ascending.
    pub programme: Programme,
    pub rock: Rock,
    /// Voxel size asked for, mm (adjusted to a whole number across the face, see [`grid`]).
    pub voxel_mm: f64,
    pub perm: PermeabilityConfig,
}

/// One point of the curves.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Point {
    pub concentration_lb_ft2: f64,
    pub stress_psi: f64,
    pub grains: usize,
    pub monolayer: bool,
    /// Porosity of the pack between the undeformed faces (DEM, exact sphere volumes).
    pub dem_porosity: f64,
    /// Distance between the DEM's face planes, mm.
    pub height_mm: f64,
    /// Mean embedment per face (bottom, top), mm.
    pub embedment_mm: [f64; 2],
    /// Elastic faces: mean share of a pit's depth from the neighbouring grains, mm.
    pub interaction_mm: f64,
    /// Mean distance between the embedded faces, mm.
    pub width_mm: f64,
    /// Porosity of the voxels between the faces.
    pub porosity: f64,
    /// Fracture permeability along x and y, darcy.
    pub k_darcy: [f64; 2],
    /// Conductivity along x and y, md-ft, and their mean.
    pub conductivity_xy_md_ft: [f64; 2],
    pub conductivity_md_ft: f64,
    /// The mean conductivity in darcy-metres (1 md-ft = 3.048·10⁻⁴ D·m).
    #[serde(default)]
    pub conductivity_d_m: f64,
    /// Equivalent grain diameter 6(1 − φ)V/S of the voxels, mm, and k/D_e² (seed eq. 4.5).
    pub de_mm: f64,
    pub k_over_de2: f64,
    pub voxel_mm: f64,
    pub voxels: usize,
    pub lbm_seconds: f64,
    /// DEM time of the whole concentration (packing and every stage).
    pub dem_seconds: f64,
    /// The embedment closed the fracture (Huitt–McGlothlin beyond its burial limit): width,
    /// porosity, permeability and conductivity are 0, and no flow was run.
    #[serde(default)]
    pub closed: bool,
}

impl Point {
    pub fn is(&self, concentration_lb_ft2: f64, stress_psi: f64) -> bool {
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * a.abs().max(b.abs());
        close(self.concentration_lb_ft2, concentration_lb_ft2) && close(self.stress_psi, stress_psi)
    }
}

/// Run the sweep. `done` holds points from an earlier run of the same settings; `on_point` sees
/// each point as it is finished (to write the curves as they grow); `progress` a status line.
/// Returns every point, earlier ones included, sorted by stress then concentration.
pub fn run(sw: &Sweep, done: &[Point], mut progress: impl FnMut(&str), mut on_point: impl FnMut(&[Point]) -> Result<()>) -> Result<Vec<Point>> {
    sw.programme.validate()?;
    let mut points: Vec<Point> = done.to_vec();
    for &c in &sw.concentrations {
        let c_lb = c / LB_PER_FT2_KG_M2;
        let missing = sw.programme.stresses.iter().any(|&s| !points.iter().any(|p| p.is(c_lb, pa_to_psi(s))));
        if !missing {
            continue;
        }
        let (res, job) = pack(sw, c, |m| progress(&format!("{c_lb} lb/ft²: {m}"))).within(|| format!("{c_lb} lb/ft²"))?;
        let facts = PackFacts { grains: res.grains, monolayer: res.monolayer, dem_seconds: res.seconds };
        for st in res.snapshots.iter().skip(1) {
            let s_psi = pa_to_psi(st.record.target);
            if points.iter().any(|p| p.is(c_lb, s_psi)) {
                continue;
            }
            progress(&format!("{c_lb} lb/ft² at {s_psi:.0} psi: embedment, voxels, flow"));
            points.push(point(sw, &job.spec, st, &facts).within(|| format!("{c_lb} lb/ft² at {s_psi:.0} psi"))?);
            sort(&mut points);
            on_point(&points)?;
        }
    }
    sort(&mut points);
    Ok(points)
}

/// Pack and compact the sweep's grains at concentration `c` (kg/m²) against the rock's faces.
pub fn pack(sw: &Sweep, c: f64, progress: impl FnMut(&str)) -> Result<(PackResult, PackRun)> {
    let spec = PackSpec { amount: Amount::Concentration(c), wall: sw.rock.dem_face(), ..sw.spec.clone() };
    let job = PackRun { spec, programme: sw.programme.clone() };
    proppant::run(&job, progress).map(|r| (r, job))
}

/// The faces of stage `st` after embedment and the fracture between them as voxels, at the
/// sweep's resolution fitted to the face.
/// A closed fracture is refused ([`point`] records it instead).
pub fn fracture(sw: &Sweep, spec: &PackSpec, st: &Stage) -> Result<(Faces, Voxels)> {
    let f = embedded_faces(sw, spec, st)?;
    if let Some(why) = &f.closed {
        return Err(crate::error::Error::Invalid(format!("{why}: there is no fracture left to voxelize; use elastic faces (--rock E=..,nu=..), a denser pack or a lower stress")));
    }
    let vox = voxels(sw, spec, st, &f)?;
    Ok((f, vox))
}

fn embedded_faces(sw: &Sweep, spec: &PackSpec, st: &Stage) -> Result<Faces> {
    let area_mm = [spec.area[0] * 1e3, spec.area[1] * 1e3];
    let (n, _) = grid(area_mm, sw.voxel_mm);
    faces(&sw.rock, st, &spec.materials, area_mm, spec.lateral == Lateral::Periodic, n)
}

fn voxels(sw: &Sweep, spec: &PackSpec, st: &Stage, f: &Faces) -> Result<Voxels> {
    let area_mm = [spec.area[0] * 1e3, spec.area[1] * 1e3];
    let (_, voxel_mm) = grid(area_mm, sw.voxel_mm);
    voxelize(&st.rows, area_mm, spec.lateral == Lateral::Periodic, f, voxel_mm)
}

/// What a point records of its pack.
#[derive(Clone, Copy, Debug)]
pub struct PackFacts {
    pub grains: usize,
    pub monolayer: bool,
    pub dem_seconds: f64,
}

/// One point: the fracture of compaction stage `st` of the pack `spec` embedded, voxelized and
/// flowed through.
/// A fracture the embedment closed is a point of zero width and conductivity, marked `closed`.
pub fn point(sw: &Sweep, spec: &PackSpec, st: &Stage, facts: &PackFacts) -> Result<Point> {
    let f = embedded_faces(sw, spec, st)?;
    let concentration_lb_ft2 = match spec.amount {
        Amount::Concentration(c) => c / LB_PER_FT2_KG_M2,
        _ => f64::NAN,
    };
    // What the DEM gives; the flow's fields stay 0 where the embedment closed the fracture.
    let (_, voxel_mm) = grid([spec.area[0] * 1e3, spec.area[1] * 1e3], sw.voxel_mm);
    let closed = Point {
        concentration_lb_ft2,
        stress_psi: pa_to_psi(st.record.target),
        grains: facts.grains,
        monolayer: facts.monolayer,
        dem_porosity: st.record.porosity,
        height_mm: st.record.height * 1e3,
        embedment_mm: f.embedment_mm,
        interaction_mm: 0.0,
        width_mm: 0.0,
        porosity: 0.0,
        k_darcy: [0.0; 2],
        conductivity_xy_md_ft: [0.0; 2],
        conductivity_md_ft: 0.0,
        conductivity_d_m: 0.0,
        de_mm: 0.0,
        k_over_de2: 0.0,
        voxel_mm,
        voxels: 0,
        lbm_seconds: 0.0,
        dem_seconds: facts.dem_seconds,
        closed: true,
    };
    if f.closed.is_some() {
        return Ok(closed);
    }
    let vox = voxels(sw, spec, st, &f)?;
    let periodic = spec.lateral == Lateral::Periodic;
    let w = f.width_mm();
    let k = conductivity(&vox, w, !periodic, &sw.perm)?;
    let k_mean = 0.5 * (k.k_darcy[0] + k.k_darcy[1]) * crate::units::DARCY_M2;
    Ok(Point {
        interaction_mm: f.interaction_mm,
        width_mm: w,
        porosity: vox.porosity,
        k_darcy: k.k_darcy,
        conductivity_xy_md_ft: k.c_md_ft,
        conductivity_md_ft: k.md_ft(),
        conductivity_d_m: k.md_ft() * crate::units::MD_FT_M3 / crate::units::DARCY_M_M3,
        de_mm: k.de_mm,
        k_over_de2: k_mean / (k.de_mm * 1e-3).powi(2),
        voxel_mm: vox.voxel_mm,
        voxels: k.voxels,
        lbm_seconds: k.seconds,
        closed: false,
        ..closed
    })
}

fn sort(p: &mut [Point]) {
    p.sort_by(|a, b| {
        a.stress_psi
            .total_cmp(&b.stress_psi)
            .then(a.concentration_lb_ft2.total_cmp(&b.concentration_lb_ft2))
    });
}

/// The grains' diameter of mean volume, (mean d³)^{1/3}, and density, each weighted by the
/// components' mass shares: m, kg/m³.
pub fn mean_grain(spec: &PackSpec) -> (f64, f64) {
    let (mut d, mut rho, mut w) = (0.0, 0.0, 0.0);
    for c in &spec.components {
        d += c.mass_share * c.diameters.mean_cube().cbrt();
        rho += c.mass_share * spec.materials[c.material].density;
        w += c.mass_share;
    }
    (d / w, rho / w)
}

/// The full-monolayer concentration of a sweep's grains ([`mean_grain`]), lb/ft².
pub fn full_monolayer_lb_ft2(spec: &PackSpec) -> f64 {
    let (d, rho) = mean_grain(spec);
    full_monolayer_concentration(d, rho) / LB_PER_FT2_KG_M2
}

/// Resolution presets, by use, as voxels per mean grain diameter. Measured on 20/40 ceramic
/// (docs/conductivity.md, "The resolution trade"): against 32 voxels per diameter, 12 was within
/// 6 % and 20 within 1 %.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Preset {
    Screening,
    Design,
    Publication,
}

impl Preset {
    pub fn voxels_per_diameter(self) -> f64 {
        match self {
            Preset::Screening => 12.0,
            Preset::Design => 20.0,
            Preset::Publication => 32.0,
        }
    }
    /// The voxel size for `spec`'s grains, mm.
    pub fn voxel_mm(self, spec: &PackSpec) -> f64 {
        mean_grain(spec).0 * 1e3 / self.voxels_per_diameter()
    }
}

impl std::str::FromStr for Preset {
    type Err = ParseError;
    fn from_str(s: &str) -> Result<Self, ParseError> {
        match s {
            "screening" => Ok(Preset::Screening),
            "design" => Ok(Preset::Design),
            "publication" => Ok(Preset::Publication),
            o => Err(ParseError(format!("preset '{o}' must be screening, design or publication"))),
        }
    }
}

/// Landmarks per stress: `(stress psi, landmarks)`.
pub fn landmarks_per_stress(points: &[Point], full_monolayer: f64) -> Vec<(f64, Landmarks)> {
    let mut stresses: Vec<f64> = points.iter().map(|p| p.stress_psi).collect();
    stresses.sort_by(f64::total_cmp);
    stresses.dedup_by(|a, b| (*a - *b).abs() < 1e-9 * b.abs());
    stresses
        .into_iter()
        .map(|s| {
            let curve: Vec<(f64, f64)> = points
                .iter()
                .filter(|p| (p.stress_psi - s).abs() < 1e-9 * s)
                .map(|p| (p.concentration_lb_ft2, p.conductivity_md_ft))
                .collect();
            (s, landmarks(&curve, full_monolayer))
        })
        .collect()
}
