//! A DEM pack snapshot (spheres between two fracture walls, `rockvox pack`'s sphere CSV) as a
//! label volume at a chosen voxel size, ready for the flow solvers: one solid voxel layer below
//! and above for the walls, the grains voxelized by their centres (or as a solid fraction per
//! voxel with supersampling), and the spheres passed on as the surface interpolated bounce-back
//! uses, with the two wall planes. The planes fall on voxel faces (the pack height is scaled to a
//! whole number of voxels), where an interpolated link's fraction is ½ and the interpolated rule
//! is halfway bounce-back's: the planes are passed on all the same, so one surface serves both.

use crate::error::{fail, Result};
use super::spec::{GeneratedInfo, SphereSurface};
use super::voxelize::{mask_to_labels, spheres_fraction, spheres_mask, Sphere};
use rockvox_io::sphere_list::{SphereBox, SphereRow};
use rockvox_io::{LengthUnit, Legend, Metadata, Provenance, Volume, VoxelSize};

/// Voxelize spheres in `bx` at `voxel_um`. With `supersample = Some(k)` the output is the solid
/// fraction per voxel from k³ sub-samples.
pub fn voxelize_pack(rows: &[SphereRow], bx: &SphereBox, voxel_um: f64, supersample: Option<usize>) -> Result<(Volume, GeneratedInfo)> {
    if !(voxel_um > 0.0 && voxel_um.is_finite()) {
        fail!("voxel size {voxel_um} µm must be positive");
    }
    let v_mm = voxel_um * 1e-3;
    let nx = (bx.size_mm[0] / v_mm).round().max(1.0) as usize;
    let ny = (bx.size_mm[1] / v_mm).round().max(1.0) as usize;
    let nz_pack = (bx.size_mm[2] / v_mm).round().max(1.0) as usize;
    let nz = nz_pack + 2;
    let voxels = nx as u128 * ny as u128 * nz as u128;
    if voxels > 1 << 34 {
        fail!("{nx} × {ny} × {nz} voxels is too many: use a coarser voxel size than {voxel_um} µm");
    }
    let dmin = rows.iter().map(|r| 2.0 * r.radius_mm).fold(f64::INFINITY, f64::min);
    if dmin / v_mm < 2.0 {
        fail!("the smallest grain is {:.1} voxels across at {voxel_um} µm: use a voxel size below {:.1} µm", dmin / v_mm, dmin / 2.0 * 1e3);
    }
    // Voxel coordinates: x, y scaled to the rounded grid; z shifted by the bottom wall layer.
    let sx = nx as f64 / bx.size_mm[0];
    let sy = ny as f64 / bx.size_mm[1];
    let sz = nz_pack as f64 / bx.size_mm[2];
    let spheres: Vec<Sphere> = rows.iter().map(|r| Sphere { centre: [r.centre_mm[0] * sx, r.centre_mm[1] * sy, 1.0 + r.centre_mm[2] * sz], radius: r.radius_mm / v_mm }).collect();
    let periodic = [bx.periodic[0], bx.periodic[1], false];
    let shape = [nz, ny, nx];
    let mut info = GeneratedInfo { spheres: Some(spheres.len()), ..Default::default() };
    let meta = Metadata {
        voxel_size: VoxelSize::isotropic(voxel_um, LengthUnit::Um),
        origin: [0.0; 3],
        legend: Some(Legend::default()),
        provenance: Provenance { source: Some("rockvox generate dem-pack".into()), operations: vec![format!("voxelize {} spheres at {voxel_um} um, walls at z = 0 and {nz_pack} + 1", rows.len())] },
    };
    let vol = match supersample.filter(|&k| k > 1) {
        Some(k) => {
            let mut f = spheres_fraction(shape, &spheres, periodic, k);
            for z in [0, nz - 1] {
                f.index_axis_mut(ndarray::Axis(0), z).fill(1.0);
            }
            Volume::new(rockvox_io::VoxelData::F32(f), Metadata { legend: None, ..meta })
        }
        None => {
            let materials = material_names(rows);
            if materials.len() > 250 {
                fail!("{} grain materials: at most 250 fit in 8-bit labels", materials.len());
            }
            let mut meta = meta;
            let mut labels = if materials.len() == 1 {
                mask_to_labels(&spheres_mask(shape, &spheres, periodic), 1, 0)
            } else {
                // One label per grain material (4, 5, … in order of first appearance), one mask per
                // material; where grains of two materials overlap, the later one's label stands.
                // The pore space is the same as with one solid label.
                let mut legend = Legend::default();
                let mut labels = ndarray::Array3::<u8>::zeros(shape);
                for (k, name) in materials.iter().enumerate() {
                    let label = 4 + k as u8;
                    legend.0.insert(label, rockvox_io::Phase::Material(name.clone()));
                    let own: Vec<Sphere> = spheres.iter().zip(rows).filter(|(_, r)| &r.material == name).map(|(s, _)| *s).collect();
                    let m = spheres_mask(shape, &own, periodic);
                    ndarray::Zip::from(&mut labels).and(&m).for_each(|l, &inside| {
                        if inside {
                            *l = label;
                        }
                    });
                }
                meta.legend = Some(legend);
                labels
            };
            // The wall layers, last: a grain pressed into a wall does not relabel it.
            for z in [0, nz - 1] {
                labels.index_axis_mut(ndarray::Axis(0), z).fill(1);
            }
            info.surface = Some(SphereSurface { spheres, size: [nx as f64, ny as f64, nz as f64], periodic, faces: Some([1.0, (nz - 1) as f64]) });
            Volume::new(rockvox_io::VoxelData::U8(labels), meta)
        }
    };
    Ok((vol, info))
}

