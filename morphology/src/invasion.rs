//! Drainage and imbibition as invasion sequences (quasi-static invasion percolation on voxels).
//!
//! A radius sweep ([`crate::drainage`]) gives one state per integer ball radius, and on a real
//! rock the saturation jumps between them. An invasion sequence orders every pore voxel instead,
//! so a state exists at (nearly) any saturation and the capillary-pressure curve has as many
//! points as the image allows.
//!
//! **Drainage** ([`drainage_sequence`]). The non-wetting phase enters through the inlet faces.
//! Each step takes the front voxels (pore voxels face-adjacent to the invaded region, or on an
//! inlet face) whose inscribed ball is largest — the exact distance to solid `dt`, so the entry
//! pressure 2σ cos θ / dt is smallest — all of them at once when several share that distance
//! (the deterministic tie rule: equal entry pressures are one step). Each centre c fills its
//! ball, the voxels x with |x − c| < ⌊dt(c)⌋ not yet invaded. This is the rule of PoreSpy 3.2's
//! `qbip`, so the sequences agree voxel for voxel (`docs/invasion.md`).
//!
//! **Imbibition** ([`imbibition_sequence`]). The wetting phase enters through its inlets and
//! takes, at each step, the accessible front voxels of smallest local thickness (the radius of the
//! largest ball that covers the voxel, exact): the non-wetting phase leaves the narrowest places
//! first, which is morphological imbibition ordered as an invasion.
//!
//! **Trapping** ([`Invasion::trap`]). With outlet faces, a defending voxel is trapped when, at the
//! step that would invade it, the defending phase around it (the voxels not yet invaded, face
//! connected) touches no outlet. It then keeps the defending fluid for good. Found after the
//! sequence in one pass: the voxels are added in reverse step order to a union–find whose roots
//! know whether they touch an outlet (the reverse-time reading of PoreSpy's queue method).
//!
//! **Cost.** The front is a bucket queue keyed by the rank of the distance (distinct distances
//! are few: the squared distances are integers), so a step costs its voxels, not a heap's log n.
//! Balls are drawn after the sequence; a centre whose ball lies inside an earlier ball (known from
//! a per-voxel depth inside the invaded union) is skipped.
//!
//! ```
//! use ndarray::Array3;
//! use rockvox_morphology::{distance::squared_distance, drainage::Face, invasion::drainage_sequence};
//! // A wide pore (x 6..14) reached from x = 0 through a narrow throat (x 0..6).
//! let pore = Array3::from_shape_fn((13, 13, 20), |(z, y, x)| {
//!     let (dz, dy) = (z as i32 - 6, y as i32 - 6);
//!     if x < 6 || x >= 14 { dz.abs() <= 1 && dy.abs() <= 1 } else { dz * dz + dy * dy <= 25 }
//! });
//! let d2 = squared_distance(pore.mapv(|p| !p).view(), [1.0; 3], [false; 3]);
//! let inv = drainage_sequence(pore.view(), &d2, &[Face::XMin], None);
//! // Nothing fills before the pressure reaches the throat's entry radius (the centre of a 3 × 3
//! // square is 2 voxels from solid); at that pressure the wide pore behind it fills as well,
//! // all but the corners that only smaller balls reach.
//! let curve = inv.curve();
//! assert_eq!(curve[0].radius_voxels, 2.0);
//! let at_entry = curve.iter().filter(|p| p.radius_voxels == 2.0).last().unwrap();
//! assert!(at_entry.s_w < 0.2, "{at_entry:?}");
//! // The centre of the wide pore, 5 voxels from solid, is invaded at that pressure.
//! assert!(inv.step_of(6, 6, 10).unwrap() <= at_entry.step);
//! assert_eq!(inv.final_saturation(), 1.0);
//! ```

use crate::connectivity::for_face_neighbours;
use crate::drainage::Face;
use ndarray::{Array3, ArrayView3};

/// Per-voxel codes besides step numbers 1..=n.
const SOLID: u32 = 0;
const NEVER: u32 = u32::MAX;
const TRAPPED: u32 = u32::MAX - 1;
const HELD: u32 = u32::MAX - 2;

/// Which fluid invades.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Process {
    /// Non-wetting invades; its entry radius falls as the pressure rises.
    Drainage,
    /// Wetting invades; its entry radius grows as the pressure falls.
    Imbibition,
}

/// What one voxel holds at the end of a sequence.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Voxel {
    Solid,
    /// Invaded at this step (1-based).
    Step(u32),
    /// Held by the invading fluid before the first step (an initial state).
    Held,
    /// Defending fluid never reached (no path from an inlet).
    Never,
    /// Defending fluid cut off from every outlet before the invader reached it.
    Trapped,
}

/// An invasion sequence: the step of every pore voxel and the radius of every step.
#[derive(Clone, Debug)]
pub struct Invasion {
    pub process: Process,
    dims: (usize, usize, usize),
    code: Vec<u32>,
    /// Radius (voxels) of each step's front: dt of its centres (drainage), the local
    /// thickness of its voxels (imbibition). Index s − 1 for step s.
    radius: Vec<f32>,
    /// Voxels newly invaded at each step (after trapping).
    count: Vec<u64>,
    /// The front voxels in the order taken (drainage: the ball centres), and the end of each
    /// step in that list: what a state inside a step is made from.
    order: Vec<u32>,
    ends: Vec<u32>,
    pore: u64,
    held: u64,
    trapped: u64,
}

