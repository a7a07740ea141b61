//! The stages of `aggfab run`: each reads plain data from its inputs, writes its files in its
//! cache directory and returns a serialisable result.

use super::cache::{Cached, hash_file};
use super::plan::StageId;
use super::presets::Preset;
use super::run::Runner;
use super::scene::Scene;
use crate::dem_bridge::analysis::analyse;
use crate::dem_bridge::sintered::{AnisotropicScale, SinteredShape, sinter};
use crate::dem_bridge::validate::{BodySource, Packed, ValidateRequest, pack};
use crate::dem_bridge::verdict::{StrengthProfile, judge, study_strength};
use crate::error::{Error, Result};
use crate::geometry::stl::{StlFormat, write_stl_file};
use crate::geometry::{self, Mesh, Shape, ShapeKind, ShapeRequest, Vec3};
use crate::slicer::{self, Overrides, SliceSettings, SliceStats};
use crate::thermal::{
    self, DebindSettings, FurnaceProgram, PartGeometry, ShrinkageTotals, ThermalMaterial,
};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// File names inside stage directories and at the top of the output directory.
pub const PART_STL: &str = "part.stl";
pub const PART_GCODE: &str = "part.gcode";
pub const LAYER_PREVIEW: &str = "layers.svg";
pub const THERMAL_CSV: &str = "thermal.csv";
pub const THERMAL_SVG: &str = "thermal.svg";
pub const COMPENSATED_STL: &str = "part-compensated.stl";
pub const PACKING_JSON: &str = "packing.json";
pub const BODIES_VTK: &str = "bodies.vtk";
pub const CONTACTS_VTK: &str = "contacts.vtk";
pub const REPORT_HTML: &str = "report.html";

/// The part, in the print frame (PD = +z).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ShapeResult {
    /// The capsule shape (None for an STL part).
    pub shape: Option<Shape>,
    /// The shape's metrics record (`aggfab shape --json`), or the STL's mesh report.
    pub record: serde_json::Value,
    pub volume_mm3: f64,
    pub bbox_mm: [f64; 3],
    pub triangles: usize,
    /// PD as given, in the part's own frame.
    pub pd: [f64; 3],
}

/// The print.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SliceResult {
    pub stats: SliceStats,
    pub repairs: Vec<String>,
}

/// The furnace.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ThermalResult {
    pub part: String,
    pub program: String,
    pub fidelity: crate::thermal::Fidelity,
    pub powder_bed: bool,
    pub shrinkage: ShrinkageTotals,
    /// `aggfab thermal --json`'s record (None when no goal needs the mass loss).
    pub summary: Option<serde_json::Value>,
    /// Which models ran (a run models only what it needs).
    pub models: Vec<String>,
}

/// The pre-compensated print.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct CompensateResult {
    pub report: serde_json::Value,
    pub scale_ld: f64,
    pub scale_pd: f64,
}

/// The sintered shape packed by the DEM.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SinterResult {
    pub compensated: bool,
    pub sintered: SinteredShape,
}

/// The verdict and the analysis behind it.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct VerdictResult {
    pub verdict: serde_json::Value,
    pub analysis: serde_json::Value,
    pub pass: bool,
    pub safety_factor: f64,
    /// Figure files written in the stage directory.
    pub figures: Vec<String>,
}

/// The report.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ReportResult {
    pub sections: Vec<String>,
}

/// Results of the stages run so far.
#[derive(Default)]
pub struct Outputs {
    pub shape: Option<Cached<ShapeResult>>,
    pub slice: Option<Cached<SliceResult>>,
    pub thermal: Option<Cached<ThermalResult>>,
    pub compensate: Option<Cached<CompensateResult>>,
    pub sinter: Option<Cached<SinterResult>>,
    pub pack: Option<Cached<Packed>>,
    pub verdict: Option<Cached<VerdictResult>>,
    pub report: Option<Cached<ReportResult>>,
}

