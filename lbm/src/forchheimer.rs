//! Non-Darcy flow: the Forchheimer law −∇p = μv/k + βρv|v|, from single-phase runs at rising
//! body force.
//!
//! **Runs.** The permeability protocol ([`super::permeability`]) at a series of target Reynolds
//! numbers Re = ρ D_e |v| / μ, spaced geometrically, with D_e = 6(1 − φ)V/S (the seed's
//! equivalent grain diameter) and v the superficial (Darcy) velocity. Each run reads the apparent
//! permeability k_app = μ v / F, F the body-force density, which plays −∇p.
//!
//! **Fit.** 1/k_app = 1/k + β ρ|v|/μ: an ordinary least-squares line through the steady points,
//! y = F/(μv) against x = ρ|v|/μ, whose slope is β and intercept 1/k, with their standard errors.
//!
//! **The relaxation time of each run.** TRT with Λ = 3/16 gives a k that does not depend on τ, so
//! each run may use the τ that suits it: in creeping flow a large ν starts the flow fastest, while
//! at high Re the velocity, Re ν / D_e, must stay below the Mach limit, which needs a small ν. The
//! adaptive choice ([`TauChoice::PerRun`]) takes the largest ν whose predicted peak Mach number
//! (from the previous run's ratio of peak to mean velocity) is the design value, within bounds; a
//! target that would need τ below the lower bound is beyond what this resolution resolves, and the
//! sweep stops there and says so. A fixed τ ([`TauChoice::Fixed`]) is the other way to sweep: it
//! shows the Re at which an operator diverges or passes the Mach limit.
//!
//! **Reliability of each point.** A point enters the fit only when its run reached steady state,
//! its peak Mach number stayed below the limit and its density varied by less than
//! [`ForchheimerConfig::max_density_variation`] (the LBM fluid is weakly compressible: at high
//! forcing the density varies, and a β from such runs would partly be an artefact of it).
//!
//! ```
//! use ndarray::Array3;
//! use rockvox_lbm::forchheimer::{forchheimer, ForchheimerConfig};
//! // Plane Poiseuille flow in a slit 8 voxels wide: u·∇u = 0, so there is no inertial loss.
//! let pore = Array3::from_shape_fn((10, 2, 2), |(z, _, _)| (1..=8).contains(&z));
//! let cfg = ForchheimerConfig { reynolds: [0.1, 10.0], points: 4, ..Default::default() };
//! let r = forchheimer(&pore, None, None, &cfg).unwrap();
//! let fit = r.fit.unwrap();
//! assert!(fit.beta_sqrt_k.abs() < 1e-3, "β√k = {}", fit.beta_sqrt_k);
//! ```

use super::collision::Operator;
use super::geometry::WallDistance;
use super::lattice_units::{per_metre, permeability, PermeabilityUnits};
use super::permeability::{permeability_run, FlowState, PermeabilityConfig, Start};
use crate::error::{fail, Error, Result};
use serde::Serialize;

/// How the relaxation time of the runs is chosen.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, serde::Deserialize)]
#[serde(tag = "tau", rename_all = "lowercase")]
pub enum TauChoice {
    /// The operator's τ for every run.
    Fixed,
    /// One τ for the sweep: the largest in `[min, max]` whose predicted peak Mach number at the
    /// last target is `mach`, from a pilot run at the first target with the operator's τ.
    Sweep { mach: f64, min: f64, max: f64 },
    /// Per run, the largest τ in `[min, max]` whose predicted peak Mach number is `mach`. Only
    /// with halfway walls, where TRT's k does not depend on τ; interpolated walls move with τ
    /// by 0.1–1 % (docs/lbm.md), as much as the inertial effect at Re ≈ 1.
    PerRun { mach: f64, min: f64, max: f64 },
}

/// The default τ choice: one τ for the sweep, a design Mach number of 0.07 (under the 0.1 limit
/// because the peak-to-mean velocity ratio grows with Re: 0.07 predicted became 0.08 at Re 22 on
/// a simple-cubic array), τ from 0.505 to 1.0.
pub const SWEEP_TAU: TauChoice = TauChoice::Sweep { mach: 0.07, min: 0.505, max: 1.0 };

