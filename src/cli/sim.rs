//! `rockvox sim perm|color|relperm`: the flow commands over the lattice library.

use super::*;

/// The solid fraction of `--gray` by `--gray-levels`, with the file's name for messages.
pub(super) fn gray_image(gray: Option<&Path>, levels: Option<&str>) -> Result<Option<(PathBuf, ndarray::Array3<f32>)>> {
    let (g, l) = match (gray, levels) {
        (None, None) => return Ok(None),
        (Some(g), Some(l)) => (g, l),
        (Some(_), None) => bail!("--gray needs --gray-levels PORE:SOLID, the gray levels of pure pore and pure solid (e.g. 40:200)"),
        (None, Some(_)) => bail!("--gray-levels needs --gray FILE, the gray image the labels came from"),
    };
    let (a, b) = l.split_once(':').ok_or_else(|| anyhow!("--gray-levels '{l}' must be PORE:SOLID, e.g. 40:200"))?;
    let p = |t: &str| t.trim().parse::<f64>().map_err(|_| anyhow!("--gray-levels '{l}': '{t}' is not a number"));
    let v = read_volume(g, &ReadOptions::default())?;
    // The macro expands for every voxel type, f32 among them.
    #[allow(clippy::unnecessary_cast)]
    let f = rockvox_io::with_data!(&v.data, a => a.mapv(|x| x as f32));
    let s = rockvox::analysis::resolution::solid_fraction(f.view(), p(a)?, p(b)?).map_err(|e| anyhow!("--gray-levels: {e}"))?;
    Ok(Some((g.to_path_buf(), s)))
}

#[allow(clippy::too_many_arguments)]
pub(super) fn sim_perm(
    file: &Path,
    read: &ReadArgs,
    opts: &rockvox::lbm::permeability::PermOptions,
    checkpoint_every: (f64, Option<u64>),
    resume: bool,
    refine: &[usize],
    gray: Option<(PathBuf, ndarray::Array3<f32>)>,
    output: &Path,
    json: bool,
) -> Result<()> {
    rockvox::analysis::resolution::check_factors(refine).map_err(|e| anyhow!("--refine: {e}"))?;
    let axes = opts.axes()?;
    let cfg = opts.config()?;
    let world = super::ranks::World::get()?;
    if world.comm().size() > 1 && !refine.is_empty() {
        bail!("--refine runs its refined lattices on one process: leave it out under mpirun, or run the study without mpirun");
    }
    // Under mpirun each rank reads only its own layers where the format can be read so (the
    // gray walls need the whole gray image, so they read whole).
    let per_rank = if world.comm().size() > 1 && gray.is_none() {
        match rockvox::pore_layers::FilePoreLayers::open(file, &read.options()?) {
            Ok(f) => Some(f),
            Err(e) => {
                if world.comm().rank() == 0 {
                    eprintln!("note: every rank reads the whole image ({e})");
                }
                None
            }
        }
    } else {
        None
    };
    let (meta, mask) = match &per_rank {
        Some(f) => {
            let mut m = f.meta().clone();
            if let Some(vs) = voxel_size_arg(&read.voxel_size)? {
                m.voxel_size = vs;
            }
            (m, None)
        }
        None => {
            let vol = read.read(file)?;
            let mask = rockvox::metrics::pore_mask(&vol).with_context(|| file.display().to_string())?;
            (vol.meta, Some(mask))
        }
    };
    let voxel_m = rockvox::flow_output::voxel_metres(&meta)?;
    if let (Some((g, s)), Some(mask)) = (&gray, &mask) {
        if s.dim() != mask.dim() {
            bail!("--gray {}: its shape {:?} (z, y, x) differs from {}'s {:?}; give the gray image the labels were segmented from", g.display(), s.dim(), file.display(), mask.dim());
        }
    }
    let input: &dyn rockvox::lbm::slab_input::PoreLayers = match (&per_rank, &mask) {
        (Some(f), _) => f,
        (None, Some(m)) => m,
        (None, None) => unreachable!("one of the two inputs is read"),
    };
    let created = !output.exists();
    std::fs::create_dir_all(output).with_context(|| format!("{}: cannot create the output folder", output.display()))?;
    let result = world.run(|comm| sim_perm_into(output, file, &meta, input, mask.as_ref(), voxel_m, &axes, cfg, opts, checkpoint_every, resume, refine, gray.as_ref().map(|g| &g.1), json, comm));
    if result.is_err() && created && world.comm().rank() == 0 {
        // Nothing partial: a folder this run made is removed when the run fails before writing.
        if std::fs::read_dir(output).map(|mut d| d.next().is_none()).unwrap_or(false) {
            let _ = std::fs::remove_dir(output);
        }
    }
    result
}

