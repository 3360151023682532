//! Length units of voxel sizes. Values are stored in the unit the user gave, and converted to metres
//! only where physics needs SI (the simulators do that in one place of their own).

use crate::error::ParseError;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// A length unit for voxel sizes and origins.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum LengthUnit {
    Nm,
    #[default]
    Um,
    Mm,
    Cm,
    M,
    /// No physical unit known: sizes are in voxels.
    Voxel,
}

impl LengthUnit {
    /// Metres per one of this unit (`None` for [`LengthUnit::Voxel`]).
    pub fn metres(self) -> Option<f64> {
        Some(match self {
            LengthUnit::Nm => 1e-9,
            LengthUnit::Um => 1e-6,
            LengthUnit::Mm => 1e-3,
            LengthUnit::Cm => 1e-2,
            LengthUnit::M => 1.0,
            LengthUnit::Voxel => return None,
        })
    }
    /// The spelling ImageJ writes in its `unit=` key.
    pub fn imagej_name(self) -> &'static str {
        match self {
            LengthUnit::Nm => "nm",
            LengthUnit::Um => "micron",
            LengthUnit::Mm => "mm",
            LengthUnit::Cm => "cm",
            LengthUnit::M => "m",
            LengthUnit::Voxel => "pixel",
        }
    }
    pub fn symbol(self) -> &'static str {
        match self {
            LengthUnit::Nm => "nm",
            LengthUnit::Um => "µm",
            LengthUnit::Mm => "mm",
            LengthUnit::Cm => "cm",
            LengthUnit::M => "m",
            LengthUnit::Voxel => "voxel",
        }
    }
    /// Convert `value` from this unit to `to`. Voxel units convert only to themselves.
    pub fn convert(self, value: f64, to: LengthUnit) -> Option<f64> {
        if self == to {
            return Some(value);
        }
        Some(value * self.metres()? / to.metres()?)
    }
}

impl fmt::Display for LengthUnit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.symbol())
    }
}

impl FromStr for LengthUnit {
    type Err = ParseError;
    fn from_str(s: &str) -> Result<Self, ParseError> {
        let t = s.trim();
        Ok(match t {
            "nm" | "nanometer" | "nanometre" => LengthUnit::Nm,
            "um" | "µm" | "μm" | "micron" | "microns" | "micrometer" | "micrometre" | "\\u00B5m" => {
                LengthUnit::Um
            }
            "mm" | "millimeter" | "millimetre" => LengthUnit::Mm,
            "cm" | "centimeter" | "centimetre" => LengthUnit::Cm,
            "m" | "meter" | "metre" => LengthUnit::M,
            "pixel" | "pixels" | "voxel" | "voxels" | "px" | "" => LengthUnit::Voxel,
            _ => return Err(ParseError(format!("unknown length unit '{t}' (use nm, um, mm, cm or m)"))),
        })
    }
}

/// Split a number from the unit written after it: `"3000psi"` → `(3000.0, "psi")`,
/// `"2e-6 m"` → `(2e-6, "m")`. The one scanner for every quantity with a unit (lengths here;
/// pressures, tensions, angles and concentrations in `rockvox::units`).
pub fn split_number(s: &str) -> Result<(f64, &str), ParseError> {
    let t = s.trim();
    let mut end = 0;
    for (i, c) in t.char_indices() {
        let prev_e = i > 0 && matches!(t.as_bytes()[i - 1], b'e' | b'E');
        if c.is_ascii_digit() || c == '.' || ((c == '-' || c == '+') && (i == 0 || prev_e)) {
            end = i + c.len_utf8();
        } else if (c == 'e' || c == 'E') && t[i + 1..].starts_with(|d: char| d.is_ascii_digit() || d == '-' || d == '+') {
            // An exponent, not the first letter of a unit.
            end = i + 1;
        } else {
            break;
        }
    }
    let v: f64 = t[..end].parse().map_err(|_| ParseError(format!("'{s}' does not start with a number")))?;
    Ok((v, t[end..].trim()))
}

/// Parse a length with a unit suffix, such as `5.345um`, `0.05mm` or `12 µm`.
/// A bare number is refused: lengths at a boundary always carry their unit.
pub fn parse_length(s: &str) -> Result<(f64, LengthUnit), ParseError> {
    let (value, unit) = split_number(s).map_err(|_| ParseError(format!("'{s}' is not a length: expected a number with a unit, e.g. 5.345um")))?;
    if unit.is_empty() {
        return Err(ParseError(format!("'{s}' has no unit: write it as e.g. {s}um or {s}mm")));
    }
    let unit: LengthUnit = unit.parse()?;
    if !(value.is_finite() && value > 0.0) {
        return Err(ParseError(format!("length '{s}' must be positive and finite")));
    }
    Ok((value, unit))
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn parses_suffixes() {
        assert_eq!(parse_length("5.345um").unwrap(), (5.345, LengthUnit::Um));
        assert_eq!(parse_length("0.05mm").unwrap(), (0.05, LengthUnit::Mm));
        assert_eq!(parse_length("12 µm").unwrap(), (12.0, LengthUnit::Um));
        assert_eq!(parse_length("2e-6m").unwrap(), (2e-6, LengthUnit::M));
        assert!(parse_length("5.3").is_err());
        assert!(parse_length("-1um").is_err());
        assert!(parse_length("3furlong").is_err());
        assert_eq!(split_number("3000psi").unwrap(), (3000.0, "psi"));
        assert_eq!(split_number("1.5E+3 kPa").unwrap(), (1500.0, "kPa"));
        assert!(split_number("psi").is_err());
        let mm = LengthUnit::Um.convert(5000.0, LengthUnit::Mm).unwrap();
        assert!((mm - 5.0).abs() < 1e-12);
    }
}
