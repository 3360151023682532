//! An elastic half-space under contact loads: the surface of a fracture face that grains press into.
//!
//! Each grain–face contact is a Hertz contact (radius a = (3FR/(4E*))^{1/3}, pressure
//! p(r) = p₀√(1 − r²/a²), p₀ = 3F/(2πa²)). The face's normal surface displacement is the
//! superposition of every contact's half-space solution (Boussinesq's, integrated over the Hertz
//! pressure; Johnson, *Contact Mechanics*, 1985, eq. 3.41):
//!
//! - r ≤ a: u(r) = (1 − ν²)/E · πp₀/(4a) · (2a² − r²)
//! - r > a: u(r) = (1 − ν²)/E · p₀/(2a) · [(2a² − r²) asin(a/r) + a√(r² − a²)]
//!
//! which tends to Boussinesq's point load, (1 − ν²)F/(πEr), far from the contact. So neighbouring
//! grains interact through the face: each one's pit is deepened by the others' loads.
//!
//! A face of a periodic pack carries a mean pressure over an unbounded plane, whose displacement is
//! unbounded (the far-field closure of the formation, which the fracture does not see). The
//! surface is therefore reported relative to its mean: pits under the grains (u > 0, into the rock)
//! and a rise between them, zero on average. Embedment is the depth of the pits, u at the contact
//! centres; the mean plane, and so the fracture width, stays where the grains hold the face.
//!
//! **Two-way coupling.** A grain's own pit is its Hertz contact with the rock (E*, the DEM's wall
//! contact). The other grains' loads depress the face under it too: [`neighbour_shifts`] gives,
//! per grain, that depression relative to the mean surface, and the DEM moves the grain's contact
//! plane by it ([`crate::compaction`] iterates it to a fixed point with the contact forces), so
//! neighbouring grains interact through the face in the DEM as they do in the surface.

use crate::material::Material;

/// The rock of a fracture face, as an isotropic elastic half-space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HalfSpace {
    /// Young's modulus, Pa.
    pub youngs_modulus: f64,
    pub poisson_ratio: f64,
}

impl HalfSpace {
    pub fn of(m: &Material) -> HalfSpace {
        HalfSpace {
            youngs_modulus: m.youngs_modulus,
            poisson_ratio: m.poisson_ratio,
        }
    }
    /// (1 − ν²)/E, m²/N: the half-space's surface compliance factor.
    pub fn compliance(&self) -> f64 {
        (1.0 - self.poisson_ratio * self.poisson_ratio) / self.youngs_modulus
    }
    /// Boussinesq: normal surface displacement at distance `r` (m) from a point load `f` (N).
    pub fn point_load(&self, f: f64, r: f64) -> f64 {
        self.compliance() * f / (std::f64::consts::PI * r)
    }
    /// Normal surface displacement at distance `r` from the centre of a Hertz contact of load `f`
    /// and contact radius `a` (Johnson eq. 3.41), m, positive into the solid.
    pub fn hertz(&self, f: f64, a: f64, r: f64) -> f64 {
        let p0 = 3.0 * f / (2.0 * std::f64::consts::PI * a * a);
        let c = self.compliance();
        if r <= a {
            c * std::f64::consts::PI * p0 / (4.0 * a) * (2.0 * a * a - r * r)
        } else {
            c * p0 / (2.0 * a)
                * ((2.0 * a * a - r * r) * (a / r).asin() + a * (r * r - a * a).sqrt())
        }
    }
}

/// Hertz contact radius of a sphere of radius `r` (m) pressed with `f` (N) on a face, for the
/// contact modulus `e_star` (Pa).
pub fn contact_radius(f: f64, r: f64, e_star: f64) -> f64 {
    (3.0 * f * r / (4.0 * e_star)).cbrt()
}

/// One contact load on a face: where (m, in the face's x-y frame), how hard (N) and over what
/// radius (m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Load {
    pub at: [f64; 2],
    pub force: f64,
    pub radius: f64,
}

/// A face's displacement sampled on a grid of `n[0] × n[1]` points at the cell centres
/// ((i + ½)·size/n), row-major in y then x, m, positive into the rock.
#[derive(Clone, Debug, PartialEq)]
pub struct Surface {
    pub n: [usize; 2],
    pub size: [f64; 2],
    pub u: Vec<f64>,
    /// Per load: the displacement at its centre (the pit depth, relative to the mean surface when
    /// periodic).
    pub pits: Vec<f64>,
    /// Per load: the part of its pit depth due to the other loads (before the mean is removed).
    pub interaction: Vec<f64>,
}