#[derive(Clone, Debug, Serialize)]
pub struct ForchheimerConfig {
    /// The single-phase settings of every run (operator, precision, tolerance, boundaries); its
    /// force and automatic τ are not used.
    pub run: PermeabilityConfig,
    /// 0 = x, 1 = y, 2 = z.
    pub axis: usize,
    /// The first and last target Re = ρ D_e |v| / μ; the runs are spaced geometrically between.
    pub reynolds: [f64; 2],
    pub points: usize,
    pub tau: TauChoice,
    /// A run whose peak Mach number passes this is left out of the fit and ends the sweep.
    pub mach_limit: f64,
    /// A run whose (ρ_max − ρ_min)/ρ̄ passes this is left out of the fit (but the sweep goes on).
    pub max_density_variation: f64,
    /// Points below this Re are left out of the fit (0: none).
    pub fit_min_reynolds: f64,
    /// Start each run from the previous run's steady state, scaled to the new velocity, rather
    /// than from rest (it keeps the populations of one run in memory).
    pub warm_start: bool,
}

impl Default for ForchheimerConfig {
    fn default() -> Self {
        ForchheimerConfig {
            run: PermeabilityConfig {
                operator: Operator::Trt { tau: 0.8, magic: 3.0 / 16.0 },
                precision: super::permeability::Precision::F64,
                tol: 1e-6,
                // The divergence guard of each run: the Mach limit proper is applied here.
                mach_limit: 0.3,
                // Interpolated links leak mass in proportion to the velocity (see the field).
                conserve_mass: true,
                ..Default::default()
            },
            axis: 0,
            reynolds: [0.01, 100.0],
            points: 12,
            tau: SWEEP_TAU,
            mach_limit: 0.1,
            max_density_variation: 0.01,
            fit_min_reynolds: 0.0,
            warm_start: true,
        }
    }
}

/// The user-facing options of a Forchheimer sweep, shared by `rockvox sim forchheimer` and the
/// scene stage `forchheimer`; unset values take [`ForchheimerConfig::default`]'s.
#[derive(Clone, Debug, Default, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ForchheimerOptions {
    /// "FROM:TO", the first and last target Reynolds numbers.
    pub re: Option<String>,
    pub points: Option<usize>,
    /// x, y or z.
    pub axis: Option<String>,
    /// trt (default), mrt or bgk.
    pub collision: Option<String>,
    /// One τ for every run (default: the sweep's choice, [`SWEEP_TAU`]).
    pub tau: Option<f64>,
    pub precision: Option<super::permeability::Precision>,
    pub tol: Option<f64>,
    /// The peak Mach number that ends the sweep.
    pub mach: Option<f64>,
    pub max_steps: Option<u64>,
    #[serde(default)]
    pub mirror: bool,
}

impl ForchheimerOptions {
    pub fn config(&self) -> Result<ForchheimerConfig> {
        let mut c = ForchheimerConfig::default();
        if let Some(s) = &self.re {
            let (a, b) = s.split_once(':').ok_or_else(|| Error::Parameter(format!("re '{s}' must be FROM:TO, e.g. 0.01:100")))?;
            let p = |t: &str| t.trim().parse::<f64>().map_err(|_| Error::Parameter(format!("re '{s}': '{t}' is not a number; give FROM:TO, e.g. 0.01:100")));
            c.reynolds = [p(a)?, p(b)?];
        }
        c.points = self.points.unwrap_or(c.points);
        c.mach_limit = self.mach.unwrap_or(c.mach_limit);
        if let Some(a) = &self.axis {
            c.axis = match a.as_str() {
                "x" => 0,
                "y" => 1,
                "z" => 2,
                o => fail!(Parameter, "axis '{o}' must be x, y or z"),
            };
        }
        let tau = self.tau.unwrap_or(c.run.operator.tau());
        if self.tau.is_some() {
            if !(tau > 0.5) {
                fail!(Parameter, "tau {tau} must exceed 0.5 (ν = (2τ − 1)/6 > 0)");
            }
            c.tau = TauChoice::Fixed;
        }
        c.run.operator = match self.collision.as_deref().unwrap_or("trt") {
            "trt" => Operator::Trt { tau, magic: 3.0 / 16.0 },
            "mrt" => Operator::Mrt { tau },
            "bgk" => Operator::Bgk { tau },
            o => fail!(Parameter, "collision '{o}' must be trt, mrt or bgk"),
        };
        if let Some(t) = self.tol {
            if !(t > 0.0) {
                fail!(Parameter, "tol {t} must be positive");
            }
            c.run.tol = t;
        }
        c.run.precision = self.precision.unwrap_or(c.run.precision);
        c.run.max_steps = self.max_steps.unwrap_or(200_000);
        c.run.mirror = self.mirror;
        Ok(c)
    }
}