/// Runs `stages` (in plan order).
pub fn execute(runner: &mut Runner<'_>, stages: &[StageId]) -> Result<Outputs> {
    let mut out = Outputs::default();
    for &stage in stages {
        match stage {
            StageId::Shape => out.shape = Some(shape_stage(runner)?),
            StageId::Slice => out.slice = Some(slice_stage(runner, need(&out.shape, "shape")?)?),
            StageId::Thermal => {
                out.thermal = Some(thermal_stage(runner, need(&out.slice, "slice")?)?)
            }
            StageId::Compensate => {
                out.compensate = Some(compensate_stage(
                    runner,
                    need(&out.shape, "shape")?,
                    need(&out.thermal, "thermal")?,
                )?)
            }
            StageId::Sinter => {
                out.sinter = Some(sinter_stage(
                    runner,
                    need(&out.shape, "shape")?,
                    out.thermal.as_ref(),
                )?)
            }
            StageId::Pack => out.pack = Some(pack_stage(runner, need(&out.sinter, "sinter")?)?),
            StageId::Verdict => {
                out.verdict = Some(verdict_stage(runner, need(&out.pack, "pack")?)?)
            }
            StageId::Report => out.report = Some(super::report::report_stage(runner, &out)?),
        }
    }
    Ok(out)
}

/// Refuses a bad scene before any stage runs or any output directory is made: every file the
/// planned stages read is opened and parsed, shape parameters are checked (not solved), and the
/// verdict's load must be there. The stages check again (they are also library entry points);
/// this only moves the refusal before the work.
pub fn preflight(scene: &Scene, stages: &[StageId]) -> Result<()> {
    let origin = &scene.origin;
    if stages.contains(&StageId::Shape) {
        let part = &scene.part;
        if let Some(pd) = part.pd {
            print_frame(pd).map_err(|e| scoped(origin, "[part] pd", e))?;
        }
        match &part.stl {
            Some(stl) => {
                slicer::load_stl(stl)?;
            }
            None => {
                let kind: ShapeKind = part
                    .shape
                    .as_deref()
                    .unwrap_or("tetrahedron")
                    .parse()
                    .map_err(|e| scoped(origin, "[part] shape", e))?;
                let req = ShapeRequest {
                    ar: part.ar,
                    dp_mm: part.dp_mm,
                    volume_mm3: part.volume_mm3,
                    sphericity: part.sphericity,
                    edge_mm: part.edge_mm,
                };
                geometry::solve::check_request(kind, &req, part.capsules.is_some())
                    .map_err(|e| scoped(origin, "[part]", e))?;
                if let Some(c) = &part.capsules {
                    geometry::solve::read_custom(c)?;
                }
            }
        }
    }
    if stages.contains(&StageId::Slice) {
        slice_settings(scene)?;
    }
    if stages.contains(&StageId::Thermal) {
        if let Some(p) = &scene.print.material {
            ThermalMaterial::from_toml_file(p)
                .map_err(|e| scoped(origin, "[print] material", e))?;
        }
        if let Some(p) = &scene.furnace.program {
            FurnaceProgram::from_toml_file(p)
                .map_err(|e| scoped(origin, "[furnace] program", e))?;
        }
    }
    if stages.contains(&StageId::Pack) {
        scene_kind(scene)?;
    }
    if stages.contains(&StageId::Verdict) || stages.contains(&StageId::Pack) {
        strength_of(scene)?;
    }
    if stages.contains(&StageId::Verdict) && scene.verdict.design_load_kpa.is_none() {
        return Err(Error::input(
            format!("{origin}: [verdict] design_load_kpa"),
            "the verdict needs a design load",
            "set design_load_kpa, e.g. 700",
        ));
    }
    Ok(())
}

fn need<'a, T>(v: &'a Option<T>, name: &str) -> Result<&'a T> {
    v.as_ref().ok_or_else(|| {
        Error::Internal(format!(
            "stage input '{name}' missing: the plan is out of order"
        ))
    })
}

fn preset(scene: &Scene) -> Preset {
    Preset::of(scene.fidelity)
}

/// Content hash of an optional input file, for cache keys.
fn file_key(p: &Option<PathBuf>) -> Result<Option<String>> {
    p.as_ref().map(|p| hash_file(p)).transpose()
}

