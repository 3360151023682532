//! Collision operators with Guo forcing, on zero-centred populations g_i = f_i − w_i.
//!
//! Storing the deviation from the rest state keeps f32 accurate in slow (Stokes) flow: the
//! populations' large constant part w_i carries no information and would otherwise eat 7 of f32's
//! 24 bits.
//!
//! With ρ = 1 + Σg_i and ρu = Σ g_i e_i + F/2 (Guo's half-force velocity), the equilibrium is
//! g_i^eq = w_i[(ρ − 1) + ρ(3 e_i·u + 9/2 (e_i·u)² − 3/2 u²)] and the forcing term
//! F_i = w_i[3 e_i·F + 9 (e_i·u)(e_i·F) − 3 u·F].
//!
//! - **BGK:** g* = g − (g − g^eq)/τ + (1 − 1/(2τ)) F_i; ν = (2τ − 1)/6 (TRT with τ⁻ = τ).
//! - **TRT:** symmetric and antisymmetric parts relax with ω⁺ = 1/τ and ω⁻ = 1/τ⁻, where
//!   Λ = (τ − ½)(τ⁻ − ½) (default 3/16: halfway bounce-back walls exactly in place, k independent
//!   of τ). The forcing splits likewise, with factors (1 − ω±/2).
//! - **MRT:** d'Humières et al. (2002) orthogonal moment set; the stress moments relax with 1/τ,
//!   the others with their published rates (s_e 1.19, s_ε 1.4, s_π 1.4, s_m 1.98), and the heat-flux
//!   moments with s_q = 8(2 − s_ν)/(8 − s_ν), which puts bounce-back walls halfway as TRT's 3/16
//!   does. Forcing enters in moment space as (I − S/2) M F.

use super::d3q19::{E, Q, W};
use crate::mrt_moments;
use num_traits::Float;

/// The floating-point type of the populations.
pub trait Real: Float + Send + Sync + std::fmt::Debug + 'static {
    fn c(v: f64) -> Self;
    fn f64(self) -> f64;
}
impl Real for f32 {
    #[inline(always)]
    fn c(v: f64) -> Self {
        v as f32
    }
    #[inline(always)]
    fn f64(self) -> f64 {
        self as f64
    }
}
impl Real for f64 {
    #[inline(always)]
    fn c(v: f64) -> Self {
        v
    }
    #[inline(always)]
    fn f64(self) -> f64 {
        self
    }
}

/// Which collision operator, with its parameters.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "operator", rename_all = "lowercase")]
pub enum Operator {
    Bgk { tau: f64 },
    Trt { tau: f64, magic: f64 },
    Mrt { tau: f64 },
}

impl Operator {
    pub fn tau(&self) -> f64 {
        match *self {
            Operator::Bgk { tau } | Operator::Trt { tau, .. } | Operator::Mrt { tau } => tau,
        }
    }
    pub fn name(&self) -> &'static str {
        match self {
            Operator::Bgk { .. } => "bgk",
            Operator::Trt { .. } => "trt",
            Operator::Mrt { .. } => "mrt",
        }
    }
}

/// Moments a collision returns for monitoring: ρ and ρu (the physical, half-force velocity).
pub type Moments<T> = (T, [T; 3]);

/// Nodes collided together in one batch: wide enough for AVX-512 in f32.
pub const LANES: usize = 16;

/// A batch of nodes' populations, `g[i][lane]`.
pub type Batch<T> = [[T; LANES]; Q];

/// A collision operator ready to run: constants precomputed in the population type.
pub trait Collide<T: Real>: Sync {
    fn collide(&self, g: &mut [T; Q], force: &[T; 3]) -> Moments<T>;
    /// Collide `LANES` nodes at once, writing their ρ and ρu. The default loops over lanes;
    /// operators on the hot path write it lane-parallel so that the compiler vectorizes it.
    #[inline(always)]
    fn collide_batch(&self, g: &mut Batch<T>, force: &[T; 3], rho: &mut [T; LANES], ju: &mut [[T; LANES]; 3]) {
        for l in 0..LANES {
            let mut one = [T::zero(); Q];
            for i in 0..Q {
                one[i] = g[i][l];
            }
            let (r, j) = self.collide(&mut one, force);
            for i in 0..Q {
                g[i][l] = one[i];
            }
            rho[l] = r;
            for a in 0..3 {
                ju[a][l] = j[a];
            }
        }
    }
}

