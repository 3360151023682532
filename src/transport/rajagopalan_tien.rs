//! The empirical deposition rate of fines in a granular bed: Rajagopalan & Tien's (1976) single
//! collector efficiency in Happel's sphere-in-cell model, as the seed writes it (eq. 7.13):
//!
//! λ = (3(1−φ)/(2d_m)) [4A_s^{1/3}(U d_m/D)^{−2/3} + 0.56 A_s (A/(μ d_p² U))^{1/8} (d_p/d_m)^{15/8}
//!     + 2.4×10⁻³ A_s (v_s/U)^{1.2} (d_p/d_m)^{−0.4}]
//!
//! with A_s = (1 − γ⁵)/(1 − 1.5γ + 1.5γ⁵ − γ⁶), γ = (1 − φ)^{1/3}. The three terms are capture by
//! Brownian diffusion, by interception under London–van der Waals attraction (Hamaker constant
//! A), and by sedimentation. Note that Rajagopalan & Tien's own London number is 4A/(9πμd_p²U);
//! the seed's form, kept here, omits the 4/(9π) (its term is 1.12× theirs at the ⅛ power).

use super::fines_migration::{brownian_diffusivity, settling_speed, Fluid, Particle};
use serde::Serialize;

/// Happel's porosity factor A_s.
pub fn happel_as(porosity: f64) -> f64 {
    let g = (1.0 - porosity).cbrt();
    (1.0 - g.powi(5)) / (1.0 - 1.5 * g + 1.5 * g.powi(5) - g.powi(6))
}

/// The bed and flow the correlation needs (SI units).
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Bed {
    pub porosity: f64,
    /// Grain (collector) diameter d_m, m.
    pub grain_diameter_m: f64,
    /// Approach (superficial) velocity U, m/s.
    pub velocity_m_s: f64,
    /// Hamaker constant A, J (1e-20 to 1e-19 for clays on quartz in water).
    pub hamaker_j: f64,
    pub gravity_m_s2: f64,
}

/// The three capture terms of the single-collector efficiency and λ, 1/m.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Deposition {
    pub diffusion: f64,
    pub interception: f64,
    pub sedimentation: f64,
    pub efficiency: f64,
    pub lambda_per_m: f64,
}

pub fn deposition(bed: &Bed, p: &Particle, f: &Fluid) -> Deposition {
    let a_s = happel_as(bed.porosity);
    let (dm, u, dp) = (bed.grain_diameter_m, bed.velocity_m_s, p.diameter_m);
    let d = brownian_diffusivity(p, f);
    let vs = settling_speed(p, f, bed.gravity_m_s2);
    let diffusion = 4.0 * a_s.cbrt() * (u * dm / d).powf(-2.0 / 3.0);
    let interception = 0.56 * a_s * (bed.hamaker_j / (f.viscosity_pa_s * dp * dp * u)).powf(1.0 / 8.0) * (dp / dm).powf(15.0 / 8.0);
    let sedimentation = 2.4e-3 * a_s * (vs / u).max(0.0).powf(1.2) * (dp / dm).powf(-0.4);
    let efficiency = diffusion + interception + sedimentation;
    Deposition { diffusion, interception, sedimentation, efficiency, lambda_per_m: 1.5 * (1.0 - bed.porosity) / dm * efficiency }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Values worked independently (Python as a calculator, not this code) for φ 0.35, d_m
    /// 0.5 mm, U 1e-4 m/s, A 1e-20 J, water at 20 °C (μ 1.002e-3 Pa·s, ρ 998.2 kg/m³, 293.15
    /// K), 1 µm fines of 2 650 kg/m³.
    #[test]
    fn the_correlation_reproduces_hand_computed_values() {
        // γ = 0.65^{1/3} = 0.866239; A_s = (1 − 0.487741)/(1 − 1.5γ + 1.5·0.487741 − 0.4225)
        // = 0.512259/0.00975227.
        assert!((happel_as(0.35) / 52.5272 - 1.0).abs() < 1e-4, "{}", happel_as(0.35));
        let bed = Bed { porosity: 0.35, grain_diameter_m: 0.5e-3, velocity_m_s: 1e-4, hamaker_j: 1e-20, gravity_m_s2: 9.81 };
        let f = Fluid::default();
        let p = Particle { diameter_m: 1e-6, density_kg_m3: 2650.0 };
        let d = deposition(&bed, &p, &f);
        // D = 4.28582e-13 m²/s; Pe = U d_m/D = 1.166637e5; 4·A_s^{1/3}·Pe^{−2/3}.
        assert!((d.diffusion / 6.27428e-3 - 1.0).abs() < 1e-4, "{}", d.diffusion);
        // A/(μ d_p² U) = 9.98004e-2, its ⅛ power 0.749707; (d_p/d_m)^{15/8} = 8.69824e-6.
        assert!((d.interception / 1.91820e-4 - 1.0).abs() < 1e-4, "{}", d.interception);
        // v_s = 2·1651.8·9.81·(0.5e-6)²/(9·1.002e-3) = 8.98434e-7 m/s; (v_s/U)^{1.2} =
        // 3.50093e-3; (d_p/d_m)^{−0.4} = 12.0112.
        assert!((d.sedimentation / 5.30111e-3 - 1.0).abs() < 1e-4, "{}", d.sedimentation);
        // λ = 1.5·0.65/0.5e-3 · 1.176721e-2.
        assert!((d.lambda_per_m / 22.9461 - 1.0).abs() < 1e-4, "{}", d.lambda_per_m);
    }
}