#[allow(clippy::too_many_arguments)]
pub(super) fn sim_perm_into(
    output: &Path,
    file: &Path,
    meta: &rockvox_io::Metadata,
    input: &dyn rockvox::lbm::slab_input::PoreLayers,
    whole: Option<&ndarray::Array3<bool>>,
    voxel_m: Option<f64>,
    axes: &[usize],
    mut cfg: rockvox::lbm::permeability::PermeabilityConfig,
    opts: &rockvox::lbm::permeability::PermOptions,
    checkpoint_every: (f64, Option<u64>),
    resume: bool,
    refine: &[usize],
    solid: Option<&ndarray::Array3<f32>>,
    json: bool,
    comm: &dyn rockvox::lbm::communicator::Communicator,
) -> Result<()> {
    use rockvox::lbm::geometry::{PartialVolumeWalls, WallDistance};
    use rockvox::lbm::permeability::{permeability_tensor_reporting, CheckpointConfig};
    let (checkpoint_minutes, checkpoint_steps) = checkpoint_every;
    if checkpoint_minutes > 0.0 || checkpoint_steps.is_some() || resume {
        cfg.checkpoint = Some(CheckpointConfig { path: output.join("checkpoint"), every_s: checkpoint_minutes.max(0.01) * 60.0, every_steps: checkpoint_steps, resume });
    }
    let want_fields = !opts.fields.is_empty();
    // The per-node flux feeds the pore widths, which need the whole image.
    cfg.node_flux = whole.is_some();
    // Lateral walls (--walls) meet no solid voxel of the image across the edge, so they keep
    // halfway bounce-back with the image wrapping too.
    let periodic = [true; 3];
    let pv = solid.map(|s| PartialVolumeWalls::new(s.view(), periodic));
    // A terminal shows a spinner; a log gets the latest check every few minutes, from the first
    // rank.
    let log = !std::io::IsTerminal::is_terminal(&std::io::stderr()) && comm.rank() == 0;
    let last_said = std::cell::Cell::new(std::time::Instant::now());
    let say = |c: &rockvox::lbm::permeability::CheckProgress| {
        if log && last_said.get().elapsed().as_secs_f64() >= 300.0 {
            eprintln!("flow along {}: step {}, {} (converged below {:e})", ["x", "y", "z"][c.axis], c.step, rockvox::lbm::permeability::residual_words(c.residual), cfg.tol);
            last_said.set(std::time::Instant::now());
        }
    };
    let (res, fields) = rockvox::progress::step("simulating flow", || permeability_tensor_reporting(input, pv.as_ref().map(|w| w as &dyn WallDistance), axes, voxel_m, &cfg, want_fields, comm, &say)).with_context(|| file.display().to_string())?;
    // Every rank has the result; the first writes it (each keeps only its own checkpoints).
    if comm.rank() != 0 {
        for a in ["x", "y", "z"] {
            rockvox::lbm::checkpoint::remove_ranked(&rockvox::lbm::checkpoint::rank_path(&output.join(format!("checkpoint-{a}")), comm.rank(), comm.size()));
        }
        return Ok(());
    }
    // The pore widths need the whole image's local thickness: not where each rank read its own layers.
    let throats = whole.zip(res.axes.last().and_then(|a| a.node_flux.as_ref().map(|f| (a.axis, f)))).map(|(mask, (axis, f))| {
        let (nz, ny, nx) = mask.dim();
        let n = [nx, ny, nz];
        // Voxels of the mirrored domain map back onto the sample.
        let mut m = n;
        if res.config.mirror {
            m[axis] *= 2;
        }
        let back = move |i: usize| {
            let mut c = [i % m[0], (i / m[0]) % m[1], i / (m[0] * m[1])];
            if c[axis] >= n[axis] {
                c[axis] = 2 * n[axis] - 1 - c[axis];
            }
            (c[2] * n[1] + c[1]) * n[0] + c[0]
        };
        let periodic = if res.config.walls { let mut p = [false; 3]; p[axis] = true; p } else { [true; 3] };
        rockvox::analysis::resolution::throat_indicator(mask.view(), periodic, None, f.voxel.iter().zip(&f.u).map(|(&v, &u)| (back(v as usize), u)))
    });
    let mut written = Vec::new();
    if let Some(f) = &fields {
        let drive = res.axes.last().zip(res.config.force).map(|(a, force)| (a.axis, force));
        written = rockvox::flow_output::write_fields(output, f, meta, &opts.fields, drive, None)?;
    }
    let refinement = if refine.is_empty() {
        None
    } else {
        let tty = std::io::IsTerminal::is_terminal(&std::io::stderr()) && !json;
        let mut plain = cfg.clone();
        plain.checkpoint = None;
        plain.node_flux = false;
        // With gray walls the native run is not the halfway run the refinements extend, so the
        // study makes its own.
        let native = if solid.is_some() { None } else { Some(&res) };
        let mask = whole.expect("--refine is refused where ranks read their own layers");
        let st = rockvox::analysis::resolution::refinement_study(mask, axes[0], refine, voxel_m, &plain, native, solid.map(|s| (s.view(), periodic)), |r| {
            if tty {
                eprintln!("refined ×{}: k {:.5e} native voxel² ({} steps, {:.1} s)", r.factor, r.k_native_voxel2, r.steps, r.wall_time_s);
            }
        })?;
        Some(st)
    };
    let mut doc = serde_json::json!({ "input": file.display().to_string(), "voxel_size": meta.voxel_size, "permeability": res, "throats": throats, "refinement": refinement, "field_files": written, "input_read_per_rank": whole.is_none() });
    if whole.is_none() {
        doc["throats_skipped"] = "each rank read only its own layers, and the pore widths need the whole image's local thickness: run on one process for them".into();
    }
    rockvox::io::atomic::write_bytes(&output.join("permeability.json"), serde_json::to_string_pretty(&doc)?.as_bytes())?;
    // A finished run needs no checkpoint, of this rank count or of one it resumed from.
    for a in ["x", "y", "z"] {
        rockvox::lbm::checkpoint::remove_all(&output.join(format!("checkpoint-{a}")));
    }
    if json {
        println!("{}", serde_json::to_string_pretty(&doc)?);
        return Ok(());
    }
    for a in &res.axes {
        let ax = ["x", "y", "z"][a.axis];
        match voxel_m {
            Some(_) => println!("k_{ax}{ax} = {:.4e} m² = {:.2} mD ({} steps, residual {:.1e}{}{}, {:.1} s, {:.0} MLUPS)", a.k.m2, a.k.millidarcy, a.steps, a.residual, if a.extrapolated { " of the extrapolated limit" } else { "" }, if a.converged { "" } else { ", NOT converged" }, a.wall_time_s, a.mlups),
            None => println!("k_{ax}{ax} = {:.5e} voxel² (no voxel size: give --voxel-size for physical units; {} steps)", a.k.lattice, a.steps),
        }
    }
    if let Some(t) = &throats {
        println!(
            "pore widths: median {} voxels by flux, {} by viscous resistance; under {} voxels: {:.1} % of the flux, {:.1} % of the resistance; {:.1} % of the flux through edge-only contacts",
            t.median_width, t.median_resistance_width, rockvox::analysis::resolution::NARROW_VOXELS, 100.0 * t.narrow_fraction, 100.0 * t.narrow_resistance_fraction, 100.0 * t.edge_contact_fraction
        );
        if let Some(w) = &t.warning {
            println!("warning: {w}");
        }
    }
    if let Some(st) = &refinement {
        println!("{:>7} {:>14} {:>8} {:>10} {:>9}", "refine", "k (voxel²)", "steps", "memory", "seconds");
        for r in &st.runs {
            println!("{:>6}× {:>14.6e} {:>8} {:>10} {:>9.1}", r.factor, r.k_native_voxel2, r.steps, rockvox_io::memory::human_bytes(r.memory_bytes), r.wall_time_s);
        }
        if let Some(e) = &st.extrapolation {
            println!(
                "extrapolated to zero voxel size: k = {:.6e} voxel²{} (order {:.2}, {}); between {:.6e} (order 1) and {:.6e} (order 2); the native k is {:+.1} % off it",
                e.k, st.k_extrapolated_m2.map(|m| format!(" = {:.2} mD", rockvox::units::m2_to_md(m))).unwrap_or_default(),
                e.order, match e.order_observed { Some(p) if (p - e.order).abs() < 1e-9 => "observed".to_string(), Some(p) => format!("observed {p:.2}, clamped"), None => "assumed: give two factors to observe it".into() },
                e.bracket[0], e.bracket[1], 100.0 * e.native_error.unwrap_or(f64::NAN)
            );
        }
    }
    let c = &res.config;
    println!(
        "{} τ {:.3}{}, porosity {:.4}, D_e {:.2} voxels; report in {}",
        c.operator.name().to_uppercase(), c.operator.tau(), if c.auto_tau { " (chosen from the geometry)" } else { "" },
        res.porosity_total, res.equivalent_diameter, output.join("permeability.json").display()
    );
    Ok(())
}

