//! Property test of the affine compensation (issue 15): for any part, print direction and
//! structure, sintering the compensated part gives back the nominal part, vertex by vertex, up
//! to the translation that keeps the part on the bed. The map is exact linear algebra, so the
//! tolerance is round-off (1e-9 of the part's size), not a physical band.

use aggfab::geometry::{Mesh, Vec3};
use aggfab::thermal::ThermalMaterial;
use aggfab::thermal::compensate::{compensate, sintered};
use aggfab::thermal::part::PartGeometry;
use aggfab::thermal::program::FurnaceProgram;
use aggfab::thermal::sintering::{self, ShrinkageModel};
use proptest::prelude::*;

proptest! {
    #![proptest_config(ProptestConfig { cases: 32, ..ProptestConfig::default() })]

    #[test]
    fn sintering_the_compensated_part_gives_the_nominal_part(
        size in (1.0f64..80.0, 1.0f64..80.0, 1.0f64..80.0),
        origin in (-100.0f64..100.0, -100.0f64..100.0, 0.0f64..50.0),
        shear in (-0.5f64..0.5, -0.5f64..0.5, -0.5f64..0.5),
        pd in (-1.0f64..1.0, -1.0f64..1.0, 0.2f64..1.0),
        infill in 0.0f64..1.0,
    ) {
        // A sheared box: a non-orthogonal part whose faces are not aligned with PD.
        let mut nominal = Mesh::cuboid([origin.0, origin.1, origin.2], [size.0, size.1, size.2]);
        for v in &mut nominal.vertices {
            let [x, y, z] = *v;
            *v = [x + shear.0 * y, y + shear.1 * z, z + shear.2 * x];
        }
        let part = PartGeometry::from_infill_and_wall(infill, None).unwrap();
        let s = sintering::predict(
            &ThermalMaterial::study(),
            &FurnaceProgram::study(),
            &part,
            ShrinkageModel::Empirical,
            None,
        )
        .unwrap();
        let pd = Vec3::new(pd.0, pd.1, pd.2);
        let (comp, _) = compensate(&nominal, &s, pd).unwrap();
        let after = sintered(&comp, &s, pd).unwrap();
        prop_assert_eq!(after.vertices.len(), nominal.vertices.len());
        let v3 = |p: &[f64; 3]| Vec3::new(p[0], p[1], p[2]);
        let shift = v3(&after.vertices[0]) - v3(&nominal.vertices[0]);
        let scale = size.0.max(size.1).max(size.2) + origin.0.abs().max(origin.1.abs());
        for (a, n) in after.vertices.iter().zip(&nominal.vertices) {
            prop_assert!(
                (v3(a) - v3(n) - shift).norm() <= 1e-9 * scale,
                "vertex {:?} came back at {:?} (shift {:?})", n, a, shift
            );
        }
        // The compensated part is larger by 1/(1 − s) along PD and across it.
        let (s_ld, s_pd) = s.totals();
        prop_assert!(s_ld > 0.0 && s_pd > 0.0 && s_ld < 0.5 && s_pd < 0.5);
    }
}
