//! Numerical extremes (issue 3 "Must show"): 0 % and 100 % infill, a 0.1 mm wall and a 50 mm
//! solid block, 1 °C/min and 50 °C/min ramps, a program that never reaches the binder's
//! decomposition range. Invariants: finite, monotone mass loss between 0 and the organic
//! content, no NaN, the stiff integration succeeds; physics: faster ramps move the DTG peaks
//! up (Kissinger), slower programs densify more.

use aggfab::thermal::ThermalMaterial;
use aggfab::thermal::debinding::{DebindSettings, DebindingResult, debind};
use aggfab::thermal::part::{CuboidPose, PartGeometry};
use aggfab::thermal::program::FurnaceProgram;
use aggfab::thermal::sintering::{self, ShrinkageModel};
use aggfab::thermal::stiff::Tolerances;

/// Round-off allowance on "between 0 and the organic content", % (the integrator's tolerance
/// on an 18.8 % inventory is ~1e-6 %).
const SLACK_PCT: f64 = 1e-5;

fn check_invariants(r: &DebindingResult, what: &str) {
    let organic = r.organic_pct;
    let mut prev = 0.0;
    for p in &r.curve {
        assert!(
            p.mass_loss_pct.is_finite() && p.rate_pct_per_min.is_finite() && p.temp_c.is_finite(),
            "{what}: non-finite sample {p:?}"
        );
        assert!(
            p.mass_loss_pct >= -SLACK_PCT && p.mass_loss_pct <= organic + SLACK_PCT,
            "{what}: loss {} outside 0..{organic}",
            p.mass_loss_pct
        );
        assert!(
            p.mass_loss_pct >= prev - SLACK_PCT,
            "{what}: loss decreased at {} min",
            p.time_min
        );
        assert!(p.rate_pct_per_min >= 0.0, "{what}: negative rate");
        prev = p.mass_loss_pct;
    }
    assert!(
        r.defect.index.is_finite() && r.defect.index >= 0.0,
        "{what}: {:?}",
        r.defect
    );
    assert!(r.residual_binder_pct.abs() <= organic + SLACK_PCT);
}

fn ramp_program(rate: f64, to_c: f64) -> FurnaceProgram {
    FurnaceProgram::constant_ramp(rate, to_c, 25.0).unwrap()
}

#[test]
fn walls_from_0_1_mm_to_a_50_mm_block_in_the_study_program() {
    let m = ThermalMaterial::study();
    let p = FurnaceProgram::study();
    let s = DebindSettings::default();
    let parts = [
        PartGeometry::calibration_cuboid(false, CuboidPose::Upright),
        PartGeometry::calibration_cuboid(true, CuboidPose::Upright),
        PartGeometry::from_infill_and_wall(0.0, Some(0.1)).unwrap(),
        // 50 mm solid block: binder leaves across half its section.
        PartGeometry::from_infill_and_wall(1.0, Some(25.0)).unwrap(),
    ];
    let mut partial = Vec::new();
    for part in &parts {
        let r = debind(&m, &p, part, false, &s).unwrap();
        check_invariants(&r, &part.label);
        partial.push(r.stages[0].cumulative_pct);
        // After the whole program the thin parts hold no binder; the block still may.
        if part.walls[0].thickness_mm <= 1.77 {
            assert!(
                (r.mass_loss_total_pct - r.organic_pct).abs() < 1e-3,
                "{}",
                part.label
            );
        }
        let sh = sintering::predict(&m, &p, part, ShrinkageModel::Kinetic, Some(&r)).unwrap();
        for v in [sh.ld.total_pct, sh.pd.total_pct, sh.ld.sd_pct, sh.pd.sd_pct] {
            assert!(v.is_finite());
        }
        for pt in sh.curve.as_ref().unwrap() {
            assert!(pt.ld_pct.is_finite() && pt.pd_pct.is_finite());
        }
    }
    // Partial-debinding loss falls with wall thickness (SPEC §3: thinner walls lose more).
    let (thin, hollow, full, block) = (partial[2], partial[0], partial[1], partial[3]);
    assert!(
        thin > hollow && hollow > full && full > block,
        "{partial:?}"
    );
    // The 50 mm block is a defect risk, the 0.1 mm wall is not.
    let risk = |part: &PartGeometry| debind(&m, &p, part, false, &s).unwrap().defect.index;
    assert!(risk(&parts[3]) > 1.0 && risk(&parts[2]) < 1.0);
}

#[test]
fn ramps_of_1_and_50_c_per_min_are_stable_and_move_the_peaks() {
    let m = ThermalMaterial::study();
    let s = DebindSettings {
        sample_dt_s: 6.0,
        ..DebindSettings::default()
    };
    let part = PartGeometry::filament_piece();
    let slow = debind(&m, &ramp_program(1.0, 700.0), &part, false, &s).unwrap();
    let fast = debind(&m, &ramp_program(50.0, 700.0), &part, false, &s).unwrap();
    check_invariants(&slow, "1 °C/min");
    check_invariants(&fast, "50 °C/min");
    for r in [&slow, &fast] {
        assert!(
            (r.mass_loss_total_pct - r.organic_pct).abs() < 0.05,
            "{}",
            r.mass_loss_total_pct
        );
    }
    // Kissinger: a 50× faster ramp moves each DTG peak up by tens of °C.
    let top = |r: &DebindingResult| r.peak_rate_temp_c;
    assert!(
        top(&fast) > top(&slow) + 30.0,
        "{} vs {}",
        top(&fast),
        top(&slow)
    );
    assert!(fast.peak_rate_pct_per_min > 10.0 * slow.peak_rate_pct_per_min);
    assert!(fast.defect.index > slow.defect.index);
    // Both are stiff for an explicit method: the integrator takes far fewer steps than the
    // 0.1-s explicit limit of the 12-cell wall would need (see benches/thermal.rs).
    assert!(fast.stats.accepted < 20_000 && slow.stats.accepted < 20_000);
}

