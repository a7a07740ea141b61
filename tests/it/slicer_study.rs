//! Slicer must-shows at library level: the study's tetrahedron and the narrow-region rule
//! (SPEC §2), a cube against the bead model, layer counts, beads inside the outline, the
//! independent G-code reader, numerical extremes.

use crate::support;
use aggfab::geometry::{self, Mesh, Resolution, ShapeKind, ShapeRequest};
use aggfab::slicer::{
    self, Feature, Hollow, Overrides, SliceJob, SliceSettings, bead_area_mm2, slice_solid_job,
    validate_mesh,
};
use std::process::Command;

/// The study's printed tetrahedron: 6 capsules of 3 mm on a 20 mm edge (SPEC §1/§2).
fn study_tetrahedron() -> Mesh {
    let req = ShapeRequest {
        dp_mm: Some(3.0),
        edge_mm: Some(20.0),
        ..Default::default()
    };
    let (_, _, mesh) =
        geometry::make_shape(ShapeKind::Tetrahedron, &req, None, Resolution::Standard).unwrap();
    mesh
}

fn boxed(x: f64, y: f64, z: f64) -> Mesh {
    Mesh::cuboid([0.0; 3], [x, y, z])
}

fn settings(infill: f64) -> SliceSettings {
    SliceSettings::load(
        &[],
        &Overrides {
            infill_density: Some(infill),
            ..Default::default()
        },
    )
    .unwrap()
}

fn job(mesh: &Mesh, s: &SliceSettings) -> SliceJob {
    slice_solid_job(validate_mesh(mesh).unwrap(), s).unwrap()
}

#[test]
fn tetrahedron_horizontal_rods_get_infill_upright_rods_are_hollow() {
    let mesh = study_tetrahedron();
    let s = settings(0.5);
    let j = job(&mesh, &s);
    let st = &j.stats;
    // 19.33 mm tall (16.33 mm tetrahedron + one 3 mm rod): ceil(19.33/0.5) = 39 layers.
    assert_eq!(st.layers, 39);
    // The horizontal rods lie on the bed, axes at z = 1.5 mm: the layers cut at 0.75..2.25 mm
    // are the triangular ring ("two concentric triangles per layer", SPEC §2) and get infill.
    for l in &j.toolpaths.layers[1..=4] {
        assert_eq!(l.islands.len(), 1, "layer {}: one ring", l.index);
        assert!(l.islands[0].hollow.is_none(), "layer {} ring", l.index);
        assert!(
            l.islands[0].perimeter_share < 0.5,
            "ring share {}",
            l.islands[0].perimeter_share
        );
        assert!(st.per_layer[l.index].infill_placed);
    }
    // Between z = 4 and 14 mm the section is the three inclined rods alone (three ellipses of
    // 3 × 3.67 mm): one 0.6 mm contour covers more than half of each (SPEC §2), so they are
    // printed hollow.
    let mut rod_layers = 0;
    for l in &j.toolpaths.layers {
        if l.z_mm > 4.0 && l.z_mm < 14.0 {
            rod_layers += 1;
            assert_eq!(l.islands.len(), 3, "layer {}: three rods", l.index);
            for isl in &l.islands {
                assert_eq!(
                    isl.hollow,
                    Some(Hollow::PerimeterShare),
                    "layer {}",
                    l.index
                );
                assert!(
                    isl.perimeter_share > 0.5,
                    "rod share {}",
                    isl.perimeter_share
                );
                // ellipse 3 × 3/sin(54.7°) mm: area π/4·3·3.674 = 8.66 mm² (±3 % for facets)
                assert!(
                    (isl.area_mm2 - 8.66).abs() < 0.26,
                    "rod area {}",
                    isl.area_mm2
                );
            }
            assert!(!st.per_layer[l.index].infill_placed);
            assert!(
                l.paths.iter().all(|p| p.feature == Feature::Perimeter),
                "layer {}",
                l.index
            );
        }
    }
    assert_eq!(rod_layers, 19);
    // Without the rule, infill is crammed into the rods, as the peer slicers do.
    let mut off = s.clone();
    off.narrow.enabled = false;
    let j2 = job(&mesh, &off);
    let rod = j2.toolpaths.layers.iter().find(|l| l.z_mm > 8.0).unwrap();
    assert!(rod.islands.iter().all(|i| i.hollow.is_none()));
    assert!(j2.stats.extruded_volume_mm3 > st.extruded_volume_mm3);
    // Wall-thickness classes: the hollow rods are one contour thick (1 × 0.6 mm) and carry
    // most of the material; the fractions sum to 1.
    let sum: f64 = st.wall_thickness.iter().map(|c| c.volume_fraction).sum();
    assert!((sum - 1.0).abs() < 1e-9);
    let hollow = st.wall_thickness.iter().find(|c| !c.infilled).unwrap();
    assert!((hollow.thickness_mm - 0.6).abs() < 1e-9);
    assert!(hollow.volume_fraction > 0.3 && hollow.volume_fraction < 0.8);
    // solid fraction = extruded / mesh volume; finite and physical
    assert!(st.solid_fraction > 0.2 && st.solid_fraction < 1.0);
}