/// A relative-permeability curve, on the ranks of `comm` (under mpirun every rank runs every
/// point on its slab; the first writes the outputs).
#[allow(clippy::too_many_arguments)]
fn sim_relperm(
    file: &Path,
    read: &ReadArgs,
    targets: Option<Vec<f64>>,
    run: &TwoPhaseArgs,
    cfg: &rockvox::lbm::two_phase::TwoPhaseConfig,
    dirs: &[rockvox::analysis::relperm::Direction],
    mirror: bool,
    sub: Option<(usize, usize)>,
    checkpoint: Option<(f64, bool)>,
    continuation: rockvox::analysis::relperm::Continuation,
    compare: Option<(&Path, Option<&str>)>,
    sigma: f64,
    output: &Path,
    json: bool,
    comm: &dyn rockvox::lbm::communicator::Communicator,
) -> Result<()> {
    use rockvox::analysis::relperm::{curve_with, subvolumes, Curve, CurveCheckpoint, CurveOptions};
    use rockvox::analysis::two_phase::{initial_states, labelled_state, InitialState};
    cfg.check().map_err(|e| anyhow!("{e}"))?;
    let vol = read.read(file)?;
    let pore = rockvox::metrics::pore_mask(&vol).with_context(|| file.display().to_string())?;
    // With an image to compare, one point at its S_w.
    let compare = match compare {
        Some((ct, labels)) => Some(ct_state(file, &vol, &pore, read, ct, labels)?),
        None => None,
    };
    let targets = match &compare {
        Some((_, s_w, _)) => Some(vec![*s_w]),
        None => targets,
    };
    let fmag = cfg.force.iter().map(|f| f * f).sum::<f64>().sqrt();
    // The cases (sample or slab, direction) and their states first, so that bad input fails
    // before any simulation; one drainage per case serves all its targets.
    let pieces: Vec<(String, ndarray::Array3<bool>)> = match sub {
        Some((n, axis)) => subvolumes(&pore, n, axis)?,
        None => vec![(String::new(), pore.clone())],
    };
    // Mixed wettability on slabs: each slab keeps the angles of the whole image's walls.
    let slab_mixed = match (sub, &cfg.mixed) {
        (Some((n, axis)), Some(m)) => Some(rockvox::analysis::relperm::subvolume_wettability(m, &pore, cfg.periodic, n, axis).with_context(|| file.display().to_string())?),
        _ => None,
    };
    type Case = (String, ndarray::Array3<bool>, rockvox::lbm::two_phase::TwoPhaseConfig, Vec<(Option<f64>, InitialState)>);
    let mut cases: Vec<Case> = Vec::new();
    for (i, (pname, piece)) in pieces.iter().enumerate() {
        for d in dirs {
            let mut mixed = slab_mixed.as_ref().map_or_else(|| cfg.mixed.clone(), |s| Some(s[i].clone()));
            // Mirrored: the sample and its mirror image along the flow, walls keeping their angles.
            let p = if mirror {
                if let Some(m) = &mixed {
                    mixed = Some(rockvox::analysis::relperm::mirrored_wettability(m, piece, cfg.periodic, d.axis).with_context(|| file.display().to_string())?);
                }
                rockvox::analysis::relperm::mirrored(piece, d.axis)
            } else {
                piece.clone()
            };
            let c = rockvox::lbm::two_phase::TwoPhaseConfig { force: d.force(fmag), mixed, ..cfg.clone() };
            let init = run.init_method(d.inlet())?;
            let states: Vec<(Option<f64>, InitialState)> = match &targets {
                None => {
                    let mut st = labelled_state(&vol, piece).with_context(|| file.display().to_string())?;
                    if mirror {
                        st.nonwetting = rockvox::analysis::relperm::mirrored(&st.nonwetting, d.axis);
                        st.method = format!("{}, mirrored along {}", st.method, ["x", "y", "z"][d.axis]);
                    }
                    vec![(None, st)]
                }
                Some(ts) => ts.iter().copied().map(Some).zip(initial_states(&p, ts, &init, None)?).collect(),
            };
            let name = if pname.is_empty() { d.name() } else { format!("{pname}, {}", d.name()) };
            cases.push((name, p, c, states));
        }
    }
    let first = comm.rank() == 0;
    // A curve runs for minutes to hours, so the first rank says how it goes on stderr (stdout
    // keeps the results): the reference and each point as they come, and the running point's
    // checks every few seconds on a terminal, every few minutes in a log.
    let tty = std::io::IsTerminal::is_terminal(&std::io::stderr());
    let check_every_s = if tty { 10.0 } else { 300.0 };
    // The other ranks stage their (identical) files in a folder of their own, never committed.
    let scratch = std::env::temp_dir().join(format!("rockvox-rank{}-{}", comm.rank(), std::process::id()));
    let dir = rockvox::io::atomic::OutputDir::create(if first { output } else { &scratch })?;
    let voxel_m = vol.meta.voxel_size.metres().map(|m| m[0]);
    let t0 = std::time::Instant::now();
    let total: usize = cases.iter().map(|c| c.3.len()).sum();
    let many = cases.len() > 1;
    let mut curves: Vec<(String, Curve)> = Vec::new();
    // Points run by this process (kept ones take no time), for the ETA.
    let (mut finished, mut run_here) = (0usize, 0usize);
    let mut checkpoints = Vec::new();
    for (k, (name, p, c, states)) in cases.iter().enumerate() {
        let cp = match checkpoint {
            Some((every_s, resume)) => {
                std::fs::create_dir_all(output).with_context(|| format!("{}: cannot create the output folder for the checkpoints", output.display()))?;
                Some(CurveCheckpoint { dir: output.to_path_buf(), tag: if many { format!("-{k}") } else { String::new() }, every_s: if every_s > 0.0 { every_s } else { f64::INFINITY }, resume })
            }
            None => None,
        };
        let mut done = Vec::new();
        let file_name = if many { format!("points_{}.csv", name.replace([' ', ',', ':'], "_").replace('−', "-").replace('+', "p")) } else { "points.csv".into() };
        let label = if name.is_empty() { String::new() } else { format!("{name} ") };
        let last_said = std::cell::Cell::new(std::time::Instant::now());
        // The points a resumed curve kept from its progress, reported again before it runs on.
        let kept = std::cell::Cell::new(0usize);
        let say = |e: &rockvox::analysis::relperm::CurveEvent| {
            use rockvox::analysis::relperm::CurveEvent;
            if !first {
                return;
            }
            match e {
                CurveEvent::Reference { reference: r, from_progress, kept_points } => {
                    kept.set(*kept_points);
                    let md = voxel_m.map(|d| format!(" = {:.1} mD", rockvox::units::m2_to_md(r.k_lattice * d * d))).unwrap_or_default();
                    let how = if *from_progress { ", kept from the progress".to_string() } else if r.resumed_from > 0 { format!(", resumed at step {}", r.resumed_from) } else { String::new() };
                    eprintln!("{label}one-fluid reference: k = {:.4e} voxel²{md} ({} steps{how}, {:.0} s into the run)", r.k_lattice, r.steps, t0.elapsed().as_secs_f64());
                    last_said.set(std::time::Instant::now());
                }
                // A terminal shows the reference's spinner instead.
                CurveEvent::ReferenceCheck { step, residual } => {
                    if !tty && last_said.get().elapsed().as_secs_f64() >= check_every_s {
                        eprintln!("{label}one-fluid reference: step {step}, {} (steady below {:e})", rockvox::lbm::permeability::residual_words(*residual), rockvox::analysis::relperm::REFERENCE_TOL);
                        last_said.set(std::time::Instant::now());
                    }
                }
                CurveEvent::Check { point, of, check: c, k_rw, k_rn } => {
                    if last_said.get().elapsed().as_secs_f64() >= check_every_s {
                        eprintln!("{label}point {point}/{of}: step {}, S_w {:.4}, k_rw {:.4}, k_rn {:.4}, Ca {:.2e} (measured, not yet steady)", c.step, c.s_w, k_rw, k_rn, c.ca);
                        last_said.set(std::time::Instant::now());
                    }
                }
            }
        };
        let opts = CurveOptions { checkpoint: cp.clone(), continuation, comm, on_event: Some(&say), ..CurveOptions::new(voxel_m, sigma) };
        let cv = curve_with(p, states, c, &opts, |i, n, q| {
            done.push(q.clone());
            rockvox::io::atomic::write_bytes(&dir.path(&file_name), Curve::csv(&done).as_bytes())?;
            finished += 1;
            let was_kept = i <= kept.get();
            run_here += usize::from(!was_kept);
            if first {
                let eta = if was_kept {
                    " (kept from the progress)".to_string()
                } else {
                    format!(", ETA {:.0} s", t0.elapsed().as_secs_f64() / run_here as f64 * (total - finished) as f64)
                };
                eprintln!("{label}point {i}/{n}: S_w {:.4} k_rw {:.4} k_rn {:.4} ({} steps, {:.0} s{}){eta}", q.s_w, q.k_rw, q.k_rn, q.steps, q.seconds, if q.converged { "" } else { ", NOT steady" });
                last_said.set(std::time::Instant::now());
            }
            Ok(())
        })
        .with_context(|| format!("{}{}", file.display(), if many { format!(" ({name})") } else { String::new() }))?;
        checkpoints.extend(cp.map(|c| (c, states.len())));
        // Each point's phases and convergence, named after the case where there are several.
        let case = if many { format!("{}_", file_name.trim_start_matches("points_").trim_end_matches(".csv")) } else { String::new() };
        for (i, png) in cv.phase_slices.iter().enumerate() {
            if let Some(png) = png {
                rockvox::io::atomic::write_bytes(&dir.path(&format!("{case}point{}_phases.png", i + 1)), png)?;
            }
        }
        rockvox::io::atomic::write_bytes(&dir.path(&format!("{case}convergence.png")), &cv.convergence_figure())?;
        if let Some(png) = cv.pc_figure() {
            rockvox::io::atomic::write_bytes(&dir.path(&format!("{case}capillary_pressure.png")), &png)?;
        }
        curves.push((name.clone(), cv));
    }
    let (_, c) = &curves[0];
    let comparison = match &compare {
        Some((ct_path, _, ct_nw)) => {
            let Some(sim_nw) = &c.last_nonwetting else { bail!("--compare-ct: the point came from a resumed curve's progress, so its fluids are gone; run it again without --resume") };
            let pore = &cases[0].1;
            let d2 = rockvox::analysis::pore_size::solid_distance2(pore);
            let lt = rockvox::morphology::thickness::local_thickness(pore.view(), &d2, rockvox::morphology::thickness::Radii::Exact, [false; 3]);
            let cmp = rockvox::analysis::two_phase::compare_states(pore, ct_nw, sim_nw, &lt, 12).with_context(|| ct_path.display().to_string())?;
            rockvox::io::atomic::write_bytes(&dir.path("compare_ct.png"), &rockvox::analysis::two_phase::compare_slice_png(pore, ct_nw, sim_nw)?)?;
            let ct_line: Vec<(f64, f64)> = cmp.occupancy.iter().map(|b| ((b.diameter_lo + b.diameter_hi) / 2.0, b.nonwetting_ct)).collect();
            let sim_line: Vec<(f64, f64)> = cmp.occupancy.iter().map(|b| ((b.diameter_lo + b.diameter_hi) / 2.0, b.nonwetting_sim)).collect();
            rockvox::io::atomic::write_bytes(&dir.path("compare_ct_occupancy.png"), &rockvox::plots::lines_png(&[("image", ct_line), ("simulation", sim_line)], "non-wetting fluid by pore size", "pore diameter, local thickness (voxels)", "share of the voxels non-wetting"))?;
            rockvox::io::atomic::write_bytes(&dir.path("compare_ct.json"), serde_json::to_string_pretty(&serde_json::json!({ "image": ct_path.display().to_string(), "comparison": cmp }))?.as_bytes())?;
            Some(cmp)
        }
        None => None,
    };
    if !many && (c.corey.is_some() || c.let_fit.is_some()) {
        rockvox::io::atomic::write_bytes(&dir.path("relperm.png"), &c.figure())?;
    }
    // The fits of every case side by side (the seed's Tables 6.3/6.4), a table per model.
    let named: Vec<(&str, &rockvox::analysis::relperm::Curve)> = curves.iter().map(|(n, cv)| (n.as_str(), cv)).collect();
    for (model, file) in [(rockvox::analysis::fits::Model::Corey, "corey_fits.csv"), (rockvox::analysis::fits::Model::Let, "let_fits.csv")] {
        let fits = rockvox::analysis::relperm::fits_csv(&named, model);
        if !fits.is_empty() {
            rockvox::io::atomic::write_bytes(&dir.path(file), fits.as_bytes())?;
        }
    }
    if many {
        // The curves overlaid: k_rw and k_rn of each case against S_w.
        let mut series = Vec::new();
        for (name, cv) in &curves {
            series.push((format!("k_rw {name}"), cv.points.iter().map(|q| (q.s_w, q.k_rw)).collect::<Vec<_>>()));
            series.push((format!("k_rn {name}"), cv.points.iter().map(|q| (q.s_w, q.k_rn)).collect::<Vec<_>>()));
        }
        let refs: Vec<(&str, Vec<(f64, f64)>)> = series.iter().map(|(n, v)| (n.as_str(), v.clone())).collect();
        rockvox::io::atomic::write_bytes(&dir.path("relperm_cases.png"), &rockvox::plots::lines_png(&refs, "relative permeability by direction and sub-volume", "S_w", "k_r"))?;
    }
    let cases_json: Vec<serde_json::Value> = curves.iter().map(|(n, cv)| serde_json::json!({ "case": n, "reference": cv.reference, "k_md": cv.k_md, "points": cv.points, "corey": cv.corey, "let": cv.let_fit })).collect();
    let doc = serde_json::json!({ "input": file.display().to_string(), "mirrored": mirror, "config": cfg, "reference": c.reference, "k_md": c.k_md, "points": c.points, "corey": c.corey, "let": c.let_fit, "cases": cases_json, "compare_ct": comparison });
    rockvox::io::atomic::write_bytes(&dir.path("relperm.json"), serde_json::to_string_pretty(&doc)?.as_bytes())?;
    if !first {
        return Ok(());
    }
    dir.commit()?;
    // The curve is written: its progress is no longer needed.
    for (c, n) in &checkpoints {
        c.clear(*n);
    }
    if json {
        println!("{}", serde_json::to_string_pretty(&doc)?);
    } else {
        println!("| {}S_w | k_rw | k_rn | P_c (lattice) | P_c (kPa) | Ca | steps | steady |\n|{}---|---|---|---|---|---|---|---|", if many { "case | " } else { "" }, if many { "---|" } else { "" });
        for (name, cv) in &curves {
            for p in &cv.points {
                println!(
                    "| {}{:.4} | {:.4} | {:.4} | {:.3e} | {} | {:.2e}{} | {} | {} |",
                    if many { format!("{name} | ") } else { String::new() }, p.s_w, p.k_rw, p.k_rn, p.p_c_lattice, p.p_c_pa.map(|v| format!("{:.3}", v / 1e3)).unwrap_or("—".into()), p.ca,
                    p.ca_status.as_ref().map(|s| format!(" ({s})")).unwrap_or_default(), p.steps, p.converged
                );
            }
        }
        for (name, cv) in &curves {
            for (model, m) in [("Corey", rockvox::analysis::fits::Model::Corey), ("LET", rockvox::analysis::fits::Model::Let)] {
                if let Some(f) = cv.fit(m) {
                    let v: Vec<String> = f.names.iter().enumerate().map(|(i, n)| format!("{n} {:.4} ± {:.4}", f.fit.params[i], f.fit.std_errors[i])).collect();
                    println!("{}{model}: {}", if many { format!("{name}, ") } else { String::new() }, v.join(", "));
                }
            }
        }
        if let Some(m) = &comparison {
            println!("against the image: S_w {:.4} (image {:.4}), Dice wetting {:.3}, non-wetting {:.3}, {:.1} % of the pore voxels agree", m.s_w_sim, m.s_w_ct, m.dice_wetting, m.dice_nonwetting, 100.0 * m.agreement);
        }
        println!("written to {}", output.display());
    }
    Ok(())
}

