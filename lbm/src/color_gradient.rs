//! The colour-gradient two-phase model (McClure, Prins & Miller 2014, the model of LBPM): the
//! method at one node. The loop over the lattice is [`crate::color_solver`].
//!
//! **Phase field.** Two mass lattices (D3Q7, one per fluid: n non-wetting, w wetting) carry
//! ρ_n and ρ_w; φ = (ρ_n − ρ_w)/(ρ_n + ρ_w) ∈ [−1, 1]. The colour gradient is the isotropic
//! D3Q19 difference C = ∇φ ≈ (1/c_s²) Σ_q w_q e_q φ(x + e_q) = 3 Σ_q w_q e_q φ(x + e_q), with
//! solid neighbours seen at their wetting value φ_s; n = C/|C| (0 where |C| vanishes).
//!
//! **Mass transport.** No relaxation: each fluid's post-collision populations are set to
//! - g_n,q = w_q [ρ_n (1 + e_q·u/c_s²) + β (e_q·n) ρ_n ρ_w/(ρ_n + ρ_w)],
//! - g_w,q = w_q [ρ_w (1 + e_q·u/c_s²) − β (e_q·n) ρ_n ρ_w/(ρ_n + ρ_w)],
//!
//! with D3Q7's c_s² = 2/9 and u the momentum lattice's velocity. Both sum to their density
//! exactly (the rest population takes the remainder), so each fluid's mass is conserved to
//! round-off; β ∈ (0, 1] sets how sharply the fluids segregate (interface width ~ 1/β).
//!
//! **Momentum.** D3Q19 MRT (d'Humières 2002 moments, as [`crate::collision::Mrt`]) with Guo
//! forcing. The interfacial stress enters the equilibrium as a second-order Hermite term
//! Q = (α|C|/2)(nn − I), the capillary stress −σ̃|C|(I − nn) of Lafaurie et al. (1994) with
//! σ̃ = α/2:
//!
//! δg_q^eq = w_q (9/2)(Q : e_q e_q − c_s² tr Q) = w_q (9/4) α|C| [(e_q·n)² − |e_q|² + 2/3].
//!
//! It has no mass and no momentum, and its second moment is exactly Q, so in d'Humières'
//! moments it adds −19α|C| to the energy m₁ (tr Q = −α|C|), (α|C|/2)(2n_x² − n_y² − n_z²) to
//! m₉, (α|C|/2)(n_y² − n_z²) to m₁₁ and (α|C|/2) n_a n_b to m₁₃–m₁₅ (see the test
//! `interfacial_term_moments`). For a flat interface the stress jump integrates to σ = α ∫|∂φ/∂z|
//! dz/2 = α; the lattice's constant is measured by the Laplace test, not assumed.
//!
//! **Viscosity.** Across the interface the viscosity is mixed from the volume fractions
//! s_n = (1 + φ)/2, s_w = (1 − φ)/2 ([`ViscosityMixing`]): by default harmonically,
//! 1/ν = s_n/ν_n + s_w/ν_w, then τ = 3ν + ½. In a layered flow the shear stress is continuous,
//! so the velocity jump across the interface is ∫ τ_xz/μ dz: harmonic mixing makes ∫ 1/μ dz
//! over a symmetric diffuse interface equal the sharp one's, and the layered-slit k_rn errors
//! fall from 8–10 % (τ linear in φ, which is ν linear in φ) to under 1 % (docs/color.md). The
//! fluids have equal density, so M = μ_n/μ_w = ν_n/ν_w.

use crate::error::{fail, ParseError, Result};
use crate::collision::{moments, mrt_inverse, mrt_matrix, nonzeros, Batch, Real, LANES};
use crate::mrt_moments;
use crate::d3q19::{E, Q, W};
use crate::stencil::{Stencil, D3Q7};

/// σ/α of the model: the interfacial tension per unit α in lattice units, measured by the
/// Laplace test on static drops (σ/α = 1.0026 at R = 24, tending to 1 as R grows; the test
/// `laplace_law` holds the measurement to this value within 1 %).
pub const SIGMA_PER_ALPHA: f64 = 1.0;