impl Surface {
    pub fn at(&self, i: usize, j: usize) -> f64 {
        self.u[j * self.n[0] + i]
    }
    /// Mean pit depth (embedment), m; 0 without loads.
    pub fn mean_pit(&self) -> f64 {
        if self.pits.is_empty() {
            0.0
        } else {
            self.pits.iter().sum::<f64>() / self.pits.len() as f64
        }
    }
    pub fn max(&self) -> f64 {
        self.u.iter().copied().fold(0.0, f64::max)
    }
}

/// The displacement of `rock` under `loads` on an `n`-point grid over `size` (m).
///
/// `periodic`: the face repeats with period `size` (a laterally periodic pack). Each point then
/// sums the nearest image of every load within half the shorter period, and the mean over the grid
/// is removed (see the module text). Not periodic: a bounded patch of load on an unbounded face,
/// every load summed, nothing removed.
///
/// Cost: one evaluation per grid point and load in range, O(points × loads).
///
/// ```
/// use rockvox_dem::half_space::{surface, HalfSpace, Load};
/// let rock = HalfSpace { youngs_modulus: 19.3e9, poisson_ratio: 0.25 };
/// let one = [Load { at: [0.5e-3, 0.5e-3], force: 10.0, radius: 50e-6 }];
/// let s = surface(&rock, &one, [1e-3, 1e-3], [100, 100], false);
/// // The pit under a Hertz contact is πp₀a(1 − ν²)/(2E) deep, p₀ = 3F/(2πa²).
/// let depth = 3.0 * 10.0 / (4.0 * 50e-6) * rock.compliance();
/// assert!((s.pits[0] / depth - 1.0).abs() < 1e-12);
/// ```
pub fn surface(
    rock: &HalfSpace,
    loads: &[Load],
    size: [f64; 2],
    n: [usize; 2],
    periodic: bool,
) -> Surface {
    let field = |p: [f64; 2], skip: Option<usize>| field(rock, loads, size, periodic, p, skip);
    let h = [size[0] / n[0] as f64, size[1] / n[1] as f64];
    let mut u: Vec<f64> = (0..n[0] * n[1])
        .map(|k| {
            field(
                [
                    (k % n[0]) as f64 * h[0] + 0.5 * h[0],
                    (k / n[0]) as f64 * h[1] + 0.5 * h[1],
                ],
                None,
            )
        })
        .collect();
    let interaction: Vec<f64> = (0..loads.len())
        .map(|k| field(loads[k].at, Some(k)))
        .collect();
    let mut pits: Vec<f64> = loads
        .iter()
        .zip(&interaction)
        .map(|(l, i)| rock.hertz(l.force, l.radius, 0.0) + i)
        .collect();
    if periodic && !u.is_empty() {
        let mean = u.iter().sum::<f64>() / u.len() as f64;
        u.iter_mut().for_each(|v| *v -= mean);
        pits.iter_mut().for_each(|v| *v -= mean);
    }
    Surface {
        n,
        size,
        u,
        pits,
        interaction,
    }
}

/// Displacement at `p` from every load but `skip`: periodic, the nearest image of each load
/// within half the shorter period; otherwise every load.
fn field(rock: &HalfSpace, loads: &[Load], size: [f64; 2], periodic: bool, p: [f64; 2], skip: Option<usize>) -> f64 {
    let cutoff = 0.5 * size[0].min(size[1]);
    loads
        .iter()
        .enumerate()
        .filter(|(k, _)| Some(*k) != skip)
        .filter_map(|(_, l)| {
            let mut d = [p[0] - l.at[0], p[1] - l.at[1]];
            if periodic {
                for a in 0..2 {
                    d[a] -= (d[a] / size[a]).round() * size[a];
                }
            }
            let r = (d[0] * d[0] + d[1] * d[1]).sqrt();
            (!periodic || r <= cutoff).then(|| rock.hertz(l.force, l.radius, r))
        })
        .sum()
}

