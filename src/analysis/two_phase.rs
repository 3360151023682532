//! Two-phase runs on volumes: the initial fluid distribution (a target saturation by
//! morphological drainage, or the wetting/non-wetting labels of the volume itself), and the
//! files a run writes. The simulation is `rockvox_lbm::two_phase`.

use crate::error::{fail, Result};
use crate::analysis::pore_size::{labels_at_saturation, solid_distance2};
use ndarray::Array3;
use rockvox_io::{Legend, Metadata, Phase, Volume, VoxelData, WriteOptions};
use rockvox_lbm::two_phase::{AngleMap, AngleSource, MeasuredAngles, MixedWettability, TwoPhaseResult, WettabilityUnit};
use rockvox_morphology::drainage::Face;
use rockvox_morphology::invasion::Invasion;

/// Contact angles measured at points, from a CSV whose header names `x`, `y`, `z` (voxel
/// coordinates of the simulated image) and `theta_deg`, such as the `contact_points.csv` that
/// `rockvox analyze contact-angle` writes.
pub fn read_contact_points(path: &std::path::Path) -> Result<MeasuredAngles> {
    let what = path.display();
    let text = std::fs::read_to_string(path).map_err(|e| crate::error::Error::Invalid(format!("{what}: cannot read the contact points: {e}")))?;
    let mut lines = text.lines().filter(|l| !l.trim().is_empty());
    let header: Vec<&str> = lines.next().unwrap_or("").split(',').map(str::trim).collect();
    let col = |name: &str| -> Result<usize> {
        match header.iter().position(|h| *h == name) {
            Some(c) => Ok(c),
            None => fail!("{what}: no column '{name}' in the header {header:?}; write x,y,z,theta_deg (voxel coordinates and degrees), as `rockvox analyze contact-angle` does"),
        }
    };
    let (cx, cy, cz, ct) = (col("x")?, col("y")?, col("z")?, col("theta_deg")?);
    let (mut points, mut angles_deg) = (Vec::new(), Vec::new());
    for (n, line) in lines.enumerate() {
        let v: Vec<&str> = line.split(',').map(str::trim).collect();
        let num = |c: usize| -> Result<f64> {
            match v.get(c).and_then(|s| s.parse::<f64>().ok()).filter(|x| x.is_finite()) {
                Some(x) => Ok(x),
                None => fail!("{what}: line {}: '{line}' needs numbers in columns x, y, z and theta_deg", n + 2),
            }
        };
        points.push([num(cx)?, num(cy)?, num(cz)?]);
        angles_deg.push(num(ct)?);
    }
    if points.is_empty() {
        fail!("{what}: no contact points below the header");
    }
    Ok(MeasuredAngles { points, angles_deg })
}

/// A dense contact-angle map: a volume (TIFF, raw, NumPy, HDF5) of the simulated image's grid
/// holding an angle in degrees per voxel, any sample type; values outside 0–180° (255 in a
/// byte image, NaN) mean none ([`AngleMap`]).
pub fn read_angle_map(path: &std::path::Path) -> Result<AngleMap> {
    let v = rockvox_io::read_volume(path, &rockvox_io::ReadOptions::default())?;
    let [nz, ny, nx] = v.shape();
    let angles_deg: Vec<f32> = match &v.data {
        VoxelData::U8(a) => a.iter().map(|&x| x as f32).collect(),
        VoxelData::U16(a) => a.iter().map(|&x| x as f32).collect(),
        VoxelData::F32(a) => a.iter().cloned().collect(),
    };
    Ok(AngleMap { shape: [nz, ny, nx], angles_deg })
}

/// Where a mixed-wet solid's angles come from, as a user gives them.
#[derive(Clone, Copy, Debug, Default)]
pub struct WettabilityInput<'a> {
    /// `"MIN:MAX"` degrees, drawn uniformly.
    pub range: Option<&'a str>,
    /// Measured points ([`read_contact_points`]).
    pub points: Option<&'a std::path::Path>,
    /// A dense per-voxel map ([`read_angle_map`]).
    pub map: Option<&'a std::path::Path>,
}

