//! Issue 13, "Local strains" and "Compensation that removes the distortion": each printed
//! region shrinks by the strains of its own structure (SPEC §3), the calibration cuboids still
//! reproduce SPEC's table, the study tetrahedron's height is carried by its hollow rising rods,
//! and the pre-distortion removes what a uniform scale leaves, for a tilted print direction too,
//! with a watertight output.

use aggfab::geometry::Vec3;
use aggfab::thermal::compensate::{CompensationMode, CompensationSettings, compensate_local};
use aggfab::thermal::distortion::LocalSettings;
use aggfab::thermal::from_slice::Printer;
use aggfab::thermal::sintering::{
    ModelChoice, ShrinkageModel, StructureStrains, predict_structures,
};
use aggfab::thermal::{
    CuboidPose, FurnaceProgram, ThermalMaterial, calibration_parts, predict_local, spec,
};

/// The two structures' strains on the study program (the table: no kinetics needed).
fn study_strains() -> StructureStrains {
    let m = ThermalMaterial::study();
    let p = FurnaceProgram::study();
    let c = ModelChoice::of(&m, &p, ShrinkageModel::Auto, "study").unwrap();
    assert_eq!(c.model, ShrinkageModel::Empirical);
    predict_structures(&m, &p, &c, None).unwrap().strains()
}

/// SPEC §3's 100 % infill totals: the product of the stage means, stage SDs in quadrature (no
/// measured total).
fn solid_totals() -> ((f64, f64), (f64, f64)) {
    let c = |a: (f64, f64), b: (f64, f64)| {
        (
            100.0 * (1.0 - (1.0 - a.0 / 100.0) * (1.0 - b.0 / 100.0)),
            a.1.hypot(b.1),
        )
    };
    (
        c(spec::PRESINTER_SOLID_LD_PCT, spec::SINTER_SOLID_LD_PCT),
        c(spec::PRESINTER_SOLID_PD_PCT, spec::SINTER_SOLID_PD_PCT),
    )
}

/// The four calibration cuboids, built, sliced with the study process and predicted with the
/// local model: their box shrinkage along PD and in the layer plane is SPEC's table within its
/// SD (hollow: 17.2 ± 0.5 LD, 19.5 ± 0.5 PD; solid: 15.97 ± 0.54 LD, 13.85 ± 1.36 PD).
#[test]
fn calibration_cuboids_reproduce_the_table_locally() {
    let strains = study_strains();
    let (solid_ld, solid_pd) = solid_totals();
    for full in [false, true] {
        for pose in [CuboidPose::Recumbent, CuboidPose::Upright] {
            let print = calibration_parts::cuboid_print(full, pose).unwrap();
            let mesh = calibration_parts::cuboid_mesh(pose);
            let run = predict_local(
                &strains,
                &print.regions,
                Vec3::z(),
                Some(&mesh),
                &[],
                &LocalSettings::default(),
            )
            .unwrap();
            let p = &run.prediction;
            let (ld, pd) = if full {
                (solid_ld, solid_pd)
            } else {
                (spec::TOTAL_HOLLOW_LD_PCT, spec::TOTAL_HOLLOW_PD_PCT)
            };
            assert!(
                (p.shrinkage_ld_pct - ld.0).abs() < ld.1,
                "{}: LD {} vs {ld:?}",
                print.part.label,
                p.shrinkage_ld_pct
            );
            assert!(
                (p.shrinkage_pd_pct - pd.0).abs() < pd.1,
                "{}: PD {} vs {pd:?}",
                print.part.label,
                p.shrinkage_pd_pct
            );
        }
    }
}

