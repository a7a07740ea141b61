//! Property tests of the geometry stage (issue 2): invariances and bounds that hold for every
//! shape, and the exported mesh's topology.

use aggfab::geometry::stl::{StlFormat, parse_stl, write_stl};
use aggfab::geometry::{Capsule, Mesh, Resolution, Shape, ShapeKind, Vec3, measure, mesh_shape};
use nalgebra::{Rotation3, Unit};
use proptest::prelude::*;

fn kind_strategy() -> impl Strategy<Value = ShapeKind> {
    prop::sample::select(vec![
        ShapeKind::Tetrapod,
        ShapeKind::Dolos,
        ShapeKind::Tetrahedron,
        ShapeKind::Star,
        ShapeKind::Cross,
    ])
}

/// Sorted eigenvalues of a symmetric 3×3 tensor (principal moments: rotation invariant).
fn principal(m: [[f64; 3]; 3]) -> [f64; 3] {
    let t = nalgebra::Matrix3::from_fn(|r, c| m[r][c]);
    let mut e: Vec<f64> = t.symmetric_eigen().eigenvalues.iter().copied().collect();
    e.sort_by(f64::total_cmp);
    [e[0], e[1], e[2]]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    /// Rigid motions change no metric. The quadrature grid turns with the part, so the
    /// tolerance is the standard preset's accuracy (docs/geometry-resolution.md: ≤ 1e-4).
    #[test]
    fn metrics_are_invariant_under_rigid_motion(
        kind in kind_strategy(),
        ar in 1.2f64..8.0,
        dp in 0.5f64..10.0,
        axis in (-1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0),
        angle in 0.0f64..std::f64::consts::TAU,
        shift in (-50.0f64..50.0, -50.0f64..50.0, -50.0f64..50.0),
    ) {
        let shape = Shape::build(kind, ar, dp).unwrap();
        let axis = Vec3::new(axis.0, axis.1, axis.2 + 1e-3);
        let rot = Rotation3::from_axis_angle(&Unit::new_normalize(axis), angle);
        let t = Vec3::new(shift.0, shift.1, shift.2);
        let moved: Vec<Capsule> = shape.capsules.iter().map(|c| c.map(|p| rot * p + t, 1.0)).collect();
        let moved = Shape::custom(moved, [0.0, 0.0, 1.0]).unwrap();
        let (a, b) = (measure(&shape, Resolution::Standard), measure(&moved, Resolution::Standard));
        let rel = |x: f64, y: f64| (x / y - 1.0).abs();
        prop_assert!(rel(a.volume_mm3, b.volume_mm3) < 3e-4, "V {} vs {}", a.volume_mm3, b.volume_mm3);
        prop_assert!(rel(a.surface_mm2, b.surface_mm2) < 3e-4);
        prop_assert!((a.sphericity - b.sphericity).abs() < 3e-4);
        prop_assert!(rel(a.hull_volume_mm3, b.hull_volume_mm3) < 1e-7, "hull is exact: {} vs {}", a.hull_volume_mm3, b.hull_volume_mm3);
        let (pa, pb) = (principal(a.mass.inertia_mm5), principal(b.mass.inertia_mm5));
        for k in 0..3 {
            prop_assert!(rel(pa[k], pb[k]) < 1e-3, "principal moments {pa:?} vs {pb:?}");
        }
        let com_moved = rot * Vec3::from(a.mass.com_mm) + t;
        prop_assert!((com_moved - Vec3::from(b.mass.com_mm)).norm() < 1e-3 * dp);
    }

    /// Ψ ≤ 1 (the sphere minimises area at fixed volume) and Ω ≤ 1 (the hull contains the part);
    /// the union is never larger than the sum of its capsules.
    #[test]
    fn sphericity_and_convexity_are_bounded(kind in kind_strategy(), ar in 1.0f64..20.0, dp in 0.1f64..100.0) {
        let shape = Shape::build(kind, ar, dp).unwrap();
        let m = measure(&shape, Resolution::Coarse);
        prop_assert!(m.sphericity > 0.0 && m.sphericity <= 1.0 + 1e-9, "Ψ {}", m.sphericity);
        prop_assert!(m.convexity > 0.0 && m.convexity <= 1.0, "Ω {}", m.convexity);
        let sum: f64 = shape.capsules.iter().map(|c| c.volume_mm3()).sum();
        prop_assert!(m.volume_mm3 <= sum * (1.0 + 1e-6));
        prop_assert!(m.volume_mm3.is_finite() && m.surface_mm2.is_finite());
    }

    /// Volume grows with dp at a fixed AR, as dp³ exactly (similar shapes).
    #[test]
    fn volume_grows_with_dp(kind in kind_strategy(), ar in 1.0f64..10.0, dp in 0.2f64..20.0, factor in 1.01f64..3.0) {
        let small = measure(&Shape::build(kind, ar, dp).unwrap(), Resolution::Coarse).volume_mm3;
        let large = measure(&Shape::build(kind, ar, dp * factor).unwrap(), Resolution::Coarse).volume_mm3;
        prop_assert!(large > small);
        prop_assert!((large / small / factor.powi(3) - 1.0).abs() < 1e-9);
    }

    /// The exported STL re-imports as a closed, consistently oriented 2-manifold with positive
    /// volume, close to the exact volume.
    #[test]
    fn exported_stl_is_closed_and_manifold(kind in kind_strategy(), ar in 1.0f64..10.0, dp in 0.3f64..30.0, ascii in any::<bool>()) {
        let shape = Shape::build(kind, ar, dp).unwrap();
        let mesh = mesh_shape(&shape, Resolution::Coarse).unwrap();
        let mut bytes = Vec::new();
        write_stl(&mut bytes, &mesh, if ascii { StlFormat::Ascii } else { StlFormat::Binary }).unwrap();
        let back = Mesh::from_soup(&parse_stl(&bytes).unwrap().triangles);
        let topo = back.topology();
        prop_assert!(topo.is_closed_manifold(), "{kind} AR {ar} dp {dp}: {topo:?}");
        prop_assert_eq!(back.triangles.len(), mesh.triangles.len());
        let exact = measure(&shape, Resolution::Coarse).volume_mm3;
        let v = back.signed_volume_mm3();
        prop_assert!(v > 0.0 && (v / exact - 1.0).abs() < 0.05, "mesh volume {v} vs {exact}");
    }
}

