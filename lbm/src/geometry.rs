//! Geometry the solvers need beyond the voxel mask: where a lattice link meets a solid surface,
//! for generated media that know their surfaces (spheres of arrays and packs, tubes). Binary
//! segmentations carry no sub-voxel wall position and implement none of this.

use crate::error::{fail, Result};

/// A sphere in voxel coordinates (x, y, z), radius in voxels.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Sphere {
    pub centre: [f64; 3],
    pub radius: f64,
}

/// Where a link leaves the pore space.
pub trait WallDistance: Sync {
    /// The fraction q ∈ (0, 1] of the link from `x` (the fluid node's centre, voxel coordinates
    /// x y z, voxel i's centre at i + ½) to `x + e` at which the wall is met; `None` when the
    /// geometry does not know (that link keeps halfway bounce-back).
    fn link_fraction(&self, x: [f64; 3], e: [f64; 3]) -> Option<f64>;
}

/// Solid spheres (a sphere array, a DEM pack), periodic on the axes whose period is given: the
/// wall is where the link first enters any sphere. Spheres are binned on a grid so that a query
/// tests only those nearby.
pub struct SphereWalls {
    spheres: Vec<Sphere>,
    /// Domain size x y z (voxels) and whether each axis wraps.
    size: [f64; 3],
    periodic: [bool; 3],
    bins: [usize; 3],
    bin_size: [f64; 3],
    /// Sphere indices per bin, `(bz·by + by)·bx + bx`.
    members: Vec<Vec<u32>>,
}

impl SphereWalls {
    /// `size` is the domain's extent x y z in voxels.
    pub fn new(spheres: Vec<Sphere>, size: [f64; 3], periodic: [bool; 3]) -> SphereWalls {
        let rmax = spheres.iter().map(|s| s.radius).fold(0.0, f64::max);
        // A link is at most √2 long, so a sphere it meets has its centre within r + 1.5 of the
        // link's midpoint: bins at least that wide need only the 27 around the midpoint's.
        let want = rmax + 1.5;
        let bins = size.map(|s| ((s / want).floor() as usize).max(1));
        let bin_size = [size[0] / bins[0] as f64, size[1] / bins[1] as f64, size[2] / bins[2] as f64];
        let mut members = vec![Vec::new(); bins[0] * bins[1] * bins[2]];
        for (k, s) in spheres.iter().enumerate() {
            let b = Self::bin_of(s.centre, size, periodic, bins, bin_size);
            members[(b[2] * bins[1] + b[1]) * bins[0] + b[0]].push(k as u32);
        }
        SphereWalls { spheres, size, periodic, bins, bin_size, members }
    }
    fn bin_of(p: [f64; 3], size: [f64; 3], periodic: [bool; 3], bins: [usize; 3], bin_size: [f64; 3]) -> [usize; 3] {
        let mut b = [0; 3];
        for a in 0..3 {
            let x = if periodic[a] { p[a].rem_euclid(size[a]) } else { p[a] };
            b[a] = ((x / bin_size[a]).floor().max(0.0) as usize).min(bins[a] - 1);
        }
        b
    }
}

/// The smallest t in (0, 1] at which x + t e enters the sphere of centre c (relative to x: d = c − x)
/// and radius r, for x outside it.
fn ray_enters(d: [f64; 3], r: f64, e: [f64; 3]) -> Option<f64> {
    let ee = e[0] * e[0] + e[1] * e[1] + e[2] * e[2];
    let de = d[0] * e[0] + d[1] * e[1] + d[2] * e[2];
    let dd = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
    // |t e − d|² = r²: ee t² − 2 de t + dd − r² = 0.
    let disc = de * de - ee * (dd - r * r);
    if disc < 0.0 {
        return None;
    }
    let t = (de - disc.sqrt()) / ee;
    (t > 0.0 && t <= 1.0).then_some(t)
}

impl WallDistance for SphereWalls {
    fn link_fraction(&self, x: [f64; 3], e: [f64; 3]) -> Option<f64> {
        let mid = [x[0] + 0.5 * e[0], x[1] + 0.5 * e[1], x[2] + 0.5 * e[2]];
        let b = Self::bin_of(mid, self.size, self.periodic, self.bins, self.bin_size);
        let range = |a: usize| -> Vec<usize> {
            let n = self.bins[a] as isize;
            if n <= 3 {
                return (0..self.bins[a]).collect();
            }
            (-1..=1).filter_map(|o| {
                let c = b[a] as isize + o;
                if self.periodic[a] { Some(c.rem_euclid(n) as usize) } else { (0..n).contains(&c).then_some(c as usize) }
            }).collect()
        };
        let mut best: Option<f64> = None;
        for bz in range(2) {
            for by in range(1) {
                for bx in range(0) {
                    for &s in &self.members[(bz * self.bins[1] + by) * self.bins[0] + bx] {
                        let s = self.spheres[s as usize];
                        let mut d = [0.0; 3];
                        for a in 0..3 {
                            d[a] = s.centre[a] - x[a];
                            if self.periodic[a] {
                                // The nearest periodic image.
                                d[a] -= (d[a] / self.size[a]).round() * self.size[a];
                            }
                        }
                        if let Some(t) = ray_enters(d, s.radius, e) {
                            best = Some(best.map_or(t, |b: f64| b.min(t)));
                        }
                    }
                }
            }
        }
        best
    }
}