/// ρ, ρ − 1 (summed directly, see [`mrt_moments::hydrodynamics`]), ρu (half-force) and u, with the sums
/// written out (the compiler will not unroll a loop over the stencil table reliably, and this is
/// the hot path).
#[inline(always)]
pub(crate) fn moments<T: Real>(g: &[T; Q], force: &[T; 3]) -> (T, T, [T; 3], [T; 3]) {
    let mut drho = T::zero();
    for v in g.iter() {
        drho = drho + *v;
    }
    let rho = T::one() + drho;
    let jx = g[1] - g[2] + g[7] - g[8] + g[9] - g[10] + g[11] - g[12] + g[13] - g[14];
    let jy = g[3] - g[4] + g[7] - g[8] - g[9] + g[10] + g[15] - g[16] + g[17] - g[18];
    let jz = g[5] - g[6] + g[11] - g[12] - g[13] + g[14] + g[15] - g[16] - g[17] + g[18];
    let half = T::c(0.5);
    let ju = [jx + half * force[0], jy + half * force[1], jz + half * force[2]];
    let inv = T::one() / rho;
    (rho, drho, ju, [ju[0] * inv, ju[1] * inv, ju[2] * inv])
}

/// e_i·v for the first direction i = 2p + 1 of each opposite pair p (the second is its negative).
#[inline(always)]
fn pair_dots<T: Real>(v: &[T; 3]) -> [T; 9] {
    let [x, y, z] = *v;
    [x, y, z, x + y, x - y, x + z, x - z, y + z, y - z]
}

#[inline(always)]
fn dot<T: Real>(i: usize, v: &[T; 3]) -> T {
    let mut s = T::zero();
    for a in 0..3 {
        match E[i][a] {
            1 => s = s + v[a],
            -1 => s = s - v[a],
            _ => {}
        }
    }
    s
}

/// BGK is TRT with both parts relaxed at 1/τ: one kernel serves both, vectorized path included.
pub struct Bgk<T>(Trt<T>);

impl<T: Real> Bgk<T> {
    pub fn new(tau: f64) -> Self {
        Bgk(Trt::with_times(tau, tau))
    }
}

impl<T: Real> Collide<T> for Bgk<T> {
    #[inline(always)]
    fn collide(&self, g: &mut [T; Q], force: &[T; 3]) -> Moments<T> {
        self.0.collide(g, force)
    }
    #[inline(always)]
    fn collide_batch(&self, g: &mut Batch<T>, force: &[T; 3], rho: &mut [T; LANES], ju: &mut [[T; LANES]; 3]) {
        self.0.collide_batch(g, force, rho, ju)
    }
}

pub struct Trt<T> {
    wp: T,
    wm: T,
    fp: T,
    fm: T,
    w: [T; Q],
    /// The same rates per moment for the moment-space batch (odd moments at 1/τ⁻).
    s: [T; Q],
    fs: [T; Q],
}

impl<T: Real> Trt<T> {
    pub fn new(tau: f64, magic: f64) -> Self {
        Self::with_times(tau, 0.5 + magic / (tau - 0.5))
    }
    /// Relaxation times of the symmetric (τ, the viscosity) and antisymmetric (τ⁻) parts.
    pub fn with_times(tau: f64, tau_m: f64) -> Self {
        let (wp, wm, fp, fm) = (T::c(1.0 / tau), T::c(1.0 / tau_m), T::c(1.0 - 0.5 / tau), T::c(1.0 - 0.5 / tau_m));
        let s = mrt_moments::ODD.map(|o| if o { wm } else { wp });
        let fs = mrt_moments::ODD.map(|o| if o { fm } else { fp });
        Trt { wp, wm, fp, fm, w: W.map(T::c), s, fs }
    }
}

