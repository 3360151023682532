//! The voxel-volume model used everywhere in rockvox.
//!
//! **Index and memory order.** Every array is indexed `[z][y][x]` with x fastest in memory (C order),
//! which is the order of TIFF pages (one page per z) and of raw files. Shapes are written
//! `(nz, ny, nx)`; voxel sizes, origins and crops in user-facing text are written x, y, z.
//!
//! **Labels.** A label volume is a `u8` volume with a [`Legend`]. The default legend is
//! 0 = pore, 1 = solid; readers accept a [`LabelMap`] for other conventions (0 = pore / 255 = grain).

use crate::error::{Error, ParseError, Result};
use crate::units::LengthUnit;
use ndarray::{s, Array3};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt;
use std::str::FromStr;

/// The scalar type of a volume's samples.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SampleType {
    U8,
    U16,
    F32,
}

impl SampleType {
    pub fn bytes(self) -> usize {
        match self {
            SampleType::U8 => 1,
            SampleType::U16 => 2,
            SampleType::F32 => 4,
        }
    }
}

impl fmt::Display for SampleType {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            SampleType::U8 => "u8",
            SampleType::U16 => "u16",
            SampleType::F32 => "f32",
        })
    }
}

impl FromStr for SampleType {
    type Err = ParseError;
    fn from_str(s: &str) -> std::result::Result<Self, ParseError> {
        match s.trim().to_ascii_lowercase().as_str() {
            "u8" | "uint8" => Ok(SampleType::U8),
            "u16" | "uint16" => Ok(SampleType::U16),
            "f32" | "float32" | "float" => Ok(SampleType::F32),
            o => Err(ParseError(format!("unknown sample type '{o}' (use u8, u16 or f32)"))),
        }
    }
}

/// What a label stands for.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Phase {
    Pore,
    Solid,
    /// Wetting fluid (brine, water).
    Wetting,
    /// Non-wetting fluid (oil, CO2, gas).
    NonWetting,
    /// A named material type (e.g. "clay", "proppant").
    Material(String),
}

impl Phase {
    pub fn name(&self) -> &str {
        match self {
            Phase::Pore => "pore",
            Phase::Solid => "solid",
            Phase::Wetting => "wetting",
            Phase::NonWetting => "non-wetting",
            Phase::Material(s) => s,
        }
    }
    /// The label rockvox gives this phase when the user names it without a number.
    pub fn canonical_label(&self) -> Option<u8> {
        match self {
            Phase::Pore => Some(0),
            Phase::Solid => Some(1),
            Phase::Wetting => Some(2),
            Phase::NonWetting => Some(3),
            Phase::Material(_) => None,
        }
    }
    /// Is this phase part of the pore space (open to flow)?
    pub fn is_void(&self) -> bool {
        matches!(self, Phase::Pore | Phase::Wetting | Phase::NonWetting)
    }
}

impl FromStr for Phase {
    type Err = ParseError;
    fn from_str(s: &str) -> std::result::Result<Self, ParseError> {
        let t = s.trim();
        Ok(match t.to_ascii_lowercase().as_str() {
            "pore" | "void" | "pores" => Phase::Pore,
            "solid" | "grain" | "grains" | "rock" | "matrix" => Phase::Solid,
            "wetting" | "brine" | "water" | "w" => Phase::Wetting,
            "non-wetting" | "nonwetting" | "nw" | "oil" | "co2" | "gas" => Phase::NonWetting,
            "" => return Err(ParseError("empty phase name".into())),
            _ => Phase::Material(t.to_string()),
        })
    }
}

impl Serialize for Phase {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}
impl<'de> Deserialize<'de> for Phase {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        s.parse().map_err(serde::de::Error::custom)
    }
}

/// What each label of a label volume means.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Legend(pub BTreeMap<u8, Phase>);

impl Default for Legend {
    /// 0 = pore, 1 = solid.
    fn default() -> Self {
        Legend(BTreeMap::from([(0, Phase::Pore), (1, Phase::Solid)]))
    }
}