/// A circular tube of radius `radius` along x, centred at (`centre_y`, `centre_z`): the wall is
/// where a link from inside leaves the disc.
pub struct TubeWall {
    pub radius: f64,
    pub centre_y: f64,
    pub centre_z: f64,
}

impl WallDistance for TubeWall {
    fn link_fraction(&self, x: [f64; 3], e: [f64; 3]) -> Option<f64> {
        let (py, pz) = (x[1] - self.centre_y, x[2] - self.centre_z);
        let (ey, ez) = (e[1], e[2]);
        let ee = ey * ey + ez * ez;
        if ee == 0.0 {
            return None;
        }
        // |p + t e|² = R², the root with t > 0 from inside.
        let pe = py * ey + pz * ez;
        let disc = pe * pe - ee * (py * py + pz * pz - self.radius * self.radius);
        if disc < 0.0 {
            return None;
        }
        let t = (-pe + disc.sqrt()) / ee;
        (t > 0.0 && t <= 1.0).then_some(t)
    }
}

/// Walls from a partial-volume image: `solid` holds each voxel's solid fraction s ∈ [0, 1]
/// (`[z][y][x]`; from a gray CT, s = (g − g_pore)/(g_solid − g_pore) clamped). Along a link
/// from a pore voxel (s_i < ½) to a solid one (s_j ≥ ½) the pore length from i's centre is read
/// off the two fractions as if the wall were a plane across the link: the pore part of i's half
/// beyond its centre and of j's voxel, q = 3/2 − s_i − s_j (a wall inside voxel j leaves i all
/// pore, s_i = 0, and s_j = 3/2 − q; one inside voxel i leaves j all solid and s_i = ½ − q). A
/// link whose ends the image does not put on either side of ½ (the labels and the gray
/// disagree) keeps halfway bounce-back.
///
/// It is exact for a plane wall normal to the link and approximate for curved and oblique walls
/// (see docs/flow.md for the tube and the sphere array).
pub struct PartialVolumeWalls<'a> {
    solid: ndarray::ArrayView3<'a, f32>,
    periodic: [bool; 3],
}

impl<'a> PartialVolumeWalls<'a> {
    /// `periodic` (x y z): whether a link leaving the volume wraps; one that leaves a non-periodic
    /// face keeps halfway bounce-back.
    pub fn new(solid: ndarray::ArrayView3<'a, f32>, periodic: [bool; 3]) -> Self {
        PartialVolumeWalls { solid, periodic }
    }

    fn at(&self, p: [f64; 3]) -> Option<f64> {
        let (nz, ny, nx) = self.solid.dim();
        let n = [nx, ny, nz];
        let mut i = [0usize; 3];
        for a in 0..3 {
            let c = p[a].floor() as isize;
            let m = n[a] as isize;
            i[a] = if (0..m).contains(&c) {
                c as usize
            } else if self.periodic[a] {
                c.rem_euclid(m) as usize
            } else {
                return None;
            };
        }
        Some(self.solid[[i[2], i[1], i[0]]] as f64)
    }
}

impl WallDistance for PartialVolumeWalls<'_> {
    fn link_fraction(&self, x: [f64; 3], e: [f64; 3]) -> Option<f64> {
        let si = self.at(x)?;
        let sj = self.at([x[0] + e[0], x[1] + e[1], x[2] + e[2]])?;
        if !(si < 0.5 && sj >= 0.5) {
            return None;
        }
        // q ∈ (0, 1] by the test above; the floor keeps a wall on a node off it.
        Some((1.5 - si - sj).clamp(1e-3, 1.0))
    }
}

/// A geometry seen through the sample mirrored along `axis` (0 = x): the domain is the sample
/// (length `n`) followed by its reflection. Links that cross a mirror plane keep halfway
/// bounce-back.
pub struct Mirrored<'a> {
    pub inner: &'a dyn WallDistance,
    pub axis: usize,
    pub n: f64,
}

