//! `rockvox bench lbm|color|fines|morphology|segment`: the benchmark programs (each prints its
//! baseline next to its numbers).

use super::*;

/// The rock a flow benchmark times: the labelled image `rock` (with its label map), or else
/// overlapping spheres of `side`³ voxels at φ 0.2. Returns its name and pore mask.
fn bench_rock(rock: Option<&Path>, rock_labels: &str, side: usize) -> Result<(String, ndarray::Array3<bool>)> {
    Ok(match rock {
        Some(p) => {
            let map: LabelMap = rock_labels.parse().map_err(|e| anyhow!("--rock-labels: {e}"))?;
            let v = read_volume(p, &ReadOptions { labels: Some(map), ..Default::default() })?;
            (p.file_name().unwrap().to_string_lossy().into_owned(), rockvox::metrics::pore_mask(&v)?)
        }
        None => {
            let spec = GeneratorSpec::OverlappingSpheres { size: [side; 3], radius: 8.0, porosity: 0.2, seed: 1 };
            let (v, _) = spec.generate(VoxelSize::default()).map_err(|e| anyhow!(e))?;
            (format!("overlapping spheres {side}³, φ 0.2"), rockvox::metrics::pore_mask(&v)?)
        }
    })
}

pub(super) fn bench_color(steps: u64, rock: Option<PathBuf>, rock_labels: &str, pack_size: usize, json: bool) -> Result<()> {
    use rockvox::bench::{color_mlups, stream_triad};
    let threads = rayon::current_num_threads();
    let bw = stream_triad(1 << 26, 5);
    eprintln!("STREAM-like triad: {bw:.1} GB/s ({threads} threads)");
    let spec = GeneratorSpec::OverlappingSpheres { size: [pack_size; 3], radius: 6.0, porosity: 0.4, seed: 1 };
    let (v, _) = spec.generate(VoxelSize::default()).map_err(|e| anyhow!(e))?;
    let pack = rockvox::metrics::pore_mask(&v)?;
    let (name, mask) = bench_rock(rock.as_deref(), rock_labels, 160)?;
    let perc = |m: &ndarray::Array3<bool>| rockvox::morphology::percolating_mask(m.view(), 0, rockvox::morphology::Connectivity::Eighteen, [true; 3]);
    let (pack, mask) = (perc(&pack), perc(&mask));
    let pname = format!("overlapping spheres {pack_size}³, φ 0.4");
    use rockvox::lbm::color_gradient::Relaxation::{Mrt, Trt};
    let mut rows = Vec::new();
    for (case, m) in [(&pname, &pack), (&name, &mask)] {
        for rel in [Mrt, Trt] {
            rows.push(color_mlups::<f32>(case, m, steps, rel));
            rows.push(color_mlups::<f64>(case, m, steps, rel));
        }
    }
    let isa = format!("{:?}", rockvox::lbm::aa_solver::Isa::detect());
    if json {
        println!("{}", serde_json::to_string_pretty(&serde_json::json!({"threads": threads, "isa": isa, "triad_gbs": bw, "timings": rows}))?);
        return Ok(());
    }
    println!("threads {threads}, kernel ISA {isa}, triad bandwidth {bw:.1} GB/s");
    println!("| case | operator | precision | pore nodes | MLUPS | B/update | GB/s | roofline MLUPS | fraction of roofline |");
    println!("|---|---|---|---|---|---|---|---|---|");
    for r in &rows {
        let roof = bw * 1e9 / r.bytes_per_update / 1e6;
        println!("| {} | {} | {} | {} | {:.1} | {:.0} | {:.1} | {:.0} | {:.0} % |", r.case, r.layout, r.precision, r.fluid_nodes, r.mlups, r.bytes_per_update, r.bandwidth_gbs, roof, 100.0 * r.mlups / roof);
    }
    Ok(())
}

