//! Landmarks of a conductivity–concentration curve at one stress: the partial-monolayer maximum
//! (the optimal concentration: grains sparse enough to leave open channels, dense enough to hold
//! the faces apart) and the trough that follows it, near a full monolayer, before multilayers
//! raise conductivity again.

use serde::Serialize;

/// One landmark: concentration and conductivity.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Landmark {
    /// Areal concentration, lb/ft².
    pub concentration: f64,
    /// md-ft.
    pub conductivity: f64,
    /// Whether it lies inside the sampled range (a landmark at an end of the sweep may lie beyond it).
    pub interior: bool,
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Landmarks {
    pub optimum: Option<Landmark>,
    pub trough: Option<Landmark>,
}

/// The landmarks of `(concentration, conductivity)` points (any order): the optimum is the largest
/// conductivity among concentrations below `full_monolayer` (lb/ft²); the trough the smallest
/// conductivity after the optimum and before the curve first rises again.
///
/// ```
/// use rockvox::conductivity::landmarks::landmarks;
/// let curve = [(0.02, 900.0), (0.05, 1500.0), (0.1, 1100.0), (0.2, 400.0), (0.5, 700.0), (2.0, 2600.0)];
/// let l = landmarks(&curve, 0.25);
/// assert_eq!(l.optimum.unwrap().concentration, 0.05);
/// assert_eq!(l.trough.unwrap().concentration, 0.2);
/// ```
pub fn landmarks(points: &[(f64, f64)], full_monolayer: f64) -> Landmarks {
    let mut p: Vec<(f64, f64)> = points
        .iter()
        .copied()
        .filter(|(c, k)| c.is_finite() && k.is_finite())
        .collect();
    p.sort_by(|a, b| a.0.total_cmp(&b.0));
    let n = p.len();
    let at = |i: usize| Landmark {
        concentration: p[i].0,
        conductivity: p[i].1,
        interior: i > 0 && i + 1 < n,
    };
    let partial: Vec<usize> = (0..n).filter(|&i| p[i].0 < full_monolayer).collect();
    let Some(&best) = partial.iter().max_by(|&&a, &&b| p[a].1.total_cmp(&p[b].1)) else {
        return Landmarks {
            optimum: None,
            trough: None,
        };
    };
    let mut low = best;
    for i in best + 1..n {
        if p[i].1 < p[low].1 {
            low = i;
        } else {
            break;
        }
    }
    Landmarks {
        optimum: Some(at(best)),
        trough: (low != best).then(|| at(low)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn monotone_curves_have_their_landmarks_at_the_ends() {
        let rising = [(0.1, 100.0), (0.5, 200.0), (1.0, 300.0)];
        let l = landmarks(&rising, 0.25);
        assert_eq!(
            l.optimum,
            Some(Landmark {
                concentration: 0.1,
                conductivity: 100.0,
                interior: false
            })
        );
        assert_eq!(l.trough, None);
        let none = landmarks(&[(0.5, 1.0), (1.0, 2.0)], 0.25);
        assert_eq!(
            none,
            Landmarks {
                optimum: None,
                trough: None
            }
        );
        // Unordered input, a trough at the last point: not interior.
        let l = landmarks(&[(0.2, 50.0), (0.05, 300.0), (0.1, 120.0)], 0.25);
        assert_eq!(l.optimum.unwrap().concentration, 0.05);
        assert!(!l.optimum.unwrap().interior);
        assert_eq!(
            l.trough.unwrap(),
            Landmark {
                concentration: 0.2,
                conductivity: 50.0,
                interior: false
            }
        );
    }
}