impl<T: Real> Collide<T> for Trt<T> {
    #[inline(always)]
    fn collide(&self, g: &mut [T; Q], force: &[T; 3]) -> Moments<T> {
        let (rho, drho, ju, u) = moments(g, force);
        let uu = u[0] * u[0] + u[1] * u[1] + u[2] * u[2];
        let uf = u[0] * force[0] + u[1] * force[1] + u[2] * force[2];
        let (c3, c45, c15, c9, half) = (T::c(3.0), T::c(4.5), T::c(1.5), T::c(9.0), T::c(0.5));
        // Rest population: symmetric only.
        let geq0 = self.w[0] * (drho - rho * c15 * uu);
        g[0] = g[0] - self.wp * (g[0] - geq0) - self.fp * self.w[0] * c3 * uf;
        let du = pair_dots(&u);
        let df = pair_dots(force);
        for p in 0..9 {
            let (i, o) = (2 * p + 1, 2 * p + 2);
            let (eu, ef, wi) = (du[p], df[p], self.w[i]);
            let eq_p = wi * (drho + rho * (c45 * eu * eu - c15 * uu));
            let eq_m = wi * rho * c3 * eu;
            let f_p = wi * (c9 * eu * ef - c3 * uf);
            let f_m = wi * c3 * ef;
            let gp = half * (g[i] + g[o]);
            let gm = half * (g[i] - g[o]);
            let dp = -self.wp * (gp - eq_p) + self.fp * f_p;
            let dm = -self.wm * (gm - eq_m) + self.fm * f_m;
            g[i] = g[i] + dp + dm;
            g[o] = g[o] + dp - dm;
        }
        (rho, ju)
    }

    /// Lane-parallel, in moment space as [`Mrt::collide_batch`]: TRT is the MRT whose even
    /// moments all relax at 1/τ and odd ones at 1/τ⁻, so it is the same straight-line loop with
    /// other rates (test `batch_equals_single_node` holds it to the pair-wise one-node path).
    #[inline(always)]
    fn collide_batch(&self, g: &mut Batch<T>, force: &[T; 3], rho: &mut [T; LANES], ju: &mut [[T; LANES]; 3]) {
        moment_space_batch(g, force, rho, ju, &self.s, &self.fs);
    }
}

/// A batch collided in moment space: one loop over the lanes whose body is straight-line code
/// (so it vectorizes across lanes with every intermediate in registers), each moment k relaxed at
/// `s[k]` towards its closed-form equilibrium with its Guo term weighted by `fs[k]`
/// ([`mrt_moments`]), writing each lane's ρ and half-force ρu.
#[inline(always)]
fn moment_space_batch<T: Real>(g: &mut Batch<T>, force: &[T; 3], rho: &mut [T; LANES], ju: &mut [[T; LANES]; 3], s: &[T; Q], fs: &[T; Q]) {
    let (z, inv_norm) = (T::zero(), mrt_moments::inverse_norms::<T>());
    for l in 0..LANES {
        let x: [T; Q] = std::array::from_fn(|i| g[i][l]);
        let (m, r, j, v) = mrt_moments::hydrodynamics(&x, *force);
        rho[l] = r;
        for a in 0..3 {
            ju[a][l] = j[a];
        }
        let (eq, src) = mrt_moments::sources(m[0], j, v, [z; 3], z, *force);
        let dg = mrt_moments::relax(&m, &eq, &src, s, fs, &inv_norm);
        for i in 0..Q {
            g[i][l] = x[i] + dg[i];
        }
    }
}

/// The d'Humières (2002) moment polynomials, row k evaluated at each velocity.
pub fn mrt_matrix() -> [[f64; Q]; Q] {
    let mut m = [[0.0; Q]; Q];
    for i in 0..Q {
        let (x, y, z) = (E[i][0] as f64, E[i][1] as f64, E[i][2] as f64);
        let c2 = x * x + y * y + z * z;
        let row = [
            1.0,
            19.0 * c2 - 30.0,
            (21.0 * c2 * c2 - 53.0 * c2 + 24.0) / 2.0,
            x,
            (5.0 * c2 - 9.0) * x,
            y,
            (5.0 * c2 - 9.0) * y,
            z,
            (5.0 * c2 - 9.0) * z,
            3.0 * x * x - c2,
            (3.0 * c2 - 5.0) * (3.0 * x * x - c2),
            y * y - z * z,
            (3.0 * c2 - 5.0) * (y * y - z * z),
            x * y,
            y * z,
            x * z,
            x * (y * y - z * z),
            y * (z * z - x * x),
            z * (x * x - y * y),
        ];
        for k in 0..Q {
            m[k][i] = row[k];
        }
    }
    m
}

