//! TIFF stacks: one multi-page file (one page per z-slice, ImageJ stacks included) or a folder of
//! single-slice TIFFs read in natural sort order (`slice2.tif` before `slice10.tif`).
//!
//! Reads 8- and 16-bit unsigned and 32-bit float grayscale pages, uncompressed, LZW, deflate or
//! PackBits, in strips or tiles, classic or BigTIFF (decoding by the `tiff` crate).
//!
//! **Voxel size.** Read, in order of preference, from rockvox's own metadata line in the ImageJ
//! description (exact, written by [`write_tiff`]), else from the X/Y resolution tags with the
//! ImageJ `unit=` (or the TIFF resolution unit) and the ImageJ `spacing=` for z.
//!
//! Writing produces a multi-page TIFF with an ImageJ description (`unit=micron`, `spacing=`) so
//! that ImageJ/Fiji and tifffile see the voxel size, plus a `rockvox=` line holding the legend and
//! provenance as JSON. Files over 4 GiB are written as BigTIFF.

use crate::error::{Error, ParseError, Result};
use crate::memory;
use crate::units::LengthUnit;
use crate::volume::{Metadata, SampleType, Volume, VoxelData, VoxelSize};
use ndarray::Array3;
use std::fs::File;
use std::io::{BufReader, Seek, Write};
use std::path::{Path, PathBuf};
use tiff::decoder::{Decoder, DecodingResult, Limits};
use tiff::encoder::{colortype, compression::DeflateLevel, Compression, Rational, TiffEncoder};
use tiff::tags::{ResolutionUnit, Tag};
use tiff::ColorType;

/// Compression for written TIFFs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum TiffCompression {
    #[default]
    None,
    Lzw,
    Deflate,
    PackBits,
}

impl std::str::FromStr for TiffCompression {
    type Err = ParseError;
    fn from_str(s: &str) -> std::result::Result<Self, ParseError> {
        match s.to_ascii_lowercase().as_str() {
            "none" => Ok(TiffCompression::None),
            "lzw" => Ok(TiffCompression::Lzw),
            "deflate" | "zip" => Ok(TiffCompression::Deflate),
            "packbits" => Ok(TiffCompression::PackBits),
            o => Err(ParseError(format!("unknown TIFF compression '{o}' (none, lzw, deflate, packbits)"))),
        }
    }
}

/// Samples of consecutive pages, accumulated in the file's own type.
enum Pages {
    U8(Vec<u8>),
    U16(Vec<u16>),
    F32(Vec<f32>),
}

impl Pages {
    fn sample_type(&self) -> SampleType {
        match self {
            Pages::U8(_) => SampleType::U8,
            Pages::U16(_) => SampleType::U16,
            Pages::F32(_) => SampleType::F32,
        }
    }
    fn into_data(self, shape: (usize, usize, usize)) -> VoxelData {
        // Lengths are checked page by page, so the shapes cannot disagree.
        match self {
            Pages::U8(v) => VoxelData::U8(Array3::from_shape_vec(shape, v).unwrap()),
            Pages::U16(v) => VoxelData::U16(Array3::from_shape_vec(shape, v).unwrap()),
            Pages::F32(v) => VoxelData::F32(Array3::from_shape_vec(shape, v).unwrap()),
        }
    }
}

/// What one page says about itself.
struct PageInfo {
    width: usize,
    height: usize,
    sample: SampleType,
}

fn page_sample_type(dec: &mut Decoder<BufReader<File>>, path: &Path, page: usize) -> Result<SampleType> {
    let ct = dec.colortype().map_err(|e| Error::new(path, format!("page {page}: {e}")))?;
    let fmt = dec
        .find_tag_unsigned::<u16>(Tag::SampleFormat)
        .map_err(|e| Error::new(path, format!("page {page}: {e}")))?
        .unwrap_or(1);
    match (ct, fmt) {
        (ColorType::Gray(8), 1) => Ok(SampleType::U8),
        (ColorType::Gray(16), 1) => Ok(SampleType::U16),
        (ColorType::Gray(32), 3) => Ok(SampleType::F32),
        (ColorType::Gray(b), f) => Err(Error::new(
            path,
            format!(
                "page {page}: {b}-bit {} samples are not supported; save as 8/16-bit unsigned or 32-bit float",
                match f { 2 => "signed", 3 => "float", _ => "unsigned" }
            ),
        )),
        (other, _) => Err(Error::new(
            path,
            format!("page {page}: colour type {other:?} is not grayscale; convert the stack to grayscale (8/16-bit or float)"),
        )),
    }
}