impl WallDistance for Mirrored<'_> {
    fn link_fraction(&self, x: [f64; 3], e: [f64; 3]) -> Option<f64> {
        let (a, n) = (self.axis, self.n);
        let end = x[a] + e[a];
        if end < 0.0 || end > 2.0 * n || (x[a] - n) * (end - n) < 0.0 {
            return None;
        }
        let (mut x, mut e) = (x, e);
        if x[a] > n {
            x[a] = 2.0 * n - x[a];
            e[a] = -e[a];
        }
        self.inner.link_fraction(x, e)
    }
}

/// Two fracture faces across z: solid below `bottom(x, y)` and above `top(x, y)`, each sampled at
/// the column centres (i + ½, j + ½) of an `n[0] × n[1]` grid (voxel coordinates) and
/// interpolated bilinearly between them, periodic in x and y. Flat faces are constant maps.
pub struct FaceWalls {
    n: [usize; 2],
    bottom: Vec<f64>,
    top: Vec<f64>,
}

impl FaceWalls {
    /// `bottom` and `top` row-major in y then x, `n[0] · n[1]` values each, voxels.
    pub fn new(n: [usize; 2], bottom: Vec<f64>, top: Vec<f64>) -> Result<FaceWalls> {
        if n[0] == 0 || n[1] == 0 || bottom.len() != n[0] * n[1] || top.len() != n[0] * n[1] {
            fail!(Geometry, 
                "face maps must hold {} × {} values each (got {} and {})",
                n[0],
                n[1],
                bottom.len(),
                top.len()
            );
        }
        Ok(FaceWalls { n, bottom, top })
    }
    fn sample(&self, map: &[f64], x: f64, y: f64) -> f64 {
        let (nx, ny) = (self.n[0] as isize, self.n[1] as isize);
        let (fx, fy) = (x - 0.5, y - 0.5);
        let (i0, j0) = (fx.floor(), fy.floor());
        let (tx, ty) = (fx - i0, fy - j0);
        let at = |i: isize, j: isize| map[(j.rem_euclid(ny) * nx + i.rem_euclid(nx)) as usize];
        let (i, j) = (i0 as isize, j0 as isize);
        (1.0 - ty) * ((1.0 - tx) * at(i, j) + tx * at(i + 1, j))
            + ty * ((1.0 - tx) * at(i, j + 1) + tx * at(i + 1, j + 1))
    }
    /// The faces at (x, y), voxels.
    pub fn at(&self, x: f64, y: f64) -> (f64, f64) {
        (
            self.sample(&self.bottom, x, y),
            self.sample(&self.top, x, y),
        )
    }
}

impl WallDistance for FaceWalls {
    fn link_fraction(&self, x: [f64; 3], e: [f64; 3]) -> Option<f64> {
        // Signed clearance from the nearer-crossed face along the link, positive in the fracture.
        let gap = |t: f64| {
            let (b, tp) = self.at(x[0] + t * e[0], x[1] + t * e[1]);
            let z = x[2] + t * e[2];
            (z - b).min(tp - z)
        };
        if gap(0.0) <= 0.0 || gap(1.0) > 0.0 {
            return None;
        }
        // The faces vary over many voxels, so one crossing per link: bisect it.
        let (mut lo, mut hi) = (0.0, 1.0);
        for _ in 0..40 {
            let mid = 0.5 * (lo + hi);
            if gap(mid) > 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Some(hi)
    }
}

/// The first wall met among several geometries (grains and faces of a fracture).
pub struct Union<'a>(pub Vec<&'a dyn WallDistance>);