/// M⁻¹ = Mᵀ D⁻¹ of the d'Humières matrix (its rows are orthogonal; D holds their squared norms).
pub fn mrt_inverse(m: &[[f64; Q]; Q]) -> [[f64; Q]; Q] {
    let mut minv = [[0.0; Q]; Q];
    for k in 0..Q {
        let norm: f64 = m[k].iter().map(|v| v * v).sum();
        for i in 0..Q {
            minv[i][k] = m[k][i] / norm;
        }
    }
    minv
}

/// The non-zero entries of each row of `a` (about half of M's are zero), for loops that skip
/// the zeros.
pub(crate) fn nonzeros<T: Real>(a: &[[f64; Q]; Q]) -> Vec<Vec<(usize, T)>> {
    a.iter().map(|r| r.iter().enumerate().filter(|(_, v)| **v != 0.0).map(|(i, &v)| (i, T::c(v))).collect()).collect()
}

pub struct Mrt<T> {
    m: [[T; Q]; Q],
    /// M⁻¹ = Mᵀ D⁻¹ (the rows are orthogonal).
    minv: [[T; Q]; Q],
    s: [T; Q],
    fs: [T; Q],
    w: [T; Q],
}

impl<T: Real> Mrt<T> {
    /// MRT with every even (symmetric) moment relaxed at 1/τ and every odd one at 1/τ⁻, τ⁻ from
    /// Λ: algebraically TRT. Used to validate the moment machinery against the TRT kernel.
    pub fn trt_equivalent(tau: f64, magic: f64) -> Self {
        let mut m = Self::new(tau);
        let sp = 1.0 / tau;
        let sm = 1.0 / (0.5 + magic / (tau - 0.5));
        for k in 0..Q {
            let v = if mrt_moments::ODD[k] { sm } else { sp };
            m.s[k] = T::c(v);
            m.fs[k] = T::c(1.0 - v / 2.0);
        }
        m
    }

    pub fn new(tau: f64) -> Self {
        let m = mrt_matrix();
        let minv = mrt_inverse(&m);
        let sv = 1.0 / tau;
        let sq = 8.0 * (2.0 - sv) / (8.0 - sv);
        let s = [0.0, 1.19, 1.4, 0.0, sq, 0.0, sq, 0.0, sq, sv, 1.4, sv, 1.4, sv, sv, sv, 1.98, 1.98, 1.98];
        Mrt {
            m: m.map(|r| r.map(T::c)),
            minv: minv.map(|r| r.map(T::c)),
            s: s.map(T::c),
            fs: s.map(|v| T::c(1.0 - v / 2.0)),
            w: W.map(T::c),
        }
    }
}

impl<T: Real> Collide<T> for Mrt<T> {
    fn collide(&self, g: &mut [T; Q], force: &[T; 3]) -> Moments<T> {
        let (rho, drho, ju, u) = moments(g, force);
        let uu = u[0] * u[0] + u[1] * u[1] + u[2] * u[2];
        let uf = u[0] * force[0] + u[1] * force[1] + u[2] * force[2];
        let (c3, c45, c15, c9) = (T::c(3.0), T::c(4.5), T::c(1.5), T::c(9.0));
        let w = &self.w;
        let mut d = [T::zero(); Q];
        let mut fi = [T::zero(); Q];
        for i in 0..Q {
            let eu = dot(i, &u);
            let ef = dot(i, force);
            d[i] = g[i] - w[i] * (drho + rho * (c3 * eu + c45 * eu * eu - c15 * uu));
            fi[i] = w[i] * (c3 * ef + c9 * eu * ef - c3 * uf);
        }
        let mut dm = [T::zero(); Q];
        for k in 0..Q {
            let (mut a, mut b) = (T::zero(), T::zero());
            for i in 0..Q {
                a = a + self.m[k][i] * d[i];
                b = b + self.m[k][i] * fi[i];
            }
            dm[k] = -self.s[k] * a + self.fs[k] * b;
        }
        for i in 0..Q {
            let mut acc = T::zero();
            for k in 0..Q {
                acc = acc + self.minv[i][k] * dm[k];
            }
            g[i] = g[i] + acc;
        }
        (rho, ju)
    }

