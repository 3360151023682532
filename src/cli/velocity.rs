//! `rockvox analyze velocity FIELD`: pore-velocity and transit-time statistics of a flow field
//! written by `rockvox sim perm --fields h5` (or any solver's, as ux/uy/uz volumes).

use anyhow::{anyhow, bail, Result};
use clap::Args;
use rockvox::analysis::velocity::{velocity_statistics, Pdf};
use rockvox::io::{read_volume, ReadOptions, VoxelData};
use rockvox::plots::field_map::{field_map_png, Scale};
use std::path::{Path, PathBuf};

#[derive(Args)]
pub struct VelocityArgs {
    /// A folder holding ux, uy and uz (and pressure, NaN in solid, for the pore mask) as .h5 or
    /// .tif volumes of one shape; without pressure the pore space is where |u| > 0.
    pub field: PathBuf,
    #[arg(short, long)]
    pub output: PathBuf,
    #[arg(long)]
    pub json: bool,
}

/// One component volume `name` from `dir`, as f32 `[z][y][x]`.
fn component(dir: &Path, name: &str) -> Result<Option<ndarray::Array3<f32>>> {
    for ext in ["h5", "tif", "tiff"] {
        let p = dir.join(format!("{name}.{ext}"));
        if p.exists() {
            let dataset = (ext == "h5").then(|| name.to_string());
            let v = read_volume(&p, &ReadOptions { dataset, ..Default::default() })?;
            return match v.data {
                VoxelData::F32(a) => Ok(Some(a)),
                _ => bail!("{}: a velocity component must be f32 samples", p.display()),
            };
        }
    }
    Ok(None)
}

fn pdf_series(p: &Pdf, log: bool) -> Vec<(f64, f64)> {
    p.centres().into_iter().zip(&p.density).filter(|(_, &d)| !log || d > 0.0).map(|(x, &d)| if log { (x.log10(), d.log10()) } else { (x, d) }).collect()
}

pub fn velocity(args: VelocityArgs) -> Result<()> {
    let dir = &args.field;
    if !dir.is_dir() {
        bail!("{}: not a folder; give the folder `rockvox sim perm --fields h5` wrote (ux.h5, uy.h5, uz.h5)", dir.display());
    }
    let get = |n: &str| component(dir, n)?.ok_or_else(|| anyhow!("{}: no {n}.h5 or {n}.tif; write the field with `rockvox sim perm --fields h5`", dir.display()));
    let (ux, uy, uz) = (get("ux")?, get("uy")?, get("uz")?);
    if ux.dim() != uy.dim() || ux.dim() != uz.dim() {
        bail!("{}: ux {:?}, uy {:?} and uz {:?} differ in shape", dir.display(), ux.dim(), uy.dim(), uz.dim());
    }
    let u = ndarray::Zip::from(&ux).and(&uy).and(&uz).map_collect(|&a, &b, &c| [a, b, c]);
    let pore = match component(dir, "pressure")? {
        Some(p) if p.dim() == ux.dim() => p.mapv(|v| v.is_finite()),
        _ => u.mapv(|v| v != [0.0; 3]),
    };
    let st = velocity_statistics(u.view(), pore.view());
    if st.pore_voxels == 0 {
        bail!("{}: the field has no pore voxel (all velocities 0 and no pressure file)", dir.display());
    }
    let out = rockvox::io::atomic::OutputDir::create(&args.output)?;
    let doc = serde_json::json!({ "field": dir.display().to_string(), "velocity": st });
    out.write("velocity.json", serde_json::to_string_pretty(&doc)?.as_bytes())?;
    out.write("speed_pdf.png", &rockvox::plots::lines_png(&[("|u|/⟨|u|⟩", pdf_series(&st.speed, false))], "Pore-velocity magnitude", "|u| / ⟨|u|⟩", "probability density"))?;
    let comps: Vec<(&str, Vec<(f64, f64)>)> = ["u_x", "u_y", "u_z"].iter().zip(&st.components).map(|(n, p)| (*n, pdf_series(p, false))).collect();
    out.write("components_pdf.png", &rockvox::plots::lines_png(&comps, "Velocity components", "u_i / ⟨|u|⟩", "probability density"))?;
    out.write("transit_pdf.png", &rockvox::plots::lines_png(&[("φ(t*)", pdf_series(&st.transit, true))], "Transit time t* = ⟨|u|⟩/|u| per voxel", "log10 t*", "log10 probability density"))?;
    // |u| on the middle z slice.
    let (nz, ny, nx) = u.dim();
    let z = nz / 2;
    let vals: Vec<f64> = (0..ny).rev().flat_map(|y| (0..nx).map(move |x| (x, y))).map(|(x, y)| {
        if pore[[z, y, x]] {
            let v = u[[z, y, x]];
            ((v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) as f64).sqrt()
        } else {
            f64::NAN
        }
    }).collect();
    out.write("speed_slice.png", &field_map_png(&vals, nx, ny, &format!("|u| on slice z = {z}"), "|u| (field units)", Scale::Log))?;
    out.commit()?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&doc)?);
        return Ok(());
    }
    println!("{} pore voxels ({} stagnant), ⟨|u|⟩ = {:.4e}, ⟨u⟩ = [{:.3e}, {:.3e}, {:.3e}] (field units)", st.pore_voxels, st.stagnant_voxels, st.mean_speed, st.mean_velocity[0], st.mean_velocity[1], st.mean_velocity[2]);
    match st.transit_tail {
        Some(t) => println!("transit-time tail φ(t*) ∝ t*^−α: α = {:.3} ± {:.3} above t* = {:.3} ({} voxels, KS {:.3})", t.alpha, t.alpha_stderr, t.t_min, t.count, t.ks),
        None => println!("transit-time tail: too few voxels to fit"),
    }
    println!("wrote {}", args.output.display());
    Ok(())
}