impl Legend {
    /// The two-fluid convention: 1 = solid, 2 = wetting, 3 = non-wetting.
    pub fn fluids() -> Self {
        Legend(BTreeMap::from([(1, Phase::Solid), (2, Phase::Wetting), (3, Phase::NonWetting)]))
    }
    /// The labels that are open pore space (pore, wetting, non-wetting).
    pub fn void_labels(&self) -> Vec<u8> {
        self.0.iter().filter(|(_, p)| p.is_void()).map(|(&l, _)| l).collect()
    }
    pub fn label_of(&self, phase: &Phase) -> Option<u8> {
        self.0.iter().find(|(_, p)| *p == phase).map(|(&l, _)| l)
    }
    /// A 256-entry table: `true` where the label is pore space.
    pub fn void_table(&self) -> [bool; 256] {
        let mut t = [false; 256];
        for l in self.void_labels() {
            t[l as usize] = true;
        }
        t
    }
}

/// A mapping from the values stored in a file to rockvox labels, e.g. `0=pore,255=solid` or
/// `0=0,255=1,128=clay`. Values not in the map are an error when the map is applied.
#[derive(Clone, Debug, PartialEq)]
pub struct LabelMap {
    pub entries: Vec<(u8, u8, Phase)>,
}

impl FromStr for LabelMap {
    type Err = ParseError;
    fn from_str(s: &str) -> std::result::Result<Self, ParseError> {
        let mut entries = Vec::new();
        let mut next_material = 4u8;
        for item in s.split(',').map(str::trim).filter(|t| !t.is_empty()) {
            let (src, dst) = item
                .split_once('=')
                .or_else(|| item.split_once(':'))
                .ok_or_else(|| ParseError(format!("label map item '{item}' is not SRC=DEST (e.g. 255=solid)")))?;
            let src: u8 = src.trim().parse().map_err(|_| ParseError(format!("label map: '{src}' is not a value 0-255")))?;
            let dst = dst.trim();
            let (label, phase) = if let Ok(n) = dst.parse::<u8>() {
                let phase = match n {
                    0 => Phase::Pore,
                    1 => Phase::Solid,
                    2 => Phase::Wetting,
                    3 => Phase::NonWetting,
                    k => Phase::Material(format!("material {k}")),
                };
                (n, phase)
            } else {
                let phase: Phase = dst.parse()?;
                let label = match phase.canonical_label() {
                    Some(l) => l,
                    None => {
                        let l = next_material;
                        next_material = next_material.saturating_add(1);
                        l
                    }
                };
                (label, phase)
            };
            if entries.iter().any(|(s, _, _)| *s == src) {
                return Err(ParseError(format!("label map: value {src} is mapped twice")));
            }
            entries.push((src, label, phase));
        }
        if entries.is_empty() {
            return Err(ParseError("empty label map".into()));
        }
        Ok(LabelMap { entries })
    }
}

impl LabelMap {
    pub fn legend(&self) -> Legend {
        Legend(self.entries.iter().map(|(_, l, p)| (*l, p.clone())).collect())
    }
    /// Apply to a `u8` array. An unmapped value is an error naming the value and a voxel holding it.
    pub fn apply(&self, data: &mut Array3<u8>) -> Result<()> {
        let mut table = [None::<u8>; 256];
        for (s, d, _) in &self.entries {
            table[*s as usize] = Some(*d);
        }
        let mut bad: Option<((usize, usize, usize), u8)> = None;
        for ((z, y, x), v) in data.indexed_iter() {
            if table[*v as usize].is_none() {
                bad = Some(((z, y, x), *v));
                break;
            }
        }
        if let Some(((z, y, x), v)) = bad {
            let known: Vec<String> = self.entries.iter().map(|e| e.0.to_string()).collect();
            return Err(Error::msg(format!(
                "unknown label {v} at voxel (x={x}, y={y}, z={z}); the label map covers only {}; add e.g. '{v}=solid' to it",
                known.join(", ")
            )));
        }
        data.mapv_inplace(|v| table[v as usize].unwrap());
        Ok(())
    }
}

/// Voxel size per axis, with its unit.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct VoxelSize {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub unit: LengthUnit,
}

impl Default for VoxelSize {
    fn default() -> Self {
        VoxelSize { x: 1.0, y: 1.0, z: 1.0, unit: LengthUnit::Voxel }
    }
}

impl VoxelSize {
    pub fn isotropic(v: f64, unit: LengthUnit) -> Self {
        VoxelSize { x: v, y: v, z: v, unit }
    }
    pub fn is_isotropic(&self) -> bool {
        (self.x - self.y).abs() <= 1e-9 * self.x && (self.x - self.z).abs() <= 1e-9 * self.x
    }
    /// Sizes in metres (x, y, z), when the unit is physical.
    pub fn metres(&self) -> Option<[f64; 3]> {
        let m = self.unit.metres()?;
        Some([self.x * m, self.y * m, self.z * m])
    }
    pub fn in_unit(&self, unit: LengthUnit) -> Option<VoxelSize> {
        Some(VoxelSize {
            x: self.unit.convert(self.x, unit)?,
            y: self.unit.convert(self.y, unit)?,
            z: self.unit.convert(self.z, unit)?,
            unit,
        })
    }
}