impl WallDistance for Union<'_> {
    fn link_fraction(&self, x: [f64; 3], e: [f64; 3]) -> Option<f64> {
        self.0
            .iter()
            .filter_map(|w| w.link_fraction(x, e))
            .fold(None, |b: Option<f64>, q| Some(b.map_or(q, |b| b.min(q))))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sphere_link_fraction_is_the_ray_entry() {
        let w = SphereWalls::new(vec![Sphere { centre: [10.0, 10.0, 10.0], radius: 4.0 }], [20.0; 3], [true; 3]);
        // From x = 5.5 along +x the sphere surface is at 6.0: q = 0.5.
        assert!((w.link_fraction([5.5, 10.0, 10.0], [1.0, 0.0, 0.0]).unwrap() - 0.5).abs() < 1e-12);
        assert!((w.link_fraction([5.2, 10.0, 10.0], [1.0, 0.0, 0.0]).unwrap() - 0.8).abs() < 1e-12);
        // Missing the sphere, and through the periodic image: from 0.5 along −x the image at −10
        // has its surface at −6: not reached.
        assert!(w.link_fraction([5.5, 2.0, 10.0], [1.0, 0.0, 0.0]).is_none());
        let w = SphereWalls::new(vec![Sphere { centre: [1.0, 10.0, 10.0], radius: 4.0 }], [20.0; 3], [true; 3]);
        // The sphere at x = 1 wraps: its image at 21 has its surface at 17, met from 16.5 at q ½.
        assert!((w.link_fraction([16.5, 10.0, 10.0], [1.0, 0.0, 0.0]).unwrap() - 0.5).abs() < 1e-12);
        // A diagonal link through the centre from distance 3.2√2: the surface is 4 along it.
        let w = SphereWalls::new(vec![Sphere { centre: [10.0, 10.0, 10.0], radius: 4.0 }], [20.0; 3], [true; 3]);
        let q = w.link_fraction([6.8, 6.8, 10.0], [1.0, 1.0, 0.0]).unwrap();
        assert!((q - (3.2 - 2.0 * 2f64.sqrt())).abs() < 1e-12, "{q}");
    }

    #[test]
    fn face_link_fraction_and_union() {
        let n = [4, 4];
        // Bottom flat at 1.3, top tilted in x from 8.0 (column 0) to 8.6 (column 3).
        let top: Vec<f64> = (0..16).map(|k| 8.0 + 0.2 * (k % 4) as f64).collect();
        let w = FaceWalls::new(n, vec![1.3; 16], top).unwrap();
        assert!((w.link_fraction([0.5, 0.5, 1.5], [0.0, 0.0, -1.0]).unwrap() - 0.2).abs() < 1e-9);
        assert!((w.link_fraction([1.5, 2.5, 7.5], [0.0, 0.0, 1.0]).unwrap() - 0.7).abs() < 1e-9);
        assert!(w.link_fraction([1.5, 2.5, 5.5], [0.0, 0.0, 1.0]).is_none());
        // Diagonal up and along +x from column 1 (8.2) to column 2 (8.4): z − 7.5 = t, face 8.2 + 0.2t.
        let q = w.link_fraction([1.5, 0.5, 7.5], [1.0, 0.0, 1.0]).unwrap();
        assert!((q - 0.7 / 0.8).abs() < 1e-9, "{q}");
        assert!(FaceWalls::new(n, vec![0.0; 3], vec![1.0; 16]).is_err());
        let s = SphereWalls::new(
            vec![Sphere {
                centre: [2.0, 2.0, 2.0],
                radius: 0.6,
            }],
            [4.0, 4.0, 10.0],
            [true, true, false],
        );
        let u = Union(vec![&w, &s]);
        // Along −z from (2, 2, 3.1): the sphere's top at 2.6 (q ½) comes before the face at 1.3.
        assert!((u.link_fraction([2.0, 2.0, 3.1], [0.0, 0.0, -1.0]).unwrap() - 0.5).abs() < 1e-9);
        assert!((u.link_fraction([0.5, 0.5, 1.5], [0.0, 0.0, -1.0]).unwrap() - 0.2).abs() < 1e-9);
    }

    #[test]
    fn tube_link_fraction() {
        let w = TubeWall { radius: 5.0, centre_y: 0.0, centre_z: 0.0 };
        assert!((w.link_fraction([0.0, 4.25, 0.0], [0.0, 1.0, 0.0]).unwrap() - 0.75).abs() < 1e-12);
        assert!((w.link_fraction([0.0, 0.0, -4.6], [1.0, 0.0, -1.0]).unwrap() - 0.4).abs() < 1e-12);
        assert!(w.link_fraction([0.0, 1.0, 0.0], [0.0, 1.0, 0.0]).is_none());
        assert!(w.link_fraction([0.0, 1.0, 0.0], [1.0, 0.0, 0.0]).is_none());
    }

    #[test]
    fn mirrored_folds_the_upper_half() {
        let t = TubeWall { radius: 5.0, centre_y: 0.0, centre_z: 0.0 };
        // Mirrored along y with n = 10: y = 15.75 folds to 4.25 and +y to −y (away from the wall).
        let m = Mirrored { inner: &t, axis: 1, n: 10.0 };
        assert!(m.link_fraction([0.0, 15.75, 0.0], [0.0, 1.0, 0.0]).is_none());
        assert!((m.link_fraction([0.0, 15.75, 0.0], [0.0, -1.0, 0.0]).unwrap() - 0.75).abs() < 1e-12);
        assert!(m.link_fraction([0.0, 9.5, 0.0], [0.0, 1.0, 0.0]).is_none(), "crosses the mirror plane");
    }
}
