//! The checks behind the fuzz targets, one module per target, each with `check(data)`: it takes
//! the fuzzer's bytes, returns early on input that is refused (an error is a fine answer), and
//! panics only on a finding. The targets in `fuzz_targets/` call these, and
//! `tests/it/fuzz_regressions.rs` (which includes this file by path) replays every kept crasher and
//! seed through them in the ordinary test suite, so a fixed finding stays fixed.
//!
//! Only `aggfab` and `serde_json` are used: both crates can compile this file.
#![allow(dead_code)]

/// Arbitrary bytes into the STL reader, then the mesh checks: must never panic.
pub mod stl_reader {
    /// Runs the target on one input.
    pub fn check(data: &[u8]) {
        if let Ok(stl) = aggfab::geometry::stl::parse_stl(data) {
            let mesh = aggfab::geometry::Mesh::from_soup(&stl.triangles);
            let _ = mesh.topology();
            let _ = mesh.signed_volume_mm3();
            let _ = mesh.aabb();
        }
    }
}

/// Arbitrary text into the `aggfab run` scene parser, the preflight of the scenes that name no
/// file (shape parameters resolved, print settings checked) and the profile section check:
/// errors are fine, panics are not.
pub mod scene_parser {
    /// Runs the target on one input.
    pub fn check(data: &[u8]) {
        let Ok(text) = std::str::from_utf8(data) else {
            return;
        };
        if let Ok(scene) = aggfab::pipeline::Scene::parse(text, "fuzz", None) {
            let stages = aggfab::pipeline::plan(&scene);
            // The preflight resolves the shape parameters and reads the named files: only scenes
            // that name no file go through it (a fuzzed path could be any file on the machine).
            let names_a_file = scene.part.stl.is_some()
                || scene.part.capsules.is_some()
                || scene.print.printer.is_some()
                || scene.print.material.is_some()
                || scene.furnace.program.is_some()
                || scene
                    .packing
                    .scene
                    .as_deref()
                    .is_some_and(|s| s != "pour" && s != "compress");
            if !names_a_file {
                let _ = aggfab::pipeline::stages::preflight(&scene, &stages);
            }
        }
        if let Ok(table) = aggfab::profile::parse_table(text, "fuzz") {
            let _ = aggfab::profile::check_sections(&table, &["feedstock", "print"], "fuzz");
        }
    }
}

/// Arbitrary meshes through the whole slicer: validation and repair, placement, slicing,
/// toolpaths, statistics and G-code. Errors are fine; panics, non-finite statistics and `NaN` /
/// `inf` in the G-code are not.
///
/// The bytes are read as: one mode byte, four setting bytes, then geometry:
/// - mode 0: a triangle soup of raw `f32` coordinates (NaN, inf, huge and tiny values included),
///   at most 64 triangles;
/// - mode 1: a closed cube (12 triangles) whose 8 corners are moved by the bytes on a 0.05 mm
///   grid (collapsed, self-intersecting, inverted, on slice planes) and whose faces may be
///   flipped, duplicated or dropped;
/// - mode 2: an octahedron (a closed genus-0 surface) with 6 vertices anywhere on that grid.
pub mod slicer {
    use aggfab::geometry::Mesh;
    use aggfab::slicer::{self, SliceSettings};

    /// Vertex grid of modes 1 and 2, mm. Parts stay within ±12 mm, so that one execution at the
    /// thinnest layer (0.05 mm, a few hundred layers) stays well under a second.
    const GRID_MM: f64 = 0.05;

    fn grid(b: u8) -> f64 {
        // −6.4 .. +6.35 mm in 0.05 mm steps: many coordinates land exactly on slice planes.
        (b as i8) as f64 * GRID_MM
    }

    fn settings(b: &[u8]) -> SliceSettings {
        let mut s = SliceSettings::study_default();
        // Layer heights 0.05 … 0.6 mm (the nozzle), first layer independently.
        s.layer_height_mm = 0.05 + (b[0] % 12) as f64 * 0.05;
        s.first_layer_height_mm = 0.05 + (b[0] / 12 % 12) as f64 * 0.05;
        s.infill_density = (b[1] % 11) as f64 / 10.0;
        s.perimeters = (b[1] / 11 % 4) as usize;
        s.infill_angles_deg = vec![(b[2] as f64) * 360.0 / 256.0, 90.0 + (b[2] % 7) as f64];
        s.narrow.enabled = b[3] & 1 == 0;
        s.infill_connect = b[3] & 2 == 0;
        s.min_layer_time_s = if b[3] & 4 == 0 { 0.0 } else { 10.0 };
        s.resolution_mm = [0.0, 0.0125, 0.1][(b[3] as usize >> 3) % 3];
        s
    }