/// Parse `key=value` lines of an ImageJ description.
fn imagej_value<'a>(desc: &'a str, key: &str) -> Option<&'a str> {
    desc.lines().find_map(|l| {
        let (k, v) = l.split_once('=')?;
        (k.trim() == key).then_some(v.trim())
    })
}

fn rational_tag(dec: &mut Decoder<BufReader<File>>, tag: Tag) -> Option<f64> {
    match dec.find_tag(tag).ok()?? {
        tiff::decoder::ifd::Value::Rational(n, d) if n > 0 && d > 0 => Some(n as f64 / d as f64),
        tiff::decoder::ifd::Value::Float(f) if f > 0.0 => Some(f as f64),
        tiff::decoder::ifd::Value::Double(f) if f > 0.0 => Some(f),
        _ => None,
    }
}

/// Metadata from the first page's tags.
fn first_page_metadata(dec: &mut Decoder<BufReader<File>>, source: &Path) -> Metadata {
    let desc = dec.get_tag_ascii_string(Tag::ImageDescription).ok().unwrap_or_default();
    if let Some(json) = imagej_value(&desc, "rockvox") {
        if let Ok(m) = serde_json::from_str::<Metadata>(json) {
            return m;
        }
    }
    let mut meta = Metadata::default();
    let xres = rational_tag(dec, Tag::XResolution);
    let yres = rational_tag(dec, Tag::YResolution).or(xres);
    let ij_unit = imagej_value(&desc, "unit").and_then(|u| u.parse::<LengthUnit>().ok());
    let res_unit = dec.find_tag_unsigned::<u16>(Tag::ResolutionUnit).ok().flatten();
    let unit = match (ij_unit, res_unit) {
        (Some(u), _) => u,
        (None, Some(2)) => LengthUnit::Cm, // inch: converted below
        (None, Some(3)) => LengthUnit::Cm,
        _ => LengthUnit::Voxel,
    };
    let inch = ij_unit.is_none() && res_unit == Some(2);
    if let (Some(xr), Some(yr)) = (xres, yres) {
        let scale = if inch { 2.54 } else { 1.0 };
        // Resolution tags are pixels per unit; 72 dpi with no unit is a writer's default, not a size.
        let is_default = unit == LengthUnit::Voxel || (inch && (xr - 72.0).abs() < 1e-9);
        if !is_default {
            meta.voxel_size = VoxelSize { x: scale / xr, y: scale / yr, z: scale / xr, unit };
        }
    }
    if let Some(sp) = imagej_value(&desc, "spacing").and_then(|v| v.parse::<f64>().ok()) {
        if meta.voxel_size.unit == LengthUnit::Voxel && ij_unit.is_some() {
            meta.voxel_size.unit = unit;
        }
        meta.voxel_size.z = sp;
    }
    meta.provenance.source = Some(source.display().to_string());
    meta
}

