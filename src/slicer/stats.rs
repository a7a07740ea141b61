//! What a slice amounts to: lengths, material, time, and the wall-thickness distribution the
//! thermal stage needs. A library type ([`SliceStats`], serde-serialisable), not CLI output.

use super::motion::{self, Event, TimeModel};
use super::settings::SliceSettings;
use super::toolpath::{Feature, Toolpaths};
use serde::{Deserialize, Serialize};

/// One class of printed material by wall thickness.
///
/// - hollow regions (contour only): `thickness_mm` = perimeters placed × bead width;
/// - regions with infill: `thickness_mm` = the island's mean local thickness radius in 3-D
///   ([`super::wall_measure`]: the radius of the largest ball inside the part that contains a
///   point, averaged over the island): a rod's radius, half a slab's thickness. (An earlier
///   `2·A/P` gave a strip its full width, twice the half-width the debinding model had been
///   calibrated on, and ignored venting through the top and bottom.) The calibration cuboids
///   are sliced and measured the same way (`thermal::calibration_parts`), so the calibration
///   and the prediction agree on what "thickness" means.
///
/// Infilled islands are grouped in bins of 0.1 mm (the class carries the volume-weighted mean
/// of its bin); hollow islands by their perimeter count.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WallClass {
    pub thickness_mm: f64,
    /// Share of the whole extruded volume in this class (the classes sum to 1).
    pub volume_fraction: f64,
    pub infilled: bool,
    pub volume_mm3: f64,
}

/// The G-code comment that carries [`ThermalInput`] as JSON.
pub const THERMAL_INPUT_MARKER: &str = "; aggfab thermal input = ";

/// What the thermal stage reads from a print: its infill, solid fraction and wall classes.
/// Written into aggfab's G-code footer and read back by `aggfab thermal --gcode`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ThermalInput {
    pub infill_density: f64,
    pub solid_fraction: f64,
    pub extruded_volume_mm3: f64,
    pub part_volume_mm3: f64,
    pub wall_classes: Vec<WallClass>,
}

impl From<&SliceStats> for ThermalInput {
    fn from(s: &SliceStats) -> ThermalInput {
        ThermalInput {
            infill_density: s.infill_density,
            solid_fraction: s.solid_fraction,
            extruded_volume_mm3: s.extruded_volume_mm3,
            part_volume_mm3: s.part_volume_mm3,
            wall_classes: s.wall_thickness.clone(),
        }
    }
}

impl ThermalInput {
    /// Finds the marker line in G-code text; `None` when the G-code was not made by aggfab.
    pub fn from_gcode(text: &str) -> Option<std::result::Result<ThermalInput, serde_json::Error>> {
        text.lines()
            .rev()
            .find_map(|l| l.strip_prefix(THERMAL_INPUT_MARKER))
            .map(serde_json::from_str)
    }
}

/// One layer's figures.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LayerStats {
    pub index: usize,
    /// Nozzle height (top of the layer), mm.
    pub z_mm: f64,
    pub height_mm: f64,
    pub islands: usize,
    pub infilled_islands: usize,
    /// Whether any infill was placed on this layer.
    pub infill_placed: bool,
    pub perimeter_mm: f64,
    pub infill_mm: f64,
    pub travel_mm: f64,
    pub extruded_volume_mm3: f64,
    pub time_s: f64,
    /// Feedrate factor applied to meet the minimum layer time (1 = none).
    pub speed_factor: f64,
}

/// Everything measured on a slice. Lengths mm, volumes mm³, times s.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SliceStats {
    /// Layers in the stack (`ceil(height / layer height)` for a uniform stack).
    pub layers: usize,
    /// Layers with any extrusion.
    pub printed_layers: usize,
    pub layer_height_mm: f64,
    pub first_layer_height_mm: f64,
    /// Bead width w.
    pub extrusion_width_mm: f64,
    pub perimeters: usize,
    pub infill_density: f64,
    pub extrusion_multiplier: f64,
    pub bead_model: String,
    /// Filament pushed into the nozzle for extrusion (retractions excluded).
    pub filament_mm: f64,
    /// `filament_mm × π/4 d_fil²`: the material laid down (the multiplier included).
    pub extruded_volume_mm3: f64,
    /// Volume enclosed by the mesh.
    pub part_volume_mm3: f64,
    /// Σ layer outline area × layer height: the part as the slicer sees it.
    pub sliced_volume_mm3: f64,
    /// `extruded_volume_mm3 / part_volume_mm3`.
    pub solid_fraction: f64,
    pub perimeter_mm: f64,
    pub infill_mm: f64,
    pub travel_mm: f64,
    pub retractions: usize,
    /// Estimated print time (see [`motion::TimeModel`]), heating excluded.
    pub print_time_s: f64,
    pub islands: usize,
    pub infilled_islands: usize,
    pub hollow_islands: usize,
    pub wall_thickness: Vec<WallClass>,
    pub per_layer: Vec<LayerStats>,
}