/// Mixed wettability from a user's settings (one of a range, measured points or a map), one
/// angle per `per` unit; none: `None` (one angle everywhere).
pub fn mixed_wettability(input: WettabilityInput, per: WettabilityUnit, seed: u64) -> Result<Option<MixedWettability>> {
    match (input.range, input.points, input.map) {
        (None, None, None) => Ok(None),
        (Some(r), None, None) => {
            let Some((lo, hi)) = r.split_once(':') else { fail!("contact-angle range '{r}': write MIN:MAX in degrees, e.g. 8.6:104.2") };
            let num = |v: &str| -> Result<f64> {
                match v.trim().parse::<f64>() {
                    Ok(x) => Ok(x),
                    Err(_) => fail!("contact-angle range '{r}': '{v}' is not a number of degrees"),
                }
            };
            Ok(Some(MixedWettability::uniform(num(lo)?, num(hi)?, per, seed)))
        }
        (None, Some(f), None) => Ok(Some(MixedWettability { source: AngleSource::Measured(read_contact_points(f)?), per, seed })),
        (None, None, Some(f)) => Ok(Some(MixedWettability { source: AngleSource::Map(read_angle_map(f)?), per, seed })),
        _ => fail!("give one of a contact-angle range, measured contact points or a contact-angle map, not several"),
    }
}

/// Where each fluid starts.
#[derive(Clone, Debug, serde::Serialize)]
pub struct InitialState {
    /// True where the non-wetting fluid starts (pore voxels only).
    #[serde(skip)]
    pub nonwetting: Array3<bool>,
    /// The wetting saturation reached (the target is met as closely as the radii allow).
    pub s_w: f64,
    /// How it was made.
    pub method: String,
}

/// How a target saturation's state is made.
#[derive(Clone, Debug, PartialEq)]
pub enum InitMethod {
    /// Drainage as an invasion sequence from the `inlets` faces: the state closest to the
    /// target, to within one step (on a real rock, within 0.005 of any S_w). Wetting fluid cut
    /// off from every `outlets` face stays where it is (trapping; no outlets: none), so the
    /// drainage ends at an irreducible S_wi.
    Invasion { inlets: Vec<Face>, outlets: Vec<Face> },
    /// Imbibition (the displacement reversed): a primary drainage from the `inlets` to its end,
    /// then the wetting fluid back in through the same faces, thinnest places first, as in the
    /// capillary cycle's second branch ([`crate::analysis::pore_size::capillary_cycle`]).
    /// Fluid cut off from every `outlets` face is trapped in both: the non-wetting fluid left
    /// behind sets the imbibition's residual S_nr.
    Imbibition { inlets: Vec<Face>, outlets: Vec<Face> },
    /// The non-wetting fluid in the largest pores anywhere: an opening with integer radii (one
    /// state per radius, so far from a target between two radii).
    Opening,
}

impl InitMethod {
    /// Drainage from `inlet`, trapping through the face across from it when `trapping`.
    pub fn drainage(inlet: Face, trapping: bool) -> Self {
        InitMethod::Invasion { inlets: vec![inlet], outlets: if trapping { vec![inlet.opposite()] } else { Vec::new() } }
    }
    /// Imbibition after a primary drainage from `inlet`, trapping through the face across from
    /// it when `trapping`.
    pub fn imbibition(inlet: Face, trapping: bool) -> Self {
        InitMethod::Imbibition { inlets: vec![inlet], outlets: if trapping { vec![inlet.opposite()] } else { Vec::new() } }
    }
}

/// How far an invasion state's S_w may lie from its target before the target counts as out of
/// the sequence's reach (a trapped residual, or pores no ball enters): a step of a sequence
/// on a real rock moves S_w by less than 0.005.
pub const STATE_REACH_TOL: f64 = 0.02;

