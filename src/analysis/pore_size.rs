//! Pore sizes and capillary pressure.
//!
//! - **PSD:** the volume-weighted distribution of local thickness (maximal inscribed sphere radius
//!   covering each pore voxel), per radius bin, in voxels and physical units.
//! - **Drainage / imbibition:** S_w against the capillary radius r and P_c = 2σ cos θ / r.

use crate::error::{fail, Result};
use ndarray::Array3;
use rockvox_morphology::drainage::{drainage, saturation_curve, Face};
use rockvox_morphology::invasion::{drainage_sequence, imbibition_sequence, Invasion, Process};
use rockvox_morphology::thickness::{local_thickness, Radii};
use serde::Serialize;

/// Voxel squared distance to solid (isotropic unit voxels), non-periodic.
pub fn solid_distance2(pore: &Array3<bool>) -> Array3<f32> {
    let solid = pore.mapv(|p| !p);
    rockvox_morphology::distance::squared_distance(solid.view(), [1.0; 3], [false; 3])
}

#[derive(Clone, Debug, Serialize)]
pub struct PoreSizeDistribution {
    /// Radius bin edges' lower values, voxels (integer radii: each bin is one radius).
    pub radius_voxels: Vec<f64>,
    pub radius_um: Option<Vec<f64>>,
    /// Fraction of pore volume in each bin.
    pub volume_fraction: Vec<f64>,
    /// Width of every bin, voxels.
    pub bin_width_voxels: f64,
    pub mean_radius_voxels: f64,
    pub median_radius_voxels: f64,
    pub radii: &'static str,
}

impl PoreSizeDistribution {
    /// `radius_voxels,radius_um,volume_fraction` per bin (µm empty without a voxel size).
    pub fn csv(&self) -> String {
        let mut csv = String::from("radius_voxels,radius_um,volume_fraction\n");
        for (i, r) in self.radius_voxels.iter().enumerate() {
            let ru = self.radius_um.as_ref().map(|v| v[i].to_string()).unwrap_or_default();
            csv += &format!("{r},{ru},{}\n", self.volume_fraction[i]);
        }
        csv
    }
    /// Bars of the volume fraction at the bin centres, in µm when the voxel size (`voxel_um`) is
    /// known, else in voxels (PNG).
    pub fn bars_png(&self, voxel_um: Option<f64>) -> Vec<u8> {
        let w = self.bin_width_voxels;
        let (scale, xl) = match voxel_um {
            Some(u) => (u, "local thickness radius (µm)"),
            None => (1.0, "local thickness radius (voxels)"),
        };
        let x: Vec<f64> = self.radius_voxels.iter().map(|r| (r + w / 2.0) * scale).collect();
        crate::plots::bars_png(&x, &self.volume_fraction, &format!("Pore-size distribution (volume-weighted, {} radii)", self.radii), xl, "fraction of pore volume per bin")
    }
}

/// Capillary-pressure curves as CSV, a row per point:
/// `process,step,radius_voxels,radius_um,s_w,p_c_pa,p_c_psi` (empty where unknown).
pub fn capillary_csv(curves: &[&CapillaryCurve]) -> String {
    let mut csv = String::from("process,step,radius_voxels,radius_um,s_w,p_c_pa,p_c_psi\n");
    let f = |v: Option<f64>| v.map(|x| x.to_string()).unwrap_or_default();
    for c in curves {
        for p in &c.points {
            csv += &format!("{},{},{},{},{},{},{}\n", c.process, p.step.map(|s| s.to_string()).unwrap_or_default(), p.radius_voxels, f(p.radius_um), p.s_w, f(p.pc_pa), f(p.pc_psi));
        }
    }
    csv
}

/// Volume-weighted pore-size distribution from local thickness.
pub fn pore_size_distribution(lt: &Array3<f32>, pore: &Array3<bool>, voxel_um: Option<f64>, radii: Radii) -> PoreSizeDistribution {
    let vals: Vec<f32> = lt.iter().zip(pore.iter()).filter(|(_, &p)| p).map(|(&v, _)| v).collect();
    let n = vals.len().max(1) as f64;
    let rmax = vals.iter().cloned().fold(0.0f32, f32::max).ceil() as usize;
    // Integer radii: one bin per radius. Exact radii: bins of half a voxel (exact radii are
    // square roots of integers, so finer bins leave empty gaps at small radii).
    let w = if radii == Radii::Integer { 1.0 } else { 0.5 };
    let nb = ((rmax as f64) / w).ceil() as usize + 1;
    let mut counts = vec![0u64; nb];
    for &v in &vals {
        counts[((v as f64) / w).floor() as usize] += 1;
    }
    let radius_voxels: Vec<f64> = (0..nb).map(|i| i as f64 * w).collect();
    let mut sorted = vals.clone();
    sorted.sort_by(|a, b| a.partial_cmp(b).unwrap());
    PoreSizeDistribution {
        radius_um: voxel_um.map(|u| radius_voxels.iter().map(|r| r * u).collect()),
        volume_fraction: counts.iter().map(|&c| c as f64 / n).collect(),
        radius_voxels,
        bin_width_voxels: w,
        mean_radius_voxels: vals.iter().map(|&v| v as f64).sum::<f64>() / n,
        median_radius_voxels: sorted.get(sorted.len() / 2).copied().unwrap_or(0.0) as f64,
        radii: if radii == Radii::Integer { "integer" } else { "exact" },
    }
}