/// Per-layer figures of one walk.
#[derive(Default, Clone)]
struct Acc {
    perimeter_mm: f64,
    infill_mm: f64,
    travel_mm: f64,
    e_mm: f64,
    retractions: usize,
    time_s: f64,
    extrude_time_s: f64,
}

fn walk_layer_acc(
    layer: &super::toolpath::LayerPaths,
    s: &SliceSettings,
    factor: f64,
    pos: &mut Option<[f64; 2]>,
) -> Acc {
    let p = &s.printer;
    let mut tm = TimeModel::new(p.acceleration_mm_s2, p.jerk_mm_s);
    let mut acc = Acc::default();
    let mut feature = Feature::Perimeter;
    let mut extrude_t = 0.0;
    let retract_s = p.retract_length_mm / (p.retract_speed_mm_min / 60.0);
    motion::walk_layer(layer, s, factor, pos, &mut |ev| match ev {
        Event::Layer(l, _) => {
            let dz = if l.index == 0 { l.z_mm } else { l.height_mm };
            tm.single(dz, p.z_speed_mm_min / 60.0);
        }
        Event::Feature(f) => feature = f,
        Event::Travel { from, to, retract } => {
            let d = super::polygon::dist(from, to);
            acc.travel_mm += d;
            let before = tm.time_s;
            tm.flush();
            extrude_t += tm.time_s - before;
            if retract {
                acc.retractions += 1;
                tm.add(2.0 * retract_s);
            }
            tm.single(d, p.travel_speed_mm_min / 60.0);
        }
        Event::Extrude {
            from,
            to,
            e_mm,
            feed_mm_min,
        } => {
            let d = super::polygon::dist(from, to);
            match feature {
                Feature::Perimeter => acc.perimeter_mm += d,
                Feature::InternalInfill => acc.infill_mm += d,
            }
            acc.e_mm += e_mm;
            let dir = [(to[0] - from[0]) / d, (to[1] - from[1]) / d];
            tm.push(d, feed_mm_min / 60.0, dir);
        }
    });
    let before = tm.time_s;
    tm.flush();
    extrude_t += tm.time_s - before;
    acc.time_s = tm.time_s;
    acc.extrude_time_s = extrude_t;
    acc
}

/// Feedrate factor per layer for the minimum layer time (1 where no slow-down is needed).
pub fn speed_factors(tp: &Toolpaths, s: &SliceSettings) -> Vec<f64> {
    let min_t = s.min_layer_time_s;
    let mut pos = None;
    tp.layers
        .iter()
        .map(|layer| {
            let a = walk_layer_acc(layer, s, 1.0, &mut pos);
            if min_t <= 0.0 || a.time_s >= min_t || a.extrude_time_s <= 0.0 {
                return 1.0;
            }
            let other = a.time_s - a.extrude_time_s;
            if min_t <= other {
                return 1.0;
            }
            let base = if layer.index == 0 {
                s.first_layer_speed_mm_min
            } else {
                s.print_speed_mm_min
            };
            (a.extrude_time_s / (min_t - other))
                .clamp((s.min_print_speed_mm_min / base).min(1.0), 1.0)
        })
        .collect()
}

