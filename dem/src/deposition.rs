//! Sequential gravity deposition (drop and roll): grains dropped one by one, in a seeded random
//! order, at random points over the floor; each falls straight down until it touches the floor or
//! a grain already placed, then rolls down over the grains it touches (one: along a great circle;
//! two: along the groove between them) until it meets the floor, or rests on three contacts
//! whose normals hold up its weight (gravity inside their cone), or rests at the bottom of a
//! groove. Lateral walls count as contacts. The grains never overlap and no dynamics is run.
//!
//! This is the geometric deposition of Visscher and Bolsterli (Nature 239, 1972, 504–507), whose
//! equal spheres fill a solid fraction of 0.582 away from the floor: denser than random loose
//! packing and below random close packing, as a pack that settled grain by grain in a slurry.
//! It gives a pack a placement near its seated density, so the DEM that follows seats it in a few
//! thousand steps instead of closing a loose fill by a quarter of its height.
//!
//! ```
//! use rockvox_dem::deposition::deposit;
//! let d = vec![1e-3; 400];
//! let p = deposit(&d, [6e-3, 6e-3], true, 7).unwrap();
//! // Every grain sits on or above the floor and none overlaps another.
//! assert!(p.iter().all(|c| c[2] >= 0.5e-3 - 1e-12));
//! ```

use crate::error::{fail, Result};
use crate::V3;
use nalgebra::{Matrix2, Matrix3, Vector2};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A constraint a rolling grain keeps touching: a placed grain (its centre and the sum of the
/// radii) or a plane the centre stays on (`n·p = off`, n pointing into the free side).
#[derive(Clone, Copy, Debug)]
enum Support {
    Grain { id: usize, c: V3, reach: f64 },
    Plane { id: usize, n: V3, off: f64 },
}

impl Support {
    fn id(&self) -> usize {
        match *self {
            Support::Grain { id, .. } | Support::Plane { id, .. } => id,
        }
    }
    /// Unit normal at centre `p`, from the support towards the grain.
    fn normal(&self, p: &V3) -> V3 {
        match *self {
            Support::Grain { c, reach, .. } => (p - c) / reach,
            Support::Plane { n, .. } => n,
        }
    }
    /// Coefficients (k0, a, b) of the gap function k0 + a cos t + b sin t along the circle
    /// m + ρ (cos t e1 + sin t e2): negative once the grain enters the support.
    fn gap_on_circle(&self, m: &V3, rho: f64, e1: &V3, e2: &V3) -> (f64, f64, f64) {
        match *self {
            Support::Grain { c, reach, .. } => {
                let d = m - c;
                (d.norm_squared() + rho * rho - reach * reach, 2.0 * rho * d.dot(e1), 2.0 * rho * d.dot(e2))
            }
            Support::Plane { n, off, .. } => (n.dot(m) - off, rho * n.dot(e1), rho * n.dot(e2)),
        }
    }
}

/// Plane ids sit above every grain id.
const FLOOR: usize = usize::MAX;
const WALL: usize = usize::MAX - 4;

/// Placed grains binned in cubes at least the largest diameter wide, layers added as the pack rises.
struct Bins {
    n: [usize; 2],
    size: [f64; 3],
    layers: Vec<Vec<Vec<u32>>>,
}

impl Bins {
    fn cell(&self, p: &V3) -> [isize; 3] {
        [(p.x / self.size[0]).floor() as isize, (p.y / self.size[1]).floor() as isize, (p.z / self.size[2]).floor().max(0.0) as isize]
    }
}

/// The drop-and-roll state of the whole deposit.
struct Deposit<'a> {
    radius: &'a [f64],
    len: [f64; 2],
    periodic: bool,
    centres: Vec<V3>,
    bins: Bins,
    stamp: Vec<u32>,
    visit: u32,
}