pub fn thickness(pore: &Array3<bool>, dist2: &Array3<f32>, radii: Radii) -> Array3<f32> {
    local_thickness(pore.view(), dist2, radii, [false; 3])
}

#[derive(Clone, Debug, Serialize)]
pub struct CapillaryCurve {
    pub process: &'static str,
    /// "invasion" (a sequence: a state at each step) or "sweep" (one state per integer radius).
    pub method: &'static str,
    pub inlets: Vec<String>,
    /// Outlet faces: with any, wetting fluid cut off from all of them is trapped.
    pub outlets: Vec<String>,
    /// Fraction of the pore space holding trapped wetting fluid at the end.
    pub trapped_fraction: f64,
    /// (radius in voxels, radius in µm, S_w, P_c in Pa, P_c in psi) for each radius.
    pub points: Vec<CurvePoint>,
    pub sigma_n_per_m: f64,
    pub contact_angle_deg: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct CurvePoint {
    pub radius_voxels: f64,
    pub radius_um: Option<f64>,
    pub s_w: f64,
    /// The invasion step of this state (invasion sequences only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub step: Option<u32>,
    #[serde(rename = "p_c_pa")]
    pub pc_pa: Option<f64>,
    #[serde(rename = "p_c_psi")]
    pub pc_psi: Option<f64>,
}

fn point(r: f64, s_w: f64, step: Option<u32>, voxel_m: Option<f64>, sigma: f64, theta: f64) -> CurvePoint {
    let rm = voxel_m.map(|d| r * d);
    let pc = rm.map(|rm| 2.0 * sigma * theta.cos() / rm);
    CurvePoint { radius_voxels: r, radius_um: rm.map(|m| m * 1e6), s_w, step, pc_pa: pc, pc_psi: pc.map(crate::units::pa_to_psi) }
}

fn curve(process: &'static str, inlets: Vec<String>, pts: Vec<(f32, f64)>, voxel_m: Option<f64>, sigma: f64, theta: f64) -> CapillaryCurve {
    CapillaryCurve {
        process,
        method: "sweep",
        inlets,
        outlets: Vec::new(),
        trapped_fraction: 0.0,
        points: pts
            .into_iter()
            .map(|(r, sw)| {
                point(r as f64, sw, None, voxel_m, sigma, theta)
            })
            .collect(),
        sigma_n_per_m: sigma,
        contact_angle_deg: theta.to_degrees(),
    }
}

/// Drainage from `inlets` (none: free, the pure opening). Returns the invasion-radius map and the
/// curve.
pub fn drainage_curve(pore: &Array3<bool>, dist2: &Array3<f32>, inlets: &[Face], voxel_m: Option<f64>, sigma: f64, theta: f64) -> Result<(Array3<f32>, CapillaryCurve)> {
    drainage_curve_with_outlets(pore, dist2, inlets, &[], voxel_m, sigma, theta)
}

/// Drainage from `inlets`; with `outlets`, wetting fluid cut off from every outlet face is
/// trapped (see `drainage_with_trapping`, tens of times slower than without).
pub fn drainage_curve_with_outlets(pore: &Array3<bool>, dist2: &Array3<f32>, inlets: &[Face], outlets: &[Face], voxel_m: Option<f64>, sigma: f64, theta: f64) -> Result<(Array3<f32>, CapillaryCurve)> {
    if !pore.iter().any(|&p| p) {
        fail!("no pore space: nothing to drain");
    }
    if !outlets.is_empty() && inlets.is_empty() {
        fail!("trapping needs inlet faces as well as outlets (free drainage has no invasion path)");
    }
    let (inv, trapped) = if outlets.is_empty() {
        (drainage(pore.view(), dist2, inlets), 0)
    } else {
        let t = rockvox_morphology::drainage::drainage_with_trapping(pore.view(), dist2, inlets, outlets);
        let n = t.trapped.iter().filter(|&&v| v).count();
        (t.radius, n)
    };
    let pts = saturation_curve(&inv, pore.view());
    let mut c = curve("drainage", inlets.iter().map(|f| format!("{f:?}")).collect(), pts, voxel_m, sigma, theta);
    c.outlets = outlets.iter().map(|f| format!("{f:?}")).collect();
    c.trapped_fraction = trapped as f64 / pore.iter().filter(|&&p| p).count() as f64;
    Ok((inv, c))
}

/// Imbibition without trapping, from the local thickness.
pub fn imbibition_curve(pore: &Array3<bool>, lt: &Array3<f32>, voxel_m: Option<f64>, sigma: f64, theta: f64) -> CapillaryCurve {
    let pts = saturation_curve(lt, pore.view());
    curve("imbibition", Vec::new(), pts, voxel_m, sigma, theta)
}

/// A label volume (1 solid, 2 wetting, 3 non-wetting) at a target wetting saturation: the
/// largest radius r whose drainage S_w is at or below the target puts the non-wetting phase in the
/// voxels invaded at ≥ r. Returns the labels and the S_w reached.
pub fn labels_at_saturation(pore: &Array3<bool>, invasion: &Array3<f32>, target_sw: f64) -> (Array3<u8>, f64) {
    let pts = saturation_curve(invasion, pore.view());
    let (r, sw) = pts.iter().copied().find(|&(_, sw)| sw <= target_sw).unwrap_or((f32::INFINITY, 1.0));
    let l = ndarray::Zip::from(pore).and(invasion).map_collect(|&p, &v| if !p { 1 } else if v >= r { 3 } else { 2 });
    (l, sw)
}

/// An invasion sequence with its curve (see [`rockvox_morphology::invasion`]).
pub struct InvasionResult {
    pub sequence: Invasion,
    pub curve: CapillaryCurve,
}

fn faces(f: &[Face]) -> Vec<String> {
    f.iter().map(|f| format!("{f:?}")).collect()
}

/// The curve of an invasion sequence at `points` pressures (0: every distinct pressure).
pub fn invasion_curve(seq: &Invasion, inlets: &[Face], outlets: &[Face], points: usize, voxel_m: Option<f64>, sigma: f64, theta: f64) -> CapillaryCurve {
    let pts = if points == 0 { seq.curve() } else { seq.curve_points(points) };
    CapillaryCurve {
        process: match seq.process {
            Process::Drainage => "drainage",
            Process::Imbibition => "imbibition",
        },
        method: "invasion",
        inlets: faces(inlets),
        outlets: faces(outlets),
        trapped_fraction: seq.trapped_voxels() as f64 / seq.pore_voxels().max(1) as f64,
        points: pts.iter().map(|p| point(p.radius_voxels, p.s_w, Some(p.step), voxel_m, sigma, theta)).collect(),
        sigma_n_per_m: sigma,
        contact_angle_deg: theta.to_degrees(),
    }
}

/// How an invasion runs and is reported: the faces the invading fluid enters by, the faces the
/// defending fluid leaves by (defending fluid cut off from all of them is trapped; none: no
/// trapping), the points of its curve (evenly in log P_c), and what turns an inscribed radius
/// into a capillary pressure, P_c = 2σ cos θ / r (no voxel size: no P_c, the curve is in 1/r).
#[derive(Clone, Debug, PartialEq)]
pub struct InvasionOptions {
    pub inlets: Vec<Face>,
    pub outlets: Vec<Face>,
    pub points: usize,
    /// Voxel edge (m).
    pub voxel_m: Option<f64>,
    /// Interfacial tension (N/m).
    pub sigma: f64,
    /// Contact angle through the wetting fluid (radians).
    pub theta: f64,
}

impl Default for InvasionOptions {
    /// Entry at x−, no trapping, 40 points, water–air (72 mN/m), fully wetting.
    fn default() -> Self {
        InvasionOptions { inlets: vec![Face::XMin], outlets: Vec::new(), points: 40, voxel_m: None, sigma: 0.072, theta: 0.0 }
    }
}

/// Drainage as an invasion sequence from `o.inlets`, trapping wetting fluid cut off from every
/// `o.outlets` face, starting with the non-wetting fluid in `held` (none: a primary drainage).
///
/// ```
/// use rockvox::analysis::pore_size::{invasion_drainage, InvasionOptions};
/// use rockvox_morphology::distance::squared_distance;
/// // A straight 5×5 channel along x through solid: the drainage front crosses it in one step.
/// let pore = ndarray::Array3::from_shape_fn((9, 9, 12), |(z, y, _)| (2..7).contains(&z) && (2..7).contains(&y));
/// let d2 = squared_distance(pore.mapv(|p| !p).view(), [1.0; 3], [false; 3]);
/// let r = invasion_drainage(&pore, &d2, None, &InvasionOptions::default()).unwrap();
/// assert!(r.sequence.s_w(r.sequence.steps()) < 0.5);
/// ```
pub fn invasion_drainage(pore: &Array3<bool>, dist2: &Array3<f32>, held: Option<&Array3<bool>>, o: &InvasionOptions) -> Result<InvasionResult> {
    let InvasionOptions { inlets, outlets, points, voxel_m, sigma, theta } = o;
    let (inlets, outlets, points, voxel_m, sigma, theta) = (&inlets[..], &outlets[..], *points, *voxel_m, *sigma, *theta);
    if !pore.iter().any(|&p| p) {
        fail!("no pore space: nothing to drain");
    }
    if inlets.is_empty() {
        fail!("an invasion needs at least one inlet face");
    }
    let mut sequence = drainage_sequence(pore.view(), dist2, inlets, held.map(|h| h.view()));
    sequence.trap(outlets);
    let curve = invasion_curve(&sequence, inlets, outlets, points, voxel_m, sigma, theta);
    Ok(InvasionResult { sequence, curve })
}

/// Imbibition as an invasion sequence: the wetting fluid enters at `o.inlets` and takes the
/// smallest accessible pores first (exact local thickness `lt`); non-wetting fluid cut off from
/// every `o.outlets` face is trapped. `held`: the voxels wetting at the start (after a drainage,
/// those it did not invade); none: a pore space full of non-wetting fluid.
pub fn invasion_imbibition(pore: &Array3<bool>, lt: &Array3<f32>, held: Option<&Array3<bool>>, o: &InvasionOptions) -> Result<InvasionResult> {
    let InvasionOptions { inlets, outlets, points, voxel_m, sigma, theta } = o;
    let (inlets, outlets, points, voxel_m, sigma, theta) = (&inlets[..], &outlets[..], *points, *voxel_m, *sigma, *theta);
    if !pore.iter().any(|&p| p) {
        fail!("no pore space: nothing to imbibe");
    }
    if inlets.is_empty() {
        fail!("an invasion needs at least one inlet face");
    }
    let mut sequence = imbibition_sequence(pore.view(), lt, inlets, held.map(|h| h.view()));
    sequence.trap(outlets);
    let curve = invasion_curve(&sequence, inlets, outlets, points, voxel_m, sigma, theta);
    Ok(InvasionResult { sequence, curve })
}

/// Whole invasion steps are kept as states when they end this close to a target S_w; otherwise
/// the crossing step is taken in part (see `Invasion::labels_at_s_w`).
pub const STATE_STEP_TOLERANCE: f64 = 1e-3;

/// The fluid labels (1 solid, 2 wetting, 3 non-wetting) of the sequence's state closest to the
/// target wetting saturation, the saturation reached and its step.
pub fn invasion_labels_at(seq: &Invasion, target_sw: f64) -> (Array3<u8>, f64, u32) {
    seq.labels_at_s_w(target_sw, STATE_STEP_TOLERANCE)
}

/// Primary drainage, imbibition and secondary drainage, each an invasion sequence starting from
/// the end state of the one before.
pub struct Cycle {
    pub primary: InvasionResult,
    pub imbibition: InvasionResult,
    pub secondary: InvasionResult,
    /// Wetting saturation left by the primary drainage (trapped and unreached).
    pub s_wi: f64,
    /// Non-wetting saturation left by the imbibition (trapped and unreached): the residual.
    pub s_nr: f64,
}

/// The drainage–imbibition cycle: the non-wetting fluid enters at `o.inlets` with the wetting
/// fluid leaving through `o.outlets`, then the wetting fluid is injected at the same inlets with
/// the non-wetting fluid leaving through the outlets, then the non-wetting fluid again. Trapping in
/// every branch (none without outlets).
/// `dist2` is the squared distance to solid and `lt` the exact local thickness, which a caller
/// that has them (a scene) passes on.
pub fn capillary_cycle(pore: &Array3<bool>, dist2: &Array3<f32>, lt: &Array3<f32>, o: &InvasionOptions) -> Result<Cycle> {
    let primary = invasion_drainage(pore, dist2, None, o)?;
    let wet = primary.sequence.defending_at_end();
    let imbibition = invasion_imbibition(pore, lt, Some(&wet), o)?;
    let nw = imbibition.sequence.defending_at_end();
    let secondary = invasion_drainage(pore, dist2, Some(&nw), o)?;
    let s_wi = primary.sequence.s_w(primary.sequence.steps());
    let s_nr = 1.0 - imbibition.sequence.s_w(imbibition.sequence.steps());
    Ok(Cycle { primary, imbibition, secondary, s_wi, s_nr })
}