/// The initial state at `target_sw` made by `method`, or, with no target, the volume's own
/// wetting (2) and non-wetting (3) labels. `dist2` is the squared distance to solid where the
/// caller has it (a scene computes it once for every stage); otherwise it is computed here.
pub fn initial_state(vol: &Volume, pore: &Array3<bool>, target_sw: Option<f64>, method: &InitMethod, dist2: Option<&Array3<f32>>) -> Result<InitialState> {
    match target_sw {
        Some(sw) => Ok(initial_states(pore, &[sw], method, dist2)?.remove(0)),
        None => labelled_state(vol, pore),
    }
}

/// The states at several targets from one drainage or imbibition (one sequence, or one
/// opening), in order. A target an invasion cannot reach (below a drainage's trapped S_wi,
/// above an imbibition's 1 − S_nr: more than [`STATE_REACH_TOL`] from the nearest state) is an
/// error that names the range it reaches.
pub fn initial_states(pore: &Array3<bool>, targets: &[f64], method: &InitMethod, dist2: Option<&Array3<f32>>) -> Result<Vec<InitialState>> {
    if !pore.iter().any(|&p| p) {
        fail!("no pore voxel: a two-phase run needs pore space");
    }
    if let Some(sw) = targets.iter().find(|t| !(0.0..=1.0).contains(*t)) {
        fail!("--sw {sw}: a saturation must lie between 0 and 1");
    }
    let own;
    let d2 = match dist2 {
        Some(d) => d,
        None => {
            own = solid_distance2(pore);
            &own
        }
    };
    use crate::analysis::pore_size::{invasion_drainage, invasion_imbibition, InvasionOptions};
    // The capillary commands' own branches (`analyze drainage|cycle`), so a state here is the
    // state they write at the same S_w.
    let branch = |inlets: &[Face], outlets: &[Face]| InvasionOptions { inlets: inlets.to_vec(), outlets: outlets.to_vec(), points: 2, ..InvasionOptions::default() };
    match method {
        InitMethod::Invasion { inlets, outlets } => {
            let seq = invasion_drainage(pore, d2, None, &branch(inlets, outlets))?.sequence;
            let what = if outlets.is_empty() { format!("drainage as an invasion sequence from {inlets:?}") } else { format!("drainage as an invasion sequence from {inlets:?}, trapping toward {outlets:?}") };
            let fix = if outlets.is_empty() { "no ball of the pore space reaches the rest: give targets within the range" } else { "the rest is wetting fluid trapped behind the front: give targets within the range, or drop the trapping" };
            states_from_sequence(&seq, targets, &what, "--sw", fix)
        }
        InitMethod::Imbibition { inlets, outlets } => {
            let wet = invasion_drainage(pore, d2, None, &branch(inlets, outlets))?.sequence.defending_at_end();
            let lt = crate::analysis::pore_size::thickness(pore, d2, rockvox_morphology::thickness::Radii::Exact);
            let seq = invasion_imbibition(pore, &lt, Some(&wet), &branch(inlets, outlets))?.sequence;
            let what = if outlets.is_empty() { format!("imbibition from {inlets:?} after a primary drainage") } else { format!("imbibition from {inlets:?} after a primary drainage, trapping toward {outlets:?}") };
            let fix = if outlets.is_empty() { "give targets within the range" } else { "beyond it the fluids are trapped (S_wi of the drainage, S_nr of the imbibition): give targets within the range, or drop the trapping" };
            states_from_sequence(&seq, targets, &what, "--sw", fix)
        }
        InitMethod::Opening => {
            let inv = rockvox_morphology::drainage::drainage(pore.view(), d2, &[]);
            Ok(targets
                .iter()
                .map(|&sw| {
                    let (l, got) = labels_at_saturation(pore, &inv, sw);
                    InitialState { nonwetting: l.mapv(|v| v == 3), s_w: got, method: format!("morphological drainage (opening, integer radii) to S_w = {got:.4}, target {sw}") }
                })
                .collect())
        }
    }
}

