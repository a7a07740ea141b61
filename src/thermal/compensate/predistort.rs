//! Compensation with a local prediction: the affine scale from the nominal print's predicted
//! box changes, its residual distortion, and the pre-distortion that removes it.
//!
//! Pre-distortion (the inverse of the predicted displacement field, iterated):
//! 1. start from the affine print `P₀` and its solved field `φ₀` (each print is sliced, so the
//!    field always belongs to the structure that would actually be printed);
//! 2. invert the field vertex by vertex: find `P₁` with `φ₀(P₁) = N` (the nominal vertex), by
//!    the fixed point `p ← p − M⁻¹(φ₀(p) − N)`, `M` the affine part of the shrinkage (a
//!    contraction with factor the field's departure from affine, ~1 %);
//! 3. slice `P₁`, solve its own field, measure its predicted sintered surface against the
//!    nominal; repeat from 2 with the new field until within the tolerance.

use super::affine::{Compensation, extents, pd_unit, scale_map};
use super::deviation::{Deviation, deviation, inverted_triangles};
use super::{CompensationMode, CompensationSettings};
use crate::error::{Error, Result};
use crate::geometry::{Capsule, Mesh, Vec3};
use crate::slicer::PrintRegions;
use crate::thermal::distortion::{LocalPrediction, LocalSettings, Sintering};
use crate::thermal::from_slice::Printer;
use crate::thermal::sintering::StructureStrains;
use serde::Serialize;
use std::time::Instant;

/// Largest number of fixed-point steps of the vertex-wise inversion.
const INVERSION_STEPS: usize = 30;

/// What the pre-distortion did.
#[derive(Clone, Debug, Serialize)]
pub struct PredistortReport {
    /// Re-slice/re-solve rounds made.
    pub rounds: usize,
    /// Residual distortion of the affine start and after each round, mm.
    pub residual_history_mm: Vec<f64>,
    pub tolerance_mm: f64,
    pub converged: bool,
    /// Largest move of a vertex away from the affine print, mm.
    pub max_shift_from_affine_mm: f64,
}

/// The compensation report of a local prediction (`aggfab compensate --json`).
#[derive(Clone, Debug, Serialize)]
pub struct LocalCompensation {
    pub mode: CompensationMode,
    /// Scale factors and boxes: the affine factors; `compensated_bbox_mm` is the print to make
    /// (the pre-distorted one in that mode), `predicted_sintered_bbox_mm` its predicted
    /// sintered box, `uncompensated_*` the part printed at nominal size.
    #[serde(flatten)]
    pub boxes: Compensation,
    /// Residual distortion of the print to make: the largest deviation of its predicted
    /// sintered surface from the nominal one (best-fit rigid alignment), mm, and its RMS.
    pub residual_distortion_mm: f64,
    pub residual_distortion_rms_mm: f64,
    /// The same for the affine print (in either mode, for comparison).
    pub residual_distortion_affine_mm: f64,
    pub residual_distortion_affine_rms_mm: f64,
    pub predistortion: Option<PredistortReport>,
    /// The part printed at nominal size: its predicted shrinkage, dimension by dimension.
    pub nominal_print: LocalPrediction,
    /// The print to make, sintered.
    pub output_print: LocalPrediction,
    /// The output mesh is a closed manifold, and no triangle folded over.
    pub watertight: bool,
    pub inverted_triangles: usize,
    /// Wall time of the affine compensation (nominal and affine prints sliced and solved) and
    /// of the pre-distortion rounds, s. Shown by the CLI, never serialized: a stage result
    /// must be the same bytes on every run (the pipeline's cache and kill tests compare them).
    #[serde(skip)]
    pub affine_s: f64,
    #[serde(skip)]
    pub predistort_s: Option<f64>,
}

/// A local compensation with its meshes.
pub struct LocalCompensationRun {
    pub report: LocalCompensation,
    /// The print to make (part frame).
    pub output: Mesh,
    /// Its predicted sintered surface against the nominal (aligned mesh, signed distances).
    pub sintered_output: Deviation,
    /// The part printed at nominal size, sintered.
    pub sintered_nominal: Mesh,
}

/// Box extents of `v`'s points along the file axes.
fn box_of(mesh: &Mesh) -> [f64; 3] {
    extents(mesh)
}