/// Measures toolpaths. `part_volume_mm3` is the mesh's volume, `sliced_volume_mm3` the
/// layers' (see [`super::Layers::sliced_volume_mm3`]).
pub fn compute_stats(
    tp: &Toolpaths,
    s: &SliceSettings,
    factors: &[f64],
    part_volume_mm3: f64,
    sliced_volume_mm3: f64,
) -> SliceStats {
    let d = s.printer.filament_diameter_mm;
    let fil_area = std::f64::consts::PI / 4.0 * d * d;
    let mut pos = None;
    let mut per_layer = Vec::with_capacity(tp.layers.len());
    let mut tot = Acc::default();
    // (thickness key, infilled) -> (volume, Σ volume·thickness)
    let mut classes: std::collections::BTreeMap<(i64, bool), (f64, f64)> = Default::default();
    let (mut islands, mut infilled) = (0, 0);
    for (k, layer) in tp.layers.iter().enumerate() {
        let f = factors.get(k).copied().unwrap_or(1.0);
        let a = walk_layer_acc(layer, s, f, &mut pos);
        let e_per_mm = motion::e_per_mm(s, layer.height_mm);
        let mut layer_infilled = 0;
        for isl in &layer.islands {
            let vol = (isl.perimeter_mm + isl.infill_mm) * e_per_mm * fil_area;
            if vol <= 0.0 {
                continue;
            }
            islands += 1;
            if isl.hollow.is_none() {
                layer_infilled += 1;
                let t = isl
                    .slab_thickness_mm
                    .unwrap_or_else(|| super::toolpath::inscribed_radius_mm(&isl.outline));
                let c = classes.entry(((t / 0.1).floor() as i64, true)).or_default();
                c.0 += vol;
                c.1 += vol * t;
            } else {
                let t = isl.perimeters_placed as f64 * s.extrusion_width_mm;
                let c = classes
                    .entry((isl.perimeters_placed as i64, false))
                    .or_default();
                c.0 += vol;
                c.1 += vol * t;
            }
        }
        infilled += layer_infilled;
        per_layer.push(LayerStats {
            index: layer.index,
            z_mm: layer.z_mm,
            height_mm: layer.height_mm,
            islands: layer.islands.len(),
            infilled_islands: layer_infilled,
            infill_placed: a.infill_mm > 0.0,
            perimeter_mm: a.perimeter_mm,
            infill_mm: a.infill_mm,
            travel_mm: a.travel_mm,
            extruded_volume_mm3: a.e_mm * fil_area,
            time_s: a.time_s,
            speed_factor: f,
        });
        tot.perimeter_mm += a.perimeter_mm;
        tot.infill_mm += a.infill_mm;
        tot.travel_mm += a.travel_mm;
        tot.e_mm += a.e_mm;
        tot.retractions += a.retractions;
        tot.time_s += a.time_s;
    }
    let total_class_vol: f64 = classes.values().map(|c| c.0).sum();
    let wall_thickness = classes
        .into_iter()
        .map(|((_, infilled), (v, vt))| WallClass {
            thickness_mm: if v > 0.0 { vt / v } else { 0.0 },
            volume_fraction: if total_class_vol > 0.0 {
                v / total_class_vol
            } else {
                0.0
            },
            infilled,
            volume_mm3: v,
        })
        .collect();
    let extruded = tot.e_mm * fil_area;
    SliceStats {
        layers: tp.layers.len(),
        printed_layers: per_layer
            .iter()
            .filter(|l| l.perimeter_mm + l.infill_mm > 0.0)
            .count(),
        layer_height_mm: s.layer_height_mm,
        first_layer_height_mm: s.first_layer_height_mm,
        extrusion_width_mm: s.extrusion_width_mm,
        perimeters: s.perimeters,
        infill_density: s.infill_density,
        extrusion_multiplier: s.extrusion_multiplier,
        bead_model: motion::BEAD_MODEL.to_string(),
        filament_mm: tot.e_mm,
        extruded_volume_mm3: extruded,
        part_volume_mm3,
        sliced_volume_mm3,
        solid_fraction: if part_volume_mm3 > 0.0 {
            extruded / part_volume_mm3
        } else {
            0.0
        },
        perimeter_mm: tot.perimeter_mm,
        infill_mm: tot.infill_mm,
        travel_mm: tot.travel_mm,
        retractions: tot.retractions,
        print_time_s: tot.time_s,
        islands,
        infilled_islands: infilled,
        hollow_islands: islands - infilled,
        wall_thickness,
        per_layer,
    }
}