/// Extremes (issue 2, issue 7): AR 1 … 20, dp 0.1 … 100 mm, every built-in kind, every preset
/// that CI can afford: finite metrics, closed meshes.
#[test]
fn extremes_of_ar_and_dp_stay_finite_and_closed() {
    for kind in ShapeKind::BUILT_IN {
        let ars: &[f64] = if kind == ShapeKind::Sphere {
            &[1.0]
        } else {
            &[1.0, 1.0001, 20.0]
        };
        for &ar in ars {
            for dp in [0.1, 100.0] {
                let shape = Shape::build(kind, ar, dp).unwrap();
                let m = measure(&shape, Resolution::Coarse);
                assert!(
                    m.volume_mm3.is_finite() && m.volume_mm3 > 0.0,
                    "{kind} AR {ar} dp {dp}"
                );
                assert!(
                    m.sphericity > 0.0 && m.sphericity <= 1.0 + 1e-9,
                    "{kind} AR {ar} dp {dp}: Ψ {}",
                    m.sphericity
                );
                assert!(m.mass.inertia_mm5.iter().flatten().all(|v| v.is_finite()));
                let mesh = mesh_shape(&shape, Resolution::Coarse).unwrap();
                assert!(
                    mesh.topology().is_closed_manifold(),
                    "{kind} AR {ar} dp {dp}"
                );
            }
        }
    }
}

/// At AR → 1 every kind collapses onto one sphere of diameter dp: Ψ → 1, V → πdp³/6.
#[test]
fn ar_one_is_a_sphere_for_every_kind() {
    for kind in ShapeKind::BUILT_IN {
        let m = measure(&Shape::build(kind, 1.0, 2.0).unwrap(), Resolution::Standard);
        let sphere = std::f64::consts::PI * 8.0 / 6.0;
        assert!(
            (m.volume_mm3 / sphere - 1.0).abs() < 1e-9,
            "{kind}: V {}",
            m.volume_mm3
        );
        assert!(
            (m.sphericity - 1.0).abs() < 1e-9,
            "{kind}: Ψ {}",
            m.sphericity
        );
    }
}

