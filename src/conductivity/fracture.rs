//! A propped fracture at one stress: the faces after embedment, the pack between them as voxels,
//! and its conductivity from the single-phase LBM.
//!
//! Conductivity is the flow the fracture carries per unit pressure gradient and width of face,
//! times the viscosity: C = k_f W_f. The LBM's Darcy velocity is averaged over the whole simulated
//! height h (the faces' solid included), so C = k_domain · h whatever W_f is taken to be; the
//! fracture permeability reported is C / W_f with W_f the mean distance between the faces.

use crate::error::{fail, Error, Result, Within};
use crate::generate::voxelize::spheres_mask;
use crate::proppant::Stage;
use crate::units::{DARCY_M2, MD_FT_M3};
use ndarray::Array3;
use rockvox_dem::half_space::{contact_radius, surface, HalfSpace, Load};
use rockvox_dem::hertz_mindlin::e_star;
use rockvox_dem::huitt_mcglothlin::HuittMcGlothlin;
use rockvox_dem::Material;
use rockvox_io::sphere_list::SphereRow;
use rockvox_lbm::geometry::{FaceWalls, Sphere, SphereWalls, Union};
use rockvox_lbm::permeability::{permeability_tensor_with_walls, PermeabilityConfig};
use serde::Serialize;

/// The rock the fracture faces are cut in, and how grains embed in it.
#[derive(Clone, Debug, PartialEq)]
pub enum Rock {
    /// Faces that do not deform (the steel platens of a lab cell): no embedment.
    Rigid,
    /// Elastic half-space faces: the DEM presses grains into them by Hertz with this material's
    /// E and ν, and the faces' surfaces are the superposed pits ([`rockvox_dem::half_space`]).
    Elastic(Material),
    /// Faces rigid in the DEM, embedded afterwards by the empirical law.
    HuittMcGlothlin(HuittMcGlothlin),
}

impl Rock {
    /// `steel` (rigid), `sandstone` (E 19.3 GPa, ν 0.25, the seed's chapter 4), `shale` (its weak
    /// shale, E 2.25 GPa, ν 0.25), `tight-sandstone` (Huitt–McGlothlin B 2.92·10⁻⁵, m 0.555),
    /// `E=19.3GPa,nu=0.25`, or `B=2.92e-5,m=0.555`.
    pub fn parse(s: &str) -> Result<Rock> {
        let elastic = |e: f64, nu: f64| {
            let m = Material {
                name: "rock".into(),
                youngs_modulus: e,
                poisson_ratio: nu,
                ..Material::named("rock").expect("named rock")
            };
            m.validate().map(|_| Rock::Elastic(m)).map_err(Error::from)
        };
        match s.trim().to_ascii_lowercase().as_str() {
            "steel" | "rigid" => return Ok(Rock::Rigid),
            "sandstone" => return elastic(19.3e9, 0.25),
            "shale" => return elastic(2.25e9, 0.25),
            "tight-sandstone" => {
                return Ok(Rock::HuittMcGlothlin(HuittMcGlothlin::TIGHT_SANDSTONE))
            }
            _ => {}
        }
        let mut kv = std::collections::BTreeMap::new();
        for part in s.split(',') {
            let (k, v) = part.split_once('=').ok_or_else(|| Error::Invalid(format!("rock '{s}': '{part}' is not key=value; use steel, sandstone, shale, tight-sandstone, E=19.3GPa,nu=0.25 or B=2.92e-5,m=0.555")))?;
            kv.insert(k.trim().to_ascii_lowercase(), v.trim().to_string());
        }
        let num = |k: &str| -> Result<f64> {
            kv[k]
                .parse::<f64>()
                .map_err(|_| Error::Invalid(format!("rock '{s}': {k} = '{}' is not a number", kv[k])))
        };
        let keys: Vec<&str> = kv.keys().map(|k| k.as_str()).collect();
        match keys.as_slice() {
            ["e", "nu"] => elastic(
                crate::units::parse_pressure(&kv["e"]).within(|| format!("rock '{s}': E"))?,
                num("nu")?,
            ),
            ["b", "m"] => {
                let hm = HuittMcGlothlin {
                    b: num("b")?,
                    m: num("m")?,
                };
                hm.validate().map(|_| Rock::HuittMcGlothlin(hm)).map_err(Error::from)
            }
            _ => Err(Error::Invalid(format!(
                "rock '{s}': give E and nu (elastic faces) or B and m (Huitt–McGlothlin)"
            ))),
        }
    }