fn shape_stage(runner: &mut Runner<'_>) -> Result<Cached<ShapeResult>> {
    let scene = runner.scene;
    let part = scene.part.clone();
    let res = preset(scene).geometry;
    let key = (&part, res, file_key(&part.stl)?, file_key(&part.capsules)?);
    let origin = scene.origin.clone();
    let done = runner.stage(StageId::Shape, &key, |dir| {
        let pd = part.pd.unwrap_or([0.0, 0.0, 1.0]);
        let to_print_frame = print_frame(pd).map_err(|e| scoped(&origin, "[part] pd", e))?;
        if let Some(stl) = &part.stl {
            let solid = slicer::load_stl(stl)?;
            let mesh = solid.mesh.mapped(|p| to_print_frame * p, false);
            write_stl_file(
                &dir.join(PART_STL),
                &mesh,
                StlFormat::Binary,
                &[stl.as_path()],
            )?;
            let (lo, hi) = mesh.aabb().unwrap_or((Vec3::zeros(), Vec3::zeros()));
            return Ok(ShapeResult {
                shape: None,
                record: serde_json::to_value(&solid.report).unwrap_or_default(),
                volume_mm3: mesh.signed_volume_mm3(),
                bbox_mm: [hi.x - lo.x, hi.y - lo.y, hi.z - lo.z],
                triangles: mesh.triangles.len(),
                pd,
            });
        }
        let kind: ShapeKind = part.shape.as_deref().unwrap_or("tetrahedron").parse()?;
        let custom = match &part.capsules {
            Some(p) => Some(geometry::solve::read_custom(p)?),
            None => None,
        };
        let req = ShapeRequest {
            ar: part.ar,
            dp_mm: part.dp_mm,
            volume_mm3: part.volume_mm3,
            sphericity: part.sphericity,
            edge_mm: part.edge_mm,
        };
        let (mut shape, _, _) = geometry::make_shape(kind, &req, custom, res)
            .map_err(|e| scoped(&origin, "[part]", e))?;
        // A custom shape carries its own PD; the scene's pd overrides it.
        let pd = part.pd.unwrap_or(shape.pd);
        let rot = print_frame(pd).map_err(|e| scoped(&origin, "[part] pd", e))?;
        if rot != nalgebra::Matrix3::identity() {
            shape.capsules = shape
                .capsules
                .iter()
                .map(|c| c.map(|p| rot * p, 1.0))
                .collect();
            let lift = shape.aabb().0.z;
            shape.capsules = shape
                .capsules
                .iter()
                .map(|c| c.map(|p| p - Vec3::new(0.0, 0.0, lift), 1.0))
                .collect();
        }
        shape.pd = [0.0, 0.0, 1.0];
        let metrics = geometry::measure(&shape, res);
        let mesh = geometry::mesh_shape(&shape, res)?;
        write_stl_file(&dir.join(PART_STL), &mesh, StlFormat::Binary, &[])?;
        let mut record = geometry::ShapeSummary::new(&shape, &metrics, &mesh, res);
        record.pd = pd;
        Ok(ShapeResult {
            record: serde_json::to_value(&record).unwrap_or_default(),
            volume_mm3: metrics.volume_mm3,
            bbox_mm: metrics.bbox_size_mm(),
            triangles: mesh.triangles.len(),
            pd,
            shape: Some(shape),
        })
    })?;
    if scene.goals.contains(&super::Goal::Stl) {
        runner.publish("stl", &done.dir.join(PART_STL), PART_STL)?;
    }
    runner.figures(
        StageId::Shape,
        serde_json::json!({
            "volume_mm3": done.value.volume_mm3,
            "bbox_mm": done.value.bbox_mm,
            "triangles": done.value.triangles,
            "sphericity": done.value.record.get("sphericity"),
            "convexity": done.value.record.get("convexity"),
        }),
    );
    Ok(done)
}

/// The rotation taking the part's PD onto +z.
fn print_frame(pd: [f64; 3]) -> Result<nalgebra::Matrix3<f64>> {
    let u = crate::geometry::shape::unit_pd(pd)?;
    let u = Vec3::from(u);
    if (u - Vec3::z()).norm() < 1e-12 {
        return Ok(nalgebra::Matrix3::identity());
    }
    Ok(crate::geometry::shape::rotation_taking_to_z(u))
}

/// Prefixes an input error with the scene and key it came from.
fn scoped(origin: &str, key: &str, e: Error) -> Error {
    match e {
        Error::Input { what, problem, fix } => {
            Error::input(format!("{origin}: {key}: {what}"), problem, fix)
        }
        other => other,
    }
}

