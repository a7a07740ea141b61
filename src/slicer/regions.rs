//! The printed regions of every layer: where each island lies and what it is made of (contour
//! only, or contour + infill grid at a density). The thermal stage gives each region the strains
//! of its own structure (SPEC §3: shrinkage is a property of the material where it was laid
//! down), so it needs this map, from a fresh slice ([`PrintRegions::from_toolpaths`]) or read
//! back from aggfab's G-code ([`PrintRegions::from_gcode`]).
//!
//! In the G-code the map is a set of comments G-code viewers ignore: one header line
//! `;AGGFAB_REGIONS: {...}` (format, bead width, the placement on the bed) and, after each
//! layer's `;LAYER_CHANGE`/`;Z:`/`;HEIGHT:` lines, one `;AGGFAB_REGION: {...}` line per island
//! with its kind, infill density, printed share and simplified outline (bed coordinates, mm,
//! to 0.001 mm). Other slicers write none of these: [`PrintRegions::from_gcode`] then answers
//! `None`, and the caller says what it falls back to.

use super::polygon::{Island, Point2};
use super::toolpath::{LayerPaths, Toolpaths};
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// The header comment that opens the region map.
pub const REGIONS_MARKER: &str = ";AGGFAB_REGIONS: ";
/// The per-island comment.
pub const REGION_MARKER: &str = ";AGGFAB_REGION: ";
/// Version of the comment format.
pub const REGIONS_FORMAT: u32 = 1;

/// What a printed island is made of.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RegionKind {
    /// Contour only (SPEC §2's hollow rods; the 0 % infill calibration cuboid).
    Hollow,
    /// Contour plus the rectilinear grid at the region's infill density.
    Infilled,
}

/// One island of one layer.
///
/// Invariants: `infill_density` in 0..=1 (0 for hollow regions), `solid_share` in 0..=1,
/// `outline` a valid island (counter-clockwise contour, clockwise holes) in bed coordinates.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Region {
    pub kind: RegionKind,
    /// Density of the infill grid (fraction of the free area filled by volume); 0 when hollow.
    #[serde(rename = "density")]
    pub infill_density: f64,
    /// Printed material over the island's area (perimeter beads plus infill), 0..1.
    #[serde(rename = "share")]
    pub solid_share: f64,
    #[serde(flatten)]
    pub outline: Island,
}

impl Region {
    /// The structure's weight between the two calibration structures: 0 for contour only
    /// (the hollow cuboid), the infill density for an infilled region (1: the 100 % cuboid).
    pub fn infill_weight(&self) -> f64 {
        match self.kind {
            RegionKind::Hollow => 0.0,
            RegionKind::Infilled => self.infill_density.clamp(0.0, 1.0),
        }
    }
}

/// One layer's regions; heights from the bed, mm.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RegionLayer {
    pub index: usize,
    pub z_bottom_mm: f64,
    pub z_top_mm: f64,
    pub regions: Vec<Region>,
}

/// The whole map.
///
/// Invariants: layers bottom to top (`index` the print layer; layers without regions left out),
/// `z_bottom_mm < z_top_mm`, each layer's bottom at the previous layer's top; bed coordinates
/// (the part's file frame + `placement_mm`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PrintRegions {
    pub layers: Vec<RegionLayer>,
    pub bead_width_mm: f64,
    /// Translation from the part's file frame to the bed, mm.
    pub placement_mm: [f64; 3],
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Header {
    format: u32,
    bead_width_mm: f64,
    placement_mm: [f64; 3],
}

fn round3(v: f64) -> f64 {
    (v * 1000.0).round() / 1000.0
}

fn rounded_loop(l: &[Point2]) -> Vec<Point2> {
    l.iter().map(|p| [round3(p[0]), round3(p[1])]).collect()
}

