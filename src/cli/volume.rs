//! `rockvox info`, `convert`, `generate` and `run`: a volume's facts, format conversion, the synthetic geometries and whole scenes.

use super::*;

pub(super) fn info(file: &Path, read: &ReadArgs, json: bool) -> Result<()> {
    let vol = read.read(file)?;
    let [nz, ny, nx] = vol.shape();
    let hist = rockvox::metrics::histogram(&vol.data, 64);
    let (lo, hi) = vol.data.min_max();
    let mut out = serde_json::json!({
        "file": file.display().to_string(),
        "shape_xyz": [nx, ny, nz],
        "sample_type": vol.data.sample_type(),
        "bytes": vol.data.len() * vol.data.sample_type().bytes(),
        "min": lo, "max": hi,
        "metadata": vol.meta,
        "histogram": hist,
    });
    let porosity = if vol.is_labels() {
        let mask = rockvox::metrics::pore_mask(&vol)?;
        let comps = rockvox::metrics::pore_components(&mask);
        let p = rockvox::metrics::porosity(&vol, &comps)?;
        out["porosity"] = serde_json::to_value(&p)?;
        Some(p)
    } else {
        None
    };
    if json {
        println!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(());
    }
    println!("file         {}", file.display());
    println!("shape        {nx} × {ny} × {nz} (x × y × z), {}", vol.data.sample_type());
    println!("voxel size   {}", vol.meta.voxel_size);
    println!("origin       {:?} {}", vol.meta.origin, vol.meta.voxel_size.unit);
    println!("range        {lo} – {hi}");
    if hist.non_finite > 0 {
        println!("non-finite   {} samples (NaN/Inf)", hist.non_finite);
    }
    match &vol.meta.legend {
        Some(l) => {
            let s: Vec<String> = l.0.iter().map(|(k, p)| format!("{k}={}", p.name())).collect();
            println!("legend       {}", s.join(", "));
        }
        None => println!("legend       none (gray volume{})", if matches!(vol.data, rockvox::io::VoxelData::U8(_)) { "; give --labels to read it as labels" } else { "" }),
    }
    if let Some(src) = &vol.meta.provenance.source {
        println!("source       {src}");
    }
    for op in &vol.meta.provenance.operations {
        println!("operation    {op}");
    }
    // A compact histogram: the most populated values for u8, else 8 coarse bins.
    if let rockvox::io::VoxelData::U8(_) = vol.data {
        let mut v: Vec<(usize, u64)> = hist.counts.iter().copied().enumerate().filter(|(_, c)| *c > 0).collect();
        v.sort_by_key(|&(_, c)| std::cmp::Reverse(c));
        let s: Vec<String> = v.iter().take(8).map(|(k, c)| format!("{k}: {c}")).collect();
        println!("values       {}{}", s.join(", "), if v.len() > 8 { format!(" (+{} more)", v.len() - 8) } else { String::new() });
    } else {
        let w = hist.counts.len() / 8;
        let s: Vec<String> = (0..8).map(|i| hist.counts[i * w..(i + 1) * w].iter().sum::<u64>().to_string()).collect();
        println!("histogram    8 bins over the range: {}", s.join(" "));
    }
    if let Some(p) = porosity {
        println!("porosity     {:.5} total; connected along x, y, z: {:.5}, {:.5}, {:.5}", p.total, p.connected[0], p.connected[1], p.connected[2]);
    }
    Ok(())
}

