//! Compaction of a pack between two fracture walls, stress stage by stress stage.
//!
//! The bottom wall is fixed; the top wall is servo-controlled to each target stress in turn. Its
//! speed follows the stress error through the stiffness of its contacts (it closes a fraction α of
//! the gap to the target per step, PFC's servo), capped so that the inertial number
//! I = ε̇ d̄ √(ρ/σ) stays below `inertial_number`: the run is quasi-static by construction, and
//! each stage ends only when the wall stress is within `stress_tolerance` of the target, the
//! bottom wall (with lateral walls: it and their friction, [`Cell::carried`]) carries the same
//! stress, and the unbalanced-force ratio is below `balance`. A
//! stage's state is therefore an equilibrium, which is why the speed cap changes it little
//! (docs/dem.md measures it).

use crate::error::{fail, Result};
use crate::half_space::{contact_radius, neighbour_shifts, HalfSpace, Load};
use crate::packing::solid_volume;
use crate::system::System;
use serde::{Deserialize, Serialize};

/// The loading programme.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Programme {
    /// Seating stress, Pa: the pack's reference height (zero closure) is its height here.
    pub seating: f64,
    /// Target stresses after seating, Pa, ascending.
    pub stresses: Vec<f64>,
    /// Largest inertial number allowed while the wall moves.
    pub inertial_number: f64,
    /// The same while seating (it only sets the reference height, so it may be faster).
    pub seating_inertial_number: f64,
    /// Servo gain α: fraction of the force error corrected per step through the contact stiffness.
    pub gain: f64,
    pub stress_tolerance: f64,
    pub balance: f64,
    /// A stage that has not come to rest after this many steps is an error.
    pub max_stage_steps: u64,
    /// Steps between records.
    pub record_every: u64,
    /// Elastic fracture faces coupled both ways ([`couple_faces`]): each grain on a face meets it
    /// where the other grains' loads have depressed it, updated every `COUPLE_EVERY` steps and
    /// converged before a stage ends. Off: every grain meets the face's plane (its own Hertz
    /// contact with the rock is all it feels).
    #[serde(default)]
    pub elastic_faces: bool,
}

impl Programme {
    /// Check the programme before any work is done on it.
    pub fn validate(&self) -> Result<()> {
        if !(self.seating > 0.0 && self.seating.is_finite()) {
            fail!(Parameter, "seating stress {} Pa must be positive", self.seating);
        }
        if self.stresses.iter().any(|s| !s.is_finite()) || self.stresses.windows(2).any(|w| w[1] <= w[0]) || self.stresses.first().is_some_and(|&s| s <= self.seating) {
            fail!(Parameter, 
                "target stresses must rise, each above the seating stress ({:.0} psi): got {:?} psi",
                self.seating / 6894.757,
                self.stresses.iter().map(|s| (s / 6894.757).round()).collect::<Vec<_>>()
            );
        }
        if !(self.inertial_number > 0.0 && self.seating_inertial_number > 0.0 && self.gain > 0.0 && self.gain <= 1.0) {
            fail!(Parameter, "inertial numbers must be positive and the servo gain in (0, 1]");
        }
        Ok(())
    }
}

impl Default for Programme {
    fn default() -> Self {
        Programme {
            seating: 0.0,
            stresses: Vec::new(),
            inertial_number: 1e-3,
            seating_inertial_number: 1e-2,
            gain: 0.2,
            stress_tolerance: 5e-3,
            balance: 2e-3,
            max_stage_steps: 2_000_000,
            record_every: 200,
            elastic_faces: false,
        }
    }
}

/// The state of the pack at one moment.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Record {
    pub step: u64,
    /// Simulated time, s (with any mass scaling).
    pub time: f64,
    /// Target of the stage this record belongs to, Pa.
    pub target: f64,
    /// Distance between the walls, m.
    pub height: f64,
    /// Height at seating less height now, m (zero before seating ends).
    pub closure: f64,
    /// Stress on the top and bottom walls (force over area), Pa.
    pub stress_top: f64,
    pub stress_bottom: f64,
    pub porosity: f64,
    /// Mean contacts per grain, grain–grain and grain–wall.
    pub coordination: f64,
    pub unbalanced_force_ratio: f64,
    pub inertial_number: f64,
    pub kinetic_energy: f64,
}

/// What a compaction leaves: the records and the state at each stage's end.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Outcome {
    pub records: Vec<Record>,
    /// One per stage, seating first.
    pub stages: Vec<Record>,
}

/// The fracture cell: which walls are the faces, and the face area.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cell {
    pub bottom: usize,
    pub top: usize,
    /// Face area, m².
    pub area: f64,
}

