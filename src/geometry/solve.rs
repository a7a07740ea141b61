//! From what the user asks (any two of AR, dp, volume, sphericity, edge) to a built shape.
//!
//! A built-in shape is fixed by its capsule aspect ratio and diameter. Volume scales as dp³ at a
//! fixed AR, and sphericity depends on AR alone, so every pair reduces to one-dimensional solves:
//! - AR + volume → dp = (V / V₁(AR))^⅓ with V₁ the volume at dp = 1;
//! - dp + volume → AR by bisection (V grows with AR at fixed dp);
//! - sphericity + (volume | dp | edge) → AR by bisection on Ψ(AR) over a bracketing scan, then dp.
//!   Ψ falls monotonically with AR over [`AR_MAX`] for every built-in kind except near AR 1,
//!   where some kinds pass through a maximum; the scan finds the branch on the elongated side
//!   and an unreachable Ψ is an error with the reachable range, never a guess;
//! - edge (tetrahedron only: the vertex-to-vertex length of the capsule axes) + dp | AR | volume.
//!
//! Defaults where the user gives fewer than two: the study's volume of 733 mm³ (SPEC §1) and a
//! kind's study AR ([`default_ar`]); `tetrahedron` with nothing given is the study's printed part,
//! dp 3 mm on a 20 mm edge.

use super::{Capsule, Resolution, Shape, ShapeKind, metrics};
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// The study's particle volume, mm³ (SPEC §1: kept fixed while AR varied).
pub const STUDY_VOLUME_MM3: f64 = 733.0;
/// The printed tetrahedron: capsule diameter, mm (SPEC §1).
pub const STUDY_TETRA_DP_MM: f64 = 3.0;
/// The printed tetrahedron: vertex-to-vertex edge, mm (SPEC §1).
pub const STUDY_TETRA_EDGE_MM: f64 = 20.0;
/// Largest aspect ratio the solvers search.
pub const AR_MAX: f64 = 30.0;

/// The AR a kind gets when none is given: the study's reference rows (SPEC §1) where there is
/// one (tetrapod 4.5, star 3), 3 for the other elongated kinds.
pub fn default_ar(kind: ShapeKind) -> f64 {
    match kind {
        ShapeKind::Sphere => 1.0,
        ShapeKind::Tetrapod => 4.5,
        ShapeKind::Tetrahedron => STUDY_TETRA_EDGE_MM / STUDY_TETRA_DP_MM + 1.0,
        _ => 3.0,
    }
}

/// What the user asked for. Units in the names; `None` = not given.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShapeRequest {
    pub ar: Option<f64>,
    pub dp_mm: Option<f64>,
    pub volume_mm3: Option<f64>,
    pub sphericity: Option<f64>,
    pub edge_mm: Option<f64>,
}

/// A custom shape file: capsules in mm and an optional print direction (default +z).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CustomShapeFile {
    pub capsules: Vec<Capsule>,
    #[serde(default = "default_pd")]
    pub pd: [f64; 3],
}

fn default_pd() -> [f64; 3] {
    [0.0, 0.0, 1.0]
}

/// Reads and validates a custom capsule file (JSON); errors name the file and the capsule.
pub fn read_custom(path: &std::path::Path) -> Result<CustomShapeFile> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::unreadable(path, &e))?;
    let origin = path.display().to_string();
    let file: CustomShapeFile = serde_json::from_str(&text).map_err(|e| {
        let hint = if text.contains("NaN") || text.contains("Infinity") {
            " — NaN and infinity are not numbers a capsule can have"
        } else {
            ""
        };
        Error::input(
            &origin,
            format!("not a valid capsule file ({e}){hint}"),
            r#"write {"capsules": [{"a_mm": [x,y,z], "b_mm": [x,y,z], "radius_mm": r}, ...], "pd": [0,0,1]} with finite numbers"#,
        )
    })?;
    // Validate here so that the errors carry the file's name.
    Shape::custom(file.capsules.clone(), file.pd).map_err(|e| match e {
        Error::Input { what, problem, fix } => {
            Error::input(format!("{origin}: {what}"), problem, fix)
        }
        other => other,
    })?;
    Ok(file)
}