/// A point of a capillary-pressure curve: after `step`, the wetting saturation `s_w`, at the
/// capillary radius `radius_voxels` (P_c = 2σ cos θ / r).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CurvePoint {
    pub step: u32,
    pub radius_voxels: f64,
    pub s_w: f64,
}

impl Invasion {
    pub fn dim(&self) -> (usize, usize, usize) {
        self.dims
    }
    /// Number of steps.
    pub fn steps(&self) -> u32 {
        self.radius.len() as u32
    }
    /// Number of steps that invade at least one voxel.
    pub fn nonempty_steps(&self) -> usize {
        self.count.iter().filter(|&&c| c > 0).count()
    }
    pub fn pore_voxels(&self) -> u64 {
        self.pore
    }
    pub fn trapped_voxels(&self) -> u64 {
        self.trapped
    }
    pub fn held_voxels(&self) -> u64 {
        self.held
    }
    /// The front radius of step `s` (voxels).
    pub fn step_radius(&self, s: u32) -> f32 {
        self.radius[s as usize - 1]
    }
    pub fn voxel(&self, z: usize, y: usize, x: usize) -> Voxel {
        let (_, ny, nx) = self.dims;
        match self.code[(z * ny + y) * nx + x] {
            SOLID => Voxel::Solid,
            NEVER => Voxel::Never,
            TRAPPED => Voxel::Trapped,
            HELD => Voxel::Held,
            s => Voxel::Step(s),
        }
    }
    /// The step that invaded a voxel, if one did.
    pub fn step_of(&self, z: usize, y: usize, x: usize) -> Option<u32> {
        match self.voxel(z, y, x) {
            Voxel::Step(s) => Some(s),
            _ => None,
        }
    }
    /// Fraction of the pore space held by the invading fluid after `step` (0: the initial state).
    pub fn invaded_fraction(&self, step: u32) -> f64 {
        let n: u64 = self.count[..step as usize].iter().sum::<u64>() + self.held;
        n as f64 / self.pore.max(1) as f64
    }
    /// Wetting saturation after `step`.
    pub fn s_w(&self, step: u32) -> f64 {
        match self.process {
            Process::Drainage => 1.0 - self.invaded_fraction(step),
            Process::Imbibition => self.invaded_fraction(step),
        }
    }
    /// Invading-fluid fraction at the end.
    pub fn final_saturation(&self) -> f64 {
        self.invaded_fraction(self.steps())
    }

    /// The pressure-controlled curve: raising (drainage) or lowering (imbibition) the capillary
    /// pressure step by step, the invader holds every voxel whose step comes before the first
    /// step it cannot yet enter. So the curve's radius is the running minimum (drainage) or
    /// maximum (imbibition) of the step radii, and each point is the last step at that radius.
    /// Starts with the initial state (step 0, radius of the first step).
    pub fn curve(&self) -> Vec<CurvePoint> {
        let mut out: Vec<CurvePoint> = Vec::new();
        if self.radius.is_empty() {
            return out;
        }
        let mut env = self.radius[0];
        out.push(CurvePoint { step: 0, radius_voxels: env as f64, s_w: self.s_w(0) });
        let mut acc = self.held;
        for (i, (&r, &c)) in self.radius.iter().zip(&self.count).enumerate() {
            let tighter = match self.process {
                Process::Drainage => r < env,
                Process::Imbibition => r > env,
            };
            if tighter {
                env = r;
            }
            acc += c;
            let sat = acc as f64 / self.pore.max(1) as f64;
            let s_w = if self.process == Process::Drainage { 1.0 - sat } else { sat };
            let p = CurvePoint { step: i as u32 + 1, radius_voxels: env as f64, s_w };
            match out.last_mut() {
                Some(last) if last.radius_voxels == p.radius_voxels && last.step > 0 => *last = p,
                _ => out.push(p),
            }
        }
        out
    }

    /// The curve at `n` capillary radii spaced evenly in log P_c between the largest and the
    /// smallest pressure of the sequence (each: the state at that pressure).
    pub fn curve_points(&self, n: usize) -> Vec<CurvePoint> {
        let full = self.curve();
        if n == 0 || full.len() <= 1 {
            return full;
        }
        let (r0, r1) = (full[0].radius_voxels, full[full.len() - 1].radius_voxels);
        (0..n)
            .map(|k| {
                let t = if n == 1 { 1.0 } else { k as f64 / (n - 1) as f64 };
                let r = r0 * (r1 / r0).powf(t);
                // The last point that the pressure of radius r reaches.
                let reached = |p: &CurvePoint| match self.process {
                    Process::Drainage => p.radius_voxels >= r * (1.0 - 1e-9),
                    Process::Imbibition => p.radius_voxels <= r * (1.0 + 1e-9),
                };
                let i = full.iter().rposition(reached).unwrap_or(0);
                CurvePoint { radius_voxels: r, ..full[i] }
            })
            .collect()
    }

