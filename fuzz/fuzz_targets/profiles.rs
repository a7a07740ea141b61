//! Arbitrary text as every kind of profile: furnace program, material ([debinding],
//! [sintering], [strength]), printer/print settings, DEM scene. Errors are fine; panics are not,
//! and whatever a parser accepts must be usable by the next step without a panic or a
//! non-finite number (a program's timeline and its empirical shrinkage, a scene's time step).
#![no_main]

use aggfab::dem::scene::{BodySpec, time_step};
use aggfab::dem::{BodyTemplate, SceneConfig, SceneKind};
use aggfab::geometry::{Resolution, Shape, ShapeKind};
use aggfab::slicer::{Overrides, SliceSettings};
use aggfab::thermal::sintering::{self, Fidelity};
use aggfab::thermal::{CuboidPose, FurnaceProgram, PartGeometry, ThermalMaterial};
use libfuzzer_sys::fuzz_target;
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
    P.get_or_init(|| std::env::temp_dir().join(format!("aggfab-fuzz-{}.toml", std::process::id())))
}

fuzz_target!(|data: &[u8]| {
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
        if p.check_limit("fuzz", material.sintering.max_temp_c, "material").is_ok() {
            let part = PartGeometry::calibration_cuboid(false, CuboidPose::Upright);
            if let Ok(sh) = sintering::predict(&material, &p, &part, Fidelity::Empirical, None) {
                assert!(sh.ld.total_pct.is_finite() && sh.pd.total_pct.is_finite());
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
        if let Ok(cfg) = SceneConfig::parse(text, "fuzz", kind) {
            if let Ok(ts) = time_step(&cfg, sphere_spec()) {
                assert!(ts.dt_s.is_finite() && ts.dt_s > 0.0 && ts.dt_s <= ts.dt_stable_max_s);
            }
        }
    }
    if std::fs::write(scratch(), text).is_ok() {
        if let Ok(s) = SliceSettings::load(&[scratch().as_path()], &Overrides::default()) {
            assert!(s.layer_height_mm > 0.0 && s.layer_height_mm <= s.printer.nozzle_diameter_mm);
            assert!(s.infill_spacing_mm(s.layer_height_mm) > 0.0);
        }
    }
});
