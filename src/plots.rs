//! Figures for reports, drawn as SVG with plotters (text stays text, so no font files are needed).

use plotters::prelude::*;

/// A bar histogram. `log_y` draws counts on a log scale (useful when one phase dominates).
pub fn histogram_svg(centres: &[f64], counts: &[u64], title: &str, xlabel: &str, log_y: bool) -> String {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (640, 360)).into_drawing_area();
        root.fill(&WHITE).ok();
        let (lo, hi) = (centres.first().copied().unwrap_or(0.0), centres.last().copied().unwrap_or(1.0));
        let w = if centres.len() > 1 { centres[1] - centres[0] } else { 1.0 };
        let ymax = counts.iter().copied().max().unwrap_or(1).max(1) as f64;
        let mut builder = ChartBuilder::on(&root);
        let chart = builder.caption(title, ("sans-serif", 18)).margin(10).x_label_area_size(40).y_label_area_size(60);
        if log_y {
            let mut c = chart.build_cartesian_2d((lo - w)..(hi + w), (0.8f64..ymax * 1.5).log_scale()).unwrap();
            c.configure_mesh().x_desc(xlabel).y_desc("voxels").draw().ok();
            c.draw_series(centres.iter().zip(counts).filter(|(_, &n)| n > 0).map(|(&x, &n)| {
                Rectangle::new([(x - w / 2.0, 0.8), (x + w / 2.0, n as f64)], BLUE.mix(0.7).filled())
            }))
            .ok();
        } else {
            let mut c = chart.build_cartesian_2d((lo - w)..(hi + w), 0f64..ymax * 1.05).unwrap();
            c.configure_mesh().x_desc(xlabel).y_desc("voxels").draw().ok();
            c.draw_series(centres.iter().zip(counts).map(|(&x, &n)| {
                Rectangle::new([(x - w / 2.0, 0.0), (x + w / 2.0, n as f64)], BLUE.mix(0.7).filled())
            }))
            .ok();
        }
        root.present().ok();
    }
    svg
}

/// Lines `y(x)`, one per series, with a legend.
pub fn lines_svg(series: &[(&str, Vec<(f64, f64)>)], title: &str, xlabel: &str, ylabel: &str) -> String {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (640, 360)).into_drawing_area();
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
        let mut c = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 18))
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(x0..x1, (y0 - pad)..(y1 + pad))
            .unwrap();
        c.configure_mesh().x_desc(xlabel).y_desc(ylabel).draw().ok();
        for (i, (name, s)) in series.iter().enumerate() {
            let col = Palette99::pick(i).to_rgba();
            c.draw_series(LineSeries::new(s.iter().copied(), col.stroke_width(2)))
                .map(|l| l.label(*name).legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], col)))
                .ok();
        }
        c.configure_series_labels().background_style(WHITE.mix(0.8)).border_style(BLACK).draw().ok();
        root.present().ok();
    }
    svg
}
