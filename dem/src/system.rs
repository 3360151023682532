//! The engine: grains, walls, contacts and the time loop.
//!
//! **Motion.** Velocity Verlet for translation and rotation: half a kick with the forces at t,
//! a drift, the forces at t + Δt (from the new positions and the half-step velocities), the second
//! half kick. Spheres need no orientation, only angular velocity.
//!
//! **Damping.** Non-viscous local damping (PFC's and Yade's form): each component of a grain's
//! unbalanced force F is reduced by α|F| against the sign of its velocity, default α = 0.7, which
//! drains kinetic energy without touching the static forces. Optionally a viscous dashpot at each
//! contact set by a restitution coefficient ([`crate::contact::damping_ratio`]).
//!
//! **Determinism.** Pair forces are computed in parallel into one slot per pair, then each grain
//! sums its slots in pair order; energies and wall forces are summed in fixed chunks. The same
//! input gives the same bits on any thread count.

use crate::error::{fail, Error, Result};
use crate::contact::{self, ContactForce, Law, PairProps, V3};
use crate::domain::Domain;
use crate::hertz_mindlin;
use crate::material::Material;
use crate::neighbour::{self, PairList};
use crate::wall::Wall;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// How the engine integrates.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Settings {
    pub law: Law,
    /// Local damping coefficient α ∈ [0, 1).
    pub local_damping: f64,
    /// Restitution coefficient of the contact dashpot; 1 means no dashpot.
    pub restitution: f64,
    /// Body acceleration, m/s².
    pub gravity: [f64; 3],
    /// Time step, s. Zero means `safety` × the critical step ([`System::critical_time_step`]).
    pub dt: f64,
    pub safety: f64,
    /// Verlet skin as a fraction of the smallest grain radius.
    pub skin: f64,
}

impl Default for Settings {
    fn default() -> Self {
        Settings { law: Law::Linear, local_damping: 0.7, restitution: 1.0, gravity: [0.0; 3], dt: 0.0, safety: 0.2, skin: 0.4 }
    }
}

/// Grains, structure of arrays. Positions in m, velocities m/s, angular velocities rad/s.
#[derive(Clone, Debug, Default)]
pub struct Grains {
    pub pos: Vec<V3>,
    pub vel: Vec<V3>,
    pub omega: Vec<V3>,
    pub force: Vec<V3>,
    pub torque: Vec<V3>,
    pub radius: Vec<f64>,
    pub mass: Vec<f64>,
    /// Moment of inertia 2/5 m r².
    pub inertia: Vec<f64>,
    /// Index into the system's materials.
    pub material: Vec<u16>,
}

impl Grains {
    pub fn len(&self) -> usize {
        self.pos.len()
    }
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }
}

/// Energy in the system and work done on it since the start, J.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Energy {
    pub kinetic: f64,
    pub elastic: f64,
    /// −Σ m g·x (zero without gravity).
    pub potential: f64,
    /// Dissipated by Coulomb slip, by dashpots and by local damping.
    pub friction: f64,
    pub dashpot: f64,
    pub local_damping: f64,
    /// Work the moving walls did on the grains.
    pub wall_work: f64,
}

impl Energy {
    /// Energy now plus everything dissipated, minus the work put in: constant if the books close.
    pub fn balance(&self) -> f64 {
        self.kinetic + self.elastic + self.potential + self.friction + self.dashpot + self.local_damping - self.wall_work
    }
}

/// What a grain's force sum reads of one contact: the force on the first grain and both torques.
/// The ledger terms live apart ([`Tally`]), so the gather, which visits the slots out of order,
/// moves 80 bytes a contact instead of 128 (the dense-pack step is bound by these moves).
#[derive(Clone, Copy, Debug, Default)]
struct Slot {
    force: V3,
    ti: V3,
    tj: V3,
    touching: bool,
}

/// A contact's terms for the energy ledger and the wall servos, read in one pass per step.
#[derive(Clone, Copy, Debug, Default)]
struct Tally {
    stiffness: f64,
    energy: f64,
    slip_work: f64,
    damping_work: f64,
}