/// How the viscosity is mixed across the interface.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ViscosityMixing {
    /// 1/ν = s_n/ν_n + s_w/ν_w (shear stress continuous across layers).
    #[default]
    Harmonic,
    /// ν = s_n ν_n + s_w ν_w, i.e. τ linear in φ.
    Linear,
}

/// The momentum collision: MRT with d'Humières' rates, or TRT (the MRT whose even moments all
/// relax at 1/τ and odd ones at s⁻ with Λ = 3/16, which is the same s_q as the MRT's): the
/// same equilibrium and forcing either way.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Relaxation {
    #[default]
    Mrt,
    Trt,
}

impl Relaxation {
    pub fn name(self) -> &'static str {
        match self {
            Relaxation::Mrt => "MRT",
            Relaxation::Trt => "TRT",
        }
    }
}

impl std::str::FromStr for Relaxation {
    type Err = ParseError;
    fn from_str(s: &str) -> Result<Self, ParseError> {
        match s {
            "mrt" => Ok(Relaxation::Mrt),
            "trt" => Ok(Relaxation::Trt),
            o => Err(ParseError(format!("collision '{o}': use mrt or trt"))),
        }
    }
}

/// The model's parameters in lattice units.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ColorParams {
    /// α: the interfacial tension parameter (σ = k_σ α, k_σ from the Laplace test).
    pub alpha: f64,
    /// β ∈ (0, 1]: segregation strength.
    pub beta: f64,
    /// Relaxation time of the non-wetting fluid (ν_n = (τ_n − ½)/3).
    pub tau_n: f64,
    /// Relaxation time of the wetting fluid.
    pub tau_w: f64,
    /// Body force per unit volume on both fluids, x y z.
    pub force: [f64; 3],
    pub mixing: ViscosityMixing,
    pub relaxation: Relaxation,
}

impl Default for ColorParams {
    fn default() -> Self {
        ColorParams { alpha: 5e-3, beta: 0.95, tau_n: 1.0, tau_w: 1.0, force: [0.0; 3], mixing: ViscosityMixing::Harmonic, relaxation: Relaxation::Mrt }
    }
}

impl ColorParams {
    /// τ at phase value φ, mixed as [`ViscosityMixing`] says.
    pub fn tau(&self, phi: f64) -> f64 {
        let s = 0.5 * (1.0 + phi.clamp(-1.0, 1.0));
        match self.mixing {
            ViscosityMixing::Linear => self.tau_w + (self.tau_n - self.tau_w) * s,
            ViscosityMixing::Harmonic => {
                let (nn, nw) = ((self.tau_n - 0.5) / 3.0, (self.tau_w - 0.5) / 3.0);
                0.5 + 3.0 / (s / nn + (1.0 - s) / nw)
            }
        }
    }
    /// The viscosity ratio M = μ_n/μ_w.
    pub fn viscosity_ratio(&self) -> f64 {
        (self.tau_n - 0.5) / (self.tau_w - 0.5)
    }
    /// Relaxation times for viscosities ν_w and ν_n = M ν_w.
    pub fn with_viscosity_ratio(mut self, tau_w: f64, m: f64) -> Self {
        self.tau_w = tau_w;
        self.tau_n = 0.5 + m * (tau_w - 0.5);
        self
    }
    /// A clear message where a parameter cannot run.
    pub fn check(&self) -> Result<()> {
        for (name, t) in [("tau_n", self.tau_n), ("tau_w", self.tau_w)] {
            if !(t > 0.5 && t < 50.0) {
                fail!(Parameter, "{name} = {t}: relaxation times must lie in (0.5, 50); raise it towards 1");
            }
        }
        if !(self.beta > 0.0 && self.beta <= 1.0) {
            fail!(Parameter, "beta = {}: the segregation parameter must lie in (0, 1]", self.beta);
        }
        if !(self.alpha >= 0.0 && self.alpha < 0.1) {
            fail!(Parameter, "alpha = {}: the interfacial tension parameter must lie in [0, 0.1)", self.alpha);
        }
        if self.force.iter().any(|f| !f.is_finite()) {
            fail!(Parameter, "force: not finite");
        }
        Ok(())
    }
}

