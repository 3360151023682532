//! Several conductivity sweeps side by side: mixtures, mesh sizes, rocks or seeds, each a sweep of
//! its own (`rockvox sim conductivity -o DIR`), overlaid as the seed's plots of conductivity
//! against stress per mixture (Figs 5.5–5.8) and against concentration per sweep.
//!
//! Each sweep is named by the settings that differ between the sweeps (e.g. `dist=mix:20/40mesh@1,
//! 40/70mesh@9`), so the legend says what was varied.

use super::sweep::Point;
use crate::error::{fail, Result};

/// One sweep to compare: its settings (as `conductivity.json` keeps them) and its points.
#[derive(Clone, Debug)]
pub struct Sweep {
    pub settings: serde_json::Value,
    pub points: Vec<Point>,
}

/// The name of each sweep: the settings in which it differs from the others, `key=value` joined by
/// `; `, in the settings' key order. Sweeps that differ in nothing are numbered.
pub fn labels(sweeps: &[Sweep]) -> Vec<String> {
    let keys: Vec<String> = sweeps.first().and_then(|s| s.settings.as_object()).map(|o| o.keys().cloned().collect()).unwrap_or_default();
    let text = |v: &serde_json::Value| match v {
        serde_json::Value::String(s) => s.clone(),
        serde_json::Value::Array(a) => a.iter().map(|x| x.as_str().map(str::to_string).unwrap_or_else(|| x.to_string())).collect::<Vec<_>>().join(","),
        o => o.to_string(),
    };
    let varied: Vec<&String> = keys.iter().filter(|k| sweeps.iter().any(|s| s.settings[k.as_str()] != sweeps[0].settings[k.as_str()])).collect();
    sweeps
        .iter()
        .enumerate()
        .map(|(i, s)| {
            if varied.is_empty() {
                format!("sweep {}", i + 1)
            } else {
                varied.iter().map(|k| format!("{k}={}", text(&s.settings[k.as_str()]))).collect::<Vec<_>>().join("; ")
            }
        })
        .collect()
}

/// Series of `y` against `x`, one per sweep and value of `by` (e.g. per sweep and concentration),
/// each sorted by x; closed fractures included (their conductivity is 0).
fn series(sweeps: &[Sweep], names: &[String], by: impl Fn(&Point) -> f64, by_name: impl Fn(f64) -> String, x: impl Fn(&Point) -> f64, y: impl Fn(&Point) -> f64) -> Vec<(String, Vec<(f64, f64)>)> {
    let mut out = Vec::new();
    for (s, name) in sweeps.iter().zip(names) {
        let mut keys: Vec<f64> = s.points.iter().map(&by).collect();
        keys.sort_by(f64::total_cmp);
        keys.dedup();
        for k in keys {
            let mut v: Vec<(f64, f64)> = s.points.iter().filter(|p| by(p) == k).map(|p| (x(p), y(p))).collect();
            v.sort_by(|a, b| a.0.total_cmp(&b.0));
            out.push((format!("{name}, {}", by_name(k)), v));
        }
    }
    out
}