impl Tally {
    fn of(c: &ContactForce) -> Tally {
        Tally { stiffness: c.stiffness, energy: c.energy, slip_work: c.slip_work, damping_work: c.damping_work }
    }
}

/// A DEM system.
#[derive(Clone, Debug)]
pub struct System {
    pub domain: Domain,
    pub materials: Vec<Material>,
    pub settings: Settings,
    pub grains: Grains,
    pub walls: Vec<Wall>,
    pub time: f64,
    pub steps: u64,
    /// Dissipation and wall work accumulated so far.
    ledger: Energy,
    list: PairList,
    shear: Vec<V3>,
    slots: Vec<Slot>,
    tallies: Vec<Tally>,
    /// Per grain and wall (stride `walls.len()`): stored shear force and this step's contact.
    wall_shear: Vec<V3>,
    wall_slots: Vec<Slot>,
    wall_tallies: Vec<Tally>,
    /// Per wall, from the last force computation: the force the grains exert on it and the sum of
    /// its contacts' normal stiffness (read by servos, stress records and the work ledger).
    wall_totals: Vec<(V3, f64)>,
    /// Per grain and wall (stride `walls.len()`; empty: none): how far the wall's surface under the
    /// grain lies beyond its plane, m (an elastic face depressed by the other grains' loads,
    /// [`crate::half_space::neighbour_shifts`]). The grain meets the surface there.
    wall_shift: Vec<f64>,
    /// Displacement and radius at the last list build.
    disp: Vec<V3>,
    radius_at_build: Vec<f64>,
    dt: f64,
    rebuilds: u64,
    dirty: bool,
}

const CHUNK: usize = 1024;

/// `f` of each fixed chunk of 0..n, in order: sums built from these have the same bits on any
/// thread count. Small ranges run on one thread (waking the pool costs more than the work).
fn fixed_chunks<T: Send, F: Fn(std::ops::Range<usize>) -> T + Sync>(n: usize, f: F) -> Vec<T> {
    let chunk = |c: usize| f(c * CHUNK..((c + 1) * CHUNK).min(n));
    if n < PARALLEL_SUM {
        (0..n.div_ceil(CHUNK)).map(chunk).collect()
    } else {
        (0..n.div_ceil(CHUNK)).into_par_iter().map(chunk).collect()
    }
}

/// Sum `f(i)` over 0..n in fixed chunks.
fn fixed_sum<F: Fn(usize) -> f64 + Sync>(n: usize, f: F) -> f64 {
    fixed_chunks(n, |r| r.map(&f).sum::<f64>()).iter().sum()
}

const PARALLEL_SUM: usize = 1 << 16;

/// Every bit zero (a cleared shear spring; −0 is not).
#[inline]
fn is_zero(v: &V3) -> bool {
    v.iter().all(|x| x.to_bits() == 0)
}

/// The slip work and the dashpot work of a step's contacts, each summed in fixed chunks (one read
/// of the tallies: each chunk is summed twice while it sits in cache). Without dashpots every
/// damping term is zero, and so is their sum.
fn ledger_terms(t: &[Tally], dashpots: bool) -> (f64, f64) {
    let parts = fixed_chunks(t.len(), |r| {
        let slip = r.clone().map(|k| t[k].slip_work).sum::<f64>();
        (slip, if dashpots { r.map(|k| t[k].damping_work).sum::<f64>() } else { 0.0 })
    });
    (parts.iter().map(|p| p.0).sum(), parts.iter().map(|p| p.1).sum())
}

/// Local damping of one generalised force `f` on a body moving at `v`: the damped force and the
/// power the damping takes out (≥ 0).
#[inline]
fn damp(f: &V3, v: &V3, alpha: f64) -> (V3, f64) {
    if alpha == 0.0 {
        return (*f, 0.0);
    }
    let mut out = *f;
    let mut p = 0.0;
    for k in 0..3 {
        if v[k] != 0.0 {
            let d = alpha * f[k].abs() * v[k].signum();
            out[k] -= d;
            p += d * v[k];
        }
    }
    (out, p)
}