/// An image's non-wetting fluid for `sim relperm --compare-ct`: (path, S_w, mask on the input's
/// pore space).
pub(super) type CtState = (PathBuf, f64, ndarray::Array3<bool>);

pub(super) fn ct_state(input: &Path, vol: &Volume, pore: &ndarray::Array3<bool>, read: &ReadArgs, ct: &Path, labels: Option<&str>) -> Result<CtState> {
    let r = ReadArgs { labels: labels.map(str::to_string), ..read.clone() };
    let img = r.read(ct)?;
    if img.shape() != vol.shape() {
        bail!("{}: {:?} voxels, but {} is {:?}: the image to compare must be the same sample", ct.display(), img.shape(), input.display(), vol.shape());
    }
    let st = rockvox::analysis::two_phase::labelled_state(&img, pore).with_context(|| format!("{}: give its fluid labels with --compare-ct-labels, e.g. 0=nonwetting,1=wetting,2=solid", ct.display()))?;
    Ok((ct.to_path_buf(), st.s_w, st.nonwetting))
}

#[allow(clippy::too_many_arguments)]
pub(super) fn sim_color(file: &Path, read: &ReadArgs, sw: Option<f64>, init: &rockvox::analysis::two_phase::InitMethod, cfg: &rockvox::lbm::two_phase::TwoPhaseConfig, cp: Option<&rockvox::lbm::two_phase::ColorCheckpoint>, fields: &[String], output: &Path, json: bool) -> Result<()> {
    use rockvox::analysis::two_phase::{initial_state, write_two_phase};
    for f in fields {
        if !["vti", "h5", "png"].contains(&f.as_str()) {
            bail!("--fields {f}: use vti, h5 or png");
        }
    }
    cfg.check().map_err(|e| anyhow!("{e}"))?;
    // Under mpirun every rank runs its slab; the first writes the outputs. A state given by the
    // volume's own fluid labels is read by each rank for its own layers where the format
    // allows; a morphological one needs the whole image on every rank.
    let world = super::ranks::World::get()?;
    let first = world.comm().rank() == 0;
    let per_rank = if world.comm().size() > 1 && sw.is_none() {
        let opened = rockvox::pore_layers::FilePoreLayers::open(file, &read.options()?).and_then(|p| {
            let n = p.phase(&rockvox_io::Phase::NonWetting)?;
            Ok((p, n))
        });
        match opened {
            Ok(x) => Some(x),
            Err(e) => {
                if first {
                    eprintln!("note: every rank reads the whole image ({e})");
                }
                None
            }
        }
    } else {
        None
    };
    let whole = match &per_rank {
        Some(_) => None,
        None => {
            let vol = read.read(file)?;
            let pore = rockvox::metrics::pore_mask(&vol).with_context(|| file.display().to_string())?;
            let init = initial_state(&vol, &pore, sw, init, None).with_context(|| file.display().to_string())?;
            Some((vol, pore, init))
        }
    };
    let meta = match (&per_rank, &whole) {
        (Some((p, _)), _) => {
            let mut m = p.meta().clone();
            if let Some(vs) = voxel_size_arg(&read.voxel_size)? {
                m.voxel_size = vs;
            }
            m
        }
        (None, Some((vol, _, _))) => vol.meta.clone(),
        (None, None) => unreachable!("one of the two inputs is read"),
    };
    // Progress lines only on a terminal (as the spinners): pipes and logs get the one-line
    // summary or error, and checks.csv has every check.
    let tty = std::io::IsTerminal::is_terminal(&std::io::stderr());
    if let (true, Some((_, _, init))) = (tty, &whole) {
        eprintln!("initial state: {}", init.method);
    }
    let dir = if first { Some(rockvox::io::atomic::OutputDir::create(output)?) } else { None };
    let created = !output.exists();
    if cp.is_some() {
        std::fs::create_dir_all(output).with_context(|| format!("{}: cannot create the output folder", output.display()))?;
    }
    let r = world.run(|comm| rockvox::progress::step("two-phase flow", || {
        use rockvox::lbm::slab_input::PoreLayers;
        let (pore, nonwetting): (&dyn PoreLayers, &dyn PoreLayers) = match (&per_rank, &whole) {
            (Some((p, n)), _) => (p, n),
            (None, Some((_, pore, init))) => (pore, &init.nonwetting),
            (None, None) => unreachable!("one of the two inputs is read"),
        };
        let init = match &whole {
            Some((_, _, init)) => serde_json::to_value(init)?,
            None => {
                // The saturation of the labels, each rank counting its own layers.
                let even = |src: &dyn PoreLayers| -> rockvox::lbm::Result<u64> {
                    let z = rockvox::lbm::slab_input::even_slabs(src.shape().0, comm.size())?[comm.rank()].clone();
                    Ok(rockvox::lbm::slab_input::pore_counts(src, z, comm)?.0)
                };
                let s_w = 1.0 - even(nonwetting)? as f64 / even(pore)?.max(1) as f64;
                serde_json::json!({ "s_w": s_w, "method": format!("the volume's fluid labels (S_w = {s_w:.4}), read by layers on each rank") })
            }
        };
        let r = rockvox::lbm::two_phase::simulate_layers(pore, nonwetting, cfg, cp, comm, whole.is_some() || !fields.is_empty(), |c| {
            if tty && !json && first {
                eprintln!("step {:>7}  S_w {:.4}  q_w {:+.3e}  q_n {:+.3e}  P_c {:+.3e}  Ca {:.2e}  max|u| {:.2e}", c.step, c.s_w, c.q_w.iter().sum::<f64>(), c.q_n.iter().sum::<f64>(), c.p_c, c.ca, c.max_u);
            }
        })?;
        Ok::<_, anyhow::Error>((r, init))
    })
    .map_err(|e| {
        // Nothing partial: a folder this run made for its checkpoint goes when the run fails
        // before saving one (a saved checkpoint stays, to resume from).
        if created && std::fs::read_dir(output).map(|mut d| d.next().is_none()).unwrap_or(false) {
            let _ = std::fs::remove_dir(output);
        }
        anyhow!("{}: {e}", file.display())
    }))?;
    let Some(dir) = dir else {
        // A finished run needs no checkpoint (this rank's own file).
        if let Some(c) = cp {
            rockvox::lbm::checkpoint::remove_ranked(&rockvox::lbm::checkpoint::rank_path(&c.path, world.comm().rank(), world.comm().size()));
        }
        return Ok(());
    };
    let (r, init) = r;
    let extra = serde_json::json!({ "input": file.display().to_string(), "voxel_size": meta.voxel_size, "initial_state": init, "input_read_per_rank": whole.is_none() });
    let written = write_two_phase(&dir.path(""), &r, &meta, fields, extra)?;
    dir.commit()?;
    // A finished run needs no checkpoint, of this rank count or of one it resumed from.
    if let Some(c) = cp {
        rockvox::lbm::checkpoint::remove_all(&c.path);
    }
    let last = r.checks.last().expect("at least one check");
    if json {
        println!("{}", serde_json::to_string_pretty(&serde_json::json!({ "two_phase": r, "initial_state": init, "field_files": written, "input_read_per_rank": whole.is_none() }))?);
    } else {
        println!(
            "S_w {:.4} (start {:.4}: {}), Ca {:.2e}, P_c {:.3e} (lattice), θ {:.1}° (φ_s {:.3}); {} steps{}, {:.1} s, {:.1} MLUPS; written to {}",
            last.s_w, init["s_w"].as_f64().unwrap_or(f64::NAN), init["method"].as_str().unwrap_or(""), last.ca, last.p_c, r.calibrated_angle_deg, r.phi_s, r.steps, if r.steady { ", steady" } else { ", NOT steady" }, r.seconds, r.mlups, output.display()
        );
        if let Some(c) = &r.ca_control {
            let fa = last.force.iter().map(|f| f * f).sum::<f64>().sqrt();
            if c.unreachable {
                println!("Ca target {:.2e} is below what this run resolves (the flow stopped scaling with the force: spurious currents or capillary-held fluid); kept force {fa:.3e}. Raise --ca, or lower --alpha to shrink the spurious currents", c.control.target);
            } else {
                println!("Ca target {:.2e}: {} at force {fa:.3e} after {} force changes", c.control.target, if (last.ca / c.control.target - 1.0).abs() < c.control.tolerance { "reached" } else { "NOT reached" }, c.updates);
            }
        }
    }
    Ok(())
}