    /// The material the DEM gives the faces.
    pub fn dem_face(&self) -> Material {
        match self {
            Rock::Elastic(m) => m.clone(),
            _ => Material::named("steel").expect("named steel"),
        }
    }

    pub fn label(&self) -> String {
        match self {
            Rock::Rigid => "rigid (steel) faces".into(),
            Rock::Elastic(m) => format!(
                "elastic faces, E {:.3} GPa, ν {}",
                m.youngs_modulus / 1e9,
                m.poisson_ratio
            ),
            Rock::HuittMcGlothlin(h) => format!("Huitt–McGlothlin, B {:e}, m {}", h.b, h.m),
        }
    }
}

/// The two faces after embedment, sampled at the centres of an `n[0] × n[1]` column grid over the
/// face area; z in mm from the bottom face's undeformed plane.
#[derive(Clone, Debug)]
pub struct Faces {
    pub n: [usize; 2],
    pub bottom_mm: Vec<f64>,
    pub top_mm: Vec<f64>,
    /// Mean embedment per face (bottom, top), mm: pit depth under the grains.
    pub embedment_mm: [f64; 2],
    /// Elastic faces: the mean share of the pits' depth due to the neighbouring grains, mm.
    pub interaction_mm: f64,
    /// The embedment closed the fracture (Huitt–McGlothlin beyond its burial limit, or pits
    /// deeper than the pack): why. The face maps then hold nothing to flow through.
    pub closed: Option<String>,
}

impl Faces {
    /// Mean distance between the faces, mm.
    pub fn width_mm(&self) -> f64 {
        let m = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        m(&self.top_mm) - m(&self.bottom_mm)
    }
}

/// The faces of a compacted stage: `grains` holds the grain materials by name, `area_mm` the face
/// extent, `periodic` whether the sides wrap.
pub fn faces(
    rock: &Rock,
    st: &Stage,
    grains: &[Material],
    area_mm: [f64; 2],
    periodic: bool,
    n: [usize; 2],
) -> Result<Faces> {
    let h = st.record.height * 1e3;
    let cells = n[0] * n[1];
    let material = |name: &str| grains.iter().find(|m| m.name == name);
    match rock {
        Rock::Rigid => Ok(Faces {
            n,
            bottom_mm: vec![0.0; cells],
            top_mm: vec![h; cells],
            embedment_mm: [0.0; 2],
            interaction_mm: 0.0,
            closed: None,
        }),
        Rock::HuittMcGlothlin(hm) => {
            let area = area_mm[0] * area_mm[1] * 1e-6;
            let mut e = [0.0; 2];
            let mut closed = None;
            for side in 0..2 {
                let c = &st.faces[side];
                if c.is_empty() {
                    continue;
                }
                let stress = c.iter().map(|&(_, f)| f).sum::<f64>() / area;
                let d = c.iter().map(|&(g, _)| 2e-3 * st.rows[g].radius_mm).sum::<f64>() / c.len() as f64;
                let x = HuittMcGlothlin::load_per_grain_area(stress, c.len() as f64 / area, d);
                if x >= hm.limit() {
                    // Buried to the equator: no width is left between the faces.
                    closed = Some(format!(
                        "Huitt–McGlothlin (B {:e}, m {}) buries the grains at {:.0} psi: the load per grain area P_e/(nD²) on the {} face ({} grains touching) is {:.1} MPa, beyond the {:.1} MPa where the law's width reaches zero",
                        hm.b, hm.m, crate::units::pa_to_psi(st.record.target), ["bottom", "top"][side], c.len(), x / 1e6, hm.limit() / 1e6
                    ));
                }
                e[side] = hm.embedment(x, d) * 1e3;
            }
            if closed.is_none() && e[0] + e[1] >= h {
                closed = Some(format!("Huitt–McGlothlin (B {:e}, m {}) closes the fracture at {:.0} psi: embedment {:.4} + {:.4} mm exceeds the pack height {h:.4} mm", hm.b, hm.m, crate::units::pa_to_psi(st.record.target), e[0], e[1]));
            }
            Ok(Faces {
                n,
                bottom_mm: vec![e[0]; cells],
                top_mm: vec![h - e[1]; cells],
                embedment_mm: e,
                interaction_mm: 0.0,
                closed,
            })
        }
        Rock::Elastic(rm) => {
            let hs = HalfSpace::of(rm);
            let size = [area_mm[0] * 1e-3, area_mm[1] * 1e-3];
            let mut maps = [Vec::new(), Vec::new()];
            let (mut e, mut inter, mut count) = ([0.0; 2], 0.0, 0usize);
            for side in 0..2 {
                let mut loads = Vec::new();
                for &(g, f) in &st.faces[side] {
                    let r = &st.rows[g];
                    let gm = material(&r.material).ok_or_else(|| {
                        Error::Invalid(format!("grain material '{}' unknown to the embedment", r.material))
                    })?;
                    let a = contact_radius(f, r.radius_mm * 1e-3, e_star(gm, rm));
                    loads.push(Load {
                        at: [r.centre_mm[0] * 1e-3, r.centre_mm[1] * 1e-3],
                        force: f,
                        radius: a,
                    });
                }
                let mut s = surface(&hs, &loads, size, n, periodic);
                if !periodic && !s.u.is_empty() {
                    // Walled sides: still relative to the mean (the far-field closure is the formation's).
                    let mean = s.u.iter().sum::<f64>() / s.u.len() as f64;
                    s.u.iter_mut().for_each(|v| *v -= mean);
                    s.pits.iter_mut().for_each(|v| *v -= mean);
                }
                e[side] = s.mean_pit() * 1e3;
                inter += s.interaction.iter().sum::<f64>() * 1e3;
                count += s.interaction.len();
                maps[side] =
                    s.u.iter()
                        .map(|u| if side == 0 { -u * 1e3 } else { h + u * 1e3 })
                        .collect();
            }
            let [bottom_mm, top_mm] = maps;
            Ok(Faces {
                n,
                bottom_mm,
                top_mm,
                embedment_mm: e,
                interaction_mm: if count > 0 { inter / count as f64 } else { 0.0 },
                closed: None,
            })
        }
    }
}