impl System {
    pub fn new(domain: Domain, materials: Vec<Material>, settings: Settings) -> Result<System> {
        for m in &materials {
            m.validate()?;
        }
        if materials.len() > u16::MAX as usize {
            fail!(Capacity, "more than 65535 materials");
        }
        if !(0.0..1.0).contains(&settings.local_damping) {
            fail!(Parameter, "local damping {} must be in [0, 1)", settings.local_damping);
        }
        if !(settings.restitution > 0.0 && settings.restitution <= 1.0) {
            fail!(Parameter, "restitution {} must be in (0, 1]", settings.restitution);
        }
        if settings.skin.is_nan() || settings.skin <= 0.0 {
            fail!(Parameter, "Verlet skin {} must be positive", settings.skin);
        }
        Ok(System {
            domain,
            materials,
            settings,
            grains: Grains::default(),
            walls: Vec::new(),
            time: 0.0,
            steps: 0,
            ledger: Energy::default(),
            list: PairList::default(),
            shear: Vec::new(),
            slots: Vec::new(),
            tallies: Vec::new(),
            wall_shear: Vec::new(),
            wall_slots: Vec::new(),
            wall_tallies: Vec::new(),
            wall_totals: Vec::new(),
            wall_shift: Vec::new(),
            disp: Vec::new(),
            radius_at_build: Vec::new(),
            dt: 0.0,
            rebuilds: 0,
            dirty: true,
        })
    }

    /// Add a grain at rest; returns its index.
    pub fn add_grain(&mut self, pos: [f64; 3], radius: f64, material: usize) -> Result<usize> {
        let m = self.materials.get(material).ok_or_else(|| Error::Parameter(format!("material index {material} does not exist")))?;
        if !(radius > 0.0 && radius.is_finite()) {
            fail!(Parameter, "grain radius {radius} m must be positive");
        }
        let mass = m.density * 4.0 / 3.0 * std::f64::consts::PI * radius.powi(3);
        let g = &mut self.grains;
        g.pos.push(V3::new(pos[0], pos[1], pos[2]));
        g.vel.push(V3::zeros());
        g.omega.push(V3::zeros());
        g.force.push(V3::zeros());
        g.torque.push(V3::zeros());
        g.radius.push(radius);
        g.mass.push(mass);
        g.inertia.push(0.4 * mass * radius * radius);
        g.material.push(material as u16);
        self.dirty = true;
        Ok(g.len() - 1)
    }

    pub fn add_wall(&mut self, wall: Wall) -> Result<usize> {
        if wall.material >= self.materials.len() {
            fail!(Parameter, "wall material index {} does not exist", wall.material);
        }
        self.walls.push(wall);
        self.dirty = true;
        Ok(self.walls.len() - 1)
    }

    /// Scale every grain's radius by `factor` (radius expansion), keeping its density: mass goes with factor³, inertia with factor⁵. The time step is kept.
    pub fn scale_radii(&mut self, factor: f64) {
        let g = &mut self.grains;
        let (f3, f5) = (factor.powi(3), factor.powi(5));
        for i in 0..g.len() {
            g.radius[i] *= factor;
            g.mass[i] *= f3;
            g.inertia[i] *= f5;
        }
    }

    /// The critical step: linear law min √(m/k_n) over grains (against an equal grain or a wall,
    /// whichever is stiffer); Hertz the Rayleigh step of the smallest grain.
    pub fn critical_time_step(&self) -> f64 {
        let g = &self.grains;
        let mut dt = f64::INFINITY;
        for i in 0..g.len() {
            let m = &self.materials[g.material[i] as usize];
            let t = match self.settings.law {
                Law::Linear => {
                    let mut k = PairProps::grains(g.radius[i], g.mass[i], m, g.radius[i], g.mass[i], m).kn;
                    for w in &self.walls {
                        k = k.max(PairProps::wall(g.radius[i], g.mass[i], m, &self.materials[w.material]).kn);
                    }
                    (g.mass[i] / k).sqrt()
                }
                Law::HertzMindlin => {
                    // The Rayleigh step at the grain's density as its mass and radius give it.
                    let rho = g.mass[i] / (4.0 / 3.0 * std::f64::consts::PI * g.radius[i].powi(3));
                    let mut mm = m.clone();
                    mm.density = rho;
                    hertz_mindlin::rayleigh_time(g.radius[i], &mm)
                }
            };
            dt = dt.min(t);
        }
        dt
    }