/// The volume's own fluid labels as the initial state.
pub fn labelled_state(vol: &Volume, pore: &Array3<bool>) -> Result<InitialState> {
    let n = pore.iter().filter(|&&p| p).count();
    if n == 0 {
        fail!("no pore voxel: a two-phase run needs pore space");
    }
    let legend = vol.legend()?;
    let Some(code) = legend.label_of(&Phase::NonWetting) else {
        fail!("the volume has no non-wetting label (legend: {legend:?}); give --sw S for a morphological initial state, or label the fluids 2 = wetting, 3 = non-wetting");
    };
    let a = vol.label_data()?;
    let nw = ndarray::Zip::from(a).and(pore).map_collect(|&v, &p| p && v == code);
    let s_w = 1.0 - nw.iter().filter(|&&v| v).count() as f64 / n as f64;
    Ok(InitialState { nonwetting: nw, s_w, method: format!("the volume's fluid labels (S_w = {s_w:.4})") })
}

/// The states of an invasion sequence closest to each of `targets`, refusing a target more than
/// [`STATE_REACH_TOL`] from every state: beyond the sequence's range (a trapped residual, pores
/// no ball enters), named with the range and `fix`, or jumped over by one of its steps. `key`
/// names the setting in the message (`--sw`, or a scene's `sw`); `what` names the sequence.
pub fn states_from_sequence(seq: &Invasion, targets: &[f64], what: &str, key: &str, fix: &str) -> Result<Vec<InitialState>> {
    let (a, b) = (seq.s_w(0), seq.s_w(seq.steps()));
    let (lo, hi) = (a.min(b), a.max(b));
    let mut out = Vec::with_capacity(targets.len());
    for &sw in targets {
        let st = state_from_sequence(seq, sw, what);
        if (st.s_w - sw).abs() > STATE_REACH_TOL {
            if (lo..=hi).contains(&sw) {
                fail!("{key} {sw}: the nearest state of the {what} is S_w {:.3} (one of its steps jumps over the target, as on a small sample); give a target nearer a state, or a larger sample", st.s_w);
            }
            fail!("{key} {sw}: the {what} reaches S_w {lo:.3} to {hi:.3} only; {fix}");
        }
        out.push(st);
    }
    Ok(out)
}

/// The state of an invasion sequence (drainage, imbibition or a branch of the cycle) closest to
/// `target_sw`; `what` names the sequence in the state's description.
pub fn state_from_sequence(seq: &Invasion, target_sw: f64, what: &str) -> InitialState {
    let (l, got, step) = crate::analysis::pore_size::invasion_labels_at(seq, target_sw);
    InitialState { nonwetting: l.mapv(|v| v == 3), s_w: got, method: format!("{what}, step {step}: S_w = {got:.4}, target {target_sw}") }
}

