//! One description of every geometry generator, shared by `rockvox generate` and by scenes, and the
//! single function that turns it into a label volume with legend and provenance.

use crate::error::{fail, Error, Result};
use super::random_pack::{pack_labels, random_pack, Diameters, PackParams};
use super::sphere_array::{sphere_array, Lattice, SphereSize};
use super::{channels, porous_media};
use rockvox_io::{Legend, Metadata, Provenance, Volume, VoxelData, VoxelSize};
use serde::{Deserialize, Serialize};

fn default_wall() -> usize {
    1
}
fn default_cells() -> [usize; 3] {
    [1, 1, 1]
}
fn default_true() -> bool {
    true
}
fn default_blobiness() -> f64 {
    1.0
}
fn default_attempts() -> usize {
    20_000
}

/// A geometry to generate. All lengths are in voxels.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum GeneratorSpec {
    /// Plane slit normal to z: `aperture` pore voxels between walls; flow along x.
    Slit { aperture: usize, length: usize, width: usize, #[serde(default = "default_wall")] wall: usize },
    /// Square duct along x, `side` × `side` pore voxels.
    Duct { side: usize, length: usize, #[serde(default = "default_wall")] wall: usize },
    /// Circular tube along x of `radius` voxels.
    Tube { radius: f64, length: usize, #[serde(default = "default_wall")] wall: usize },
    /// Periodic SC/BCC/FCC sphere array, by `radius` or `solid_fraction`.
    SphereArray {
        lattice: Lattice,
        cell: usize,
        #[serde(default = "default_cells")]
        cells: [usize; 3],
        radius: Option<f64>,
        solid_fraction: Option<f64>,
        /// Sub-samples per axis: output the solid fraction per voxel (f32) for partial-volume gray.
        #[serde(default)]
        supersample: Option<usize>,
    },
    /// Non-overlapping polydisperse spheres by random sequential addition.
    RandomPack {
        size: [usize; 3],
        porosity: f64,
        diameters: Diameters,
        #[serde(default = "default_true")]
        periodic: bool,
        #[serde(default)]
        seed: u64,
        #[serde(default = "default_attempts")]
        max_attempts: usize,
        /// Sub-samples per axis: output the solid fraction per voxel (f32) for partial-volume gray.
        #[serde(default)]
        supersample: Option<usize>,
    },
    /// Overlapping spheres of one radius at a target porosity (periodic).
    OverlappingSpheres { size: [usize; 3], radius: f64, porosity: f64, #[serde(default)] seed: u64 },
    /// Gaussian blobs at a target porosity.
    Blobs {
        size: [usize; 3],
        porosity: f64,
        #[serde(default = "default_blobiness")]
        blobiness: f64,
        #[serde(default = "default_true")]
        periodic: bool,
        #[serde(default)]
        seed: u64,
    },
}

/// What generation produced besides the volume: facts with known answers.
#[derive(Clone, Debug, Default, Serialize)]
pub struct GeneratedInfo {
    /// Continuum (analytic) porosity where one exists.
    pub analytic_porosity: Option<f64>,
    /// Sphere radius in voxels (sphere arrays).
    pub radius: Option<f64>,
    pub spheres: Option<usize>,
    /// The spheres themselves, where the labels are exactly their voxelization: the surface that
    /// interpolated bounce-back needs (not in reports: a pack has thousands).
    #[serde(skip)]
    pub surface: Option<SphereSurface>,
    /// A proppant fracture's DEM state, for the conductivity stage.
    #[serde(skip)]
    pub fracture: Option<std::sync::Arc<crate::conductivity::FractureState>>,
}

/// The solid surface of a generated sphere medium, in voxel coordinates.
#[derive(Clone, Debug)]
pub struct SphereSurface {
    pub spheres: Vec<super::voxelize::Sphere>,
    /// Domain extent x y z, voxels.
    pub size: [f64; 3],
    pub periodic: [bool; 3],
    /// Flat solid faces across z (a DEM pack's fracture walls): solid below `faces[0]` and above
    /// `faces[1]`, voxels.
    pub faces: Option<[f64; 2]>,
}

impl SphereSurface {
    /// The surfaces interpolated bounce-back reads: the spheres, and the faces where there are.
    pub fn walls(&self) -> Result<SurfaceWalls> {
        use rockvox_lbm::geometry::{FaceWalls, SphereWalls};
        let spheres = SphereWalls::new(self.spheres.clone(), self.size, self.periodic);
        let n = [self.size[0] as usize, self.size[1] as usize];
        let faces = match self.faces {
            Some([b, t]) => Some(FaceWalls::new(n, vec![b; n[0] * n[1]], vec![t; n[0] * n[1]])?),
            None => None,
        };
        Ok(SurfaceWalls { spheres, faces })
    }
}

/// A [`SphereSurface`] ready for the flow solver.
pub struct SurfaceWalls {
    pub spheres: rockvox_lbm::geometry::SphereWalls,
    pub faces: Option<rockvox_lbm::geometry::FaceWalls>,
}

impl SurfaceWalls {
    /// Both surfaces as one: a link meets the nearer.
    pub fn union(&self) -> rockvox_lbm::geometry::Union<'_> {
        let mut u: Vec<&dyn rockvox_lbm::geometry::WallDistance> = vec![&self.spheres];
        if let Some(f) = &self.faces {
            u.push(f);
        }
        rockvox_lbm::geometry::Union(u)
    }
}

const MAX_VOXELS: usize = 1 << 34;

fn check_size(size: &[usize]) -> Result<()> {
    let mut n: usize = 1;
    for &d in size {
        if d == 0 {
            fail!("size {size:?} has a zero dimension");
        }
        n = n.checked_mul(d).filter(|&n| n <= MAX_VOXELS).ok_or_else(|| Error::Invalid(format!("size {size:?} is absurdly large")))?;
    }
    rockvox_io::memory::ensure_fits(n as u64 * 2, "generating this volume").map_err(Error::from)
}

impl GeneratorSpec {
    pub fn name(&self) -> &'static str {
        match self {
            GeneratorSpec::Slit { .. } => "slit",
            GeneratorSpec::Duct { .. } => "duct",
            GeneratorSpec::Tube { .. } => "tube",
            GeneratorSpec::SphereArray { .. } => "sphere-array",
            GeneratorSpec::RandomPack { .. } => "random-pack",
            GeneratorSpec::OverlappingSpheres { .. } => "overlapping-spheres",
            GeneratorSpec::Blobs { .. } => "blobs",
        }
    }

    /// Generate the label volume (0 pore, 1 solid) with `voxel_size`.
    pub fn generate(&self, voxel_size: VoxelSize) -> Result<(Volume, GeneratedInfo)> {
        let mut info = GeneratedInfo::default();
        let mut fraction: Option<ndarray::Array3<f32>> = None;
        let labels = match *self {
            GeneratorSpec::Slit { aperture, length, width, wall } => {
                check_size(&[aperture + 2 * wall, width, length])?;
                info.analytic_porosity = Some(aperture as f64 / (aperture + 2 * wall) as f64);
                channels::slit(aperture, length, width, wall)
            }
            GeneratorSpec::Duct { side, length, wall } => {
                check_size(&[side + 2 * wall, side + 2 * wall, length])?;
                info.analytic_porosity = Some((side * side) as f64 / ((side + 2 * wall).pow(2)) as f64);
                channels::square_duct(side, length, wall)
            }
            GeneratorSpec::Tube { radius, length, wall } => {
                if !(radius > 0.0 && radius < 1e5) {
                    fail!("tube radius {radius} must be positive");
                }
                let n = 2 * radius.ceil() as usize + 2 * wall;
                check_size(&[n, n, length])?;
                info.analytic_porosity = Some(channels::tube_continuum_porosity(radius, wall));
                channels::circular_tube(radius, length, wall)
            }
            GeneratorSpec::SphereArray { lattice, cell, cells, radius, solid_fraction, supersample } => {
                check_size(&[cell * cells[0], cell * cells[1], cell * cells[2]])?;
                let size = match (radius, solid_fraction) {
                    (Some(r), None) => SphereSize::Radius(r),
                    (None, Some(c)) => SphereSize::SolidFraction(c),
                    _ => fail!("a sphere array needs exactly one of radius or solid_fraction"),
                };
                let (l, r) = sphere_array(lattice, cell, cells, size)?;
                let sp = super::sphere_array::lattice_spheres(lattice, cell, cells, r);
                info.radius = Some(r);
                info.analytic_porosity = Some(1.0 - lattice.solid_fraction(r, cell as f64));
                match supersample.filter(|&k| k > 1) {
                    Some(k) => fraction = Some(super::voxelize::spheres_fraction([cell * cells[2], cell * cells[1], cell * cells[0]], &sp, [true; 3], k)),
                    None => {
                        let size = [cell * cells[0], cell * cells[1], cell * cells[2]].map(|n| n as f64);
                        info.surface = Some(SphereSurface { spheres: sp, size, periodic: [true; 3], faces: None });
                    }
                }
                l
            }
            GeneratorSpec::RandomPack { size, porosity, diameters, periodic, seed, max_attempts, supersample } => {
                check_size(&size)?;
                let p = PackParams { size, diameters, solid_fraction: 1.0 - porosity, periodic, seed, max_attempts };
                let pack = random_pack(&p)?;
                info.analytic_porosity = Some(1.0 - pack.solid_fraction);
                info.spheres = Some(pack.spheres.len());
                if let Some(k) = supersample.filter(|&k| k > 1) {
                    fraction = Some(super::voxelize::spheres_fraction([size[2], size[1], size[0]], &pack.spheres, [periodic; 3], k));
                }
                let labels = pack_labels(&p, &pack);
                if fraction.is_none() {
                    info.surface = Some(SphereSurface { spheres: pack.spheres, size: size.map(|n| n as f64), periodic: [periodic; 3], faces: None });
                }
                labels
            }
            GeneratorSpec::OverlappingSpheres { size, radius, porosity, seed } => {
                check_size(&size)?;
                let (l, s) = porous_media::overlapping_spheres(size, radius, porosity, seed)?;
                info.spheres = Some(s.len());
                l
            }
            GeneratorSpec::Blobs { size, porosity, blobiness, periodic, seed } => {
                check_size(&size)?;
                porous_media::blobs(size, porosity, blobiness, periodic, seed)?
            }
        };
        let meta = Metadata {
            voxel_size,
            origin: [0.0; 3],
            legend: Some(Legend::default()),
            provenance: Provenance {
                source: Some(format!("rockvox generate {}", self.name())),
                operations: vec![format!("generate {}", serde_json::to_string(self).unwrap())],
            },
        };
        match fraction {
            // Partial-volume output: the solid fraction of each voxel, a gray volume.
            Some(f) => Ok((Volume::new(VoxelData::F32(f), Metadata { legend: None, ..meta }), info)),
            None => Ok((Volume::new(VoxelData::U8(labels), meta), info)),
        }
    }
}