#[allow(clippy::too_many_arguments)]
pub(super) fn bench_fines(rock: Option<PathBuf>, rock_labels: &str, voxel_size: &str, field: Option<PathBuf>, particles: usize, diameters: &[String], lengths: f64, json: bool) -> Result<()> {
    use rockvox::transport::deposition_sweep::{scale_to_darcy, sweep, SweepConfig};
    use rockvox::transport::fines_migration::{wall_distance, Medium, TrackConfig};
    let threads = rayon::current_num_threads();
    let ds = diameters.iter().map(|d| rockvox::units::parse_length_m(d).map_err(|e| anyhow!("--diameters '{d}': {e}"))).collect::<Result<Vec<f64>>>()?;
    let mut voxel_m = rockvox::units::parse_length_m(voxel_size).map_err(|e| anyhow!("--voxel-size: {e}"))?;
    let (name, pore) = match &rock {
        Some(p) => {
            let map: LabelMap = rock_labels.parse().map_err(|e| anyhow!("--rock-labels: {e}"))?;
            let v = read_volume(p, &ReadOptions { labels: Some(map), ..Default::default() })?;
            if let Some(m) = rockvox::flow_output::voxel_metres(&v.meta)? {
                voxel_m = m;
            }
            (p.file_name().unwrap().to_string_lossy().into_owned(), rockvox::metrics::pore_mask(&v)?)
        }
        None => {
            let spec = GeneratorSpec::OverlappingSpheres { size: [128; 3], radius: 8.0, porosity: 0.3, seed: 1 };
            let (v, _) = spec.generate(VoxelSize::default()).map_err(|e| anyhow!(e))?;
            ("overlapping spheres 128³, φ 0.3".to_string(), rockvox::metrics::pore_mask(&v)?)
        }
    };
    let t = std::time::Instant::now();
    let (u, flow) = match &field {
        Some(f) => (rockvox::flow_output::read_velocity_field(f)?.velocity, serde_json::json!({"read": f.display().to_string(), "seconds": t.elapsed().as_secs_f64()})),
        None => {
            // `sim perm`'s defaults (τ chosen from the geometry) at a looser tolerance.
            let cfg = rockvox::lbm::permeability::PermOptions { tol: Some(1e-4), precision: Some(rockvox::lbm::permeability::Precision::F32), ..Default::default() }.config()?;
            let (r, f) = rockvox::progress::step("simulating flow", || rockvox::lbm::permeability::permeability_tensor(&pore, &[0], Some(voxel_m), &cfg, true))?;
            (f.expect("fields asked for").velocity, serde_json::json!({"steps": r.axes[0].steps, "mlups": r.axes[0].mlups, "seconds": t.elapsed().as_secs_f64()}))
        }
    };
    if u.dim() != pore.dim() {
        bail!("--field: its shape {:?} differs from the rock's {:?}", u.dim(), pore.dim());
    }
    let u = scale_to_darcy(u.view(), 0, 1e-4)?;
    let wd = wall_distance(pore.view(), voxel_m, [true; 3]);
    let medium = Medium { velocity: u.view(), wall_distance: wd.view(), voxel_m, periodic: [true; 3] };
    let phi = pore.iter().filter(|&&p| p).count() as f64 / pore.len() as f64;
    let grain = rockvox::transport::deposition_sweep::collector_diameter(&pore, voxel_m)?;
    let cfg = SweepConfig { diameters_m: ds, lengths, track: TrackConfig { particles, ..Default::default() }, ..Default::default() };
    let r = sweep(&medium, pore.view(), grain, &cfg)?;
    let rows: Vec<serde_json::Value> = r.points.iter().map(|p| serde_json::json!({
        "diameter_m": p.diameter_m, "particles": particles, "seconds": p.seconds, "particle_steps": p.particle_steps,
        "particle_steps_per_s": p.particle_steps as f64 / p.seconds, "steps_per_particle": p.particle_steps as f64 / particles as f64,
        "deposited_fraction": p.deposited_fraction, "timed_out": p.timed_out,
    })).collect();
    if json {
        println!("{}", serde_json::to_string_pretty(&serde_json::json!({"case": name, "shape": pore.dim(), "voxel_m": voxel_m, "threads": threads, "flow": flow, "lengths": lengths, "timings": rows}))?);
        return Ok(());
    }
    println!("{name}: {} voxels, φ {phi:.3}, voxel {:.3} µm, {threads} threads; flow field {:.1} s; passed after {lengths} sample lengths", pore.len(), voxel_m * 1e6, flow["seconds"].as_f64().unwrap_or(0.0));
    println!("| d_p (µm) | particles | s | particle-steps | particle-steps/s | steps/particle | deposited |");
    println!("|---|---|---|---|---|---|---|");
    for (p, row) in r.points.iter().zip(&rows) {
        println!("| {:.3} | {particles} | {:.2} | {:.3e} | {:.3e} | {:.0} | {:.1} % |", p.diameter_m * 1e6, p.seconds, p.particle_steps as f64, row["particle_steps_per_s"].as_f64().unwrap(), row["steps_per_particle"].as_f64().unwrap(), 100.0 * p.deposited_fraction);
    }
    Ok(())
}