/// The colour model's node operator, constants precomputed in the population type.
pub struct ColorCollision<T> {
    pub params: ColorParams,
    force: [T; 3],
    w: [T; Q],
    /// Non-zero entries of each row of M (d'Humières) and of M⁻¹ = Mᵀ D⁻¹.
    m_nz: Vec<Vec<(usize, T)>>,
    minv_nz: Vec<Vec<(usize, T)>>,
    w7: [T; 7],
}

/// What the momentum collision hands the mass lattices and the monitors.
#[derive(Clone, Copy, Debug)]
pub struct NodeMoments<T> {
    /// ρ of the momentum lattice (p = ρ/3).
    pub rho: T,
    /// Velocity with half the force (Guo).
    pub u: [T; 3],
}

impl<T: Real> ColorCollision<T> {
    pub fn new(params: ColorParams) -> Self {
        let m = mrt_matrix();
        let minv = mrt_inverse(&m);
        let m_nz: Vec<Vec<(usize, T)>> = nonzeros(&m);
        let mut w7 = [T::zero(); 7];
        for q in 0..7 {
            w7[q] = T::c(D3Q7::W[q]);
        }
        ColorCollision { params, force: params.force.map(T::c), w: W.map(T::c), m_nz, minv_nz: nonzeros(&minv), w7 }
    }

    /// The MRT relaxation rates at relaxation time τ: the stress moments at 1/τ, the heat
    /// fluxes at s_q = 8(2 − s_ν)/(8 − s_ν) (halfway bounce-back walls in place, as the
    /// single-phase MRT), the rest at d'Humières' rates.
    #[inline(always)]
    fn rates(tau: T) -> [T; Q] {
        let sv = T::one() / tau;
        let sq = T::c(8.0) * (T::c(2.0) - sv) / (T::c(8.0) - sv);
        let (se, sp, sm) = (T::c(1.19), T::c(1.4), T::c(1.98));
        let z = T::zero();
        [z, se, sp, z, sq, z, sq, z, sq, sv, sp, sv, sp, sv, sv, sv, sm, sm, sm]
    }

    /// TRT's odd rate at τ for Λ = 3/16: s⁻ = 8(2 − s⁺)/(8 − s⁺), the MRT's s_q.
    #[inline(always)]
    fn odd_rate(tau: T) -> T {
        let sv = T::one() / tau;
        T::c(8.0) * (T::c(2.0) - sv) / (T::c(8.0) - sv)
    }

    /// Change the body force (the capillary-number controller does, between checks).
    pub fn set_force(&mut self, force: [f64; 3]) {
        self.params.force = force;
        self.force = force.map(T::c);
    }