/// The cheap checks of a request (finite, positive, in range, not over-determined), without
/// solving anything: what [`resolve`] refuses before it starts, so a pipeline can refuse a
/// scene before it runs any stage. `has_custom`: a capsule file is given.
pub fn check_request(kind: ShapeKind, req: &ShapeRequest, has_custom: bool) -> Result<()> {
    for (name, v) in [
        ("--ar", req.ar),
        ("--dp", req.dp_mm),
        ("--volume", req.volume_mm3),
        ("--sphericity", req.sphericity),
        ("--edge", req.edge_mm),
    ] {
        if let Some(v) = v {
            if !v.is_finite() {
                return Err(Error::input(
                    name,
                    format!("{v} is not a finite number"),
                    "give a finite value",
                ));
            }
        }
    }
    for (name, v, unit) in [
        ("--dp", req.dp_mm, "mm"),
        ("--volume", req.volume_mm3, "mm³"),
        ("--edge", req.edge_mm, "mm"),
    ] {
        if let Some(v) = v {
            crate::error::require_positive(name, v, unit)?;
        }
    }
    if let Some(ar) = req.ar {
        if ar < 1.0 {
            return Err(Error::input(
                "--ar",
                format!("aspect ratio {ar} is below 1"),
                "give AR >= 1 (L/dp with L including both caps; 1 is a sphere)",
            ));
        }
    }
    if let Some(psi) = req.sphericity {
        if !(0.0..=1.0).contains(&psi) || psi == 0.0 {
            return Err(Error::input(
                "--sphericity",
                format!("{psi} is outside (0, 1]"),
                "give a sphericity between 0 and 1",
            ));
        }
    }
    if kind == ShapeKind::Custom {
        if req.ar.is_some()
            || req.dp_mm.is_some()
            || req.sphericity.is_some()
            || req.edge_mm.is_some()
        {
            return Err(Error::input(
                "shape custom",
                "--ar, --dp, --sphericity and --edge do not apply to a capsule file",
                "drop them (use --volume to scale the custom shape uniformly)",
            ));
        }
        return Ok(());
    }
    if has_custom {
        return Err(Error::input(
            "--capsules",
            format!("a capsule file only applies to kind custom, not {kind}"),
            "drop --capsules or use `shape custom`",
        ));
    }
    if req.edge_mm.is_some() && kind != ShapeKind::Tetrahedron {
        return Err(Error::input(
            "--edge",
            format!("--edge applies to the tetrahedron only, not {kind}"),
            "use --ar and --dp (or --volume) for this kind",
        ));
    }
    if kind == ShapeKind::Sphere {
        return check_sphere(req);
    }
    let given = [
        req.ar.is_some(),
        req.dp_mm.is_some(),
        req.volume_mm3.is_some(),
        req.sphericity.is_some(),
        req.edge_mm.is_some(),
    ]
    .iter()
    .filter(|g| **g)
    .count();
    if given > 2 {
        return Err(Error::input(
            "shape parameters",
            format!(
                "{given} of --ar, --dp, --volume, --sphericity, --edge are given; two fix the shape and more may contradict"
            ),
            "give exactly two of them (e.g. --ar 4.5 --volume 733)",
        ));
    }
    if req.ar.is_some() && req.sphericity.is_some() {
        return Err(Error::input(
            "--ar/--sphericity",
            "both set the aspect ratio",
            "give one of them and a size (--dp, --volume or --edge)",
        ));
    }
    Ok(())
}

/// Resolves a request into a shape. `custom` is required for (and only for) `ShapeKind::Custom`.
pub fn resolve(
    kind: ShapeKind,
    req: &ShapeRequest,
    custom: Option<CustomShapeFile>,
    res: Resolution,
) -> Result<Shape> {
    check_request(kind, req, custom.is_some())?;
    if kind == ShapeKind::Custom {
        return resolve_custom(req, custom, res);
    }
    if kind == ShapeKind::Sphere {
        return resolve_sphere(req, res);
    }
    let mut req = req.clone();
    fill_defaults(kind, &mut req);

    let ar = match (req.ar, req.sphericity) {
        (Some(ar), _) => Some(ar),
        (None, Some(psi)) => Some(ar_for_sphericity(kind, psi, res)?),
        (None, None) => None,
    };
    let (ar, dp) = match (ar, req.dp_mm, req.volume_mm3, req.edge_mm) {
        (Some(ar), Some(dp), _, _) => (ar, dp),
        (Some(ar), None, Some(v), _) => (ar, dp_for_volume(kind, ar, v, res)?),
        (Some(ar), None, None, Some(edge)) => {
            if ar <= 1.0 {
                return Err(Error::input(
                    "--ar",
                    "AR 1 gives a zero edge",
                    "give AR > 1 with --edge",
                ));
            }
            (ar, edge / (ar - 1.0))
        }
        (None, Some(dp), Some(v), None) => (ar_for_volume(kind, dp, v, res)?, dp),
        (None, Some(dp), None, Some(edge)) => (edge / dp + 1.0, dp),
        (None, None, Some(v), Some(edge)) => {
            let dp = dp_for_edge_and_volume(edge, v, res)?;
            (edge / dp + 1.0, dp)
        }
        _ => {
            return Err(Error::Internal(
                "shape parameters left unresolved after defaults".into(),
            ));
        }
    };
    Shape::build(kind, ar, dp)
}

