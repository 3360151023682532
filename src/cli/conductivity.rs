//! `rockvox sim conductivity`: conductivity of DEM proppant packs against areal concentration and
//! stress, with embedment, written as the curves grow and resumable.

use anyhow::{anyhow, bail, Result};
use clap::Args;
use rockvox::conductivity::spec::SweepSpec;
use rockvox::conductivity::sweep::{self, full_monolayer_lb_ft2, landmarks_per_stress, Point};
use rockvox_io::atomic::write_file;
use rockvox_lbm::permeability::Fidelity;
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};

#[derive(Args, Debug)]
pub struct ConductivityArgs {
    /// Diameters, as for `rockvox pack`: uniform:20/40mesh, normal:0.63mm:cov=0.19,
    /// mix:20/40mesh@1,40/70mesh@9.
    #[arg(long, default_value = "uniform:20/40mesh")]
    pub dist: String,
    /// Grain material: ceramic or sand; for a mixture, one per component in its order (ceramic,sand).
    #[arg(long, default_value = "ceramic")]
    pub material: String,
    /// Areal concentrations, comma-separated (e.g. 0.1lb/ft2,0.5lb/ft2,2lb/ft2).
    #[arg(long, value_delimiter = ',', required = true)]
    pub concentration: Vec<String>,
    /// Fracture-face area, e.g. 5mmx5mm.
    #[arg(long, default_value = "5mmx5mm")]
    pub area: String,
    /// Closure stresses, ascending (e.g. 2000psi,6000psi).
    #[arg(long, value_delimiter = ',', default_value = "2000psi,6000psi")]
    pub stress: Vec<String>,
    /// Seating stress, below the first.
    #[arg(long, default_value = "100psi")]
    pub seating: String,
    /// Resolution by use: screening (12 voxels per mean grain diameter, within 6 % of the
    /// finest measured), design (20, within 1 %) or publication (32); see docs/conductivity.md.
    #[arg(long, default_value = "design")]
    pub preset: sweep::Preset,
    /// Voxel size of the flow solve (e.g. 0.03mm), instead of the preset's.
    #[arg(long)]
    pub resolution: Option<String>,
    /// Fracture faces: steel (rigid), sandstone, shale, tight-sandstone, E=19.3GPa,nu=0.25
    /// (elastic half-space) or B=2.92e-5,m=0.555 (Huitt–McGlothlin, X in Pa).
    #[arg(long, default_value = "steel")]
    pub rock: String,
    /// Lateral sides: periodic or walls.
    #[arg(long, default_value = "periodic")]
    pub lateral: String,
    /// Contact law: hertz or linear.
    #[arg(long, default_value = "hertz")]
    pub law: String,
    /// Flow-solve presets: draft, standard or high.
    #[arg(long, default_value = "draft")]
    pub fidelity: Fidelity,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Elastic faces: two-way (the DEM grains sit in the pits their neighbours press into the
    /// face) or one-way (they meet the face planes; the neighbours show only in the surface).
    #[arg(long, default_value = "two-way")]
    pub coupling: String,
    /// Friction while the grains grow into each pack and first seat, then the materials' own
    /// (denser packs; as `rockvox pack --prep-friction`).
    #[arg(long, allow_negative_numbers = true)]
    pub prep_friction: Option<f64>,
    /// Placement of each pack before it is seated: growth or deposition (as `rockvox pack
    /// --placement`).
    #[arg(long)]
    pub placement: Option<String>,
    /// Output folder; a folder holding an earlier run of the same settings is resumed.
    #[arg(short, long)]
    pub output: PathBuf,
    #[arg(long)]
    pub json: bool,
}

impl ConductivityArgs {
    fn spec(&self) -> SweepSpec {
        SweepSpec {
            dist: self.dist.clone(),
            material: self.material.clone(),
            concentration: self.concentration.clone(),
            area: self.area.clone(),
            stress: self.stress.clone(),
            seating: self.seating.clone(),
            preset: self.preset,
            resolution: self.resolution.clone(),
            rock: self.rock.clone(),
            lateral: self.lateral.clone(),
            law: self.law.clone(),
            fidelity: self.fidelity,
            seed: self.seed,
            coupling: self.coupling.clone(),
            prep_friction: self.prep_friction,
            placement: self.placement.clone(),
        }
    }
}

fn csv(points: &[Point]) -> String {
    let mut s = String::from("concentration_lb_ft2,stress_psi,grains,monolayer,dem_porosity,height_mm,embedment_bottom_mm,embedment_top_mm,interaction_mm,width_mm,porosity,k_x_darcy,k_y_darcy,conductivity_x_md_ft,conductivity_y_md_ft,conductivity_md_ft,conductivity_d_m,de_mm,k_over_de2,voxel_mm,voxels,lbm_seconds,dem_seconds,closed\n");
    for p in points {
        s += &format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
            p.concentration_lb_ft2, p.stress_psi, p.grains, p.monolayer, p.dem_porosity, p.height_mm, p.embedment_mm[0], p.embedment_mm[1], p.interaction_mm, p.width_mm, p.porosity,
            p.k_darcy[0], p.k_darcy[1], p.conductivity_xy_md_ft[0], p.conductivity_xy_md_ft[1], p.conductivity_md_ft, p.conductivity_d_m, p.de_mm, p.k_over_de2, p.voxel_mm, p.voxels, p.lbm_seconds, p.dem_seconds, p.closed
        );
    }
    s
}