impl Cell {
    pub fn height(&self, sys: &System) -> f64 {
        sys.walls[self.top].position() - sys.walls[self.bottom].position()
    }
    /// Stress on each face (compression positive), Pa.
    pub fn stresses(&self, sys: &System) -> (f64, f64) {
        let top = sys.wall_force(self.top).dot(&-sys.walls[self.top].n());
        let bottom = sys.wall_force(self.bottom).dot(&-sys.walls[self.bottom].n());
        (top / self.area, bottom / self.area)
    }
    /// What the bottom face and the lateral walls carry together, as a stress on the face, Pa:
    /// in a walled cell the walls' friction holds part of the load (Janssen's arching), so at
    /// rest this, not the bottom face alone, balances the top. Periodic sides: the bottom's.
    pub fn carried(&self, sys: &System) -> f64 {
        let down = -sys.walls[self.bottom].n();
        let f: f64 = (0..sys.walls.len()).filter(|&w| w != self.top).map(|w| sys.wall_force(w).dot(&down)).sum();
        f / self.area
    }
    pub fn porosity(&self, sys: &System) -> f64 {
        1.0 - solid_volume(sys) / (self.area * self.height(sys))
    }
}

pub(crate) fn mean_diameter_and_density(sys: &System) -> (f64, f64) {
    let g = &sys.grains;
    let n = g.len() as f64;
    let d = g.radius.iter().map(|r| 2.0 * r).sum::<f64>() / n;
    let vol: f64 = g.radius.iter().map(|r| 4.0 / 3.0 * std::f64::consts::PI * r.powi(3)).sum();
    (d, g.mass.iter().sum::<f64>() / vol)
}

fn record(sys: &System, cell: &Cell, target: f64, reference: Option<f64>, inertial: f64) -> Record {
    let (st, sb) = cell.stresses(sys);
    let h = cell.height(sys);
    let z = sys.contacts_per_grain();
    Record {
        step: sys.steps,
        time: sys.time,
        target,
        height: h,
        closure: reference.map_or(0.0, |h0| h0 - h),
        stress_top: st,
        stress_bottom: sb,
        porosity: cell.porosity(sys),
        coordination: z.iter().map(|&c| c as f64).sum::<f64>() / z.len().max(1) as f64,
        unbalanced_force_ratio: sys.unbalanced_force_ratio(),
        inertial_number: inertial,
        kinetic_energy: sys.energy().kinetic,
    }
}

/// Steps between updates of the faces' shifts in a coupled compaction.
pub const COUPLE_EVERY: u64 = 50;

/// Two-way coupling of the cell's faces, each an elastic half-space of its wall material's E and
/// ν: from the grain–face contacts now (load, position, Hertz contact radius with E* of grain and
/// rock), set every grain within a diameter of a face to meet it where the other grains' loads
/// have depressed it, relative to the face's mean ([`neighbour_shifts`]; the wall's plane is the
/// mean surface, as in the voxelized fracture). Returns the largest change of any shift, m, and
/// the largest shift.
pub fn couple_faces(sys: &mut System, cell: &Cell) -> Result<(f64, f64)> {
    let d = &sys.domain;
    let size = [d.hi[0] - d.lo[0], d.hi[1] - d.lo[1]];
    let periodic = d.periodic[0] && d.periodic[1];
    let lo = [d.lo[0], d.lo[1]];
    let contacts: Vec<(usize, usize, crate::contact::V3)> = sys.wall_contacts().collect();
    let (mut change, mut largest) = (0.0f64, 0.0f64);
    for w in [cell.bottom, cell.top] {
        let wall = &sys.walls[w];
        let rock_m = &sys.materials[wall.material];
        let rock = HalfSpace::of(rock_m);
        let g = &sys.grains;
        let xy = |i: usize| [g.pos[i][0] - lo[0], g.pos[i][1] - lo[1]];
        let mut loads = Vec::new();
        let mut own = vec![None; g.len()];
        for &(i, cw, f) in &contacts {
            if cw != w {
                continue;
            }
            let force = f.dot(&wall.n()).abs();
            let e_star = crate::hertz_mindlin::e_star(&sys.materials[g.material[i] as usize], rock_m);
            own[i] = Some(loads.len());
            loads.push(Load { at: xy(i), force, radius: contact_radius(force, g.radius[i], e_star) });
        }
        let near: Vec<usize> = (0..g.len()).filter(|&i| wall.gap(&g.pos[i]) < 2.0 * g.radius[i]).collect();
        let at: Vec<[f64; 2]> = near.iter().map(|&i| xy(i)).collect();
        let own_near: Vec<Option<usize>> = near.iter().map(|&i| own[i]).collect();
        let s = if loads.is_empty() { vec![0.0; near.len()] } else { neighbour_shifts(&rock, &loads, &at, &own_near, size, periodic) };
        let mut shifts = vec![0.0; g.len()];
        for (&i, &v) in near.iter().zip(&s) {
            shifts[i] = v;
        }
        for (i, &v) in shifts.iter().enumerate() {
            change = change.max((v - sys.wall_shift(i, w)).abs());
            largest = largest.max(v.abs());
        }
        sys.set_wall_shifts(w, &shifts)?;
    }
    Ok((change, largest))
}