    /// Lane-parallel, in moment space (`moment_space_batch`): the same operator as
    /// [`Mrt::collide`] (test `batch_equals_single_node`), without its 19 × 19 products through
    /// memory, which made this MRT cost 3.8× the TRT step (docs/lbm.md).
    #[inline(always)]
    fn collide_batch(&self, g: &mut Batch<T>, force: &[T; 3], rho: &mut [T; LANES], ju: &mut [[T; LANES]; 3]) {
        moment_space_batch(g, force, rho, ju, &self.s, &self.fs);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every operator's batch path gives what its one-node path gives, lane by lane.
    #[test]
    fn batch_equals_single_node() {
        let f = [1e-4, -2e-4, 3e-5];
        let ops: Vec<Box<dyn Collide<f64>>> = vec![Box::new(Bgk::new(0.8)), Box::new(Trt::new(1.3, 3.0 / 16.0)), Box::new(Mrt::new(0.7))];
        for op in ops {
            let mut g: Batch<f64> = [[0.0; LANES]; Q];
            for i in 0..Q {
                for l in 0..LANES {
                    g[i][l] = 1e-3 * (((i * 7 + l * 3) % 11) as f64 - 5.0) * W[i];
                }
            }
            let mut want = g;
            let (mut rho, mut ju) = ([0.0; LANES], [[0.0; LANES]; 3]);
            op.collide_batch(&mut g, &f, &mut rho, &mut ju);
            for l in 0..LANES {
                let mut one = [0.0; Q];
                for i in 0..Q {
                    one[i] = want[i][l];
                }
                let (r, j) = op.collide(&mut one, &f);
                assert!((r - rho[l]).abs() < 1e-15 && (j[0] - ju[0][l]).abs() < 1e-15);
                for i in 0..Q {
                    want[i][l] = one[i];
                    assert!((g[i][l] - one[i]).abs() < 1e-14, "lane {l} population {i}: {} vs {}", g[i][l], one[i]);
                }
            }
        }
    }

    #[test]
    fn mrt_rows_are_orthogonal() {
        let m = mrt_matrix();
        for a in 0..Q {
            for b in 0..a {
                let d: f64 = (0..Q).map(|i| m[a][i] * m[b][i]).sum();
                assert!(d.abs() < 1e-12, "rows {a} {b}");
            }
        }
    }
    /// All three operators conserve mass, and add exactly F of momentum per step.
    #[test]
    fn conserve_mass_and_add_force() {
        let mut g0 = [0.0f64; Q];
        for (i, v) in g0.iter_mut().enumerate() {
            *v = 1e-3 * ((i * 7 % 5) as f64 - 2.0) * W[i];
        }
        let f = [1e-4, -2e-4, 3e-5];
        let ops: Vec<Box<dyn Collide<f64>>> = vec![Box::new(Bgk::new(0.8)), Box::new(Trt::new(1.3, 3.0 / 16.0)), Box::new(Mrt::new(0.7))];
        for op in ops {
            let mut g = g0;
            let (rho, ju) = op.collide(&mut g, &f);
            let rho2: f64 = 1.0 + g.iter().sum::<f64>();
            assert!((rho - rho2).abs() < 1e-15);
            for a in 0..3 {
                let j2: f64 = (0..Q).map(|i| g[i] * E[i][a] as f64).sum();
                // Post-collision momentum = pre + F, and ju (half-force) sits halfway.
                assert!((j2 - (ju[a] + f[a] / 2.0)).abs() < 1e-15, "axis {a}");
            }
        }
    }
}
