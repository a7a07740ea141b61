//! Affine pre-compensation (SPEC §3): scale the part by `1/(1 − s_LD)` in the layer plane and
//! `1/(1 − s_PD)` along the print direction, so that it sinters to nominal size.
//!
//! The maps are linear in the print frame: `x' = a + M·(x − a)` with
//! `M = f_LD·I + (f_PD − f_LD)·d·dᵀ` (d the unit print direction, f the length factor). The
//! anchor `a` is the centre of the part's bounding box moved along `d` to the part's lowest
//! point, so a part standing on the bed (PD = +z) stays on the bed, centred where it was.

use crate::error::{Error, Result};
use crate::geometry::{Mesh, Vec3};
use crate::thermal::sintering::{ShrinkagePrediction, ShrinkageTotals};
use serde::Serialize;

/// The compensation report.
#[derive(Clone, Debug, Serialize)]
pub struct Compensation {
    /// Unit print direction in the part's frame.
    pub pd: [f64; 3],
    /// Fixed point of the scaling, mm.
    pub anchor_mm: [f64; 3],
    /// Predicted total shrinkage and its SD, %.
    pub shrinkage_ld_pct: f64,
    pub shrinkage_ld_sd_pct: f64,
    pub shrinkage_pd_pct: f64,
    pub shrinkage_pd_sd_pct: f64,
    /// Scale factors applied: `1/(1 − s)`.
    pub scale_ld: f64,
    pub scale_pd: f64,
    /// Factors for shrinkage at mean ± 1 SD (the compensation a different calibration part
    /// would have asked for): [for s − SD, for s + SD].
    pub scale_ld_band: [f64; 2],
    pub scale_pd_band: [f64; 2],
    /// Bounding-box extents along the file's x, y, z, mm.
    pub nominal_bbox_mm: [f64; 3],
    pub compensated_bbox_mm: [f64; 3],
    /// The compensated part after sintering (should equal nominal), and its band at shrinkage
    /// mean + 1 SD (smaller) and mean − 1 SD (larger).
    pub predicted_sintered_bbox_mm: [f64; 3],
    pub predicted_sintered_bbox_small_mm: [f64; 3],
    pub predicted_sintered_bbox_large_mm: [f64; 3],
    /// The part printed without compensation, after sintering, with the same band.
    pub uncompensated_sintered_bbox_mm: [f64; 3],
    pub uncompensated_sintered_bbox_small_mm: [f64; 3],
    pub uncompensated_sintered_bbox_large_mm: [f64; 3],
}

/// Parses a print direction "X,Y,Z" (any length, normalised).
pub fn parse_pd(text: &str) -> Result<Vec3> {
    let bad = |problem: String| {
        Error::input(
            "--pd",
            problem,
            "give the print direction as three numbers, e.g. --pd 0,0,1 (build axis +z)",
        )
    };
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        return Err(bad(format!(
            "'{text}' is not three comma-separated numbers"
        )));
    }
    let mut v = [0.0; 3];
    for (k, p) in parts.iter().enumerate() {
        v[k] = p
            .parse::<f64>()
            .map_err(|_| bad(format!("'{p}' is not a number")))?;
    }
    pd_unit(Vec3::from(v))
}

/// Checks and normalises a print direction.
pub fn pd_unit(pd: Vec3) -> Result<Vec3> {
    if !pd.iter().all(|c| c.is_finite()) || pd.norm() < 1e-12 {
        return Err(Error::input(
            "--pd",
            format!("({}, {}, {}) is not a direction", pd.x, pd.y, pd.z),
            "give a non-zero finite vector, e.g. --pd 0,0,1",
        ));
    }
    Ok(pd.normalize())
}

/// The linear map scaling lengths by `f_ld` in the layer plane and `f_pd` along `d` about `a`.
pub fn scale_map(f_ld: f64, f_pd: f64, d: Vec3, a: Vec3) -> impl Fn(Vec3) -> Vec3 {
    move |x: Vec3| {
        let r = x - a;
        a + r * f_ld + d * ((f_pd - f_ld) * d.dot(&r))
    }
}

pub fn extents(mesh: &Mesh) -> [f64; 3] {
    match mesh.aabb() {
        Some((lo, hi)) => {
            let e = hi - lo;
            [e.x, e.y, e.z]
        }
        None => [0.0; 3],
    }
}

fn mapped_extents(mesh: &Mesh, f: &dyn Fn(Vec3) -> Vec3) -> [f64; 3] {
    let mut lo = Vec3::repeat(f64::INFINITY);
    let mut hi = Vec3::repeat(f64::NEG_INFINITY);
    for v in &mesh.vertices {
        let p = f(Vec3::from(*v));
        lo = lo.inf(&p);
        hi = hi.sup(&p);
    }
    let e = hi - lo;
    [e.x, e.y, e.z]
}

/// The anchor: bounding-box centre moved along `d` to the part's lowest point.
pub fn anchor(mesh: &Mesh, d: Vec3) -> Vec3 {
    let (lo, hi) = mesh.aabb().unwrap_or((Vec3::zeros(), Vec3::zeros()));
    let c = (lo + hi) / 2.0;
    let low = mesh
        .vertices
        .iter()
        .map(|v| Vec3::from(*v).dot(&d))
        .fold(f64::INFINITY, f64::min);
    c + d * (low - c.dot(&d))
}