/// The slicer settings a scene asks for: embedded defaults, the scene's profiles, its overrides.
pub fn slice_settings(scene: &Scene) -> Result<SliceSettings> {
    let profiles: Vec<&Path> = [&scene.print.printer, &scene.print.material]
        .into_iter()
        .flatten()
        .map(|p| p.as_path())
        .collect();
    let overrides = Overrides {
        layer_height_mm: scene.print.layer_height_mm,
        first_layer_height_mm: None,
        infill_density: scene.print.infill,
        perimeters: scene.print.perimeters.map(i64::from),
    };
    SliceSettings::load(&profiles, &overrides).map_err(|e| scoped(&scene.origin, "[print]", e))
}

fn slice_stage(
    runner: &mut Runner<'_>,
    shape: &Cached<ShapeResult>,
) -> Result<Cached<SliceResult>> {
    let scene = runner.scene;
    let settings = slice_settings(scene)?;
    let key = (
        &shape.hash,
        &scene.print,
        file_key(&scene.print.printer)?,
        file_key(&scene.print.material)?,
    );
    let stl = shape.dir.join(PART_STL);
    let done = runner.stage(StageId::Slice, &key, |dir| {
        let job = slicer::slice_file(&stl, &settings)?;
        let source = format!("{} (part of {})", PART_STL, scene.origin);
        crate::output::write_atomic(&dir.join(PART_GCODE), &[], |w| {
            slicer::write_gcode(w, &job.toolpaths, &settings, &job.stats, &source)
        })?;
        let shown = slicer::preview::representative_layers(&job.toolpaths);
        let svg = slicer::preview::layers_svg(&job.toolpaths, &shown)?;
        crate::output::write_bytes_atomic(&dir.join(LAYER_PREVIEW), &[], svg.as_bytes())?;
        Ok(SliceResult {
            repairs: job.report.repairs(),
            stats: job.stats,
        })
    })?;
    if scene.goals.contains(&super::Goal::Gcode) {
        runner.publish("gcode", &done.dir.join(PART_GCODE), PART_GCODE)?;
    }
    let st = &done.value.stats;
    runner.figures(
        StageId::Slice,
        serde_json::json!({
            "layers": st.layers,
            "hollow_layers": st.per_layer.iter().filter(|l| !l.infill_placed).count(),
            "filament_mm": st.filament_mm,
            "extruded_volume_mm3": st.extruded_volume_mm3,
            "solid_fraction": st.solid_fraction,
            "print_time_s": st.print_time_s,
        }),
    );
    Ok(done)
}

/// Reads a stage's STL back as a mesh.
pub fn read_mesh(path: &Path) -> Result<Mesh> {
    let data = crate::geometry::stl::read_stl_file(path)?;
    Ok(Mesh::from_soup(&data.triangles))
}

