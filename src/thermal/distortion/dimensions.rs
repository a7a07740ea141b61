//! The principal dimensions of a sintered print and their uncertainty: the bounding box along
//! PD and along the two layer-plane axes of the print frame, and for capsule parts each
//! capsule's axis (cap centre to cap centre).
//!
//! Uncertainty: every displacement is linear in the four calibration strains (hollow LD/PD,
//! solid LD/PD, [`super::field`]), measured on different cuboids and taken as independent, so a
//! dimension `D` with sensitivities `∂D/∂e_k` has `σ_D² = Σ (∂D/∂e_k·σ_k)²` (first order; a
//! box extent's sensitivity is that of the two vertices that attain it).

use super::Sintering;
use crate::error::{Error, Result};
use crate::geometry::{Capsule, Mesh, Vec3};
use serde::{Deserialize, Serialize};

/// One principal dimension, printed and sintered.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Dimension {
    pub name: String,
    /// Printed (as sliced) and predicted sintered extent, mm.
    pub printed_mm: f64,
    pub sintered_mm: f64,
    /// Linear shrinkage of this dimension, % (positive = shrinks), and its SD.
    pub shrinkage_pct: f64,
    pub sd_pct: f64,
}

/// One capsule's axis (cap centre to cap centre).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct CapsuleChange {
    pub index: usize,
    /// Angle between the axis and the print direction, degrees (0: along PD, 90: in a layer).
    pub angle_to_pd_deg: f64,
    pub printed_axis_mm: f64,
    pub sintered_axis_mm: f64,
    pub shrinkage_pct: f64,
    pub sd_pct: f64,
}

/// What the local model predicts for a print.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct LocalPrediction {
    /// The model in words.
    pub model: String,
    /// Bounding box along PD (build axis), print-frame x and y (layer plane).
    pub dimensions: Vec<Dimension>,
    /// Shrinkage of the box along PD and in the layer plane (mean of the two layer-plane axes),
    /// %, with SDs: the part's `shrinkage_pd_pct` / `shrinkage_ld_pct`.
    pub shrinkage_pd_pct: f64,
    pub shrinkage_pd_sd_pct: f64,
    pub shrinkage_ld_pct: f64,
    pub shrinkage_ld_sd_pct: f64,
    pub capsules: Vec<CapsuleChange>,
    /// Printed material in contour-only and in infilled structure (share of the volume, by
    /// the bricks' infill weight) and the volume-weighted infill weight.
    pub hollow_volume_share: f64,
    pub infilled_volume_share: f64,
    /// Strain-field numerics: brick size, bricks with material, degrees of freedom, CG
    /// iterations of the two solves, wall time of grid and solve.
    pub cell_mm: f64,
    pub material_bricks: usize,
    pub dofs: usize,
    pub cg_iterations: [usize; 2],
    /// Wall time, s; not serialized (a stage result must be the same bytes on every run).
    #[serde(skip)]
    pub solve_s: f64,
}

/// Sensitivity-weighted SD: `sqrt(Σ (g_k σ_k)²)`.
fn propagate(g: &[f64; 4], sd: &[f64; 4]) -> f64 {
    g.iter()
        .zip(sd)
        .map(|(a, b)| (a * b).powi(2))
        .sum::<f64>()
        .sqrt()
}