    /// Collide one node's zero-centred momentum populations `g` (g = f − w) at phase value
    /// `phi` with colour gradient `c`; returns ρ and the half-force velocity.
    #[inline]
    pub fn collide(&self, g: &mut [T; Q], phi: T, c: [T; 3]) -> NodeMoments<T> {
        let half = T::c(0.5);
        let f = self.force;
        let (rho, drho, _, u) = moments(g, &f);
        let cn = (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt();
        let (n, ac) = if cn > T::c(1e-12) {
            let i = T::one() / cn;
            ([c[0] * i, c[1] * i, c[2] * i], T::c(self.params.alpha) * cn)
        } else {
            ([T::zero(); 3], T::zero())
        };
        let (c3, c45, c15, c9) = (T::c(3.0), T::c(4.5), T::c(1.5), T::c(9.0));
        let uu = u[0] * u[0] + u[1] * u[1] + u[2] * u[2];
        let uf = u[0] * f[0] + u[1] * f[1] + u[2] * f[2];
        let mut d = [T::zero(); Q];
        let mut fi = [T::zero(); Q];
        for i in 0..Q {
            let e = [T::c(E[i][0] as f64), T::c(E[i][1] as f64), T::c(E[i][2] as f64)];
            let eu = e[0] * u[0] + e[1] * u[1] + e[2] * u[2];
            let ef = e[0] * f[0] + e[1] * f[1] + e[2] * f[2];
            let w = self.w[i];
            let eq = w * (drho + rho * (c3 * eu + c45 * eu * eu - c15 * uu)) + interfacial_term(i, ac, n);
            d[i] = g[i] - eq;
            fi[i] = w * (c3 * ef + c9 * eu * ef - c3 * uf);
        }
        let tau = T::c(self.params.tau(phi.f64()));
        if self.params.relaxation == Relaxation::Trt {
            let sp = T::one() / tau;
            let sm = Self::odd_rate(tau);
            let (fp, fm) = (T::one() - half * sp, T::one() - half * sm);
            g[0] = g[0] - sp * d[0] + fp * fi[0];
            for p in 0..9 {
                let (i, o) = (2 * p + 1, 2 * p + 2);
                let (dp, dmi) = (half * (d[i] + d[o]), half * (d[i] - d[o]));
                let (xp, xm) = (half * (fi[i] + fi[o]), half * (fi[i] - fi[o]));
                let sym = -sp * dp + fp * xp;
                let anti = -sm * dmi + fm * xm;
                g[i] = g[i] + sym + anti;
                g[o] = g[o] + sym - anti;
            }
            return NodeMoments { rho, u };
        }
        let s = Self::rates(tau);
        let mut dm = [T::zero(); Q];
        for k in 0..Q {
            let (mut a, mut b) = (T::zero(), T::zero());
            for &(i, mk) in &self.m_nz[k] {
                a = a + mk * d[i];
                b = b + mk * fi[i];
            }
            dm[k] = -s[k] * a + (T::one() - half * s[k]) * b;
        }
        for i in 0..Q {
            let mut acc = T::zero();
            for &(k, mi) in &self.minv_nz[i] {
                acc = acc + mi * dm[k];
            }
            g[i] = g[i] + acc;
        }
        NodeMoments { rho, u }
    }

    /// [`ColorCollision::collide`] for [`LANES`] nodes at once, writing each lane's ρ and u.
    ///
    /// The same operator in moment space: one loop over the lanes whose body is straight-line
    /// code (so it vectorizes across lanes with every intermediate in registers), the moments by
    /// [`mrt_moments::forward`], their equilibria and Guo forcing terms in closed form
    /// (`mrt_moments::sources`), the change back by [`mrt_moments::transpose`]. TRT
    /// is the same loop with every even moment at s⁺ and every odd one at s⁻. The test
    /// `batch_equals_single_node` holds it to the population-space single-node path.
    ///
    /// The same loop sets the lanes' mass populations `a[q][l]`, `b[q][l]` from `rho_n`, `rho_w`,
    /// the velocity and the normal, as [`ColorCollision::mass_populations`] does.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub fn collide_batch(&self, g: &mut Batch<T>, phi: &[T; LANES], c: &[[T; LANES]; 3], rho_n: &[T; LANES], rho_w: &[T; LANES], rho: &mut [T; LANES], u: &mut [[T; LANES]; 3], a: &mut [[T; LANES]; 7], b: &mut [[T; LANES]; 7]) {
        let half = T::c(0.5);
        let f = self.force;
        let alpha = T::c(self.params.alpha);
        let (tw, tn) = (self.params.tau_w, self.params.tau_n);
        // Viscosity mixing as 1/ν (harmonic) or ν (linear) affine in s_n = (1 + φ)/2.
        let harmonic = self.params.mixing == ViscosityMixing::Harmonic;
        let (nuw, nun) = ((tw - 0.5) / 3.0, (tn - 0.5) / 3.0);
        let (mix0, mix1) = if harmonic { (T::c(1.0 / nuw), T::c(1.0 / nun - 1.0 / nuw)) } else { (T::c(nuw), T::c(nun - nuw)) };
        let mrt = self.params.relaxation == Relaxation::Mrt;
        let inv_norm = mrt_moments::inverse_norms::<T>();
        let (eps, one, c3, c8, c2) = (T::c(1e-12), T::one(), T::c(3.0), T::c(8.0), T::c(2.0));
        let (k7, beta, w7) = (T::c(1.0 / D3Q7::CS2), T::c(self.params.beta), self.w7[1]);
        for l in 0..LANES {
            let x: [T; Q] = std::array::from_fn(|i| g[i][l]);
            let (m, r, j, v) = mrt_moments::hydrodynamics(&x, f);
            rho[l] = r;
            for a in 0..3 {
                u[a][l] = v[a];
            }
            let cv = [c[0][l], c[1][l], c[2][l]];
            let cn = (cv[0] * cv[0] + cv[1] * cv[1] + cv[2] * cv[2]).sqrt();
            let (ic, ac) = if cn > eps { (one / cn, alpha * cn) } else { (T::zero(), T::zero()) };
            let n = [cv[0] * ic, cv[1] * ic, cv[2] * ic];
            let p = phi[l].max(-one).min(one);
            let s = half * (one + p);
            let mixed = mix0 + s * mix1;
            let nu = if harmonic { one / mixed } else { mixed };
            let sv = one / (c3 * nu + half);
            let sq = c8 * (c2 - sv) / (c8 - sv);
            let rates = self.moment_rates(mrt, sv, sq);
            let (eq, src) = mrt_moments::sources(m[0], j, v, n, ac, f);
            let fs: [T; Q] = std::array::from_fn(|k| one - half * rates[k]);
            let dg = mrt_moments::relax(&m, &eq, &src, &rates, &fs, &inv_norm);
            for i in 0..Q {
                g[i][l] = x[i] + dg[i];
            }
            let (rn, rw) = (rho_n[l], rho_w[l]);
            let tot = rn + rw;
            let seg = if tot > T::zero() { (beta * rn * rw / tot).max(T::zero()) } else { T::zero() };
            let (mut sa, mut sb) = (T::zero(), T::zero());
            for q in 1..7 {
                let (ax, sign) = ((q - 1) / 2, if q % 2 == 1 { one } else { -one });
                let (eu, en) = (sign * v[ax], sign * n[ax]);
                let adv = k7.mul_add(eu, one);
                let x = w7 * rn.mul_add(adv, seg * en);
                let y = w7 * rw.mul_add(adv, -(seg * en));
                a[q][l] = x;
                b[q][l] = y;
                sa = sa + x;
                sb = sb + y;
            }
            a[0][l] = rn - sa;
            b[0][l] = rw - sb;
        }
    }

