//! Issue 13, "Calibration range": the default shrinkage model covers any valid program. The
//! study program's sintering peak swept 1400–1650 °C (10 °C steps, 1 h dwell) and its dwell
//! 0.5–4 h (15 min steps, 1600 °C): the shrinkage of both calibration structures is monotone in
//! both, no step between neighbouring programs exceeds the calibration SD, and on the study
//! program it is SPEC §3's table (`aggfab::thermal::spec`) whichever model answers.

use aggfab::thermal::sintering::ShrinkageModel;
use aggfab::thermal::sintering::sweep::{
    STUDY_DWELL_MIN, STUDY_PEAK_C, SweepPoint, dwell_sweep, largest_step, peak_sweep, structures_in,
};
use aggfab::thermal::{FurnaceProgram, ThermalMaterial, spec};

fn check_monotone_and_continuous(points: &[SweepPoint], what: &str) {
    for w in points.windows(2) {
        let (a, b) = (w[0].totals(), w[1].totals());
        for k in 0..4 {
            // Monotone: more heat never shrinks less (1e-9: round-off).
            assert!(
                b[k] >= a[k] - 1e-9,
                "{what}: total {k} falls from {} to {} between {:?} and {:?}",
                a[k],
                b[k],
                (w[0].peak_c, w[0].dwell_min),
                (w[1].peak_c, w[1].dwell_min)
            );
            // Continuous: no step larger than the calibration SD of that structure and
            // direction (SPEC §3: 0.5 % for the hollow totals, more for the solid ones).
            let sd = w[0].sd_pct[k].min(w[1].sd_pct[k]);
            assert!(
                (b[k] - a[k]).abs() < sd,
                "{what}: total {k} steps {} → {} (SD {sd}) between {:?} and {:?}",
                a[k],
                b[k],
                (w[0].peak_c, w[0].dwell_min),
                (w[1].peak_c, w[1].dwell_min)
            );
        }
    }
}

#[test]
fn peak_and_dwell_sweeps_are_monotone_continuous_and_meet_the_table() {
    let m = ThermalMaterial::study();
    let base = FurnaceProgram::study();
    let peaks: Vec<f64> = (0..=25).map(|i| 1400.0 + 10.0 * i as f64).collect();
    let dwells: Vec<f64> = (0..=14).map(|i| 30.0 + 15.0 * i as f64).collect();
    let by_peak = peak_sweep(&m, &base, &peaks).unwrap();
    let by_dwell = dwell_sweep(&m, &base, &dwells).unwrap();
    check_monotone_and_continuous(&by_peak, "peak sweep");
    check_monotone_and_continuous(&by_dwell, "dwell sweep");

    // The study program is in both sweeps; there the table answers, and it is SPEC's.
    let hollow_ld = spec::TOTAL_HOLLOW_LD_PCT;
    let hollow_pd = spec::TOTAL_HOLLOW_PD_PCT;
    for sweep in [&by_peak, &by_dwell] {
        let study: Vec<&SweepPoint> = sweep
            .iter()
            .filter(|p| p.peak_c == STUDY_PEAK_C && p.dwell_min == STUDY_DWELL_MIN)
            .collect();
        assert_eq!(study.len(), 1);
        let s = study[0];
        assert_eq!(s.model, ShrinkageModel::Empirical);
        assert!(
            (s.hollow_ld_pct - hollow_ld.0).abs() < hollow_ld.1,
            "{}",
            s.hollow_ld_pct
        );
        assert!(
            (s.hollow_pd_pct - hollow_pd.0).abs() < hollow_pd.1,
            "{}",
            s.hollow_pd_pct
        );
        // Everywhere else the kinetic model answers: the table is not stretched.
        assert!(
            sweep
                .iter()
                .filter(|p| !std::ptr::eq(*p, s))
                .all(|p| p.model == ShrinkageModel::Kinetic)
        );
    }

    // The kinetic model on the study program is the table (its calibration) within 0.05 %
    // for all four totals: the switch of model at the calibrated program is seamless.
    let table = structures_in(&m, &base, ShrinkageModel::Empirical, 120.0).unwrap();
    let kinetic = structures_in(&m, &base, ShrinkageModel::Kinetic, 120.0).unwrap();
    for (t, k) in [
        (table.hollow.ld.total_pct, kinetic.hollow.ld.total_pct),
        (table.hollow.pd.total_pct, kinetic.hollow.pd.total_pct),
        (table.solid.ld.total_pct, kinetic.solid.ld.total_pct),
        (table.solid.pd.total_pct, kinetic.solid.pd.total_pct),
    ] {
        assert!((t - k).abs() < 0.05, "table {t} vs kinetic {k}");
    }

    // The sweeps move: 250 °C of peak changes the hollow LD total by several points, 3.5 h of
    // dwell by a fraction of one (a real model, not a constant).
    let span = |v: &[SweepPoint]| v.last().unwrap().hollow_ld_pct - v[0].hollow_ld_pct;
    assert!(span(&by_peak) > 2.0, "peak span {}", span(&by_peak));
    assert!(span(&by_dwell) > 0.1, "dwell span {}", span(&by_dwell));
    let (step, _) = largest_step(&by_peak);
    assert!(step > 0.0);
}

/// A program that never reaches sintering is named as such and its shrinkage is the
/// debinding strain alone (a few tenths of a percent at most), never the table's 17 %.
#[test]
fn a_program_below_the_sintering_onset_is_reported() {
    let m = ThermalMaterial::study();
    let p = FurnaceProgram::study()
        .with_sintering(1000.0, 60.0)
        .unwrap();
    let s = structures_in(&m, &p, ShrinkageModel::Auto, 120.0).unwrap();
    assert_eq!(s.choice.model, ShrinkageModel::Kinetic);
    assert!(
        !s.choice.calibration.sinters(),
        "{}",
        s.choice.calibration.summary
    );
    assert!(
        s.notes.iter().any(|n| n.contains("sintering not reached")),
        "{:?}",
        s.notes
    );
    assert!(s.hollow.ld.total_pct < 3.0, "{}", s.hollow.ld.total_pct);
}
