//! `rockvox pack`: a DEM proppant pack compacted between fracture walls.

use anyhow::{anyhow, Context, Result};
use clap::Args;
use rockvox::proppant::{self, PackRun};
use rockvox_dem::compaction::Programme;
use rockvox_dem::proppant_pack::PackSpec;
use std::io::IsTerminal;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct PackArgs {
    /// Diameters: uniform:20/40mesh, uniform:0.4mm:0.8mm, normal:0.63mm:cov=0.19,
    /// lognormal:0.63mm:cov=0.2, constant:0.63mm, or mix:20/40mesh@1,40/70mesh@9 (mass weights).
    #[arg(long, default_value = "uniform:20/40mesh")]
    pub dist: String,
    /// Grain material: ceramic, sand (see docs/dem.md for the defaults and their sources); for a
    /// mixture, one per component in its order, e.g. ceramic,sand.
    #[arg(long, default_value = "ceramic")]
    pub material: String,
    /// Override the grain density, kg/m³.
    #[arg(long)]
    pub density: Option<f64>,
    /// Override the grain Young's modulus, with a pressure unit (e.g. 70000MPa).
    #[arg(long)]
    pub youngs: Option<String>,
    #[arg(long)]
    pub poisson: Option<f64>,
    #[arg(long)]
    pub friction: Option<f64>,
    /// Friction coefficient while the grains grow into a pack and first seat (all materials,
    /// faces too; each keeps its own where lower), then the materials' own: lower gives a denser
    /// pack (0.12: porosity 0.41 instead of 0.44 for 20/40 ceramic at 2 lb/ft², in half the
    /// steps; docs/dem.md).
    #[arg(long, allow_negative_numbers = true)]
    pub prep_friction: Option<f64>,
    /// Placement of a multilayer pack before it is seated: growth (random addition at 0.77 of
    /// the sizes in a loose box, grown back to size under the seating stress) or deposition
    /// (dropped and rolled into place grain by grain at full size, a solid fraction near 0.58
    /// before any dynamics: far fewer steps for tall packs; docs/dem.md).
    #[arg(long, default_value = "growth")]
    pub placement: String,
    /// Fracture-face material: rock, steel, sand, ceramic.
    #[arg(long, default_value = "rock")]
    pub wall: String,
    /// Areal concentration, e.g. 2lb/ft2 or 9.8kg/m2.
    #[arg(long)]
    pub concentration: Option<String>,
    /// Number of grains.
    #[arg(long)]
    pub count: Option<usize>,
    /// Pack height (at a solid fraction of 0.6), e.g. 2mm.
    #[arg(long)]
    pub height: Option<String>,
    /// Proppant mass, e.g. 0.5g.
    #[arg(long)]
    pub mass: Option<String>,
    /// Fracture-face area, e.g. 10mmx10mm.
    #[arg(long, default_value = "5mmx5mm")]
    pub area: String,
    /// Lateral sides: periodic or walls.
    #[arg(long, default_value = "periodic")]
    pub lateral: String,
    /// Effective stresses to reach, ascending, e.g. 1000psi,3000psi,6000psi.
    #[arg(long, value_delimiter = ',', default_value = "1000psi,2000psi,4000psi,6000psi")]
    pub stress: Vec<String>,
    /// Seating stress (zero closure), below the first target.
    #[arg(long, default_value = "100psi")]
    pub seating: String,
    /// Contact law: linear or hertz.
    #[arg(long, default_value = "hertz")]
    pub law: String,
    /// Largest inertial number while the wall moves.
    #[arg(long, default_value_t = 1e-3)]
    pub inertial_number: f64,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Output folder (records, snapshots, plots).
    #[arg(short, long)]
    pub output: PathBuf,
    #[arg(long)]
    pub json: bool,
}

impl PackArgs {
    pub fn job(&self) -> Result<PackRun> {
        let dist = proppant::parse_dist(&self.dist).context("--dist")?;
        let (materials, components) = proppant::grain_materials(&self.material, &dist, self.density, self.youngs.as_deref(), self.poisson, self.friction).context("--material")?;
        let wall = rockvox_dem::Material::named(&self.wall).context("--wall")?;
        let amount = proppant::amount(self.count, self.concentration.as_deref(), self.height.as_deref(), self.mass.as_deref()).map_err(anyhow::Error::msg)?;
        let area = rockvox::units::parse_area_m(&self.area).context("--area")?;
        let stresses = self.stress.iter().map(|s| rockvox::units::parse_pressure(s)).collect::<Result<Vec<_>, _>>().context("--stress")?;
        let seating = rockvox::units::parse_pressure(&self.seating).context("--seating")?;
        if !(self.inertial_number > 0.0 && self.inertial_number <= 0.1) {
            return Err(anyhow!("--inertial-number {} must be in (0, 0.1]: quasi-static compaction needs 10⁻³ or less", self.inertial_number));
        }
        if let Some(mu) = self.prep_friction {
            if !(mu >= 0.0 && mu.is_finite()) {
                return Err(anyhow!("--prep-friction {mu}: must be a friction coefficient ≥ 0 (e.g. 0.12; leave it out for the materials' own)"));
            }
        }
        let spec = PackSpec {
            components,
            materials,
            wall,
            amount,
            area,
            lateral: proppant::lateral(&self.lateral).context("--lateral")?,
            law: proppant::law(&self.law).context("--law")?,
            seed: self.seed,
            growth_rate: 2e-5,
            placement: proppant::placement(Some(&self.placement)).context("--placement")?,
            prep_friction: self.prep_friction,
        };
        let programme = Programme { seating, stresses, inertial_number: self.inertial_number, ..Programme::default() };
        Ok(PackRun { spec, programme })
    }
}

pub fn pack(args: PackArgs) -> Result<()> {
    let job = args.job()?;
    // Fail before a long run, not after it.
    job.programme.validate().map_err(|m| anyhow!("--stress/--seating: {m}"))?;
    if args.output.exists() && !args.output.is_dir() {
        return Err(anyhow!("-o {}: exists and is not a folder; choose a folder path for the output", args.output.display()));
    }
    let tty = std::io::stderr().is_terminal() && !args.json;
    let mut last = std::time::Instant::now();
    let res = proppant::run(&job, |msg| {
        if tty && last.elapsed().as_millis() > 500 {
            eprint!("\r\x1b[2K{msg}");
            last = std::time::Instant::now();
        }
    })
    .map_err(anyhow::Error::msg)?;
    if tty {
        eprint!("\r\x1b[2K");
    }
    let summary = proppant::write_outputs(&args.output, &job, &res).map_err(anyhow::Error::msg)?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        println!("{} grains{}, {} steps in {:.1} s", res.grains, if res.monolayer { " (one layer)" } else { "" }, res.steps, res.seconds);
        println!("{:>10} {:>9} {:>11} {:>11} {:>6}", "stress psi", "porosity", "height mm", "closure mm", "Z");
        for r in &res.outcome.stages {
            println!("{:>10.0} {:>9.4} {:>11.4} {:>11.4} {:>6.2}", r.stress_top / 6894.757, r.porosity, r.height * 1e3, r.closure * 1e3, r.coordination);
        }
        println!("wrote {}", args.output.display());
    }
    Ok(())
}
