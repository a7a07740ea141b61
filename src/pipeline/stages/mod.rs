//! The stages of `aggfab run`: each reads plain data from its inputs, writes its files in its
//! cache directory and returns a serialisable result.

use super::cache::{Cached, hash_file};
use super::plan::StageId;
use super::presets::Preset;
use super::run::Runner;
use super::scene::Scene;
use crate::dem_bridge::validate::Packed;
use crate::error::{Error, Result};
use crate::geometry::{self, ShapeKind, ShapeRequest};
use crate::slicer;
use crate::thermal::{FurnaceProgram, ThermalMaterial};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

mod compensate;
mod flow;
mod pack;
mod shape;
mod sinter;
mod slice;
mod thermal;
mod verdict;

pub use compensate::CompensateResult;
use compensate::compensate_stage;
use flow::flow_stage;
pub use flow::{FlowStageResult, flow_figures, flow_request};
use pack::{pack_stage, scene_kind};
pub use shape::ShapeResult;
use shape::{print_frame, shape_stage};
pub use sinter::SinterResult;
use sinter::sinter_stage;
use slice::slice_stage;
pub use slice::{SliceResult, read_mesh, slice_settings};
pub use thermal::ThermalResult;
use thermal::thermal_stage;
pub use verdict::VerdictResult;
use verdict::{strength_of, verdict_stage};

/// File names inside stage directories and at the top of the output directory.
pub const PART_STL: &str = "part.stl";
pub const PART_GCODE: &str = "part.gcode";
pub const LAYER_PREVIEW: &str = "layers.svg";
pub const THERMAL_CSV: &str = "thermal.csv";
pub const THERMAL_SVG: &str = "thermal.svg";
pub const COMPENSATED_STL: &str = "part-compensated.stl";
pub const COMPENSATION_SVG: &str = "compensation.svg";
pub const PACKING_JSON: &str = "packing.json";
pub const BODIES_VTK: &str = "bodies.vtk";
pub const CONTACTS_VTK: &str = "contacts.vtk";
/// The stress fields of the verdict's worst particles.
pub const WORST_VTK: &str = "worst_particles.vtk";
pub const REPORT_HTML: &str = "report.html";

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
    pub flow: Option<Cached<FlowStageResult>>,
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
                out.thermal = Some(thermal_stage(
                    runner,
                    need(&out.shape, "shape")?,
                    need(&out.slice, "slice")?,
                )?)
            }
            StageId::Compensate => {
                out.compensate = Some(compensate_stage(
                    runner,
                    need(&out.shape, "shape")?,
                    need(&out.slice, "slice")?,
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
            StageId::Flow => out.flow = Some(flow_stage(runner, need(&out.pack, "pack")?)?),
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

/// Prefixes an input error with the scene and key it came from.
fn scoped(origin: &str, key: &str, e: Error) -> Error {
    match e {
        Error::Input { what, problem, fix } => {
            Error::input(format!("{origin}: {key}: {what}"), problem, fix)
        }
        other => other,
    }
}