/// The printed tetrahedron (hollow rising rods, infilled base ring): its height is spanned by
/// the hollow rods, so it shrinks like contour-only material along PD and its PD − LD
/// anisotropy is near the hollow cuboids' 2.3 points (SPEC §3), not the ~1 point a global
/// infill mix gave (issue 13). A uniform scale cannot undo the region-to-region difference:
/// the residual distortion is positive.
#[test]
fn tetrahedron_height_is_carried_by_its_hollow_rods() {
    let strains = study_strains();
    let t = calibration_parts::build_study_tetrahedron(None).unwrap();
    let run = predict_local(
        &strains,
        &t.print.regions,
        Vec3::z(),
        Some(&t.mesh),
        &t.shape.capsules,
        &LocalSettings::default(),
    )
    .unwrap();
    let p = &run.prediction;
    let (hl, hp) = (spec::TOTAL_HOLLOW_LD_PCT.0, spec::TOTAL_HOLLOW_PD_PCT.0);
    assert!(
        p.shrinkage_pd_pct - p.shrinkage_ld_pct > 2.0,
        "PD {} LD {}",
        p.shrinkage_pd_pct,
        p.shrinkage_ld_pct
    );
    assert!(
        p.shrinkage_pd_pct > hl && p.shrinkage_pd_pct < hp,
        "{}",
        p.shrinkage_pd_pct
    );
    assert!(p.shrinkage_pd_sd_pct > 0.0 && p.shrinkage_ld_sd_pct > 0.0);
    // Six capsules: the three on the bed lie in the layer plane and shrink like LD; the three
    // rising ones (35° to PD) shrink more.
    assert_eq!(p.capsules.len(), 6);
    let flat: Vec<f64> = p
        .capsules
        .iter()
        .filter(|c| c.angle_to_pd_deg > 80.0)
        .map(|c| c.shrinkage_pct)
        .collect();
    let rising: Vec<f64> = p
        .capsules
        .iter()
        .filter(|c| c.angle_to_pd_deg < 60.0)
        .map(|c| c.shrinkage_pct)
        .collect();
    assert_eq!((flat.len(), rising.len()), (3, 3));
    let min_rising = rising.iter().cloned().fold(f64::INFINITY, f64::min);
    let max_flat = flat.iter().cloned().fold(0.0, f64::max);
    assert!(min_rising > max_flat + 1.0, "{flat:?} vs {rising:?}");
    let r = run.residual_distortion_mm.unwrap();
    assert!(r > 0.01 && r < 0.5, "{r}");
}

/// Pre-distortion on the tetrahedron printed along a tilted PD (fast numerics, 1.5 mm cells):
/// it converges below the tolerance, its residual is a fraction of the affine print's, every
/// vertex moved (no folded triangle) and the output stays watertight.
#[test]
fn predistortion_removes_the_affine_residual_with_a_tilted_pd() {
    let strains = study_strains();
    let t = calibration_parts::build_study_tetrahedron(None).unwrap();
    let pd = Vec3::new(0.0, 0.25, 1.0);
    let printer = Printer {
        settings: calibration_parts::study_settings(None).unwrap(),
        pd,
    };
    let local = LocalSettings {
        cell_mm: 1.5,
        ..LocalSettings::default()
    };
    let run = |mode| {
        compensate_local(
            &t.mesh,
            &t.shape.capsules,
            None,
            &printer,
            &strains,
            &local,
            &CompensationSettings {
                mode,
                ..CompensationSettings::default()
            },
        )
        .unwrap()
    };
    let pre = run(CompensationMode::Predistort).report;
    assert!(pre.watertight && pre.inverted_triangles == 0);
    let history = &pre.predistortion.as_ref().unwrap().residual_history_mm;
    assert!(pre.predistortion.as_ref().unwrap().converged, "{history:?}");
    assert!(pre.residual_distortion_mm <= 0.02, "{history:?}");
    assert!(
        pre.residual_distortion_mm < 0.5 * pre.residual_distortion_affine_mm,
        "{} vs affine {}",
        pre.residual_distortion_mm,
        pre.residual_distortion_affine_mm
    );
    // The box of the pre-distorted print sinters to the nominal one within 0.1 %.
    for k in 0..3 {
        let (s, n) = (
            pre.boxes.predicted_sintered_bbox_mm[k],
            pre.boxes.nominal_bbox_mm[k],
        );
        assert!((s / n - 1.0).abs() < 1e-3, "axis {k}: {s} vs {n}");
    }
}