/// One run of the sweep (lattice units unless named).
#[derive(Clone, Debug, Serialize)]
pub struct ForchheimerPoint {
    pub target_reynolds: f64,
    /// Re = ρ D_e |v| / μ, as run.
    pub reynolds: f64,
    pub tau: f64,
    /// Body-force density (−∇p).
    pub force: f64,
    /// Superficial velocity along the driven axis.
    pub darcy_velocity: f64,
    /// k_app = μ v / F (voxels²).
    pub k_apparent: f64,
    pub k_apparent_over_de2: f64,
    /// k_app over the first point's (the creeping-flow k when the first Re is small).
    pub k_ratio: f64,
    /// E = βρv|v|/(−∇p): the share of the pressure gradient that the fitted inertial term
    /// carries.
    pub non_darcy: f64,
    /// d ln(k₀/k_app − 1) / d ln Re from the previous point: 2 in the weak-inertia regime (Mei
    /// & Auriault 1991), 1 in the Forchheimer regime; `None` where the deviation is within the
    /// runs' convergence error.
    pub inertial_exponent: Option<f64>,
    pub max_mach: f64,
    pub density_variation: f64,
    pub steps: u64,
    pub converged: bool,
    /// Used in the fit (steady, under the Mach and density limits, above the fit's least Re).
    pub fitted: bool,
    pub wall_time_s: f64,
}

/// The line 1/k_app = 1/k + β ρ|v|/μ through the fitted points.
#[derive(Clone, Debug, Serialize)]
pub struct ForchheimerFit {
    /// Darcy permeability from the intercept (voxels²).
    pub k: f64,
    pub k_stderr: f64,
    /// β, per voxel.
    pub beta: f64,
    pub beta_stderr: f64,
    /// The dimensionless inertial resistance β√k.
    pub beta_sqrt_k: f64,
    /// Coefficient of determination of the line.
    pub r2: f64,
    pub points: usize,
}

#[derive(Clone, Debug, Serialize)]
pub struct ForchheimerResult {
    pub points: Vec<ForchheimerPoint>,
    /// `None` with fewer than three fitted points.
    pub fit: Option<ForchheimerFit>,
    /// k and β in physical units, from the fit and the voxel size.
    pub k: Option<PermeabilityUnits>,
    pub beta_per_m: Option<f64>,
    /// The first Re at which k_app has fallen 1 % below the first point's (interpolated in
    /// ln Re); `None` if it never did.
    pub onset_reynolds: Option<f64>,
    /// Why the sweep ended before its last target, if it did.
    pub stopped: Option<String>,
    pub porosity: f64,
    /// D_e = 6(1 − φ)V/S, voxels.
    pub equivalent_diameter: f64,
    pub fluid_nodes: usize,
    pub wall_time_s: f64,
    pub config: ForchheimerConfig,
}

