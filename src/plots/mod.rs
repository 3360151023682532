//! Figures for reports: SVG (text stays text, for the HTML report) and PNG (for files a user
//! opens directly), drawn by the same code with plotters. PNG text uses the bundled DejaVu Sans
//! (its licence beside it), so no system font library is needed.

pub mod field_map;

use plotters::coord::Shift;
use plotters::prelude::*;

/// Register the bundled font once, for the bitmap backend.
fn font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let bytes: &'static [u8] = include_bytes!("DejaVuSans.ttf");
        plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).ok();
    });
}

/// Draw with `f` into a PNG of `size` pixels.
pub fn png<F>(size: (u32, u32), f: F) -> Vec<u8>
where
    F: FnOnce(&DrawingArea<BitMapBackend<'_>, Shift>),
{
    font();
    let mut buf = vec![255u8; (size.0 * size.1 * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, size).into_drawing_area();
        f(&root);
        root.present().ok();
    }
    let img = image::RgbImage::from_raw(size.0, size.1, buf).expect("buffer size");
    rockvox_io::png_slice::png_bytes(&img)
}

/// Draw with `f` into an SVG string of `size` pixels.
pub fn svg<F>(size: (u32, u32), f: F) -> String
where
    F: FnOnce(&DrawingArea<SVGBackend<'_>, Shift>),
{
    // Text layout measures glyphs with the bundled font, for SVG too.
    font();
    let mut s = String::new();
    {
        let root = SVGBackend::with_string(&mut s, size).into_drawing_area();
        f(&root);
        root.present().ok();
    }
    s
}

/// A named series of `(x, centre, band low, band high)`.
pub type BandSeries<'a> = (&'a str, Vec<(f64, f64, f64, f64)>);

/// A curve with a band, per series: `(name, [(x, centre, band low, band high)])` (no band where
/// low = high everywhere).
pub fn draw_bands<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, series: &[BandSeries], title: &str, xlabel: &str, ylabel: &str) {
    root.fill(&WHITE).ok();
    let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for &(x, m, lo, hi) in series.iter().flat_map(|s| s.1.iter()) {
        if m.is_finite() {
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(m).min(lo);
            y1 = y1.max(m).max(hi);
        }
    }
    if !(x1 > x0) {
        x1 = x0 + 1.0;
    }
    if !(y1 > y0) {
        y1 = y0 + 1.0;
    }
    let pad = (y1 - y0) * 0.05;
    // A positive quantity's axis does not go below zero.
    let ylo = if y0 >= 0.0 { (y0 - pad).max(0.0) } else { y0 - pad };
    let Ok(mut c) = ChartBuilder::on(root).caption(title, ("sans-serif", 18)).margin(10).x_label_area_size(40).y_label_area_size(60).build_cartesian_2d(x0..x1, ylo..(y1 + pad)) else {
        return;
    };
    c.configure_mesh().x_desc(xlabel).y_desc(ylabel).draw().ok();
    for (i, (name, pts)) in series.iter().enumerate() {
        let col = Palette99::pick(i).to_rgba();
        let mut poly: Vec<(f64, f64)> = pts.iter().map(|&(x, _, _, hi)| (x, hi)).collect();
        poly.extend(pts.iter().rev().map(|&(x, _, lo, _)| (x, lo)));
        if pts.iter().any(|p| p.3 > p.2) {
            c.draw_series(std::iter::once(Polygon::new(poly, col.mix(0.2).filled()))).ok();
        }
        c.draw_series(LineSeries::new(pts.iter().map(|&(x, m, _, _)| (x, m)), col.stroke_width(2)))
            .map(|l| l.label(*name).legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], col)))
            .ok();
    }
    c.configure_series_labels().background_style(WHITE.mix(0.8)).border_style(BLACK).draw().ok();
}

pub fn histogram_svg(centres: &[f64], counts: &[u64], title: &str, xlabel: &str, log_y: bool) -> String {
    svg((640, 360), |root| draw_histogram(root, centres, counts, title, xlabel, log_y))
}

/// [`histogram_svg`] as PNG.
pub fn histogram_png(centres: &[f64], counts: &[u64], title: &str, xlabel: &str, log_y: bool) -> Vec<u8> {
    png((640, 360), |root| draw_histogram(root, centres, counts, title, xlabel, log_y))
}

