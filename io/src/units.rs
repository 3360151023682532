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

/// Parse a length with a unit suffix, such as `5.345um`, `0.05mm` or `12 µm`.
/// A bare number is refused: lengths at a boundary always carry their unit.
pub fn parse_length(s: &str) -> Result<(f64, LengthUnit), ParseError> {
    let t = s.trim();
    let split = t
        .find(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-' || c == '+' || c == 'e' || c == 'E'))
        .unwrap_or(t.len());
    // 'e' may start a unit only if no digit follows; numbers like 1e-6m are handled by the scan above.
    let (num, unit) = t.split_at(split);
    let value: f64 = num
        .parse()
        .map_err(|_| ParseError(format!("'{s}' is not a length: expected a number with a unit, e.g. 5.345um")))?;
    if unit.trim().is_empty() {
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
        let mm = LengthUnit::Um.convert(5000.0, LengthUnit::Mm).unwrap();
        assert!((mm - 5.0).abs() < 1e-12);
    }
}