/// Ordinary least squares y = a + b x with the standard errors of a and b and R².
fn line(xy: &[(f64, f64)]) -> Option<(f64, f64, f64, f64, f64)> {
    let n = xy.len() as f64;
    if xy.len() < 3 {
        return None;
    }
    let mx = xy.iter().map(|p| p.0).sum::<f64>() / n;
    let my = xy.iter().map(|p| p.1).sum::<f64>() / n;
    let sxx: f64 = xy.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = xy.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let syy: f64 = xy.iter().map(|p| (p.1 - my).powi(2)).sum();
    if !(sxx > 0.0) {
        return None;
    }
    let b = sxy / sxx;
    let a = my - b * mx;
    let rss: f64 = xy.iter().map(|p| (p.1 - a - b * p.0).powi(2)).sum();
    let s2 = rss / (n - 2.0);
    let se_b = (s2 / sxx).sqrt();
    let se_a = (s2 * (1.0 / n + mx * mx / sxx)).sqrt();
    let r2 = if syy > 0.0 { 1.0 - rss / syy } else { 1.0 };
    Some((a, b, se_a, se_b, r2))
}

/// Fit the Forchheimer line to (ρ|v|/μ, F/(μv)) pairs.
pub fn fit(xy: &[(f64, f64)]) -> Option<ForchheimerFit> {
    let (a, b, se_a, se_b, r2) = line(xy)?;
    if !(a > 0.0) {
        return None;
    }
    let k = 1.0 / a;
    Some(ForchheimerFit { k, k_stderr: se_a / (a * a), beta: b, beta_stderr: se_b, beta_sqrt_k: b * k.sqrt(), r2, points: xy.len() })
}

/// The Reynolds number at which `ratio` (k_app/k₀ against Re, ascending Re) first falls to
/// `level`, interpolated linearly in ln Re.
pub fn crossing(points: &[(f64, f64)], level: f64) -> Option<f64> {
    points.windows(2).find_map(|w| {
        let ((r0, k0), (r1, k1)) = (w[0], w[1]);
        (k0 > level && k1 <= level).then(|| (r0.ln() + (r1.ln() - r0.ln()) * (k0 - level) / (k0 - k1)).exp())
    })
}

/// Run the sweep on a pore mask (`[z][y][x]`, true = pore), with walls placed by `walls` where
/// the geometry's surface is known (interpolated bounce-back) and halfway elsewhere. `voxel_m`
/// converts k and β to physical units.
pub fn forchheimer(
    pore: &ndarray::Array3<bool>,
    walls: Option<&dyn WallDistance>,
    voxel_m: Option<f64>,
    cfg: &ForchheimerConfig,
) -> Result<ForchheimerResult> {
    forchheimer_with_progress(pore, walls, voxel_m, cfg, &mut |_, _, _| {})
}

