//! `rockvox analyze contact-angle LABELS`: contact angles along the three-phase contact line of a
//! solid / wetting / non-wetting label volume (a three-phase CT segmented with
//! `rockvox segment --method multi-otsu:3` and labelled with `--labels`), by
//! `rockvox_morphology::contact_angle`.

use anyhow::{bail, Context, Result};
use rockvox::io::{Phase, Volume};
use rockvox::morphology::contact_angle::{contact_angles, ContactAngleOptions};
use std::path::Path;

pub fn contact_angle(file: &Path, vol: &Volume, sigma: f64, periodic: [bool; 3], output: Option<&Path>, json: bool) -> Result<()> {
    let labels = vol.label_data().with_context(|| file.display().to_string())?;
    let legend = vol.legend()?;
    let code = |p: Phase, what: &str| -> Result<u8> {
        legend.label_of(&p).with_context(|| {
            format!("{}: the legend has no {what} label ({legend:?}); name the three phases, e.g. --labels 0=nonwetting,1=wetting,2=solid", file.display())
        })
    };
    let codes = [code(Phase::Solid, "solid")?, code(Phase::Wetting, "wetting")?, code(Phase::NonWetting, "non-wetting")?];
    if !(0.5..=4.0).contains(&sigma) {
        bail!("--sigma {sigma}: use 0.5–4 voxels (the measured accuracy is for the default 1.25)");
    }
    let opts = ContactAngleOptions { sigma_fluid: sigma, periodic, ..Default::default() };
    let m = rockvox::progress::step("contact angles", || contact_angles(labels.view(), codes, &opts));
    let (centres, counts) = m.histogram(36);
    let doc = serde_json::json!({
        "input": file.display().to_string(),
        "count": m.count, "mean_deg": m.mean_deg, "median_deg": m.median_deg, "std_deg": m.std_deg,
        "p10_deg": m.p10_deg, "p90_deg": m.p90_deg, "sigma_fluid_voxels": sigma,
        "histogram": { "centre_deg": centres, "count": counts },
    });
    if let Some(out) = output {
        let dir = rockvox::io::atomic::OutputDir::create(out)?;
        dir.write("contact_angle.json", serde_json::to_string_pretty(&doc)?.as_bytes())?;
        let mut csv = String::from("x,y,z,theta_deg\n");
        for (p, a) in m.points.iter().zip(&m.angles_deg) {
            csv += &format!("{},{},{},{}\n", p[0], p[1], p[2], a);
        }
        dir.write("contact_points.csv", csv.as_bytes())?;
        dir.write("contact_angle.png", &rockvox::plots::histogram_png(&centres, &counts, "contact angle through the wetting fluid", "θ (degrees)", false))?;
        dir.commit()?;
    }
    if json {
        println!("{}", serde_json::to_string_pretty(&doc)?);
    } else if m.count == 0 {
        println!("no contact point measured: no place where both fluids meet the solid with the interface rising 3σ + 2 voxels ({:.1}) above it", 3.0 * sigma + 2.0);
    } else {
        println!("{} contact points: θ mean {:.1}°, median {:.1}°, sd {:.1}°, 10–90 % {:.1}–{:.1}° (through the wetting fluid)", m.count, m.mean_deg, m.median_deg, m.std_deg, m.p10_deg, m.p90_deg);
    }
    Ok(())
}
