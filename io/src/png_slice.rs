//! PNG pictures of one slice, for quick looks and reports.

use crate::error::{Error, ParseError, Result};
use crate::volume::{Volume, VoxelData};
use image::{ImageFormat, RgbImage};
use std::path::Path;

/// Axis normal to a slice.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Axis {
    X,
    Y,
    Z,
}

impl std::str::FromStr for Axis {
    type Err = ParseError;
    fn from_str(s: &str) -> std::result::Result<Self, ParseError> {
        match s.to_ascii_lowercase().as_str() {
            "x" => Ok(Axis::X),
            "y" => Ok(Axis::Y),
            "z" => Ok(Axis::Z),
            o => Err(ParseError(format!("axis '{o}' must be x, y or z"))),
        }
    }
}

/// How sample values become colours.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Colormap {
    /// Black to white over the slice's range (or labels' default: pore black, solid light).
    #[default]
    Gray,
    /// Perceptually uniform dark-blue → green → yellow.
    Viridis,
    /// One distinct colour per label.
    Labels,
}

impl std::str::FromStr for Colormap {
    type Err = ParseError;
    fn from_str(s: &str) -> std::result::Result<Self, ParseError> {
        match s.to_ascii_lowercase().as_str() {
            "gray" | "grey" => Ok(Colormap::Gray),
            "viridis" => Ok(Colormap::Viridis),
            "labels" => Ok(Colormap::Labels),
            o => Err(ParseError(format!("colour map '{o}' must be gray, viridis or labels"))),
        }
    }
}

// Viridis sampled at 9 points (matplotlib's published table), linearly interpolated between.
const VIRIDIS: [[f64; 3]; 9] = [
    [68.0, 1.0, 84.0],
    [71.0, 44.0, 122.0],
    [59.0, 81.0, 139.0],
    [44.0, 113.0, 142.0],
    [33.0, 144.0, 141.0],
    [39.0, 173.0, 129.0],
    [92.0, 200.0, 99.0],
    [170.0, 220.0, 50.0],
    [253.0, 231.0, 37.0],
];

const LABEL_COLOURS: [[u8; 3]; 8] = [
    [20, 20, 20],
    [200, 190, 170],
    [40, 110, 220],
    [220, 70, 40],
    [60, 170, 80],
    [190, 90, 200],
    [240, 200, 40],
    [90, 200, 210],
];

pub fn colour(map: Colormap, t: f64) -> [u8; 3] {
    let t = if t.is_finite() { t.clamp(0.0, 1.0) } else { 0.0 };
    match map {
        Colormap::Gray | Colormap::Labels => {
            let g = (t * 255.0).round() as u8;
            [g, g, g]
        }
        Colormap::Viridis => {
            let x = t * 8.0;
            let i = (x.floor() as usize).min(7);
            let f = x - i as f64;
            let c = |k: usize| (VIRIDIS[i][k] * (1.0 - f) + VIRIDIS[i + 1][k] * f).round() as u8;
            [c(0), c(1), c(2)]
        }
    }
}

pub fn label_colour(label: u8) -> [u8; 3] {
    LABEL_COLOURS[label as usize % LABEL_COLOURS.len()]
}

/// Render slice `index` normal to `axis` as an RGB image (width = the slice's first in-plane axis).
pub fn render_slice(vol: &Volume, axis: Axis, index: usize, map: Colormap) -> Result<RgbImage> {
    let [nz, ny, nx] = vol.shape();
    let (w, h, n) = match axis {
        Axis::Z => (nx, ny, nz),
        Axis::Y => (nx, nz, ny),
        Axis::X => (ny, nz, nx),
    };
    if index >= n {
        return Err(Error::msg(format!("slice {index} is outside the volume: the {axis:?} axis has {n} slices")));
    }
    let at = |u: usize, v: usize| -> (usize, usize, usize) {
        match axis {
            Axis::Z => (index, v, u),
            Axis::Y => (v, index, u),
            Axis::X => (v, u, index),
        }
    };
    let map = if vol.is_labels() && map == Colormap::Gray { Colormap::Labels } else { map };
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for v in 0..h {
        for u in 0..w {
            let (z, y, x) = at(u, v);
            let s = vol.data.get_f64(z, y, x);
            if s.is_finite() {
                lo = lo.min(s);
                hi = hi.max(s);
            }
        }
    }
    let span = if hi > lo { hi - lo } else { 1.0 };
    let mut img = RgbImage::new(w as u32, h as u32);
    for v in 0..h {
        for u in 0..w {
            let (z, y, x) = at(u, v);
            let px = match (&vol.data, map) {
                (VoxelData::U8(a), Colormap::Labels) => label_colour(a[[z, y, x]]),
                _ => colour(map, (vol.data.get_f64(z, y, x) - lo) / span),
            };
            img.put_pixel(u as u32, v as u32, image::Rgb(px));
        }
    }
    Ok(img)
}

/// Encode an image as PNG bytes.
pub fn png_bytes(img: &RgbImage) -> Vec<u8> {
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, ImageFormat::Png).expect("PNG encoding to memory cannot fail");
    out.into_inner()
}

/// Write slice `index` normal to `axis` to a PNG file.
pub fn write_slice_png(path: &Path, vol: &Volume, axis: Axis, index: usize, map: Colormap) -> Result<()> {
    let img = render_slice(vol, axis, index, map).map_err(|e| e.at(path))?;
    crate::atomic::write_bytes(path, &png_bytes(&img))
}