/// ∫∫ 1/r dA over the rectangle [0, a] × [0, b] seen from its corner.
fn corner_integral(a: f64, b: f64) -> f64 {
    if a <= 0.0 || b <= 0.0 {
        return 0.0;
    }
    a * (b / a).asinh() + b * (a / b).asinh()
}

/// The mean over the face of the displacement [`surface`] sums, m: periodic, each load's
/// disc of half the shorter period (2 c F R / A, exact for a point load; a Hertz load's
/// pressure spread changes it by O(a²/R²)); otherwise each load's point-load integral over the
/// face rectangle (exact for a point load).
pub fn mean_displacement(rock: &HalfSpace, loads: &[Load], size: [f64; 2], periodic: bool) -> f64 {
    let area = size[0] * size[1];
    let c = rock.compliance();
    let r = 0.5 * size[0].min(size[1]);
    loads
        .iter()
        .map(|l| {
            if periodic {
                2.0 * c * l.force * r / area
            } else {
                let [x, y] = [l.at[0].clamp(0.0, size[0]), l.at[1].clamp(0.0, size[1])];
                let sum = corner_integral(x, y) + corner_integral(size[0] - x, y) + corner_integral(x, size[1] - y) + corner_integral(size[0] - x, size[1] - y);
                c * l.force * sum / (std::f64::consts::PI * area)
            }
        })
        .sum()
}