    /// The time step in use.
    pub fn dt(&mut self) -> f64 {
        if self.dt == 0.0 {
            self.dt = if self.settings.dt > 0.0 { self.settings.dt } else { self.settings.safety * self.critical_time_step() };
        }
        self.dt
    }

    pub fn pair_list(&self) -> &PairList {
        &self.list
    }
    pub fn rebuilds(&self) -> u64 {
        self.rebuilds
    }

    fn skin(&self) -> f64 {
        self.settings.skin * self.grains.radius.iter().cloned().fold(f64::INFINITY, f64::min)
    }

    fn rebuild(&mut self) -> Result<()> {
        let skin = self.skin();
        let list = neighbour::build(&self.domain, &self.grains.pos, &self.grains.radius, skin)?;
        let shear = neighbour::carry_state(&self.list.pairs, &self.shear, &list.pairs);
        self.slots = vec![Slot::default(); list.pairs.len()];
        self.tallies = vec![Tally::default(); list.pairs.len()];
        self.shear = shear;
        self.list = list;
        let n = self.grains.len();
        self.disp = vec![V3::zeros(); n];
        self.radius_at_build = self.grains.radius.clone();
        let stride = self.walls.len().max(1);
        if self.wall_shear.len() != n * stride {
            self.wall_shear = vec![V3::zeros(); n * stride];
            self.wall_slots = vec![Slot::default(); n * stride];
            self.wall_tallies = vec![Tally::default(); n * stride];
        }
        self.rebuilds += 1;
        Ok(())
    }

    fn list_stale(&self) -> bool {
        let skin = self.skin();
        let moved = self.disp.iter().map(|d| d.norm_squared()).fold(0.0, f64::max).sqrt();
        let grown = self.grains.radius.iter().zip(&self.radius_at_build).map(|(r, r0)| r - r0).fold(0.0, f64::max);
        2.0 * moved + 2.0 * grown > skin
    }

    /// Compute the forces for the current positions (call after changing grains by hand).
    pub fn refresh(&mut self) -> Result<()> {
        self.dt();
        if self.dirty || self.list_stale() {
            self.rebuild()?;
            self.dirty = false;
        }
        self.compute_forces();
        Ok(())
    }