/// The column grid across the face at about `voxel_mm`, and the voxel size it has: the size is
/// adjusted so that x holds a whole number of voxels (a periodic pack's period must; scaling the
/// pack to the grid instead would squeeze its grains together, which moved porosity by 0.01 at
/// 0.4 % scaling); y is scaled to its nearest whole number.
pub fn grid(area_mm: [f64; 2], voxel_mm: f64) -> ([usize; 2], f64) {
    let nx = (area_mm[0] / voxel_mm).round().max(1.0) as usize;
    let v = area_mm[0] / nx as f64;
    ([nx, (area_mm[1] / v).round().max(1.0) as usize], v)
}

/// The fracture as voxels: pore mask `[z][y][x]` with one solid layer below the lowest and above
/// the highest face point, and the surfaces for interpolated bounce-back.
pub struct Voxels {
    pub pore: Array3<bool>,
    pub spheres: SphereWalls,
    pub faces: FaceWalls,
    /// Voxel size, mm.
    pub voxel_mm: f64,
    /// Porosity of the space between the faces: pore voxels over the volume between them.
    pub porosity: f64,
}

/// Voxelize `rows` (mm, z from the bottom face's plane) between `faces` at `voxel_mm`; x and y
/// are scaled to the whole number of columns in `faces.n`.
pub fn voxelize(
    rows: &[SphereRow],
    area_mm: [f64; 2],
    periodic: bool,
    faces: &Faces,
    voxel_mm: f64,
) -> Result<Voxels> {
    let [nx, ny] = faces.n;
    if !(voxel_mm > 0.0 && voxel_mm.is_finite()) {
        fail!("voxel size {voxel_mm} mm must be positive");
    }
    let dmin = rows
        .iter()
        .map(|r| 2.0 * r.radius_mm)
        .fold(f64::INFINITY, f64::min);
    if dmin / voxel_mm < 4.0 {
        fail!("the smallest grain is {:.1} voxels across at {voxel_mm} mm: use a resolution below {:.4} mm (4 voxels per diameter at least)", dmin / voxel_mm, dmin / 4.0);
    }
    let lo = faces
        .bottom_mm
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min);
    let hi = faces
        .top_mm
        .iter()
        .copied()
        .fold(f64::NEG_INFINITY, f64::max);
    let nz_gap = ((hi - lo) / voxel_mm).ceil().max(1.0) as usize;
    let nz = nz_gap + 2;
    let voxels = nx as u128 * ny as u128 * nz as u128;
    // Mask, lattice and two f32 population copies: about 200 bytes per voxel at the peak.
    if voxels > 1 << 34 {
        fail!("{nx} × {ny} × {nz} voxels at {voxel_mm} mm is too many: use a coarser resolution or a smaller area");
    }
    rockvox_io::memory::ensure_fits(voxels as u64 * 200, &format!("the {nx} × {ny} × {nz} voxel fracture at {voxel_mm} mm and its flow solve (use a coarser resolution or a smaller area)"))?;
    // Voxel coordinates: voxel k spans z ∈ [k, k + 1); the face-space z (mm) maps to 1 + (z − lo)/v.
    let to_vz = |z_mm: f64| 1.0 + (z_mm - lo) / voxel_mm;
    let (sx, sy) = (nx as f64 / area_mm[0], ny as f64 / area_mm[1]);
    let spheres: Vec<Sphere> = rows
        .iter()
        .map(|r| Sphere {
            centre: [
                r.centre_mm[0] * sx,
                r.centre_mm[1] * sy,
                to_vz(r.centre_mm[2]),
            ],
            radius: r.radius_mm / voxel_mm,
        })
        .collect();
    let mut mask = spheres_mask([nz, ny, nx], &spheres, [periodic, periodic, false]);
    let bottom: Vec<f64> = faces.bottom_mm.iter().map(|&z| to_vz(z)).collect();
    let top: Vec<f64> = faces.top_mm.iter().map(|&z| to_vz(z)).collect();
    // Porosity over the true volume between the faces (Σ t − b), not over the voxel centres
    // between them: counting centres drops a partial layer at each face, where the grains
    // leave most space open, and moved porosity by 0.007 with the resolution.
    let (mut between, mut pore_between) = (0.0f64, 0usize);
    for j in 0..ny {
        for i in 0..nx {
            let (b, t) = (bottom[j * nx + i], top[j * nx + i]);
            between += t - b;
            for k in 0..nz {
                let zc = k as f64 + 0.5;
                if zc < b || zc > t {
                    mask[[k, j, i]] = true;
                } else {
                    pore_between += !mask[[k, j, i]] as usize;
                }
            }
        }
    }
    let pore = mask.mapv(|s| !s);
    Ok(Voxels {
        pore,
        spheres: SphereWalls::new(
            spheres,
            [nx as f64, ny as f64, nz as f64],
            [periodic, periodic, false],
        ),
        faces: FaceWalls::new([nx, ny], bottom, top)?,
        voxel_mm,
        porosity: pore_between as f64 / between.max(1e-300),
    })
}