/// Read all pages of one TIFF file, appending to `pages`; returns the number of pages read.
fn read_pages(
    path: &Path,
    first: &mut Option<PageInfo>,
    pages: &mut Option<Pages>,
    meta: &mut Option<Metadata>,
    expected_total: Option<usize>,
    done_before: usize,
    inverted: &mut bool,
) -> Result<usize> {
    let file = File::open(path).map_err(|e| Error::io(path, e))?;
    // The decoder's buffers may be as large as memory allows (a page of a big volume), and no
    // larger: the same limit caps the tag values a corrupt header claims (the fuzzer found a
    // resolution tag whose count asked for 128 GB, which aborted the process).
    let cap = crate::memory::available_bytes().map_or(usize::MAX, |b| usize::try_from(b).unwrap_or(usize::MAX));
    let mut limits = Limits::default();
    limits.decoding_buffer_size = cap;
    limits.intermediate_buffer_size = cap;
    let mut dec = Decoder::new(BufReader::new(file))
        .map_err(|e| Error::new(path, format!("not a readable TIFF: {e}")))?
        .with_limits(limits);
    let mut n = 0usize;
    loop {
        let page = done_before + n;
        let (w, h) = dec.dimensions().map_err(|e| Error::new(path, format!("page {page}: {e}")))?;
        let info = PageInfo { width: w as usize, height: h as usize, sample: page_sample_type(&mut dec, path, page)? };
        match first {
            None => {
                let total = expected_total.unwrap_or(1).max(1);
                memory::check_shape(&[total, info.height, info.width], info.sample.bytes(), "this TIFF stack")
                    .map_err(|e| e.at(path))?;
                *meta = Some(first_page_metadata(&mut dec, path));
                if expected_total.is_none() {
                    let desc = dec.get_tag_ascii_string(Tag::ImageDescription).ok().unwrap_or_default();
                    if let Some(k) = imagej_value(&desc, "images").and_then(|v| v.parse::<usize>().ok()) {
                        memory::check_shape(&[k, info.height, info.width], info.sample.bytes(), "this TIFF stack")
                            .map_err(|e| e.at(path))?;
                    }
                }
                *first = Some(PageInfo { ..info });
            }
            Some(f) => {
                if f.width != info.width || f.height != info.height || f.sample != info.sample {
                    return Err(Error::new(
                        path,
                        format!(
                            "slice {page} is {}×{} {} but the first slice is {}×{} {}; all slices of a stack must match",
                            info.width, info.height, info.sample, f.width, f.height, f.sample
                        ),
                    ));
                }
                memory::check_shape(&[page + 1, info.height, info.width], info.sample.bytes(), "this TIFF stack")
                    .map_err(|e| e.at(path))?;
            }
        }
        let white_is_zero = dec.find_tag_unsigned::<u16>(Tag::PhotometricInterpretation).ok().flatten() == Some(0);
        let img = dec.read_image().map_err(|e| {
            Error::new(path, format!("page {page}: cannot decode ({e}); the file may be truncated or corrupt"))
        })?;
        // The `tiff` crate inverts WhiteIsZero pages for display (max − v, or 1 − v for floats).
        // Segmented stacks such as the ICL Berea sample are WhiteIsZero with labels that mean the
        // stored numbers (as ImageJ's pixel values and tifffile give them), so we undo it.
        let img = match img {
            DecodingResult::U8(v) if white_is_zero => DecodingResult::U8(v.into_iter().map(|s| u8::MAX - s).collect()),
            DecodingResult::U16(v) if white_is_zero => DecodingResult::U16(v.into_iter().map(|s| u16::MAX - s).collect()),
            DecodingResult::F32(v) if white_is_zero => DecodingResult::F32(v.into_iter().map(|s| 1.0 - s).collect()),
            other => other,
        };
        if white_is_zero && page == 0 {
            *inverted = true;
        }
        let want = info.width * info.height;
        let got_len = match &img {
            DecodingResult::U8(v) => v.len(),
            DecodingResult::U16(v) => v.len(),
            DecodingResult::F32(v) => v.len(),
            _ => 0,
        };
        if got_len != want {
            return Err(Error::new(path, format!("page {page}: decoded {got_len} samples, expected {want}")));
        }
        match (pages.as_mut(), img) {
            (None, DecodingResult::U8(v)) => *pages = Some(Pages::U8(v)),
            (None, DecodingResult::U16(v)) => *pages = Some(Pages::U16(v)),
            (None, DecodingResult::F32(v)) => *pages = Some(Pages::F32(v)),
            (Some(Pages::U8(acc)), DecodingResult::U8(v)) => acc.extend_from_slice(&v),
            (Some(Pages::U16(acc)), DecodingResult::U16(v)) => acc.extend_from_slice(&v),
            (Some(Pages::F32(acc)), DecodingResult::F32(v)) => acc.extend_from_slice(&v),
            _ => return Err(Error::new(path, format!("page {page}: sample type changed within the stack"))),
        }
        n += 1;
        if !dec.more_images() {
            break;
        }
        dec.next_image().map_err(|e| {
            Error::new(path, format!("after page {page}: cannot read the next page ({e}); the file may be truncated"))
        })?;
    }
    Ok(n)
}