/// [`forchheimer`], calling `progress(i, n, point)` after each run (for a progress line).
pub fn forchheimer_with_progress(
    pore: &ndarray::Array3<bool>,
    walls: Option<&dyn WallDistance>,
    voxel_m: Option<f64>,
    cfg: &ForchheimerConfig,
    progress: &mut dyn FnMut(usize, usize, &ForchheimerPoint),
) -> Result<ForchheimerResult> {
    let [re0, re1] = cfg.reynolds;
    if !(re0 > 0.0 && re1 >= re0 && re1.is_finite()) {
        fail!(Parameter, "the Reynolds range {re0}:{re1} must be positive and ascending, e.g. 0.01:100");
    }
    if cfg.points < 3 {
        fail!(Parameter, "{} points cannot fit a line with its uncertainty: give at least 3 (the seed used 12)", cfg.points);
    }
    if cfg.axis > 2 {
        fail!(Parameter, "axis {} must be 0, 1 or 2 (x, y, z)", cfg.axis);
    }
    if let TauChoice::Sweep { mach, min, max } | TauChoice::PerRun { mach, min, max } = cfg.tau {
        if !(min > 0.5 && max >= min && mach > 0.0 && mach < cfg.mach_limit) {
            fail!(Parameter, "the τ choice needs 0.5 < min ≤ max and 0 < design Mach < the Mach limit {} (got min {min}, max {max}, Mach {mach})", cfg.mach_limit);
        }
    }
    if matches!(cfg.tau, TauChoice::PerRun { .. }) && walls.is_some() {
        fail!(Parameter, "a τ per run needs halfway walls: interpolated walls move with τ by 0.1–1 %, as much as the inertial effect at Re ≈ 1; use one τ for the sweep");
    }
    let t0 = std::time::Instant::now();
    let n = pore.len() as f64;
    let phi = pore.iter().filter(|&&p| p).count() as f64 / n;
    let faces = super::permeability::interface_faces(pore);
    if faces == 0 {
        fail!(Geometry, "the sample has no solid surface: there is no equivalent diameter D_e = 6(1 − φ)V/S to define Re by");
    }
    let de = 6.0 * (1.0 - phi) * n / faces as f64;
    let targets: Vec<f64> = (0..cfg.points).map(|i| re0 * (re1 / re0).powf(i as f64 / (cfg.points - 1) as f64)).collect();
    let mut points: Vec<ForchheimerPoint> = Vec::new();
    let mut stopped = None;
    let mut fluid_nodes = 0;
    let base_tau = cfg.run.operator.tau();
    let run_at = |tau: f64, force: Option<f64>, reynolds_target: f64, start: Option<Start>, tol: f64| {
        let mut run = cfg.run.clone();
        run.tol = tol;
        run.auto_tau = false;
        run.operator = match run.operator {
            Operator::Trt { magic, .. } => Operator::Trt { tau, magic },
            Operator::Bgk { .. } => Operator::Bgk { tau },
            Operator::Mrt { .. } => Operator::Mrt { tau },
        };
        run.force = force;
        run.reynolds_target = reynolds_target;
        permeability_run(pore, walls, cfg.axis, None, &run, start)
    };
    // Re_De as the pore Reynolds number of the permeability protocol's force rule (interstitial
    // velocity, D_h = 4φV/S): D_h/(φ D_e) = 2/(3(1 − φ)).
    let pore_re = |re: f64| re * 2.0 / (3.0 * (1.0 - phi));
    // Peak over mean velocity, |u|_max/|v|, of the last run: the Mach prediction's factor.
    let mut peak = None::<f64>;
    let ratio = |r: &super::permeability::PermeabilityResult| r.axes[0].max_mach / 3f64.sqrt() / r.axes[0].darcy_velocity[cfg.axis].abs();
    // The last run's final state and Darcy velocity: each run starts from the previous one's
    // steady state scaled to its target velocity (see `Start`).
    let mut last: Option<(FlowState, f64)> = None;
    // TRT's k does not depend on τ, so the pilot's k gives the first run its force.
    let mut pilot_k = None;
    let sweep_tau = match cfg.tau {
        TauChoice::Sweep { mach, min, max } => {
            let (pilot, state) = run_at(base_tau, None, pore_re(re0), None, cfg.run.tol)?;
            let pk = ratio(&pilot);
            peak = Some(pk);
            // The pilot's creeping flow, rescaled, starts the first run: at a smaller τ from
            // rest it would take ℓ²/ν steps to start up.
            last = Some((state, pilot.axes[0].darcy_velocity[cfg.axis]));
            pilot_k = Some(pilot.axes[0].k_column[cfg.axis]);
            Some((0.5 + 3.0 * mach * de / (pk * 3f64.sqrt() * re1)).clamp(min, max))
        }
        _ => None,
    };
    for &target in &targets {
        let fitted: Vec<(f64, f64)> = points.iter().filter(|p| p.fitted).map(|p| (p.reynolds / de, 1.0 / p.k_apparent)).collect();
        let (k_est, beta_est) = match (fit(&fitted), points.first()) {
            (Some(f), _) if f.beta >= 0.0 => (Some(f.k), f.beta),
            (_, Some(p)) => (Some(p.k_apparent), 0.0),
            _ => (pilot_k, 0.0),
        };
        let tau = match cfg.tau {
            TauChoice::Fixed => base_tau,
            TauChoice::Sweep { .. } => sweep_tau.unwrap(),
            TauChoice::PerRun { mach, min, max } => {
                // Mach = peak·√3·v and v = Re ν / D_e, so the design Mach sets ν.
                let nu = peak.map_or(f64::INFINITY, |pk| mach * de / (pk * 3f64.sqrt() * target));
                (0.5 + 3.0 * nu).clamp(min, max)
            }
        };
        let nu = (2.0 * tau - 1.0) / 6.0;
        if let Some(pk) = peak {
            let predicted = pk * 3f64.sqrt() * target * nu / de;
            if predicted > cfg.mach_limit {
                stopped = Some(format!(
                    "Re {target:.3} would reach a peak Mach number of about {predicted:.2} (limit {}) at τ {tau:.4}: D_e is {de:.1} voxels, too coarse for this Re; supersample the image, or lower the last Re",
                    cfg.mach_limit
                ));
                break;
            }
        }
        let nu = (2.0 * tau - 1.0) / 6.0;
        let v_target = target * nu / de;
        let start = last.as_ref().filter(|_| cfg.warm_start).map(|(st, v)| Start { state: st, scale: v_target / v });
        // The first run is the reference k₀ of every ratio: converged ten times tighter (at the
        // run tolerance it was 2·10⁻⁴ off, as large as the inertial effect at Re 0.3).
        let tol = if points.is_empty() { 0.1 * cfg.run.tol } else { cfg.run.tol };
        let run = match k_est {
            Some(k) => run_at(tau, Some(nu * v_target / k + beta_est * v_target * v_target), 0.0, start, tol),
            None => run_at(tau, None, pore_re(target), start, tol),
        };
        let (res, state) = match run {
            Ok(r) => r,
            Err(e) if !points.is_empty() => {
                stopped = Some(format!("the run at Re {target:.3} (τ {tau:.4}) failed: {e:#}"));
                break;
            }
            Err(e) => return Err(e),
        };
        let a = &res.axes[0];
        fluid_nodes = a.fluid_nodes;
        let v = a.darcy_velocity[cfg.axis];
        let force = res.config.force.unwrap_or(f64::NAN);
        let k_app = a.k_column[cfg.axis];
        let reynolds = v.abs() * de / nu;
        peak = Some(ratio(&res));
        last = Some((state, v));
        let under_mach = a.max_mach <= cfg.mach_limit;
        let dense = a.density_variation <= cfg.max_density_variation;
        points.push(ForchheimerPoint {
            target_reynolds: target,
            reynolds,
            tau,
            force,
            darcy_velocity: v,
            k_apparent: k_app,
            k_apparent_over_de2: k_app / (de * de),
            k_ratio: f64::NAN,
            non_darcy: f64::NAN,
            inertial_exponent: None,
            max_mach: a.max_mach,
            density_variation: a.density_variation,
            steps: a.steps,
            converged: a.converged,
            fitted: a.converged && under_mach && dense && reynolds >= cfg.fit_min_reynolds,
            wall_time_s: a.wall_time_s,
        });
        progress(points.len(), targets.len(), points.last().unwrap());
        if !a.converged {
            stopped = Some(format!("no steady state at Re {reynolds:.3} within {} steps (τ {tau:.4}): the flow may be unsteady there, or needs more steps", a.steps));
            break;
        }
        if !under_mach {
            stopped = Some(format!("the peak Mach number reached {:.3} (limit {}) at Re {reynolds:.3}, τ {tau:.4}", a.max_mach, cfg.mach_limit));
            break;
        }
    }
    let fitted: Vec<(f64, f64)> = points.iter().filter(|p| p.fitted).map(|p| (p.reynolds / de, 1.0 / p.k_apparent)).collect();
    let fit = fit(&fitted);
    let first = points.first().map_or(f64::NAN, |p| p.k_apparent);
    // A deviation within a few convergence errors is noise, not a regime.
    let noise = 10.0 * cfg.run.tol.max(if cfg.run.precision == super::permeability::Precision::F32 { 1e-4 } else { 0.0 });
    for i in 0..points.len() {
        let p = &points[i];
        let ratio = p.k_apparent / first;
        let e = fit.as_ref().map_or(f64::NAN, |f| f.beta * p.darcy_velocity * p.darcy_velocity / p.force);
        let expo = (i >= 2).then(|| {
            let q = &points[i - 1];
            let (d0, d1) = (first / q.k_apparent - 1.0, first / p.k_apparent - 1.0);
            (d0 > noise && d1 > noise).then(|| (d1 / d0).ln() / (p.reynolds / q.reynolds).ln())
        });
        let p = &mut points[i];
        p.k_ratio = ratio;
        p.non_darcy = e;
        p.inertial_exponent = expo.flatten();
    }
    let onset = crossing(&points.iter().map(|p| (p.reynolds, p.k_apparent / first)).collect::<Vec<_>>(), 0.99);
    Ok(ForchheimerResult {
        k: fit.as_ref().map(|f| permeability(f.k, voxel_m)),
        beta_per_m: fit.as_ref().and_then(|f| per_metre(f.beta, voxel_m)),
        fit,
        points,
        onset_reynolds: onset,
        stopped,
        porosity: phi,
        equivalent_diameter: de,
        fluid_nodes,
        wall_time_s: t0.elapsed().as_secs_f64(),
        config: cfg.clone(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_line_and_its_errors_are_those_of_least_squares() {
        // Exact data: the line comes back with zero error.
        let xy: Vec<(f64, f64)> = (0..6).map(|i| (i as f64, 2.0 + 0.5 * i as f64)).collect();
        let f = fit(&xy).unwrap();
        assert!((f.k - 0.5).abs() < 1e-12 && (f.beta - 0.5).abs() < 1e-12 && f.beta_stderr < 1e-12 && (f.r2 - 1.0).abs() < 1e-12);
        // Noisy data: the slope and its error against the textbook sums written out.
        let e = 0.1;
        let xy: Vec<(f64, f64)> = (0..4).map(|i| (i as f64, 1.0 + i as f64 + if i % 2 == 0 { e } else { -e })).collect();
        let (_, b, _, se_b, _) = line(&xy).unwrap();
        let mx = 1.5;
        let sxy: f64 = xy.iter().map(|p| (p.0 - mx) * p.1).sum();
        assert!((b - sxy / 5.0).abs() < 1e-12);
        let a = xy.iter().map(|p| p.1).sum::<f64>() / 4.0 - b * mx;
        let rss: f64 = xy.iter().map(|p| (p.1 - a - b * p.0).powi(2)).sum();
        assert!((se_b - (rss / 2.0 / 5.0).sqrt()).abs() < 1e-12);
        assert!(fit(&xy[..2]).is_none(), "two points have no uncertainty");
    }

    #[test]
    fn the_onset_is_interpolated_in_ln_re() {
        let pts = [(0.1, 1.0), (1.0, 0.995), (10.0, 0.985), (100.0, 0.9)];
        // 0.995 → 0.985 across ln 1 … ln 10: 0.99 is half-way, at √10.
        assert!((crossing(&pts, 0.99).unwrap() - 10f64.sqrt()).abs() < 1e-12);
        assert!(crossing(&pts[..2], 0.99).is_none());
    }

    #[test]
    fn bad_ranges_are_refused() {
        let pore = ndarray::Array3::from_elem((4, 4, 4), true);
        let bad = ForchheimerConfig { reynolds: [1.0, 0.1], ..Default::default() };
        assert!(forchheimer(&pore, None, None, &bad).unwrap_err().to_string().contains("ascending"));
        let few = ForchheimerConfig { points: 2, ..Default::default() };
        assert!(forchheimer(&pore, None, None, &few).unwrap_err().to_string().contains("at least 3"));
        let empty = ForchheimerConfig::default();
        assert!(forchheimer(&pore, None, None, &empty).unwrap_err().to_string().contains("no solid surface"));
    }
}