/// `rockvox sim relperm`.
#[derive(Args)]
pub(super) struct RelpermArgs {
    pub(super) file: PathBuf,
    #[command(flatten)]
    pub(super) read: ReadArgs,
    /// Target wetting saturations, run in the order written: FROM:TO:STEP (e.g. 0.2:0.9:0.1,
    /// or 0.9:0.2:0.1 downward) or a list; default: one
    /// point from the volume's fluid labels (2 wetting, 3 non-wetting).
    #[arg(long)]
    pub(super) sw: Option<String>,
    #[command(flatten)]
    pub(super) run: TwoPhaseArgs,
    /// Interfacial tension, for P_c in Pa (with the voxel size), e.g. 30mN/m.
    #[arg(long, default_value = "30mN/m")]
    pub(super) sigma: String,
    /// Flow directions, each a curve: "all" (±x, ±y, ±z) or a list such as +x,-x; the
    /// drainage enters from the face the flow comes in through. Default: +--axis.
    #[arg(long)]
    pub(super) directions: Option<String>,
    /// Run each curve on the sample followed by its mirror image along the flow axis (twice
    /// the voxels): periodic along the flow without a jump where the two faces meet. The
    /// states are made on the mirrored sample, which is symmetric along the flow, so +x and −x
    /// are one curve there.
    #[arg(long)]
    pub(super) mirror: bool,
    /// Also cut the sample into N slabs along --subvolume-axis (3: bottom, middle and top
    /// thirds) and run a curve on each.
    #[arg(long)]
    pub(super) subvolumes: Option<usize>,
    #[arg(long, default_value = "z")]
    pub(super) subvolume_axis: String,
    /// Where each point after the first starts: "previous" (the previous point's steady
    /// distribution, brought to the next S_w by invasion from its interfaces) or "fresh"
    /// (its own drainage state).
    #[arg(long, default_value = "fresh")]
    pub(super) continuation: rockvox::analysis::relperm::Continuation,
    /// A three-phase image of the same sample (solid, wetting, non-wetting: a segmented CT)
    /// to compare with: one point at its S_w, from the --init state, then per-phase Dice,
    /// the pore sizes each fluid occupies in both, and a slice of both (compare_ct.*).
    #[arg(long)]
    pub(super) compare_ct: Option<PathBuf>,
    /// Labels of the --compare-ct image where it has no fluid legend, e.g.
    /// 0=nonwetting,1=wetting,2=solid.
    #[arg(long)]
    pub(super) compare_ct_labels: Option<String>,
    /// Save the running point's state this often (minutes; 0: never); finished points are
    /// kept as they finish (relperm-progress.csv, to read while the curve runs). Both live in
    /// the output folder until the curve is written.
    #[arg(long, default_value_t = 10.0)]
    pub(super) checkpoint_minutes: f64,
    /// Continue a killed curve from the progress in the output folder (finished points kept,
    /// the running one resumed bit for bit).
    #[arg(long)]
    pub(super) resume: bool,
    #[arg(short, long)]
    pub(super) output: PathBuf,
    #[arg(long)]
    pub(super) json: bool,
}