/// Bead-model prediction for an `a`-sided cube (SPEC §2 rounded-rectangle bead A_bead(w, h)):
/// per layer, one perimeter whose centreline is a square of side a − w (length 4(a − w)), plus
/// infill filling `density` of the infill region by volume — a square of side
/// b = a − 2w + 2·overlap·w, so a line length density·b²·h / A_bead — plus, with connected
/// infill, the zig-zag links along one side of the region (length b):
/// V = layers · m · A_bead · (4(a − w) + density·b²·h/A_bead + b).
fn predicted_cube_volume(a: f64, s: &SliceSettings) -> f64 {
    let w = s.extrusion_width_mm;
    let h = s.layer_height_mm;
    let area = bead_area_mm2(w, h);
    let layers = (a / h).ceil();
    let b = a - 2.0 * w + 2.0 * s.infill_overlap * w;
    let infill = if s.infill_density > 0.0 {
        s.infill_density * b * b * h / area + if s.infill_connect { b } else { 0.0 }
    } else {
        0.0
    };
    layers * s.extrusion_multiplier * area * (4.0 * (a - w) + infill)
}

#[test]
fn cube_volume_matches_the_bead_model_within_3_percent() {
    // 60 mm: one line more or less (quantisation of the line grid) is < 2 % of a layer's path.
    let a = 60.0;
    let mesh = boxed(a, a, a);
    for infill in [0.0, 0.5, 1.0] {
        let s = settings(infill);
        let j = job(&mesh, &s);
        assert_eq!(j.stats.layers, 120, "ceil(60 / 0.5)");
        let want = predicted_cube_volume(a, &s);
        let got = j.stats.extruded_volume_mm3;
        let err = (got - want).abs() / want;
        assert!(
            err < 0.03,
            "infill {infill}: {got:.1} vs {want:.1} mm³ ({err:.4})"
        );
        if infill == 0.0 {
            // Contour only: exact up to round-off (mitred square corners).
            assert!(err < 1e-6, "{err}");
        }
        // The G-code carries the same material: sum of E on extruding moves.
        let mut g = Vec::new();
        slicer::write_gcode(&mut g, &j.toolpaths, &s, &j.stats, "cube").unwrap();
        let e = extruded_e(&String::from_utf8(g).unwrap());
        assert!(
            (e - j.stats.filament_mm).abs() < 1e-3 * j.stats.filament_mm,
            "{e} {}",
            j.stats.filament_mm
        );
    }
}

#[test]
fn layer_counts_follow_ceil_height_over_layer_height() {
    for (z, h, want) in [
        (10.0, 0.5, 20),
        (10.1, 0.5, 21),
        (7.3, 0.3, 25),
        (0.9, 0.5, 2),
    ] {
        let s = SliceSettings::load(
            &[],
            &Overrides {
                layer_height_mm: Some(h),
                ..Default::default()
            },
        )
        .unwrap();
        let j = job(&boxed(10.0, 10.0, z), &s);
        assert_eq!(j.stats.layers, want, "{z} / {h}");
        assert_eq!(j.stats.printed_layers, want, "every layer prints");
    }
}