fn fill_defaults(kind: ShapeKind, req: &mut ShapeRequest) {
    let sets_ar = req.ar.is_some() || req.sphericity.is_some();
    let sets_size = req.dp_mm.is_some() || req.volume_mm3.is_some() || req.edge_mm.is_some();
    let size_count = [req.dp_mm, req.volume_mm3, req.edge_mm]
        .iter()
        .filter(|v| v.is_some())
        .count();
    if kind == ShapeKind::Tetrahedron && !sets_ar && !sets_size {
        req.dp_mm = Some(STUDY_TETRA_DP_MM);
        req.edge_mm = Some(STUDY_TETRA_EDGE_MM);
        return;
    }
    if !sets_size {
        req.volume_mm3 = Some(STUDY_VOLUME_MM3);
    }
    if !sets_ar && size_count < 2 {
        req.ar = Some(default_ar(kind));
    }
}

/// What a sphere request may hold: AR and sphericity only as 1, one size.
fn check_sphere(req: &ShapeRequest) -> Result<()> {
    if let Some(ar) = req.ar {
        if (ar - 1.0).abs() > 1e-12 {
            return Err(Error::input(
                "--ar",
                format!("a sphere has AR 1, not {ar}"),
                "drop --ar for a sphere",
            ));
        }
    }
    if let Some(psi) = req.sphericity {
        if (psi - 1.0).abs() > 1e-9 {
            return Err(Error::input(
                "--sphericity",
                format!("a sphere has sphericity 1, not {psi}"),
                "drop --sphericity or pick a non-spherical kind",
            ));
        }
    }
    if req.dp_mm.is_some() && req.volume_mm3.is_some() {
        return Err(Error::input(
            "--dp/--volume",
            "a sphere is fixed by one size; both were given",
            "give --dp or --volume",
        ));
    }
    Ok(())
}

/// A sphere from a request that `check_sphere` accepted.
fn resolve_sphere(req: &ShapeRequest, res: Resolution) -> Result<Shape> {
    let dp = match (req.dp_mm, req.volume_mm3) {
        (Some(_), Some(_)) => {
            return Err(Error::Internal(
                "a sphere request with both dp and volume passed check_sphere".into(),
            ));
        }
        (Some(dp), None) => dp,
        (None, v) => (6.0 * v.unwrap_or(STUDY_VOLUME_MM3) / std::f64::consts::PI).cbrt(),
    };
    let _ = res;
    Shape::build(ShapeKind::Sphere, 1.0, dp)
}

fn resolve_custom(
    req: &ShapeRequest,
    custom: Option<CustomShapeFile>,
    res: Resolution,
) -> Result<Shape> {
    let Some(file) = custom else {
        return Err(Error::input(
            "shape custom",
            "no capsule file given",
            "pass --capsules FILE.json",
        ));
    };
    // check_request has refused --ar, --dp, --sphericity and --edge with a capsule file.
    let shape = Shape::custom(file.capsules, file.pd)?;
    match req.volume_mm3 {
        None => Ok(shape),
        Some(v) => {
            let v0 = metrics::measure(&shape, res).volume_mm3;
            Ok(shape.scaled((v / v0).cbrt()))
        }
    }
}

fn volume_at(kind: ShapeKind, ar: f64, dp: f64, res: Resolution) -> Result<f64> {
    Ok(metrics::measure(&Shape::build(kind, ar, dp)?, res).volume_mm3)
}

fn sphericity_at(kind: ShapeKind, ar: f64, res: Resolution) -> Result<f64> {
    Ok(metrics::measure(&Shape::build(kind, ar, 1.0)?, res).sphericity)
}