    /// Each moment's rate at a node whose stress moments relax at s_ν = `sv` and heat fluxes at
    /// `sq`: d'Humières' fixed rates for the energy, energy square, fourth-order and third-order
    /// ghost moments (MRT), or s_ν for every even and `sq` for every odd moment (TRT). The
    /// conserved moments' rate is 0: their change is the forcing term alone.
    #[inline(always)]
    fn moment_rates(&self, mrt: bool, sv: T, sq: T) -> [T; Q] {
        let z = T::zero();
        let (se, sp, sm) = if mrt { (T::c(1.19), T::c(1.4), T::c(1.98)) } else { (sv, sv, sq) };
        [z, se, sp, z, sq, z, sq, z, sq, sv, sp, sv, sp, sv, sv, sv, sm, sm, sm]
    }

    /// The two fluids' post-collision D3Q7 populations from their densities, the velocity and the
    /// colour gradient (see the module docs). The rest populations take the remainder, so each
    /// set sums to its density to one rounding.
    #[inline]
    pub fn mass_populations(&self, rho_n: T, rho_w: T, u: [T; 3], c: [T; 3]) -> ([T; 7], [T; 7]) {
        let cn = (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt();
        let n = if cn > T::c(1e-12) { [c[0] / cn, c[1] / cn, c[2] / cn] } else { [T::zero(); 3] };
        let tot = rho_n + rho_w;
        // Never negative: a density dipping below zero would turn segregation into mixing.
        let seg = if tot > T::zero() { (T::c(self.params.beta) * rho_n * rho_w / tot).max(T::zero()) } else { T::zero() };
        let k = T::c(1.0 / D3Q7::CS2);
        let mut a = [T::zero(); 7];
        let mut b = [T::zero(); 7];
        let (mut sa, mut sb) = (T::zero(), T::zero());
        for q in 1..7 {
            // Direction q is ±axis (q − 1)/2.
            let ax = (q - 1) / 2;
            let sign = if q % 2 == 1 { T::one() } else { -T::one() };
            let eu = sign * u[ax];
            let en = sign * n[ax];
            let w = self.w7[q];
            // Fused as the batch path fuses them (`collide_batch`), for the same bits.
            let adv = k.mul_add(eu, T::one());
            a[q] = w * rho_n.mul_add(adv, seg * en);
            b[q] = w * rho_w.mul_add(adv, -(seg * en));
            sa = sa + a[q];
            sb = sb + b[q];
        }
        a[0] = rho_n - sa;
        b[0] = rho_w - sb;
        (a, b)
    }
}

/// The interfacial equilibrium term of direction i for α|C| = `ac` and unit normal `n`.
#[inline(always)]
pub fn interfacial_term<T: Real>(i: usize, ac: T, n: [T; 3]) -> T {
    let e = [T::c(E[i][0] as f64), T::c(E[i][1] as f64), T::c(E[i][2] as f64)];
    let en = e[0] * n[0] + e[1] * n[1] + e[2] * n[2];
    let ee = e[0] * e[0] + e[1] * e[1] + e[2] * e[2];
    T::c(W[i]) * T::c(2.25) * ac * (en * en - ee + T::c(2.0 / 3.0))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::collision::{Collide, Mrt};

    /// The interfacial term has no mass or momentum, and its second moment is (α|C|/2)(nn − I).
    #[test]
    fn interfacial_term_moments() {
        let p = ColorParams { alpha: 0.01, ..Default::default() };
        let c = [0.3, -0.2, 0.5];
        let cn = (0.09f64 + 0.04 + 0.25).sqrt();
        let n = [c[0] / cn, c[1] / cn, c[2] / cn];
        let d: Vec<f64> = (0..Q).map(|i| interfacial_term(i, p.alpha * cn, n)).collect();
        let sum: f64 = d.iter().sum();
        assert!(sum.abs() < 1e-15);
        for a in 0..3 {
            let j: f64 = (0..Q).map(|i| d[i] * E[i][a] as f64).sum();
            assert!(j.abs() < 1e-15);
            for b in 0..3 {
                let pab: f64 = (0..Q).map(|i| d[i] * (E[i][a] * E[i][b]) as f64).sum();
                let want = 0.5 * p.alpha * cn * (n[a] * n[b] - if a == b { 1.0 } else { 0.0 });
                assert!((pab - want).abs() < 1e-15, "Π_{a}{b}: {pab} vs {want}");
            }
        }
        // In d'Humières' moments: m₁ gains −19α|C|, m₁₃ gains (α|C|/2) n_x n_y.
        let m = mrt_matrix();
        let m1: f64 = (0..Q).map(|i| m[1][i] * d[i]).sum();
        let m13: f64 = (0..Q).map(|i| m[13][i] * d[i]).sum();
        assert!((m1 + 19.0 * p.alpha * cn).abs() < 1e-14, "m1 {m1}");
        assert!((m13 - 0.5 * p.alpha * cn * n[0] * n[1]).abs() < 1e-15);
    }

    /// The closed-form equilibrium and forcing moments are the moments of the population-space
    /// terms of the single-node path.
    #[test]
    fn moment_sources_match_the_populations() {
        let m = mrt_matrix();
        let (drho, u, f) = (0.013, [0.021, -0.034, 0.017], [1e-3, -4e-4, 7e-4]);
        let r = 1.0 + drho;
        let j = [r * u[0], r * u[1], r * u[2]];
        let c = [0.3, -0.2, 0.5];
        let cn = (0.09f64 + 0.04 + 0.25).sqrt();
        let n = [c[0] / cn, c[1] / cn, c[2] / cn];
        let ac = 0.01 * cn;
        let (eq, src) = mrt_moments::sources(drho, j, u, n, ac, f);
        let uu = u[0] * u[0] + u[1] * u[1] + u[2] * u[2];
        let uf = u[0] * f[0] + u[1] * f[1] + u[2] * f[2];
        for k in 0..Q {
            let (mut e, mut s) = (0.0, 0.0);
            for i in 0..Q {
                let ei = [E[i][0] as f64, E[i][1] as f64, E[i][2] as f64];
                let eu = ei[0] * u[0] + ei[1] * u[1] + ei[2] * u[2];
                let ef = ei[0] * f[0] + ei[1] * f[1] + ei[2] * f[2];
                let pop = W[i] * (drho + r * (3.0 * eu + 4.5 * eu * eu - 1.5 * uu)) + interfacial_term(i, ac, n);
                e += m[k][i] * pop;
                s += m[k][i] * W[i] * (3.0 * ef + 9.0 * eu * ef - 3.0 * uf);
            }
            assert!((eq[k] - e).abs() < 1e-15, "equilibrium moment {k}: {} vs {e}", eq[k]);
            assert!((src[k] - s).abs() < 1e-15, "forcing moment {k}: {} vs {s}", src[k]);
        }
    }

    /// With no colour gradient the operator is the single-phase MRT.
    #[test]
    fn one_fluid_is_single_phase_mrt() {
        let p = ColorParams { tau_n: 0.8, tau_w: 0.8, force: [1e-4, -2e-5, 3e-5], ..Default::default() };
        let op = ColorCollision::<f64>::new(p);
        let mrt = Mrt::<f64>::new(0.8);
        let mut g = [0.0; Q];
        for (i, v) in g.iter_mut().enumerate() {
            *v = 1e-3 * ((i * 7 % 5) as f64 - 2.0) * W[i];
        }
        let mut h = g;
        let g0 = g;
        op.collide(&mut g, -1.0, [0.0; 3]);
        mrt.collide(&mut h, &p.force);
        for i in 0..Q {
            assert!((g[i] - h[i]).abs() < 1e-16, "population {i}");
        }
        // TRT likewise against the single-phase TRT with Λ = 3/16.
        let op = ColorCollision::<f64>::new(ColorParams { relaxation: Relaxation::Trt, ..p });
        let trt = crate::collision::Trt::<f64>::new(0.8, 3.0 / 16.0);
        let (mut g, mut h) = (g0, g0);
        op.collide(&mut g, -1.0, [0.0; 3]);
        trt.collide(&mut h, &p.force);
        for i in 0..Q {
            assert!((g[i] - h[i]).abs() < 1e-16, "TRT population {i}: {} vs {}", g[i], h[i]);
        }
    }

    /// The batch path gives what the one-node path gives, lane by lane, for both mixings.
    #[test]
    fn batch_equals_single_node() {
        for (mixing, relaxation) in [(ViscosityMixing::Harmonic, Relaxation::Mrt), (ViscosityMixing::Linear, Relaxation::Mrt), (ViscosityMixing::Harmonic, Relaxation::Trt)] {
            let p = ColorParams { alpha: 0.01, force: [1e-4, -2e-5, 3e-5], mixing, relaxation, ..ColorParams::default().with_viscosity_ratio(0.9, 0.3) };
            let op = ColorCollision::<f64>::new(p);
            let mut g: Batch<f64> = [[0.0; LANES]; Q];
            let mut phi = [0.0; LANES];
            let mut c = [[0.0; LANES]; 3];
            for l in 0..LANES {
                for i in 0..Q {
                    g[i][l] = 1e-3 * (((i * 7 + l * 3) % 11) as f64 - 5.0) * W[i];
                }
                phi[l] = -1.0 + 2.0 * l as f64 / 15.0;
                c[0][l] = if l % 4 == 0 { 0.0 } else { 0.1 * l as f64 };
                c[2][l] = if l % 4 == 0 { 0.0 } else { -0.05 };
            }
            let want = g;
            let (mut rho, mut u) = ([0.0; LANES], [[0.0; LANES]; 3]);
            let rn: [f64; LANES] = std::array::from_fn(|l| l as f64 / 15.0);
            let rw: [f64; LANES] = std::array::from_fn(|l| 1.0 - rn[l]);
            let (mut a, mut b) = ([[0.0; LANES]; 7], [[0.0; LANES]; 7]);
            op.collide_batch(&mut g, &phi, &c, &rn, &rw, &mut rho, &mut u, &mut a, &mut b);
            for l in 0..LANES {
                let mut one = [0.0; Q];
                for i in 0..Q {
                    one[i] = want[i][l];
                }
                let m = op.collide(&mut one, phi[l], [c[0][l], c[1][l], c[2][l]]);
                assert!((m.rho - rho[l]).abs() < 1e-15 && (m.u[0] - u[0][l]).abs() < 1e-15);
                for i in 0..Q {
                    assert!((g[i][l] - one[i]).abs() < 1e-14, "{mixing:?} lane {l} population {i}: {} vs {}", g[i][l], one[i]);
                }
                // The mass populations from the batch's own velocity, as the one-node path.
                let (x, y) = op.mass_populations(rn[l], rw[l], [u[0][l], u[1][l], u[2][l]], [c[0][l], c[1][l], c[2][l]]);
                for q in 0..7 {
                    assert!((x[q] - a[q][l]).abs() < 1e-16 && (y[q] - b[q][l]).abs() < 1e-16, "lane {l} mass population {q}");
                }
            }
        }
    }

    #[test]
    fn viscosity_mixing_rules() {
        let nu = |t: f64| (t - 0.5) / 3.0;
        let p = ColorParams { mixing: ViscosityMixing::Linear, ..ColorParams::default().with_viscosity_ratio(0.8, 0.25) };
        assert!((p.viscosity_ratio() - 0.25).abs() < 1e-12);
        assert!((p.tau(-1.0) - 0.8).abs() < 1e-15 && (p.tau(1.0) - p.tau_n).abs() < 1e-15);
        assert!((nu(p.tau(0.0)) - 0.5 * (nu(0.8) + nu(p.tau_n))).abs() < 1e-15);
        assert!((nu(p.tau(0.5)) - (0.25 * nu(0.8) + 0.75 * nu(p.tau_n))).abs() < 1e-15);
        let h = ColorParams { mixing: ViscosityMixing::Harmonic, ..p };
        assert!((h.tau(-1.0) - 0.8).abs() < 1e-14 && (h.tau(1.0) - p.tau_n).abs() < 1e-14);
        let (nn, nw) = (nu(p.tau_n), nu(0.8));
        assert!((1.0 / nu(h.tau(0.5)) - (0.75 / nn + 0.25 / nw)).abs() < 1e-9);
        // Out-of-range phase values (overshoots of the diffuse interface) are clamped.
        assert_eq!(h.tau(1.3), h.tau(1.0));
    }

    #[test]
    fn mass_populations_sum_to_density_and_carry_momentum() {
        let op = ColorCollision::<f64>::new(ColorParams::default());
        let u = [0.01, -0.02, 0.003];
        let (a, b) = op.mass_populations(0.7, 0.3, u, [0.0; 3]);
        assert!((a.iter().sum::<f64>() - 0.7).abs() < 1e-16 && (b.iter().sum::<f64>() - 0.3).abs() < 1e-16);
        for ax in 0..3 {
            let ja = a[2 * ax + 1] - a[2 * ax + 2];
            assert!((ja - 0.7 * u[ax]).abs() < 1e-15);
        }
        // Segregation moves non-wetting mass along n and wetting mass against it, equally.
        let (a, b) = op.mass_populations(0.5, 0.5, [0.0; 3], [0.0, 0.0, 2.0]);
        let (ja, jb) = (a[5] - a[6], b[5] - b[6]);
        assert!(ja > 0.0 && (ja + jb).abs() < 1e-16);
    }
}
