//! `rockvox analyze velocity FIELD`: pore-velocity and transit-time statistics of a flow field
//! written by `rockvox sim perm --fields h5` (or any solver's, as ux/uy/uz volumes).

use anyhow::{bail, Result};
use clap::Args;
use rockvox::analysis::velocity::velocity_statistics;
use rockvox::flow_output::{read_velocity_field, velocity_figures};
use std::path::PathBuf;

#[derive(Args)]
pub struct VelocityArgs {
    /// A folder holding ux, uy and uz (and pressure, NaN in solid, for the pore mask) as .h5 or
    /// .tif volumes of one shape, or one .h5 file with those datasets; without pressure the pore
    /// space is where |u| > 0.
    pub field: PathBuf,
    #[arg(short, long)]
    pub output: PathBuf,
    #[arg(long)]
    pub json: bool,
}

pub fn velocity(args: VelocityArgs) -> Result<()> {
    let f = read_velocity_field(&args.field)?;
    let st = velocity_statistics(f.velocity.view(), f.pore.view());
    if st.pore_voxels == 0 {
        bail!("{}: the field has no pore voxel (all velocities 0 and no pressure file)", args.field.display());
    }
    let out = rockvox::io::atomic::OutputDir::create(&args.output)?;
    let doc = serde_json::json!({ "field": args.field.display().to_string(), "velocity": st });
    out.write("velocity.json", serde_json::to_string_pretty(&doc)?.as_bytes())?;
    for (name, png) in velocity_figures(&st, f.velocity.view(), f.pore.view()) {
        out.write(name, &png)?;
    }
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
