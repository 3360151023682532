//! Segmentation: gray CT volume → label volume, and its score against ground truth.
//!
//! Pipeline: validate → (optional) denoise → threshold (manual, Otsu, multi-Otsu with k classes,
//! hysteresis) → clean-up (small pore clusters removed, only percolating or face-connected pore
//! kept, floating solid removed) → labels with legend and provenance. Pore is the dark phase, as
//! in X-ray CT of rock (lower density); with three classes the darkest is the non-wetting fluid,
//! the middle the wetting fluid (brine is usually doped to be brighter), the brightest solid.

pub mod denoise;
pub mod threshold;

use crate::error::{fail, Error, Result, Within};
use rockvox_io::ParseError;
use ndarray::{Array3, ArrayBase, CowArray, Data, Ix3};
use rockvox_io::{Legend, Phase, Volume, VoxelData};
use rockvox_morphology::connectivity::{label, spanning_labels, Connectivity};
use serde::Serialize;
use std::collections::BTreeMap;
use threshold::{multi_otsu, Histogram};

#[derive(Clone, Debug, PartialEq)]
pub enum Denoise {
    Median(usize),
    Gaussian(f64),
    Diffusion { iterations: usize, kappa: Option<f32> },
}

impl std::str::FromStr for Denoise {
    type Err = ParseError;
    /// `median1`, `median2`, `gaussian:SIGMA`, `diffusion:ITER[:KAPPA]`.
    fn from_str(s: &str) -> std::result::Result<Self, ParseError> {
        let parts: Vec<&str> = s.split(':').collect();
        match parts.as_slice() {
            ["median1"] => Ok(Denoise::Median(1)),
            ["median2"] => Ok(Denoise::Median(2)),
            ["gaussian", sg] => sg.parse().map(Denoise::Gaussian).map_err(|_| ParseError(format!("gaussian σ '{sg}'"))),
            ["diffusion", it] => it.parse().map(|iterations| Denoise::Diffusion { iterations, kappa: None }).map_err(|_| ParseError(format!("diffusion iterations '{it}'"))),
            ["diffusion", it, k] => Ok(Denoise::Diffusion {
                iterations: it.parse().map_err(|_| ParseError(format!("diffusion iterations '{it}'")))?,
                kappa: Some(k.parse().map_err(|_| ParseError(format!("diffusion κ '{k}'")))?),
            }),
            _ => Err(ParseError(format!("denoiser '{s}': use median1, median2, gaussian:SIGMA or diffusion:ITER[:KAPPA]"))),
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub enum Method {
    Manual(Vec<f64>),
    Otsu,
    MultiOtsu(usize),
    /// Pore where gray ≤ low, plus voxels ≤ high connected (26) to those.
    Hysteresis { low: f64, high: f64 },
}

impl std::str::FromStr for Method {
    type Err = ParseError;
    /// `otsu`, `multi-otsu:K`, `manual:T[:T2…]`, `hysteresis:LOW:HIGH`.
    fn from_str(s: &str) -> std::result::Result<Self, ParseError> {
        let parts: Vec<&str> = s.split(':').collect();
        let num = |t: &str| t.parse::<f64>().map_err(|_| ParseError(format!("'{t}' is not a gray value")));
        match parts.as_slice() {
            ["otsu"] => Ok(Method::Otsu),
            ["multi-otsu", k] => k.parse().map(Method::MultiOtsu).map_err(|_| ParseError(format!("classes '{k}'"))),
            ["manual", rest @ ..] if !rest.is_empty() => Ok(Method::Manual(rest.iter().map(|t| num(t)).collect::<std::result::Result<_, _>>()?)),
            ["hysteresis", lo, hi] => Ok(Method::Hysteresis { low: num(lo)?, high: num(hi)? }),
            _ => Err(ParseError(format!("method '{s}': use otsu, multi-otsu:K, manual:T or hysteresis:LOW:HIGH"))),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Keep {
    All,
    /// Pore that connects the two faces normal to this axis (0 x, 1 y, 2 z).
    Percolating(usize),
    /// Pore touching any face.
    FaceConnected,
}

impl std::str::FromStr for Keep {
    type Err = ParseError;
    fn from_str(s: &str) -> std::result::Result<Self, ParseError> {
        match s {
            "all" => Ok(Keep::All),
            "percolating-x" => Ok(Keep::Percolating(0)),
            "percolating-y" => Ok(Keep::Percolating(1)),
            "percolating-z" => Ok(Keep::Percolating(2)),
            "faces" => Ok(Keep::FaceConnected),
            o => Err(ParseError(format!("keep '{o}': use all, percolating-x|y|z or faces"))),
        }
    }
}

#[derive(Clone, Debug)]
pub struct SegmentParams {
    pub denoise: Vec<Denoise>,
    pub method: Method,
    /// Pore clusters smaller than this (voxels) become solid.
    pub min_pore_cluster: usize,
    pub keep: Keep,
    pub remove_floating_solid: bool,
    pub connectivity: Connectivity,
    pub bins: usize,
    /// Mask the outside of this cylindrical core (along z): it is left out of the histogram and
    /// the porosity, and labelled [`OUTSIDE_CORE`], a non-pore material, so flow sees a sleeve.
    pub core_mask: Option<Core>,
}

/// The label of voxels outside a masked core.
pub const OUTSIDE_CORE: u8 = 9;

/// Voxels whose centre lies within the core's radius less one voxel (the blurred rim).
pub fn core_inside(core: &Core, dim: (usize, usize, usize)) -> Array3<bool> {
    let r2 = (core.radius - 1.0).max(0.0).powi(2);
    Array3::from_shape_fn(dim, |(_, y, x)| (x as f64 + 0.5 - core.cx).powi(2) + (y as f64 + 0.5 - core.cy).powi(2) <= r2)
}

impl Default for SegmentParams {
    fn default() -> Self {
        SegmentParams { denoise: vec![], method: Method::Otsu, min_pore_cluster: 0, keep: Keep::All, remove_floating_solid: false, connectivity: Connectivity::Six, bins: 256, core_mask: None }
    }
}

#[derive(Clone, Debug, Serialize)]
pub struct SegmentReport {
    /// Thresholds in gray units, ascending.
    pub thresholds: Vec<f64>,
    pub porosity_total: f64,
    /// Pore clusters spanning x, y, z over all voxels.
    pub porosity_connected: [f64; 3],
    /// Three-phase images: wetting and non-wetting saturation of the pore space.
    pub saturation: Option<(f64, f64)>,
    pub removed_small_pore_voxels: usize,
    pub removed_floating_solid_voxels: usize,
    /// With a core mask: the voxels inside it, over which the porosities are taken.
    pub voxels_in_core: Option<u64>,
    pub steps: Vec<String>,
}

/// The working gray image: integer scans stay 16-bit through the median (which only reorders
/// values), so a u16 scan costs 2 bytes per voxel until a filter needs floats. It borrows the
/// input volume until a filter makes a new image, so reading costs no copy.
#[derive(Clone, Debug)]
pub enum Gray<'a> {
    U16(CowArray<'a, u16, Ix3>),
    F32(CowArray<'a, f32, Ix3>),
}

impl<'a> Gray<'a> {
    pub fn from_volume(v: &'a Volume) -> Result<Gray<'a>> {
        if v.is_labels() {
            fail!("this is a label volume (it has a legend); segmentation needs a gray CT image");
        }
        Ok(match &v.data {
            VoxelData::U8(a) => Gray::U16(a.mapv(|x| x as u16).into()),
            VoxelData::U16(a) => Gray::U16(a.view().into()),
            VoxelData::F32(a) => {
                if let Some(((z, y, x), val)) = a.indexed_iter().find(|(_, v)| !v.is_finite()) {
                    fail!("the image holds a non-finite value ({val}) at voxel (x={x}, y={y}, z={z}); replace NaN/Inf first (e.g. with the mean) or crop it away");
                }
                Gray::F32(a.view().into())
            }
        })
    }
    pub fn dim(&self) -> (usize, usize, usize) {
        match self {
            Gray::U16(a) => a.dim(),
            Gray::F32(a) => a.dim(),
        }
    }
    pub fn into_f32(self) -> Array3<f32> {
        match self {
            Gray::U16(a) => a.mapv(|x| x as f32),
            Gray::F32(a) => a.into_owned(),
        }
    }
    pub fn median<'b>(&self, r: usize) -> Gray<'b> {
        match self {
            Gray::U16(a) => Gray::U16(denoise::median(a, r).into()),
            Gray::F32(a) => Gray::F32(denoise::median(a, r).into()),
        }
    }
    pub fn histogram(&self, bins: usize) -> Result<Histogram> {
        self.histogram_in(bins, None)
    }
    /// The histogram of the voxels where `mask` is true (all voxels without one).
    pub fn histogram_in(&self, bins: usize, mask: Option<&Array3<bool>>) -> Result<Histogram> {
        match self {
            Gray::U16(a) => histogram_in(a, bins, mask),
            Gray::F32(a) => histogram_in(a, bins, mask),
        }
    }
    /// A per-voxel map of the gray value (as f64), in parallel over z.
    pub fn map<T: Send + Copy + Default>(&self, f: impl Fn(f64) -> T + Sync) -> Array3<T> {
        fn go<S: Copy + Into<f64> + Sync, T: Send + Copy + Default>(a: &CowArray<'_, S, Ix3>, f: &(impl Fn(f64) -> T + Sync)) -> Array3<T> {
            let mut out = Array3::<T>::default(a.dim());
            ndarray::Zip::from(&mut out).and(a).par_for_each(|o, &v| *o = f(v.into()));
            out
        }
        match self {
            Gray::U16(a) => go(a, &f),
            Gray::F32(a) => go(a, &f),
        }
    }
}

pub fn histogram<S: Data<Elem = T>, T: Copy + Into<f64>>(a: &ArrayBase<S, Ix3>, bins: usize) -> Result<Histogram> {
    histogram_in(a, bins, None)
}

/// The histogram of the voxels where `mask` (same shape) is true; all voxels without one.
pub fn histogram_in<S: Data<Elem = T>, T: Copy + Into<f64>>(a: &ArrayBase<S, Ix3>, bins: usize, mask: Option<&Array3<bool>>) -> Result<Histogram> {
    let visit = |f: &mut dyn FnMut(f64)| match mask {
        Some(m) => a.iter().zip(m.iter()).filter(|(_, &k)| k).for_each(|(&v, _)| f(v.into())),
        None => a.iter().for_each(|&v| f(v.into())),
    };
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    visit(&mut |v| {
        lo = lo.min(v);
        hi = hi.max(v);
    });
    if lo > hi {
        fail!("the mask leaves no voxel to make a histogram of; check the core mask or the crop");
    }
    if !(hi > lo) {
        fail!("the image is constant (every voxel is {lo}): no threshold exists; check the file or the crop");
    }
    // Bin edges in f32 arithmetic: the thresholds the tests and the docs quote depend on them.
    let (lo, hi) = (lo as f32, hi as f32);
    let bins = bins.max(2);
    let width = (hi - lo) as f64 / bins as f64;
    let mut counts = vec![0u64; bins];
    visit(&mut |v| counts[(((v as f32 - lo) as f64 / width) as usize).min(bins - 1)] += 1);
    Ok(Histogram::from_edges(lo as f64, width, counts))
}

/// Segment a gray volume.
pub fn segment(gray: &Volume, p: &SegmentParams) -> Result<(Volume, SegmentReport)> {
    let mut a = Gray::from_volume(gray)?;
    let mut steps = Vec::new();
    for d in &p.denoise {
        a = match d {
            Denoise::Median(r) => a.median(*r),
            Denoise::Gaussian(s) => Gray::F32(rockvox_morphology::filters::gaussian(&a.into_f32(), [*s; 3], [false; 3]).into()),
            Denoise::Diffusion { iterations, kappa } => {
                let a = a.into_f32();
                // κ defaults to a tenth of the gray range between the histogram's 1st and 99th percentile.
                let k = kappa.unwrap_or_else(|| {
                    let mut v: Vec<f32> = a.iter().step_by(7).copied().collect();
                    v.sort_by(|x, y| x.partial_cmp(y).unwrap());
                    (v[v.len() * 99 / 100] - v[v.len() / 100]).max(1e-6) / 10.0
                });
                Gray::F32(denoise::anisotropic_diffusion(&a, *iterations, k).into())
            }
        };
        steps.push(format!("denoise {d:?}"));
    }
    let inside = p.core_mask.map(|c| core_inside(&c, a.dim()));
    if let Some(m) = &inside {
        if !m.iter().any(|&v| v) {
            fail!("the core mask (radius {:.1} voxels) leaves no voxel; check the detected core or crop instead", p.core_mask.unwrap().radius);
        }
    }
    let h = a.histogram_in(p.bins, inside.as_ref())?;
    let thresholds: Vec<f64> = match &p.method {
        Method::Manual(t) => {
            let mut t = t.clone();
            t.sort_by(|x, y| x.partial_cmp(y).unwrap());
            t
        }
        Method::Otsu => vec![h.upper_edge(threshold::otsu(&h).ok_or_else(|| Error::Invalid("Otsu needs at least two distinct gray values".to_string()))?)],
        Method::MultiOtsu(k) => {
            if *k < 2 || *k > 5 {
                fail!("multi-Otsu classes {k}: use 2 to 5");
            }
            let occupied = h.occupied_bins();
            multi_otsu(&h, *k)
                .ok_or_else(|| Error::Invalid(format!("{k} classes asked for, but the image has only {occupied} distinct gray levels (in {} bins); ask for fewer classes", p.bins)))?
                .into_iter()
                .map(|i| h.upper_edge(i))
                .collect()
        }
        Method::Hysteresis { low, high } => {
            if low > high {
                fail!("hysteresis low {low} is above high {high}");
            }
            vec![*low, *high]
        }
    };
    steps.push(format!("threshold {:?} at {:?}", p.method, thresholds));
    // Classes by gray: 2 classes → pore 0 / solid 1; 3 → non-wetting 3 / wetting 2 / solid 1.
    let nclass = if matches!(p.method, Method::Hysteresis { .. }) { 2 } else { thresholds.len() + 1 };
    let mut labels = match (&p.method, nclass) {
        (Method::Hysteresis { low, high }, _) => {
            let (low, high) = (*low, *high);
            let strong = a.map(|v| v <= low);
            let weak = a.map(|v| v <= high);
            let c = label(weak.view(), Connectivity::TwentySix, [false; 3]);
            let mut keep = vec![false; c.count + 1];
            for (l, &s) in c.labels.iter().zip(strong.iter()) {
                if s {
                    keep[*l as usize] = true;
                }
            }
            c.labels.mapv(|l| if l > 0 && keep[l as usize] { 0u8 } else { 1u8 })
        }
        (_, 2) => a.map(|v| if v <= thresholds[0] { 0u8 } else { 1u8 }),
        (_, 3) => a.map(|v| if v <= thresholds[0] { 3u8 } else if v <= thresholds[1] { 2u8 } else { 1u8 }),
        (_, k) => {
            // More classes: class i (by gray) → label 4 + i for the dark ones, the brightest solid.
            a.map(|v| {
                let i = thresholds.iter().filter(|&&t| v > t).count();
                if i == k - 1 { 1u8 } else { 4 + i as u8 }
            })
        }
    };
    if let Some(m) = &inside {
        ndarray::Zip::from(&mut labels).and(m).for_each(|l, &i| {
            if !i {
                *l = OUTSIDE_CORE;
            }
        });
        steps.push(format!("masked the outside of the core {:?} as label {OUTSIDE_CORE}", p.core_mask.unwrap()));
    }
    let is_void = |l: u8| l == 0 || l == 2 || l == 3 || (4..OUTSIDE_CORE).contains(&l);
    let mut removed_small = 0;
    let mut removed_float = 0;
    if p.min_pore_cluster > 0 || p.keep != Keep::All {
        let pore = labels.mapv(is_void);
        let c = label(pore.view(), p.connectivity, [false; 3]);
        let mut keep = vec![true; c.count + 1];
        for k in 1..=c.count {
            if (c.sizes[k - 1] as usize) < p.min_pore_cluster {
                keep[k] = false;
            }
        }
        match p.keep {
            Keep::All => {}
            Keep::Percolating(ax) => {
                let span = spanning_labels(&c, ax);
                let mut s = vec![false; c.count + 1];
                span.iter().for_each(|&k| s[k as usize] = true);
                for k in 1..=c.count {
                    keep[k] &= s[k];
                }
            }
            Keep::FaceConnected => {
                let t = rockvox_morphology::connectivity::face_touching(&c);
                for k in 1..=c.count {
                    keep[k] &= t[k];
                }
            }
        }
        ndarray::Zip::from(&mut labels).and(&c.labels).for_each(|l, &cl| {
            if cl > 0 && !keep[cl as usize] {
                *l = 1;
                removed_small += 1;
            }
        });
        steps.push(format!("pore clean-up: min cluster {} voxels, keep {:?} ({} voxels to solid)", p.min_pore_cluster, p.keep, removed_small));
    }
    if p.remove_floating_solid {
        // The sleeve outside a masked core anchors the grains that touch it.
        let solid = labels.mapv(|l| l == 1 || l == OUTSIDE_CORE);
        let anchored = rockvox_morphology::connectivity::face_connected_mask(solid.view(), p.connectivity);
        ndarray::Zip::from(&mut labels).and(&anchored).for_each(|l, &a| {
            if *l == 1 && !a {
                *l = 0;
                removed_float += 1;
            }
        });
        steps.push(format!("removed floating solid: {removed_float} voxels to pore"));
    }
    let voxels_in_core = inside.as_ref().map(|m| m.iter().filter(|&&v| v).count() as u64);
    let n = voxels_in_core.unwrap_or(labels.len() as u64) as f64;
    let pore = labels.mapv(is_void);
    if !pore.iter().any(|&p| p) {
        fail!("the segmentation left no pore voxel (thresholds {thresholds:?}); check the method or the clean-up settings");
    }
    let c = label(pore.view(), Connectivity::Six, [false; 3]);
    let mut conn = [0.0; 3];
    for (ax, cv) in conn.iter_mut().enumerate() {
        *cv = spanning_labels(&c, ax).iter().map(|&k| c.sizes[k as usize - 1]).sum::<u64>() as f64 / n;
    }
    let npore = pore.iter().filter(|&&p| p).count() as f64;
    let saturation = (nclass == 3).then(|| {
        let w = labels.iter().filter(|&&l| l == 2).count() as f64 / npore;
        (w, 1.0 - w)
    });
    let mut legend = match nclass {
        2 => Legend::default(),
        3 => Legend::fluids(),
        k => {
            let mut m = BTreeMap::from([(1, Phase::Solid)]);
            for i in 0..k - 1 {
                m.insert(4 + i as u8, Phase::Material(format!("pore class {}", i + 1)));
            }
            Legend(m)
        }
    };
    if inside.is_some() {
        legend.0.insert(OUTSIDE_CORE, Phase::Material("outside core".into()));
    }
    let mut out = Volume::labels(labels, legend, gray.meta.voxel_size);
    out.meta.origin = gray.meta.origin;
    out.meta.provenance = gray.meta.provenance.clone();
    for s in &steps {
        out.record(format!("segment: {s}"));
    }
    Ok((out, SegmentReport { thresholds, porosity_total: npore / n, porosity_connected: conn, saturation, removed_small_pore_voxels: removed_small, removed_floating_solid_voxels: removed_float, voxels_in_core, steps }))
}

/// Agreement of a segmentation with ground truth labels.
#[derive(Clone, Debug, Serialize)]
pub struct Score {
    pub accuracy: f64,
    /// Dice per label present in either volume.
    pub dice: Vec<(u8, f64)>,
    pub porosity_error: f64,
}

pub fn score(seg: &Volume, truth: &Volume) -> Result<Score> {
    let (a, b) = (seg.label_data()?, truth.label_data()?);
    if a.dim() != b.dim() {
        fail!("the truth is {:?} but the segmentation {:?} (z, y, x); they must match", b.dim(), a.dim());
    }
    let n = a.len() as f64;
    let same = a.iter().zip(b.iter()).filter(|(x, y)| x == y).count() as f64;
    let mut labels: Vec<u8> = a.iter().chain(b.iter()).copied().collect::<std::collections::BTreeSet<u8>>().into_iter().collect();
    labels.sort();
    let dice = labels
        .iter()
        .map(|&l| {
            let (mut inter, mut sa, mut sb) = (0u64, 0u64, 0u64);
            for (&x, &y) in a.iter().zip(b.iter()) {
                let (p, q) = (x == l, y == l);
                inter += (p && q) as u64;
                sa += p as u64;
                sb += q as u64;
            }
            (l, 2.0 * inter as f64 / (sa + sb).max(1) as f64)
        })
        .collect();
    Ok(Score { accuracy: same / n, dice, porosity_error: seg.porosity()? - truth.porosity()? })
}

/// A preview of the middle slice normal to `axis`: the gray image with the phase boundaries of
/// the segmentation drawn in colour.
pub fn preview(gray: &Volume, labels: &Volume, axis: rockvox_io::Axis) -> Result<image::RgbImage> {
    let [nz, ny, nx] = gray.shape();
    let mid = match axis { rockvox_io::Axis::X => nx / 2, rockvox_io::Axis::Y => ny / 2, rockvox_io::Axis::Z => nz / 2 };
    let mut img = rockvox_io::png_slice::render_slice(gray, axis, mid, rockvox_io::Colormap::Gray)?;
    let lab = rockvox_io::png_slice::render_slice(labels, axis, mid, rockvox_io::Colormap::Labels)?;
    let (w, h) = img.dimensions();
    for v in 0..h {
        for u in 0..w {
            let c = lab.get_pixel(u, v);
            let edge = (u + 1 < w && lab.get_pixel(u + 1, v) != c) || (v + 1 < h && lab.get_pixel(u, v + 1) != c);
            if edge {
                img.put_pixel(u, v, image::Rgb([255, 40, 40]));
            }
        }
    }
    Ok(img)
}

/// A cylindrical core standing along z in a square field of view: centre (x, y) and radius in
/// voxels, found from the z-averaged image: Otsu splits the bright core from the dark outer air,
/// the largest bright component is the core, and its area gives the radius (r = √(A/π)).
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct Core {
    pub cx: f64,
    pub cy: f64,
    pub radius: f64,
}

pub fn detect_core(gray: &Volume) -> Result<Core> {
    let a = Gray::from_volume(gray)?;
    let (_, ny, nx) = a.dim();
    let mut proj = Array3::<f32>::zeros((1, ny, nx));
    fn add<T: Copy + Into<f64>>(a: &CowArray<'_, T, Ix3>, proj: &mut Array3<f32>) {
        let nz = a.dim().0 as f64;
        for plane in a.outer_iter() {
            proj.index_axis_mut(ndarray::Axis(0), 0).zip_mut_with(&plane, |p, &v| *p += (v.into() / nz) as f32);
        }
    }
    match &a {
        Gray::U16(g) => add(g, &mut proj),
        Gray::F32(g) => add(g, &mut proj),
    }
    drop(a);
    let h = histogram(&proj, 256)?;
    let t = h.upper_edge(threshold::otsu(&h).ok_or_else(|| Error::Invalid("no core found: the z-averaged image has one gray level".to_string()))?);
    let bright = proj.mapv(|v| v as f64 > t);
    let c = label(bright.view(), Connectivity::Six, [false; 3]);
    let (k, &size) = c.sizes.iter().enumerate().max_by_key(|(_, &s)| s).ok_or_else(|| Error::Invalid("no core found: nothing brighter than the outer air".to_string()))?;
    let (mut sx, mut sy) = (0.0, 0.0);
    for ((_, y, x), &l) in c.labels.indexed_iter() {
        if l as usize == k + 1 {
            sx += x as f64 + 0.5;
            sy += y as f64 + 0.5;
        }
    }
    let n = size as f64;
    let core = Core { cx: sx / n, cy: sy / n, radius: (n / std::f64::consts::PI).sqrt() };
    if core.radius < 2.0 {
        fail!("no core found: the bright region is {n} pixels");
    }
    Ok(core)
}

/// What to do with the region outside a cylindrical core imaged along z.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum CoreRegion {
    /// Segment the whole image.
    #[default]
    Whole,
    /// Crop to the largest box inside the core ([`core_box`]).
    Crop,
    /// Keep the whole core and label its outside [`OUTSIDE_CORE`] (pass the core as
    /// [`SegmentParams::core_mask`]).
    Mask,
}

/// The core of a gray image as [`CoreRegion`] asks for it: the core found (none for
/// [`CoreRegion::Whole`]) and, for a crop, the cropped image and its box.
pub struct CoreApplied {
    pub core: Option<Core>,
    pub cropped: Option<(Volume, rockvox_io::CropBox)>,
}

impl CoreApplied {
    /// The core to pass as [`SegmentParams::core_mask`] (masking only).
    pub fn mask(&self) -> Option<Core> {
        self.core.filter(|_| self.cropped.is_none())
    }
}

/// Find the core of `gray` and crop to it, or only find it (for a mask), as `how` says.
pub fn apply_core(gray: &Volume, how: CoreRegion) -> Result<CoreApplied> {
    Ok(match how {
        CoreRegion::Whole => CoreApplied { core: None, cropped: None },
        CoreRegion::Mask => CoreApplied { core: Some(detect_core(gray)?), cropped: None },
        CoreRegion::Crop => {
            let c = detect_core(gray)?;
            let b = core_box(&c, gray.shape());
            let g = gray.crop(&b).within(|| "core crop".into())?;
            CoreApplied { core: Some(c), cropped: Some((g, b)) }
        }
    })
}

/// The largest box inside the core cylinder (all of z): its square cross-section has half-side r/√2.
pub fn core_box(core: &Core, shape: [usize; 3]) -> rockvox_io::CropBox {
    let [nz, ny, nx] = shape;
    // One voxel of margin against the blurred rim.
    let h = core.radius / 2f64.sqrt() - 1.0;
    let clamp = |v: f64, n: usize| v.max(0.0).min(n as f64) as usize;
    rockvox_io::CropBox {
        x0: clamp((core.cx - h).ceil(), nx),
        x1: clamp((core.cx + h).floor(), nx),
        y0: clamp((core.cy - h).ceil(), ny),
        y1: clamp((core.cy + h).floor(), ny),
        z0: 0,
        z1: nz,
    }
}

/// A histogram picture with the thresholds marked (bars in gray-blue, thresholds in red), PNG.
pub fn histogram_png(gray: &Volume, thresholds: &[f64]) -> Result<Vec<u8>> {
    let h = Gray::from_volume(gray)?.histogram(256)?;
    let (w, ht) = (512u32, 256u32);
    let mut img = image::RgbImage::from_pixel(w, ht, image::Rgb([255, 255, 255]));
    // Log counts, so that a dominant phase does not flatten the other.
    let lmax = h.counts.iter().map(|&c| ((c + 1) as f64).ln()).fold(0.0, f64::max).max(1e-9);
    for (i, &c) in h.counts.iter().enumerate() {
        let bar = (((c + 1) as f64).ln() / lmax * (ht as f64 - 8.0)) as u32;
        for dx in 0..2 {
            for y in 0..bar {
                img.put_pixel(2 * i as u32 + dx, ht - 1 - y, image::Rgb([70, 110, 170]));
            }
        }
    }
    for &t in thresholds {
        let x = (((t - h.lo) / h.width) * 2.0).round().clamp(0.0, w as f64 - 1.0) as u32;
        for y in 0..ht {
            img.put_pixel(x, y, image::Rgb([220, 30, 30]));
        }
    }
    Ok(rockvox_io::png_slice::png_bytes(&img))
}