/// The state at `target_sw` reached from another state (`nonwetting`, a previous point's steady
/// distribution) by invasion from its own interfaces: drainage from the non-wetting region
/// (largest inscribed balls first) when the target is drier, imbibition from the wetting region
/// (thinnest places first) when it is wetter ([`rockvox_morphology::invasion::drainage_from_held`],
/// [`rockvox_morphology::invasion::imbibition_from_held`]). The fluids keep the arrangement the
/// flow gave them, and only the change of saturation is placed by the rule. `dist2` (squared
/// distance to solid) and `thickness` (exact local thickness) are computed where not given.
pub fn continued_state(pore: &Array3<bool>, nonwetting: &Array3<bool>, target_sw: f64, dist2: Option<&Array3<f32>>, thickness: Option<&Array3<f32>>) -> Result<InitialState> {
    use rockvox_morphology::invasion::{drainage_from_held, imbibition_from_held};
    if !(0.0..=1.0).contains(&target_sw) {
        fail!("--sw {target_sw}: a saturation must lie between 0 and 1");
    }
    let n = pore.iter().filter(|&&p| p).count();
    if n == 0 {
        fail!("no pore voxel: a two-phase run needs pore space");
    }
    let nw = ndarray::Zip::from(pore).and(nonwetting).map_collect(|&p, &w| p && w);
    let s_w = 1.0 - nw.iter().filter(|&&v| v).count() as f64 / n as f64;
    let own_d2;
    let d2 = match dist2 {
        Some(d) => d,
        None => {
            own_d2 = solid_distance2(pore);
            &own_d2
        }
    };
    if target_sw <= s_w {
        let seq = drainage_from_held(pore.view(), d2, nw.view());
        Ok(state_from_sequence(&seq, target_sw, &format!("continued from the previous point's state (S_w = {s_w:.4}) by drainage from its interfaces")))
    } else {
        let own_lt;
        let lt = match thickness {
            Some(t) => t,
            None => {
                own_lt = rockvox_morphology::thickness::local_thickness(pore.view(), d2, rockvox_morphology::thickness::Radii::Exact, [false; 3]);
                &own_lt
            }
        };
        let wet = ndarray::Zip::from(pore).and(&nw).map_collect(|&p, &w| p && !w);
        let seq = imbibition_from_held(pore.view(), lt, wet.view());
        Ok(state_from_sequence(&seq, target_sw, &format!("continued from the previous point's state (S_w = {s_w:.4}) by imbibition from its interfaces")))
    }
}

/// The phase labels of a result: 1 solid, 2 wetting (φ < 0), 3 non-wetting.
pub fn phase_labels(r: &TwoPhaseResult) -> Option<Array3<u8>> {
    let f = r.fields.as_ref()?;
    Some(f.phi.mapv(|p| if p.is_nan() { 1 } else if p < 0.0 { 2 } else { 3 }))
}

/// The phases on the middle z slice as a PNG (label colours: grey solid, blue wetting, red
/// non-wetting), with the slice index; `None` without fields.
pub fn phase_slice_png(r: &TwoPhaseResult, meta: &Metadata) -> Result<Option<(usize, Vec<u8>)>> {
    let Some(labels) = phase_labels(r) else { return Ok(None) };
    let v = Volume::labels(labels, Legend::fluids(), meta.voxel_size);
    let mid = v.shape()[0] / 2;
    let img = rockvox_io::png_slice::render_slice(&v, rockvox_io::Axis::Z, mid, rockvox_io::Colormap::Labels)?;
    Ok(Some((mid, rockvox_io::png_slice::png_bytes(&upscaled(&img)))))
}

/// Write a run's files into `dir`: `checks.csv`, `two_phase.json` (settings and checks, with
/// `extra` merged in), and the fields in `formats` (`vti`: φ, pressure, velocity components;
/// `png`: the phases on the middle z slice). Returns the field files written.
pub fn write_two_phase(dir: &std::path::Path, r: &TwoPhaseResult, meta: &Metadata, formats: &[String], extra: serde_json::Value) -> Result<Vec<String>> {
    let mut written = Vec::new();
    rockvox_io::atomic::write_bytes(&dir.join("checks.csv"), r.checks_csv().as_bytes())?;
    let mut doc = serde_json::json!({ "two_phase": r });
    if let (Some(o), serde_json::Value::Object(e)) = (doc.as_object_mut(), extra) {
        o.extend(e);
    }
    rockvox_io::atomic::write_bytes(&dir.join("two_phase.json"), serde_json::to_string_pretty(&doc)?.as_bytes())?;
    let Some(f) = &r.fields else { return Ok(written) };
    let mut m = meta.clone();
    m.legend = None;
    for fmt in formats {
        match fmt.as_str() {
            "vti" | "h5" => {
                let comp = |c: usize| -> Array3<f32> { f.velocity.mapv(|u| u[c]) };
                for (name, arr) in [("phi", f.phi.clone()), ("pressure", f.pressure.clone()), ("ux", comp(0)), ("uy", comp(1)), ("uz", comp(2))] {
                    let file = format!("{name}.{fmt}");
                    let mut v = Volume::new(VoxelData::F32(arr), m.clone());
                    v.record(format!("colour-gradient LBM field {name} (lattice units)"));
                    rockvox_io::write_volume(&dir.join(&file), &v, &WriteOptions { dataset: Some(name.into()), ..Default::default() })?;
                    written.push(file);
                }
            }
            "png" => {
                if let Some((mid, png)) = phase_slice_png(r, meta)? {
                    let file = format!("phases_z{mid}.png");
                    rockvox_io::atomic::write_bytes(&dir.join(&file), &png)?;
                    written.push(file);
                }
            }
            o => fail!("field format '{o}': use vti, h5 or png"),
        }
    }
    Ok(written)
}