/// Compensates `mesh` for `shrinkage` with print direction `pd`; returns the scaled mesh and
/// the report. Errors on an empty mesh or a shrinkage of 100 % or more.
pub fn compensate(
    mesh: &Mesh,
    shrinkage: &ShrinkagePrediction,
    pd: Vec3,
) -> Result<(Mesh, Compensation)> {
    compensate_totals(mesh, &shrinkage.summary(), pd)
}

/// [`compensate`] from the shrinkage totals alone.
pub fn compensate_totals(
    mesh: &Mesh,
    shrinkage: &ShrinkageTotals,
    pd: Vec3,
) -> Result<(Mesh, Compensation)> {
    let d = pd_unit(pd)?;
    if mesh.vertices.is_empty() {
        return Err(Error::input(
            "input mesh",
            "has no vertices",
            "give a non-empty STL",
        ));
    }
    if !mesh.vertices.iter().flatten().all(|c| c.is_finite()) {
        return Err(Error::input(
            "input mesh",
            "has non-finite vertex coordinates",
            "repair or re-export the STL",
        ));
    }
    let (s_ld, s_pd) = (shrinkage.ld_pct / 100.0, shrinkage.pd_pct / 100.0);
    let (sd_ld, sd_pd) = (shrinkage.ld_sd_pct / 100.0, shrinkage.pd_sd_pct / 100.0);
    for (name, s) in [
        ("LD", s_ld),
        ("PD", s_pd),
        ("LD + SD", s_ld + sd_ld),
        ("PD + SD", s_pd + sd_pd),
    ] {
        if !(s.is_finite() && s < 0.95) {
            return Err(Error::numerical(
                format!("shrinkage {name}"),
                format!("{:.3} % cannot be compensated", 100.0 * s),
                "check the material profile's shrinkage table",
            ));
        }
    }
    let a = anchor(mesh, d);
    let (k_ld, k_pd) = (1.0 / (1.0 - s_ld), 1.0 / (1.0 - s_pd));
    let grow = scale_map(k_ld, k_pd, d, a);
    let compensated = mesh.mapped(&grow, false);
    let shrink = |ld: f64, pd: f64| scale_map(1.0 - ld, 1.0 - pd, d, a);
    let mean = shrink(s_ld, s_pd);
    let small = shrink(s_ld + sd_ld, s_pd + sd_pd);
    let large = shrink(s_ld - sd_ld, s_pd - sd_pd);
    let report = Compensation {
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
        nominal_bbox_mm: extents(mesh),
        compensated_bbox_mm: extents(&compensated),
        predicted_sintered_bbox_mm: mapped_extents(&compensated, &mean),
        predicted_sintered_bbox_small_mm: mapped_extents(&compensated, &small),
        predicted_sintered_bbox_large_mm: mapped_extents(&compensated, &large),
        uncompensated_sintered_bbox_mm: mapped_extents(mesh, &mean),
        uncompensated_sintered_bbox_small_mm: mapped_extents(mesh, &small),
        uncompensated_sintered_bbox_large_mm: mapped_extents(mesh, &large),
    };
    Ok((compensated, report))
}

/// The predicted sintered mesh of `mesh` (printed with print direction `pd`).
pub fn sintered(mesh: &Mesh, shrinkage: &ShrinkagePrediction, pd: Vec3) -> Result<Mesh> {
    let d = pd_unit(pd)?;
    let (s_ld, s_pd) = shrinkage.totals();
    Ok(mesh.mapped(scale_map(1.0 - s_ld, 1.0 - s_pd, d, anchor(mesh, d)), false))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scale_map_scales_along_and_across_pd() {
        let d = Vec3::new(0.0, 0.0, 1.0);
        let f = scale_map(2.0, 3.0, d, Vec3::zeros());
        let p = f(Vec3::new(1.0, 1.0, 1.0));
        assert!((p - Vec3::new(2.0, 2.0, 3.0)).norm() < 1e-12);
        // Tilted: a vector along d scales by f_pd, one across by f_ld.
        let d = Vec3::new(1.0, 1.0, 0.0).normalize();
        let f = scale_map(2.0, 3.0, d, Vec3::zeros());
        assert!((f(d) - d * 3.0).norm() < 1e-12);
        let across = Vec3::new(1.0, -1.0, 0.0).normalize();
        assert!((f(across) - across * 2.0).norm() < 1e-12);
    }

    #[test]
    fn pd_parsing_rejects_bad_vectors() {
        assert!(parse_pd("0,0,1").is_ok());
        assert!((parse_pd("0, 0, 5").unwrap().z - 1.0).abs() < 1e-15);
        assert!(parse_pd("0,0").is_err());
        assert!(parse_pd("0,0,0").is_err());
        assert!(parse_pd("nan,0,1").is_err());
        assert!(parse_pd("a,b,c").is_err());
    }
}
