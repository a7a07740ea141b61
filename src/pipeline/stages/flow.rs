//! The flow stage (`permeability` goal): the packed bed's porosity, tortuosities and
//! lattice-Boltzmann permeability on a section (SPEC §4b), as `aggfab flow` computes them.

use super::preset;
use crate::dem_bridge::validate::Packed;
use crate::error::Result;
use crate::flow::{Bed, FlowRequest, FlowResult, SectionRequest};
use crate::pipeline::cache::Cached;
use crate::pipeline::plan::StageId;
use crate::pipeline::run::Runner;
use crate::pipeline::scene::Scene;
use serde::{Deserialize, Serialize};

/// The flow result and the files written in the stage directory.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct FlowStageResult {
    pub result: FlowResult,
    /// The velocity-magnitude slice (SVG), if one was drawn.
    pub slice_svg: Option<String>,
}

/// Side of the central cube the `fast` preset computes the flow in when the scene names no
/// section, mm. The study's section of a fast packing (92 mm across, 94 mm high: 4 M cells at
/// 4 cells per capsule diameter) took over 6 minutes on a loaded 2-core machine, which the
/// embedded scene's one-minute run cannot carry; a 30 mm cube is ~125 k cells at 0.6 mm.
pub const FAST_CUBE_MM: f64 = 30.0;

/// The library request of the scene's `[flow]` section at the scene's fidelity, on `bed`.
pub fn flow_request(scene: &Scene, bed: &Bed) -> FlowRequest {
    let section = match scene.flow.section_mm {
        Some([z0_mm, z1_mm]) => SectionRequest::Cylinder { z0_mm, z1_mm },
        None if scene.fidelity == crate::pipeline::Fidelity::Fast => {
            // A cube about the bed's axis at mid-height, inside the container and the bed.
            let h = (FAST_CUBE_MM / 2.0)
                .min(0.99 * bed.radius_m * 1e3 / 2f64.sqrt())
                .min(0.5 * (bed.top_z_m - bed.floor_z_m) * 1e3 / 2.0);
            let zc = 0.5 * (bed.top_z_m + bed.floor_z_m) * 1e3;
            SectionRequest::Box {
                x_mm: [-h, h],
                y_mm: [-h, h],
                z_mm: [zc - h, zc + h],
            }
        }
        None => SectionRequest::Default,
    };
    FlowRequest {
        section,
        dx_mm: scene.flow.dx_mm,
        fidelity: preset(scene).flow,
        ..FlowRequest::default()
    }
}

/// The key figures of a flow result (the `flow` object of `summary.json`, and the keys of
/// `aggfab flow --json` that the issue names).
pub fn flow_figures(r: &FlowResult) -> serde_json::Value {
    serde_json::json!({
        "section": r.section.description,
        "porosity": r.porosity,
        "porosity_reference": r.porosity_reference,
        "tortuosity_geometric": r.tortuosity_geometric,
        "tortuosity_shortest": r.tortuosity_shortest,
        "tortuosity_hydraulic": r.tortuosity_hydraulic,
        "permeability_m2": r.permeability_m2,
        "permeability_darcy": r.permeability_darcy,
        "permeability_carman_kozeny_m2": r.permeability_carman_kozeny_m2,
        "carman_kozeny_ratio": r.carman_kozeny_ratio,
        "dx_mm": r.dx_mm,
        "fluid_nodes": r.fluid_nodes,
        "iterations": r.iterations,
        "mlups": r.mlups,
        "wall_s": r.wall_s,
    })
}

pub(super) fn flow_stage(
    runner: &mut Runner<'_>,
    packed: &Cached<Packed>,
) -> Result<Cached<FlowStageResult>> {
    let scene = runner.scene;
    let bed = Bed::from_packing(&packed.value.packing, "the pack stage's packing")?;
    let req = flow_request(scene, &bed);
    let threads = scene.flow.threads;
    // The solver is deterministic for any thread count (tests/it/flow_lbm.rs): not in the key.
    let key = (&packed.hash, &req);
    let origin = scene.origin.clone();
    let done = runner.stage(StageId::Flow, &key, |dir| {
        let o = crate::flow::run(&bed, &req, threads, None)
            .map_err(|e| super::scoped(&origin, "[flow]", e))?;
        let slice = crate::flow::slice_of(&o);
        let r = crate::flow::write_outputs(dir, &o.result, slice.as_ref(), None, "aggfab", &[])?;
        Ok(FlowStageResult {
            slice_svg: slice.map(|_| crate::flow::SLICE_SVG.to_string()),
            result: r,
        })
    })?;
    if scene.goals.contains(&crate::pipeline::Goal::Permeability) {
        runner.publish(
            "flow",
            &done.dir.join(crate::flow::RESULT_JSON),
            crate::flow::RESULT_JSON,
        )?;
        if let Some(f) = &done.value.slice_svg {
            runner.publish("velocity_slice", &done.dir.join(f), f)?;
        }
    }
    let figures = flow_figures(&done.value.result);
    runner.summary.flow = Some(figures.clone());
    runner.figures(StageId::Flow, figures);
    Ok(done)
}