/// A point on segment `p + s·d`, `s` in [0, 1].
fn on(p: &aggfab::dem::Vec3, d: &aggfab::dem::Vec3, s: f64) -> aggfab::dem::Vec3 {
    p + d * s
}

fn vec3_strategy(scale: f64) -> impl Strategy<Value = aggfab::dem::Vec3> {
    (-scale..scale, -scale..scale, -scale..scale)
        .prop_map(|(x, y, z)| aggfab::dem::Vec3::new(x, y, z))
}

/// A convex polygon (counter-clockwise) whose interior angles are all ≥ 60°: `n` points on
/// an ellipse at jittered, evenly spread angles (no arc over 120°, so no corner the offset's
/// miter limit clips).
fn convex_polygon() -> impl Strategy<Value = Vec<[f64; 2]>> {
    (
        5usize..12,
        1.0f64..20.0,
        0.5f64..1.0,
        prop::collection::vec(-0.4f64..0.4, 12),
    )
        .prop_map(|(n, a, ratio, jitter)| {
            (0..n)
                .map(|i| {
                    let t = std::f64::consts::TAU * (i as f64 + jitter[i]) / n as f64;
                    [a * t.cos(), a * ratio * t.sin()]
                })
                .collect()
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    /// The DEM's closest points of two capsule axes (Lumelsky/Ericson) against a brute-force
    /// search: never farther than the best of a 400 × 400 grid of point pairs, and no nearer
    /// than that grid's minimum less its resolution (`(|d1| + |d2|)/400`, the most a grid
    /// point can be from the true closest pair). Segments of any length down to a point, at
    /// any angle (parallel ones included by a biased draw).
    #[test]
    fn capsule_closest_points_match_brute_force(
        p1 in vec3_strategy(10.0),
        d1 in vec3_strategy(10.0),
        p2 in vec3_strategy(10.0),
        d2 in vec3_strategy(10.0),
        parallel in any::<bool>(),
        point in 0u8..4,
    ) {
        let d1 = if point == 0 { aggfab::dem::Vec3::zeros() } else { d1 };
        let d2 = if parallel { d1 * 0.7 } else if point == 1 { aggfab::dem::Vec3::zeros() } else { d2 };
        let (s, t) = aggfab::dem::segment::closest_parameters(&p1, &d1, &p2, &d2);
        prop_assert!((0.0..=1.0).contains(&s) && (0.0..=1.0).contains(&t));
        let d = (on(&p1, &d1, s) - on(&p2, &d2, t)).norm();
        let n = 400;
        let mut best = f64::INFINITY;
        for i in 0..=n {
            let a = on(&p1, &d1, i as f64 / n as f64);
            for j in 0..=n {
                best = best.min((a - on(&p2, &d2, j as f64 / n as f64)).norm());
            }
        }
        let h = (d1.norm() + d2.norm()) / n as f64;
        prop_assert!(d <= best + 1e-9, "closest {d} > grid {best}");
        prop_assert!(d >= best - h - 1e-9, "closest {d} < grid {best} − {h}");
    }

    /// The slicer's polygon offset undoes itself on convex layers: growing by δ and shrinking
    /// by δ (mitred joins) gives back the polygon, to i_overlay's snapping (the symmetric
    /// difference is below 1e-4 of the area).
    #[test]
    fn polygon_offset_out_then_in_is_the_identity(
        poly in convex_polygon(),
        delta in 0.05f64..3.0,
    ) {
        use aggfab::slicer::polygon::{Island, intersect, offset, total_area};
        let p = vec![Island { contour: poly, holes: vec![] }];
        let q = offset(&offset(&p, delta), -delta);
        let (ap, aq) = (total_area(&p), total_area(&q));
        let common = total_area(&intersect(&p, &q));
        let sym = ap + aq - 2.0 * common;
        prop_assert!(sym <= 1e-4 * ap, "symmetric difference {sym} mm² of {ap} mm²");
    }
}