    fn soup(data: &[u8]) -> Mesh {
        let triangles: Vec<[[f32; 3]; 3]> = data
            .chunks_exact(36)
            .take(64)
            .map(|c| {
                let f = |i: usize| f32::from_le_bytes([c[i], c[i + 1], c[i + 2], c[i + 3]]);
                [0, 1, 2].map(|v| [0, 1, 2].map(|k| f(12 * v + 4 * k)))
            })
            .collect();
        Mesh::from_soup(&triangles)
    }

    const CUBE_FACES: [[u32; 3]; 12] = aggfab::geometry::mesh::CUBOID_TRIANGLES;

    fn cube(data: &[u8]) -> Mesh {
        let byte = |i: usize| data.get(i).copied().unwrap_or(0);
        // A 5 mm cube, each corner moved by up to ±6.4 mm.
        let vertices: Vec<[f64; 3]> = (0..8)
            .map(|k| {
                let base = [(k & 1) as f64, ((k >> 1) & 1) as f64, ((k >> 2) & 1) as f64];
                [0, 1, 2].map(|a| 5.0 * base[a] + grid(byte(3 * k + a)))
            })
            .collect();
        let mut triangles = Vec::new();
        for (i, f) in CUBE_FACES.iter().enumerate() {
            match byte(24 + i) % 8 {
                0 => {} // dropped
                1 => triangles.push([f[0], f[2], f[1]]),
                2 => {
                    triangles.push(*f);
                    triangles.push(*f);
                }
                3 => {
                    triangles.push(*f);
                    triangles.push([f[0], f[2], f[1]]);
                }
                _ => triangles.push(*f),
            }
        }
        Mesh {
            vertices,
            triangles,
        }
    }

    fn octahedron(data: &[u8]) -> Mesh {
        let byte = |i: usize| data.get(i).copied().unwrap_or(0);
        let vertices: Vec<[f64; 3]> = (0..6)
            .map(|k| [0, 1, 2].map(|a| grid(byte(3 * k + a))))
            .collect();
        let triangles = vec![
            [0, 1, 4],
            [1, 2, 4],
            [2, 3, 4],
            [3, 0, 4],
            [1, 0, 5],
            [2, 1, 5],
            [3, 2, 5],
            [0, 3, 5],
        ];
        Mesh {
            vertices,
            triangles,
        }
    }

    /// Runs the target on one input.
    pub fn check(data: &[u8]) {
        if data.len() < 5 {
            return;
        }
        let s = settings(&data[1..5]);
        let geo = &data[5..];
        let mesh = match data[0] % 3 {
            0 => soup(geo),
            1 => cube(geo),
            _ => octahedron(geo),
        };
        let Ok(solid) = slicer::validate_mesh(&mesh) else {
            return;
        };
        let Ok(job) = slicer::slice_solid_job(solid, &s) else {
            return;
        };
        let st = &job.stats;
        for (what, v) in [
            ("filament_mm", st.filament_mm),
            ("extruded_volume_mm3", st.extruded_volume_mm3),
            ("part_volume_mm3", st.part_volume_mm3),
            ("sliced_volume_mm3", st.sliced_volume_mm3),
            ("perimeter_mm", st.perimeter_mm),
            ("infill_mm", st.infill_mm),
            ("travel_mm", st.travel_mm),
            ("print_time_s", st.print_time_s),
        ] {
            assert!(v.is_finite() && v >= 0.0, "{what} = {v}");
        }
        let mut gcode = Vec::new();
        slicer::write_gcode(&mut gcode, &job.toolpaths, &s, st, "fuzz").unwrap();
        let text = String::from_utf8(gcode).unwrap();
        for line in text.lines().filter(|l| !l.starts_with(';')) {
            let code = line.split(';').next().unwrap();
            assert!(
                !code.contains("NaN") && !code.contains("inf"),
                "non-finite G-code: {line}"
            );
        }
    }
}

/// Arbitrary text as every kind of profile: furnace program, material ([debinding],
/// [sintering], [strength]), printer/print settings, DEM scene. Errors are fine; panics are not,
/// and whatever a parser accepts must be usable by the next step without a panic or a
/// non-finite number (a program's timeline and its empirical shrinkage, a scene's time step).
pub mod profiles {
    use aggfab::dem::scene::{BodySpec, time_step};
    use aggfab::dem::{BodyTemplate, SceneConfig, SceneKind};
    use aggfab::geometry::{Resolution, Shape, ShapeKind};
    use aggfab::slicer::{Overrides, SliceSettings};
    use aggfab::thermal::sintering::{self, ShrinkageModel};
    use aggfab::thermal::{CuboidPose, FurnaceProgram, PartGeometry, ThermalMaterial};
    use std::path::PathBuf;
    use std::sync::OnceLock;

