//! Voxels of a section against the capsules, the reference porosity, and the two tortuosities
//! on geometries whose answer is known.

use super::support::flow::{SPHERE_D_MM, sphere_packing, tetrapod_packing};
use aggfab::flow::bed::{Bed, BedBody, BedCapsule, CapsuleGrid};
use aggfab::flow::section::{Section, SectionRequest, resolve};
use aggfab::flow::tortuosity::{PathSettings, path_tortuosity};
use aggfab::flow::voxels::{FLUID, PARTICLE, voxelise};
use std::f64::consts::PI;

fn porosity_error(bed: &Bed, s: &Section, dx_mm: f64) -> f64 {
    let v = voxelise(bed, s, dx_mm * 1e-3, 0.0, "--dx-mm").unwrap();
    v.porosity() - aggfab::flow::reference::porosity(bed, &v.section)
}

/// The voxels' porosity converges to the capsules' as the cells shrink (the error is the
/// voxelisation's): a sphere bed whose section cuts spheres at both ends. Spheres here do not
/// touch each other or the wall, so the reference is exact to the quadrature (z cuts: second
/// order). Measured: 4e-3 at 4 cells per diameter, below 1.5e-3 at 16.
///
/// The tetrapod bed's error levels off at 2.4e-3 (3.3e-3, 2.35e-3, 2.46e-3 at 4, 8, 16 cells):
/// a floor that does not move with dx, so not the voxels'. The reference's known limits are its
/// likely source (not separated here): overlapping bodies are counted twice, and bodies cut by
/// the wall are integrated to first order only (see
/// `reference_porosity_counts_cut_bodies_by_their_share`). The test holds the tetrapods to the
/// floor it measures, 3e-3, at 8 and 16 cells.
#[test]
fn voxel_porosity_converges_to_the_capsules_porosity() {
    let bed = Bed::from_packing(&sphere_packing(), "spheres").unwrap();
    let (s, _) = resolve(
        &SectionRequest::Cylinder {
            z0_mm: 5.0,
            z1_mm: 30.0,
        },
        &bed,
    )
    .unwrap();
    let e: Vec<f64> = [4.0, 8.0, 16.0]
        .iter()
        .map(|n| porosity_error(&bed, &s, SPHERE_D_MM / n).abs())
        .collect();
    assert!(
        e[2] < 3e-3,
        "spheres: error {:.2e} at 16 cells per diameter ({e:?})",
        e[2]
    );
    assert!(
        e[2] < e[0] / 2.0,
        "spheres: error does not shrink with dx: {e:?}"
    );
    let bed = Bed::from_packing(&tetrapod_packing(), "tetrapods").unwrap();
    let dp = bed.dp_min_m * 1e3;
    let (s, _) = resolve(
        &SectionRequest::Cylinder {
            z0_mm: 12.0,
            z1_mm: 40.0,
        },
        &bed,
    )
    .unwrap();
    for n in [8.0, 16.0] {
        let e = porosity_error(&bed, &s, dp / n).abs();
        assert!(
            e < 3e-3,
            "tetrapods: error {e:.2e} at {n} cells per diameter"
        );
    }
}

/// Bodies wholly inside count their volume; a sphere cut through its centre by the section's
/// floor counts exactly half (the divergence-theorem cut of the surface quadrature).
#[test]
fn reference_porosity_counts_cut_bodies_by_their_share() {
    let r = 0.004;
    let sphere = |z: f64, body: u32| BedCapsule {
        a_m: [0.0, 0.0, z],
        b_m: [0.0, 0.0, z],
        radius_m: r,
        body,
    };
    let v = 4.0 / 3.0 * PI * r.powi(3);
    let body = |z: f64, first: u32| BedBody {
        volume_m3: v,
        surface_m2: 4.0 * PI * r * r,
        first,
        count: 1,
        lo_m: [-r, -r, z - r],
        hi_m: [r, r, z + r],
    };
    let bed = Bed {
        capsules: vec![sphere(0.010, 0), sphere(0.030, 1)],
        bodies: vec![body(0.010, 0), body(0.030, 1)],
        radius_m: 0.02,
        floor_z_m: 0.0,
        top_z_m: 0.040,
        dp_min_m: 2.0 * r,
    };
    // z 10–40 mm: half of the first sphere and all of the second.
    let s = Section {
        z_lo_m: 0.010,
        z_hi_m: 0.040,
        box_xy_m: None,
        radius_m: 0.02,
    };
    let solid = (1.0 - aggfab::flow::reference::porosity(&bed, &s)) * PI * 0.02 * 0.02 * 0.03;
    assert!(
        (solid / (1.5 * v) - 1.0).abs() < 1e-4,
        "solid {solid:.6e} m³ vs 1.5 spheres {:.6e}",
        1.5 * v
    );
    // A box through the axis keeps a quarter of both: x > 0, y > 0 quadrant, z 10–40 mm. The
    // box's sides cut the surface quadrature's integrand, which then converges at first order
    // in its patch (r/8): measured −2.0 % (9.856e-8 vs 1.0053e-7 m³). 3 % bounds it; a cut
    // counted wrongly (a half instead of a quarter) is off by 100 %.
    let b = Section {
        z_lo_m: 0.010,
        z_hi_m: 0.040,
        box_xy_m: Some([0.0, 0.01, 0.0, 0.01]),
        radius_m: 0.02,
    };
    let solid = (1.0 - aggfab::flow::reference::porosity(&bed, &b)) * 1e-4 * 0.03;
    assert!(
        (solid / (1.5 * v / 4.0) - 1.0).abs() < 0.03,
        "box: {solid:.6e} vs {:.6e}",
        1.5 * v / 4.0
    );
}