impl fmt::Display for VoxelSize {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.is_isotropic() {
            write!(f, "{} {}", self.x, self.unit)
        } else {
            write!(f, "{} × {} × {} {}", self.x, self.y, self.z, self.unit)
        }
    }
}

/// Where a volume came from and what was done to it, in order.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    pub source: Option<String>,
    pub operations: Vec<String>,
}

/// Everything a volume carries besides its samples.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Metadata {
    pub voxel_size: VoxelSize,
    /// Position of the first voxel's corner, x, y, z, in `voxel_size.unit`.
    #[serde(default)]
    pub origin: [f64; 3],
    /// Present for label volumes.
    #[serde(default)]
    pub legend: Option<Legend>,
    #[serde(default)]
    pub provenance: Provenance,
}

/// The samples of a volume, `[z][y][x]`.
#[derive(Clone, Debug, PartialEq)]
pub enum VoxelData {
    U8(Array3<u8>),
    U16(Array3<u16>),
    F32(Array3<f32>),
}

/// Run `$body` with `$a` bound to the inner array, whatever its type.
#[macro_export]
macro_rules! with_data {
    ($data:expr, $a:ident => $body:expr) => {
        match $data {
            $crate::VoxelData::U8($a) => $body,
            $crate::VoxelData::U16($a) => $body,
            $crate::VoxelData::F32($a) => $body,
        }
    };
}

impl VoxelData {
    /// `(nz, ny, nx)`.
    pub fn shape(&self) -> [usize; 3] {
        let d = with_data!(self, a => a.dim());
        [d.0, d.1, d.2]
    }
    pub fn sample_type(&self) -> SampleType {
        match self {
            VoxelData::U8(_) => SampleType::U8,
            VoxelData::U16(_) => SampleType::U16,
            VoxelData::F32(_) => SampleType::F32,
        }
    }
    pub fn len(&self) -> usize {
        with_data!(self, a => a.len())
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// The sample at `[z, y, x]` as f64.
    pub fn get_f64(&self, z: usize, y: usize, x: usize) -> f64 {
        match self {
            VoxelData::U8(a) => a[[z, y, x]] as f64,
            VoxelData::U16(a) => a[[z, y, x]] as f64,
            VoxelData::F32(a) => a[[z, y, x]] as f64,
        }
    }
    /// Min and max over finite samples.
    pub fn min_max(&self) -> (f64, f64) {
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        with_data!(self, a => for &v in a.iter() {
            let v = v as f64;
            if v.is_finite() {
                lo = lo.min(v);
                hi = hi.max(v);
            }
        });
        (lo, hi)
    }
    /// A copy of the box `[z0..z1, y0..y1, x0..x1]`.
    pub fn crop(&self, b: &CropBox) -> VoxelData {
        let sl = s![b.z0..b.z1, b.y0..b.y1, b.x0..b.x1];
        match self {
            VoxelData::U8(a) => VoxelData::U8(a.slice(sl).to_owned()),
            VoxelData::U16(a) => VoxelData::U16(a.slice(sl).to_owned()),
            VoxelData::F32(a) => VoxelData::F32(a.slice(sl).to_owned()),
        }
    }
}

/// A box of voxels, half-open on each axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CropBox {
    pub x0: usize,
    pub x1: usize,
    pub y0: usize,
    pub y1: usize,
    pub z0: usize,
    pub z1: usize,
}

impl FromStr for CropBox {
    type Err = ParseError;
    /// `x0:x1,y0:y1,z0:z1` (half-open, voxels).
    fn from_str(s: &str) -> std::result::Result<Self, ParseError> {
        let parts: Vec<&str> = s.split(',').collect();
        if parts.len() != 3 {
            return Err(ParseError(format!("crop '{s}' must be x0:x1,y0:y1,z0:z1")));
        }
        let mut r = [0usize; 6];
        for (i, p) in parts.iter().enumerate() {
            let (a, b) = p.split_once(':').ok_or_else(|| ParseError(format!("crop range '{p}' must be a:b")))?;
            r[2 * i] = a.trim().parse().map_err(|_| ParseError(format!("crop: '{a}' is not a voxel index")))?;
            r[2 * i + 1] = b.trim().parse().map_err(|_| ParseError(format!("crop: '{b}' is not a voxel index")))?;
        }
        Ok(CropBox { x0: r[0], x1: r[1], y0: r[2], y1: r[3], z0: r[4], z1: r[5] })
    }
}