pub(super) fn bench_lbm(box_size: usize, steps: u64, rock: Option<PathBuf>, rock_labels: &str, converge: bool, json: bool) -> Result<()> {
    use rockvox::bench::{lbm_mlups, stream_triad};
    // The dense layout is timed only in a build with `--features dense-reference`.
    #[cfg(feature = "dense-reference")]
    let dense = |rows: &mut Vec<rockvox::bench::LbmTiming>, name: &str, m: &ndarray::Array3<bool>, f64_too: bool| {
        rows.push(rockvox::bench::lbm_mlups_dense::<f32>(name, m, steps));
        if f64_too {
            rows.push(rockvox::bench::lbm_mlups_dense::<f64>(name, m, steps));
        }
    };
    #[cfg(not(feature = "dense-reference"))]
    let dense = |_: &mut Vec<rockvox::bench::LbmTiming>, _: &str, _: &ndarray::Array3<bool>, _: bool| {};
    let threads = rayon::current_num_threads();
    let bw = stream_triad(1 << 26, 5);
    eprintln!("STREAM-like triad: {bw:.1} GB/s ({threads} threads)");
    let mut rows = Vec::new();
    let boxm = ndarray::Array3::from_elem((box_size, box_size, box_size), true);
    rows.push(lbm_mlups::<f32>(&format!("empty box {box_size}³"), &boxm, steps));
    rows.push(lbm_mlups::<f64>(&format!("empty box {box_size}³"), &boxm, steps));
    dense(&mut rows, &format!("empty box {box_size}³"), &boxm, true);
    drop(boxm);
    let (name, mask) = bench_rock(rock.as_deref(), rock_labels, 200)?;
    // Time only the percolating pore space, as a permeability run stores it.
    let fluid = rockvox::morphology::percolating_mask(mask.view(), 0, rockvox::morphology::Connectivity::Eighteen, [true; 3]);
    rows.push(lbm_mlups::<f32>(&name, &fluid, steps));
    rows.push(lbm_mlups::<f64>(&name, &fluid, steps));
    // MRT, the colour model's one-fluid reference operator, on the rock only.
    rows.push(rockvox::bench::lbm_mlups_mrt::<f32>(&name, &fluid, steps));
    rows.push(rockvox::bench::lbm_mlups_mrt::<f64>(&name, &fluid, steps));
    dense(&mut rows, &name, &fluid, false);
    let mut conv = None;
    if converge {
        // The settings `sim perm` uses by default (τ from the geometry).
        let cfg = rockvox::lbm::permeability::PermOptions::default().config()?;
        let t = std::time::Instant::now();
        let (r, _) = rockvox::lbm::permeability::permeability_tensor(&mask, &[0], None, &cfg, false)?;
        conv = Some(serde_json::json!({"case": name, "seconds_total": t.elapsed().as_secs_f64(), "tau": r.config.operator.tau(), "run": r.axes[0]}));
    }
    let isa = format!("{:?}", rockvox::lbm::aa_solver::Isa::detect());
    if json {
        println!("{}", serde_json::to_string_pretty(&serde_json::json!({"threads": threads, "isa": isa, "triad_gbs": bw, "timings": rows, "converged_run": conv}))?);
        return Ok(());
    }
    println!("threads {threads}, kernel ISA {isa}, triad bandwidth {bw:.1} GB/s");
    println!("| case | layout | precision | fluid nodes | table rows that are runs | MLUPS | B/update | GB/s | roofline MLUPS | fraction of roofline |");
    println!("|---|---|---|---|---|---|---|---|---|---|");
    for r in &rows {
        let roof = bw * 1e9 / r.bytes_per_update / 1e6;
        let runs = r.run_fraction.map_or("—".to_string(), |f| format!("{:.0} %", 100.0 * f));
        println!("| {} | {} | {} | {} | {runs} | {:.1} | {:.0} | {:.1} | {:.0} | {:.0} % |", r.case, r.layout, r.precision, r.fluid_nodes, r.mlups, r.bytes_per_update, r.bandwidth_gbs, roof, 100.0 * r.mlups / roof);
    }
    if let Some(c) = conv {
        println!(
            "converged permeability of {}: {:.1} s total, {} steps, {:.1} MLUPS, TRT τ {:.3} (chosen from the geometry)",
            c["case"], c["seconds_total"].as_f64().unwrap_or(0.0), c["run"]["steps"], c["run"]["mlups"].as_f64().unwrap_or(0.0), c["tau"].as_f64().unwrap_or(f64::NAN)
        );
    }
    Ok(())
}