/// Per point of `at` (m, in the face's frame), how far the face under it is depressed by the
/// loads other than `own[k]` (the load at that point, if any), less the face's mean
/// displacement: where a grain's own Hertz contact meets the face, relative to the mean plane
/// the DEM's wall stands for. Positive: the face lies deeper (into the rock) than its plane.
/// The same superposition as [`surface`], so a grain moved by it sits in the pit the surface
/// shows.
///
/// ```
/// use rockvox_dem::half_space::{neighbour_shifts, HalfSpace, Load};
/// let rock = HalfSpace { youngs_modulus: 19.3e9, poisson_ratio: 0.25 };
/// // Two equal loads 0.6 mm apart on a large walled face: each sinks the other's contact by
/// // Boussinesq's (1 − ν²)F/(πEr) (a Hertz load acts as a point load this far away).
/// let l = |x: f64| Load { at: [x, 50e-3], force: 2.0, radius: 20e-6 };
/// let loads = [l(49.7e-3), l(50.3e-3)];
/// let s = neighbour_shifts(&rock, &loads, &[loads[0].at, loads[1].at], &[Some(0), Some(1)], [100e-3; 2], false);
/// let boussinesq = rock.point_load(2.0, 0.6e-3);
/// let mean = rockvox_dem::half_space::mean_displacement(&rock, &loads, [100e-3; 2], false);
/// assert!(((s[0] + mean) / boussinesq - 1.0).abs() < 1e-3 && (s[0] - s[1]).abs() < 1e-15);
/// ```
pub fn neighbour_shifts(rock: &HalfSpace, loads: &[Load], at: &[[f64; 2]], own: &[Option<usize>], size: [f64; 2], periodic: bool) -> Vec<f64> {
    let mean = mean_displacement(rock, loads, size, periodic);
    at.iter().zip(own).map(|(&p, &k)| field(rock, loads, size, periodic, p, k) - mean).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    const ROCK: HalfSpace = HalfSpace {
        youngs_modulus: 19.3e9,
        poisson_ratio: 0.25,
    };

    /// Johnson's closed form against a direct quadrature of Boussinesq's kernel over the Hertz
    /// pressure (polar, about the field point, so that its 1/r singularity is integrable).
    #[test]
    fn hertz_displacement_is_the_integral_of_boussinesq_over_the_pressure() {
        let (f, a) = (12.0, 60e-6);
        let p0 = 3.0 * f / (2.0 * std::f64::consts::PI * a * a);
        for &r in &[0.0, 0.3 * a, 0.9 * a, 1.5 * a, 4.0 * a] {
            // u(P) = c/π ∫∫ p(Q)/|PQ| dA = c/π ∫dθ ∫ p(s, θ) ds about P.
            let (nt, ns) = (2000, 4000);
            let mut sum = 0.0;
            for it in 0..nt {
                let th = (it as f64 + 0.5) / nt as f64 * 2.0 * std::f64::consts::PI;
                // Distance from P = (r, 0) along θ to the circle of radius a: s² + 2rs cosθ + r² = a².
                let b = r * th.cos();
                let disc = b * b - (r * r - a * a);
                if disc <= 0.0 {
                    continue;
                }
                let (s0, s1) = ((-b - disc.sqrt()).max(0.0), -b + disc.sqrt());
                if s1 <= 0.0 {
                    continue;
                }
                let ds = (s1 - s0) / ns as f64;
                for is in 0..ns {
                    let s = s0 + (is as f64 + 0.5) * ds;
                    let (x, y) = (r + s * th.cos(), s * th.sin());
                    let q = 1.0 - (x * x + y * y) / (a * a);
                    sum += p0 * q.max(0.0).sqrt() * ds;
                }
            }
            let numeric =
                ROCK.compliance() / std::f64::consts::PI * sum * 2.0 * std::f64::consts::PI
                    / nt as f64;
            let closed = ROCK.hertz(f, a, r);
            assert!(
                (numeric / closed - 1.0).abs() < 2e-3,
                "r/a {}: quadrature {numeric:e} vs {closed:e}",
                r / a
            );
        }
        // Far away it is the point load.
        assert!((ROCK.hertz(f, a, 50.0 * a) / ROCK.point_load(f, 50.0 * a) - 1.0).abs() < 1e-4);
    }

    /// A uniform pressure p over a disc of radius A settles the centre of an unbounded half-space by
    /// 2(1 − ν²)pA/E (Johnson eq. 3.22). The disc is loaded by a square array of small contacts, so
    /// this checks the superposition, not the single-contact formula.
    #[test]
    fn a_disc_of_contacts_settles_like_a_uniform_load() {
        let (p, big_a, pitch): (f64, f64, f64) = (20e6, 2e-3, 0.05e-3);
        let m = (big_a / pitch).ceil() as i64;
        let mut loads = Vec::new();
        for i in -m..=m {
            for j in -m..=m {
                let (x, y) = ((i as f64 + 0.5) * pitch, (j as f64 + 0.5) * pitch);
                if x * x + y * y <= big_a * big_a {
                    loads.push(Load {
                        at: [5e-3 + x, 5e-3 + y],
                        force: p * pitch * pitch,
                        radius: 0.2 * pitch,
                    });
                }
            }
        }
        let s = surface(&ROCK, &loads, [10e-3, 10e-3], [1, 1], false);
        let exact = 2.0 * ROCK.compliance() * p * big_a;
        // The field point sits between four loads (a pit right under it would add its own depth);
        // 5 000 discrete loads on a staircase-edged disc: ±1 %.
        assert!(
            (s.u[0] / exact - 1.0).abs() < 0.01,
            "centre {:e} vs {exact:e}",
            s.u[0]
        );
    }

    /// A single sphere on the face: depth and radius of the contact as Hertz has them, read from the
    /// sampled surface: the deformed composite surface meets the sphere (gap closes) out to a.
    #[test]
    fn a_sphere_on_the_face_matches_hertz_depth_and_contact_radius() {
        let grain = Material::named("ceramic").unwrap();
        let rock_m = Material {
            youngs_modulus: ROCK.youngs_modulus,
            poisson_ratio: ROCK.poisson_ratio,
            ..Material::named("rock").unwrap()
        };
        let e_star = crate::hertz_mindlin::e_star(&grain, &rock_m);
        let (f, r) = (15.0, 0.3e-3);
        let a = contact_radius(f, r, e_star);
        // The Hertz approach: δ = a²/R; both bodies' surfaces: the composite compliance is 1/E*.
        let delta = a * a / r;
        let composite = HalfSpace {
            youngs_modulus: e_star,
            poisson_ratio: 0.0,
        };
        let n = 400;
        let size = 0.4e-3;
        let s = surface(
            &composite,
            &[Load {
                at: [0.5 * size, 0.5 * size],
                force: f,
                radius: a,
            }],
            [size, size],
            [n, n],
            false,
        );
        assert!(
            (s.pits[0] / delta - 1.0).abs() < 0.02,
            "depth {:e} vs δ {delta:e}",
            s.pits[0]
        );
        // Along the row through the centre, the gap between sphere (δ − x²/2R) and surface.
        let j = n / 2;
        let h = size / n as f64;
        let mut edge = 0.0f64;
        for i in n / 2..n {
            let x = (i as f64 + 0.5) * h - 0.5 * size;
            let y = (j as f64 + 0.5) * h - 0.5 * size;
            let rr = (x * x + y * y).sqrt();
            let gap = s.at(i, j) - (delta - rr * rr / (2.0 * r));
            if gap.abs() < 1e-3 * delta {
                edge = edge.max(rr);
            }
        }
        assert!(
            (edge / a - 1.0).abs() < 0.02,
            "contact edge {edge:e} vs a {a:e}"
        );
        // Fraction of the pit from the rock alone: its compliance over the composite.
        let rock_pit = surface(
            &ROCK,
            &[Load {
                at: [0.0, 0.0],
                force: f,
                radius: a,
            }],
            [size, size],
            [1, 1],
            false,
        )
        .pits[0];
        assert!((rock_pit / delta - ROCK.compliance() * e_star).abs() < 1e-9);
    }

    /// Periodic faces: zero mean, pits positive, and loads repeated by the period add up the same
    /// whichever cell they are written in.
    #[test]
    fn a_periodic_face_has_zero_mean_and_is_shift_invariant() {
        let l = [
            Load {
                at: [0.2e-3, 0.3e-3],
                force: 5.0,
                radius: 40e-6,
            },
            Load {
                at: [0.8e-3, 0.7e-3],
                force: 9.0,
                radius: 50e-6,
            },
        ];
        let s = surface(&ROCK, &l, [1e-3, 1e-3], [50, 50], true);
        assert!(s.u.iter().sum::<f64>().abs() < 1e-12 * s.max() * 2500.0);
        assert!(s.pits.iter().all(|&p| p > 0.0));
        let shifted: Vec<Load> = l
            .iter()
            .map(|x| Load {
                at: [x.at[0] + 1e-3, x.at[1] - 1e-3],
                ..*x
            })
            .collect();
        let t = surface(&ROCK, &shifted, [1e-3, 1e-3], [50, 50], true);
        for (a, b) in s.pits.iter().zip(&t.pits) {
            assert!((a - b).abs() < 1e-9 * a.abs());
        }
    }

    /// The shifts are the surface's pits less each contact's own Hertz pit: on a fine grid the
    /// grid mean [`surface`] removes and the mean [`neighbour_shifts`] removes agree, periodic
    /// and walled, so a grain moved by its shift sits in the pit the voxelized face shows.
    #[test]
    fn neighbour_shifts_are_the_pits_less_the_own_contact() {
        let mut seed = 7u64;
        let mut rnd = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let size = [2e-3, 1.6e-3];
        let loads: Vec<Load> = (0..12).map(|_| Load { at: [size[0] * rnd(), size[1] * rnd()], force: 1.0 + 3.0 * rnd(), radius: 15e-6 + 10e-6 * rnd() }).collect();
        let at: Vec<[f64; 2]> = loads.iter().map(|l| l.at).collect();
        let own: Vec<Option<usize>> = (0..loads.len()).map(Some).collect();
        for periodic in [true, false] {
            let s = surface(&ROCK, &loads, size, [500, 400], periodic);
            let sh = neighbour_shifts(&ROCK, &loads, &at, &own, size, periodic);
            // A walled face's surface is absolute; the fracture takes it from its grid mean.
            let m = if periodic { 0.0 } else { s.u.iter().sum::<f64>() / s.u.len() as f64 };
            let scale = sh.iter().map(|v| v.abs()).fold(0.0, f64::max);
            for (k, l) in loads.iter().enumerate() {
                let want = s.pits[k] - m - ROCK.hertz(l.force, l.radius, 0.0);
                assert!((sh[k] - want).abs() < 0.01 * scale, "periodic {periodic}, load {k}: {} against {want}", sh[k]);
            }
        }
        // The analytic mean of a walled face against the grid's.
        let s = surface(&ROCK, &loads, size, [500, 400], false);
        let grid = s.u.iter().sum::<f64>() / s.u.len() as f64;
        let m = mean_displacement(&ROCK, &loads, size, false);
        assert!((m / grid - 1.0).abs() < 0.01, "{m:e} against the grid's {grid:e}");
        // A point off every load still sees all of them.
        let off = neighbour_shifts(&ROCK, &loads, &[[1e-3, 0.8e-3]], &[None], size, true);
        assert!(off[0].is_finite());
    }
}
