//! The debinding facts of SPEC §3 next to the model's values, and the fit's objective over the
//! fitted subset of them.

use super::{
    BED_TOL, CalibrationRuns, FILAMENT_TOL_PCT, Fact, FactRole, ONSET_LOSS_PCT, PEAK_ACCEPT_C,
    PEAK_FREE_C, PEAK_TOL_C, fact, partial, tga_peaks,
};
use crate::thermal::debinding::DebindingResult;
use crate::thermal::program::StageRole;
use crate::thermal::spec;

/// The debinding facts of SPEC §3 against `runs` (made with [`calibration_runs`], full program).
pub fn debinding_facts(runs: &CalibrationRuns) -> Vec<Fact> {
    use FactRole::*;
    let (p1, p2) = tga_peaks(&runs.tga);
    let onset = runs
        .tga
        .curve
        .iter()
        .find(|p| p.mass_loss_pct >= ONSET_LOSS_PCT)
        .map_or(f64::NAN, |p| p.temp_c);
    let presinter = |r: &DebindingResult| {
        r.loss_after_role(StageRole::DebindingPresintering)
            .unwrap_or(f64::NAN)
    };
    let sinter_loss = |r: &DebindingResult| {
        r.stages
            .iter()
            .find(|s| s.role == StageRole::Sintering)
            .map_or(f64::NAN, |s| s.loss_pct)
    };
    let mut facts = vec![
        fact(
            "tga_peak_1_c",
            "TGA 5 °C/min: first sudden loss (EVA deacetylation)",
            "°C",
            spec::TGA_PEAK_1_C,
            PEAK_ACCEPT_C,
            p1.unwrap_or(f64::NAN),
            Fitted,
        ),
        fact(
            "tga_peak_2_c",
            "TGA 5 °C/min: second sudden loss (EVA backbone)",
            "°C",
            spec::TGA_PEAK_2_C,
            PEAK_ACCEPT_C,
            p2.unwrap_or(f64::NAN),
            Fitted,
        ),
        fact(
            "filament_partial_debind_pct",
            "filament, optimised program: loss after the 8 h / 230 °C dwell",
            "%",
            spec::FILAMENT_PARTIAL_DEBIND_PCT,
            FILAMENT_TOL_PCT,
            partial(&runs.filament),
            Fitted,
        ),
        fact(
            "cuboid_full_partial_pct",
            "cuboid 100 % infill: partial-debinding loss",
            "%",
            spec::CUBOID_FULL_PARTIAL_PCT.0,
            spec::CUBOID_FULL_PARTIAL_PCT.1,
            partial(&runs.full),
            Fitted,
        ),
        fact(
            "cuboid_hollow_recumbent_partial_pct",
            "cuboid 0 % infill, recumbent: partial-debinding loss",
            "%",
            spec::CUBOID_HOLLOW_RECUMBENT_PARTIAL_PCT.0,
            spec::CUBOID_HOLLOW_RECUMBENT_PARTIAL_PCT.1,
            partial(&runs.hollow),
            Fitted,
        ),
        fact(
            "cuboid_hollow_upright_partial_pct",
            "cuboid 0 % infill, upright: partial-debinding loss",
            "%",
            spec::CUBOID_HOLLOW_UPRIGHT_PARTIAL_PCT.0,
            spec::CUBOID_HOLLOW_UPRIGHT_PARTIAL_PCT.1,
            partial(&runs.hollow),
            Fitted,
        ),
        fact(
            "powder_bed_factor",
            "tetrahedron: partial-debinding loss in a powder bed / in air",
            "",
            spec::POWDER_BED_FACTOR,
            BED_TOL,
            partial(&runs.tetra_bed) / partial(&runs.tetra_air),
            Fitted,
        ),
    ];
    let mut onset_fact = fact(
        "tga_onset_c",
        "TGA 5 °C/min: mass loss starts above 170 °C (first 0.1 % lost)",
        "°C",
        spec::TGA_ONSET_ABOVE_C,
        f64::INFINITY,
        onset,
        Predicted,
    );
    onset_fact.ok = onset > spec::TGA_ONSET_ABOVE_C;
    facts.push(onset_fact);
    facts.extend([
        fact(
            "tga_final_loss_pct",
            "TGA 5 °C/min: final loss at 600 °C",
            "%",
            spec::TGA_FINAL_LOSS_PCT,
            spec::TOTAL_AFTER_PRESINTER_PCT.1,
            runs.tga.mass_loss_total_pct,
            Predicted,
        ),
        fact(
            "optimised_final_loss_pct",
            "filament, optimised program: final loss (= organic content)",
            "%",
            spec::OPTIMISED_FINAL_LOSS_PCT,
            0.1,
            runs.filament.mass_loss_total_pct,
            Predicted,
        ),
        fact(
            "cuboid_full_total_pct",
            "cuboid 100 % infill: total loss after pre-sintering",
            "%",
            spec::TOTAL_AFTER_PRESINTER_PCT.0,
            spec::TOTAL_AFTER_PRESINTER_PCT.1,
            presinter(&runs.full),
            Predicted,
        ),
        fact(
            "cuboid_hollow_total_pct",
            "cuboid 0 % infill: total loss after pre-sintering",
            "%",
            spec::TOTAL_AFTER_PRESINTER_PCT.0,
            spec::TOTAL_AFTER_PRESINTER_PCT.1,
            presinter(&runs.hollow),
            Predicted,
        ),
        fact(
            "sintering_stage_loss_pct",
            "no further loss in sintering (100 % infill cuboid)",
            "%",
            0.0,
            0.01,
            sinter_loss(&runs.full),
            Predicted,
        ),
    ]);
    facts
}

/// Least-squares objective of the debinding fit (Σ of squared, tolerance-scaled residuals).
pub fn objective(runs: &CalibrationRuns) -> f64 {
    let (p1, p2) = tga_peaks(&runs.tga);
    let miss = 400.0; // a missing peak costs (20 tolerances)²
    let mut sum = 0.0;
    // The intrinsic reaction peaks sit on SPEC's by construction; the observed ones (with
    // transport) only have to stay within PEAK_FREE_C of them.
    for (p, target) in [(p1, spec::TGA_PEAK_1_C), (p2, spec::TGA_PEAK_2_C)] {
        sum += p.map_or(miss, |p| {
            (((p - target).abs() - PEAK_FREE_C).max(0.0) / PEAK_TOL_C).powi(2)
        });
    }
    let sq = |m: f64, (t, sd): (f64, f64)| ((m - t) / sd).powi(2);
    sum += sq(
        partial(&runs.filament),
        (spec::FILAMENT_PARTIAL_DEBIND_PCT, FILAMENT_TOL_PCT),
    );
    sum += sq(partial(&runs.full), spec::CUBOID_FULL_PARTIAL_PCT);
    sum += sq(
        partial(&runs.hollow),
        spec::CUBOID_HOLLOW_RECUMBENT_PARTIAL_PCT,
    );
    sum += sq(
        partial(&runs.hollow),
        spec::CUBOID_HOLLOW_UPRIGHT_PARTIAL_PCT,
    );
    sum += sq(
        partial(&runs.tetra_bed) / partial(&runs.tetra_air),
        (spec::POWDER_BED_FACTOR, BED_TOL),
    );
    if sum.is_finite() { sum } else { 1e12 }
}
