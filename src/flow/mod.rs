//! Flow through a packing (SPEC §4b): porosity, tortuosity and permeability of a section.
//!
//! - [`bed`]: the packing as the flow sees it (world capsules, container, body volumes and
//!   surfaces) and a grid for point queries;
//! - [`section`]: the cylinder cut (default: the bed less the study's 30 mm at each end) or a
//!   box with solid sides;
//! - [`voxels`]: the solid/fluid grid straight from the capsules' signed distance, with
//!   inlet/outlet buffers; [`reference`]: the section's porosity from the capsules (the
//!   yardstick for the voxels);
//! - [`tortuosity`]: the study's slice-by-slice path method; [`geodesic`]: the shortest
//!   pore-space path through the voxels;
//! - [`lbm`]: the D3Q19 lattice Boltzmann solver (TRT at Λ = 3/16, or BGK);
//!   [`zick_homsy`]: its check against simple cubic arrays of spheres;
//! - [`compute`]: the whole job and its result; [`presets`]: `fast|standard|paper`;
//! - [`correlations`]: Carman–Kozeny, the tortuosity correlation, water, the darcy;
//! - [`picture`], [`vtk`]: the velocity slice (SVG) and the field (VTK);
//! - [`palabos`]: the deck that runs the same lattice with Palabos under MPI, and its reader.
//!
//! Units: SI inside (names say `_m`, `_m2`, `_mm` where not); the solver works in lattice
//! units (cells, steps) and [`compute`] converts at the boundary.

pub mod bed;
pub mod compute;
pub mod correlations;
pub mod geodesic;
pub mod lbm;
pub mod palabos;
pub mod picture;
pub mod presets;
pub mod reference;
pub mod section;
pub mod tortuosity;
pub mod voxels;
pub mod vtk;
pub mod zick_homsy;

pub use bed::Bed;
pub use compute::{FlowOutcome, FlowRequest, FlowResult, run};
pub use section::SectionRequest;

use crate::error::Result;
use std::path::{Path, PathBuf};

/// File names written into an output directory.
pub const RESULT_JSON: &str = "flow.json";
pub const SLICE_SVG: &str = "velocity_slice.svg";
pub const FIELD_VTK: &str = "flow_field.vtk";

/// Title of the velocity picture.
pub fn slice_title(r: &FlowResult, solver: &str) -> String {
    format!(
        "|u| on the mid-plane, {} ({solver}, {:.2} mm cells)",
        r.section.description, r.dx_mm
    )
}

/// Writes the picture (and the field, when `field` holds a run) and the result JSON into
/// `dir` (created if missing); returns the result with its file list. `inputs` are never
/// overwritten.
pub fn write_outputs(
    dir: &Path,
    result: &FlowResult,
    slice: Option<&picture::Slice>,
    field: Option<&FlowOutcome>,
    solver: &str,
    inputs: &[&Path],
) -> Result<FlowResult> {
    std::fs::create_dir_all(dir).map_err(|e| {
        crate::Error::input(
            format!("--out {}", dir.display()),
            format!("cannot create the directory ({e})"),
            "choose a writable directory",
        )
    })?;
    let mut r = result.clone();
    let mut files: Vec<PathBuf> = Vec::new();
    if let Some(s) = slice {
        let svg = picture::render_svg(s, &slice_title(result, solver))?;
        let p = dir.join(SLICE_SVG);
        crate::output::write_bytes_atomic(&p, inputs, svg.as_bytes())?;
        files.push(p);
    }
    if let Some(o) = field.filter(|o| o.run.is_some()) {
        let p = dir.join(FIELD_VTK);
        crate::output::refuse_input_overwrite(&p, inputs)?;
        vtk::write_field(&p, o)?;
        files.push(p);
    }
    let p = dir.join(RESULT_JSON);
    files.push(p.clone());
    r.files = files.iter().map(|f| f.display().to_string()).collect();
    let json = serde_json::to_vec_pretty(&r)
        .map_err(|e| crate::Error::Internal(format!("encoding the flow result: {e}")))?;
    crate::output::write_bytes_atomic(&p, inputs, &json)?;
    Ok(r)
}

/// The velocity slice of an aggfab run.
pub fn slice_of(o: &FlowOutcome) -> Option<picture::Slice> {
    let run = o.run.as_ref()?;
    let q = o.result.flow.as_ref()?.lattice.superficial;
    let v = &o.voxels;
    let [nx, ny, _] = v.dims;
    let y = ny / 2;
    let cells: std::collections::HashMap<u32, usize> = run
        .nodes
        .cell
        .iter()
        .enumerate()
        .filter(|(_, c)| (**c as usize / nx) % ny == y)
        .map(|(n, c)| (*c, n))
        .collect();
    Some(picture::Slice::from_grid(v, q, |x, z| {
        cells.get(&(v.index(x, y, z) as u32)).map(|&n| {
            let (r, j) = (run.rho[n], run.j[n]);
            (j[0] * j[0] + j[1] * j[1] + j[2] * j[2]).sqrt() / r
        })
    }))
}