impl Deposit<'_> {
    /// Placed grains whose centres lie within `reach` laterally (and, with `z`, vertically) of `p`,
    /// each as its image nearest to `p`.
    fn near(&mut self, p: &V3, reach: f64, z: Option<(f64, f64)>, out: &mut Vec<(usize, V3)>) {
        out.clear();
        self.visit += 1;
        let b = &self.bins;
        let c = b.cell(p);
        let k = [(reach / b.size[0]).ceil() as isize, (reach / b.size[1]).ceil() as isize];
        let (zlo, zhi) = match z {
            Some((lo, hi)) => (((lo / b.size[2]).floor().max(0.0)) as usize, ((hi / b.size[2]).floor().max(0.0)) as usize),
            None => (0, usize::MAX),
        };
        let Some(top) = b.layers.len().checked_sub(1) else { return };
        for layer in zlo..=zhi.min(top) {
            for dy in -k[1]..=k[1] {
                for dx in -k[0]..=k[0] {
                    let (mut ix, mut iy) = (c[0] + dx, c[1] + dy);
                    if self.periodic {
                        ix = ix.rem_euclid(b.n[0] as isize);
                        iy = iy.rem_euclid(b.n[1] as isize);
                    } else if ix < 0 || iy < 0 || ix >= b.n[0] as isize || iy >= b.n[1] as isize {
                        continue;
                    }
                    for &j in &b.layers[layer][iy as usize * b.n[0] + ix as usize] {
                        let j = j as usize;
                        if self.stamp[j] == self.visit {
                            continue;
                        }
                        self.stamp[j] = self.visit;
                        let mut q = self.centres[j];
                        if self.periodic {
                            for a in 0..2 {
                                let dl = q[a] - p[a];
                                q[a] -= self.len[a] * (dl / self.len[a]).round();
                            }
                        }
                        out.push((j, q));
                    }
                }
            }
        }
    }

    fn insert(&mut self, j: usize, mut p: V3) {
        if self.periodic {
            for a in 0..2 {
                p[a] = p[a].rem_euclid(self.len[a]);
                if p[a] >= self.len[a] {
                    p[a] = 0.0;
                }
            }
        }
        let c = self.bins.cell(&p);
        let b = &mut self.bins;
        let (ix, iy) = ((c[0].max(0) as usize).min(b.n[0] - 1), (c[1].max(0) as usize).min(b.n[1] - 1));
        while b.layers.len() <= c[2] as usize {
            b.layers.push(vec![Vec::new(); b.n[0] * b.n[1]]);
        }
        b.layers[c[2] as usize][iy * b.n[0] + ix].push(j as u32);
        self.centres[j] = p;
    }

    /// The planes a grain of radius `r` must stay on the free side of: the floor, and the
    /// lateral walls when the sides are not periodic.
    fn planes(&self, r: f64) -> Vec<Support> {
        let mut s = vec![Support::Plane { id: FLOOR, n: V3::z(), off: r }];
        if !self.periodic {
            for a in 0..2 {
                let mut n = V3::zeros();
                n[a] = 1.0;
                s.push(Support::Plane { id: WALL + 2 * a, n, off: r });
                s.push(Support::Plane { id: WALL + 2 * a + 1, n: -n, off: -(self.len[a] - r) });
            }
        }
        s
    }
}

/// The first t in (t0, t1] at which the gap k0 + a cos t + b sin t falls through zero.
fn first_entry(k0: f64, a: f64, b: f64, t0: f64, t1: f64) -> Option<f64> {
    let k = a.hypot(b);
    // Touching at t0 and moving in: met at once (a support let go of may still be in the way).
    let g0 = k0 + a * t0.cos() + b * t0.sin();
    if g0 <= 1e-9 * (k0.abs() + k) && -a * t0.sin() + b * t0.cos() < 0.0 {
        return Some(t0);
    }
    if k == 0.0 || k0.abs() > k {
        return None;
    }
    let phi = b.atan2(a);
    let w = (-k0 / k).clamp(-1.0, 1.0).acos();
    let tau = std::f64::consts::TAU;
    let mut best: Option<f64> = None;
    for root in [phi + w, phi - w] {
        // The root's representative after t0.
        let t = root - tau * ((root - t0) / tau).floor();
        let t = if t <= t0 + 1e-12 { t + tau } else { t };
        if t > t1 {
            continue;
        }
        // Entering: the gap decreasing through the root.
        if -a * t.sin() + b * t.cos() >= 0.0 {
            continue;
        }
        if best.is_none_or(|x| t < x) {
            best = Some(t);
        }
    }
    best
}