    fn compute_forces(&mut self) {
        let dt = self.dt;
        let law = self.settings.law;
        let beta = contact::damping_ratio(self.settings.restitution);
        let g = &self.grains;
        let nm = self.materials.len();
        let table = contact::MaterialPair::table(&self.materials);
        let table = &table;
        let domain = &self.domain;
        let pairs = &self.list.pairs;
        (self.slots.par_iter_mut(), self.tallies.par_iter_mut(), self.shear.par_iter_mut(), pairs.par_iter()).into_par_iter().with_min_len(512).for_each(|(slot, tally, shear, p)| {
            let (i, j) = (p[0] as usize, p[1] as usize);
            let d = domain.delta(&g.pos[i], &g.pos[j]);
            let dist = d.norm();
            let overlap = g.radius[i] + g.radius[j] - dist;
            if overlap <= 0.0 || dist == 0.0 {
                // Most listed pairs stay apart: rewriting their cleared slots would only cost
                // memory traffic. (A rebuild clears the slots but carries the shear over.)
                if slot.touching || !is_zero(shear) {
                    *shear = V3::zeros();
                    *slot = Slot::default();
                    *tally = Tally::default();
                }
                return;
            }
            let n = d / dist;
            let ci = n * (g.radius[i] - 0.5 * overlap);
            let cj = -n * (g.radius[j] - 0.5 * overlap);
            let v_rel = (g.vel[j] + g.omega[j].cross(&cj)) - (g.vel[i] + g.omega[i].cross(&ci));
            let props = table[g.material[i] as usize * nm + g.material[j] as usize].grains(law, g.radius[i], g.mass[i], g.radius[j], g.mass[j]);
            let c = contact::resolve(law, &props, &n, overlap, &v_rel, shear, beta, dt);
            *slot = Slot { force: c.force, ti: ci.cross(&c.force), tj: cj.cross(&(-c.force)), touching: true };
            *tally = Tally::of(&c);
        });
        // Each grain gathers its pair slots in pair order, then meets the walls.
        let nw = self.walls.len();
        let stride = nw.max(1);
        let ng = self.grains.len();
        let mut force = std::mem::take(&mut self.grains.force);
        let mut torque = std::mem::take(&mut self.grains.torque);
        if self.wall_shear.len() != ng * stride {
            self.wall_shear = vec![V3::zeros(); ng * stride];
            self.wall_slots = vec![Slot::default(); ng * stride];
            self.wall_tallies = vec![Tally::default(); ng * stride];
        }
        let mut wall_shear = std::mem::take(&mut self.wall_shear);
        let mut wall_slots = std::mem::take(&mut self.wall_slots);
        let mut wall_tallies = std::mem::take(&mut self.wall_tallies);
        let g = &self.grains;
        let walls = &self.walls;
        let slots = &self.slots;
        let shift = if self.wall_shift.len() == ng * stride { &self.wall_shift[..] } else { &[] };
        let (start, entries) = (&self.list.start, &self.list.entries);
        let gravity = V3::new(self.settings.gravity[0], self.settings.gravity[1], self.settings.gravity[2]);
        (force.par_iter_mut(), torque.par_iter_mut(), wall_shear.par_chunks_mut(stride), wall_slots.par_chunks_mut(stride), wall_tallies.par_chunks_mut(stride))
            .into_par_iter()
            .enumerate()
            .with_min_len(256)
            .for_each(|(i, (f, t, wsh, wsl, wta))| {
                let mut fi = g.mass[i] * gravity;
                let mut ti = V3::zeros();
                for &e in &entries[start[i] as usize..start[i + 1] as usize] {
                    let s = &slots[(e >> 1) as usize];
                    if !s.touching {
                        continue;
                    }
                    if e & 1 == 0 {
                        fi += s.force;
                        ti += s.ti;
                    } else {
                        fi -= s.force;
                        ti += s.tj;
                    }
                }
                for (w, wall) in walls.iter().enumerate() {
                    let nw_ = wall.n();
                    let gap = wall.gap(&g.pos[i]) + shift.get(i * stride + w).copied().unwrap_or(0.0);
                    let overlap = g.radius[i] - gap;
                    if overlap <= 0.0 {
                        if wsl[w].touching || !is_zero(&wsh[w]) {
                            wsh[w] = V3::zeros();
                            wsl[w] = Slot::default();
                            wta[w] = Tally::default();
                        }
                        continue;
                    }
                    // The contact normal points from the grain to the wall; the contact point is on
                    // the wall's surface: its plane, moved by the grain's shift where the face is elastic.
                    let n = -nw_;
                    let ci = n * gap;
                    let v_wall = nw_ * wall.velocity;
                    let v_rel = v_wall - (g.vel[i] + g.omega[i].cross(&ci));
                    let props = table[g.material[i] as usize * nm + wall.material].wall(law, g.radius[i], g.mass[i]);
                    let c = contact::resolve(law, &props, &n, overlap, &v_rel, &mut wsh[w], beta, dt);
                    let tq = ci.cross(&c.force);
                    fi += c.force;
                    ti += tq;
                    wsl[w] = Slot { force: c.force, ti: tq, tj: V3::zeros(), touching: true };
                    wta[w] = Tally::of(&c);
                }
                *f = fi;
                *t = ti;
            });
        self.grains.force = force;
        self.grains.torque = torque;
        self.wall_shear = wall_shear;
        self.wall_slots = wall_slots;
        self.wall_tallies = wall_tallies;
        let (wsl, wta) = (&self.wall_slots, &self.wall_tallies);
        let ng = self.grains.len();
        // Per chunk of grains, each wall's force and stiffness, its terms in grain order.
        let parts = fixed_chunks(ng, |r| {
            (0..nw)
                .map(|w| (r.clone().map(|i| wsl[i * nw + w].force).fold(V3::zeros(), |a, b| a + b), r.clone().map(|i| wta[i * nw + w].stiffness).sum::<f64>()))
                .collect::<Vec<_>>()
        });
        self.wall_totals = (0..nw).map(|w| (-parts.iter().fold(V3::zeros(), |a, p| a + p[w].0), parts.iter().map(|p| p[w].1).sum::<f64>())).collect();
        let (pairs, walls) = (ledger_terms(&self.tallies, beta > 0.0), ledger_terms(wta, beta > 0.0));
        self.ledger.friction += pairs.0 + walls.0;
        self.ledger.dashpot += pairs.1 + walls.1;
    }