/// Per file axis, the relative SD of a box extent from the print-frame dimension SDs
/// (PD, LD x, LD y): `σ_a = √Σ_b R_ba² σ_b²` with R the print frame's rotation.
fn file_axis_sd(p: &LocalPrediction, rotation: &nalgebra::Matrix3<f64>) -> [f64; 3] {
    // print-frame axes x, y, z
    let sd = [
        p.dimensions[1].sd_pct / 100.0,
        p.dimensions[2].sd_pct / 100.0,
        p.dimensions[0].sd_pct / 100.0,
    ];
    std::array::from_fn(|a| {
        (0..3)
            .map(|b| (rotation[(b, a)] * sd[b]).powi(2))
            .sum::<f64>()
            .sqrt()
    })
}

fn band(b: [f64; 3], sd: [f64; 3], sign: f64) -> [f64; 3] {
    std::array::from_fn(|a| b[a] * (1.0 + sign * sd[a]))
}

/// Solves the print of `mesh` (sliced with `printer` unless `regions` are given), warm-started
/// from `prior` (see [`Sintering::new_warm`]).
fn solve(
    mesh: &Mesh,
    regions: Option<&PrintRegions>,
    printer: &Printer,
    structures: &StructureStrains,
    local: &LocalSettings,
    label: &str,
    prior: Option<(&Sintering, &(dyn Fn(Vec3) -> Vec3 + Sync), Vec3)>,
) -> Result<Sintering> {
    let print;
    let regions = match regions {
        Some(r) => r,
        None => {
            print = printer.print(mesh, label)?;
            &print.regions
        }
    };
    Sintering::new_warm(regions, printer.pd, structures, local, prior)
}

