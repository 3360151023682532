//! A slice of a scalar field as a picture with a colour bar: the scale (linear or log) chosen so
//! that the field shows, the values' unit on the bar, solid in grey.

use plotters::coord::Shift;
use plotters::prelude::*;
use rockvox_io::png_slice::{colour, Colormap};

/// How values map to colours.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Scale {
    /// Linear between the 1st and 99th percentiles (one hot spot does not wash out the rest).
    Linear,
    /// log10 between the 1st and 99.9th percentiles of the positive values.
    Log,
}

/// A `w` × `h` slice (row-major, row 0 at the top; NaN = solid) drawn as a map with a colour
/// bar labelled `bar_label`. PNG bytes.
pub fn field_map_png(values: &[f64], w: usize, h: usize, title: &str, bar_label: &str, scale: Scale) -> Vec<u8> {
    let cell = (420 / w.max(h)).max(1) as u32;
    let (mw, mh) = (cell * w as u32, cell * h as u32);
    let size = ((mw + 130).max(7 * bar_label.chars().count() as u32 + 30), mh + 64);
    super::png(size, |root| draw_field_map(root, values, w, h, cell, title, bar_label, scale))
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

/// The colour range: (lo, hi) in the scale's units (log10 for `Log`).
fn range(values: &[f64], scale: Scale) -> (f64, f64) {
    let mut v: Vec<f64> = match scale {
        Scale::Linear => values.iter().copied().filter(|x| x.is_finite()).collect(),
        Scale::Log => values.iter().copied().filter(|x| x.is_finite() && *x > 0.0).map(f64::log10).collect(),
    };
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let (lo, hi) = match scale {
        Scale::Linear => (percentile(&v, 0.01), percentile(&v, 0.99)),
        Scale::Log => (percentile(&v, 0.01), percentile(&v, 0.999)),
    };
    if !(lo.is_finite() && hi.is_finite()) {
        (0.0, 1.0)
    } else if hi > lo {
        (lo, hi)
    } else {
        (lo - 0.5, lo + 0.5)
    }
}

#[allow(clippy::too_many_arguments)]
fn draw_field_map<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, values: &[f64], w: usize, h: usize, cell: u32, title: &str, bar_label: &str, scale: Scale) {
    root.fill(&WHITE).ok();
    let (lo, hi) = range(values, scale);
    let t_of = |v: f64| -> Option<f64> {
        if !v.is_finite() {
            return None;
        }
        let x = match scale {
            Scale::Linear => v,
            Scale::Log => {
                if v <= 0.0 {
                    return Some(0.0);
                }
                v.log10()
            }
        };
        Some((x - lo) / (hi - lo))
    };
    root.draw(&Text::new(title.to_string(), (10, 6), ("sans-serif", 16).into_font())).ok();
    let unit = format!("colour: {bar_label}{}", if scale == Scale::Log { " (log scale)" } else { "" });
    root.draw(&Text::new(unit, (10, 28), ("sans-serif", 12).into_font())).ok();
    let (ox, oy) = (10i32, 50i32);
    let c = cell as i32;
    for row in 0..h {
        for col in 0..w {
            let rgb = match t_of(values[row * w + col]) {
                None => [150, 150, 150],
                Some(t) => colour(Colormap::Viridis, t),
            };
            let (x0, y0) = (ox + col as i32 * c, oy + row as i32 * c);
            root.draw(&Rectangle::new([(x0, y0), (x0 + c, y0 + c)], RGBColor(rgb[0], rgb[1], rgb[2]).filled())).ok();
        }
    }
    // The bar: a gradient with its axis in the field's units.
    let bx = ox + (w as i32) * c + 20;
    let bh = (h as i32) * c;
    let steps = 64;
    for k in 0..steps {
        let t = 1.0 - (k as f64 + 0.5) / steps as f64;
        let rgb = colour(Colormap::Viridis, t);
        let y0 = oy + k * bh / steps;
        let y1 = oy + (k + 1) * bh / steps;
        root.draw(&Rectangle::new([(bx, y0), (bx + 18, y1)], RGBColor(rgb[0], rgb[1], rgb[2]).filled())).ok();
    }
    root.draw(&Rectangle::new([(bx, oy), (bx + 18, oy + bh)], BLACK.stroke_width(1))).ok();
    let ticks = 5;
    for k in 0..=ticks {
        let t = k as f64 / ticks as f64;
        let v = lo + (hi - lo) * t;
        let label = match scale {
            Scale::Linear => fmt(v),
            Scale::Log => fmt(10f64.powf(v)),
        };
        let y = oy + bh - (t * bh as f64) as i32;
        root.draw(&PathElement::new(vec![(bx + 18, y), (bx + 23, y)], BLACK)).ok();
        root.draw(&Text::new(label, (bx + 26, y - 6), ("sans-serif", 12).into_font())).ok();
    }
}

fn fmt(v: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else if v.abs() >= 1e4 || v.abs() < 1e-2 {
        format!("{v:.2e}")
    } else {
        format!("{v:.3}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn log_range_ignores_a_single_hot_spot() {
        // A field of ones with one value of 1e6: the log range ends near 1, not 1e6.
        let mut v = vec![1.0; 10_000];
        v[0] = 1e6;
        for x in v.iter_mut().skip(1).step_by(2) {
            *x = 10.0;
        }
        let (lo, hi) = range(&v, Scale::Log);
        assert!((lo - 0.0).abs() < 1e-12 && (hi - 1.0).abs() < 1e-12, "{lo} {hi}");
        let png = field_map_png(&v[..100], 10, 10, "t", "u", Scale::Log);
        assert_eq!(&png[1..4], b"PNG");
    }
}
