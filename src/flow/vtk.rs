//! The flow field as legacy VTK (binary STRUCTURED_POINTS) that ParaView opens directly.
//!
//! Point data on the cell centres of the whole grid (buffers included), SI units at the
//! operating point (the run's creeping flow scaled to the superficial velocity the result
//! quotes): `state` (0 fluid, 1 aggregate, 2 wall), `velocity` (m/s), `pressure` (Pa, relative
//! to the outlet plane). Legacy binary VTK is big-endian.

use super::compute::FlowOutcome;
use super::voxels::FLUID;
use crate::error::{Error, Result};
use std::path::Path;

/// Writes the field of `o` (which must hold a lattice run) to `path`.
pub fn write_field(path: &Path, o: &FlowOutcome) -> Result<()> {
    let (run, flow) = match (&o.run, &o.result.flow) {
        (Some(r), Some(f)) => (r, f),
        _ => return Err(Error::Internal("the VTK field needs a flow run".into())),
    };
    let v = &o.voxels;
    let [nx, ny, nz] = v.dims;
    let cells = nx * ny * nz;
    // Lattice → SI at the operating point.
    let u_scale = flow.superficial_velocity_m_s / flow.lattice.superficial;
    let p_scale = flow.pressure_gradient_pa_m / (flow.lattice.gradient / v.dx_m);
    let rho_out = {
        let z = nz - 1;
        let r = run.nodes.plane_start[z] as usize..run.nodes.plane_start[z + 1] as usize;
        let n = r.len().max(1);
        r.map(|k| run.rho[k]).sum::<f64>() / n as f64
    };
    let mut node_of = vec![u32::MAX; cells];
    for (n, &c) in run.nodes.cell.iter().enumerate() {
        node_of[c as usize] = n as u32;
    }
    crate::output::write_atomic(path, &[], |w| {
        writeln!(w, "# vtk DataFile Version 3.0")?;
        writeln!(
            w,
            "aggfab flow field: {} at {:.3} mm, velocity m/s, pressure Pa",
            v.section.describe(),
            v.dx_m * 1e3
        )?;
        writeln!(w, "BINARY\nDATASET STRUCTURED_POINTS")?;
        writeln!(w, "DIMENSIONS {nx} {ny} {nz}")?;
        let o = v.centre(0, 0, 0);
        writeln!(w, "ORIGIN {:.9e} {:.9e} {:.9e}", o[0], o[1], o[2])?;
        writeln!(w, "SPACING {0:.9e} {0:.9e} {0:.9e}", v.dx_m)?;
        writeln!(w, "POINT_DATA {cells}")?;
        writeln!(w, "SCALARS state unsigned_char 1\nLOOKUP_TABLE default")?;
        w.write_all(&v.state)?;
        writeln!(w)?;
        writeln!(w, "VECTORS velocity float")?;
        let mut buf = Vec::with_capacity(12 * nx);
        for c in 0..cells {
            let u = match node_of[c] {
                u32::MAX => [0.0f32; 3],
                n => {
                    let (r, j) = (run.rho[n as usize], run.j[n as usize]);
                    j.map(|q| (q / r * u_scale) as f32)
                }
            };
            for x in u {
                buf.extend_from_slice(&x.to_be_bytes());
            }
            if buf.len() >= 1 << 16 {
                w.write_all(&buf)?;
                buf.clear();
            }
        }
        w.write_all(&buf)?;
        buf.clear();
        writeln!(w)?;
        writeln!(w, "SCALARS pressure float 1\nLOOKUP_TABLE default")?;
        for c in 0..cells {
            let p = match node_of[c] {
                u32::MAX => 0.0f32,
                n if v.state[c] == FLUID => {
                    ((run.rho[n as usize] - rho_out) * super::lbm::lattice::CS2 * p_scale) as f32
                }
                _ => 0.0,
            };
            buf.extend_from_slice(&p.to_be_bytes());
            if buf.len() >= 1 << 16 {
                w.write_all(&buf)?;
                buf.clear();
            }
        }
        w.write_all(&buf)?;
        writeln!(w)
    })
}