    /// The capillary radius the pressure-controlled curve needs to reach the state after `step`:
    /// the smallest (drainage) or largest (imbibition) step radius up to it.
    /// Step 0 (the initial state) needs the first step's radius.
    pub fn curve_radius_at(&self, step: u32) -> f32 {
        let n = (step as usize).max(1).min(self.radius.len());
        let r = self.radius[..n].iter().copied();
        match self.process {
            Process::Drainage => r.fold(f32::INFINITY, f32::min),
            Process::Imbibition => r.fold(0.0, f32::max),
        }
    }

    /// The step after which the wetting saturation is closest to `target` (ties: the earlier
    /// step), and the saturation there.
    pub fn step_at_s_w(&self, target: f64) -> (u32, f64) {
        let mut best = (0u32, self.s_w(0));
        let mut acc = self.held;
        for (i, &c) in self.count.iter().enumerate() {
            acc += c;
            let sat = acc as f64 / self.pore.max(1) as f64;
            let s_w = if self.process == Process::Drainage { 1.0 - sat } else { sat };
            if (s_w - target).abs() < (best.1 - target).abs() {
                best = (i as u32 + 1, s_w);
            }
        }
        best
    }

    /// The fluid labels (1 solid, 2 wetting, 3 non-wetting) of the state closest to `target` S_w,
    /// the S_w reached and the step it lies in. Whole steps where one ends within `tol` of the
    /// target; otherwise the step that crosses the target is taken in part, in the order its
    /// front voxels were reached (drainage: ball by ball, the ball that brings S_w closest
    /// last; imbibition: voxel by voxel), so the saturation is met to one ball's volume.
    pub fn labels_at_s_w(&self, target: f64, tol: f64) -> (Array3<u8>, f64, u32) {
        let (step, got) = self.step_at_s_w(target);
        if (got - target).abs() <= tol || self.radius.is_empty() {
            return (self.labels_after(step), got, step);
        }
        // The crossing step: the first after which the invader holds at least the target.
        let want = match self.process {
            Process::Drainage => ((1.0 - target) * self.pore as f64).round() as u64,
            Process::Imbibition => (target * self.pore as f64).round() as u64,
        };
        let mut acc = self.held;
        let mut s = 0usize;
        while s < self.count.len() && acc + self.count[s] < want {
            acc += self.count[s];
            s += 1;
        }
        if s == self.count.len() {
            return (self.labels_after(step), got, step);
        }
        let stepno = s as u32 + 1;
        let mut labels = self.labels_after(stepno - 1);
        let inv = match self.process {
            Process::Drainage => 3u8,
            Process::Imbibition => 2u8,
        };
        let begin = if s == 0 { 0 } else { self.ends[s - 1] as usize };
        let centres = &self.order[begin..self.ends[s] as usize];
        let sat = |n: u64| -> f64 {
            let f = n as f64 / self.pore.max(1) as f64;
            if self.process == Process::Drainage { 1.0 - f } else { f }
        };
        let lv = labels.as_slice_mut().unwrap();
        match self.process {
            Process::Imbibition => {
                for &c in centres {
                    if acc >= want {
                        break;
                    }
                    if self.code[c as usize] == stepno {
                        lv[c as usize] = inv;
                        acc += 1;
                    }
                }
            }
            Process::Drainage => {
                let r = floor_sqrt(self.radius[s] * self.radius[s]);
                let balls = Balls::new(self.dims, r);
                for &c in centres {
                    let before = acc;
                    let mut added = Vec::new();
                    balls.each(c as usize, r, |i, _| {
                        if self.code[i] == stepno && lv[i] != inv {
                            lv[i] = inv;
                            added.push(i);
                        }
                    });
                    acc += added.len() as u64;
                    if acc >= want {
                        // Keep this ball or not, whichever lands closer.
                        if (sat(before) - target).abs() < (sat(acc) - target).abs() {
                            for i in added {
                                lv[i] = 2;
                            }
                            acc = before;
                        }
                        break;
                    }
                }
            }
        }
        (labels, sat(acc), stepno)
    }

    /// The voxels the defending fluid still holds at the end (never reached or trapped).
    pub fn defending_at_end(&self) -> Array3<bool> {
        let v = self.code.iter().map(|&c| c == NEVER || c == TRAPPED).collect();
        Array3::from_shape_vec(self.dims, v).unwrap()
    }

    /// Fluid labels after `step` with the project's convention: 1 solid, 2 wetting, 3 non-wetting.
    pub fn labels_after(&self, step: u32) -> Array3<u8> {
        let (w, n) = match self.process {
            Process::Drainage => (2u8, 3u8),
            Process::Imbibition => (3u8, 2u8),
        };
        let v = self
            .code
            .iter()
            .map(|&c| match c {
                SOLID => 1,
                HELD => n,
                NEVER | TRAPPED => w,
                s if s <= step => n,
                _ => w,
            })
            .collect();
        Array3::from_shape_vec(self.dims, v).unwrap()
    }