/// The top wall's servo speed towards `target` (Pa): the stress error through the stiffness of
/// the wall's contacts, a fraction `gain` of the gap per step, capped by the inertial number at
/// the target stress (full speed down while nothing touches the wall).
#[allow(clippy::too_many_arguments)]
pub fn servo_velocity(sys: &System, cell: &Cell, gain: f64, inertial_number: f64, target: f64, dt: f64, d_mean: f64, rho: f64) -> f64 {
    let (st, _) = cell.stresses(sys);
    let h = cell.height(sys);
    let v_max = inertial_number * h / (d_mean * (rho / target).sqrt());
    let k = sys.wall_stiffness(cell.top);
    let v = if k > 0.0 { gain * (target - st) * cell.area / (k * dt) } else { v_max };
    v.clamp(-v_max, v_max)
}

/// Run the programme. `on_record` sees every record as it is taken (progress bars, logs);
/// `on_stage` sees the system at the end of each stage (snapshots).
pub fn compact(
    sys: &mut System,
    cell: &Cell,
    prog: &Programme,
    mut on_record: impl FnMut(&Record),
    mut on_stage: impl FnMut(&System, &Record),
) -> Result<Outcome> {
    prog.validate()?;
    sys.refresh()?;
    let dt = sys.dt();
    let (d_mean, rho) = mean_diameter_and_density(sys);
    let mut out = Outcome::default();
    let mut reference = None;
    let targets: Vec<f64> = std::iter::once(prog.seating).chain(prog.stresses.iter().cloned()).collect();
    for (stage, &target) in targets.iter().enumerate() {
        let inertial_cap = if stage == 0 { prog.seating_inertial_number } else { prog.inertial_number };
        let stage_start = sys.steps;
        let mut at_rest = 0;
        loop {
            let (st, sb) = cell.stresses(sys);
            let carried = cell.carried(sys);
            let h = cell.height(sys);
            let v = servo_velocity(sys, cell, prog.gain, inertial_cap, target, dt, d_mean, rho);
            sys.walls[cell.top].velocity = v;
            sys.step()?;
            let inertial = v.abs() / h * d_mean * (rho / target).sqrt();
            let n = sys.steps - stage_start;
            if n.is_multiple_of(prog.record_every) {
                let r = record(sys, cell, target, reference, inertial);
                on_record(&r);
                out.records.push(r);
            }
            if prog.elastic_faces && n.is_multiple_of(COUPLE_EVERY) {
                couple_faces(sys, cell)?;
            }
            if n.is_multiple_of(20) {
                let close = (st / target - 1.0).abs() < prog.stress_tolerance && (carried / target - 1.0).abs() < 2.0 * prog.stress_tolerance;
                if close && sys.unbalanced_force_ratio() < prog.balance {
                    at_rest += 1;
                } else {
                    at_rest = 0;
                }
                // Two checks in a row, 20 steps apart, so a passing oscillation does not count.
                if at_rest >= 2 {
                    // Coupled faces: at rest only if the faces agree with the loads that rest on
                    // them (the shifts moved by less than 1 % of the largest).
                    if prog.elastic_faces {
                        let (change, largest) = couple_faces(sys, cell)?;
                        if change > 0.01 * largest {
                            at_rest = 0;
                            continue;
                        }
                    }
                    break;
                }
            }
            if n > prog.max_stage_steps {
                fail!(NotReached, 
                    "the pack did not come to rest at {:.1} psi in {} steps (top {:.1} psi, bottom {:.1} psi, unbalanced force ratio {:.2e}): raise max_stage_steps or loosen the tolerances",
                    target / 6894.757,
                    prog.max_stage_steps,
                    st / 6894.757,
                    sb / 6894.757,
                    sys.unbalanced_force_ratio()
                );
            }
        }
        sys.walls[cell.top].velocity = 0.0;
        if reference.is_none() {
            reference = Some(cell.height(sys));
        }
        let r = record(sys, cell, target, reference, 0.0);
        on_record(&r);
        on_stage(sys, &r);
        out.records.push(r.clone());
        out.stages.push(r);
    }
    Ok(out)
}