    /// Advance one step.
    pub fn step(&mut self) -> Result<()> {
        if self.dirty || self.slots.len() != self.list.pairs.len() {
            self.refresh()?;
        }
        let dt = self.dt;
        let alpha = self.settings.local_damping;
        let half_kick = |g: &mut Grains| -> f64 {
            let (vel, omega) = (&mut g.vel, &mut g.omega);
            let work: Vec<f64> = (vel.par_iter_mut(), omega.par_iter_mut(), g.force.par_iter(), g.torque.par_iter(), g.mass.par_iter(), g.inertia.par_iter())
                .into_par_iter()
                .with_min_len(CHUNK)
                .map(|(v, w, f, t, m, i)| {
                    let (fd, pf) = damp(f, v, alpha);
                    let (td, pt) = damp(t, w, alpha);
                    *v += fd * (0.5 * dt / m);
                    *w += td * (0.5 * dt / i);
                    (pf + pt) * 0.5 * dt
                })
                .collect();
            work.chunks(CHUNK).map(|c| c.iter().sum::<f64>()).sum()
        };
        self.ledger.local_damping += half_kick(&mut self.grains);
        let domain = &self.domain;
        let g = &mut self.grains;
        (g.pos.par_iter_mut(), self.disp.par_iter_mut(), g.vel.par_iter()).into_par_iter().with_min_len(CHUNK).for_each(|(x, d, v)| {
            *x += v * dt;
            *d += v * dt;
            domain.wrap(x);
        });
        // Wall work uses the forces over the step: half with the old contact forces, half with new.
        let w_old = self.wall_power();
        for w in &mut self.walls {
            w.offset += w.velocity * dt;
        }
        if self.list_stale() {
            self.rebuild()?;
        }
        self.compute_forces();
        let w_new = self.wall_power();
        self.ledger.wall_work += 0.5 * (w_old + w_new) * dt;
        self.ledger.local_damping += half_kick(&mut self.grains);
        self.time += dt;
        self.steps += 1;
        Ok(())
    }

    /// Run `n` steps.
    pub fn run(&mut self, n: u64) -> Result<()> {
        for _ in 0..n {
            self.step()?;
        }
        Ok(())
    }

    /// Power the walls put into the grains now, W.
    fn wall_power(&self) -> f64 {
        self.walls.iter().zip(&self.wall_totals).map(|(wall, (f, _))| -f.dot(&(wall.n() * wall.velocity))).sum()
    }

    /// Total force the grains exert on wall `w`, N (zero before the first force computation).
    pub fn wall_force(&self, w: usize) -> V3 {
        self.wall_totals.get(w).map_or(V3::zeros(), |t| t.0)
    }

    /// Set, per grain, how far wall `w`'s surface lies beyond its plane under that grain, m
    /// (positive: further from the grains). Every other wall's shifts are kept (zero if unset).
    pub fn set_wall_shifts(&mut self, w: usize, shifts: &[f64]) -> Result<()> {
        let (ng, nw) = (self.grains.len(), self.walls.len());
        if w >= nw || shifts.len() != ng {
            fail!(Parameter, "{} shifts for wall {w}: the system has {ng} grains and {nw} walls", shifts.len());
        }
        if shifts.iter().any(|v| !v.is_finite()) {
            fail!(Parameter, "wall shifts must be finite");
        }
        if self.wall_shift.len() != ng * nw {
            self.wall_shift = vec![0.0; ng * nw];
        }
        for (i, &v) in shifts.iter().enumerate() {
            self.wall_shift[i * nw + w] = v;
        }
        // The pair list is unaffected (walls meet every grain); the next step's forces see it.
        Ok(())
    }