#[test]
fn a_program_below_the_decomposition_range_loses_almost_nothing() {
    let m = ThermalMaterial::study();
    // 120 °C for 10 h: the binder melts but does not decompose (SPEC: loss starts above
    // 170 °C at 5 °C/min; at 150 °C for 10 h the model already evaporates 2 % of the stearic
    // acid, 0.07 % of the part).
    let p = FurnaceProgram::from_toml_str(
        "name = \"warm\"\nroom_temp_c = 25.0\n[[stage]]\nname = \"warm\"\n[[stage.segment]]\nkind = \"ramp\"\nrate_c_per_min = 2.0\nto_c = 120.0\n[[stage.segment]]\nkind = \"dwell\"\ntime_min = 600.0\n",
        "warm",
    )
    .unwrap();
    for part in [
        PartGeometry::calibration_cuboid(false, CuboidPose::Upright),
        PartGeometry::from_infill_and_wall(1.0, Some(25.0)).unwrap(),
    ] {
        let r = debind(&m, &p, &part, false, &DebindSettings::default()).unwrap();
        check_invariants(&r, "120 °C");
        assert!(r.mass_loss_total_pct < 0.02, "{}", r.mass_loss_total_pct);
        assert_eq!(r.defect.level, "low");
        let sh = sintering::predict(&m, &p, &part, ShrinkageModel::Kinetic, Some(&r)).unwrap();
        // No sintering at 120 °C: only the debinding strain of what little left.
        assert!(sh.densification_progress.unwrap() < 1e-6);
        assert!(sh.ld.total_pct.abs() < 0.01 && sh.pd.total_pct.abs() < 0.01);
        // The table was not measured on this program: asking for it is an error naming the
        // program and the fix; the default (auto) runs the kinetic model and says the
        // sintering stage is not reached (SPEC §3: never applied or dropped silently).
        let e = sintering::predict(&m, &p, &part, ShrinkageModel::Empirical, None)
            .unwrap_err()
            .to_string();
        assert!(e.contains(&p.origin) && e.contains("kinetic"), "{e}");
        let a = sintering::predict(&m, &p, &part, ShrinkageModel::Auto, Some(&r)).unwrap();
        assert_eq!(a.model, ShrinkageModel::Kinetic);
        assert_eq!(a.calibration.regime, sintering::Regime::NotSintered);
        assert!(
            a.notes.iter().any(|n| n.contains("sintering not reached")),
            "{:?}",
            a.notes
        );
    }
}

/// Loose tolerances do not change the answer much and tight ones converge: the stiff
/// integration is accurate, not just stable.
#[test]
fn integration_tolerance_converges() {
    let m = ThermalMaterial::study();
    let p = FurnaceProgram::study();
    let part = PartGeometry::from_infill_and_wall(0.0, Some(0.1)).unwrap();
    let run = |rtol: f64| {
        let s = DebindSettings {
            tolerances: Tolerances {
                rtol,
                atol: rtol * 1e-4,
                h_max_s: f64::INFINITY,
            },
            ..DebindSettings::default()
        };
        debind(&m, &p, &part, false, &s).unwrap()
    };
    let (loose, default, tight) = (run(1e-2), run(1e-4), run(1e-7));
    let partial = |r: &DebindingResult| r.stages[0].cumulative_pct;
    assert!((partial(&default) - partial(&tight)).abs() < 0.005);
    assert!((partial(&loose) - partial(&tight)).abs() < 0.05);
    assert!(
        loose.stats.accepted < default.stats.accepted
            && default.stats.accepted < tight.stats.accepted
    );
}

#[test]
fn slower_programs_densify_more_in_the_kinetic_model() {
    let m = ThermalMaterial::study();
    let part = PartGeometry::calibration_cuboid(false, CuboidPose::Upright);
    let s = DebindSettings {
        sample_dt_s: 120.0,
        ..DebindSettings::default()
    };
    let shrink = |rate: f64| {
        let p = ramp_program(rate, 1600.0);
        let d = debind(&m, &p, &part, false, &s).unwrap();
        check_invariants(&d, "ramp to 1600");
        sintering::predict(&m, &p, &part, ShrinkageModel::Kinetic, Some(&d)).unwrap()
    };
    let (slow, fast) = (shrink(1.0), shrink(50.0));
    assert!(
        slow.ld.total_pct > fast.ld.total_pct + 0.5,
        "{} vs {}",
        slow.ld.total_pct,
        fast.ld.total_pct
    );
    assert!(slow.pd.total_pct > fast.pd.total_pct + 0.5);
    // Never beyond full density.
    assert!(slow.relative_density.unwrap() <= 1.0 + 1e-12);
}