fn write_bytes(path: &Path, bytes: &[u8]) -> Result<()> {
    write_file(path, |w| w.write_all(bytes).map_err(|e| rockvox_io::Error::io(path, e)))?;
    Ok(())
}

fn series(points: &[Point], x: impl Fn(&Point) -> f64, y: impl Fn(&Point) -> f64, by_stress: bool) -> Vec<(String, Vec<(f64, f64)>)> {
    let key = |p: &Point| if by_stress { p.stress_psi } else { p.concentration_lb_ft2 };
    let mut keys: Vec<f64> = points.iter().map(key).collect();
    keys.sort_by(f64::total_cmp);
    keys.dedup();
    keys.iter()
        .map(|&k| {
            let mut v: Vec<(f64, f64)> = points.iter().filter(|p| key(p) == k).map(|p| (x(p), y(p))).collect();
            v.sort_by(|a, b| a.0.total_cmp(&b.0));
            (if by_stress { format!("{k:.0} psi") } else { format!("{k} lb/ft²") }, v)
        })
        .collect()
}

fn write_curves(dir: &Path, settings: &serde_json::Value, points: &[Point], full: f64) -> Result<serde_json::Value> {
    let marks = landmarks_per_stress(points, full);
    let summary = serde_json::json!({
        "settings": settings,
        "full_monolayer_lb_ft2": full,
        "landmarks": marks.iter().map(|(s, l)| serde_json::json!({"stress_psi": s, "optimum": l.optimum, "trough": l.trough})).collect::<Vec<_>>(),
        "points": points,
    });
    write_bytes(&dir.join("points.csv"), csv(points).as_bytes())?;
    write_bytes(&dir.join("conductivity.json"), serde_json::to_string_pretty(&summary)?.as_bytes())?;
    let plot = |name: &str, s: Vec<(String, Vec<(f64, f64)>)>, title: &str, xl: &str, yl: &str| -> Result<()> {
        let refs: Vec<(&str, Vec<(f64, f64)>)> = s.iter().map(|(n, v)| (n.as_str(), v.clone())).collect();
        write_bytes(&dir.join(name), &rockvox::plots::lines_png(&refs, title, xl, yl))
    };
    let lc = |p: &Point| p.concentration_lb_ft2.log10();
    plot("conductivity_concentration.png", series(points, lc, |p| p.conductivity_md_ft, true), "Conductivity against concentration", "log10 concentration (lb/ft²)", "conductivity (md-ft)")?;
    plot("width_concentration.png", series(points, lc, |p| p.width_mm, true), "Fracture width against concentration", "log10 concentration (lb/ft²)", "width (mm)")?;
    plot("conductivity_stress.png", series(points, |p| p.stress_psi, |p| p.conductivity_md_ft, false), "Conductivity against stress", "closure stress (psi)", "conductivity (md-ft)")?;
    plot("k_de2_stress.png", series(points, |p| p.stress_psi, |p| p.k_over_de2, false), "k/D_e² against stress", "closure stress (psi)", "k / D_e²")?;
    Ok(summary)
}