/// Conductivity along the fracture plane.
#[derive(Clone, Debug, Serialize)]
pub struct Conductivity {
    /// Along x and y, m³ (k_f W_f).
    pub c_m3: [f64; 2],
    pub c_md_ft: [f64; 2],
    /// Fracture permeability C / W_f, darcy.
    pub k_darcy: [f64; 2],
    pub width_mm: f64,
    /// Equivalent grain diameter of the voxels, 6(1 − φ)V/S, mm.
    pub de_mm: f64,
    pub seconds: f64,
    pub steps: [u64; 2],
    pub voxels: usize,
    pub bounce_back: &'static str,
}

impl Conductivity {
    /// The mean of x and y, md-ft.
    pub fn md_ft(&self) -> f64 {
        0.5 * (self.c_md_ft[0] + self.c_md_ft[1])
    }
}

/// Run the LBM along x and y through `vox` and read conductivity; `width_mm` the mean face
/// distance; `lateral_walls` puts solid walls on the sides normal to the other lateral axis.
pub fn conductivity(
    vox: &Voxels,
    width_mm: f64,
    lateral_walls: bool,
    cfg: &PermeabilityConfig,
) -> Result<Conductivity> {
    let t0 = std::time::Instant::now();
    let walls = Union(vec![&vox.spheres, &vox.faces]);
    let v_m = vox.voxel_mm * 1e-3;
    let cfg = PermeabilityConfig {
        walls: lateral_walls,
        ..cfg.clone()
    };
    let (res, _) =
        permeability_tensor_with_walls(&vox.pore, Some(&walls), &[0, 1], Some(v_m), &cfg, false)?;
    let h_m = vox.pore.dim().0 as f64 * v_m;
    let mut c = [0.0; 2];
    let mut steps = [0; 2];
    for (i, r) in res.axes.iter().enumerate() {
        c[i] = r.k_column[r.axis] * v_m * v_m * h_m;
        steps[i] = r.steps;
    }
    Ok(Conductivity {
        c_m3: c,
        c_md_ft: c.map(|x| x / MD_FT_M3),
        k_darcy: c.map(|x| x / (width_mm * 1e-3) / DARCY_M2),
        width_mm,
        de_mm: res.equivalent_diameter * vox.voxel_mm,
        seconds: t0.elapsed().as_secs_f64(),
        steps,
        voxels: vox.pore.len(),
        bounce_back: res.bounce_back,
    })
}
