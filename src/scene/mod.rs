//! Scenes: a whole run in one TOML file — the input (a file or a generator), its voxel size, the
//! stages to run with their parameters, and the output folder. See `docs/scene.md`.
//!
//! The runner runs only the stages a scene names, in dependency order (the order of [`STAGES`]),
//! and shares results between them through [`Context`]: the pore mask and its connected components
//! are computed once, by whichever stage first needs them. Each stage adds a section to the
//! [`Report`] and its numbers to `report.json`. Output appears whole: everything is written into a
//! temporary folder beside the target, which is renamed into place at the end.

mod stages;

use crate::error::{fail, Error, Result, Within};
use crate::generate::{GeneratedInfo, GeneratorSpec};
use crate::report::Report;
use ndarray::Array3;
use rockvox_io::{parse_length, read_volume, CropBox, LabelMap, ReadOptions, Volume, VoxelData, VoxelSize};
use rockvox_morphology::Components;
use serde::Deserialize;
use std::path::{Path, PathBuf};
use std::time::Instant;

pub use stages::STAGES;

/// The scene run by `rockvox run` with no argument.
pub const DEFAULT_SCENE: &str = include_str!("default.toml");

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    pub title: Option<String>,
    pub input: Input,
    #[serde(default)]
    pub output: Output,
    /// Stage name → parameters.
    #[serde(default)]
    pub stages: toml::Table,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Input {
    /// A volume file, or a DEM pack snapshot (`.csv` from `rockvox pack`, voxelized at
    /// `voxel_size`); relative paths are relative to the scene file.
    pub path: Option<PathBuf>,
    /// Or a generator.
    pub generate: Option<GeneratorSpec>,
    /// Or a DEM proppant pack compacted between fracture faces (one concentration; the volume is
    /// the fracture at the last stress, voxelized at the spec's resolution).
    pub proppant: Option<crate::conductivity::spec::SweepSpec>,
    /// Voxel size with unit, e.g. "5.345um"; overrides the file's.
    pub voxel_size: Option<String>,
    /// Label map for files with other conventions, e.g. "0=pore,255=solid".
    pub labels: Option<String>,
    /// HDF5 dataset path.
    pub dataset: Option<String>,
    /// Crop box "x0:x1,y0:y1,z0:z1".
    pub crop: Option<String>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Output {
    pub folder: Option<PathBuf>,
}

impl Scene {
    pub fn parse(text: &str, origin: &str) -> Result<Scene> {
        let s: Scene = toml::from_str(text).within(|| origin.to_string())?;
        if [s.input.path.is_some(), s.input.generate.is_some(), s.input.proppant.is_some()].iter().filter(|&&b| b).count() != 1 {
            fail!("{origin}: [input] needs exactly one of `path`, `generate` or `proppant`");
        }
        if s.input.proppant.is_some() && s.input.voxel_size.is_some() {
            fail!("{origin}: [input] a proppant fracture takes its voxel size from its `preset` or `resolution`, not `voxel_size`");
        }
        if s.input.proppant.is_some() && s.input.crop.is_some() {
            fail!("{origin}: [input] a proppant fracture is not cropped (its conductivity stage sees the whole fracture): choose a smaller `area` instead");
        }
        for name in s.stages.keys() {
            if !STAGES.iter().any(|st| st.name == name) {
                let known: Vec<&str> = STAGES.iter().map(|s| s.name).collect();
                fail!("{origin}: unknown stage '{name}' (known stages: {})", known.join(", "));
            }
        }
        Ok(s)
    }
}

/// Results shared between stages. Cached items are computed on first use.
pub struct Context {
    pub volume: Volume,
    pub generated: Option<GeneratedInfo>,
    /// A gray image derived by a stage (the synthetic CT), for later stages.
    pub gray: Option<VoxelData>,
    /// Where stages write their files (the temporary output folder).
    pub out: PathBuf,
    pore_mask: Option<Array3<bool>>,
    components: Option<Components>,
    solid_distance2: Option<Array3<f32>>,
    /// Local thickness, integer radii [0] and exact [1].
    local_thickness: [Option<Array3<f32>>; 2],
    /// The invasion sequence of the last capillary stage (drainage, imbibition, cycle), which a
    /// later two-phase stage takes its initial state from.
    pub invasion: Option<(String, rockvox_morphology::invasion::Invasion)>,
    /// The flow field of the last permeability run, for sub-volume (REV) permeability.
    pub flow: Option<FlowField>,
    /// The folder that relative paths in stage settings are read from (the scene file's).
    pub base: PathBuf,
}

/// The velocity field of the last driven axis (lattice units, `[z][y][x]`, x y z), with the
/// sample's k along it: a window's permeability is k · ⟨u⟩_window / ⟨u⟩_sample (Darcy's law at
/// the same force).
pub struct FlowField {
    pub axis: usize,
    pub velocity: Array3<[f32; 3]>,
    pub k_md: f64,
    pub k_lattice: f64,
}

impl Context {
    pub fn new(volume: Volume, out: PathBuf) -> Self {
        Context { volume, generated: None, gray: None, out, pore_mask: None, components: None, solid_distance2: None, local_thickness: [None, None], invasion: None, flow: None, base: PathBuf::from(".") }
    }
    pub fn pore_mask(&mut self) -> Result<&Array3<bool>> {
        if self.pore_mask.is_none() {
            self.pore_mask = Some(crate::metrics::pore_mask(&self.volume)?);
        }
        Ok(self.pore_mask.as_ref().unwrap())
    }
    /// Squared distance from pore voxels to solid, computed once for every stage that needs it.
    pub fn solid_distance2(&mut self) -> Result<&Array3<f32>> {
        if self.solid_distance2.is_none() {
            let d = crate::analysis::pore_size::solid_distance2(self.pore_mask()?);
            self.solid_distance2 = Some(d);
        }
        Ok(self.solid_distance2.as_ref().unwrap())
    }
    /// Local thickness with integer or exact radii, each computed once.
    pub fn local_thickness(&mut self, radii: rockvox_morphology::thickness::Radii) -> Result<&Array3<f32>> {
        let k = usize::from(radii == rockvox_morphology::thickness::Radii::Exact);
        if self.local_thickness[k].is_none() {
            self.solid_distance2()?;
            let lt = crate::analysis::pore_size::thickness(self.pore_mask.as_ref().unwrap(), self.solid_distance2.as_ref().unwrap(), radii);
            self.local_thickness[k] = Some(lt);
        }
        Ok(self.local_thickness[k].as_ref().unwrap())
    }
    /// The pore mask, the squared distance to solid and a local thickness, borrowed together.
    pub fn pore_distance_thickness(&mut self, radii: rockvox_morphology::thickness::Radii) -> Result<(&Array3<bool>, &Array3<f32>, &Array3<f32>)> {
        self.local_thickness(radii)?;
        let k = usize::from(radii == rockvox_morphology::thickness::Radii::Exact);
        Ok((self.pore_mask.as_ref().unwrap(), self.solid_distance2.as_ref().unwrap(), self.local_thickness[k].as_ref().unwrap()))
    }
    /// 6-connected pore clusters (non-periodic), computed once.
    pub fn components(&mut self) -> Result<&Components> {
        if self.components.is_none() {
            let c = crate::progress::step("labelling pore clusters", || -> Result<Components> {
                Ok(crate::metrics::pore_components(self.pore_mask()?))
            })?;
            self.components = Some(c);
        }
        Ok(self.components.as_ref().unwrap())
    }
}

/// Load or generate the scene's input volume.
pub fn load_input(input: &Input, base: &Path) -> Result<(Volume, Option<GeneratedInfo>)> {
    let vs = match &input.voxel_size {
        Some(s) => {
            let (v, u) = parse_length(s).within(|| "[input] voxel_size".into())?;
            Some(VoxelSize::isotropic(v, u))
        }
        None => None,
    };
    let (mut vol, mut info) = if let Some(spec) = &input.proppant {
        let (v, i) = crate::progress::step("packing, compacting and voxelizing the fracture", || crate::conductivity::fracture_volume(spec, |_| {})).map_err(|e| Error::Invalid(format!("[input.proppant] {e}")))?;
        (v, Some(i))
    } else if let Some(spec) = &input.generate {
        let (v, i) = crate::progress::step("generating", || spec.generate(vs.unwrap_or_default()))
            .map_err(|e| Error::Invalid(format!("[input.generate] {}: {e}", spec.name())))?;
        (v, Some(i))
    } else if input.path.as_ref().is_some_and(|p| p.extension().is_some_and(|e| e.eq_ignore_ascii_case("csv"))) {
        // A DEM pack snapshot (sphere CSV with its box): voxelized at the scene's voxel size.
        let p = input.path.as_ref().unwrap();
        let p = if p.is_absolute() { p.clone() } else { base.join(p) };
        let um = vs
            .and_then(|v| v.metres().map(|m| m[0] * 1e6))
            .ok_or_else(|| Error::Invalid(format!("[input] {} is a sphere list: give voxel_size with a unit, e.g. \"20um\"", p.display())))?;
        let (rows, bx) = crate::io::sphere_list::read_csv(&p)?;
        let bx = bx.ok_or_else(|| Error::Invalid(format!("[input] {}: no '# box_mm' line (write snapshots with rockvox pack)", p.display())))?;
        let (v, i) = crate::progress::step("voxelizing", || crate::generate::dem_pack::voxelize_pack(&rows, &bx, um, None)).map_err(|e| Error::Invalid(format!("[input] {}: {e}", p.display())))?;
        (v, Some(i))
    } else {
        let p = input.path.as_ref().unwrap();
        let p = if p.is_absolute() { p.clone() } else { base.join(p) };
        let labels = match &input.labels {
            Some(m) => Some(m.parse::<LabelMap>().within(|| "[input] labels".into())?),
            None => None,
        };
        let opts = ReadOptions { labels, dataset: input.dataset.clone(), raw: None };
        let mut v = crate::progress::step("reading", || read_volume(&p, &opts))?;
        if let Some(vs) = vs {
            v.meta.voxel_size = vs;
        }
        (v, None)
    };
    if let Some(c) = &input.crop {
        let b: CropBox = c.parse().within(|| "[input] crop".into())?;
        vol = vol.crop(&b)?;
        // The crop is no longer periodic: its surface is left to halfway bounce-back.
        if let Some(i) = info.as_mut() {
            i.surface = None;
        }
    }
    Ok((vol, info))
}

/// Make `folder` ready to be replaced by a new run's output: refuse to clobber anything that is not
/// an earlier rockvox report.
fn check_output_folder(folder: &Path) -> Result<()> {
    if folder.exists() {
        let is_ours = folder.join("report.json").is_file();
        let empty = folder.read_dir().map(|mut d| d.next().is_none()).unwrap_or(false);
        if !is_ours && !empty {
            fail!("{}: exists and is not a rockvox output folder; choose another output folder", folder.display());
        }
    }
    Ok(())
}

/// Run a scene. `base` resolves relative input paths; `out` overrides the scene's output folder.
/// Returns the report and the folder it was written to.
pub fn run_scene(scene: &Scene, base: &Path, out: Option<&Path>) -> Result<(Report, PathBuf)> {
    let folder = out.map(Path::to_path_buf).or_else(|| scene.output.folder.clone()).unwrap_or_else(|| PathBuf::from("rockvox-out"));
    let folder = rockvox_io::atomic::named_folder(&folder)?;
    check_output_folder(&folder)?;
    // A scene replaces its output folder whole: never one that holds the user's working folder
    // or the scene itself.
    if let Ok(f) = std::fs::canonicalize(&folder) {
        for (what, p) in [("the current folder", std::env::current_dir().ok()), ("the scene's folder", std::fs::canonicalize(base).ok())] {
            if p.is_some_and(|p| p.starts_with(&f)) {
                fail!("{}: is or holds {what}, and a scene replaces its output folder whole; name a new folder (e.g. -o out)", folder.display());
            }
        }
    }
    let parent = folder.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    std::fs::create_dir_all(parent).map_err(|e| Error::Io(rockvox_io::Error::new(parent, format!("cannot create the output's parent folder: {e}"))))?;
    let _lock = rockvox_io::atomic::OutputLock::acquire(&folder)?;
    rockvox_io::atomic::remove_stale_temporaries(&folder);
    let tmp = rockvox_io::atomic::temp_path_for(&folder);
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir_all(&tmp).map_err(|e| Error::Io(rockvox_io::Error::new(&tmp, format!("cannot create: {e}"))))?;
    let result = (|| -> Result<Report> {
        let t0 = Instant::now();
        let (vol, info) = load_input(&scene.input, base)?;
        let mut report = Report::new(scene.title.clone().unwrap_or_else(|| "rockvox report".into()));
        let mut ctx = Context::new(vol, tmp.clone());
        ctx.base = base.to_path_buf();
        ctx.generated = info;
        let mut timings = serde_json::Map::new();
        timings.insert("input".into(), serde_json::json!(t0.elapsed().as_secs_f64()));
        stages::input_section(&ctx, &mut report);
        for st in STAGES.iter().filter(|s| scene.stages.contains_key(s.name)) {
            let t = Instant::now();
            let params = scene.stages.get(st.name).cloned().unwrap_or(toml::Value::Table(Default::default()));
            crate::progress::step(st.name, || (st.run)(&mut ctx, &params, &mut report)).within(|| format!("stage '{}'", st.name))?;
            timings.insert(st.name.into(), serde_json::json!(t.elapsed().as_secs_f64()));
        }
        report.json.insert("timings_s".into(), serde_json::Value::Object(timings));
        report.write(&tmp)?;
        Ok(report)
    })();
    match result {
        Ok(report) => {
            if folder.exists() {
                std::fs::remove_dir_all(&folder).map_err(|e| Error::Io(rockvox_io::Error::new(&folder, format!("cannot replace: {e}"))))?;
            }
            std::fs::rename(&tmp, &folder).map_err(|e| Error::Io(rockvox_io::Error::new(&folder, format!("cannot move the output into place: {e}"))))?;
            Ok((report, folder))
        }
        Err(e) => {
            let _ = std::fs::remove_dir_all(&tmp);
            Err(e)
        }
    }
}