fn thermal_stage(
    runner: &mut Runner<'_>,
    slice: &Cached<SliceResult>,
) -> Result<Cached<ThermalResult>> {
    let scene = runner.scene;
    let origin = scene.origin.clone();
    let fidelity = preset(scene).thermal;
    // The mass-loss curve is computed only when someone reads it.
    let mass_loss = scene
        .goals
        .iter()
        .any(|g| matches!(g, super::Goal::Thermal | super::Goal::Report));
    let key = (
        &slice.hash,
        &scene.furnace,
        file_key(&scene.furnace.program)?,
        file_key(&scene.print.material)?,
        fidelity,
        mass_loss,
    );
    let done = runner.stage(StageId::Thermal, &key, |dir| {
        let material = match &scene.print.material {
            Some(p) => ThermalMaterial::from_toml_file(p)
                .map_err(|e| scoped(&origin, "[print] material", e))?,
            None => ThermalMaterial::study(),
        };
        let program = match &scene.furnace.program {
            Some(p) => FurnaceProgram::from_toml_file(p)
                .map_err(|e| scoped(&origin, "[furnace] program", e))?,
            None => FurnaceProgram::study(),
        };
        let input = slicer::stats::ThermalInput::from(&slice.value.stats);
        let part = PartGeometry::from_slice(&input, "the part")?;
        let run = thermal::simulate(&thermal::Request {
            material: &material,
            program: &program,
            part: &part,
            powder_bed: scene.furnace.powder_bed,
            fidelity,
            mass_loss,
            settings: DebindSettings::default(),
        })?;
        let summary = thermal::ThermalSummary::new(&run);
        if summary.is_some() {
            let pts = thermal::curves::history(&run, &program, &material)?;
            crate::output::write_atomic(&dir.join(THERMAL_CSV), &[], |w| {
                thermal::curves::write_csv(w, &pts)
            })?;
            let svg =
                thermal::curves::render_svg(&pts, &format!("{} — {}", part.label, program.name))?;
            crate::output::write_bytes_atomic(&dir.join(THERMAL_SVG), &[], svg.as_bytes())?;
        }
        Ok(ThermalResult {
            part: part.label.clone(),
            program: program.name.clone(),
            fidelity,
            powder_bed: scene.furnace.powder_bed,
            shrinkage: run.shrinkage.summary(),
            summary: summary.map(|s| serde_json::to_value(&s).unwrap_or_default()),
            models: run.work.models.iter().map(|m| m.to_string()).collect(),
        })
    })?;
    if scene.goals.contains(&super::Goal::Thermal) && done.value.summary.is_some() {
        runner.publish("thermal_csv", &done.dir.join(THERMAL_CSV), THERMAL_CSV)?;
        runner.publish("thermal_plot", &done.dir.join(THERMAL_SVG), THERMAL_SVG)?;
    }
    let t = &done.value;
    let get = |k: &str| {
        t.summary
            .as_ref()
            .and_then(|s| s.get(k))
            .cloned()
            .unwrap_or(serde_json::Value::Null)
    };
    runner.figures(
        StageId::Thermal,
        serde_json::json!({
            "fidelity": t.fidelity,
            "models": t.models,
            "shrinkage_ld_pct": t.shrinkage.ld_pct,
            "shrinkage_pd_pct": t.shrinkage.pd_pct,
            "shrinkage_ld_sd_pct": t.shrinkage.ld_sd_pct,
            "shrinkage_pd_sd_pct": t.shrinkage.pd_sd_pct,
            "mass_loss_partial_debind_pct": get("mass_loss_partial_debind_pct"),
            "mass_loss_total_pct": get("mass_loss_total_pct"),
            "peak_mass_loss_rate_pct_per_min": get("peak_mass_loss_rate_pct_per_min"),
            "defect_risk": get("defect_risk"),
        }),
    );
    Ok(done)
}

fn compensate_stage(
    runner: &mut Runner<'_>,
    shape: &Cached<ShapeResult>,
    thermal: &Cached<ThermalResult>,
) -> Result<Cached<CompensateResult>> {
    let key = (&shape.hash, &thermal.hash);
    let stl = shape.dir.join(PART_STL);
    let shrinkage = thermal.value.shrinkage;
    let done = runner.stage(StageId::Compensate, &key, |dir| {
        let mesh = read_mesh(&stl)?;
        // The part is in the print frame: PD = +z.
        let (scaled, report) =
            thermal::compensate::compensate_totals(&mesh, &shrinkage, Vec3::z())?;
        write_stl_file(&dir.join(COMPENSATED_STL), &scaled, StlFormat::Binary, &[])?;
        Ok(CompensateResult {
            scale_ld: report.scale_ld,
            scale_pd: report.scale_pd,
            report: serde_json::to_value(&report).unwrap_or_default(),
        })
    })?;
    if runner.scene.goals.contains(&super::Goal::CompensatedStl) {
        runner.publish(
            "compensated_stl",
            &done.dir.join(COMPENSATED_STL),
            COMPENSATED_STL,
        )?;
    }
    let r = &done.value.report;
    runner.figures(
        StageId::Compensate,
        serde_json::json!({
            "scale_ld": done.value.scale_ld,
            "scale_pd": done.value.scale_pd,
            "nominal_bbox_mm": r.get("nominal_bbox_mm"),
            "compensated_bbox_mm": r.get("compensated_bbox_mm"),
            "predicted_sintered_bbox_mm": r.get("predicted_sintered_bbox_mm"),
        }),
    );
    Ok(done)
}

