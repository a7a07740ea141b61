//! How far a predicted sintered surface lies from the nominal one: after the best-fit rigid
//! alignment (what a scan-to-CAD comparison does: placement is not distortion), the distance of
//! each predicted vertex to the nominal surface and of each nominal vertex to the predicted
//! surface; the largest is the residual distortion (a vertex-sampled Hausdorff distance).

use crate::error::{Error, Result};
use crate::geometry::{Mesh, Vec3};
use nalgebra::{Matrix3, SVD};
use parry3d_f64::math::Vector as PVec;
use parry3d_f64::query::PointQuery;
use parry3d_f64::shape::TriMesh;
use serde::Serialize;

/// The deviation of one predicted surface from the nominal one.
#[derive(Clone, Debug, Serialize)]
pub struct Deviation {
    /// Largest distance either way, mm.
    pub max_mm: f64,
    /// Root mean square of the predicted vertices' distances, mm.
    pub rms_mm: f64,
    /// Signed distance of each predicted vertex to the nominal surface (outside positive), mm,
    /// in the predicted mesh's vertex order (not serialised: one per vertex).
    #[serde(skip)]
    pub signed_mm: Vec<f64>,
    /// The predicted mesh after the rigid alignment (not serialised).
    #[serde(skip)]
    pub aligned: Mesh,
}

fn trimesh(m: &Mesh, what: &str) -> Result<TriMesh> {
    let v: Vec<PVec> = m
        .vertices
        .iter()
        .map(|p| PVec::new(p[0], p[1], p[2]))
        .collect();
    TriMesh::new(v, m.triangles.clone())
        .map_err(|e| Error::Internal(format!("{what}: cannot index the surface ({e})")))
}

/// The rigid motion (rotation R, translation t) that best maps `from` onto `to` in the least
/// squares (Kabsch), for corresponding points.
pub fn best_rigid(from: &[Vec3], to: &[Vec3]) -> (Matrix3<f64>, Vec3) {
    let n = from.len().max(1) as f64;
    let cf = from.iter().sum::<Vec3>() / n;
    let ct = to.iter().sum::<Vec3>() / n;
    let mut h = Matrix3::zeros();
    for (a, b) in from.iter().zip(to) {
        h += (a - cf) * (b - ct).transpose();
    }
    let svd = SVD::new(h, true, true);
    let (Some(u), Some(vt)) = (svd.u, svd.v_t) else {
        return (Matrix3::identity(), ct - cf);
    };
    let mut d = Matrix3::identity();
    if (vt.transpose() * u.transpose()).determinant() < 0.0 {
        d[(2, 2)] = -1.0;
    }
    let r = vt.transpose() * d * u.transpose();
    (r, ct - r * cf)
}

/// The deviation of `predicted` from `nominal`. With `corresponding` (the two meshes share
/// their vertex order, as a compensated-then-sintered mesh does with its nominal), the rigid
/// alignment uses the vertex pairs; otherwise none is applied.
pub fn deviation(predicted: &Mesh, nominal: &Mesh, corresponding: bool) -> Result<Deviation> {
    if predicted.vertices.is_empty() || nominal.vertices.is_empty() {
        return Err(Error::input(
            "mesh",
            "has no vertices",
            "give a non-empty STL",
        ));
    }
    let p: Vec<Vec3> = predicted.vertices.iter().map(|v| Vec3::from(*v)).collect();
    let aligned = if corresponding && predicted.vertices.len() == nominal.vertices.len() {
        let q: Vec<Vec3> = nominal.vertices.iter().map(|v| Vec3::from(*v)).collect();
        let (r, t) = best_rigid(&p, &q);
        predicted.mapped(|x| r * x + t, false)
    } else {
        predicted.clone()
    };
    let nom = trimesh(nominal, "nominal mesh")?;
    let pred = trimesh(&aligned, "predicted mesh")?;
    let mut max: f64 = 0.0;
    let mut sq = 0.0;
    let mut signed = Vec::with_capacity(aligned.vertices.len());
    for v in &aligned.vertices {
        let pr = nom.project_local_point(PVec::new(v[0], v[1], v[2]), false);
        let d = (PVec::new(v[0], v[1], v[2]) - pr.point).length();
        let s = if pr.is_inside { -d } else { d };
        max = max.max(d);
        sq += d * d;
        signed.push(s);
    }
    for v in &nominal.vertices {
        max = max.max(pred.distance_to_local_point(PVec::new(v[0], v[1], v[2]), false));
    }
    Ok(Deviation {
        max_mm: max,
        rms_mm: (sq / aligned.vertices.len() as f64).sqrt(),
        signed_mm: signed,
        aligned,
    })
}

/// Triangles whose orientation flipped between `before` and `after` (same topology): a moved
/// mesh that folds over itself shows here.
pub fn inverted_triangles(before: &Mesh, after: &Mesh) -> usize {
    (0..before.triangles.len().min(after.triangles.len()))
        .filter(|&t| {
            let n = |m: &Mesh| {
                let [a, b, c] = m.triangle(t);
                (b - a).cross(&(c - a))
            };
            n(before).dot(&n(after)) <= 0.0
        })
        .count()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rigid_alignment_removes_placement_and_leaves_shape() {
        let m = Mesh::cuboid([0.0; 3], [10.0, 20.0, 30.0]);
        let rot = nalgebra::Rotation3::from_euler_angles(0.01, -0.02, 0.03);
        let moved = m.mapped(|x| rot * x + Vec3::new(1.0, 2.0, 3.0), false);
        let d = deviation(&moved, &m, true).unwrap();
        assert!(d.max_mm < 1e-9, "{}", d.max_mm);
        // A shape change stays: one face pushed out by 0.1 mm (the fit shares it out, but the
        // largest deviation cannot fall below half of it).
        let bumped = m.mapped(
            |x| {
                if x.z > 29.0 {
                    x + Vec3::new(0.0, 0.0, 0.1)
                } else {
                    x
                }
            },
            false,
        );
        let d = deviation(&bumped, &m, true).unwrap();
        assert!(
            d.max_mm > 0.05 - 1e-9 && d.max_mm <= 0.1 + 1e-9,
            "{}",
            d.max_mm
        );
        assert_eq!(inverted_triangles(&m, &bumped), 0);
        // A mirror in x turns a normal n into (n_x, −n_y, −n_z) (the cross product of mirrored
        // edges is −R·n): the 8 triangles of the y and z faces point backwards and are counted;
        // the 4 of the x faces keep their direction (a per-triangle test cannot see that they
        // swapped sides), so 8 of 12.
        let mirrored = m.mapped(|x| Vec3::new(-x.x, x.y, x.z), false);
        assert_eq!(inverted_triangles(&m, &mirrored), 8);
    }
}
