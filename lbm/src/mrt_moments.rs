//! d'Humières' D3Q19 moments (the rows of [`crate::collision::mrt_matrix`]: ρ, e, ε, j_x, q_x,
//! j_y, q_y, j_z, q_z, 3p_xx, 3π_xx, p_ww, π_ww, p_xy, p_yz, p_xz, m_x, m_y, m_z), transformed by
//! sums and differences over opposite pairs instead of a 19 × 19 product.
//!
//! Even moments (ρ, e, ε and the stresses) see only the pair sums g_i + g_ī and odd ones (the
//! momentum, heat fluxes and m_x–m_z) only the differences g_i − g_ī, so a forward transform is 18
//! pair operations and ~60 more; the inverse is M⁻¹ = Mᵀ D⁻¹ (the rows are orthogonal, D their
//! squared norms [`NORM`]) written out the same way. The test `matches_the_matrix` holds both to
//! the matrix.

use crate::collision::Real;
use crate::d3q19::Q;

/// Squared norms of M's rows.
pub const NORM: [f64; Q] = [19.0, 2394.0, 252.0, 10.0, 40.0, 10.0, 40.0, 10.0, 40.0, 36.0, 72.0, 12.0, 24.0, 4.0, 4.0, 4.0, 8.0, 8.0, 8.0];

/// m = M g for one node's populations (any offset: zero-centred g gives m₀ = ρ − 1).
#[inline(always)]
pub fn forward<T: Real>(g: &[T; Q]) -> [T; Q] {
    let p = |i: usize| (g[i] + g[i + 1], g[i] - g[i + 1]);
    let ((sx, dx), (sy, dy), (sz, dz)) = (p(1), p(3), p(5));
    let ((s7, d7), (s9, d9)) = (p(7), p(9));
    let ((s11, d11), (s13, d13)) = (p(11), p(13));
    let ((s15, d15), (s17, d17)) = (p(15), p(17));
    let faces = sx + sy + sz;
    let (exy, exz, eyz) = (s7 + s9, s11 + s13, s15 + s17);
    let edges = exy + exz + eyz;
    let jx = dx + d7 + d9 + d11 + d13;
    let jy = dy + d7 - d9 + d15 + d17;
    let jz = dz + d11 - d13 + d15 - d17;
    let (c5, c2, c4, c8, c11, c12, c30) = (T::c(5.0), T::c(2.0), T::c(4.0), T::c(8.0), T::c(11.0), T::c(12.0), T::c(30.0));
    let axx = c2.mul_add(sx, -(sy + sz));
    let exx = (-c2).mul_add(eyz, exy + exz);
    let aww = sy - sz;
    let eww = exy - exz;
    [
        g[0] + faces + edges,
        c8.mul_add(edges, (-c11).mul_add(faces, -c30 * g[0])),
        (-c4).mul_add(faces, c12.mul_add(g[0], edges)),
        jx,
        (-c5).mul_add(dx, jx),
        jy,
        (-c5).mul_add(dy, jy),
        jz,
        (-c5).mul_add(dz, jz),
        axx + exx,
        (-c2).mul_add(axx, exx),
        aww + eww,
        (-c2).mul_add(aww, eww),
        s7 - s9,
        s15 - s17,
        s11 - s13,
        d7 + d9 - d11 - d13,
        d15 + d17 - d7 + d9,
        d11 - d13 - d15 + d17,
    ]
}