    fn sphere_spec() -> &'static BodySpec {
        static SPEC: OnceLock<BodySpec> = OnceLock::new();
        SPEC.get_or_init(|| {
            let s = Shape::build(ShapeKind::Sphere, 1.0, 11.19).unwrap();
            let t = BodyTemplate::from_shape(&s, 2500.0, Resolution::Coarse).unwrap();
            BodySpec::single(t, 10)
        })
    }

    fn scratch() -> &'static PathBuf {
        static P: OnceLock<PathBuf> = OnceLock::new();
        P.get_or_init(|| {
            std::env::temp_dir().join(format!("aggfab-fuzz-{}.toml", std::process::id()))
        })
    }

    /// Runs the target on one input.
    pub fn check(data: &[u8]) {
        let Ok(text) = std::str::from_utf8(data) else {
            return;
        };
        let material = ThermalMaterial::study();
        if let Ok(p) = FurnaceProgram::from_toml_str(text, "fuzz") {
            let tl = p.timeline();
            let end = tl.duration_s();
            assert!(end.is_finite() && end > 0.0, "duration {end}");
            for k in 0..=8 {
                let t = end * k as f64 / 8.0;
                assert!(tl.temp_k(t).is_finite(), "T({t})");
            }
            if p.check_limit("fuzz", material.sintering.max_temp_c, "material")
                .is_ok()
            {
                let part = PartGeometry::calibration_cuboid(false, CuboidPose::Upright);
                // The table answers on its own program and refuses any other with an input
                // error (never an internal one, never a silent answer).
                match sintering::predict(&material, &p, &part, ShrinkageModel::Empirical, None) {
                    Ok(sh) => {
                        assert!(sh.ld.total_pct.is_finite() && sh.pd.total_pct.is_finite())
                    }
                    Err(e) => assert!(!matches!(e, aggfab::Error::Internal(_)), "{e}"),
                }
            }
        }
        if let Ok(m) = ThermalMaterial::from_toml_str(text, "fuzz") {
            assert!(m.organic_pct().is_finite());
        }
        if let Ok(table) = aggfab::profile::parse_table(text, "fuzz") {
            let _ = aggfab::profile::section::<aggfab::dem_bridge::verdict::StrengthProfile>(
                &table, "strength", "fuzz",
            )
            .map(|s| s.map(|s| s.validate("fuzz")));
        }
        for kind in [None, Some(SceneKind::Compress)] {
            if let Ok(cfg) = SceneConfig::parse(text, "fuzz", kind)
                && let Ok(ts) = time_step(&cfg, sphere_spec())
            {
                assert!(ts.dt_s.is_finite() && ts.dt_s > 0.0 && ts.dt_s <= ts.dt_stable_max_s);
            }
        }
        if std::fs::write(scratch(), text).is_ok()
            && let Ok(s) = SliceSettings::load(&[scratch().as_path()], &Overrides::default())
        {
            assert!(s.layer_height_mm > 0.0 && s.layer_height_mm <= s.printer.nozzle_diameter_mm);
            assert!(s.infill_spacing_mm(s.layer_height_mm) > 0.0);
        }
    }
}

/// Arbitrary bytes as a custom capsule file (`aggfab shape custom --capsules FILE`): the
/// parser and the shape checks must never panic, and an accepted shape must mesh (or be
/// refused) and measure to finite numbers at the coarse resolution.
pub mod capsule_json {
    use aggfab::geometry::{self, CustomShapeFile, Resolution, ShapeKind, ShapeRequest};

    /// Runs the target on one input.
    pub fn check(data: &[u8]) {
        let Ok(file) = serde_json::from_slice::<CustomShapeFile>(data) else {
            return;
        };
        if file.capsules.len() > 8 {
            return; // the cost grows with the count; 8 already covers every pairing case
        }
        let Ok((shape, metrics, mesh)) = geometry::make_shape(
            ShapeKind::Custom,
            &ShapeRequest::default(),
            Some(file),
            Resolution::Coarse,
        ) else {
            return;
        };
        assert!(!shape.capsules.is_empty());
        for v in [metrics.volume_mm3, metrics.surface_mm2, metrics.sphericity] {
            assert!(v.is_finite() && v > 0.0, "{metrics:?}");
        }
        assert!(mesh.topology().is_closed_manifold(), "mesh not closed");
    }
}
