//! The medial axis and the pore network of a pore space, in physical units: skeleton, pore
//! bodies (maximal inscribed spheres at junctions), throats (smallest radius along each branch),
//! coordination numbers, and their distributions.
//!
//! ```
//! use ndarray::Array3;
//! // Two 7 × 7 channels crossing in the middle of a 9 × 31 × 31 box.
//! let pore = Array3::from_shape_fn((9, 31, 31), |(z, y, x)| (1..8).contains(&z) && ((12..19).contains(&y) || (12..19).contains(&x)));
//! let n = rockvox::analysis::network::network(&pore, [1.0; 3]);
//! assert_eq!(n.report.bodies, 1);
//! assert_eq!(n.report.coordination_counts[4], 1);  // one body with four throats to the faces
//! ```

use ndarray::Array3;
use rockvox_morphology::distance::squared_distance;
use rockvox_morphology::network::{distribution, pore_network, PoreNetwork};
use rockvox_morphology::skeleton::skeletonize;
use serde::Serialize;

#[derive(Clone, Debug, Default, Serialize)]
pub struct NetworkReport {
    pub skeleton_voxels: usize,
    pub bodies: usize,
    /// Throats between two bodies, and throats from a body out through a face.
    pub throats: usize,
    pub boundary_throats: usize,
    pub dead_ends: usize,
    pub mean_coordination: f64,
    /// `coordination_counts[z]`: bodies with coordination z.
    pub coordination_counts: Vec<usize>,
    /// Body radius bins (upper edges, µm) with number- and volume-weighted (4/3 π r³) fractions.
    pub body_radius_um: Vec<f64>,
    pub body_number_fraction: Vec<f64>,
    pub body_volume_fraction: Vec<f64>,
    pub throat_radius_um: Vec<f64>,
    pub throat_number_fraction: Vec<f64>,
    pub mean_body_radius_um: f64,
    pub mean_throat_radius_um: f64,
}

impl NetworkReport {
    /// (coordination z, fraction of bodies with z throats) for plotting, and the overflow
    /// coordination: the last bar holds every body with at least that many throats, so that one
    /// body with many (a big pore meeting the periodic faces) does not squeeze the rest. The
    /// overflow starts at three times the median coordination (and not below 9).
    pub fn coordination_fractions(&self) -> (Vec<f64>, Vec<f64>, Option<usize>) {
        let n = self.bodies.max(1) as f64;
        let total: usize = self.coordination_counts.iter().sum();
        let mut acc = 0;
        let median = self.coordination_counts.iter().position(|&c| {
            acc += c;
            2 * acc >= total
        });
        let cap = (3 * median.unwrap_or(0)).max(9);
        if cap + 1 >= self.coordination_counts.len() {
            return ((0..self.coordination_counts.len()).map(|z| z as f64).collect(), self.coordination_counts.iter().map(|&c| c as f64 / n).collect(), None);
        }
        let mut f: Vec<f64> = self.coordination_counts[..cap].iter().map(|&c| c as f64 / n).collect();
        f.push(self.coordination_counts[cap..].iter().sum::<usize>() as f64 / n);
        ((0..=cap).map(|z| z as f64).collect(), f, Some(cap))
    }
}

pub struct Network {
    pub skeleton: Array3<bool>,
    pub network: PoreNetwork,
    pub report: NetworkReport,
    /// µm per voxel (isotropic: the x spacing).
    pub voxel_um: f64,
}

/// Skeleton, network and distributions. `spacing_um` is `[x, y, z]`; radii follow the x spacing
/// (the skeleton is computed on voxels, so strongly anisotropic voxels should be resampled first).
pub fn network(pore: &Array3<bool>, spacing_um: [f64; 3]) -> Network {
    let skeleton = skeletonize(pore.view());
    let dist = squared_distance(pore.mapv(|p| !p).view(), [1.0; 3], [false; 3]).mapv(f32::sqrt);
    from_skeleton(skeleton, &dist, spacing_um[0])
}