/// Sum of E increases on moves with X/Y motion, absolute E reset by G92 (as gcode_stats.py).
fn extruded_e(g: &str) -> f64 {
    let (mut e, mut total) = (0.0, 0.0);
    for line in g.lines() {
        let code = line.split(';').next().unwrap().trim();
        if code.starts_with("G92") {
            e = 0.0;
        }
        if code.starts_with("G1") {
            let has_xy = code.contains('X') || code.contains('Y');
            if let Some(v) = word(code, 'E') {
                if has_xy && v > e {
                    total += v - e;
                }
                e = v;
            }
        }
    }
    total
}

fn word(code: &str, letter: char) -> Option<f64> {
    code.split_whitespace()
        .find(|w| w.starts_with(letter))
        .and_then(|w| w[1..].parse().ok())
}

#[test]
fn every_bead_stays_inside_the_slice_outline() {
    let mesh = study_tetrahedron();
    let s = settings(0.5);
    let j = job(&mesh, &s);
    let mut g = Vec::new();
    slicer::write_gcode(&mut g, &j.toolpaths, &s, &j.stats, "tetra").unwrap();
    let g = String::from_utf8(g).unwrap();
    // Replay the G-code: each extruding move's ends and middle must lie inside the layer's
    // outline, at least half a bead from its edge (less 0.01 mm: coordinates are written to
    // 0.001 mm and outlines simplified to 0.0125 mm).
    let half = 0.5 * s.extrusion_width_mm - 0.01 - s.resolution_mm;
    let (mut layer, mut x, mut y, mut e) = (None::<usize>, 0.0, 0.0, 0.0);
    let mut checked = 0;
    for line in g.lines() {
        if line.starts_with(";LAYER_CHANGE") {
            layer = Some(layer.map_or(0, |l| l + 1));
        }
        let code = line.split(';').next().unwrap().trim();
        if code.starts_with("G92") {
            e = 0.0;
        }
        if !code.starts_with("G1") {
            continue;
        }
        let nx = word(code, 'X').unwrap_or(x);
        let ny = word(code, 'Y').unwrap_or(y);
        let ne = word(code, 'E').unwrap_or(e);
        if ne > e && (nx != x || ny != y) {
            let islands = &j.layers.layers[layer.unwrap()].islands;
            for p in [[x, y], [nx, ny], [(x + nx) / 2.0, (y + ny) / 2.0]] {
                let inside = islands
                    .iter()
                    .any(|i| i.contains(p) && i.boundary_distance(p) >= half);
                let d = islands
                    .iter()
                    .map(|i| (i.contains(p), i.boundary_distance(p)))
                    .collect::<Vec<_>>();
                assert!(
                    inside,
                    "layer {layer:?}: bead at {p:?} leaves the outline: {d:?} line {line}"
                );
                checked += 1;
            }
        }
        (x, y, e) = (nx, ny, ne);
    }
    assert!(checked > 1000, "{checked}");
}