pub(super) fn bench_morphology(size: usize, input: Option<PathBuf>, labels: Option<String>, save_npy: Option<PathBuf>, reps: usize, invasion_only: bool, json: bool) -> Result<()> {
    use rockvox::bench::time_op;
    use rockvox::morphology::{distance::squared_distance, drainage::Face, thickness::{local_thickness, Radii}};
    let (name, pore) = match input {
        Some(p) => {
            let read = ReadArgs { labels, ..Default::default() };
            let v = read.read(&p)?;
            (p.display().to_string(), rockvox::metrics::pore_mask(&v)?)
        }
        None => {
            let spec = GeneratorSpec::Blobs { size: [size; 3], porosity: 0.6, blobiness: 1.0, periodic: false, seed: 7 };
            let (v, _) = spec.generate(VoxelSize::default()).map_err(|e| anyhow!(e))?;
            (format!("blobs {size}³, porosity 0.6"), rockvox::metrics::pore_mask(&v)?)
        }
    };
    if let Some(p) = save_npy {
        let v = Volume::new(rockvox::io::VoxelData::U8(pore.mapv(u8::from)), Default::default());
        rockvox::io::write_volume(&p, &v, &WriteOptions::default())?;
    }
    let solid = pore.mapv(|p| !p);
    let mut rows = Vec::new();
    let (t, d2) = time_op("edt (squared, exact)", reps, || squared_distance(solid.view(), [1.0; 3], [false; 3]));
    rows.push(t);
    if !invasion_only {
        bench_thickness_and_sweep(&pore, &solid, &d2, reps, &mut rows);
    }
    let (t, inv) = time_op("drainage invasion sequence from x- (from the distance map)", reps, || rockvox::morphology::invasion::drainage_sequence(pore.view(), &d2, &[Face::XMin], None));
    rows.push(t);
    eprintln!("invasion: {} steps that invade voxels", inv.nonempty_steps());
    drop(inv);
    let (t, _) = time_op("drainage invasion sequence from x-, trapping at x+ (from the distance map)", reps, || {
        let mut s = rockvox::morphology::invasion::drainage_sequence(pore.view(), &d2, &[Face::XMin], None);
        s.trap(&[Face::XMax]);
        s
    });
    rows.push(t);
    let lt = local_thickness(pore.view(), &d2, Radii::Exact, [false; 3]);
    let (t, _) = time_op("imbibition invasion sequence from x-, trapping at x+ (from the exact local thickness)", reps, || {
        let mut s = rockvox::morphology::invasion::imbibition_sequence(pore.view(), &lt, &[Face::XMin], None);
        s.trap(&[Face::XMax]);
        s
    });
    rows.push(t);
    drop(lt);
    if !invasion_only {
        let (t, sk) = time_op("skeleton (Lee thinning)", reps.min(2), || rockvox::morphology::skeleton::skeletonize(pore.view()));
        rows.push(t);
        eprintln!("skeleton: {} voxels", sk.iter().filter(|&&v| v).count());
        let dist = d2.mapv(f32::sqrt);
        let (t, net) = time_op("pore network from the skeleton (bodies, throats)", reps, || rockvox::morphology::network::pore_network(&sk, &dist));
        rows.push(t);
        eprintln!("network: {} bodies, {} throats", net.bodies.len(), net.throats.len());
    }
    if json {
        println!("{}", serde_json::to_string_pretty(&serde_json::json!({"case": name, "threads": rayon::current_num_threads(), "timings": rows}))?);
        return Ok(());
    }
    println!("{name}, {} threads, best of {reps}", rayon::current_num_threads());
    println!("| operation | time (s) | peak RSS (MiB) |\n|---|---|---|");
    for r in rows {
        println!("| {} | {:.3} | {} |", r.op, r.seconds, r.peak_rss_mib.map(|m| format!("{m:.0}")).unwrap_or("—".into()));
    }
    Ok(())
}