/// Compare names so that embedded numbers sort by value (`s2` < `s10`).
pub fn natural_cmp(a: &str, b: &str) -> std::cmp::Ordering {
    fn chunks(s: &str) -> Vec<(bool, String)> {
        let mut out: Vec<(bool, String)> = Vec::new();
        for c in s.chars() {
            let d = c.is_ascii_digit();
            match out.last_mut() {
                Some((ld, t)) if *ld == d => t.push(c),
                _ => out.push((d, c.to_string())),
            }
        }
        out
    }
    let (ca, cb) = (chunks(a), chunks(b));
    for (x, y) in ca.iter().zip(cb.iter()) {
        let o = match (x.0, y.0) {
            (true, true) => {
                let xs = x.1.trim_start_matches('0');
                let ys = y.1.trim_start_matches('0');
                xs.len().cmp(&ys.len()).then_with(|| xs.cmp(ys)).then_with(|| x.1.len().cmp(&y.1.len()))
            }
            _ => x.1.cmp(&y.1),
        };
        if o != std::cmp::Ordering::Equal {
            return o;
        }
    }
    ca.len().cmp(&cb.len())
}

/// The TIFF files of a folder in natural order.
pub fn list_slices(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| Error::io(dir, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.is_file()
                && p.extension().map(|e| {
                    let e = e.to_string_lossy().to_ascii_lowercase();
                    e == "tif" || e == "tiff"
                }) == Some(true)
        })
        .collect();
    files.sort_by(|a, b| natural_cmp(&a.file_name().unwrap().to_string_lossy(), &b.file_name().unwrap().to_string_lossy()));
    if files.is_empty() {
        return Err(Error::new(dir, "folder holds no .tif/.tiff slices"));
    }
    Ok(files)
}

/// Read a multi-page TIFF file, or a folder of single-slice TIFFs, into a volume.
pub fn read_tiff(path: &Path) -> Result<Volume> {
    let mut first = None;
    let mut pages = None;
    let mut meta = None;
    let mut inverted = false;
    let nz = if path.is_dir() {
        let files = list_slices(path)?;
        let mut nz = 0;
        for f in &files {
            nz += read_pages(f, &mut first, &mut pages, &mut meta, Some(files.len()), nz, &mut inverted)?;
        }
        nz
    } else {
        read_pages(path, &mut first, &mut pages, &mut meta, None, 0, &mut inverted)?
    };
    let (first, pages, mut meta) = (first.unwrap(), pages.unwrap(), meta.unwrap());
    debug_assert_eq!(pages.sample_type(), first.sample);
    meta.provenance.source = Some(path.display().to_string());
    if inverted {
        meta.provenance.operations.push("WhiteIsZero (MinIsWhite) pages: samples kept as stored".into());
    }
    Ok(Volume::new(pages.into_data((nz, first.height, first.width)), meta))
}

/// The ImageJ description for a stack with this metadata.
fn imagej_description(vol: &Volume) -> String {
    let [nz, _, _] = vol.shape();
    let vs = vol.meta.voxel_size;
    let (lo, hi) = vol.data.min_max();
    let mut d = format!("ImageJ=1.11a\nimages={nz}\nslices={nz}\n");
    if vs.unit != LengthUnit::Voxel {
        d += &format!("unit={}\nspacing={}\n", vs.unit.imagej_name(), vs.z);
    }
    if lo.is_finite() {
        d += &format!("min={lo}\nmax={hi}\n");
    }
    d += "loop=false\n";
    d += &format!("rockvox={}\n", ascii_json(&serde_json::to_string(&vol.meta).expect("metadata serializes")));
    d
}

/// JSON with every non-ASCII character written as a \u escape: TIFF ASCII tags refuse other bytes,
/// and provenance carries units such as µm and names such as ν.
fn ascii_json(json: &str) -> String {
    let mut out = String::with_capacity(json.len());
    for c in json.chars() {
        if c.is_ascii() {
            out.push(c);
        } else {
            let mut buf = [0u16; 2];
            for u in c.encode_utf16(&mut buf) {
                out += &format!("\\u{u:04x}");
            }
        }
    }
    out
}