/// Compensates `nominal` (part frame) printed by `printer`: the nominal print's structure from
/// `nominal_regions` (an aggfab G-code) or from slicing; every compensated print is sliced by
/// `printer`. `capsules` (part frame) get their axes reported.
pub fn compensate_local(
    nominal: &Mesh,
    capsules: &[Capsule],
    nominal_regions: Option<&PrintRegions>,
    printer: &Printer,
    structures: &StructureStrains,
    local: &LocalSettings,
    settings: &CompensationSettings,
) -> Result<LocalCompensationRun> {
    let d = pd_unit(printer.pd)?;
    if !(settings.tolerance_mm.is_finite() && settings.tolerance_mm > 0.0) {
        return Err(Error::input(
            "--tolerance-mm",
            format!("{} mm is not a positive tolerance", settings.tolerance_mm),
            "give the pre-distortion tolerance in mm, e.g. --tolerance-mm 0.02",
        ));
    }
    let t0 = Instant::now();
    // The part printed at nominal size.
    let s_nom = solve(
        nominal,
        nominal_regions,
        printer,
        structures,
        local,
        "nominal print",
        None,
    )?;
    let nominal_print = s_nom.predict_mesh(nominal, capsules)?;
    let (sintered_nominal, _) = s_nom.sintered_mesh(nominal)?;
    let (s_ld, s_pd) = (
        nominal_print.shrinkage_ld_pct / 100.0,
        nominal_print.shrinkage_pd_pct / 100.0,
    );
    if !(s_ld < 0.95 && s_pd < 0.95 && s_ld > -0.95 && s_pd > -0.95) {
        return Err(Error::numerical(
            "predicted shrinkage",
            format!(
                "LD {:.2} %, PD {:.2} % cannot be compensated",
                100.0 * s_ld,
                100.0 * s_pd
            ),
            "check the material profile's shrinkage table and the furnace program",
        ));
    }
    let (k_ld, k_pd) = (1.0 / (1.0 - s_ld), 1.0 / (1.0 - s_pd));
    let a = super::affine::anchor(nominal, d);
    let affine = nominal.mapped(scale_map(k_ld, k_pd, d, a), false);
    // (A warm start from the nominal print's field, scaled by the affine map, was tried: it
    // took more iterations than the affine start, the two prints' structures differ too much.)
    let s_aff = solve(
        &affine,
        None,
        printer,
        structures,
        local,
        "affine print",
        None,
    )?;
    let (sint_aff, t_aff) = s_aff.sintered_mesh(&affine)?;
    let dev_aff = deviation(&sint_aff, nominal, true)?;
    let affine_s = t0.elapsed().as_secs_f64();

    let (output, s_out, dev_out, predistortion, predistort_s) = match settings.mode {
        CompensationMode::Affine => (affine.clone(), s_aff, dev_aff.clone(), None, None),
        CompensationMode::Predistort => {
            let t1 = Instant::now();
            // M⁻¹: the affine part of the shrinkage, undone.
            let undo = scale_map(k_ld, k_pd, d, Vec3::zeros());
            let targets: Vec<Vec3> = nominal.vertices.iter().map(|v| Vec3::from(*v)).collect();
            let mut print = affine.clone();
            let (mut field, mut gauge) = (s_aff, t_aff);
            let mut history = vec![dev_aff.max_mm];
            let mut dev = dev_aff.clone();
            let mut rounds = 0;
            while dev.max_mm > settings.tolerance_mm && rounds < settings.max_rounds {
                let mut next = print.clone();
                for (v, target) in next.vertices.iter_mut().zip(&targets) {
                    let mut p = Vec3::from(*v);
                    for _ in 0..INVERSION_STEPS {
                        let r = field.map_point(p, gauge)? - target;
                        if r.norm() < 0.01 * settings.tolerance_mm {
                            break;
                        }
                        p -= undo(r);
                    }
                    *v = [p.x, p.y, p.z];
                }
                rounds += 1;
                let same = |x: Vec3| x;
                let s = solve(
                    &next,
                    None,
                    printer,
                    structures,
                    local,
                    "pre-distorted print",
                    Some((&field, &same, Vec3::repeat(1.0))),
                )?;
                let (sint, t) = s.sintered_mesh(&next)?;
                dev = deviation(&sint, nominal, true)?;
                history.push(dev.max_mm);
                print = next;
                field = s;
                gauge = t;
            }
            let shift = print
                .vertices
                .iter()
                .zip(&affine.vertices)
                .map(|(p, q)| (Vec3::from(*p) - Vec3::from(*q)).norm())
                .fold(0.0, f64::max);
            let report = PredistortReport {
                rounds,
                residual_history_mm: history,
                tolerance_mm: settings.tolerance_mm,
                converged: dev.max_mm <= settings.tolerance_mm,
                max_shift_from_affine_mm: shift,
            };
            let secs = t1.elapsed().as_secs_f64();
            (print, field, dev, Some(report), Some(secs))
        }
    };
    let output_print = s_out.predict_mesh(&output, capsules)?;
    let rot = s_out.frame.rotation;
    let sd_out = file_axis_sd(&output_print, &rot);
    let sd_nom = file_axis_sd(&nominal_print, &rot);
    let sint_out_box = box_of(&s_out.sintered_mesh(&output)?.0);
    let sint_nom_box = box_of(&sintered_nominal);
    let sd_ld = nominal_print.shrinkage_ld_sd_pct / 100.0;
    let sd_pd = nominal_print.shrinkage_pd_sd_pct / 100.0;
    let boxes = Compensation {
        pd: [d.x, d.y, d.z],
        anchor_mm: [a.x, a.y, a.z],
        shrinkage_ld_pct: 100.0 * s_ld,
        shrinkage_ld_sd_pct: 100.0 * sd_ld,
        shrinkage_pd_pct: 100.0 * s_pd,
        shrinkage_pd_sd_pct: 100.0 * sd_pd,
        scale_ld: k_ld,
        scale_pd: k_pd,
        scale_ld_band: [1.0 / (1.0 - (s_ld - sd_ld)), 1.0 / (1.0 - (s_ld + sd_ld))],
        scale_pd_band: [1.0 / (1.0 - (s_pd - sd_pd)), 1.0 / (1.0 - (s_pd + sd_pd))],
        nominal_bbox_mm: box_of(nominal),
        compensated_bbox_mm: box_of(&output),
        predicted_sintered_bbox_mm: sint_out_box,
        predicted_sintered_bbox_small_mm: band(sint_out_box, sd_out, -1.0),
        predicted_sintered_bbox_large_mm: band(sint_out_box, sd_out, 1.0),
        uncompensated_sintered_bbox_mm: sint_nom_box,
        uncompensated_sintered_bbox_small_mm: band(sint_nom_box, sd_nom, -1.0),
        uncompensated_sintered_bbox_large_mm: band(sint_nom_box, sd_nom, 1.0),
    };
    let topo = output.topology();
    let inverted = inverted_triangles(nominal, &output);
    let report = LocalCompensation {
        mode: settings.mode,
        boxes,
        residual_distortion_mm: dev_out.max_mm,
        residual_distortion_rms_mm: dev_out.rms_mm,
        residual_distortion_affine_mm: dev_aff.max_mm,
        residual_distortion_affine_rms_mm: dev_aff.rms_mm,
        predistortion,
        nominal_print,
        output_print,
        watertight: topo.is_closed_manifold(),
        inverted_triangles: inverted,
        affine_s,
        predistort_s,
    };
    Ok(LocalCompensationRun {
        report,
        output,
        sintered_output: dev_out,
        sintered_nominal,
    })
}