pub(super) fn relperm(a: RelpermArgs) -> Result<()> {
    let RelpermArgs { file, read, sw, run, sigma, directions, mirror, subvolumes, subvolume_axis, continuation, compare_ct, compare_ct_labels, checkpoint_minutes, resume, output, json } = a;
    // The initial-state method stays in `run`: each point of the curve builds its own state.
    let (cfg, _) = run.resolve()?;
    let targets = match &sw {
        Some(s) => Some(rockvox::analysis::relperm::parse_targets(s).map_err(|e| anyhow!("--sw {e}"))?),
        None => None,
    };
    if compare_ct.is_some() && (sw.is_some() || directions.is_some() || subvolumes.is_some() || mirror) {
        bail!("--compare-ct runs one point at the image's S_w, on its grid: drop --sw, --directions, --subvolumes and --mirror");
    }
    let compare = compare_ct.as_deref().map(|ct| (ct, compare_ct_labels.as_deref()));
    let sigma = rockvox::units::parse_tension(&sigma).map_err(|e| anyhow!("--sigma: {e}"))?;
    let dirs = match &directions {
        Some(d) => rockvox::analysis::relperm::parse_directions(d).map_err(|e| anyhow!("--directions: {e}"))?,
        None => vec![rockvox::analysis::relperm::Direction { axis: rockvox::units::parse_axis(&run.axis).map_err(|e| anyhow!("--axis: {e}"))?, positive: true }],
    };
    let sub = match subvolumes {
        Some(n) => Some((n, rockvox::units::parse_axis(&subvolume_axis).map_err(|e| anyhow!("--subvolume-axis: {e}"))?)),
        None => None,
    };
    if sub.is_some() && targets.is_none() {
        bail!("--subvolumes needs --sw: the fluid labels of the whole volume are not a state of each slab");
    }
    run.needs_targets(targets.is_some() || compare_ct.is_some())?;
    // A mirrored sample is symmetric along its flow axis, so +a and −a are one problem.
    if mirror {
        if let Some(a) = (0..3).find(|&a| dirs.iter().filter(|d| d.axis == a).count() > 1) {
            bail!("--mirror makes the sample symmetric along the flow: +{0} and -{0} give the same curve; give one of them in --directions", ["x", "y", "z"][a]);
        }
    }
    let cp = (checkpoint_minutes > 0.0 || resume).then_some((checkpoint_minutes.max(0.0) * 60.0, resume));
    let created = !output.exists();
    super::ranks::World::get()?.run(|comm| sim_relperm(&file, &read, targets, &run, &cfg, &dirs, mirror, sub, cp, continuation, compare, sigma, &output, json, comm)).inspect_err(|_| {
        // Nothing partial: a folder this run made for its progress goes when the run fails
        // before saving any (saved progress stays, to resume from).
        if created && std::fs::read_dir(&output).map(|mut d| d.next().is_none()).unwrap_or(false) {
            let _ = std::fs::remove_dir(&output);
        }
    })
}