pub(super) fn generate(kind: GenKind, output: Option<PathBuf>, voxel_size: Option<String>, json: bool) -> Result<()> {
    let vs = voxel_size_arg(&voxel_size)?;
    let output = output.ok_or_else(|| anyhow!("give the output file with -o FILE (e.g. -o pack.tif)"))?;
    let (vol, info) = match kind {
        GenKind::Ct { labels_file, labels, dataset, snr, blur, rings, beam_hardening, levels, out_dtype: dtype, seed } => {
            let read = ReadArgs { labels, dataset, ..Default::default() };
            let lv = read.read(&labels_file)?;
            let labels = lv.label_data().with_context(|| labels_file.display().to_string())?;
            let mut p = CtParams { snr, blur_sigma: blur, ring_amplitude: rings, beam_hardening, output: dtype, seed, ..Default::default() };
            if let Some(l) = levels {
                p.levels = l
                    .split(',')
                    .map(|kv| {
                        let (k, v) = kv.split_once('=').ok_or_else(|| anyhow!("--levels item '{kv}' must be LABEL=LEVEL"))?;
                        Ok((k.trim().parse::<u8>()?, v.trim().parse::<f32>()?))
                    })
                    .collect::<Result<_>>()?;
            }
            let g = rockvox::progress::step("making CT image", || synthetic_ct(labels, &p)).map_err(|e| anyhow!(e))?;
            let mut meta = lv.meta.clone();
            meta.legend = None;
            meta.provenance.operations.push(format!("synthetic-ct snr={snr} blur={blur} rings={rings} beam_hardening={beam_hardening} seed={seed}"));
            if let Some(vs) = vs {
                meta.voxel_size = vs;
            }
            (Volume::new(g, meta), None)
        }
        GenKind::DemPack { file, supersample } => {
            let um = match vs {
                Some(v) => v.metres().map(|m| m[0] * 1e6).ok_or_else(|| anyhow!("--voxel-size needs a physical unit for a DEM pack, e.g. 10um"))?,
                None => bail!("generate dem-pack needs --voxel-size (e.g. 10um)"),
            };
            let (rows, bx) = rockvox::io::sphere_list::read_csv(&file)?;
            let bx = bx.ok_or_else(|| anyhow!("{}: no '# box_mm' line; write snapshots with rockvox pack, or add '# box_mm X Y Z periodic 1 1 0'", file.display()))?;
            let (v, i) = rockvox::progress::step("voxelizing", || rockvox::generate::dem_pack::voxelize_pack(&rows, &bx, um, supersample)).map_err(|e| anyhow!("{}: {e}", file.display()))?;
            (v, Some(i))
        }
        other => {
            let spec = match other {
                GenKind::Slit { aperture, length, width } => GeneratorSpec::Slit { aperture, length, width, wall: 1 },
                GenKind::Duct { side, length } => GeneratorSpec::Duct { side, length, wall: 1 },
                GenKind::Tube { radius, length } => GeneratorSpec::Tube { radius: voxels(&radius, vs)?, length, wall: 1 },
                GenKind::SphereArray { lattice, cell, cells, radius, solid_fraction, supersample } => GeneratorSpec::SphereArray {
                    lattice,
                    cell,
                    cells: parse_xyz(&cells, "--cells")?,
                    radius: radius.map(|r| voxels(&r, vs)).transpose()?,
                    solid_fraction,
                    supersample,
                },
                GenKind::RandomPack { size, porosity, diameters, walled, seed, supersample } => GeneratorSpec::RandomPack {
                    size: parse_xyz(&size, "--size")?,
                    porosity,
                    diameters: parse_diameters(&diameters, vs)?,
                    periodic: !walled,
                    seed,
                    max_attempts: 20_000,
                    supersample,
                },
                GenKind::OverlappingSpheres { size, radius, porosity, seed } => {
                    GeneratorSpec::OverlappingSpheres { size: parse_xyz(&size, "--size")?, radius: voxels(&radius, vs)?, porosity, seed }
                }
                GenKind::Blobs { size, porosity, blobiness, non_periodic, seed } => {
                    GeneratorSpec::Blobs { size: parse_xyz(&size, "--size")?, porosity, blobiness, periodic: !non_periodic, seed }
                }
                GenKind::Ct { .. } | GenKind::DemPack { .. } => unreachable!(),
            };
            let (v, i) = rockvox::progress::step("generating", || spec.generate(vs.unwrap_or_default())).map_err(|e| anyhow!("generate {}: {e}", spec.name()))?;
            (v, Some(i))
        }
    };
    rockvox::progress::step("writing", || rockvox::io::write_volume(&output, &vol, &WriteOptions::default()))?;
    let [nz, ny, nx] = vol.shape();
    let porosity = if vol.is_labels() { Some(vol.porosity()?) } else { None };
    if json {
        println!("{}", serde_json::to_string_pretty(&serde_json::json!({
            "file": output.display().to_string(), "shape_xyz": [nx, ny, nz], "porosity": porosity, "generated": info,
        }))?);
    } else {
        print!("wrote {} ({nx} × {ny} × {nz}, {})", output.display(), vol.data.sample_type());
        if let Some(p) = porosity {
            print!(", porosity {p:.5}");
        }
        if let Some(a) = info.as_ref().and_then(|i| i.analytic_porosity) {
            print!(" (continuum {a:.5})");
        }
        println!();
    }
    Ok(())
}