#[test]
fn gcode_parses_in_an_independent_reader() {
    // gcodeparser (PyPI, pinned in .ci/run, installed here where missing) parses the file;
    // the script recomputes layers, E per feature and the header/footer commands and compares
    // them with SliceStats. A machine where it cannot be installed fails the test (exit 3).
    support::python_module("gcodeparser", "gcodeparser==0.3.0");
    let mesh = study_tetrahedron();
    let s = settings(0.5);
    let j = job(&mesh, &s);
    let dir = tempfile::tempdir().unwrap();
    let gpath = dir.path().join("tetra.gcode");
    let spath = dir.path().join("tetra.json");
    let mut g = Vec::new();
    slicer::write_gcode(&mut g, &j.toolpaths, &s, &j.stats, "tetra").unwrap();
    std::fs::write(&gpath, g).unwrap();
    std::fs::write(&spath, serde_json::to_vec(&j.stats).unwrap()).unwrap();
    let script = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/slicer/check_gcode.py"
    );
    let out = Command::new("python3")
        .arg(script)
        .arg(&gpath)
        .arg(&spath)
        .output()
        .expect("python3 must be installed to run the independent G-code check");
    assert!(
        out.status.success(),
        "independent G-code check failed:\n{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn extremes_give_clear_errors_or_correct_output() {
    // A part smaller than one bead (0.5 mm cube, 0.6 mm bead): a clear error.
    let s = settings(0.5);
    let e = slice_solid_job(validate_mesh(&boxed(0.5, 0.5, 0.5)).unwrap(), &s).unwrap_err();
    assert_eq!(e.exit_code(), 2);
    assert!(e.to_string().contains("bead"), "{e}");
    // A 1 mm cube: one 0.4 mm perimeter square per layer, no room for infill.
    let j = job(&boxed(1.0, 1.0, 1.0), &s);
    assert_eq!(j.stats.layers, 2);
    assert!((j.stats.perimeter_mm - 2.0 * 4.0 * 0.4).abs() < 1e-6);
    assert_eq!(j.stats.infill_mm, 0.0);
    // A 1 m part does not fit the K8200 (200 mm bed): a clear error naming the profile keys.
    let e =
        slice_solid_job(validate_mesh(&boxed(1000.0, 1000.0, 1000.0)).unwrap(), &s).unwrap_err();
    assert!(e.to_string().contains("bed_x_mm"), "{e}");
    // ... and sliced on a printer big enough, the numbers stay finite and exact: a 1 m × 1 m
    // plate 1 mm thick at 0 % infill is 2 layers of one 999.4 mm square perimeter.
    let mut big = settings(0.0);
    big.printer.bed_x_mm = 2000.0;
    big.printer.bed_y_mm = 2000.0;
    big.printer.max_z_mm = 2000.0;
    let j = job(&boxed(1000.0, 1000.0, 1.0), &big);
    assert!((j.stats.perimeter_mm - 2.0 * 4.0 * 999.4).abs() < 1e-3);
    assert!(j.stats.print_time_s.is_finite() && j.stats.print_time_s > 0.0);
    let j = job(&boxed(1000.0, 1000.0, 1000.0), &big);
    assert_eq!(j.stats.layers, 2000);
    assert!(j.stats.extruded_volume_mm3.is_finite());
    // A single triangle and a NaN vertex: refused with the reason.
    let tri = Mesh {
        vertices: vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
        triangles: vec![[0, 1, 2]],
    };
    assert!(
        validate_mesh(&tri)
            .unwrap_err()
            .to_string()
            .contains("open edge")
    );
    let mut nan = boxed(1.0, 1.0, 1.0);
    nan.vertices[3][0] = f64::NAN;
    assert!(validate_mesh(&nan).unwrap_err().to_string().contains("NaN"));
}

#[test]
fn vertices_exactly_on_the_slice_plane_are_handled() {
    // An octahedron whose equator (4 vertices, 4 edges) lies exactly on the first slice plane
    // z = 0.25 (layer 0.5 mm): the section there is the equator square itself, area 2·r².
    let r = 5.0;
    let v = vec![
        [r, 0.0, 0.25],
        [0.0, r, 0.25],
        [-r, 0.0, 0.25],
        [0.0, -r, 0.25],
        [0.0, 0.0, 0.25 + r],
        [0.0, 0.0, 0.25 - 0.25],
    ];
    // top fan counter-clockwise seen from outside; bottom apex at z = 0 (so it sits on the bed)
    let t = vec![
        [0, 1, 4],
        [1, 2, 4],
        [2, 3, 4],
        [3, 0, 4],
        [1, 0, 5],
        [2, 1, 5],
        [3, 2, 5],
        [0, 3, 5],
    ];
    let m = Mesh {
        vertices: v,
        triangles: t,
    };
    let solid = validate_mesh(&m).unwrap();
    let layers = slicer::slice_solid(&solid, &settings(0.5)).unwrap();
    let l0 = &layers.layers[0];
    assert_eq!(l0.islands.len(), 1);
    assert!((l0.islands[0].area_mm2() - 2.0 * r * r).abs() < 1e-9);
}