/// Cells are solid where their centre is inside a capsule; the container wall is solid.
#[test]
fn cell_centres_decide_and_the_wall_is_solid() {
    let bed = Bed::from_packing(&sphere_packing(), "spheres").unwrap();
    let (s, _) = resolve(
        &SectionRequest::Cylinder {
            z0_mm: 5.0,
            z1_mm: 30.0,
        },
        &bed,
    )
    .unwrap();
    let v = voxelise(&bed, &s, 1e-3, 2e-3, "--dx-mm").unwrap();
    let grid = CapsuleGrid::new(&bed.capsules);
    let [nx, ny, nz] = v.dims;
    for z in 0..nz {
        for y in (0..ny).step_by(3) {
            for x in (0..nx).step_by(3) {
                let c = v.centre(x, y, z);
                let in_sample = z >= v.sample_z[0] && z < v.sample_z[1];
                let want = if c[0] * c[0] + c[1] * c[1] >= s.radius_m * s.radius_m {
                    aggfab::flow::voxels::WALL
                } else if in_sample && grid.inside(&bed.capsules, c) {
                    PARTICLE
                } else {
                    FLUID
                };
                assert_eq!(
                    v.state[v.index(x, y, z)],
                    want,
                    "cell ({x}, {y}, {z}) at {c:?}"
                );
            }
        }
    }
    assert_eq!(v.buffer_cells, 2);
}

fn one_sphere_bed(r: f64, zc: f64) -> Bed {
    Bed {
        capsules: vec![BedCapsule {
            a_m: [0.0, 0.0, zc],
            b_m: [0.0, 0.0, zc],
            radius_m: r,
            body: 0,
        }],
        bodies: vec![BedBody {
            volume_m3: 4.0 / 3.0 * PI * r.powi(3),
            surface_m2: 4.0 * PI * r * r,
            first: 0,
            count: 1,
            lo_m: [-r, -r, zc - r],
            hi_m: [r, r, zc + r],
        }],
        radius_m: 0.01,
        floor_z_m: 0.0,
        top_z_m: 0.02,
        dp_min_m: 2.0 * r,
    }
}

/// The study's path from a seed above a lone sphere: free down to the sphere, then the closest
/// free point on each slice lies on the sphere's silhouette (all on one side: no turn), then
/// free again — a path along half a great circle. Length (H − 2r + πr)/H over H; the pixels
/// (0.02 mm) and slices (0.1 mm) shorten the arc by well under 1 %.
#[test]
fn a_path_around_a_lone_sphere_follows_its_meridian() {
    let (r, h) = (0.002, 0.016);
    let bed = one_sphere_bed(r, 0.010);
    let grid = CapsuleGrid::new(&bed.capsules);
    let s = Section {
        z_lo_m: 0.002,
        z_hi_m: 0.002 + h,
        box_xy_m: None,
        radius_m: 0.01,
    };
    // A 50 mm seed grid leaves only the seed on the axis.
    let t = path_tortuosity(
        &bed,
        &grid,
        &s,
        &PathSettings {
            slice_mm: 0.1,
            grid_mm: 50.0,
            pixel_mm: 0.02,
            max_turn_deg: 45.0,
        },
    )
    .unwrap();
    assert_eq!(t.paths, 1);
    let want = (h - 2.0 * r + PI * r) / h;
    assert!(
        (t.mean / want - 1.0).abs() < 0.01,
        "τ {} vs meridian {want}",
        t.mean
    );
    assert_eq!(t.turn_rejections, 0);
}

/// The shortest pore path through two walls with holes at opposite ends (a grid built by hand,
/// one cell thick): straight up to the first hole, across to the second along the D3Q19 links
/// (octile: max(Δx, Δz) + (√2 − 1)·min(Δx, Δz)), straight up to the top.
#[test]
fn shortest_pore_path_detours_through_both_holes() {
    let (nx, nz) = (40, 30);
    let mut state = vec![FLUID; nx * nz];
    for x in 0..nx {
        if !(5..=7).contains(&x) {
            state[10 * nx + x] = PARTICLE;
        }
        if !(30..=32).contains(&x) {
            state[20 * nx + x] = PARTICLE;
        }
    }
    let v = aggfab::flow::voxels::Voxels {
        dx_m: 1e-3,
        dims: [nx, 1, nz],
        origin_m: [0.0; 3],
        state,
        sample_z: [0, nz],
        buffer_cells: 0,
        open_cells: nx,
        section: Section {
            z_lo_m: 0.0,
            z_hi_m: 0.03,
            box_xy_m: Some([0.0, 0.04, 0.0, 0.001]),
            radius_m: 1.0,
        },
    };
    let g = aggfab::flow::geodesic::shortest_path(&v).unwrap();
    // (7, 0) → (7, 10): 10; (7, 10) → (30, 20): 23 + (√2 − 1)·10; (30, 20) → (30, 29): 9.
    let want = 10.0 + 23.0 + (2f64.sqrt() - 1.0) * 10.0 + 9.0;
    assert!(
        (g.shortest_m * 1e3 - want).abs() < 1e-4,
        "{} mm vs {want}",
        g.shortest_m * 1e3
    );
    assert!((g.tortuosity_shortest - want / 29.0).abs() < 1e-6);
    // Blocking the second hole closes the section.
    let mut closed = v.clone();
    for x in 30..=32 {
        closed.state[20 * nx + x] = PARTICLE;
    }
    assert!(aggfab::flow::geodesic::shortest_path(&closed).is_none());
}