    /// The sequence as numbers per voxel: the step (≥ 1), 0 in solid, −1 never reached, −2
    /// trapped, −3 held from the start.
    pub fn sequence_map(&self) -> Array3<f32> {
        let v = self
            .code
            .iter()
            .map(|&c| match c {
                SOLID => 0.0,
                NEVER => -1.0,
                TRAPPED => -2.0,
                HELD => -3.0,
                s => s as f32,
            })
            .collect();
        Array3::from_shape_vec(self.dims, v).unwrap()
    }

    /// Trap the defending fluid: a voxel invaded at step s becomes trapped when the defending
    /// voxels of step ≥ s (and those never reached) around it, face-connected, touch none of the
    /// `outlets`. Trapped voxels leave the sequence; the step radii stay.
    pub fn trap(&mut self, outlets: &[Face]) {
        if outlets.is_empty() {
            return;
        }
        let (_, ny, nx) = self.dims;
        let n = self.code.len();
        let nsteps = self.radius.len();
        // Counting sort of the defending voxels by step, never-reached ones last (added first).
        let bucket = |c: u32| -> Option<usize> {
            match c {
                SOLID | HELD | TRAPPED => None,
                NEVER => Some(nsteps + 1),
                s => Some(s as usize),
            }
        };
        let mut start = vec![0u32; nsteps + 3];
        for &c in &self.code {
            if let Some(b) = bucket(c) {
                start[b + 1] += 1;
            }
        }
        for b in 1..start.len() {
            start[b] += start[b - 1];
        }
        let mut fill = start.clone();
        let mut order = vec![0u32; start[nsteps + 2] as usize];
        for (i, &c) in self.code.iter().enumerate() {
            if let Some(b) = bucket(c) {
                order[fill[b] as usize] = i as u32;
                fill[b] += 1;
            }
        }
        drop(fill);
        const ABSENT: u32 = u32::MAX;
        let mut parent = vec![ABSENT; n];
        let mut outlet = vec![false; n]; // meaningful at roots
        fn find(parent: &mut [u32], mut i: u32) -> u32 {
            while parent[i as usize] != i {
                let g = parent[parent[i as usize] as usize];
                parent[i as usize] = g;
                i = g;
            }
            i
        }
        let dims = self.dims;
        for b in (1..=nsteps + 1).rev() {
            let members = &order[start[b] as usize..start[b + 1] as usize];
            for &i in members {
                let iu = i as usize;
                parent[iu] = i;
                let (z, y, x) = (iu / (nx * ny), (iu / nx) % ny, iu % nx);
                outlet[iu] = outlets.iter().any(|f| f.contains(z, y, x, dims));
                for_face_neighbours(iu, dims, |j| {
                    if parent[j] != ABSENT {
                        let (a, c) = (find(&mut parent, i), find(&mut parent, j as u32));
                        if a != c {
                            parent[a as usize] = c;
                            outlet[c as usize] |= outlet[a as usize];
                        }
                    }
                });
            }
            if b <= nsteps {
                for &i in members {
                    let r = find(&mut parent, i);
                    if !outlet[r as usize] {
                        self.code[i as usize] = TRAPPED;
                        self.count[b - 1] -= 1;
                        self.trapped += 1;
                    }
                }
            }
        }
    }
}

/// `k` as √q with q an integer below 2²⁴ (the distances and exact thicknesses of isotropic
/// voxels), if it is one.
fn root_of_integer(k: f32) -> Option<u32> {
    let q = (k as f64 * k as f64).round();
    (q < (1u32 << 24) as f64 && (q as f32).sqrt() == k).then_some(q as u32)
}

/// Ranks of the distinct values of `key` over the pore voxels, largest first when `descending`
/// (rank 0 is popped first). Returns per-voxel ranks (u32::MAX outside the pore) and the
/// value of each rank. Keys that are roots of integers (the usual case) are ranked through a
/// table over the integers, in parallel; others by sorting their distinct values.
fn ranks(pore: &[bool], key: &[f32], descending: bool) -> (Vec<u32>, Vec<f32>) {
    use rayon::prelude::*;
    let qmax = pore.par_iter().zip(key).try_fold(|| 0u32, |m, (&p, &k)| if !p { Some(m) } else { root_of_integer(k).map(|q| m.max(q)) }).try_reduce(|| 0, |a, b| Some(a.max(b)));
    if let Some(qmax) = qmax {
        let present = pore
            .par_chunks(1 << 16)
            .zip(key.par_chunks(1 << 16))
            .fold(|| vec![false; qmax as usize + 1], |mut t, (p, k)| {
                for (&p, &k) in p.iter().zip(k) {
                    if p {
                        t[root_of_integer(k).unwrap() as usize] = true;
                    }
                }
                t
            })
            .reduce(|| vec![false; qmax as usize + 1], |mut a, b| {
                a.iter_mut().zip(b).for_each(|(x, y)| *x |= y);
                a
            });
        let mut qs: Vec<u32> = (0..=qmax).filter(|&q| present[q as usize]).collect();
        if descending {
            qs.reverse();
        }
        let mut table = vec![u32::MAX; qmax as usize + 1];
        for (r, &q) in qs.iter().enumerate() {
            table[q as usize] = r as u32;
        }
        let rank = pore.par_iter().zip(key).map(|(&p, &k)| if p { table[root_of_integer(k).unwrap() as usize] } else { u32::MAX }).collect();
        return (rank, qs.into_iter().map(|q| (q as f32).sqrt()).collect());
    }
    let mut vals: Vec<u32> = pore.iter().zip(key).filter(|(&p, _)| p).map(|(_, &k)| k.to_bits()).collect();
    // Non-negative finite f32 order like their bits.
    vals.par_sort_unstable();
    vals.dedup();
    if descending {
        vals.reverse();
    }
    let rank = pore
        .par_iter()
        .zip(key)
        .map(|(&p, &k)| {
            if !p {
                u32::MAX
            } else {
                let b = k.to_bits();
                let i = if descending { vals.binary_search_by(|v| b.cmp(v)) } else { vals.binary_search(&b) };
                i.unwrap() as u32
            }
        })
        .collect();
    (rank, vals.into_iter().map(f32::from_bits).collect())
}