#[test]
fn wall_thickness_of_a_hollow_and_a_full_cuboid() {
    // SPEC §3's cuboid 15 × 3.54 × 3.54 mm, upright. At 0 % infill every class is one
    // contour thick (0.6 mm). At 100 % the section 3.54 × 3.54 mm gets infill and its wall is
    // the mean local thickness (src/slicer/wall_measure.rs: at a point, the radius of the
    // largest inscribed ball containing it). For a long square prism of side a that is a/2
    // inside the inscribed circle and r = (x + y) + √(2xy) in a corner (the disk tangent to
    // both sides through the point, x, y its distances to them): the mean over the square is
    // 0.46423·a (numerical quadrature of that closed form) = 1.6434 mm, away from the ends.
    // The end layers vent through the end faces too and are thinner.
    const MEAN_SQUARE: f64 = 0.46423 * 3.54;
    let mesh = boxed(3.54, 3.54, 15.0);
    let j = job(&mesh, &settings(0.0));
    assert_eq!(j.stats.wall_thickness.len(), 1);
    assert!(!j.stats.wall_thickness[0].infilled);
    assert!((j.stats.wall_thickness[0].thickness_mm - 0.6).abs() < 1e-9);
    let j = job(&mesh, &settings(1.0));
    let mid = &j.toolpaths.layers[j.toolpaths.layers.len() / 2].islands[0];
    let l = mid
        .slab_thickness_mm
        .expect("an infilled island is measured");
    // Ball centres only at the ≤ 600 samples of each island: the best ball is missed by up to
    // half a cell, so the measure runs low, by < 1.5 %.
    assert!(
        l < MEAN_SQUARE && l > 0.985 * MEAN_SQUARE,
        "middle layer {l} against {MEAN_SQUARE}"
    );
    let c = &j.stats.wall_thickness;
    assert!(
        c.iter()
            .all(|w| w.infilled && w.thickness_mm <= MEAN_SQUARE),
        "{c:?}"
    );
    let mean: f64 = c.iter().map(|w| w.thickness_mm * w.volume_fraction).sum();
    // 30 layers, the few at each end thinner: the mean lies a few % below the prism's.
    assert!(mean > 0.9 * MEAN_SQUARE && mean < MEAN_SQUARE, "{mean}");
    // 100 % infill: nearly solid (the rounded bead leaves the corners of each line empty)
    assert!(j.stats.solid_fraction > 0.75 && j.stats.solid_fraction < 1.0);
}

#[test]
fn retraction_and_minimum_layer_time_do_what_they_say() {
    let mesh = study_tetrahedron();
    let mut s = settings(0.5);
    let j = job(&mesh, &s);
    // Default: travels over 2 mm retract 1 mm; the G-code pulls E back and pushes it again.
    assert!(j.stats.retractions > 0);
    let mut g = Vec::new();
    slicer::write_gcode(&mut g, &j.toolpaths, &s, &j.stats, "t").unwrap();
    let g = String::from_utf8(g).unwrap();
    let retract_lines = g
        .lines()
        .filter(|l| l.starts_with("G1 E") && l.contains("F1800"))
        .count();
    assert_eq!(retract_lines, 2 * j.stats.retractions);
    s.printer.retract_length_mm = 0.0;
    let j0 = job(&mesh, &s);
    assert_eq!(j0.stats.retractions, 0);
    assert!((j0.stats.filament_mm - j.stats.filament_mm).abs() < 1e-9);
    // Minimum layer time 60 s: the rod layers (~10 s at 800 mm/min) are slowed down, but never
    // below min_print_speed_mm_min (200 = 1/4 of 800), so each takes at most ~4× as long.
    let mut slow = settings(0.5);
    slow.min_layer_time_s = 60.0;
    let js = job(&mesh, &slow);
    for (a, b) in j.stats.per_layer.iter().zip(&js.stats.per_layer) {
        assert!(b.speed_factor >= 0.25 - 1e-12 && b.speed_factor <= 1.0);
        if a.time_s < 60.0 {
            assert!(b.speed_factor < 1.0, "layer {}", a.index);
            assert!(b.time_s > a.time_s && b.time_s < 4.0 * a.time_s + 1.0);
            assert!(b.time_s <= 60.0 + 1.0, "layer {} {}", a.index, b.time_s);
        }
    }
    assert!(js.stats.print_time_s > 2.0 * j.stats.print_time_s);
    assert!((js.stats.filament_mm - j.stats.filament_mm).abs() < 1e-9);
}