/// The regions of one planned layer.
fn layer_regions(layer: &LayerPaths, infill_density: f64) -> Vec<Region> {
    layer
        .islands
        .iter()
        .filter(|i| i.perimeter_mm + i.infill_mm > 0.0 && i.outline.contour.len() >= 3)
        .map(|i| {
            let (kind, rho) = match i.hollow {
                None => (RegionKind::Infilled, infill_density),
                Some(_) => (RegionKind::Hollow, 0.0),
            };
            Region {
                kind,
                infill_density: rho,
                solid_share: (i.perimeter_share + (1.0 - i.perimeter_share) * rho).clamp(0.0, 1.0),
                outline: Island {
                    contour: rounded_loop(&i.outline.contour),
                    holes: i.outline.holes.iter().map(|h| rounded_loop(h)).collect(),
                },
            }
        })
        .collect()
}

impl PrintRegions {
    /// The map of a planned print (`infill_density` the settings' density).
    pub fn from_toolpaths(tp: &Toolpaths, infill_density: f64) -> PrintRegions {
        let layers = tp
            .layers
            .iter()
            .map(|l| RegionLayer {
                index: l.index,
                z_bottom_mm: l.z_mm - l.height_mm,
                z_top_mm: l.z_mm,
                regions: layer_regions(l, infill_density),
            })
            .filter(|l| !l.regions.is_empty())
            .collect();
        PrintRegions {
            layers,
            bead_width_mm: tp.extrusion_width_mm,
            placement_mm: tp.placement_mm,
        }
    }

    /// The header comment line (with its newline).
    pub fn gcode_header(tp: &Toolpaths) -> String {
        let h = Header {
            format: REGIONS_FORMAT,
            bead_width_mm: tp.extrusion_width_mm,
            placement_mm: tp.placement_mm.map(round3),
        };
        format!(
            "{REGIONS_MARKER}{}\n",
            serde_json::to_string(&h).unwrap_or_default()
        )
    }

    /// One layer's region comment lines (with their newlines).
    pub fn gcode_layer_lines(layer: &LayerPaths, infill_density: f64) -> String {
        let mut out = String::new();
        for r in layer_regions(layer, infill_density) {
            out.push_str(REGION_MARKER);
            out.push_str(&serde_json::to_string(&r).unwrap_or_default());
            out.push('\n');
        }
        out
    }

    /// Reads the map back from G-code text; `None` when it carries no region comments (not
    /// made by aggfab, or by an aggfab before region maps). `origin` names the file in errors.
    pub fn from_gcode(text: &str, origin: &str) -> Option<Result<PrintRegions>> {
        let mut lines = text.lines().enumerate();
        let header = lines.find_map(|(n, l)| l.strip_prefix(REGIONS_MARKER).map(|j| (n, j)))?;
        Some(parse_after_header(header, lines, origin))
    }

    /// Extent of all outlines in the bed frame, (min, max) of x, y, z, mm; `None` when empty.
    pub fn bounds_mm(&self) -> Option<([f64; 3], [f64; 3])> {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for l in &self.layers {
            for r in &l.regions {
                for p in &r.outline.contour {
                    for k in 0..2 {
                        lo[k] = lo[k].min(p[k]);
                        hi[k] = hi[k].max(p[k]);
                    }
                }
                lo[2] = lo[2].min(l.z_bottom_mm);
                hi[2] = hi[2].max(l.z_top_mm);
            }
        }
        (lo[0] <= hi[0]).then_some((lo, hi))
    }

    /// Number of regions of each kind.
    pub fn count(&self, kind: RegionKind) -> usize {
        self.layers
            .iter()
            .flat_map(|l| &l.regions)
            .filter(|r| r.kind == kind)
            .count()
    }
}