pub(super) fn bench_thickness_and_sweep(pore: &ndarray::Array3<bool>, solid: &ndarray::Array3<bool>, d2: &ndarray::Array3<f32>, reps: usize, rows: &mut Vec<rockvox::bench::OpTiming>) {
    use rockvox::bench::time_op;
    use rockvox::morphology::{distance::squared_distance, drainage::{drainage, Face}, thickness::{local_thickness, Radii}};
    let (t, _) = time_op("local thickness, integer radii (from the distance map)", reps, || local_thickness(pore.view(), d2, Radii::Integer, [false; 3]));
    rows.push(t);
    let (t, _) = time_op("local thickness, integer radii (distance map included)", reps, || {
        let d = squared_distance(solid.view(), [1.0; 3], [false; 3]);
        local_thickness(pore.view(), &d, Radii::Integer, [false; 3])
    });
    rows.push(t);
    let (t, _) = time_op("local thickness, exact radii (from the distance map)", reps, || local_thickness(pore.view(), d2, Radii::Exact, [false; 3]));
    rows.push(t);
    let (t, _) = time_op("drainage from x-, integer radii (distance map included)", reps, || {
        let d = squared_distance(solid.view(), [1.0; 3], [false; 3]);
        drainage(pore.view(), &d, &[Face::XMin])
    });
    rows.push(t);
}