/// g = Mᵀ c: with c_k = δm_k / [`NORM`]`[k]` this is the population change M⁻¹ δm.
#[inline(always)]
pub fn transpose<T: Real>(c: &[T; Q]) -> [T; Q] {
    let (c2, c4, c8, c11, c12, c30) = (T::c(2.0), T::c(4.0), T::c(8.0), T::c(11.0), T::c(12.0), T::c(30.0));
    let face = (-c4).mul_add(c[2], (-c11).mul_add(c[1], c[0]));
    let edge = c8.mul_add(c[1], c[0] + c[2]);
    // Faces ±x, ±y, ±z: the even part, then ± the odd part.
    let fx = (-c4).mul_add(c[10], c2.mul_add(c[9], face));
    let yz = c2.mul_add(c[10], face - c[9]);
    let w = (-c2).mul_add(c[12], c[11]);
    let (fy, fz) = (yz + w, yz - w);
    let (ox, oy, oz) = ((-c4).mul_add(c[4], c[3]), (-c4).mul_add(c[6], c[5]), (-c4).mul_add(c[8], c[7]));
    // Edges: the plane's even part, its shear stress, and the two odd axis parts.
    let (s910, s1112) = (c[9] + c[10], c[11] + c[12]);
    let exy = edge + s910 + s1112;
    let exz = edge + s910 - s1112;
    let eyz = (-c2).mul_add(s910, edge);
    let (xa, ya) = (c[3] + c[4] + c[16], c[5] + c[6] - c[17]);
    let (xb, zb) = (c[3] + c[4] - c[16], c[7] + c[8] + c[18]);
    let (yc, zc) = (c[5] + c[6] + c[17], c[7] + c[8] - c[18]);
    let (pxy, pxz, pyz) = (exy + c[13], exz + c[15], eyz + c[14]);
    let (mxy, mxz, myz) = (exy - c[13], exz - c[15], eyz - c[14]);
    [
        c12.mul_add(c[2], (-c30).mul_add(c[1], c[0])),
        fx + ox,
        fx - ox,
        fy + oy,
        fy - oy,
        fz + oz,
        fz - oz,
        pxy + xa + ya,
        pxy - xa - ya,
        mxy + xa - ya,
        mxy - xa + ya,
        pxz + xb + zb,
        pxz - xb - zb,
        mxz + xb - zb,
        mxz - xb + zb,
        pyz + yc + zc,
        pyz - yc - zc,
        myz + yc - zc,
        myz - yc + zc,
    ]
}

/// Which moments are odd in the velocities (j, q and m_x–m_z): TRT relaxes them at 1/τ⁻ and
/// every other at 1/τ.
pub const ODD: [bool; Q] = [false, false, false, true, true, true, true, true, true, false, false, false, false, false, false, false, true, true, true];

/// A node's moments m = M g of zero-centred populations `g`, with ρ = 1 + m₀, the half-force
/// momentum j = ρu + F/2 and the velocity u = j/ρ.
///
/// ρ − 1 = m₀ is summed from the zero-centred populations directly, never as (1 + Σg) − 1: in f32
/// the latter rounds it to 6·10⁻⁸, which is the size of the density signal of a creeping flow at
/// small τ (the force scales with ν²). That rounding relaxed the symmetric part towards a wrong
/// equilibrium, leaked mass at 10⁻⁶ and biased k by 2 % (c = 0.125 sphere array, r = 16, τ 0.7).
#[inline(always)]
pub fn hydrodynamics<T: Real>(g: &[T; Q], f: [T; 3]) -> ([T; Q], T, [T; 3], [T; 3]) {
    let half = T::c(0.5);
    let m = forward(g);
    let r = T::one() + m[0];
    let j = [m[3] + half * f[0], m[5] + half * f[1], m[7] + half * f[2]];
    let inv = T::one() / r;
    (m, r, j, [j[0] * inv, j[1] * inv, j[2] * inv])
}

/// 1/[`NORM`] in the population type, for [`relax`]. Form it once, outside a loop over nodes:
/// formed inside the lane loop of a batch, its divisions stayed there and cost the colour step
/// 2.5× (measured).
#[inline(always)]
pub fn inverse_norms<T: Real>() -> [T; Q] {
    NORM.map(|v| T::c(1.0 / v))
}

/// The population change of a collision in moment space: each moment relaxed at `rates[k]`
/// towards `eq[k]` and given its forcing term `src[k]` weighted by `fs[k]` (1 − s_k/2 for Guo
/// forcing), transformed back by M⁻¹ = Mᵀ D⁻¹ (`inv_norm` from [`inverse_norms`]).
#[inline(always)]
pub fn relax<T: Real>(m: &[T; Q], eq: &[T; Q], src: &[T; Q], rates: &[T; Q], fs: &[T; Q], inv_norm: &[T; Q]) -> [T; Q] {
    let mut dc = [T::zero(); Q];
    for k in 0..Q {
        dc[k] = (-rates[k]).mul_add(m[k] - eq[k], fs[k] * src[k]) * inv_norm[k];
    }
    transpose(&dc)
}

