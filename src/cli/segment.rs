//! `rockvox segment`: a gray CT image to labels, optionally within its core, scored against a
//! ground truth.

use super::*;
use rockvox::segment::{apply_core, score, segment as segment_volume, CoreRegion, SegmentParams};

#[derive(Args)]
pub struct SegmentArgs {
    pub input: PathBuf,
    /// Output label volume.
    #[arg(short, long)]
    pub output: PathBuf,
    /// HDF5 dataset of the input.
    #[arg(long)]
    pub dataset: Option<String>,
    /// Crop box x0:x1,y0:y1,z0:z1 first.
    #[arg(long)]
    pub crop: Option<String>,
    /// Denoisers in order: median1, median2, gaussian:SIGMA, diffusion:ITER[:KAPPA].
    #[arg(long, value_delimiter = ',')]
    pub denoise: Vec<String>,
    /// otsu, multi-otsu:K, manual:T[:T2], hysteresis:LOW:HIGH.
    #[arg(long, default_value = "otsu")]
    pub method: String,
    /// Pore clusters smaller than this many voxels become solid.
    #[arg(long, default_value_t = 0)]
    pub min_cluster: usize,
    /// Pore to keep: all, percolating-x|y|z, faces.
    #[arg(long, default_value = "all")]
    pub keep: String,
    /// Solid not connected to any face becomes pore.
    #[arg(long)]
    pub remove_floating_solid: bool,
    /// Connectivity for the clean-up: 6, 18 or 26.
    #[arg(long, default_value_t = 6)]
    pub connectivity: u32,
    /// Ground-truth labels: report accuracy, Dice per phase and porosity error.
    #[arg(long)]
    pub truth: Option<PathBuf>,
    /// Label map of the truth file.
    #[arg(long)]
    pub truth_labels: Option<String>,
    /// Write PNG previews (middle slices, segmentation outlined on the gray image, and the
    /// histogram with the thresholds marked) here.
    #[arg(long)]
    pub preview: Option<PathBuf>,
    /// Find a cylindrical core along z and crop to the largest box inside it.
    #[arg(long, conflicts_with = "core_mask")]
    pub core_crop: bool,
    /// Find a cylindrical core along z and mask its outside (label 9, "outside core"): the
    /// whole core is kept, and the histogram and porosities are taken inside it.
    #[arg(long)]
    pub core_mask: bool,
    #[arg(long)]
    pub json: bool,
}

pub fn segment(args: SegmentArgs) -> Result<()> {
    let SegmentArgs { input, output, dataset, crop, denoise, method, min_cluster, keep, remove_floating_solid, connectivity, truth, truth_labels, preview, core_crop, core_mask, json } = args;
    let mut gray = ReadArgs { dataset, ..Default::default() }.read(&input)?;
    if let Some(c) = crop {
        let b: CropBox = c.parse().context("--crop")?;
        gray = gray.crop(&b).map_err(|e| anyhow!("--crop: {e}"))?;
    }
    let how = if core_crop { CoreRegion::Crop } else if core_mask { CoreRegion::Mask } else { CoreRegion::Whole };
    let applied = apply_core(&gray, how).with_context(|| input.display().to_string())?;
    let mask = applied.mask();
    let core = match (&applied.core, &applied.cropped) {
        (Some(c), Some((_, b))) => Some(serde_json::json!({ "core": c, "box": [b.x0, b.x1, b.y0, b.y1, b.z0, b.z1] })),
        (Some(c), None) => Some(serde_json::json!({ "core": c, "masked_outside_as_label": rockvox::segment::OUTSIDE_CORE })),
        _ => None,
    };
    if let Some((cropped, _)) = applied.cropped {
        gray = cropped;
    }
    let params = SegmentParams {
        denoise: denoise.iter().map(|d| d.parse().context("--denoise")).collect::<Result<_>>()?,
        method: method.parse().context("--method")?,
        min_pore_cluster: min_cluster,
        keep: keep.parse().context("--keep")?,
        remove_floating_solid,
        connectivity: rockvox::morphology::Connectivity::from_count(connectivity).ok_or_else(|| anyhow!("--connectivity {connectivity}: use 6, 18 or 26"))?,
        core_mask: mask,
        ..Default::default()
    };
    let (labels, rep) = rockvox::progress::step("segmenting", || segment_volume(&gray, &params)).with_context(|| input.display().to_string())?;
    let sc = match truth {
        Some(t) => {
            let map = truth_labels.map(|m| m.parse::<LabelMap>()).transpose().map_err(|e| anyhow!("--truth-labels: {e}"))?;
            let tv = read_volume(&t, &ReadOptions { labels: map, ..Default::default() })?;
            Some(score(&labels, &tv).with_context(|| t.display().to_string())?)
        }
        None => None,
    };
    if let Some(dir) = &preview {
        std::fs::create_dir_all(dir).with_context(|| format!("{}: cannot create", dir.display()))?;
        for axis in [Axis::Z, Axis::X] {
            let img = rockvox::segment::preview(&gray, &labels, axis)?;
            let name = format!("preview_{}.png", format!("{axis:?}").to_lowercase());
            rockvox::io::atomic::write_bytes(&dir.join(name), &rockvox::io::png_slice::png_bytes(&img))?;
        }
        rockvox::io::atomic::write_bytes(&dir.join("histogram.png"), &rockvox::segment::histogram_png(&gray, &rep.thresholds)?)?;
    }
    rockvox::io::write_volume(&output, &labels, &WriteOptions::default())?;
    let doc = serde_json::json!({ "segmentation": rep, "score": sc, "core_crop": core, "output": output.display().to_string() });
    if json {
        println!("{}", serde_json::to_string_pretty(&doc)?);
    } else {
        println!("thresholds {:?}; porosity {:.5} (connected along x {:.5}){}", rep.thresholds, rep.porosity_total, rep.porosity_connected[0], rep.saturation.map(|(w, n)| format!("; S_w {w:.4}, S_nw {n:.4}")).unwrap_or_default());
        if let Some(s) = sc {
            println!("against truth: accuracy {:.5}, porosity error {:+.5}, Dice {:?}", s.accuracy, s.porosity_error, s.dice);
        }
        println!("wrote {}", output.display());
    }
    Ok(())
}
