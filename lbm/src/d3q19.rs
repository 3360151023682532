//! The D3Q19 stencil: the rest velocity, the 6 axis and the 12 face-diagonal directions, with
//! weights 1/3, 1/18, 1/36 and c_s² = 1/3 (so p = ρ/3).
//!
//! Directions come in opposite pairs (1,2), (3,4), …, (17,18), so `OPP[i]` is `i + 1` for odd `i`
//! and `i − 1` for even `i > 0`.

pub const Q: usize = 19;

/// Lattice velocities (x, y, z).
pub const E: [[i32; 3]; Q] = [
    [0, 0, 0],
    [1, 0, 0],
    [-1, 0, 0],
    [0, 1, 0],
    [0, -1, 0],
    [0, 0, 1],
    [0, 0, -1],
    [1, 1, 0],
    [-1, -1, 0],
    [1, -1, 0],
    [-1, 1, 0],
    [1, 0, 1],
    [-1, 0, -1],
    [1, 0, -1],
    [-1, 0, 1],
    [0, 1, 1],
    [0, -1, -1],
    [0, 1, -1],
    [0, -1, 1],
];

pub const W: [f64; Q] = [
    1.0 / 3.0,
    1.0 / 18.0,
    1.0 / 18.0,
    1.0 / 18.0,
    1.0 / 18.0,
    1.0 / 18.0,
    1.0 / 18.0,
    1.0 / 36.0,
    1.0 / 36.0,
    1.0 / 36.0,
    1.0 / 36.0,
    1.0 / 36.0,
    1.0 / 36.0,
    1.0 / 36.0,
    1.0 / 36.0,
    1.0 / 36.0,
    1.0 / 36.0,
    1.0 / 36.0,
    1.0 / 36.0,
];

pub const OPP: [usize; Q] = [0, 2, 1, 4, 3, 6, 5, 8, 7, 10, 9, 12, 11, 14, 13, 16, 15, 18, 17];

/// Speed of sound squared.
pub const CS2: f64 = 1.0 / 3.0;

/// Kinematic viscosity of a relaxation time: ν = c_s²(τ − ½) = (2τ − 1)/6.
pub fn viscosity(tau: f64) -> f64 {
    (2.0 * tau - 1.0) / 6.0
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn stencil_moments() {
        // Σw = 1, Σw e = 0, Σw e_a e_b = c_s² δ_ab, opposite pairs.
        let sw: f64 = W.iter().sum();
        assert!((sw - 1.0).abs() < 1e-15);
        for a in 0..3 {
            let m1: f64 = (0..Q).map(|i| W[i] * E[i][a] as f64).sum();
            assert!(m1.abs() < 1e-15);
            for b in 0..3 {
                let m2: f64 = (0..Q).map(|i| W[i] * (E[i][a] * E[i][b]) as f64).sum();
                assert!((m2 - if a == b { CS2 } else { 0.0 }).abs() < 1e-15);
            }
        }
        for i in 0..Q {
            assert_eq!(OPP[OPP[i]], i);
            for a in 0..3 {
                assert_eq!(E[OPP[i]][a], -E[i][a]);
            }
        }
    }
}
