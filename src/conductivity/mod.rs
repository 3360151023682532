//! Fracture conductivity of proppant packs: DEM packs compacted between the fracture faces,
//! embedded into the rock, voxelized between the deformed faces and run through the single-phase
//! LBM; k_f W_f in md-ft against areal concentration and stress, with the curve's landmarks.
//!
//! - [`fracture`]: the rock and its embedment, the voxels between the faces, conductivity.
//! - [`sweep`]: concentrations × stresses, resumable point by point; [`spec`] the same as text.
//! - [`landmarks`]: the partial-monolayer optimum and the full-monolayer trough.
//! - [`compare`]: several sweeps (mixtures, meshes, rocks, seeds) overlaid.
//!
//! The embedment models themselves live with the DEM: [`rockvox_dem::huitt_mcglothlin`] and
//! [`rockvox_dem::half_space`].

pub mod compare;
pub mod fracture;
pub mod landmarks;
pub mod spec;
pub mod sweep;

use crate::error::{Error, Result};
use crate::generate::GeneratedInfo;
use rockvox_io::{LengthUnit, Legend, Metadata, Provenance, Volume, VoxelData, VoxelSize};

/// A compacted proppant fracture kept for later analyses: the pack, its stages and how they
/// were made.
#[derive(Clone, Debug)]
pub struct FractureState {
    pub sweep: sweep::Sweep,
    /// The pack run and what it left: records, and the grains at each stage's end.
    pub job: crate::proppant::PackRun,
    pub result: crate::proppant::PackResult,
    pub facts: sweep::PackFacts,
}

/// A proppant fracture as a volume: `spec`'s single concentration packed, compacted through its
/// stresses and embedded; the fracture at the last stress voxelized (0 pore, 1 solid: grains and
/// the rock beyond the faces). The state is returned for [`sweep::point`] at every stress.
pub fn fracture_volume(spec: &spec::SweepSpec, progress: impl FnMut(&str)) -> Result<(Volume, GeneratedInfo)> {
    let sw = spec.resolve()?;
    if sw.concentrations.len() != 1 {
        return Err(Error::Invalid(format!("concentration: a fracture volume takes one, not {}", sw.concentrations.len())));
    }
    let (res, job) = sweep::pack(&sw, sw.concentrations[0], progress)?;
    let last = res.snapshots.last().ok_or_else(|| Error::Invalid("the compaction left no stage".to_string()))?;
    let (_, vox) = sweep::fracture(&sw, &job.spec, last)?;
    let voxel_mm = vox.voxel_mm;
    let labels = vox.pore.mapv(|p| if p { 0u8 } else { 1u8 });
    let meta = Metadata {
        voxel_size: VoxelSize::isotropic(voxel_mm * 1e3, LengthUnit::Um),
        origin: [0.0; 3],
        legend: Some(Legend::default()),
        provenance: Provenance {
            source: Some("rockvox proppant fracture".into()),
            operations: vec![format!("{} grains of {} at {}, compacted to {}, {}; voxelized at {voxel_mm:.4} mm", res.grains, spec.material, spec.concentration[0], spec.stress.join(", "), sw.rock.label())],
        },
    };
    let info = GeneratedInfo {
        spheres: Some(res.grains),
        fracture: Some(std::sync::Arc::new(FractureState { facts: sweep::PackFacts { grains: res.grains, monolayer: res.monolayer, dem_seconds: res.seconds }, sweep: sw, job, result: res })),
        ..Default::default()
    };
    Ok((Volume::new(VoxelData::U8(labels), meta), info))
}
