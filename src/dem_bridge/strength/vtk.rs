//! The stress fields of the worst particles as legacy VTK (ParaView, meshio).
//!
//! One UNSTRUCTURED_GRID in world coordinates (m, like `bodies.vtk`, so it overlays the
//! packing): each particle analysed by FE as its tetrahedra (VTK type 10), each analysed by the
//! frame model as its union's surface triangles (type 5) with the beam field at the vertices.
//! Cell data: `body_id`, `max_principal_stress_mpa` (a tetrahedron's largest value, a triangle's
//! vertex mean). Colour by `max_principal_stress_mpa` to see where each particle is loaded.

use super::fe::FeOptions;
use super::material::Material;
use super::packing::{BodyLoads, PackingStrength, frame_export_field};
use super::particle::ExportField;
use crate::error::Result;
use std::path::Path;

/// Writes the fields of `bodies` (indices into `loads`).
pub fn write_worst_vtk(
    path: &Path,
    bodies: &[usize],
    loads: &[BodyLoads],
    strength: &PackingStrength,
    material: &Material,
    fe_opts: &FeOptions,
) -> Result<()> {
    let mut points: Vec<[f64; 3]> = Vec::new();
    let mut cells: Vec<(u8, Vec<usize>, usize, f64)> = Vec::new();
    for &i in bodies {
        let b = &loads[i];
        let field = match strength.fields.iter().find(|(k, _)| *k == i) {
            Some((_, f)) => f.clone(),
            None => frame_export_field(b, material, fe_opts)?,
        };
        let base = points.len();
        let world = |p: &crate::geometry::Vec3| {
            let w = b.centre_m + p * 1e-3;
            [w.x, w.y, w.z]
        };
        match field {
            ExportField::Volume {
                nodes_mm,
                tets,
                stress_mpa,
            } => {
                points.extend(nodes_mm.iter().map(world));
                for (t, s) in tets.iter().zip(stress_mpa) {
                    cells.push((10, t.iter().map(|v| base + *v as usize).collect(), i, s));
                }
            }
            ExportField::Surface {
                nodes_mm,
                triangles,
                stress_mpa,
            } => {
                points.extend(nodes_mm.iter().map(world));
                for t in &triangles {
                    let s = t.iter().map(|v| stress_mpa[*v as usize]).sum::<f64>() / 3.0;
                    cells.push((5, t.iter().map(|v| base + *v as usize).collect(), i, s));
                }
            }
        }
    }
    crate::output::write_atomic(path, &[], |w| {
        writeln!(
            w,
            "# vtk DataFile Version 3.0\naggfab: stress fields of the worst particles (MPa)\nASCII\nDATASET UNSTRUCTURED_GRID"
        )?;
        writeln!(w, "POINTS {} double", points.len())?;
        for p in &points {
            writeln!(w, "{:.9e} {:.9e} {:.9e}", p[0], p[1], p[2])?;
        }
        let size: usize = cells.iter().map(|c| c.1.len() + 1).sum();
        writeln!(w, "CELLS {} {size}", cells.len())?;
        for (_, v, _, _) in &cells {
            write!(w, "{}", v.len())?;
            for k in v {
                write!(w, " {k}")?;
            }
            writeln!(w)?;
        }
        writeln!(w, "CELL_TYPES {}", cells.len())?;
        for c in &cells {
            writeln!(w, "{}", c.0)?;
        }
        writeln!(w, "CELL_DATA {}", cells.len())?;
        writeln!(w, "SCALARS body_id int 1\nLOOKUP_TABLE default")?;
        for c in &cells {
            writeln!(w, "{}", c.2)?;
        }
        writeln!(
            w,
            "SCALARS max_principal_stress_mpa double 1\nLOOKUP_TABLE default"
        )?;
        for c in &cells {
            writeln!(w, "{:.6e}", if c.3.is_finite() { c.3 } else { 0.0 })?;
        }
        Ok(())
    })
}