/// The grain materials of `rows`, each once, in order of first appearance.
fn material_names(rows: &[SphereRow]) -> Vec<String> {
    let mut names: Vec<String> = Vec::new();
    for r in rows {
        if !names.contains(&r.material) {
            names.push(r.material.clone());
        }
    }
    names
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two materials get labels 4 and 5 named in the legend; the pore space is the voxel for
    /// voxel the same as that of the pack with one material, and every grain voxel carries the
    /// label of the sphere that covers it.
    #[test]
    fn each_grain_material_has_its_own_label() {
        let row = |x: f64, m: &str| SphereRow { centre_mm: [x, 0.5, 0.5], radius_mm: 0.3, material: m.into() };
        let bx = SphereBox { size_mm: [2.0, 1.0, 1.0], periodic: [true, true, false] };
        let mixed = [row(0.5, "sand"), row(1.5, "ceramic")];
        let one = [row(0.5, "sand"), row(1.5, "sand")];
        let (v2, _) = voxelize_pack(&mixed, &bx, 50.0, None).unwrap();
        let (v1, _) = voxelize_pack(&one, &bx, 50.0, None).unwrap();
        let legend = v2.legend().unwrap();
        assert_eq!(legend.0.get(&4), Some(&rockvox_io::Phase::Material("sand".into())));
        assert_eq!(legend.0.get(&5), Some(&rockvox_io::Phase::Material("ceramic".into())));
        let (p1, p2) = (crate::metrics::pore_mask(&v1).unwrap(), crate::metrics::pore_mask(&v2).unwrap());
        assert_eq!(p1, p2);
        let a = v2.label_data().unwrap();
        let (nz, _, nx) = a.dim();
        // Grain centres at x = 0.5 and 1.5 mm, z = 0.5 mm above the bottom wall layer.
        assert_eq!(a[[1 + 10, 10, 10]], 4);
        assert_eq!(a[[1 + 10, 10, 30]], 5);
        assert!(a.index_axis(ndarray::Axis(0), 0).iter().chain(a.index_axis(ndarray::Axis(0), nz - 1).iter()).all(|&l| l == 1));
        assert_eq!(nx, 40);
        // One material keeps the plain 0/1 legend.
        assert_eq!(*v1.legend().unwrap(), Legend::default());
    }

    /// The surface passed on holds the wall planes too: a link from the first fluid layer into a
    /// wall meets it halfway (the planes lie on voxel faces), straight or diagonal, at either
    /// wall; a link into a grain meets the grain; a link between fluid nodes meets nothing.
    #[test]
    fn the_wall_planes_are_passed_on_with_the_spheres() {
        let bx = SphereBox { size_mm: [1.0, 1.0, 0.8], periodic: [true, true, false] };
        let rows = [SphereRow { centre_mm: [0.5, 0.5, 0.4], radius_mm: 0.3, material: "sand".into() }];
        let (v, info) = voxelize_pack(&rows, &bx, 50.0, None).unwrap();
        let (nz, _, _) = v.label_data().unwrap().dim();
        assert_eq!(nz, 16 + 2);
        let s = info.surface.unwrap();
        assert_eq!(s.faces, Some([1.0, 17.0]));
        let w = s.walls().unwrap();
        let u = w.union();
        use rockvox_lbm::geometry::WallDistance;
        let q = |x: [f64; 3], e: [f64; 3]| u.link_fraction(x, e);
        for e in [[0.0, 0.0, -1.0], [1.0, 0.0, -1.0], [0.0, -1.0, -1.0]] {
            assert_eq!(q([2.5, 2.5, 1.5], e), Some(0.5), "bottom, {e:?}");
            assert_eq!(q([2.5, 2.5, 16.5], [e[0], e[1], 1.0]), Some(0.5), "top, {e:?}");
        }
        // The grain spans x 4..16 voxels at its centre height z = 1 + 8.
        let into_grain = q([3.5, 10.0, 9.0], [1.0, 0.0, 0.0]).unwrap();
        assert!((into_grain - 0.5).abs() < 1e-9, "{into_grain}");
        assert_eq!(q([2.5, 2.5, 5.5], [0.0, 0.0, 1.0]), None);
    }
}