pub(super) fn bench_segment(size: usize, save_npy: Option<PathBuf>, reps: usize) -> Result<()> {
    use rockvox::bench::time_op;
    use rockvox::segment::{denoise::median, histogram, threshold::{multi_otsu, otsu}};
    let spec = GeneratorSpec::Blobs { size: [size; 3], porosity: 0.3, blobiness: 0.5, periodic: false, seed: 7 };
    let (t, _) = spec.generate(VoxelSize::default()).map_err(|e| anyhow!(e))?;
    let p = CtParams { snr: 8.0, blur_sigma: 0.8, seed: 1, output: SampleType::U16, ..Default::default() };
    let g = synthetic_ct(t.label_data()?, &p).map_err(|e| anyhow!(e))?;
    drop(t);
    let rockvox::io::VoxelData::U16(u) = g else { unreachable!() };
    if let Some(path) = save_npy {
        rockvox::io::write_volume(&path, &Volume::new(rockvox::io::VoxelData::U16(u.clone()), Default::default()), &WriteOptions::default())?;
    }
    // The pipeline keeps a u16 scan as u16 through the median and the thresholds.
    let a = u;
    let mut rows = Vec::new();
    let (r, _) = time_op("median, 3×3×3 cube (u16)", reps, || median(&a, 1));
    rows.push(r);
    let (r, thr) = time_op("Otsu (histogram of 256 bins included)", reps, || {
        let h = histogram(&a, 256).unwrap();
        h.upper_edge(otsu(&h).unwrap())
    });
    rows.push(r);
    let (r, _) = time_op("multi-Otsu, 3 classes (histogram included)", reps, || {
        let h = histogram(&a, 256).unwrap();
        multi_otsu(&h, 3).unwrap()
    });
    rows.push(r);
    let pore = a.mapv(|v| (v as f64) <= thr);
    drop(a);
    for (name, conn) in [("labelling, 6-connected", rockvox::morphology::Connectivity::Six), ("labelling, 26-connected", rockvox::morphology::Connectivity::TwentySix)] {
        let (r, c) = time_op(name, reps, || rockvox::morphology::label(pore.view(), conn, [false; 3]));
        eprintln!("{name}: {} components", c.count);
        rows.push(r);
    }
    println!("u16 CT {size}³ (blobs φ 0.3, SNR 8), {} threads", rayon::current_num_threads());
    println!("| operation | time (s) | peak RSS (MiB) |\n|---|---|---|");
    for r in rows {
        println!("| {} | {:.3} | {} |", r.op, r.seconds, r.peak_rss_mib.map(|m| format!("{m:.0}")).unwrap_or("—".into()));
    }
    Ok(())
}

pub(super) fn bench_dem(grains: &[usize], ratio: &[f64], steps: u64, json: bool) -> Result<()> {
    let mut rows = Vec::new();
    if !json {
        println!("{:>8} {:>6} {:>7} {:>8} {:>14} {:>6} {:>16} {:>8}", "grains", "ratio", "steps", "s", "grain-steps/s", "Z", "contact-steps/s", "rebuilds");
    }
    for &n in grains {
        for &r in ratio {
            let t = rockvox::bench::dem_throughput(n, r, steps).map_err(anyhow::Error::msg)?;
            if !json {
                println!("{:>8} {:>6} {:>7} {:>8.2} {:>14.3e} {:>6.2} {:>16.3e} {:>8}", t.grains, t.size_ratio, t.steps, t.seconds, t.grain_steps_per_s, t.contacts_per_grain, t.contact_steps_per_s, t.list_rebuilds);
            }
            rows.push(t);
        }
    }
    if json {
        println!("{}", serde_json::to_string_pretty(&rows)?);
    }
    Ok(())
}

