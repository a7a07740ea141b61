//! The fidelity knob: the empirical table runs no kinetics at all ("a run models only what it
//! requires"), the kinetic model reproduces the table on the reference program and moves when
//! the program changes.

use aggfab::thermal::debinding::DebindSettings;
use aggfab::thermal::part::{CuboidPose, PartGeometry};
use aggfab::thermal::program::FurnaceProgram;
use aggfab::thermal::{self, Request, ShrinkageModel, ThermalMaterial};

fn request<'a>(
    m: &'a ThermalMaterial,
    p: &'a FurnaceProgram,
    part: &'a PartGeometry,
    model: ShrinkageModel,
    mass_loss: bool,
) -> Request<'a> {
    Request {
        material: m,
        program: p,
        part,
        powder_bed: false,
        shrinkage_model: model,
        mass_loss,
        settings: DebindSettings::default(),
    }
}

#[test]
fn empirical_shrinkage_runs_no_kinetics() {
    let m = ThermalMaterial::study();
    let p = FurnaceProgram::study();
    let part = PartGeometry::study_tetrahedron();
    // Compensation asks for shrinkage only: nothing kinetic runs.
    let run = thermal::simulate(&request(&m, &p, &part, ShrinkageModel::Empirical, false)).unwrap();
    assert!(run.debinding.is_none());
    assert_eq!(run.work.debinding_steps, 0);
    assert_eq!(run.work.sintering_kinetic_evaluations, 0);
    assert_eq!(run.work.models, ["shrinkage: empirical stage table"]);
    assert!(run.shrinkage.curve.is_none());
    // With the mass loss asked for, debinding runs but still no sintering kinetics.
    let run = thermal::simulate(&request(&m, &p, &part, ShrinkageModel::Empirical, true)).unwrap();
    assert!(run.work.debinding_steps > 0);
    assert_eq!(run.work.sintering_kinetic_evaluations, 0);
    // The kinetic fidelity does both.
    let run = thermal::simulate(&request(&m, &p, &part, ShrinkageModel::Kinetic, false)).unwrap();
    assert!(run.work.debinding_steps > 0 && run.work.sintering_kinetic_evaluations > 0);
    assert!(run.debinding.is_none(), "not asked for, not returned");
}

/// On the program the table was measured with, the kinetic model gives the table's totals
/// (its calibration): within 0.05 % for any infill weight.
#[test]
fn kinetic_matches_the_table_on_the_reference_program() {
    let m = ThermalMaterial::study();
    let p = FurnaceProgram::study();
    for part in [
        PartGeometry::calibration_cuboid(false, CuboidPose::Upright),
        PartGeometry::calibration_cuboid(true, CuboidPose::Upright),
        PartGeometry::study_tetrahedron(),
    ] {
        let e =
            thermal::simulate(&request(&m, &p, &part, ShrinkageModel::Empirical, false)).unwrap();
        let k = thermal::simulate(&request(&m, &p, &part, ShrinkageModel::Kinetic, false)).unwrap();
        let (e, k) = (e.shrinkage, k.shrinkage);
        assert!(
            (e.ld.total_pct - k.ld.total_pct).abs() < 0.05,
            "{}: {} vs {}",
            part.label,
            e.ld.total_pct,
            k.ld.total_pct
        );
        assert!(
            (e.pd.total_pct - k.pd.total_pct).abs() < 0.05,
            "{}: {} vs {}",
            part.label,
            e.pd.total_pct,
            k.pd.total_pct
        );
    }
}

fn with_sintering(dwell_min: f64, peak_c: f64) -> FurnaceProgram {
    let text = thermal::program::STUDY_PROGRAM_TOML.replace(
        "to_c = 1600.0\n[[stage.segment]]\nkind = \"dwell\"\ntime_min = 60.0",
        &format!("to_c = {peak_c}\n[[stage.segment]]\nkind = \"dwell\"\ntime_min = {dwell_min}"),
    );
    assert_ne!(
        text,
        thermal::program::STUDY_PROGRAM_TOML,
        "the study program's sintering segment moved"
    );
    FurnaceProgram::from_toml_str(&text, "variant").unwrap()
}

/// Ramp and dwell changes move the kinetic prediction in the physical direction; the table
/// does not move (and says so).
#[test]
fn program_changes_move_the_kinetic_prediction_only() {
    let m = ThermalMaterial::study();
    let part = PartGeometry::calibration_cuboid(false, CuboidPose::Upright);
    let shrink = |p: &FurnaceProgram, f: ShrinkageModel| {
        thermal::simulate(&request(&m, p, &part, f, false))
            .unwrap()
            .shrinkage
    };
    let base = shrink(&FurnaceProgram::study(), ShrinkageModel::Kinetic);
    let longer = shrink(&with_sintering(180.0, 1600.0), ShrinkageModel::Kinetic);
    let cooler = shrink(&with_sintering(60.0, 1500.0), ShrinkageModel::Kinetic);
    assert!(
        longer.ld.total_pct > base.ld.total_pct + 0.2,
        "{} vs {}",
        longer.ld.total_pct,
        base.ld.total_pct
    );
    assert!(
        cooler.ld.total_pct < base.ld.total_pct - 1.0,
        "{} vs {}",
        cooler.ld.total_pct,
        base.ld.total_pct
    );
    // Anisotropy is the calibration's: PD/LD strain ratio unchanged.
    let ratio = |s: &thermal::ShrinkagePrediction| {
        (1.0 - s.pd.total_pct / 100.0).ln() / (1.0 - s.ld.total_pct / 100.0).ln()
    };
    assert!((ratio(&longer) - ratio(&base)).abs() < 0.05);
    // The table answers only on its own program; the default (auto) follows the program
    // with the kinetic model elsewhere, and an explicit empirical request there is refused.
    let auto_longer = shrink(&with_sintering(180.0, 1600.0), ShrinkageModel::Auto);
    assert_eq!(auto_longer.model, ShrinkageModel::Kinetic);
    assert!((auto_longer.ld.total_pct - longer.ld.total_pct).abs() < 1e-9);
    let auto_base = shrink(&FurnaceProgram::study(), ShrinkageModel::Auto);
    assert_eq!(auto_base.model, ShrinkageModel::Empirical);
    let cooler = with_sintering(60.0, 1500.0);
    let err = thermal::simulate(&request(
        &m,
        &cooler,
        &part,
        ShrinkageModel::Empirical,
        false,
    ))
    .unwrap_err()
    .to_string();
    assert!(
        err.contains("empirical shrinkage table holds only"),
        "{err}"
    );
}
