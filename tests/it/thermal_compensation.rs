//! Compensation round trip (issue 3 "Must show"): the compensated part's predicted sintered
//! bounding box is within 0.1 % of nominal, through the STL file (f32 coordinates), for PD = +z
//! and for a tilted print direction.

use aggfab::geometry::stl::{StlFormat, read_stl_file, write_stl_file};
use aggfab::geometry::{Mesh, Vec3};
use aggfab::thermal::ThermalMaterial;
use aggfab::thermal::compensate::{compensate, sintered};
use aggfab::thermal::part::PartGeometry;
use aggfab::thermal::program::FurnaceProgram;
use aggfab::thermal::sintering::{self, ShrinkageModel};

/// A 10 × 20 × 30 mm box as 12 outward triangles, offset from the origin.
fn cuboid() -> Mesh {
    Mesh::cuboid([5.0, -3.0, 0.0], [10.0, 20.0, 30.0])
}

fn extents(m: &Mesh) -> [f64; 3] {
    let (lo, hi) = m.aabb().unwrap();
    [hi.x - lo.x, hi.y - lo.y, hi.z - lo.z]
}

#[test]
fn round_trip_through_stl_within_0_1_percent() {
    let m = ThermalMaterial::study();
    let p = FurnaceProgram::study();
    let dir = tempfile::tempdir().unwrap();
    for (part, fid) in [
        (
            PartGeometry::from_infill_and_wall(0.0, None).unwrap(),
            ShrinkageModel::Empirical,
        ),
        (
            PartGeometry::from_infill_and_wall(1.0, None).unwrap(),
            ShrinkageModel::Empirical,
        ),
        (PartGeometry::study_tetrahedron(), ShrinkageModel::Empirical),
    ] {
        let s = sintering::predict(&m, &p, &part, fid, None).unwrap();
        for pd in [
            Vec3::new(0.0, 0.0, 1.0),
            Vec3::new(0.0, 1.0, 1.0),
            Vec3::new(1.0, -2.0, 3.0),
        ] {
            let nominal = cuboid();
            let (comp, report) = compensate(&nominal, &s, pd).unwrap();
            let path = dir.path().join("comp.stl");
            write_stl_file(&path, &comp, StlFormat::Binary, &[]).unwrap();
            let back = Mesh::from_soup(&read_stl_file(&path).unwrap().triangles);
            let after = sintered(&back, &s, pd).unwrap();
            let (e, n) = (extents(&after), extents(&nominal));
            for k in 0..3 {
                let rel = (e[k] - n[k]).abs() / n[k];
                assert!(
                    rel < 1e-3,
                    "{} pd {pd:?} axis {k}: {} vs {}",
                    part.label,
                    e[k],
                    n[k]
                );
                let rel = (report.predicted_sintered_bbox_mm[k] - n[k]).abs() / n[k];
                assert!(rel < 1e-9, "report axis {k}");
            }
            // The uncompensated part shrinks by the predicted amount along PD = +z.
            if pd == Vec3::z() {
                let (sl, sp) = s.totals();
                assert!(
                    (report.uncompensated_sintered_bbox_mm[0] - n[0] * (1.0 - sl)).abs() < 1e-9
                );
                assert!(
                    (report.uncompensated_sintered_bbox_mm[2] - n[2] * (1.0 - sp)).abs() < 1e-9,
                    "{}",
                    part.label
                );
                assert!((report.scale_pd - 1.0 / (1.0 - sp)).abs() < 1e-12);
                // Band: larger shrinkage, smaller part.
                assert!(report.predicted_sintered_bbox_small_mm[2] < n[2]);
                assert!(report.predicted_sintered_bbox_large_mm[2] > n[2]);
                // Stays on the bed.
                let (lo, _) = comp.aabb().unwrap();
                assert!((lo.z - nominal.aabb().unwrap().0.z).abs() < 1e-9);
            }
        }
    }
}

/// Anisotropy shows in the factors: PD is scaled more than LD for hollow walls (SPEC: PD
/// shrinks ~2.4 points more), the other way round for 100 % infill (PD grew in debinding).
#[test]
fn factors_follow_the_anisotropy() {
    let m = ThermalMaterial::study();
    let p = FurnaceProgram::study();
    let hollow = PartGeometry::from_infill_and_wall(0.0, None).unwrap();
    let full = PartGeometry::from_infill_and_wall(1.0, None).unwrap();
    let f = |part: &PartGeometry| {
        let s = sintering::predict(&m, &p, part, ShrinkageModel::Empirical, None).unwrap();
        compensate(&cuboid(), &s, Vec3::z()).unwrap().1
    };
    let (h, s) = (f(&hollow), f(&full));
    // 1/(1 − 0.172) = 1.2077, 1/(1 − 0.1948) = 1.2419 (SPEC's hollow totals).
    assert!(
        (h.scale_ld - 1.2077).abs() < 0.001 && (h.scale_pd - 1.2419).abs() < 0.001,
        "{h:?}"
    );
    assert!(h.scale_pd > h.scale_ld && s.scale_pd < s.scale_ld);
}