fn sinter_stage(
    runner: &mut Runner<'_>,
    shape: &Cached<ShapeResult>,
    thermal: Option<&Cached<ThermalResult>>,
) -> Result<Cached<SinterResult>> {
    let scene = runner.scene;
    let compensated = scene.packing.compensated;
    let res = preset(scene).geometry;
    let Some(designed) = shape.value.shape.clone() else {
        return Err(Error::input(
            format!("{}: [part]", scene.origin),
            "the DEM needs the part as capsules, not an STL",
            "use a built-in or custom capsule shape",
        ));
    };
    // A compensated print sinters to nominal size; an uncompensated one shrinks as predicted.
    let shrink = if compensated {
        None
    } else {
        thermal.map(|t| t.value.shrinkage)
    };
    let key = (
        &shape.hash,
        compensated,
        shrink.map(|s| (s.ld_pct, s.pd_pct)),
        res,
    );
    let done = runner.stage(StageId::Sinter, &key, |_dir| {
        let scale = match shrink {
            None => AnisotropicScale::identity(),
            Some(s) => AnisotropicScale::from_shrinkage_pct(s.ld_pct, s.pd_pct, [0.0, 0.0, 1.0])?,
        };
        Ok(SinterResult {
            compensated,
            sintered: sinter(&designed, &scale, res)?,
        })
    })?;
    let s = &done.value.sintered;
    runner.figures(
        StageId::Sinter,
        serde_json::json!({
            "compensated": compensated,
            "scale_ld": s.scale.scale_ld,
            "scale_pd": s.scale.scale_pd,
            "volume_mm3": s.exact_volume_mm3,
            "capsule_volume_rel_error": s.volume_rel_error,
            "capsule_surface_rel_error": s.surface_rel_error,
        }),
    );
    Ok(done)
}

/// The material's strength section (the scene's material profile, or the study's).
fn strength_of(scene: &Scene) -> Result<StrengthProfile> {
    match &scene.print.material {
        Some(p) => {
            StrengthProfile::from_file(p).map_err(|e| scoped(&scene.origin, "[print] material", e))
        }
        None => Ok(study_strength()),
    }
}

/// The DEM scene a packing runs: a built-in kind, or a scene profile path.
fn scene_kind(scene: &Scene) -> Result<(crate::dem::SceneKind, Option<PathBuf>)> {
    let name = scene
        .packing
        .scene
        .clone()
        .unwrap_or_else(|| "compress".into());
    match name.as_str() {
        "pour" => Ok((crate::dem::SceneKind::Pour, None)),
        "compress" => Ok((crate::dem::SceneKind::Compress, None)),
        path => {
            // Scene::parse already resolved the path against the scene file's directory.
            let p = PathBuf::from(path);
            let table = crate::profile::load_table(&p)
                .map_err(|e| scoped(&scene.origin, "[packing] scene", e))?;
            let kind = table
                .get("scene")
                .and_then(|s| s.get("kind"))
                .and_then(|k| k.as_str())
                .unwrap_or("");
            let kind: crate::dem::SceneKind = kind.parse().map_err(|_| {
                Error::input(
                    format!("{}: [packing] scene", scene.origin),
                    format!(
                        "{} has no [scene] kind = \"pour\" | \"compress\"",
                        p.display()
                    ),
                    "use pour, compress, or a DEM scene profile",
                )
            })?;
            Ok((kind, Some(p)))
        }
    }
}

fn validate_request(scene: &Scene, sinter: &SinterResult) -> Result<ValidateRequest> {
    let (kind, profile) = scene_kind(scene)?;
    let p = preset(scene);
    Ok(ValidateRequest {
        body: BodySource::Capsules {
            name: "sintered part".into(),
            capsules: sinter.sintered.capsules.clone(),
        },
        scene: kind,
        profile,
        count: scene.packing.count,
        fidelity: p.dem,
        threads: scene.packing.threads,
        seed: scene.packing.seed.unwrap_or(1),
        design_load_kpa: scene.verdict.design_load_kpa.unwrap_or(1.0),
        strength: strength_of(scene)?,
        powder_bed: scene.furnace.powder_bed,
        resolution: p.geometry,
    })
}