/// `rockvox sim perm`.
#[derive(Args)]
pub(super) struct PermArgs {
    pub(super) file: PathBuf,
    #[command(flatten)]
    pub(super) read: ReadArgs,
    /// x, y, z or all (the full tensor).
    #[arg(long, default_value = "x")]
    pub(super) axis: String,
    /// trt, bgk or mrt.
    #[arg(long, default_value = "trt")]
    pub(super) collision: String,
    /// Relaxation time (default: TRT picks it from the geometry for the fewest steps, 0.6–1.5, see docs/lbm.md; BGK and MRT 1.5).
    #[arg(long)]
    pub(super) tau: Option<f64>,
    /// TRT magic parameter Λ (default 3/16).
    #[arg(long)]
    pub(super) magic: Option<f64>,
    /// Convergence tolerance on the Darcy velocity per check interval.
    #[arg(long)]
    pub(super) tol: Option<f64>,
    /// extrapolated (default: the tolerance applies to the Aitken-extrapolated limit of the
    /// Darcy velocity, and k is taken from it) or plain (to the measured velocity).
    #[arg(long)]
    pub(super) convergence: Option<rockvox::lbm::permeability::Convergence>,
    #[arg(long)]
    pub(super) precision: Option<rockvox::lbm::permeability::Precision>,
    /// draft, standard or high: tolerance and precision presets (see docs/lbm.md).
    #[arg(long)]
    pub(super) fidelity: Option<rockvox::lbm::permeability::Fidelity>,
    /// Body-force density, lattice units (default: the force that gives a pore Reynolds number of 0.01).
    #[arg(long)]
    pub(super) force: Option<f64>,
    /// Mirror the sample along the flow axis.
    #[arg(long)]
    pub(super) mirror: bool,
    /// Solid walls on the four lateral faces.
    #[arg(long)]
    pub(super) walls: bool,
    #[arg(long)]
    pub(super) max_steps: Option<u64>,
    /// Field outputs, comma-separated: vti, h5, png.
    #[arg(long, value_delimiter = ',')]
    pub(super) fields: Vec<String>,
    /// Checkpoint interval in minutes (0: none).
    #[arg(long, default_value_t = 10.0)]
    pub(super) checkpoint_minutes: f64,
    /// Checkpoint every N steps instead of by the clock: a cadence that does not depend on the
    /// machine's speed.
    #[arg(long)]
    pub(super) checkpoint_steps: Option<u64>,
    /// Continue from the checkpoint in the output folder.
    #[arg(long)]
    pub(super) resume: bool,
    /// Also run the first axis on the labels refined by these factors (each voxel split into
    /// f³), e.g. 2 or 2,3, and extrapolate k to zero voxel size (Richardson): the native
    /// run's resolution error. Memory is checked before each.
    #[arg(long, value_delimiter = ',')]
    pub(super) refine: Vec<usize>,
    /// The gray image the labels were segmented from (same shape): its partial-volume values
    /// place the walls between voxel centres (interpolated bounce-back), and `--refine`
    /// smooths the refined labels from it. Needs --gray-levels.
    #[arg(long)]
    pub(super) gray: Option<PathBuf>,
    /// The gray levels of pure pore and pure solid, PORE:SOLID (e.g. the two histogram peaks,
    /// 40:200): s = (g − pore)/(solid − pore) is the solid fraction of a voxel.
    #[arg(long)]
    pub(super) gray_levels: Option<String>,
    /// Output folder.
    #[arg(short, long)]
    pub(super) output: PathBuf,
    #[arg(long)]
    pub(super) json: bool,
}

pub(super) fn perm(a: PermArgs) -> Result<()> {
    let PermArgs { file, read, axis, collision, tau, magic, tol, convergence, precision, fidelity, force, mirror, walls, max_steps, fields, checkpoint_minutes, checkpoint_steps, resume, refine, gray, gray_levels, output, json } = a;
    let opts = rockvox::lbm::permeability::PermOptions {
        axis: Some(axis), collision: Some(collision), tau, magic, tol, convergence, precision, fidelity, force, mirror, walls, max_steps, check_interval: None, fields, bounce_back: None,
    };
    if checkpoint_steps == Some(0) {
        bail!("--checkpoint-steps 0: give a step count of 1 or more (or leave it out for --checkpoint-minutes)");
    }
    let gray = gray_image(gray.as_deref(), gray_levels.as_deref())?;
    sim_perm(&file, &read, &opts, (checkpoint_minutes, checkpoint_steps), resume, &refine, gray, &output, json)
}