/// The invasion front: pore voxels seen so far, waiting in buckets by rank.
struct Front<'a> {
    dims: (usize, usize, usize),
    rank: &'a [u32],
    held: Option<&'a [bool]>,
    seen: Vec<bool>,
    buckets: Vec<Vec<u32>>,
    /// Lowest rank pushed since the last step (usize::MAX: none).
    best: usize,
    /// Held voxels reached and not yet expanded.
    flood: Vec<u32>,
}

impl Front<'_> {
    /// A newly seen pore voxel: a held one joins the invaded cluster at once (its neighbours are
    /// offered in turn), others wait in their bucket.
    fn offer(&mut self, i: usize) {
        if self.seen[i] {
            return;
        }
        self.seen[i] = true;
        if self.held.is_some_and(|h| h[i]) {
            self.flood.push(i as u32);
        } else {
            let r = self.rank[i] as usize;
            self.buckets[r].push(i as u32);
            self.best = self.best.min(r);
        }
    }
    fn offer_neighbours(&mut self, i: usize) {
        for_face_neighbours(i, self.dims, |j| self.offer(j));
    }
    fn settle(&mut self) {
        while let Some(i) = self.flood.pop() {
            self.offer_neighbours(i as usize);
        }
    }
}

/// The queue: invasion percolation over pore voxels by rank (lowest first), from the pore voxels
/// on the inlet faces, through the voxels `held` from the start as if already invaded (with
/// `from_held`, every held voxel is part of the invader from the start, reached from a face or
/// not). Returns the voxels in the order they are taken and the end of each step in that list.
fn percolate(dims: (usize, usize, usize), pore: &[bool], rank: &[u32], nranks: usize, inlets: &[Face], held: Option<&[bool]>, from_held: bool) -> (Vec<u32>, Vec<u32>) {
    let (nz, ny, nx) = dims;
    let mut f = Front { dims, rank, held, seen: pore.iter().map(|&p| !p).collect(), buckets: vec![Vec::new(); nranks], best: usize::MAX, flood: Vec::new() };
    if let (true, Some(h)) = (from_held, held) {
        for (i, (&hi, &p)) in h.iter().zip(pore).enumerate() {
            if hi && p {
                f.offer(i);
            }
        }
    }
    for z in 0..nz {
        for y in 0..ny {
            for x in 0..nx {
                if inlets.iter().any(|face| face.contains(z, y, x, dims)) {
                    f.offer((z * ny + y) * nx + x);
                }
            }
        }
    }
    f.settle();
    let mut order: Vec<u32> = Vec::with_capacity(pore.iter().filter(|&&p| p).count());
    let mut ends: Vec<u32> = Vec::new();
    let mut batch: Vec<u32> = Vec::new();
    let mut r = f.best;
    while r < nranks {
        // One step: everything waiting at the best rank now; voxels it exposes at the same rank
        // wait for the next step.
        std::mem::swap(&mut batch, &mut f.buckets[r]);
        f.best = usize::MAX;
        for &i in &batch {
            order.push(i);
            f.offer_neighbours(i as usize);
        }
        batch.clear();
        f.settle();
        ends.push(order.len() as u32);
        // Buckets below r were empty before this step, so the next one is the lowest pushed now
        // or the first non-empty from r up.
        let above = (r..nranks).find(|&k| !f.buckets[k].is_empty()).unwrap_or(usize::MAX);
        r = f.best.min(above);
    }
    (order, ends)
}

/// Integer ball radius of a centre: ⌊√d2⌋, exact for integer d2.
fn floor_sqrt(v: f32) -> i64 {
    let mut r = v.sqrt().floor() as i64;
    while ((r + 1) * (r + 1)) as f32 <= v {
        r += 1;
    }
    while r > 0 && (r * r) as f32 > v {
        r -= 1;
    }
    r
}

/// The voxels of balls |x − c| < r (integer r) in a non-periodic volume.
struct Balls {
    dims: (usize, usize, usize),
    /// ⌈√k⌉ for k ≤ rmax².
    ceil_sqrt: Vec<i64>,
}