/// The network of an existing skeleton, with the (non-squared) voxel distance map to solid.
pub fn from_skeleton(skeleton: Array3<bool>, dist: &Array3<f32>, voxel_um: f64) -> Network {
    let net = pore_network(&skeleton, dist);
    let bins = 20;
    let br: Vec<f64> = net.bodies.iter().map(|b| b.radius * voxel_um).collect();
    let bv: Vec<f64> = br.iter().map(|r| 4.0 / 3.0 * std::f64::consts::PI * r.powi(3)).collect();
    let tr: Vec<f64> = net.throats.iter().map(|t| t.radius * voxel_um).collect();
    let (body_radius_um, body_number_fraction) = distribution(&br, None, bins);
    let (_, body_volume_fraction) = distribution(&br, Some(&bv), bins);
    let (throat_radius_um, throat_number_fraction) = distribution(&tr, None, bins);
    let zmax = net.bodies.iter().map(|b| b.coordination).max().unwrap_or(0);
    let mut coordination_counts = vec![0; zmax + 1];
    net.bodies.iter().for_each(|b| coordination_counts[b.coordination] += 1);
    let nb = net.bodies.len().max(1) as f64;
    let report = NetworkReport {
        skeleton_voxels: skeleton.iter().filter(|&&v| v).count(),
        bodies: net.bodies.len(),
        throats: net.throats.iter().filter(|t| t.bodies.1.is_some()).count(),
        boundary_throats: net.throats.iter().filter(|t| t.bodies.1.is_none()).count(),
        dead_ends: net.dead_ends,
        mean_coordination: net.bodies.iter().map(|b| b.coordination as f64).sum::<f64>() / nb,
        coordination_counts,
        body_radius_um,
        body_number_fraction,
        body_volume_fraction,
        throat_radius_um,
        throat_number_fraction,
        mean_body_radius_um: br.iter().sum::<f64>() / nb,
        mean_throat_radius_um: tr.iter().sum::<f64>() / tr.len().max(1) as f64,
    };
    Network { skeleton, network: net, report, voxel_um }
}

impl Network {
    /// Bodies as CSV: id, centre x/y/z (voxels), radius (voxels, µm), coordination.
    pub fn bodies_csv(&self) -> String {
        let mut s = String::from("id,x,y,z,radius_voxels,radius_um,coordination\n");
        for (i, b) in self.network.bodies.iter().enumerate() {
            s += &format!("{i},{},{},{},{},{},{}\n", b.centre[0], b.centre[1], b.centre[2], b.radius, b.radius * self.voxel_um, b.coordination);
        }
        s
    }
    /// Throats as CSV: body a, body b (empty: a face), radius (voxels, µm), length (voxels).
    pub fn throats_csv(&self) -> String {
        let mut s = String::from("body_a,body_b,radius_voxels,radius_um,length_voxels\n");
        for t in &self.network.throats {
            s += &format!("{},{},{},{},{}\n", t.bodies.0, t.bodies.1.map(|b| b.to_string()).unwrap_or_default(), t.radius, t.radius * self.voxel_um, t.length);
        }
        s
    }
    /// The middle z-slice (pore light, solid dark) with the skeleton of the slab ±`half` slices
    /// around it projected in red and the bodies there marked in blue, as PNG.
    pub fn overlay_png(&self, pore: &Array3<bool>, half: usize) -> Vec<u8> {
        let (nz, ny, nx) = pore.dim();
        let zm = nz / 2;
        let mut img = image::RgbImage::from_fn(nx as u32, ny as u32, |x, y| if pore[[zm, y as usize, x as usize]] { image::Rgb([225, 225, 225]) } else { image::Rgb([70, 70, 70]) });
        for z in zm.saturating_sub(half)..(zm + half + 1).min(nz) {
            for y in 0..ny {
                for x in 0..nx {
                    if self.skeleton[[z, y, x]] {
                        img.put_pixel(x as u32, y as u32, image::Rgb([220, 30, 30]));
                    }
                }
            }
        }
        for b in &self.network.bodies {
            if (b.centre[2] as isize - zm as isize).unsigned_abs() <= half {
                let (cx, cy) = (b.centre[0] as isize, b.centre[1] as isize);
                for (dx, dy) in [(0, 0), (1, 0), (-1, 0), (0, 1), (0, -1)] {
                    let (x, y) = (cx + dx, cy + dy);
                    if x >= 0 && y >= 0 && (x as usize) < nx && (y as usize) < ny {
                        img.put_pixel(x as u32, y as u32, image::Rgb([30, 60, 230]));
                    }
                }
            }
        }
        // Small slices are hard to see: scale up to at least 400 pixels.
        let k = (400 / nx.max(ny).max(1)).max(1) as u32;
        let img = image::imageops::resize(&img, nx as u32 * k, ny as u32 * k, image::imageops::FilterType::Nearest);
        rockvox_io::png_slice::png_bytes(&img)
    }
}

#[cfg(test)]
mod tests {
    /// One body with 57 throats among bodies of 2–4: it goes to an overflow bar, the rest keep
    /// one bar per coordination.
    #[test]
    fn one_outlier_goes_to_the_overflow_bar() {
        let mut counts = vec![0usize; 58];
        counts[2] = 10;
        counts[3] = 30;
        counts[4] = 5;
        counts[57] = 1;
        let r = super::NetworkReport { bodies: 46, coordination_counts: counts, ..Default::default() };
        let (z, f, over) = r.coordination_fractions();
        assert_eq!(over, Some(9));
        assert_eq!(z.len(), 10);
        assert!((f[9] - 1.0 / 46.0).abs() < 1e-12 && (f[3] - 30.0 / 46.0).abs() < 1e-12);
    }
}