impl Sintering {
    /// The dimensions of `points` (part frame; a mesh's vertices, or region outline samples)
    /// printed and sintered, and for `capsules` (part frame) their axes.
    pub fn predict(&self, points: &[Vec3], capsules: &[Capsule]) -> Result<LocalPrediction> {
        if points.is_empty() {
            return Err(Error::input(
                "part",
                "has no points to measure",
                "give a non-empty mesh",
            ));
        }
        let bed: Vec<Vec3> = points.iter().map(|p| self.frame.to_bed(*p)).collect();
        let units = bed
            .iter()
            .map(|q| self.field.unit_responses(*q))
            .collect::<Result<Vec<_>>>()?;
        let e = &self.strains;
        let moved: Vec<Vec3> = bed
            .iter()
            .zip(&units)
            .map(|(q, u)| q + u[0] * e[0] + u[1] * e[1] + u[2] * e[2] + u[3] * e[3])
            .collect();
        let extent = |v: &[Vec3], a: usize| {
            let (mut lo, mut hi) = ((f64::INFINITY, 0usize), (f64::NEG_INFINITY, 0usize));
            for (i, p) in v.iter().enumerate() {
                if p[a] < lo.0 {
                    lo = (p[a], i);
                }
                if p[a] > hi.0 {
                    hi = (p[a], i);
                }
            }
            (hi.0 - lo.0, lo.1, hi.1)
        };
        // (shrinkage fraction, its gradient in the four strains) per axis x, y, z.
        let mut axes = Vec::new();
        let mut dims = Vec::new();
        for (a, name) in [
            (2, "PD (build axis)"),
            (0, "LD, print-frame x"),
            (1, "LD, print-frame y"),
        ] {
            let (d0, _, _) = extent(&bed, a);
            let (d1, lo, hi) = extent(&moved, a);
            let mut g = [0.0; 4];
            for (k, gk) in g.iter_mut().enumerate() {
                // s = 1 − D'/D: ∂s/∂e_k = −(U_k(hi) − U_k(lo))_a / D.
                *gk = -(units[hi][k][a] - units[lo][k][a]) / d0.max(1e-12);
            }
            let s = 1.0 - d1 / d0.max(1e-12);
            dims.push(Dimension {
                name: name.to_string(),
                printed_mm: d0,
                sintered_mm: d1,
                shrinkage_pct: 100.0 * s,
                sd_pct: 100.0 * propagate(&g, &self.sds),
            });
            axes.push((s, g));
        }
        let ld_s = 0.5 * (axes[1].0 + axes[2].0);
        let ld_g: [f64; 4] = std::array::from_fn(|k| 0.5 * (axes[1].1[k] + axes[2].1[k]));
        let mut caps = Vec::with_capacity(capsules.len());
        for (index, c) in capsules.iter().enumerate() {
            let (a, b) = (self.frame.to_bed(c.a()), self.frame.to_bed(c.b()));
            let (ua, ub) = (self.field.unit_responses(a)?, self.field.unit_responses(b)?);
            let da = a + ua[0] * e[0] + ua[1] * e[1] + ua[2] * e[2] + ua[3] * e[3];
            let db = b + ub[0] * e[0] + ub[1] * e[1] + ub[2] * e[2] + ub[3] * e[3];
            let l0 = (b - a).norm();
            if l0 < 1e-9 {
                continue;
            }
            let l1 = (db - da).norm();
            let dir = (db - da) / l1.max(1e-12);
            let g: [f64; 4] = std::array::from_fn(|k| -(ub[k] - ua[k]).dot(&dir) / l0);
            let cos = ((b - a) / l0).z.abs().min(1.0);
            caps.push(CapsuleChange {
                index,
                angle_to_pd_deg: cos.acos().to_degrees(),
                printed_axis_mm: l0,
                sintered_axis_mm: l1,
                shrinkage_pct: 100.0 * (1.0 - l1 / l0),
                sd_pct: 100.0 * propagate(&g, &self.sds),
            });
        }
        let (vh, vi) = self.field.grid.material_volumes_mm3();
        let total = (vh + vi).max(1e-300);
        Ok(LocalPrediction {
            model: format!(
                "local strains per printed region (contour only = hollow cuboid, infilled at ρ = mix of the cuboids, transversely isotropic about PD), sintered shape by the inherent-strain method (linear elasticity, eigenstrains on {} mm bricks one layer tall, ν = {})",
                self.settings.cell_mm, self.settings.poisson_ratio
            ),
            shrinkage_pd_pct: 100.0 * axes[0].0,
            shrinkage_pd_sd_pct: 100.0 * propagate(&axes[0].1, &self.sds),
            shrinkage_ld_pct: 100.0 * ld_s,
            shrinkage_ld_sd_pct: 100.0 * propagate(&ld_g, &self.sds),
            dimensions: dims,
            capsules: caps,
            hollow_volume_share: vh / total,
            infilled_volume_share: vi / total,
            cell_mm: self.settings.cell_mm,
            material_bricks: self.field.grid.material.iter().filter(|m| **m).count(),
            dofs: self.field.dofs(),
            cg_iterations: [
                self.field.stats[0].iterations,
                self.field.stats[1].iterations,
            ],
            solve_s: self.solve_s,
        })
    }

    /// [`Sintering::predict`] on a mesh's vertices.
    pub fn predict_mesh(&self, mesh: &Mesh, capsules: &[Capsule]) -> Result<LocalPrediction> {
        let pts: Vec<Vec3> = mesh.vertices.iter().map(|v| Vec3::from(*v)).collect();
        self.predict(&pts, capsules)
    }
}