impl Balls {
    fn new(dims: (usize, usize, usize), rmax: i64) -> Self {
        let ceil_sqrt = (0..=rmax * rmax)
            .map(|k| {
                let mut c = (k as f64).sqrt().ceil() as i64;
                while c > 0 && (c - 1) * (c - 1) >= k {
                    c -= 1;
                }
                while c * c < k {
                    c += 1;
                }
                c
            })
            .collect();
        Balls { dims, ceil_sqrt }
    }
    /// Calls `f(index, r − ⌈|x − c|⌉)` for every voxel x of the ball.
    #[inline]
    fn each(&self, c: usize, r: i64, mut f: impl FnMut(usize, i64)) {
        let (nz, ny, nx) = self.dims;
        let (cz, cy, cx) = ((c / (nx * ny)) as i64, ((c / nx) % ny) as i64, (c % nx) as i64);
        let r2 = r * r;
        for z in (cz - r + 1).max(0)..(cz + r).min(nz as i64) {
            let dz2 = (z - cz) * (z - cz);
            for y in (cy - r + 1).max(0)..(cy + r).min(ny as i64) {
                let dzy = dz2 + (y - cy) * (y - cy);
                if dzy >= r2 {
                    continue;
                }
                // |dx| < √(r² − dzy): the extent is ⌈√(r² − dzy)⌉ − 1.
                let e = self.ceil_sqrt[(r2 - dzy) as usize] - 1;
                let row = ((z as usize) * ny + y as usize) * nx;
                for x in (cx - e).max(0)..=(cx + e).min(nx as i64 - 1) {
                    let d = dzy + (x - cx) * (x - cx);
                    f(row + x as usize, r - self.ceil_sqrt[d as usize]);
                }
            }
        }
    }
}

fn initial_codes(pore: &[bool], held: Option<&[bool]>) -> (Vec<u32>, u64, u64) {
    let mut np = 0u64;
    let mut nh = 0u64;
    let code = pore
        .iter()
        .enumerate()
        .map(|(i, &p)| {
            if !p {
                SOLID
            } else {
                np += 1;
                if held.is_some_and(|h| h[i]) {
                    nh += 1;
                    HELD
                } else {
                    NEVER
                }
            }
        })
        .collect();
    (code, np, nh)
}