fn pack_stage(runner: &mut Runner<'_>, sinter: &Cached<SinterResult>) -> Result<Cached<Packed>> {
    let scene = runner.scene;
    let req = validate_request(scene, &sinter.value)?;
    let (kind, profile) = scene_kind(scene)?;
    let key = (
        &sinter.hash,
        kind.name(),
        profile.as_ref().map(|p| hash_file(p)).transpose()?,
        req.count,
        req.fidelity,
        req.seed,
        req.threads,
        req.strength.sintered_density_kg_per_m3,
    );
    let show = runner.opts.progress;
    let done = runner.stage(StageId::Pack, &key, |dir| {
        // The packing is nearly all of a run's time: a bar under the stage line while it runs.
        let packed = if show {
            eprintln!();
            let bar = crate::dem::progress::DemBar::new(true);
            let mut progress = bar.callback();
            let packed = pack(&req, Some(&mut progress));
            bar.finish();
            packed?
        } else {
            pack(&req, None)?
        };
        let json = serde_json::to_vec(&packed.packing)
            .map_err(|e| Error::Internal(format!("encoding the packing: {e}")))?;
        crate::output::write_bytes_atomic(&dir.join(PACKING_JSON), &[], &json)?;
        Ok(packed)
    })?;
    if scene.goals.contains(&super::Goal::Packing) {
        runner.publish("packing", &done.dir.join(PACKING_JSON), PACKING_JSON)?;
    }
    let st = &done.value.packing.stats;
    runner.figures(
        StageId::Pack,
        serde_json::json!({
            "scene": kind.name(),
            "bodies": st.bodies,
            "porosity": st.porosity,
            "steps": st.steps,
            "simulated_s": st.simulated_s,
            "wall_s": st.wall_s,
            "max_overlap_dp": st.max_overlap_dp,
            "stop_reason": st.stop_reason,
            // What the DEM modelled (only what the scene needs: no rotation for frictionless
            // spheres, no tangential springs at μ = 0).
            "models": st.features,
        }),
    );
    Ok(done)
}

fn verdict_stage(
    runner: &mut Runner<'_>,
    packed: &Cached<Packed>,
) -> Result<Cached<VerdictResult>> {
    let scene = runner.scene;
    let strength = strength_of(scene)?;
    let design = scene.verdict.design_load_kpa.ok_or_else(|| {
        Error::input(
            format!("{}: [verdict] design_load_kpa", scene.origin),
            "the verdict needs a design load",
            "set design_load_kpa, e.g. 700",
        )
    })?;
    let key = (&packed.hash, design, &strength, scene.furnace.powder_bed);
    let done = runner.stage(StageId::Verdict, &key, |dir| {
        let p = &packed.value;
        let analysis = analyse(&p.packing, p.sphericity);
        let verdict = judge(
            &p.packing,
            &analysis,
            design,
            &strength,
            scene.furnace.powder_bed,
        )?;
        crate::dem_bridge::export::write_bodies_vtk(&dir.join(BODIES_VTK), &p.packing, &analysis)?;
        crate::dem_bridge::export::write_contacts_vtk(&dir.join(CONTACTS_VTK), &p.packing)?;
        let mut figures = Vec::new();
        for (name, svg) in crate::dem_bridge::plots::figures(&p.packing, &analysis)? {
            let file = format!("{name}.svg");
            crate::output::write_bytes_atomic(&dir.join(&file), &[], svg.as_bytes())?;
            figures.push(file);
        }
        Ok(VerdictResult {
            pass: verdict.pass,
            safety_factor: verdict.safety_factor,
            verdict: serde_json::to_value(&verdict).unwrap_or_default(),
            analysis: serde_json::to_value(&analysis).unwrap_or_default(),
            figures,
        })
    })?;
    if scene.goals.contains(&super::Goal::Verdict) {
        runner.publish("bodies_vtk", &done.dir.join(BODIES_VTK), BODIES_VTK)?;
        runner.publish("contacts_vtk", &done.dir.join(CONTACTS_VTK), CONTACTS_VTK)?;
    }
    let a = &done.value.analysis;
    let v = &done.value.verdict;
    runner.figures(
        StageId::Verdict,
        serde_json::json!({
            "pass": done.value.pass,
            "safety_factor": done.value.safety_factor,
            "design_load_kpa": design,
            "stress_q999_mpa": v.get("stress_q999_mpa"),
            "strength_mpa": v.get("strength_mpa"),
            "porosity_core": a.get("porosity_core"),
            "k_tail": a.pointer("/forces/k_tail"),
            "dist_type": a.pointer("/forces/dist_type"),
            "max_stress_ratio": v.get("max_stress_ratio"),
        }),
    );
    Ok(done)
}
