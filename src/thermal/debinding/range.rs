//! Where a mass-loss prediction stands against the debinding calibration (SPEC §3's facts:
//! the TGA at 5 °C/min on filament pieces, the optimised program on the filament and the
//! cuboids, the powder bed on the printed tetrahedron).
//!
//! Two things carry the model off its calibration: heating faster or slower through the
//! decomposition range than any calibrated program did, and walls thinner or thicker than the
//! calibration parts'. Both are reported (never refused: the kinetics and transport are
//! physical laws, their parameters were fitted inside these bounds).

use super::super::part::PartGeometry;
use super::super::program::{KELVIN_OFFSET, TempLaw, Timeline};
use serde::Serialize;

/// The decomposition range, °C: from SPEC's onset (mass loss starts above 170 °C) to the end of
/// the TGA (all organics gone by 600 °C).
pub const BINDER_RANGE_C: (f64, f64) = (170.0, 600.0);
/// Heating rates through the decomposition range that the calibration covers, °C/min: the
/// study program's slowest ramp (0.25 °C/min) to the TGA's 5 °C/min.
pub const CALIBRATED_RATES_C_PER_MIN: (f64, f64) = (0.25, 5.0);
/// Wall thicknesses the calibration covers, mm (the measure of `slicer::wall_measure`): the
/// hollow cuboid's 0.6 mm contour, the TGA filament piece's 0.78 and the 100 % infill cuboid's
/// classes up to its middle layers' 1.63.
pub const CALIBRATED_WALLS_MM: (f64, f64) = (0.6, 1.63);
/// Slack on the wall bounds: 5 % (the sliced cuboid's classes spread about that much).
const WALL_SLACK: f64 = 0.05;

/// A mass-loss prediction against its calibration.
#[derive(Clone, Debug, Serialize)]
pub struct DebindCalibration {
    /// Slowest and fastest heating through the decomposition range, °C/min (none: the program
    /// does not heat through it).
    pub heating_rates_c_per_min: Option<(f64, f64)>,
    pub calibrated_rates_c_per_min: (f64, f64),
    pub calibrated_walls_mm: (f64, f64),
    /// Share of the material in walls outside the calibrated thicknesses, %.
    pub walls_outside_pct: f64,
    /// Everything inside the calibration.
    pub within: bool,
    pub notes: Vec<String>,
}

/// Places `part` in the program of `timeline`.
pub fn place(timeline: &Timeline, part: &PartGeometry) -> DebindCalibration {
    let (lo_c, hi_c) = BINDER_RANGE_C;
    let mut rates: Option<(f64, f64)> = None;
    for p in &timeline.pieces {
        let (t0, t1) = (p.temp0_k - KELVIN_OFFSET, p.end_temp_k() - KELVIN_OFFSET);
        if t1 <= t0 || t1 <= lo_c || t0 >= hi_c {
            continue; // not heating through the range
        }
        if let TempLaw::Linear { rate_k_per_s } = p.law {
            let r = rate_k_per_s * 60.0;
            rates = Some(rates.map_or((r, r), |(a, b)| (a.min(r), b.max(r))));
        }
    }
    let (wl, wh) = CALIBRATED_WALLS_MM;
    let outside: f64 = part
        .walls
        .iter()
        .filter(|w| {
            w.thickness_mm < wl * (1.0 - WALL_SLACK) || w.thickness_mm > wh * (1.0 + WALL_SLACK)
        })
        .map(|w| w.volume_fraction)
        .sum();
    let mut notes = Vec::new();
    let (rl, rh) = CALIBRATED_RATES_C_PER_MIN;
    if let Some((a, b)) = rates
        && (a < rl * 0.999 || b > rh * 1.001)
    {
        notes.push(format!(
            "mass loss extrapolated: the program heats through {lo_c}–{hi_c} °C at {a:.2}–{b:.2} °C/min, the calibration covers {rl}–{rh} °C/min"
        ));
    }
    if outside > 0.0 {
        notes.push(format!(
            "mass loss extrapolated for {:.0} % of the material: walls outside the calibrated {wl}–{wh} mm",
            100.0 * outside
        ));
    }
    DebindCalibration {
        heating_rates_c_per_min: rates,
        calibrated_rates_c_per_min: CALIBRATED_RATES_C_PER_MIN,
        calibrated_walls_mm: CALIBRATED_WALLS_MM,
        walls_outside_pct: 100.0 * outside,
        within: notes.is_empty(),
        notes,
    }
}