pub fn conductivity(args: ConductivityArgs) -> Result<()> {
    let spec = args.spec();
    // Errors name the field; on the command line it is the flag of the same name.
    let sw = spec.resolve().map_err(|e| anyhow!("--{e}"))?;
    let settings = spec.settings();
    let dir = &args.output;
    if dir.exists() && !dir.is_dir() {
        bail!("-o {}: exists and is not a folder; choose a folder path for the output", dir.display());
    }
    std::fs::create_dir_all(dir).map_err(|e| anyhow!("-o {}: {e}", dir.display()))?;
    let record = dir.join("conductivity.json");
    let mut done: Vec<Point> = Vec::new();
    if record.exists() {
        let text = std::fs::read_to_string(&record).map_err(|e| anyhow!("{}: {e}", record.display()))?;
        let v: serde_json::Value = serde_json::from_str(&text).map_err(|e| anyhow!("{}: not a conductivity record ({e}); use another output folder", record.display()))?;
        if v["settings"] != settings {
            bail!("{} holds a sweep with other settings ({}); use another output folder, or the same settings to resume it", record.display(), v["settings"]);
        }
        done = serde_json::from_value(v["points"].clone()).map_err(|e| anyhow!("{}: points unreadable ({e}); use another output folder", record.display()))?;
    }
    let full = full_monolayer_lb_ft2(&sw.spec);
    let tty = std::io::stderr().is_terminal() && !args.json;
    let t0 = std::time::Instant::now();
    let resumed = done.len();
    let points = sweep::run(
        &sw,
        &done,
        |m| {
            if tty {
                eprint!("\r\x1b[2K{m}");
            }
        },
        |pts| write_curves(dir, &settings, pts, full).map(|_| ()).map_err(|e| rockvox::Error::Invalid(format!("{e:#}"))),
    )?;
    if tty {
        eprint!("\r\x1b[2K");
    }
    let summary = write_curves(dir, &settings, &points, full)?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
        return Ok(());
    }
    println!("{} points ({} from an earlier run) in {:.1} s; {}; voxels {:.4} mm; full monolayer {:.3} lb/ft²", points.len(), resumed, t0.elapsed().as_secs_f64(), sw.rock.label(), sw.voxel_mm, full);
    println!("{:>8} {:>10} {:>7} {:>9} {:>10} {:>9} {:>12}", "psi", "lb/ft²", "grains", "width mm", "embed mm", "porosity", "C md-ft");
    for p in &points {
        println!("{:>8.0} {:>10.4} {:>7} {:>9.4} {:>10.5} {:>9.4} {:>12.1}", p.stress_psi, p.concentration_lb_ft2, p.grains, p.width_mm, 0.5 * (p.embedment_mm[0] + p.embedment_mm[1]), p.porosity, p.conductivity_md_ft);
    }
    for (s, l) in landmarks_per_stress(&points, full) {
        let f = |x: Option<rockvox::conductivity::landmarks::Landmark>| x.map_or("none in range".to_string(), |m| format!("{:.1} md-ft at {} lb/ft²{}", m.conductivity, m.concentration, if m.interior { "" } else { " (end of the sweep)" }));
        println!("{s:.0} psi: partial-monolayer optimum {}; trough {}", f(l.optimum), f(l.trough));
    }
    println!("wrote {}", dir.display());
    Ok(())
}

#[derive(clap::Args)]
pub struct CompareArgs {
    /// Sweep folders written by `rockvox sim conductivity -o DIR` (each holds conductivity.json).
    #[arg(required = true, num_args = 1..)]
    pub sweeps: Vec<PathBuf>,
    /// Folder for compare.csv and the plots.
    #[arg(short, long)]
    pub output: PathBuf,
    #[arg(long)]
    pub json: bool,
}

/// `rockvox analyze conductivity DIR... -o OUT`: the sweeps overlaid
/// ([`rockvox::conductivity::compare`]).
pub fn compare(args: CompareArgs) -> Result<()> {
    use rockvox::conductivity::compare::{compare, labels, Sweep};
    let mut sweeps = Vec::new();
    for d in &args.sweeps {
        let record = d.join("conductivity.json");
        let text = std::fs::read_to_string(&record).map_err(|e| anyhow!("{}: {e}; give folders written by rockvox sim conductivity -o DIR", record.display()))?;
        let v: serde_json::Value = serde_json::from_str(&text).map_err(|e| anyhow!("{}: not a conductivity record ({e})", record.display()))?;
        let points: Vec<Point> = serde_json::from_value(v["points"].clone()).map_err(|e| anyhow!("{}: points unreadable ({e})", record.display()))?;
        if points.is_empty() {
            bail!("{}: the sweep has no finished point yet", record.display());
        }
        sweeps.push(Sweep { settings: v["settings"].clone(), points });
    }
    let rockvox::conductivity::compare::Comparison { csv, plots } = compare(&sweeps)?;
    let names = labels(&sweeps);
    let out = rockvox::io::atomic::OutputDir::create(&args.output)?;
    out.write("compare.csv", csv.as_bytes())?;
    for (name, png) in &plots {
        out.write(name, png)?;
    }
    let doc = serde_json::json!({
        "sweeps": args.sweeps.iter().zip(&names).zip(&sweeps).map(|((d, n), s)| serde_json::json!({"folder": d.display().to_string(), "name": n, "settings": s.settings, "points": s.points.len()})).collect::<Vec<_>>(),
        "plots": plots.iter().map(|(n, _)| n).collect::<Vec<_>>(),
    });
    out.write("compare.json", serde_json::to_string_pretty(&doc)?.as_bytes())?;
    out.commit()?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&doc)?);
    } else {
        for (n, s) in names.iter().zip(&sweeps) {
            println!("{n}: {} points", s.points.len());
        }
        println!("wrote {}", args.output.display());
    }
    Ok(())
}
