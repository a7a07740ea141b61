//! The shape stage: the part (a capsule shape or an STL) in the print frame, its metrics and mesh.

use super::PART_STL;
use super::file_key;
use super::preset;
use super::scoped;
use crate::error::Result;
use crate::geometry::stl::{StlFormat, write_stl_file};
use crate::geometry::{self, Shape, ShapeKind, ShapeRequest, Vec3};
use crate::pipeline::cache::Cached;
use crate::pipeline::plan::StageId;
use crate::pipeline::run::Runner;
use crate::slicer::{self};
use serde::{Deserialize, Serialize};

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

pub(super) fn shape_stage(runner: &mut Runner<'_>) -> Result<Cached<ShapeResult>> {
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
    if scene.goals.contains(&crate::pipeline::Goal::Stl) {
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
pub(super) fn print_frame(pd: [f64; 3]) -> Result<nalgebra::Matrix3<f64>> {
    let u = crate::geometry::shape::unit_pd(pd)?;
    let u = Vec3::from(u);
    if (u - Vec3::z()).norm() < 1e-12 {
        return Ok(nalgebra::Matrix3::identity());
    }
    Ok(crate::geometry::shape::rotation_taking_to_z(u))
}
