//! Arbitrary meshes through the whole slicer: validation and repair, placement, slicing,
//! toolpaths, statistics and G-code. Errors are fine; panics, non-finite statistics and `NaN` /
//! `inf` in the G-code are not.
//!
//! The bytes are read as: one mode byte, four setting bytes, then geometry:
//! - mode 0: a triangle soup of raw `f32` coordinates (NaN, inf, huge and tiny values included),
//!   at most 64 triangles;
//! - mode 1: a closed cube (12 triangles) whose 8 corners are moved by the bytes on a 0.05 mm
//!   grid (collapsed, self-intersecting, inverted, on slice planes) and whose faces may be
//!   flipped, duplicated or dropped;
//! - mode 2: an octahedron (a closed genus-0 surface) with 6 vertices anywhere on that grid.
#![no_main]

use aggfab::geometry::Mesh;
use aggfab::slicer::{self, SliceSettings};
use libfuzzer_sys::fuzz_target;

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

const CUBE_FACES: [[u32; 3]; 12] = [
    [0, 2, 1],
    [1, 2, 3],
    [4, 5, 6],
    [5, 7, 6],
    [0, 1, 4],
    [1, 5, 4],
    [2, 6, 3],
    [3, 6, 7],
    [0, 4, 2],
    [2, 4, 6],
    [1, 3, 5],
    [3, 7, 5],
];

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

fuzz_target!(|data: &[u8]| {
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
});