    /// Wall `w`'s shift under grain `i` (see [`Self::set_wall_shifts`]).
    pub fn wall_shift(&self, i: usize, w: usize) -> f64 {
        let nw = self.walls.len();
        // Shifts set before grains or walls were added no longer fit: the forces ignore them too.
        if self.wall_shift.len() != self.grains.len() * nw {
            return 0.0;
        }
        self.wall_shift.get(i * nw + w).copied().unwrap_or(0.0)
    }

    /// Sum of the normal stiffness of the contacts on wall `w`, N/m (for servo gains).
    pub fn wall_stiffness(&self, w: usize) -> f64 {
        self.wall_totals.get(w).map_or(0.0, |t| t.1)
    }

    /// Grain–grain contacts touching now, and grain–wall contacts.
    pub fn contact_counts(&self) -> (usize, usize) {
        (self.slots.iter().filter(|s| s.touching).count(), self.wall_slots.iter().filter(|s| s.touching).count())
    }

    /// Contacts per grain (grain–grain and grain–wall).
    pub fn contacts_per_grain(&self) -> Vec<u32> {
        let n = self.grains.len();
        let mut z = vec![0u32; n];
        for (s, p) in self.slots.iter().zip(&self.list.pairs) {
            if s.touching {
                z[p[0] as usize] += 1;
                z[p[1] as usize] += 1;
            }
        }
        let nw = self.walls.len();
        if nw > 0 && self.wall_slots.len() == n * nw {
            for (zi, w) in z.iter_mut().zip(self.wall_slots.chunks(nw)) {
                *zi += w.iter().filter(|s| s.touching).count() as u32;
            }
        }
        z
    }

    /// Energies now and the ledger of work.
    pub fn energy(&self) -> Energy {
        let g = &self.grains;
        let n = g.len();
        let kinetic = fixed_sum(n, |i| 0.5 * g.mass[i] * g.vel[i].norm_squared() + 0.5 * g.inertia[i] * g.omega[i].norm_squared());
        let elastic = fixed_sum(self.tallies.len(), |k| self.tallies[k].energy) + fixed_sum(self.wall_tallies.len(), |k| self.wall_tallies[k].energy);
        let gv = V3::new(self.settings.gravity[0], self.settings.gravity[1], self.settings.gravity[2]);
        let potential = if gv == V3::zeros() { 0.0 } else { fixed_sum(n, |i| -g.mass[i] * gv.dot(&g.pos[i])) };
        Energy { kinetic, elastic, potential, ..self.ledger }
    }

    /// Mean |unbalanced force| over mean |contact force|: zero at static equilibrium.
    pub fn unbalanced_force_ratio(&self) -> f64 {
        let n = self.grains.len();
        if n == 0 {
            return 0.0;
        }
        let fnet = fixed_sum(n, |i| self.grains.force[i].norm());
        let (c, cw) = self.contact_counts();
        if c + cw == 0 {
            return if fnet > 0.0 { f64::INFINITY } else { 0.0 };
        }
        let fc = fixed_sum(self.slots.len(), |k| self.slots[k].force.norm()) + fixed_sum(self.wall_slots.len(), |k| self.wall_slots[k].force.norm());
        (fnet / n as f64) / (fc / (c + cw) as f64)
    }

    /// Each touching grain–grain contact: (i, j, force on i, contact point) in pair order.
    pub fn contacts(&self) -> impl Iterator<Item = (usize, usize, V3)> + '_ {
        self.slots.iter().zip(&self.list.pairs).filter(|(s, _)| s.touching).map(|(s, p)| (p[0] as usize, p[1] as usize, s.force))
    }

    /// Each touching grain–wall contact: (grain, wall, force on the grain).
    pub fn wall_contacts(&self) -> impl Iterator<Item = (usize, usize, V3)> + '_ {
        let nw = self.walls.len().max(1);
        self.wall_slots.iter().enumerate().filter(|(_, s)| s.touching).map(move |(k, s)| (k / nw, k % nw, s.force))
    }
}