/// `img` with whole pixels per voxel, at least 256 wide, so that a small sample is still seen.
fn upscaled(img: &image::RgbImage) -> image::RgbImage {
    let k = 256u32.div_ceil(img.width().max(1)).max(1);
    image::RgbImage::from_fn(img.width() * k, img.height() * k, |x, y| *img.get_pixel(x / k, y / k))
}

/// A simulated fluid distribution against an imaged one (a three-phase CT) on the same pore
/// space.
#[derive(Clone, Debug, serde::Serialize)]
pub struct StateComparison {
    pub s_w_ct: f64,
    pub s_w_sim: f64,
    /// Dice overlap 2|A ∩ B| / (|A| + |B|) of each fluid's voxels.
    pub dice_wetting: f64,
    pub dice_nonwetting: f64,
    /// The share of pore voxels holding the same fluid in both.
    pub agreement: f64,
    /// Which pore sizes each fluid occupies: per bin of local thickness (diameter 2r, voxels).
    pub occupancy: Vec<OccupancyBin>,
}

/// One pore-size bin of a [`StateComparison`].
#[derive(Clone, Debug, serde::Serialize)]
pub struct OccupancyBin {
    /// The bin's diameters, voxels: [lo, hi).
    pub diameter_lo: f64,
    pub diameter_hi: f64,
    pub pore_voxels: u64,
    /// The share of the bin's voxels holding the non-wetting fluid, in the image and simulated.
    pub nonwetting_ct: f64,
    pub nonwetting_sim: f64,
}

/// Compare `sim` with `ct` (true: non-wetting) on `pore`, with the pore sizes from `thickness`
/// (local thickness radii, voxels) in `bins` equal bins of diameter.
pub fn compare_states(pore: &Array3<bool>, ct: &Array3<bool>, sim: &Array3<bool>, thickness: &Array3<f32>, bins: usize) -> Result<StateComparison> {
    if ct.dim() != pore.dim() || sim.dim() != pore.dim() || thickness.dim() != pore.dim() {
        fail!("the image to compare is {:?} voxels, the simulation's {:?}: they must be the same sample", ct.dim(), pore.dim());
    }
    let (mut n, mut nn_ct, mut nn_sim, mut both_n, mut both_w, mut same) = (0u64, 0u64, 0u64, 0u64, 0u64, 0u64);
    let dmax = ndarray::Zip::from(thickness).and(pore).fold(0f32, |m, &t, &p| if p { m.max(2.0 * t) } else { m }) as f64;
    let w = (dmax / bins.max(1) as f64).max(1e-9);
    let mut occ = vec![(0u64, 0u64, 0u64); bins.max(1)];
    ndarray::Zip::from(pore).and(ct).and(sim).and(thickness).for_each(|&p, &c, &s, &t| {
        if !p {
            return;
        }
        n += 1;
        nn_ct += c as u64;
        nn_sim += s as u64;
        both_n += (c && s) as u64;
        both_w += (!c && !s) as u64;
        same += (c == s) as u64;
        let b = ((2.0 * t as f64 / w) as usize).min(occ.len() - 1);
        occ[b].0 += 1;
        occ[b].1 += c as u64;
        occ[b].2 += s as u64;
    });
    if n == 0 {
        fail!("no pore voxel to compare");
    }
    let dice = |ab: u64, a: u64, b: u64| if a + b == 0 { 1.0 } else { 2.0 * ab as f64 / (a + b) as f64 };
    let occupancy = occ
        .iter()
        .enumerate()
        .filter(|(_, o)| o.0 > 0)
        .map(|(i, o)| OccupancyBin { diameter_lo: i as f64 * w, diameter_hi: (i + 1) as f64 * w, pore_voxels: o.0, nonwetting_ct: o.1 as f64 / o.0 as f64, nonwetting_sim: o.2 as f64 / o.0 as f64 })
        .collect();
    Ok(StateComparison {
        s_w_ct: 1.0 - nn_ct as f64 / n as f64,
        s_w_sim: 1.0 - nn_sim as f64 / n as f64,
        dice_wetting: dice(both_w, n - nn_ct, n - nn_sim),
        dice_nonwetting: dice(both_n, nn_ct, nn_sim),
        agreement: same as f64 / n as f64,
        occupancy,
    })
}