/// The equilibrium moments (zero-centred: ρ − 1 in place of ρ) and the Guo forcing term's
/// moments in d'Humières' basis, for δρ = ρ − 1, j = ρu, u, the interface's unit normal n, α|C|
/// and the force F: the moments of the colour model's population-space equilibrium and forcing
/// (test `moment_sources_match_the_populations` in `color_gradient.rs`). With n = 0 and α|C| = 0
/// they are the single-phase MRT's.
#[inline(always)]
pub fn sources<T: Real>(drho: T, j: [T; 3], u: [T; 3], n: [T; 3], ac: T, f: [T; 3]) -> ([T; Q], [T; Q]) {
    let (half, two, c3, c55, c11, c19, c38, c23) = (T::c(0.5), T::c(2.0), T::c(3.0), T::c(5.5), T::c(11.0), T::c(19.0), T::c(38.0), T::c(2.0 / 3.0));
    let z = T::zero();
    let ruu = j[0] * u[0] + j[1] * u[1] + j[2] * u[2];
    let h = half * ac;
    let p_xx = two * j[0] * u[0] - j[1] * u[1] - j[2] * u[2] + h * (two * n[0] * n[0] - n[1] * n[1] - n[2] * n[2]);
    let p_ww = j[1] * u[1] - j[2] * u[2] + h * (n[1] * n[1] - n[2] * n[2]);
    let eq = [
        drho,
        -c11 * drho + c19 * (ruu - ac),
        c3 * drho - c55 * (ruu - ac),
        j[0],
        -c23 * j[0],
        j[1],
        -c23 * j[1],
        j[2],
        -c23 * j[2],
        p_xx,
        -half * p_xx,
        p_ww,
        -half * p_ww,
        j[0] * u[1] + h * n[0] * n[1],
        j[1] * u[2] + h * n[1] * n[2],
        j[0] * u[2] + h * n[0] * n[2],
        z,
        z,
        z,
    ];
    let uf = u[0] * f[0] + u[1] * f[1] + u[2] * f[2];
    let (fx, fy, fz) = (u[0] * f[0], u[1] * f[1], u[2] * f[2]);
    let f_xx = two * (two * fx - fy - fz);
    let f_ww = two * (fy - fz);
    let src = [
        z,
        c38 * uf,
        -c11 * uf,
        f[0],
        -c23 * f[0],
        f[1],
        -c23 * f[1],
        f[2],
        -c23 * f[2],
        f_xx,
        -half * f_xx,
        f_ww,
        -half * f_ww,
        u[0] * f[1] + u[1] * f[0],
        u[1] * f[2] + u[2] * f[1],
        u[0] * f[2] + u[2] * f[0],
        z,
        z,
        z,
    ];
    (eq, src)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::collision::mrt_matrix;

    #[test]
    fn matches_the_matrix() {
        let m = mrt_matrix();
        for k in 0..Q {
            let norm: f64 = m[k].iter().map(|v| v * v).sum();
            assert_eq!(norm, NORM[k], "row {k}");
        }
        let g: [f64; Q] = std::array::from_fn(|i| ((i * 7 + 3) % 11) as f64 - 5.0 + 0.1 * i as f64);
        let got = forward(&g);
        for k in 0..Q {
            let want: f64 = (0..Q).map(|i| m[k][i] * g[i]).sum();
            assert!((got[k] - want).abs() < 1e-12, "moment {k}: {} vs {want}", got[k]);
        }
        let got = transpose(&g);
        for i in 0..Q {
            let want: f64 = (0..Q).map(|k| m[k][i] * g[k]).sum();
            assert!((got[i] - want).abs() < 1e-12, "population {i}: {} vs {want}", got[i]);
        }
    }
}