fn dp_for_volume(kind: ShapeKind, ar: f64, v: f64, res: Resolution) -> Result<f64> {
    Ok((v / volume_at(kind, ar, 1.0, res)?).cbrt())
}

fn ar_for_volume(kind: ShapeKind, dp: f64, v: f64, res: Resolution) -> Result<f64> {
    let v_min = volume_at(kind, 1.0, dp, res)?;
    let v_max = volume_at(kind, AR_MAX, dp, res)?;
    if v < v_min * (1.0 - 1e-9) || v > v_max {
        return Err(Error::input(
            "--volume",
            format!(
                "a {kind} of dp {dp} mm spans {v_min:.4}–{v_max:.1} mm³ over AR 1–{AR_MAX}; {v} mm³ is outside"
            ),
            "change --dp or --volume, or give --ar instead",
        ));
    }
    bisect(1.0, AR_MAX, |ar| Ok(volume_at(kind, ar, dp, res)? - v))
}

fn dp_for_edge_and_volume(edge: f64, v: f64, res: Resolution) -> Result<f64> {
    // At a fixed edge the volume grows monotonically with dp (thicker rods); the search spans
    // the rods the solvers allow (AR from AR_MAX down to 1.05).
    let vol = |dp: f64| volume_at(ShapeKind::Tetrahedron, edge / dp + 1.0, dp, res);
    let (lo, hi) = (edge / (AR_MAX - 1.0), edge / 0.05);
    let (v_lo, v_hi) = (vol(lo)?, vol(hi)?);
    if v < v_lo || v > v_hi {
        return Err(Error::input(
            "--volume",
            format!(
                "a tetrahedron on a {edge} mm edge spans {v_lo:.3}–{v_hi:.1} mm³ over AR {AR_MAX}–1.05; {v} mm³ is outside"
            ),
            "change --volume or give --dp",
        ));
    }
    bisect(lo, hi, |dp| Ok(vol(dp)? - v))
}

/// The AR at which a kind reaches sphericity `psi` (Ψ falls with AR on the searched branch).
pub fn ar_for_sphericity(kind: ShapeKind, psi: f64, res: Resolution) -> Result<f64> {
    // Scan for the bracket, from the elongated end down, so that the branch found is the one
    // where Ψ decreases with AR.
    let mut grid: Vec<f64> = (0..=58).map(|k| 1.0 + 0.5 * k as f64).collect();
    grid.insert(1, 1.1);
    // The scan only brackets the root, so it runs at the coarse preset; the root itself is
    // solved at the requested resolution.
    let values: Vec<f64> = grid
        .iter()
        .map(|&ar| sphericity_at(kind, ar, Resolution::Coarse))
        .collect::<Result<_>>()?;
    let (psi_min, psi_max) = values
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(*v), b.max(*v))
        });
    for k in (0..grid.len() - 1).rev() {
        let (hi_psi, lo_psi) = (values[k], values[k + 1]);
        if hi_psi >= psi && psi >= lo_psi {
            // Widen by one scan step so that the coarse bracket still holds at `res`.
            let f = |ar: f64| Ok(psi - sphericity_at(kind, ar, res)?);
            let (lo, hi) = (grid[k.saturating_sub(1)], grid[(k + 2).min(grid.len() - 1)]);
            if (f(lo)? <= 0.0) != (f(hi)? <= 0.0) {
                return bisect(lo, hi, f);
            }
            return bisect(grid[k], grid[k + 1], f);
        }
    }
    Err(Error::input(
        "--sphericity",
        format!(
            "a {kind} reaches sphericity {psi_min:.3}–{psi_max:.3} over AR 1–{AR_MAX}; {psi} is not reachable"
        ),
        format!("give a sphericity in [{psi_min:.3}, {psi_max:.3}] or use --ar"),
    ))
}