pub fn draw_histogram<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, centres: &[f64], counts: &[u64], title: &str, xlabel: &str, log_y: bool) {
    {
        root.fill(&WHITE).ok();
        let (lo, hi) = (centres.first().copied().unwrap_or(0.0), centres.last().copied().unwrap_or(1.0));
        let w = if centres.len() > 1 { centres[1] - centres[0] } else { 1.0 };
        let ymax = counts.iter().copied().max().unwrap_or(1).max(1) as f64;
        let mut builder = ChartBuilder::on(root);
        let chart = builder.caption(title, ("sans-serif", 18)).margin(10).x_label_area_size(40).y_label_area_size(60);
        if log_y {
            let Ok(mut c) = chart.build_cartesian_2d((lo - w)..(hi + w), (0.8f64..ymax * 1.5).log_scale()) else {
                return;
            };
            c.configure_mesh().x_desc(xlabel).y_desc("voxels").draw().ok();
            c.draw_series(centres.iter().zip(counts).filter(|(_, &n)| n > 0).map(|(&x, &n)| {
                Rectangle::new([(x - w / 2.0, 0.8), (x + w / 2.0, n as f64)], BLUE.mix(0.7).filled())
            }))
            .ok();
        } else {
            let Ok(mut c) = chart.build_cartesian_2d((lo - w)..(hi + w), 0f64..ymax * 1.05) else {
                return;
            };
            c.configure_mesh().x_desc(xlabel).y_desc("voxels").draw().ok();
            c.draw_series(centres.iter().zip(counts).map(|(&x, &n)| {
                Rectangle::new([(x - w / 2.0, 0.0), (x + w / 2.0, n as f64)], BLUE.mix(0.7).filled())
            }))
            .ok();
        }
    }
}

/// Lines `y(x)`, one per series, with a legend.
pub fn lines_svg(series: &[(&str, Vec<(f64, f64)>)], title: &str, xlabel: &str, ylabel: &str) -> String {
    svg((640, 360), |root| draw_lines(root, series, title, xlabel, ylabel))
}

/// [`lines_svg`] as PNG.
pub fn lines_png(series: &[(&str, Vec<(f64, f64)>)], title: &str, xlabel: &str, ylabel: &str) -> Vec<u8> {
    png((640, 360), |root| draw_lines(root, series, title, xlabel, ylabel))
}

pub fn draw_lines<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, series: &[(&str, Vec<(f64, f64)>)], title: &str, xlabel: &str, ylabel: &str) {
    {
        root.fill(&WHITE).ok();
        let pts = series.iter().flat_map(|s| s.1.iter());
        let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
        for &(x, y) in pts {
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
        if !(x1 > x0) {
            x1 = x0 + 1.0;
        }
        if !(y1 > y0) {
            y1 = y0 + 1.0;
        }
        let pad = (y1 - y0) * 0.05;
        let Ok(mut c) = ChartBuilder::on(root)
            .caption(title, ("sans-serif", 18))
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(x0..x1, (y0 - pad)..(y1 + pad))
        else {
            return;
        };
        let span = y1 - y0;
        c.configure_mesh().x_desc(xlabel).y_desc(ylabel).y_label_formatter(&|v| tick(*v, span)).draw().ok();
        for (i, (name, s)) in series.iter().enumerate() {
            let col = Palette99::pick(i).to_rgba();
            c.draw_series(LineSeries::new(s.iter().copied(), col.stroke_width(2)))
                .map(|l| l.label(*name).legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], col)))
                .ok();
        }
        c.configure_series_labels().background_style(WHITE.mix(0.8)).border_style(BLACK).draw().ok();
    }
}

/// A tick label with as many digits as the axis span needs (so that ticks 1.00e-4 and 1.02e-4 do
/// not both read 0.0001).
fn tick(v: f64, span: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let mag = v.abs().max(span).log10().floor();
    if !(-3.0..5.0).contains(&mag) {
        // Scientific, with digits down to a hundredth of the span.
        let digits = ((v.abs().log10().floor() - (span / 100.0).log10().floor()).max(1.0) as usize).min(6);
        format!("{v:.digits$e}")
    } else {
        let digits = (-(span / 100.0).log10().floor()).max(0.0) as usize;
        format!("{v:.digits$}")
    }
}

/// Bars of height `values` centred on `centres` (equal widths), as PNG.
pub fn bars_png(centres: &[f64], values: &[f64], title: &str, xlabel: &str, ylabel: &str) -> Vec<u8> {
    png((640, 360), |root| draw_bars(root, centres, values, title, xlabel, ylabel))
}

/// [`bars_png`] as SVG.
pub fn bars_svg(centres: &[f64], values: &[f64], title: &str, xlabel: &str, ylabel: &str) -> String {
    svg((640, 360), |root| draw_bars(root, centres, values, title, xlabel, ylabel))
}

