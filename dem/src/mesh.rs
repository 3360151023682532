//! US standard sieve (mesh) openings, ASTM E11, in mm. A "20/40" proppant passes the 20 mesh and
//! stays on the 40 mesh: its diameters lie between the two openings.

use crate::error::{fail, Error, Result};

/// (mesh number, opening in mm).
pub const US_MESH_MM: &[(u32, f64)] = &[
    (6, 3.35),
    (8, 2.36),
    (10, 2.00),
    (12, 1.70),
    (14, 1.40),
    (16, 1.18),
    (18, 1.00),
    (20, 0.850),
    (25, 0.710),
    (30, 0.600),
    (35, 0.500),
    (40, 0.425),
    (45, 0.355),
    (50, 0.300),
    (60, 0.250),
    (70, 0.212),
    (80, 0.180),
    (100, 0.150),
    (120, 0.125),
    (140, 0.106),
    (200, 0.075),
];

/// The opening of a US mesh number, mm.
pub fn opening_mm(mesh: u32) -> Result<f64> {
    US_MESH_MM.iter().find(|(m, _)| *m == mesh).map(|(_, o)| *o).ok_or_else(|| {
        let list: Vec<String> = US_MESH_MM.iter().map(|(m, _)| m.to_string()).collect();
        Error::Parameter(format!("US mesh {mesh} is not a standard sieve (ASTM E11: {})", list.join(", ")))
    })
}

/// Diameter range (min, max) in mm of a coarse/fine mesh cut such as 20/40.
pub fn cut_mm(coarse: u32, fine: u32) -> Result<(f64, f64)> {
    let (a, b) = (opening_mm(coarse)?, opening_mm(fine)?);
    if b >= a {
        fail!(Parameter, "mesh cut {coarse}/{fine}: the first (coarse) number must be the smaller, as in 20/40");
    }
    Ok((b, a))
}
