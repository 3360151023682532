//! Stress carried by the grains, by the Love–Weber formula: σ_ij = (1/V) Σ_c f_i l_j over the
//! contacts c in a volume V, with f the contact force and l the branch vector. rockvox uses the
//! geomechanics sign: **compression positive**.
//!
//! Each grain gets its share M_p = −Σ_c (x_c − x_p) ⊗ f_c, summed over its contacts with forces
//! f_c on it at contact points x_c (mid-overlap between grains, on the plane for a wall); a pair's two shares add up to
//! f ⊗ l. A sub-volume's stress is (1/V) Σ M_p over the grains whose centres lie in it, so the
//! stress of any window (for REV and statistical REV) is a sum of per-grain tensors.

use crate::contact::V3;
use crate::system::System;
use nalgebra::Matrix3;

pub type Tensor = Matrix3<f64>;

/// Per-grain moment tensors M_p (N·m), compression positive.
pub fn grain_moments(sys: &System) -> Vec<Tensor> {
    let g = &sys.grains;
    let mut m = vec![Tensor::zeros(); g.len()];
    for (i, j, f_on_i) in sys.contacts() {
        let d = sys.domain.delta(&g.pos[i], &g.pos[j]);
        let dist = d.norm();
        let n = d / dist;
        let overlap = g.radius[i] + g.radius[j] - dist;
        let ci = n * (g.radius[i] - 0.5 * overlap);
        let cj = -n * (g.radius[j] - 0.5 * overlap);
        m[i] -= ci * f_on_i.transpose();
        m[j] -= cj * (-f_on_i).transpose();
    }
    for (i, w, f) in sys.wall_contacts() {
        let wall = &sys.walls[w];
        // The contact point is on the wall's surface (its plane, or the plane moved by the grain's
        // shift on an elastic face), so the stress between two flat walls is the wall force over
        // the area.
        let c: V3 = -wall.n() * (wall.gap(&g.pos[i]) + sys.wall_shift(i, w));
        m[i] -= c * f.transpose();
    }
    m
}

/// Stress in the box `lo`–`hi` (m) from the grains whose centres lie in it, Pa.
pub fn stress_in_box(sys: &System, moments: &[Tensor], lo: [f64; 3], hi: [f64; 3]) -> Tensor {
    let vol = (hi[0] - lo[0]) * (hi[1] - lo[1]) * (hi[2] - lo[2]);
    let mut s = Tensor::zeros();
    for (p, m) in sys.grains.pos.iter().zip(moments) {
        if (0..3).all(|a| p[a] >= lo[a] && p[a] < hi[a]) {
            s += m;
        }
    }
    s / vol
}

/// Stress of every grain over its own volume 4/3 π r³ (the per-particle field), Pa.
pub fn grain_stresses(sys: &System, moments: &[Tensor]) -> Vec<Tensor> {
    moments.iter().zip(&sys.grains.radius).map(|(m, r)| m / (4.0 / 3.0 * std::f64::consts::PI * r.powi(3))).collect()
}
