//! Velocity sets as types, so that a lattice, a table or a model names the stencil it runs on.
//!
//! Both sets share one direction order: D3Q7's rest and six axis directions are D3Q19's first
//! seven (see [`crate::d3q19`]), so the neighbour table of a [`crate::sparse_lattice::SparseLattice`]
//! built for D3Q19 streams D3Q7 populations too: its rows 1–6 are the D3Q7 rows.

use crate::d3q19;

/// A DdQq velocity set: directions `E`, weights `W`, opposites `OPP` and the lattice speed of
/// sound squared c_s² = Σ w e_x².
pub trait Stencil: Copy + Send + Sync + 'static {
    const Q: usize;
    const E: &'static [[i32; 3]];
    const W: &'static [f64];
    const OPP: &'static [usize];
    const CS2: f64;
}

/// 19 velocities: rest, 6 axis, 12 face diagonals; weights 1/3, 1/18, 1/36; c_s² = 1/3. The set of
/// the momentum lattices (single-phase flow, the colour model's momentum).
#[derive(Clone, Copy, Debug)]
pub struct D3Q19;

impl Stencil for D3Q19 {
    const Q: usize = d3q19::Q;
    const E: &'static [[i32; 3]] = &d3q19::E;
    const W: &'static [f64] = &d3q19::W;
    const OPP: &'static [usize] = &d3q19::OPP;
    const CS2: f64 = d3q19::CS2;
}

/// 7 velocities: rest and the 6 axis directions, weights 1/3 and 1/9, so c_s² = 2/9. The set of
/// the colour model's mass (advection) lattices, one per fluid.
#[derive(Clone, Copy, Debug)]
pub struct D3Q7;

const D3Q7_E: [[i32; 3]; 7] = [[0, 0, 0], [1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]];
const D3Q7_W: [f64; 7] = [1.0 / 3.0, 1.0 / 9.0, 1.0 / 9.0, 1.0 / 9.0, 1.0 / 9.0, 1.0 / 9.0, 1.0 / 9.0];
const D3Q7_OPP: [usize; 7] = [0, 2, 1, 4, 3, 6, 5];

impl Stencil for D3Q7 {
    const Q: usize = 7;
    const E: &'static [[i32; 3]] = &D3Q7_E;
    const W: &'static [f64] = &D3Q7_W;
    const OPP: &'static [usize] = &D3Q7_OPP;
    const CS2: f64 = 2.0 / 9.0;
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check_moments<S: Stencil>() {
        assert_eq!(S::E.len(), S::Q);
        assert_eq!(S::W.len(), S::Q);
        let sw: f64 = S::W.iter().sum();
        assert!((sw - 1.0).abs() < 1e-15);
        for a in 0..3 {
            let m1: f64 = (0..S::Q).map(|i| S::W[i] * S::E[i][a] as f64).sum();
            assert!(m1.abs() < 1e-15);
            for b in 0..3 {
                let m2: f64 = (0..S::Q).map(|i| S::W[i] * (S::E[i][a] * S::E[i][b]) as f64).sum();
                assert!((m2 - if a == b { S::CS2 } else { 0.0 }).abs() < 1e-15, "c_s² of a {}-velocity set", S::Q);
            }
        }
        for i in 0..S::Q {
            assert_eq!(S::OPP[S::OPP[i]], i);
            for a in 0..3 {
                assert_eq!(S::E[S::OPP[i]][a], -S::E[i][a]);
            }
        }
    }

    #[test]
    fn both_sets_have_their_moments() {
        check_moments::<D3Q19>();
        check_moments::<D3Q7>();
    }

    /// The property the shared neighbour table rests on.
    #[test]
    fn d3q7_is_the_head_of_d3q19() {
        for i in 0..D3Q7::Q {
            assert_eq!(D3Q7::E[i], D3Q19::E[i]);
            assert_eq!(D3Q7::OPP[i], D3Q19::OPP[i]);
        }
    }
}
