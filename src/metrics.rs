//! Basic measurements of a volume: gray-level histogram, porosity (total and connected), phase
//! fractions. Heavier analysis (pore sizes, REV) lives in `analysis`.

use rockvox_io::{Volume, VoxelData};
use rockvox_morphology::connectivity::{label, spanning_labels, Components, Connectivity};
use ndarray::Array3;
use serde::Serialize;

/// A histogram with equal-width bins: bin i spans `lo + i·width .. lo + (i+1)·width`. The
/// gray-level histograms of [`histogram`] and of the thresholds ([`crate::segment::histogram_in`],
/// [`crate::segment::threshold`]) are both this type. Its JSON also states the upper edge, `hi`.
#[derive(Clone, Debug)]
pub struct Histogram {
    pub lo: f64,
    /// Kept as computed, not re-derived from a range over the bin count: thresholds sit on bin
    /// edges, and the values the tests and docs quote depend on the edges to the last bit.
    pub width: f64,
    pub counts: Vec<u64>,
    /// Samples that are NaN or infinite (float volumes only).
    pub non_finite: u64,
}

impl Serialize for Histogram {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct;
        let mut st = s.serialize_struct("Histogram", 5)?;
        st.serialize_field("lo", &self.lo)?;
        st.serialize_field("hi", &self.hi())?;
        st.serialize_field("width", &self.width)?;
        st.serialize_field("counts", &self.counts)?;
        st.serialize_field("non_finite", &self.non_finite)?;
        st.end()
    }
}

impl Histogram {
    /// `counts` over bins of `width` from `lo`.
    pub fn from_edges(lo: f64, width: f64, counts: Vec<u64>) -> Histogram {
        Histogram { lo, width, counts, non_finite: 0 }
    }
    /// The upper edge of the last bin.
    pub fn hi(&self) -> f64 {
        self.upper_edge(self.counts.len().saturating_sub(1))
    }
    pub fn centre(&self, i: usize) -> f64 {
        self.lo + (i as f64 + 0.5) * self.width
    }
    pub fn centres(&self) -> Vec<f64> {
        (0..self.counts.len()).map(|i| self.centre(i)).collect()
    }
    /// The value at the upper edge of bin `i`: values above it belong to the next class.
    pub fn upper_edge(&self, i: usize) -> f64 {
        self.lo + (i as f64 + 1.0) * self.width
    }
    pub fn occupied_bins(&self) -> usize {
        self.counts.iter().filter(|&&c| c > 0).count()
    }
}

/// Histogram of all samples. For u8 volumes, one bin per value 0–255; else `bins` bins over the
/// data range.
pub fn histogram(data: &VoxelData, bins: usize) -> Histogram {
    if let VoxelData::U8(a) = data {
        let mut counts = vec![0u64; 256];
        a.iter().for_each(|&v| counts[v as usize] += 1);
        return Histogram::from_edges(-0.5, 1.0, counts);
    }
    let (lo, hi) = data.min_max();
    let (lo, hi) = if lo.is_finite() { (lo, if hi > lo { hi } else { lo + 1.0 }) } else { (0.0, 1.0) };
    let bins = bins.max(1);
    let mut counts = vec![0u64; bins];
    let mut non_finite = 0;
    let scale = bins as f64 / (hi - lo);
    rockvox_io::with_data!(data, a => for &v in a.iter() {
        let v = v as f64;
        if !v.is_finite() {
            non_finite += 1;
            continue;
        }
        let b = (((v - lo) * scale) as usize).min(bins - 1);
        counts[b] += 1;
    });
    Histogram { lo, width: (hi - lo) / bins as f64, counts, non_finite }
}

/// The pore mask of a label volume: `true` where the label is pore space.
pub fn pore_mask(vol: &Volume) -> rockvox_io::Result<Array3<bool>> {
    let a = vol.label_data()?;
    let t = vol.legend()?.void_table();
    Ok(a.mapv(|v| t[v as usize]))
}

/// Porosities of a label volume.
#[derive(Clone, Debug, Serialize)]
pub struct Porosity {
    /// Pore voxels over all voxels.
    pub total: f64,
    /// Pore voxels in clusters that span the volume along x, y, z (6-connected), over all voxels.
    pub connected: [f64; 3],
    /// Pore voxels connected to any face, over all voxels (the complement holds isolated pores).
    pub face_connected: f64,
    /// Number of pore clusters (6-connected).
    pub clusters: usize,
    /// Fraction of voxels per label.
    pub phase_fractions: Vec<(u8, String, f64)>,
}

/// Total and connected porosity from a pore mask and its components (computed once, reused).
pub fn porosity(vol: &Volume, comps: &Components) -> rockvox_io::Result<Porosity> {
    let a = vol.label_data()?;
    let legend = vol.legend()?;
    let n = a.len().max(1) as f64;
    let total_pore: u64 = comps.sizes.iter().sum();
    let mut connected = [0.0; 3];
    for (axis, c) in connected.iter_mut().enumerate() {
        let s: u64 = spanning_labels(comps, axis).iter().map(|&k| comps.sizes[k as usize - 1]).sum();
        *c = s as f64 / n;
    }
    let touches = rockvox_morphology::connectivity::face_touching(comps);
    let face: u64 = (1..=comps.count).filter(|&k| touches[k]).map(|k| comps.sizes[k - 1]).sum();
    let mut counts = [0u64; 256];
    a.iter().for_each(|&v| counts[v as usize] += 1);
    let phase_fractions = (0..256)
        .filter(|&l| counts[l] > 0)
        .map(|l| {
            let name = legend.0.get(&(l as u8)).map(|p| p.name().to_string()).unwrap_or_else(|| "unlabelled".into());
            (l as u8, name, counts[l] as f64 / n)
        })
        .collect();
    Ok(Porosity {
        total: total_pore as f64 / n,
        connected,
        face_connected: face as f64 / n,
        clusters: comps.count,
        phase_fractions,
    })
}

/// Pore components with 6-connectivity, non-periodic: the clusters used by [`porosity`].
pub fn pore_components(mask: &Array3<bool>) -> Components {
    label(mask.view(), Connectivity::Six, [false; 3])
}