/// What [`compare`] makes.
pub struct Comparison {
    /// Every point with its sweep's name.
    pub csv: String,
    /// File name and PNG of each plot.
    pub plots: Vec<(&'static str, Vec<u8>)>,
}

/// The comparison: a CSV of every point with its sweep's name, and the plots: conductivity
/// against stress per sweep and concentration, conductivity and width against concentration per
/// sweep and stress, k/D_e² against stress per sweep and concentration.
pub fn compare(sweeps: &[Sweep]) -> Result<Comparison> {
    if sweeps.is_empty() {
        fail!("no sweep to compare");
    }
    let names = labels(sweeps);
    let mut csv = String::from("sweep,concentration_lb_ft2,stress_psi,grains,width_mm,porosity,conductivity_md_ft,k_over_de2,closed\n");
    for (s, name) in sweeps.iter().zip(&names) {
        for p in &s.points {
            csv += &format!("\"{}\",{},{},{},{},{},{},{},{}\n", name.replace('"', "'"), p.concentration_lb_ft2, p.stress_psi, p.grains, p.width_mm, p.porosity, p.conductivity_md_ft, p.k_over_de2, p.closed);
        }
    }
    let conc = |p: &Point| p.concentration_lb_ft2;
    let stress = |p: &Point| p.stress_psi;
    let lb = |c: f64| format!("{c} lb/ft²");
    let psi = |s: f64| format!("{s:.0} psi");
    let png = |s: Vec<(String, Vec<(f64, f64)>)>, title: &str, xl: &str, yl: &str| {
        let refs: Vec<(&str, Vec<(f64, f64)>)> = s.iter().map(|(n, v)| (n.as_str(), v.clone())).collect();
        crate::plots::lines_png(&refs, title, xl, yl)
    };
    let plots = vec![
        ("conductivity_stress.png", png(series(sweeps, &names, conc, lb, stress, |p| p.conductivity_md_ft), "Conductivity against stress, per sweep", "closure stress (psi)", "conductivity (md-ft)")),
        ("conductivity_concentration.png", png(series(sweeps, &names, stress, psi, |p| p.concentration_lb_ft2.log10(), |p| p.conductivity_md_ft), "Conductivity against concentration, per sweep", "log10 concentration (lb/ft²)", "conductivity (md-ft)")),
        ("width_concentration.png", png(series(sweeps, &names, stress, psi, |p| p.concentration_lb_ft2.log10(), |p| p.width_mm), "Fracture width against concentration, per sweep", "log10 concentration (lb/ft²)", "width (mm)")),
        ("k_de2_stress.png", png(series(sweeps, &names, conc, lb, stress, |p| p.k_over_de2), "k/D_e² against stress, per sweep", "closure stress (psi)", "k / D_e²")),
    ];
    Ok(Comparison { csv, plots })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn point(c: f64, s: f64, k: f64) -> Point {
        serde_json::from_value(serde_json::json!({
            "concentration_lb_ft2": c, "stress_psi": s, "grains": 10, "monolayer": false, "dem_porosity": 0.4,
            "height_mm": 1.0, "embedment_mm": [0.0, 0.0], "interaction_mm": 0.0, "width_mm": 1.0, "porosity": 0.4,
            "k_darcy": [k, k], "conductivity_xy_md_ft": [k, k], "conductivity_md_ft": k, "de_mm": 0.5, "k_over_de2": 0.001,
            "voxel_mm": 0.03, "voxels": 1000, "lbm_seconds": 1.0, "dem_seconds": 1.0
        }))
        .unwrap()
    }

    /// Sweeps are named by what differs between them, and every point reaches the CSV under its
    /// sweep's name; an old record without `closed` reads as open.
    #[test]
    fn sweeps_are_named_by_what_differs() {
        let set = |dist: &str| serde_json::json!({"dist": dist, "material": "ceramic", "rock": "sandstone", "stress": ["2000psi", "6000psi"]});
        let pts = vec![point(0.1, 2000.0, 900.0), point(0.1, 6000.0, 700.0), point(1.0, 2000.0, 5000.0)];
        let a = Sweep { settings: set("uniform:20/40mesh"), points: pts.clone() };
        let b = Sweep { settings: set("mix:20/40mesh@1,40/70mesh@9"), points: pts };
        assert_eq!(labels(&[a.clone(), b.clone()]), ["dist=uniform:20/40mesh", "dist=mix:20/40mesh@1,40/70mesh@9"]);
        assert_eq!(labels(&[a.clone(), a.clone()]), ["sweep 1", "sweep 2"]);
        let Comparison { csv, plots } = compare(&[a, b]).unwrap();
        assert_eq!(csv.lines().count(), 1 + 6);
        assert!(csv.contains("\"dist=mix:20/40mesh@1,40/70mesh@9\",0.1,6000,10,1,0.4,700,0.001,false"), "{csv}");
        assert_eq!(plots.len(), 4);
        assert!(plots.iter().all(|(_, png)| png.starts_with(b"\x89PNG")));
        assert!(compare(&[]).is_err());
    }
}