/// Root of a function that changes sign on [lo, hi]: the Illinois variant of regula falsi,
/// which converges superlinearly (each metric evaluation costs milliseconds, so iterations
/// matter), with a bisection step whenever the interpolated point would stall.
fn bisect(mut lo: f64, mut hi: f64, f: impl Fn(f64) -> Result<f64>) -> Result<f64> {
    let (mut f_lo, mut f_hi) = (f(lo)?, f(hi)?);
    if f_lo == 0.0 {
        return Ok(lo);
    }
    if f_hi == 0.0 {
        return Ok(hi);
    }
    let mut side = 0i32;
    for _ in 0..100 {
        let mut x = (lo * f_hi - hi * f_lo) / (f_hi - f_lo);
        if !(x > lo && x < hi) {
            x = 0.5 * (lo + hi);
        }
        let fx = f(x)?;
        if fx == 0.0 || (hi - lo) < 1e-12 * hi.abs().max(1.0) {
            return Ok(x);
        }
        if (fx < 0.0) == (f_lo < 0.0) {
            lo = x;
            f_lo = fx;
            if side == -1 {
                f_hi /= 2.0;
            }
            side = -1;
        } else {
            hi = x;
            f_hi = fx;
            if side == 1 {
                f_lo /= 2.0;
            }
            side = 1;
        }
        if (hi - lo) < 1e-10 * hi.abs().max(1.0) {
            break;
        }
    }
    Ok(0.5 * (lo + hi))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_give_the_study_parts() {
        let t = resolve(
            ShapeKind::Tetrahedron,
            &ShapeRequest::default(),
            None,
            Resolution::Standard,
        )
        .unwrap();
        assert!((t.dp_mm - 3.0).abs() < 1e-12 && (t.edge_mm.unwrap() - 20.0).abs() < 1e-9);
        let p = resolve(
            ShapeKind::Tetrapod,
            &ShapeRequest::default(),
            None,
            Resolution::Standard,
        )
        .unwrap();
        assert!((p.ar.unwrap() - 4.5).abs() < 1e-12);
        let v = metrics::measure(&p, Resolution::Standard).volume_mm3;
        assert!((v / 733.0 - 1.0).abs() < 1e-6);
    }

    #[test]
    fn pairs_solve_consistently() {
        let res = Resolution::Standard;
        let a = resolve(
            ShapeKind::Star,
            &ShapeRequest {
                ar: Some(3.0),
                volume_mm3: Some(733.0),
                ..Default::default()
            },
            None,
            res,
        )
        .unwrap();
        let b = resolve(
            ShapeKind::Star,
            &ShapeRequest {
                dp_mm: Some(a.dp_mm),
                volume_mm3: Some(733.0),
                ..Default::default()
            },
            None,
            res,
        )
        .unwrap();
        assert!((b.ar.unwrap() - 3.0).abs() < 1e-6, "{:?}", b.ar);
        let psi = metrics::measure(&a, res).sphericity;
        let c = resolve(
            ShapeKind::Star,
            &ShapeRequest {
                sphericity: Some(psi),
                volume_mm3: Some(733.0),
                ..Default::default()
            },
            None,
            res,
        )
        .unwrap();
        assert!((c.ar.unwrap() - 3.0).abs() < 1e-4, "{:?}", c.ar);
        let t = resolve(
            ShapeKind::Tetrahedron,
            &ShapeRequest {
                dp_mm: Some(3.0),
                edge_mm: Some(20.0),
                ..Default::default()
            },
            None,
            res,
        )
        .unwrap();
        let v = metrics::measure(&t, res).volume_mm3;
        let u = resolve(
            ShapeKind::Tetrahedron,
            &ShapeRequest {
                volume_mm3: Some(v),
                edge_mm: Some(20.0),
                ..Default::default()
            },
            None,
            res,
        )
        .unwrap();
        assert!((u.dp_mm - 3.0).abs() < 1e-6, "{}", u.dp_mm);
    }

    #[test]
    fn impossible_requests_are_errors() {
        let res = Resolution::Coarse;
        let r = |req: ShapeRequest| resolve(ShapeKind::Tetrapod, &req, None, res);
        assert!(
            r(ShapeRequest {
                sphericity: Some(0.05),
                volume_mm3: Some(733.0),
                ..Default::default()
            })
            .is_err()
        );
        assert!(
            r(ShapeRequest {
                ar: Some(3.0),
                dp_mm: Some(2.0),
                volume_mm3: Some(5.0),
                ..Default::default()
            })
            .is_err()
        );
        assert!(
            r(ShapeRequest {
                dp_mm: Some(-1.0),
                ..Default::default()
            })
            .is_err()
        );
        assert!(
            r(ShapeRequest {
                ar: Some(0.9),
                ..Default::default()
            })
            .is_err()
        );
        assert!(
            r(ShapeRequest {
                edge_mm: Some(10.0),
                ..Default::default()
            })
            .is_err()
        );
        assert!(
            r(ShapeRequest {
                volume_mm3: Some(f64::NAN),
                ..Default::default()
            })
            .is_err()
        );
    }
}