/// `rockvox convert`.
#[derive(Args)]
pub(super) struct ConvertArgs {
    pub(super) input: PathBuf,
    pub(super) output: PathBuf,
    #[command(flatten)]
    pub(super) read: ReadArgs,
    /// Crop box x0:x1,y0:y1,z0:z1 (voxels, half-open).
    #[arg(long)]
    pub(super) crop: Option<String>,
    /// TIFF compression: none, lzw, deflate, packbits.
    #[arg(long, default_value = "none")]
    pub(super) compression: TiffCompression,
    /// PNG output: the slice to draw, AXIS:INDEX (default: middle z).
    #[arg(long)]
    pub(super) slice: Option<String>,
    /// PNG output: gray, viridis or labels.
    #[arg(long, default_value = "gray")]
    pub(super) colormap: Colormap,
    /// HDF5 output dataset path.
    #[arg(long)]
    pub(super) out_dataset: Option<String>,
}

pub(super) fn convert(a: ConvertArgs) -> Result<()> {
    let ConvertArgs { input, output, read, crop, compression, slice, colormap, out_dataset } = a;
    let mut vol = read.read(&input)?;
    if let Some(c) = crop {
        let b: CropBox = c.parse().context("--crop")?;
        vol = vol.crop(&b).map_err(|e| anyhow!("--crop: {e}"))?;
    }
    let png_slice = match slice {
        Some(s) => {
            let (a, i) = s.split_once(':').ok_or_else(|| anyhow!("--slice '{s}' must be AXIS:INDEX, e.g. z:40"))?;
            Some((a.parse::<Axis>().map_err(|e| anyhow!(e))?, i.parse::<usize>().map_err(|_| anyhow!("--slice index '{i}'"))?))
        }
        None => None,
    };
    vol.record(format!("convert {} -> {}", input.display(), output.display()));
    let opts = WriteOptions { tiff_compression: compression, dataset: out_dataset, png_slice, colormap };
    rockvox::progress::step("writing", || rockvox::io::write_volume(&output, &vol, &opts))?;
    Ok(())
}

/// `rockvox run`.
#[derive(Args)]
pub(super) struct RunArgs {
    pub(super) scene: Option<PathBuf>,
    /// Output folder (overrides the scene's).
    #[arg(short, long)]
    pub(super) output: Option<PathBuf>,
    /// Print the default scene and exit.
    #[arg(long)]
    pub(super) print_default: bool,
    #[arg(long)]
    pub(super) json: bool,
}

pub(super) fn run(a: RunArgs) -> Result<()> {
    let RunArgs { scene, output, print_default, json } = a;
    if print_default {
        print!("{}", rockvox::scene::DEFAULT_SCENE);
        return Ok(());
    }
    let (text, origin, base) = match &scene {
        Some(p) => (
            std::fs::read_to_string(p).map_err(|e| anyhow!("{}: {e}", p.display()))?,
            p.display().to_string(),
            p.parent().map(Path::to_path_buf).unwrap_or_default(),
        ),
        None => (rockvox::scene::DEFAULT_SCENE.to_string(), "default scene".to_string(), PathBuf::from(".")),
    };
    let sc = rockvox::scene::Scene::parse(&text, &origin)?;
    let t = std::time::Instant::now();
    let (report, folder) = rockvox::scene::run_scene(&sc, &base, output.as_deref())?;
    if json {
        println!("{}", serde_json::to_string_pretty(&serde_json::Value::Object(report.json.clone()))?);
    } else {
        println!("{}: report written to {} in {:.1} s", report.title, folder.join("report.html").display(), t.elapsed().as_secs_f64());
        if let Some(p) = report.json.get("porosity") {
            println!("porosity {:.4} (connected along x {:.4})", p["total"].as_f64().unwrap_or(f64::NAN), p["connected"][0].as_f64().unwrap_or(f64::NAN));
        }
    }
    Ok(())
}