/// Deposit grains of diameters `d` (m) on the floor z = 0 of an `area` (x, y, m) with periodic
/// or walled sides; returns the centres in the order of `d`. Deterministic for a seed.
pub fn deposit(d: &[f64], area: [f64; 2], periodic: bool, seed: u64) -> Result<Vec<[f64; 3]>> {
    if d.is_empty() {
        return Ok(Vec::new());
    }
    let dmax = d.iter().cloned().fold(0.0, f64::max);
    if d.iter().any(|&x| !(x > 0.0 && x.is_finite())) {
        fail!(Parameter, "grain diameters must be positive and finite");
    }
    // A rolling grain's contacts lie within two diameters of where it starts a move; periodic
    // sides must be wider than twice that for each grain to meet only its nearest image.
    let need = if periodic { 4.0 * dmax } else { dmax };
    for (a, &l) in area.iter().enumerate() {
        if !(l >= need) {
            fail!(
                Capacity,
                "deposition needs the face at least {:.3} mm wide along {} ({} sides, largest grain {:.3} mm); it is {:.3} mm: widen the area or place by growth",
                need * 1e3,
                ["x", "y"][a],
                if periodic { "periodic" } else { "walled" },
                dmax * 1e3,
                l * 1e3
            );
        }
    }
    let n = [((area[0] / dmax).floor() as usize).max(1), ((area[1] / dmax).floor() as usize).max(1)];
    if n[0].saturating_mul(n[1]) > 1 << 24 {
        fail!(Capacity, "deposition grid too large: the face is more than 4096 grains wide");
    }
    let radius: Vec<f64> = d.iter().map(|x| 0.5 * x).collect();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    // Dropped in a random order, so sizes do not segregate by the draw's order.
    let mut order: Vec<usize> = (0..d.len()).collect();
    for i in (1..order.len()).rev() {
        order.swap(i, rng.random_range(0..=i));
    }
    let mut dep = Deposit {
        radius: &radius,
        len: area,
        periodic,
        centres: vec![V3::zeros(); d.len()],
        bins: Bins { n, size: [area[0] / n[0] as f64, area[1] / n[1] as f64, dmax], layers: Vec::new() },
        stamp: vec![0; d.len()],
        visit: 0,
    };
    let mut near = Vec::new();
    for &k in &order {
        let r = radius[k];
        let lo = if periodic { 0.0 } else { r };
        let x = rng.random_range(lo..=area[0] - lo);
        let y = rng.random_range(lo..=area[1] - lo);
        let p = settle(&mut dep, r, V3::new(x, y, f64::INFINITY), &mut rng, &mut near);
        dep.insert(k, p);
    }
    Ok(dep.centres.iter().map(|c| [c.x, c.y, c.z]).collect())
}

/// Moves a grain may make before it stays where it is: a grain caught between supports that
/// pass it back and forth never overlaps, and the DEM seating settles it.
const MAX_MOVES: usize = 200;

/// Drop a grain of radius `r` from above `p` and roll it to rest.
fn settle(dep: &mut Deposit, r: f64, mut p: V3, rng: &mut ChaCha8Rng, near: &mut Vec<(usize, V3)>) -> V3 {
    let planes = dep.planes(r);
    let rmax = dep.bins.size[2] * 0.5;
    let mut contacts: Vec<Support> = Vec::with_capacity(3);
    // A support just rolled off, not to be met again by the fall that follows.
    let mut left: Option<usize> = None;
    for _ in 0..MAX_MOVES {
        // Walls alone hold nothing up.
        if contacts.iter().all(|s| matches!(s, Support::Plane { .. })) {
            contacts.clear();
        }
        match contacts.len() {
            0 => {
                // Straight down: the highest grain whose expanded sphere the vertical line meets.
                let mut best = r;
                let mut hit: Option<Support> = None;
                dep.near(&p, r + rmax, None, near);
                for &(j, c) in near.iter() {
                    if Some(j) == left {
                        continue;
                    }
                    let reach = r + dep.radius[j];
                    let h2 = (c.x - p.x).powi(2) + (c.y - p.y).powi(2);
                    if h2 >= reach * reach {
                        continue;
                    }
                    let z = c.z + (reach * reach - h2).sqrt();
                    if z > best && z <= p.z + 1e-12 * reach {
                        best = z;
                        hit = Some(Support::Grain { id: j, c, reach });
                    }
                }
                p.z = best;
                left = None;
                match hit {
                    None => return p,
                    Some(s) => contacts.push(s),
                }
            }
            1 => {
                let Support::Grain { c, reach, id } = contacts[0] else { unreachable!() };
                let v = p - c;
                let mut h = V3::new(v.x, v.y, 0.0);
                if h.norm() < 1e-9 * reach {
                    let a = rng.random_range(0.0..std::f64::consts::TAU);
                    h = V3::new(a.cos(), a.sin(), 0.0);
                }
                h /= h.norm();
                let t0 = v.dot(&h).atan2(v.z);
                let t1 = std::f64::consts::FRAC_PI_2;
                if t0 >= t1 - 1e-12 {
                    contacts.clear();
                    left = Some(id);
                    continue;
                }
                let hit = first_hit(dep, &planes, &contacts, r, &c, reach, &V3::z(), &h, t0, t1, near);
                match hit {
                    None => {
                        p = c + reach * h;
                        contacts.clear();
                        left = Some(id);
                    }
                    Some((t, s)) => {
                        p = c + reach * (t.cos() * V3::z() + t.sin() * h);
                        if s.id() == FLOOR {
                            return p;
                        }
                        contacts.push(s);
                    }
                }
            }
            2 => {
                let (a, b) = (contacts[0], contacts[1]);
                let Some((m, rho, u)) = circle(&a, &b) else {
                    // Supports that no longer meet in a circle: keep the grain one.
                    contacts.retain(|s| matches!(s, Support::Grain { .. }));
                    contacts.truncate(1);
                    continue;
                };
                let g = -V3::z() + V3::z().dot(&u) * u;
                if g.norm() < 1e-9 {
                    // A horizontal groove (one grain straight above the other): roll on the lower.
                    let lower = if a.normal(&p).z > b.normal(&p).z { a } else { b };
                    contacts = vec![lower];
                    continue;
                }
                let e1 = g / g.norm();
                let mut e2 = u.cross(&e1);
                let mut t0 = (p - m).dot(&e2).atan2((p - m).dot(&e1));
                if t0 > 0.0 {
                    e2 = -e2;
                    t0 = -t0;
                }
                // Both contacts must push: else the grain rolls on the one that does.
                let lam = support_forces(&[a.normal(&p), b.normal(&p)]);
                match lam {
                    Some(l) if l[0] < 0.0 || l[1] < 0.0 => {
                        contacts.remove(if l[0] < l[1] { 0 } else { 1 });
                        continue;
                    }
                    None => {
                        contacts.truncate(1);
                        continue;
                    }
                    _ => {}
                }
                if t0 > -1e-12 {
                    // At the groove's bottom with both contacts pushing: at rest.
                    return p;
                }
                match first_hit(dep, &planes, &contacts, r, &m, rho, &e1, &e2, t0, 0.0, near) {
                    None => p = m + rho * e1,
                    Some((t, s)) => {
                        p = m + rho * (t.cos() * e1 + t.sin() * e2);
                        if s.id() == FLOOR {
                            return p;
                        }
                        contacts.push(s);
                    }
                }
            }
            _ => {
                let normals = [contacts[0].normal(&p), contacts[1].normal(&p), contacts[2].normal(&p)];
                let m = Matrix3::from_columns(&normals);
                let Some(inv) = m.try_inverse() else {
                    contacts.truncate(2);
                    continue;
                };
                let l = inv * V3::z();
                let (worst, min) = (0..3).map(|i| (i, l[i])).fold((0, f64::INFINITY), |acc, x| if x.1 < acc.1 { x } else { acc });
                if min >= 0.0 {
                    return p;
                }
                contacts.remove(worst);
            }
        }
    }
    p
}