#[derive(clap::Args)]
pub(crate) struct ScalingArgs {
    /// Edge of the cubic sample, voxels.
    #[arg(long, default_value_t = 2000)]
    size: usize,
    #[arg(long, default_value_t = 0.2)]
    porosity: f64,
    /// Single-phase pore-MLUPS of one rank (one core); default: Berea 400³, f32, 2 ranks of one
    /// thread on this 2-core machine, per rank.
    #[arg(long, default_value_t = 33.6)]
    mlups_per_rank: f64,
    /// Halo bytes one rank sends per step per voxel of each interface (f32); default: Berea
    /// 400³ on 2 ranks.
    #[arg(long, default_value_t = 2.15)]
    halo_bytes_per_area: f64,
    /// Steps to a converged k (Berea 400³, extrapolated, tol 1e-5: 6 100).
    #[arg(long, default_value_t = 6100)]
    steps_k: u64,
    /// Colour-model pore-MLUPS of one rank (f32 MRT, `bench color` on Berea 400³, per core).
    #[arg(long, default_value_t = 16.3)]
    color_mlups_per_rank: f64,
    /// Steps to one steady relative-permeability point (10⁴–10⁵ measured on packs).
    #[arg(long, default_value_t = 50_000)]
    steps_point: u64,
    /// Network bandwidth per rank, GB/s, and latency per message, µs.
    #[arg(long, default_value_t = 25.0)]
    bandwidth_gbs: f64,
    #[arg(long, default_value_t = 2.0)]
    latency_us: f64,
    #[arg(long, value_delimiter = ',', default_value = "1,8,64,125,250,500,1000")]
    ranks: Vec<usize>,
    #[arg(long)]
    json: bool,
}

pub(super) fn bench_scaling(a: ScalingArgs) -> Result<()> {
    use rockvox::lbm::scaling_model::ScalingModel;
    let area = (a.size * a.size) as f64;
    let nodes = a.porosity * area * a.size as f64;
    let single = ScalingModel { pore_nodes: nodes, layers: a.size, area, mlups_per_rank: a.mlups_per_rank, halo_bytes_per_area: a.halo_bytes_per_area, bandwidth: a.bandwidth_gbs * 1e9, latency: a.latency_us * 1e-6, check_interval: 100 };
    // The colour model's halo, were it cut the same way: the D3Q19 links, the two D3Q7
    // lattices' one link per site and side (2/5 of the D3Q19 links), and φ of the boundary layer.
    let color = ScalingModel { mlups_per_rank: a.color_mlups_per_rank, halo_bytes_per_area: a.halo_bytes_per_area * 1.4 + 4.0 * a.porosity, ..single.clone() };
    let rows: Vec<serde_json::Value> = a
        .ranks
        .iter()
        .map(|&p| {
            let (s, c) = (single.step(p), color.step(p));
            // Weak scaling: each rank keeps the nodes of a 200-layer slab of this cross-section.
            let weak = single.step_with(p, a.porosity * area * 200.0);
            serde_json::json!({
                "ranks": s.ranks, "step_s": s.total(), "compute_s": s.compute, "halo_s": s.halo, "efficiency": single.efficiency(p),
                "weak_efficiency": weak.compute / weak.total(),
                "k_hours": s.total() * a.steps_k as f64 / 3600.0, "relperm_point_hours": c.total() * a.steps_point as f64 / 3600.0,
                "memory_per_rank_gb": nodes / s.ranks as f64 * 146.0 / 1e9,
            })
        })
        .collect();
    if a.json {
        println!("{}", serde_json::to_string_pretty(&serde_json::json!({ "model": single, "color_model": color, "rows": rows }))?);
        return Ok(());
    }
    println!("{}³ at porosity {} ({:.2e} pore nodes), {} GB/s, {} µs; single-phase {} MLUPS per rank, colour {}", a.size, a.porosity, nodes, a.bandwidth_gbs, a.latency_us, a.mlups_per_rank, a.color_mlups_per_rank);
    println!("{:>6} {:>10} {:>10} {:>8} {:>8} {:>12} {:>14} {:>10}", "ranks", "step (s)", "halo (s)", "eff.", "weak", "k (h)", "relperm pt (h)", "GB/rank");
    for r in &rows {
        let f = |k: &str| r[k].as_f64().unwrap();
        println!("{:>6} {:>10.3e} {:>10.3e} {:>8.3} {:>8.4} {:>12.2} {:>14.1} {:>10.2}", r["ranks"].as_u64().unwrap(), f("step_s"), f("halo_s"), f("efficiency"), f("weak_efficiency"), f("k_hours"), f("relperm_point_hours"), f("memory_per_rank_gb"));
    }
    Ok(())
}
