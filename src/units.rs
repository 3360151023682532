//! Physical quantities at rockvox's boundaries. Every length, pressure or permeability a user types
//! carries its unit (`5.345um`, `0.05mm`, `3000psi`, `2lb/ft2`); conversion to SI happens here and
//! nowhere else. Lattice-unit conversion for the simulators lives with them, built on these.

pub use rockvox_io::units::{parse_length, split_number, LengthUnit};

/// One darcy in m².
pub use rockvox_lbm::lattice_units::DARCY_M2;

use crate::error::{fail, Error, Result};

/// Parse a pressure with its unit (Pa, kPa, MPa, bar, atm, psi, lb/ft2), in pascal.
pub fn parse_pressure(s: &str) -> Result<f64> {
    let (v, u) = split_number(s)?;
    let f = match u.to_ascii_lowercase().as_str() {
        "pa" => 1.0,
        "kpa" => 1e3,
        "mpa" => 1e6,
        "bar" => 1e5,
        "atm" => 101_325.0,
        "psi" => 6_894.757_293_168,
        "lb/ft2" | "lb/ft²" | "psf" | "lbf/ft2" => 47.880_258_980_34,
        "" => fail!("pressure '{s}' has no unit: write e.g. {s}psi or {s}MPa"),
        o => fail!("unknown pressure unit '{o}' (Pa, kPa, MPa, bar, atm, psi, lb/ft2)"),
    };
    Ok(v * f)
}

/// Parse a length with its unit, in metres.
pub fn parse_length_m(s: &str) -> Result<f64> {
    let (v, u) = parse_length(s)?;
    u.metres().map(|m| v * m).ok_or_else(|| Error::Invalid(format!("'{s}' is in voxels, but a physical length is needed here")))
}

/// One millidarcy-foot (fracture conductivity) in m³.
pub const MD_FT_M3: f64 = DARCY_M2 * 1e-3 * 0.3048;
/// One darcy-metre, m³ (conductivity in SI-ish units: 1 md-ft = 3.048·10⁻⁴ D·m).
pub const DARCY_M_M3: f64 = DARCY_M2;

/// Permeability in m² to millidarcy.
pub fn m2_to_md(k: f64) -> f64 {
    k / DARCY_M2 * 1e3
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn pressures() {
        assert!((parse_pressure("3000psi").unwrap() - 2.068_427e7).abs() < 1e2);
        assert!((parse_pressure("2lb/ft2").unwrap() - 95.76).abs() < 0.01);
        assert!((parse_pressure("1.5MPa").unwrap() - 1.5e6).abs() < 1e-6);
        assert!(parse_pressure("3000").is_err());
        assert!((parse_length_m("0.05mm").unwrap() - 5e-5).abs() < 1e-18);
        assert!((m2_to_md(DARCY_M2) - 1000.0).abs() < 1e-9);
    }
}

/// Parse an interfacial tension with its unit (N/m, mN/m, dyn/cm), in N/m.
pub fn parse_tension(s: &str) -> Result<f64> {
    let (v, u) = split_number(s)?;
    let f = match u.to_ascii_lowercase().as_str() {
        "n/m" => 1.0,
        "mn/m" => 1e-3,
        "dyn/cm" | "dyne/cm" => 1e-3,
        "" => fail!("interfacial tension '{s}' has no unit: write e.g. {s}mN/m"),
        o => fail!("unknown tension unit '{o}' (N/m, mN/m, dyn/cm)"),
    };
    Ok(v * f)
}

/// Parse an angle with its unit (deg, rad), in radians.
pub fn parse_angle(s: &str) -> Result<f64> {
    let (v, u) = split_number(s)?;
    match u.to_ascii_lowercase().as_str() {
        "deg" | "°" => Ok(v.to_radians()),
        "rad" => Ok(v),
        "" => Err(Error::Invalid(format!("angle '{s}' has no unit: write e.g. {s}deg"))),
        o => Err(Error::Invalid(format!("unknown angle unit '{o}' (deg, rad)"))),
    }
}

/// Pascal to psi.
pub fn pa_to_psi(p: f64) -> f64 {
    p / 6_894.757_293_168
}

/// One pound (mass) per square foot in kg/m².
pub const LB_PER_FT2_KG_M2: f64 = 0.453_592_37 / (0.3048 * 0.3048);

/// Parse a proppant areal concentration (lb/ft2, kg/m2, g/cm2), in kg/m² of fracture face.
pub fn parse_concentration(s: &str) -> Result<f64> {
    let (v, u) = split_number(s)?;
    let f = match u.to_ascii_lowercase().replace('²', "2").as_str() {
        "lb/ft2" | "lbm/ft2" | "psf" => LB_PER_FT2_KG_M2,
        "kg/m2" => 1.0,
        "g/cm2" => 10.0,
        "" => fail!("concentration '{s}' has no unit: write e.g. {s}lb/ft2"),
        o => fail!("unknown concentration unit '{o}' (lb/ft2, kg/m2, g/cm2)"),
    };
    if !(v > 0.0) {
        fail!("concentration '{s}' must be positive");
    }
    Ok(v * f)
}

/// Parse an area `AxB` of lengths with units (`10mmx10mm`, `1cmx5mm`), in metres.
pub fn parse_area_m(s: &str) -> Result<[f64; 2]> {
    let parts: Vec<&str> = s.split(['x', '×']).filter(|p| !p.is_empty()).collect();
    if parts.len() != 2 {
        fail!("area '{s}' must be two lengths joined by x, e.g. 10mmx10mm");
    }
    let a = parse_length_m(parts[0])?;
    let b = parse_length_m(parts[1])?;
    if !(a > 0.0 && b > 0.0) {
        fail!("area '{s}' must have positive sides");
    }
    Ok([a, b])
}

#[cfg(test)]
mod concentration_tests {
    use super::*;
    #[test]
    fn concentrations_and_areas() {
        assert!((parse_concentration("1lb/ft2").unwrap() - 4.8824).abs() < 1e-4);
        assert!((parse_concentration("2 kg/m2").unwrap() - 2.0).abs() < 1e-12);
        assert!(parse_concentration("2").is_err());
        let a = parse_area_m("10mmx5mm").unwrap();
        assert!((a[0] - 0.01).abs() < 1e-15 && (a[1] - 0.005).abs() < 1e-15);
        assert!(parse_area_m("10mm").is_err());
    }
}

/// An axis by name: x, y or z → 0, 1, 2.
pub fn parse_axis(s: &str) -> Result<usize> {
    match s {
        "x" => Ok(0),
        "y" => Ok(1),
        "z" => Ok(2),
        o => Err(Error::Invalid(format!("axis '{o}' must be x, y or z"))),
    }
}