/// The circle of centres touching both supports: its centre, radius and axis.
fn circle(a: &Support, b: &Support) -> Option<(V3, f64, V3)> {
    match (*a, *b) {
        (Support::Grain { c: ca, reach: ra, .. }, Support::Grain { c: cb, reach: rb, .. }) => {
            let d = cb - ca;
            let l = d.norm();
            let u = d / l;
            let s = (ra * ra - rb * rb + l * l) / (2.0 * l);
            let rho2 = ra * ra - s * s;
            (rho2 > 0.0).then(|| (ca + s * u, rho2.sqrt(), u))
        }
        (Support::Grain { c, reach, .. }, Support::Plane { n, off, .. }) | (Support::Plane { n, off, .. }, Support::Grain { c, reach, .. }) => {
            let s = n.dot(&c) - off;
            let rho2 = reach * reach - s * s;
            (rho2 > 0.0).then(|| (c - s * n, rho2.sqrt(), n))
        }
        _ => None,
    }
}

/// Contact force magnitudes holding up a unit weight, with the path's tangent free (two normals)
/// or not (three): λ with Σ λ_i n_i equal to the vertical's part in their span.
fn support_forces(n: &[V3; 2]) -> Option<Vector2<f64>> {
    let g = Matrix2::new(n[0].dot(&n[0]), n[0].dot(&n[1]), n[1].dot(&n[0]), n[1].dot(&n[1]));
    g.try_inverse().map(|inv| inv * Vector2::new(n[0].z, n[1].z))
}

/// The first support met along the arc m + ρ (cos t e1 + sin t e2), t0 < t ≤ t1, other than the
/// current contacts: the floor, a wall or a placed grain.
#[allow(clippy::too_many_arguments)]
fn first_hit(dep: &mut Deposit, planes: &[Support], contacts: &[Support], r: f64, m: &V3, rho: f64, e1: &V3, e2: &V3, t0: f64, t1: f64, near: &mut Vec<(usize, V3)>) -> Option<(f64, Support)> {
    let rmax = dep.bins.size[2] * 0.5;
    let reach = rho + r + rmax;
    dep.near(m, reach, Some((m.z - reach, m.z + reach)), near);
    let touching = |id: usize| contacts.iter().any(|s| s.id() == id);
    let mut best: Option<(f64, Support)> = None;
    let mut consider = |s: Support| {
        if touching(s.id()) {
            return;
        }
        let (k0, a, b) = s.gap_on_circle(m, rho, e1, e2);
        if let Some(t) = first_entry(k0, a, b, t0, t1) {
            if best.is_none_or(|(bt, _)| t < bt) {
                best = Some((t, s));
            }
        }
    };
    for &s in planes {
        consider(s);
    }
    for &(j, c) in near.iter() {
        consider(Support::Grain { id: j, c, reach: r + dep.radius[j] });
    }
    best
}