/// The middle z slice of the imaged (left) and the simulated (right) phases, side by side as a
/// PNG (grey solid, blue wetting, red non-wetting).
pub fn compare_slice_png(pore: &Array3<bool>, ct: &Array3<bool>, sim: &Array3<bool>) -> Result<Vec<u8>> {
    let render = |nw: &Array3<bool>| -> Result<image::RgbImage> {
        let l = ndarray::Zip::from(pore).and(nw).map_collect(|&p, &n| if !p { 1u8 } else if n { 3 } else { 2 });
        let v = Volume::labels(l, Legend::fluids(), Default::default());
        let mid = v.shape()[0] / 2;
        Ok(rockvox_io::png_slice::render_slice(&v, rockvox_io::Axis::Z, mid, rockvox_io::Colormap::Labels)?)
    };
    let (a, b) = (upscaled(&render(ct)?), upscaled(&render(sim)?));
    let gap = 8;
    let mut out = image::RgbImage::from_pixel(a.width() * 2 + gap, a.height(), image::Rgb([255, 255, 255]));
    for (off, img) in [(0, &a), (a.width() + gap, &b)] {
        for (x, y, p) in img.enumerate_pixels() {
            out.put_pixel(off + x, y, *p);
        }
    }
    Ok(rockvox_io::png_slice::png_bytes(&out))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 9×9 pore body entered from x−, leaving through a 5×5 throat at x+, and a 3×3 bypass
    /// from the x− face to the throat: imbibition takes the bypass, the throat (which cuts the
    /// body off from x+), then the body.
    fn bypassed_body() -> (Array3<bool>, Array3<bool>) {
        let body = Array3::from_shape_fn((13, 24, 40), |(z, y, x)| (2..11).contains(&z) && (2..11).contains(&y) && x < 28);
        let pore = Array3::from_shape_fn((13, 24, 40), |(z, y, x)| {
            let throat = (4..9).contains(&z) && (4..9).contains(&y) && x >= 28;
            let bypass = (5..8).contains(&z) && (17..20).contains(&y) && x < 37;
            let connector = (5..8).contains(&z) && (7..18).contains(&y) && (34..37).contains(&x);
            body[[z, y, x]] || throat || bypass || connector
        });
        (pore, body)
    }

    fn s_w(pore: &Array3<bool>, nw: &Array3<bool>) -> f64 {
        let n = pore.iter().filter(|&&p| p).count();
        1.0 - nw.iter().filter(|&&v| v).count() as f64 / n as f64
    }

    /// Imbibition from x−: the bypass and the throat fill before the body (thinnest first), so
    /// with trapping the body's non-wetting fluid is cut off from the outlet and stays: S_w tops
    /// out at 1 − S_nr, and a target above that is refused with the range. Without trapping the
    /// wetting fluid takes the body too. (The drainage before it, with trapping, leaves the bypass
    /// and the body's corners wetting, cut off once the throat is drained.)
    #[test]
    fn imbibition_with_trapping_leaves_the_bypassed_body_non_wetting() {
        let (pore, body) = bypassed_body();
        let n = pore.iter().filter(|&&p| p).count() as f64;
        let share = body.iter().filter(|&&b| b).count() as f64 / n;
        let inlet = Face::XMin;
        let free = initial_states(&pore, &[1.0], &InitMethod::imbibition(inlet, false), None).unwrap().remove(0);
        assert!(free.s_w > 0.999 && !free.nonwetting[[6, 6, 14]], "{}", free.s_w);
        let drained = initial_states(&pore, &[0.35], &InitMethod::drainage(inlet, true), None).unwrap().remove(0);
        assert!((drained.s_w - 0.35).abs() < STATE_REACH_TOL && drained.nonwetting[[6, 6, 14]], "{}", drained.s_w);
        let e = initial_states(&pore, &[0.3, 0.95], &InitMethod::imbibition(inlet, true), None).unwrap_err().to_string();
        assert!(e.contains("--sw 0.95") && e.contains("trapped") && e.contains("drop the trapping"), "{e}");
        let hi: f64 = e.split(" to ").nth(1).unwrap().split(' ').next().unwrap().parse().unwrap();
        // The body less its thin corners stays non-wetting.
        assert!(hi < 1.0 - 0.8 * share, "imbibition reached S_w {hi}; the body is {share:.3} of the pore space");
        let last = initial_states(&pore, &[hi], &InitMethod::imbibition(inlet, true), None).unwrap().remove(0);
        assert!(last.nonwetting[[6, 6, 14]] && !last.nonwetting[[6, 6, 38]] && !last.nonwetting[[6, 18, 20]]);
        assert!((last.s_w - s_w(&pore, &last.nonwetting)).abs() < 1e-12);
        assert!(last.method.contains("trapping toward [XMax]"), "{}", last.method);
    }

    /// A closed pocket off a channel keeps its wetting fluid under drainage with trapping: S_wi
    /// is at least the pocket's share and a drier target is refused; without an outlet the pocket
    /// drains.
    #[test]
    fn drainage_with_trapping_keeps_a_dead_end_pocket_wetting() {
        let pore = Array3::from_shape_fn((20, 27, 40), |(z, y, x)| ((5..15).contains(&z) && (5..15).contains(&y)) || ((9..12).contains(&z) && (15..26).contains(&y) && (19..22).contains(&x)));
        let n = pore.iter().filter(|&&p| p).count() as f64;
        let pocket = 3.0 * 11.0 * 3.0 / n;
        let seq = rockvox_morphology::invasion::drainage_sequence(pore.view(), &solid_distance2(&pore), &[Face::XMin], None);
        let end = seq.s_w(seq.steps());
        let free = initial_states(&pore, &[end], &InitMethod::drainage(Face::XMin, false), None).unwrap().remove(0);
        assert!(free.nonwetting[[10, 24, 20]], "without trapping the pocket drains");
        let e = initial_states(&pore, &[end], &InitMethod::drainage(Face::XMin, true), None).unwrap_err().to_string();
        let lo: f64 = e.split("reaches S_w ").nth(1).unwrap().split(' ').next().unwrap().parse().unwrap();
        assert!(lo >= pocket, "S_wi {lo} below the pocket's share {pocket:.3}: {e}");
        let at = initial_states(&pore, &[lo], &InitMethod::drainage(Face::XMin, true), None).unwrap().remove(0);
        assert!(!at.nonwetting[[10, 24, 20]] && at.nonwetting[[10, 10, 39]]);
    }
}