/// The array's elements in standard order, borrowed where they already are.
fn flat<T: Copy>(a: ArrayView3<'_, T>) -> std::borrow::Cow<'_, [T]> {
    match a.to_slice() {
        Some(s) => std::borrow::Cow::Borrowed(s),
        None => std::borrow::Cow::Owned(a.iter().copied().collect()),
    }
}

/// Drainage as an invasion sequence (see the module docs). `dist2` is the squared distance to
/// solid of every pore voxel (isotropic voxels), `held` the voxels the non-wetting fluid holds
/// before the first step (a secondary drainage starts from the residual of an imbibition).
/// Outlets and trapping: [`Invasion::trap`].
pub fn drainage_sequence(pore: ArrayView3<bool>, dist2: &Array3<f32>, inlets: &[Face], held: Option<ArrayView3<bool>>) -> Invasion {
    drainage(pore, dist2, inlets, held, false)
}

/// Drainage that goes on from a given non-wetting region `held` wherever it is (no inlet face):
/// each step takes the voxels next to the invaded region whose inscribed ball is largest, as in
/// [`drainage_sequence`]. This lowers the saturation of a fluid state that another process made
/// (a flow simulation's steady state) by the rule of drainage, from its own interfaces.
///
/// ```
/// use ndarray::Array3;
/// use rockvox_morphology::{distance::squared_distance, invasion::drainage_from_held};
/// // A slab pore, thick for x ≥ 10: a non-wetting seed where the thin part meets the thick part
/// // grows into the thick part first.
/// let pore = Array3::from_shape_fn((12, 12, 20), |(z, _, x)| if x >= 10 { (2..10).contains(&z) } else { (5..7).contains(&z) });
/// let d2 = squared_distance(pore.mapv(|p| !p).view(), [1.0; 3], [false; 3]);
/// let held = Array3::from_shape_fn(pore.dim(), |(z, _, x)| pore[[z, 0, x]] && (9..11).contains(&x) && (5..7).contains(&z));
/// let seq = drainage_from_held(pore.view(), &d2, held.view());
/// let thin = seq.step_of(5, 3, 2).unwrap();
/// assert!(seq.step_of(5, 3, 15).unwrap() < thin, "the thick part first");
/// assert_eq!(seq.s_w(0), 1.0 - held.iter().filter(|&&h| h).count() as f64 / pore.iter().filter(|&&p| p).count() as f64);
/// ```
pub fn drainage_from_held(pore: ArrayView3<bool>, dist2: &Array3<f32>, held: ArrayView3<bool>) -> Invasion {
    drainage(pore, dist2, &[], Some(held), true)
}

fn drainage(pore: ArrayView3<bool>, dist2: &Array3<f32>, inlets: &[Face], held: Option<ArrayView3<bool>>, from_held: bool) -> Invasion {
    let dims = pore.dim();
    let pore = flat(pore);
    let d2 = flat(dist2.view());
    let held = held.map(flat);
    let (rank, values) = ranks(&pore, &d2, true);
    let (order, ends) = percolate(dims, &pore, &rank, values.len(), inlets, held.as_deref(), from_held);
    drop(rank);
    let (mut code, np, nh) = initial_codes(&pore, held.as_deref());
    let rmax = order.iter().map(|&i| floor_sqrt(d2[i as usize])).max().unwrap_or(0);
    let balls = Balls::new(dims, rmax);
    // depth[x]: a lower bound on the distance from x to the edge of the union of drawn balls
    // (r − ⌈|x − c|⌉ over balls c holding x). A ball whose centre lies at depth ≥ its radius is
    // inside an earlier ball.
    let mut depth = vec![0u16; code.len()];
    let mut count = vec![0u64; ends.len()];
    let mut begin = 0usize;
    for (s, &end) in ends.iter().enumerate() {
        let step = s as u32 + 1;
        for &c in &order[begin..end as usize] {
            let c = c as usize;
            let r = floor_sqrt(d2[c]);
            if r <= depth[c] as i64 {
                continue;
            }
            balls.each(c, r, |i, dep| {
                let dep = dep as u16;
                if depth[i] < dep {
                    depth[i] = dep;
                }
                if code[i] == NEVER {
                    code[i] = step;
                    count[s] += 1;
                }
            });
        }
        begin = end as usize;
    }
    let radius = ends
        .iter()
        .scan(0usize, |b, &e| {
            let r = d2[order[*b] as usize].sqrt();
            *b = e as usize;
            Some(r)
        })
        .collect();
    Invasion { process: Process::Drainage, dims, code, radius, count, order, ends, pore: np, held: nh, trapped: 0 }
}

/// Imbibition as an invasion sequence (see the module docs): `thickness` is the exact local
/// thickness of the pore space, `held` the voxels the wetting fluid holds before the first step
/// (after a drainage: those it kept). Outlets and trapping of the non-wetting fluid:
/// [`Invasion::trap`].
pub fn imbibition_sequence(pore: ArrayView3<bool>, thickness: &Array3<f32>, inlets: &[Face], held: Option<ArrayView3<bool>>) -> Invasion {
    imbibition(pore, thickness, inlets, held, false)
}

/// Imbibition that goes on from a given wetting region `held` wherever it is (no inlet face):
/// each step takes the voxels next to the wetting region of smallest local thickness, as in
/// [`imbibition_sequence`]. This raises the saturation of a fluid state that another process
/// made, from its own interfaces.
pub fn imbibition_from_held(pore: ArrayView3<bool>, thickness: &Array3<f32>, held: ArrayView3<bool>) -> Invasion {
    imbibition(pore, thickness, &[], Some(held), true)
}

fn imbibition(pore: ArrayView3<bool>, thickness: &Array3<f32>, inlets: &[Face], held: Option<ArrayView3<bool>>, from_held: bool) -> Invasion {
    let dims = pore.dim();
    let pore = flat(pore);
    let lt = flat(thickness.view());
    let held = held.map(flat);
    let (rank, values) = ranks(&pore, &lt, false);
    let (order, ends) = percolate(dims, &pore, &rank, values.len(), inlets, held.as_deref(), from_held);
    let (mut code, np, nh) = initial_codes(&pore, held.as_deref());
    let mut count = vec![0u64; ends.len()];
    let mut radius = Vec::with_capacity(ends.len());
    let mut begin = 0usize;
    for (s, &end) in ends.iter().enumerate() {
        for &i in &order[begin..end as usize] {
            code[i as usize] = s as u32 + 1;
        }
        count[s] = (end as usize - begin) as u64;
        radius.push(values[rank[order[begin] as usize] as usize]);
        begin = end as usize;
    }
    Invasion { process: Process::Imbibition, dims, code, radius, count, order, ends, pore: np, held: nh, trapped: 0 }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::distance::squared_distance;

    fn d2(pore: &Array3<bool>) -> Array3<f32> {
        squared_distance(pore.mapv(|p| !p).view(), [1.0; 3], [false; 3])
    }

    /// Against a direct, slow transcription of the rule: a heap of (dt, index) and explicit ball
    /// loops, on random porous masks.
    #[test]
    fn matches_brute_force() {
        let mut s: u64 = 11;
        for trial in 0..4 {
            let raw = Array3::from_shape_fn((14, 15, 16), |_| {
                s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                (s >> 33) % 100 < 12
            });
            // Grow solid seeds into grains so that pores have a range of sizes.
            let pore = d2(&raw.mapv(|v| !v)).mapv(|v| v > 2.0 + trial as f32);
            let dd = d2(&pore);
            let inv = drainage_sequence(pore.view(), &dd, &[Face::XMin], None);
            let (nz, ny, nx) = pore.dim();
            // Brute force.
            let mut seen = pore.mapv(|p| !p);
            let mut front: Vec<(usize, usize, usize)> = Vec::new();
            for ((z, y, x), &p) in pore.indexed_iter() {
                if p && x == 0 {
                    seen[[z, y, x]] = true;
                    front.push((z, y, x));
                }
            }
            let mut step_of = Array3::<u32>::zeros(pore.dim());
            let mut step = 0;
            while !front.is_empty() {
                let best = front.iter().map(|&(z, y, x)| dd[[z, y, x]] as u32).max().unwrap();
                let (now, rest): (Vec<_>, Vec<_>) = front.into_iter().partition(|&(z, y, x)| dd[[z, y, x]] as u32 == best);
                front = rest;
                step += 1;
                for &(z, y, x) in &now {
                    let r = (dd[[z, y, x]] as f64).sqrt().floor() as i64;
                    for ((a, b, c), v) in step_of.indexed_iter_mut() {
                        let q = (a as i64 - z as i64).pow(2) + (b as i64 - y as i64).pow(2) + (c as i64 - x as i64).pow(2);
                        if q < r * r && *v == 0 {
                            *v = step;
                        }
                    }
                    let mut add = |p: (usize, usize, usize)| {
                        if !seen[p] {
                            seen[p] = true;
                            front.push(p);
                        }
                    };
                    if x > 0 { add((z, y, x - 1)) }
                    if x + 1 < nx { add((z, y, x + 1)) }
                    if y > 0 { add((z, y - 1, x)) }
                    if y + 1 < ny { add((z, y + 1, x)) }
                    if z > 0 { add((z - 1, y, x)) }
                    if z + 1 < nz { add((z + 1, y, x)) }
                }
            }
            assert_eq!(inv.steps(), step, "trial {trial}");
            for ((z, y, x), &v) in step_of.indexed_iter() {
                let got = inv.step_of(z, y, x).unwrap_or(0);
                assert_eq!(got, v, "trial {trial} voxel {z},{y},{x}");
            }
        }
    }

    /// States inside a step: the labels hold exactly the saturation reported, between the
    /// step's start and end, within one ball of the target.
    #[test]
    fn states_inside_a_step_meet_the_target() {
        // A box of equal spheres on a lattice: each step is a plateau of many equal distances.
        let pore = Array3::from_shape_fn((24, 24, 40), |(z, y, x)| {
            let (a, b, c) = (z as i64 % 8 - 4, y as i64 % 8 - 4, x as i64 % 8 - 4);
            a * a + b * b + c * c > 12
        });
        let dd = d2(&pore);
        for inv in [drainage_sequence(pore.view(), &dd, &[Face::XMin], None), {
            let lt = crate::thickness::local_thickness(pore.view(), &dd, crate::thickness::Radii::Exact, [false; 3]);
            imbibition_sequence(pore.view(), &lt, &[Face::XMin], None)
        }] {
            let biggest = (0..inv.steps()).map(|s| inv.count[s as usize]).max().unwrap() as f64 / inv.pore_voxels() as f64;
            assert!(biggest > 0.02, "no large step to split: {biggest}");
            let rmax = inv.radius.iter().cloned().fold(0.0, f32::max).floor() as f64;
            let ball = 4.2 * rmax.powi(3) / inv.pore_voxels() as f64;
            for k in 1..20 {
                let target = k as f64 / 20.0;
                let (l, got, step) = inv.labels_at_s_w(target, 0.0);
                let w = l.iter().filter(|&&v| v == 2).count() as f64;
                let n = l.iter().filter(|&&v| v == 3).count() as f64;
                assert!((w / (w + n) - got).abs() < 1e-12, "{:?} {target}: labels {} vs {got}", inv.process, w / (w + n));
                if (inv.s_w(inv.steps()) - target).abs() > ball && (inv.s_w(0) - target).abs() > ball {
                    assert!((got - target).abs() <= ball, "{:?} {target}: got {got} (ball {ball})", inv.process);
                }
                let (lo, hi) = (inv.s_w(step - 1).min(inv.s_w(step)), inv.s_w(step - 1).max(inv.s_w(step)));
                assert!(got >= lo - 1e-12 && got <= hi + 1e-12);
            }
        }
    }

    /// A closed pocket off a channel: its wetting fluid is trapped once the channel fills.
    #[test]
    fn dead_end_pocket_traps_wetting() {
        let pore = Array3::from_shape_fn((20, 27, 40), |(z, y, x)| {
            ((5..15).contains(&z) && (5..15).contains(&y)) || ((9..12).contains(&z) && (15..26).contains(&y) && (19..22).contains(&x))
        });
        let dd = d2(&pore);
        let mut inv = drainage_sequence(pore.view(), &dd, &[Face::XMin], None);
        assert_eq!(inv.voxel(10, 24, 20), Voxel::Step(inv.step_of(10, 24, 20).unwrap()));
        inv.trap(&[Face::XMax]);
        assert_eq!(inv.voxel(10, 24, 20), Voxel::Trapped);
        // The whole pocket beyond the channel wall stays wetting (so do the channel's corners,
        // which the channel's balls miss and which are cut off once its core is invaded).
        for z in 9..12 {
            for y in 15..26 {
                for x in 19..22 {
                    assert_eq!(inv.voxel(z, y, x), Voxel::Trapped, "{z},{y},{x}");
                }
            }
        }
        assert!(matches!(inv.voxel(10, 10, 39), Voxel::Step(_)));
        assert!(inv.final_saturation() < 1.0);
    }
}