pub fn draw_bars<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, centres: &[f64], values: &[f64], title: &str, xlabel: &str, ylabel: &str) {
    root.fill(&WHITE).ok();
    let w = if centres.len() > 1 { (centres[1] - centres[0]).abs().max(1e-12) } else { 1.0 };
    let lo = centres.iter().cloned().fold(f64::INFINITY, f64::min);
    let hi = centres.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let (lo, hi) = if lo.is_finite() { (lo - w, hi + w) } else { (0.0, 1.0) };
    let ymax = values.iter().cloned().fold(0.0, f64::max).max(1e-12);
    let Ok(mut c) = ChartBuilder::on(root).caption(title, ("sans-serif", 18)).margin(10).x_label_area_size(40).y_label_area_size(60).build_cartesian_2d(lo..hi, 0f64..ymax * 1.05) else {
        return;
    };
    c.configure_mesh().x_desc(xlabel).y_desc(ylabel).draw().ok();
    c.draw_series(centres.iter().zip(values).map(|(&x, &v)| Rectangle::new([(x - w / 2.0, 0.0), (x + w / 2.0, v)], BLUE.mix(0.7).filled()))).ok();
}

/// Bin centres from equal bins given by their upper edges.
pub fn centres_of_upper_edges(edges: &[f64]) -> Vec<f64> {
    let w = if edges.len() > 1 { edges[1] - edges[0] } else { edges.first().copied().unwrap_or(1.0) };
    edges.iter().map(|e| e - w / 2.0).collect()
}

/// A named series of (S_w, k_rw, k_rn): a fitted curve to draw.
pub type NamedKr<'a> = (&'a str, Vec<(f64, f64, f64)>);

/// Relative-permeability points with fitted curves: linear k_r on the left, log k_r on the
/// right. `points`: (S_w, k_rw, k_rn); `fits`: each fit's name and its (S_w, k_rw, k_rn), the
/// first drawn solid and the others dashed.
pub fn relperm_png(points: &[(f64, f64, f64)], fits: &[NamedKr], title: &str) -> Vec<u8> {
    png((1000, 400), |root| {
        root.fill(&WHITE).ok();
        let panels = root.split_evenly((1, 2));
        let fitted = || fits.iter().flat_map(|(_, c)| c.iter());
        for (k, area) in panels.iter().enumerate() {
            let log = k == 1;
            let kmax = points.iter().flat_map(|p| [p.1, p.2]).chain(fitted().flat_map(|c| [c.1, c.2])).fold(0.0, f64::max).max(1e-6) * 1.05;
            let kmin = points.iter().flat_map(|p| [p.1, p.2]).filter(|v| *v > 0.0).fold(kmax, f64::min).max(kmax * 1e-4) / 2.0;
            let cap = format!("{title} ({})", if log { "log scale" } else { "linear" });
            // The log panel plots log10 k_r on a linear axis, labelled with k_r itself.
            let y = |v: f64| if log { v.log10() } else { v };
            let (y0, y1) = if log { (kmin.log10(), kmax.log10()) } else { (0.0, kmax) };
            let Ok(mut c) = ChartBuilder::on(area).caption(cap, ("sans-serif", 16)).margin(10).x_label_area_size(40).y_label_area_size(60).build_cartesian_2d(0f64..1f64, y0..y1) else { continue };
            let fmt = |v: &f64| if log { format!("{:.0e}", 10f64.powf(*v)) } else { format!("{v:.2}") };
            c.configure_mesh().x_desc("S_w").y_desc("relative permeability k_r").y_label_formatter(&fmt).draw().ok();
            for (i, (name, pick)) in [("k_rw", 0usize), ("k_rn", 1)].iter().enumerate() {
                let col = Palette99::pick(i).to_rgba();
                let val = |t: &(f64, f64, f64)| if *pick == 0 { t.1 } else { t.2 };
                let pos = |v: f64| !log || v > 0.0;
                // One line style per fit: solid, then dashed.
                for (j, (fit, curve)) in fits.iter().enumerate() {
                    let at: Vec<(f64, f64)> = curve.iter().filter(|t| pos(val(t))).map(|t| (t.0, y(val(t)))).collect();
                    let label = format!("{name} {fit}");
                    let drawn = if j == 0 {
                        c.draw_series(LineSeries::new(at, col.stroke_width(2)))
                    } else {
                        c.draw_series(DashedLineSeries::new(at, 8, 5, col.stroke_width(2)))
                    };
                    // The legend shows the line's style: a gap in the dashed ones.
                    drawn
                        .map(|l| {
                            l.label(label).legend(move |(x, y)| {
                                let pts = if j == 0 { vec![(x, y), (x + 20, y)] } else { vec![(x, y), (x + 8, y)] };
                                let tail = if j == 0 { vec![] } else { vec![(x + 13, y), (x + 20, y)] };
                                EmptyElement::at((x, y)) + PathElement::new(pts, col) + PathElement::new(tail, col)
                            })
                        })
                        .ok();
                }
                c.draw_series(points.iter().filter(|t| pos(val(t))).map(|t| Circle::new((t.0, y(val(t))), 4, col.filled()))).ok();
            }
            c.configure_series_labels().background_style(WHITE.mix(0.8)).border_style(BLACK).draw().ok();
        }
    })
}