/// Pixels per unit as a TIFF rational (exact to 1e-6 of the unit).
fn resolution(size: f64) -> Rational {
    let d = (size * 1e6).round().clamp(1.0, u32::MAX as f64) as u32;
    Rational { n: 1_000_000, d }
}

fn write_stack<W: Write + Seek, K: tiff::encoder::TiffKind>(
    enc: &mut TiffEncoder<W, K>,
    vol: &Volume,
    path: &Path,
) -> Result<()> {
    let [nz, ny, nx] = vol.shape();
    let desc = imagej_description(vol);
    let vs = vol.meta.voxel_size;
    let terr = |e: tiff::TiffError| Error::new(path, format!("writing TIFF: {e}"));
    macro_rules! pages {
        ($a:expr, $ct:ty) => {{
            let a = $a.as_standard_layout();
            let flat = a.as_slice().unwrap();
            for z in 0..nz {
                let mut img = enc.new_image::<$ct>(nx as u32, ny as u32).map_err(terr)?;
                if z == 0 {
                    img.encoder().write_tag(Tag::ImageDescription, desc.as_str()).map_err(terr)?;
                }
                if vs.unit != LengthUnit::Voxel {
                    img.resolution_unit(ResolutionUnit::None);
                    img.x_resolution(resolution(vs.x));
                    img.y_resolution(resolution(vs.y));
                }
                img.write_data(&flat[z * nx * ny..(z + 1) * nx * ny]).map_err(terr)?;
            }
        }};
    }
    match &vol.data {
        VoxelData::U8(a) => pages!(a, colortype::Gray8),
        VoxelData::U16(a) => pages!(a, colortype::Gray16),
        VoxelData::F32(a) => pages!(a, colortype::Gray32Float),
    }
    Ok(())
}

/// Write a volume as one multi-page TIFF (atomically: temp file, then rename).
pub fn write_tiff(path: &Path, vol: &Volume, compression: TiffCompression) -> Result<()> {
    let comp = match compression {
        TiffCompression::None => Compression::Uncompressed,
        TiffCompression::Lzw => Compression::Lzw,
        TiffCompression::Deflate => Compression::Deflate(DeflateLevel::Balanced),
        TiffCompression::PackBits => Compression::Packbits,
    };
    let bytes = vol.data.len() as u64 * vol.data.sample_type().bytes() as u64;
    crate::atomic::with_temp_path(path, |tmp| {
        let file = File::create(tmp).map_err(|e| Error::io(path, e))?;
        let w = std::io::BufWriter::with_capacity(1 << 20, file);
        // Leave room for tags: classic TIFF offsets are 32-bit.
        if bytes > (u32::MAX as u64) - (64 << 20) {
            let mut enc = TiffEncoder::new_big(w).map_err(|e| Error::new(path, e.to_string()))?.with_compression(comp);
            write_stack(&mut enc, vol, path)
        } else {
            let mut enc = TiffEncoder::new(w).map_err(|e| Error::new(path, e.to_string()))?.with_compression(comp);
            write_stack(&mut enc, vol, path)
        }
    })
}

#[cfg(test)]
mod tests {
    use super::{ascii_json, natural_cmp};
    #[test]
    fn provenance_json_is_ascii_and_reads_back() {
        let j = serde_json::to_string(&serde_json::json!({"op": "voxels 30 µm, ν 0.25, 𝜏"})).unwrap();
        let a = ascii_json(&j);
        assert!(a.is_ascii());
        assert_eq!(serde_json::from_str::<serde_json::Value>(&a).unwrap(), serde_json::from_str::<serde_json::Value>(&j).unwrap());
    }
    #[test]
    fn natural_order() {
        let mut v = vec!["s10.tif", "s2.tif", "s1.tif", "s02b.tif"];
        v.sort_by(|a, b| natural_cmp(a, b));
        assert_eq!(v, vec!["s1.tif", "s2.tif", "s02b.tif", "s10.tif"]);
    }
}