fn parse_after_header<'a>(
    (n0, header): (usize, &str),
    lines: impl Iterator<Item = (usize, &'a str)>,
    origin: &str,
) -> Result<PrintRegions> {
    let corrupt = |line: usize, what: String| {
        Error::input(
            format!("{origin}: line {}", line + 1),
            format!("the aggfab region comment is corrupt ({what})"),
            "re-slice the part with `aggfab slice` (or give the STL and let aggfab slice it)",
        )
    };
    let h: Header = serde_json::from_str(header).map_err(|e| corrupt(n0, e.to_string()))?;
    if h.format != REGIONS_FORMAT {
        return Err(Error::input(
            format!("{origin}: line {}", n0 + 1),
            format!(
                "region map format {} (this aggfab reads format {REGIONS_FORMAT})",
                h.format
            ),
            "re-slice the part with this version of `aggfab slice`",
        ));
    }
    let mut layers: Vec<RegionLayer> = Vec::new();
    let (mut z, mut height) = (None::<f64>, None::<f64>);
    let mut layer_changes = 0usize;
    let num = |s: &str, n: usize| -> Result<f64> {
        s.trim()
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| corrupt(n, format!("'{s}' is not a number")))
    };
    for (n, line) in lines {
        if line.starts_with(";LAYER_CHANGE") {
            layer_changes += 1;
            z = None;
            height = None;
        } else if let Some(v) = line.strip_prefix(";Z:") {
            z = Some(num(v, n)?);
        } else if let Some(v) = line.strip_prefix(";HEIGHT:") {
            height = Some(num(v, n)?);
        } else if let Some(j) = line.strip_prefix(REGION_MARKER) {
            let (Some(top), Some(h)) = (z, height) else {
                return Err(corrupt(
                    n,
                    "a region before its layer's ;Z: and ;HEIGHT:".into(),
                ));
            };
            let r: Region = serde_json::from_str(j).map_err(|e| corrupt(n, e.to_string()))?;
            let ok = (0.0..=1.0).contains(&r.infill_density)
                && (0.0..=1.0).contains(&r.solid_share)
                && r.outline.contour.len() >= 3
                && r.outline.contour.iter().flatten().all(|c| c.is_finite());
            if !ok {
                return Err(corrupt(n, "density, share or outline out of range".into()));
            }
            let same = layers
                .last()
                .is_some_and(|l| (l.z_top_mm - top).abs() < 1e-9);
            if !same {
                layers.push(RegionLayer {
                    index: layer_changes.saturating_sub(1),
                    z_bottom_mm: top - h,
                    z_top_mm: top,
                    regions: Vec::new(),
                });
            }
            if let Some(l) = layers.last_mut() {
                l.regions.push(r);
            }
        }
    }
    Ok(PrintRegions {
        layers,
        bead_width_mm: h.bead_width_mm,
        placement_mm: h.placement_mm,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn comment_lines_round_trip() {
        let layer = LayerPaths {
            index: 0,
            z_mm: 0.5,
            height_mm: 0.5,
            infill_angle_deg: 0.0,
            islands: vec![super::super::toolpath::IslandPlan {
                area_mm2: 4.0,
                boundary_mm: 8.0,
                perimeters_placed: 1,
                perimeter_share: 0.51,
                hollow: None,
                perimeter_mm: 6.0,
                infill_mm: 2.0,
                outline: Island {
                    contour: vec![[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]],
                    holes: vec![],
                },
                slab_thickness_mm: Some(1.0),
            }],
            paths: vec![],
        };
        let tp = Toolpaths {
            layers: vec![layer.clone()],
            extrusion_width_mm: 0.6,
            placement_mm: [100.0, 100.0, 0.0],
        };
        let text = format!(
            "G21\n{};LAYER_CHANGE\n;Z:0.5\n;HEIGHT:0.5\n{}G1 X1 Y1\n",
            PrintRegions::gcode_header(&tp),
            PrintRegions::gcode_layer_lines(&layer, 0.5)
        );
        let back = PrintRegions::from_gcode(&text, "t.gcode").unwrap().unwrap();
        assert_eq!(back, PrintRegions::from_toolpaths(&tp, 0.5));
        let r = &back.layers[0].regions[0];
        // 0.51 + 0.49 × 0.5 (perimeter beads, then half of the free area by volume)
        assert!((r.solid_share - 0.755).abs() < 1e-12);
        assert_eq!(r.infill_weight(), 0.5);
        assert!(PrintRegions::from_gcode("G21\n;TYPE:Perimeter\n", "o.gcode").is_none());
        let bad = text.replace("\"share\"", "\"sharp\"");
        assert!(PrintRegions::from_gcode(&bad, "t.gcode").unwrap().is_err());
    }
}