/// A voxel volume: samples plus metadata.
#[derive(Clone, Debug, PartialEq)]
pub struct Volume {
    pub data: VoxelData,
    pub meta: Metadata,
}

impl Volume {
    pub fn new(data: VoxelData, meta: Metadata) -> Self {
        Volume { data, meta }
    }
    /// A label volume with the given legend.
    pub fn labels(data: Array3<u8>, legend: Legend, voxel_size: VoxelSize) -> Self {
        Volume {
            data: VoxelData::U8(data),
            meta: Metadata { voxel_size, legend: Some(legend), ..Default::default() },
        }
    }
    /// `(nz, ny, nx)`.
    pub fn shape(&self) -> [usize; 3] {
        self.data.shape()
    }
    pub fn is_labels(&self) -> bool {
        self.meta.legend.is_some() && matches!(self.data, VoxelData::U8(_))
    }
    /// The label array, or an error telling the user how to say what the values mean.
    pub fn label_data(&self) -> Result<&Array3<u8>> {
        match (&self.data, &self.meta.legend) {
            (VoxelData::U8(a), Some(_)) => Ok(a),
            (VoxelData::U8(_), None) => Err(Error::msg(
                "this u8 volume has no legend, so it is not known which values are pore; give a label map such as --labels 0=pore,255=solid, or segment it first",
            )),
            (d, _) => Err(Error::msg(format!(
                "this is a {} gray volume, not a label volume; segment it first (`rockvox segment`)",
                d.sample_type()
            ))),
        }
    }
    pub fn legend(&self) -> Result<&Legend> {
        self.label_data()?;
        Ok(self.meta.legend.as_ref().unwrap())
    }
    /// Record an operation in the provenance.
    pub fn record(&mut self, op: impl Into<String>) {
        self.meta.provenance.operations.push(op.into());
    }
    /// Crop to a box, with bounds checked; the origin moves with the box.
    pub fn crop(&self, b: &CropBox) -> Result<Volume> {
        let [nz, ny, nx] = self.shape();
        if b.x0 >= b.x1 || b.y0 >= b.y1 || b.z0 >= b.z1 || b.x1 > nx || b.y1 > ny || b.z1 > nz {
            return Err(Error::msg(format!(
                "crop box x {}:{}, y {}:{}, z {}:{} is empty or outside the volume (nx={nx}, ny={ny}, nz={nz})",
                b.x0, b.x1, b.y0, b.y1, b.z0, b.z1
            )));
        }
        let mut meta = self.meta.clone();
        let vs = meta.voxel_size;
        meta.origin[0] += b.x0 as f64 * vs.x;
        meta.origin[1] += b.y0 as f64 * vs.y;
        meta.origin[2] += b.z0 as f64 * vs.z;
        meta.provenance
            .operations
            .push(format!("crop x {}:{} y {}:{} z {}:{}", b.x0, b.x1, b.y0, b.y1, b.z0, b.z1));
        Ok(Volume { data: self.data.crop(b), meta })
    }
    /// Apply a label map (values in the file → labels), making this a label volume.
    pub fn relabel(&mut self, map: &LabelMap) -> Result<()> {
        match &mut self.data {
            VoxelData::U8(a) => map.apply(a)?,
            d => {
                return Err(Error::msg(format!(
                    "a label map applies to u8 volumes, but this one is {}; segment it instead",
                    d.sample_type()
                )))
            }
        }
        self.meta.legend = Some(map.legend());
        let desc: Vec<String> =
            map.entries.iter().map(|(s, d, p)| format!("{s}->{d}({})", p.name())).collect();
        self.record(format!("relabel {}", desc.join(",")));
        Ok(())
    }
    /// Porosity: the fraction of voxels whose label is pore space.
    pub fn porosity(&self) -> Result<f64> {
        let a = self.label_data()?;
        let t = self.meta.legend.as_ref().unwrap().void_table();
        let n = a.iter().filter(|&&v| t[v as usize]).count();
        Ok(n as f64 / a.len().max(1) as f64)
    }
}
