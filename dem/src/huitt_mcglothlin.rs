//! Huitt–McGlothlin embedment (Huitt & McGlothlin 1958; the seed's eqs 3.2 and 5.10): an
//! empirical law fitted to indentations of a rock by spheres,
//!
//! W_f = D [1 − B (P_e/(n D²))^m]^{1/2},
//!
//! with D the grain diameter, n the grains per unit face area, P_e the stress on the face, and B,
//! m of the rock. The bracket is (2a/D)² for a sphere cut by both faces at chord radius a, so
//! W_f is the width left between the faces when each grain sits in two pits of radius a; the
//! embedment per face is (D − W_f)/2.
//!
//! **Units.** P_e/(nD²) is the load per grain over D², a stress. The seed's tight-sandstone values
//! (B = 2.92·10⁻⁵, m = 0.555) hold with it **in pascals**: of the unit systems they could be in
//! (Pa, MPa, psi, kgf/mm², kgf/cm², lbf/ft²), Pa is the only one in which the mean pressure in the
//! pits, F/(πa²) = 4X^{1−m}/(πB), stays below the rock's Brinell hardness (the seed's
//! 35 kgf/mm² = 343 MPa): at 6 000 psi (X = 41 MPa) it is 107 MPa in Pa, 0.9 GPa in lbf/ft²
//! and 14 GPa (psi) or more in the others, which no rock carries. In Pa those values embed a 20/40 grain by 14 % of
//! its diameter per face at 6 000 psi; docs/conductivity.md tabulates the check.
//!
//! The law stops at B X^m = 1 (the grain buried to its equator): [`HuittMcGlothlin::limit`] is the
//! stress there, and [`HuittMcGlothlin::width_ratio`] is 0 beyond it rather than imaginary.

/// B and m of a rock, for X = P_e/(nD²) in Pa.
use crate::error::{fail, Result};
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct HuittMcGlothlin {
    pub b: f64,
    pub m: f64,
}

impl HuittMcGlothlin {
    /// The seed's tight sandstone.
    pub const TIGHT_SANDSTONE: HuittMcGlothlin = HuittMcGlothlin {
        b: 2.92e-5,
        m: 0.555,
    };

    pub fn validate(&self) -> Result<()> {
        if !(self.b > 0.0 && self.b.is_finite() && self.m > 0.0 && self.m.is_finite()) {
            fail!(Parameter, 
                "Huitt–McGlothlin B = {} and m = {} must be positive and finite",
                self.b, self.m
            );
        }
        Ok(())
    }

    /// The load per grain over D², X = P_e/(nD²), Pa: `stress` Pa on the face, `per_area` grains
    /// per m² touching it, diameter `d` m.
    pub fn load_per_grain_area(stress: f64, per_area: f64, d: f64) -> f64 {
        stress / (per_area * d * d)
    }

    /// W_f/D at X (Pa): 1 at X = 0, falling to 0 at [`Self::limit`], 0 beyond.
    pub fn width_ratio(&self, x: f64) -> f64 {
        (1.0 - self.b * x.max(0.0).powf(self.m)).max(0.0).sqrt()
    }

    /// Embedment per face, m, of grains of diameter `d` m at X (Pa): (D − W_f)/2.
    pub fn embedment(&self, x: f64, d: f64) -> f64 {
        0.5 * d * (1.0 - self.width_ratio(x))
    }

    /// X at which the law buries the grains, B^{−1/m}, Pa.
    pub fn limit(&self) -> f64 {
        self.b.powf(-1.0 / self.m)
    }

    /// Mean pressure in the pits, F/(πa²) = 4X^{1−m}/(πB), Pa: compare with the rock's hardness.
    pub fn pit_pressure(&self, x: f64) -> f64 {
        4.0 * x.powf(1.0 - self.m) / (std::f64::consts::PI * self.b)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    const PSI: f64 = 6_894.757_293_168;

    #[test]
    fn limits_and_monotonicity() {
        let hm = HuittMcGlothlin::TIGHT_SANDSTONE;
        assert_eq!(hm.width_ratio(0.0), 1.0);
        assert!((1.0 - hm.width_ratio(1.0)) < 1e-4);
        let mut last = 1.0;
        for k in 1..40 {
            let w = hm.width_ratio(k as f64 * 1000.0 * PSI);
            assert!(w.is_finite() && (0.0..=1.0).contains(&w) && w <= last);
            last = w;
        }
        // Real (zero) at and past the limit, 21 500 psi for the seed's rock.
        let lim = hm.limit();
        assert!(
            (lim / PSI - 21_500.0).abs() < 100.0,
            "limit {} psi",
            lim / PSI
        );
        assert!(
            hm.width_ratio(0.999 * lim) > 0.0
                && hm.width_ratio(lim * 1.0001) == 0.0
                && hm.width_ratio(10.0 * lim) == 0.0
        );
        assert_eq!(hm.embedment(10.0 * lim, 1e-3), 0.5e-3);
    }

    /// The unit system: in Pa the pits' mean pressure stays below 35 kgf/mm² (343 MPa) from 1 000 to
    /// 10 000 psi; read in psi the same B, m would need more than 5 GPa.
    #[test]
    fn pascals_keep_the_pit_pressure_below_the_brinell_hardness() {
        let hm = HuittMcGlothlin::TIGHT_SANDSTONE;
        let hardness = 35.0 * 9.806_65e6;
        for s in [1000.0, 6000.0, 10_000.0] {
            let pa = hm.pit_pressure(s * PSI);
            assert!(pa < hardness, "{s} psi: {pa:e} Pa");
            let in_psi = hm.pit_pressure(s) * PSI;
            assert!(in_psi > 5e9, "{s} psi read as psi: {in_psi:e} Pa");
        }
        // 20/40 (0.6 mm), square monolayer (nD² = 1) at 6 000 psi: 14 % of D per face.
        let x =
            HuittMcGlothlin::load_per_grain_area(6000.0 * PSI, 1.0 / (0.6e-3f64).powi(2), 0.6e-3);
        let e = hm.embedment(x, 0.6e-3) / 0.6e-3;
        assert!((e - 0.143).abs() < 0.005, "embedment {e} D");
    }
}
