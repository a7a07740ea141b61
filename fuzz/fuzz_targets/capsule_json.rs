//! Arbitrary bytes as a custom capsule file (`aggfab shape custom --capsules FILE`): the
//! parser and the shape checks must never panic, and an accepted shape must mesh (or be
//! refused) and measure to finite numbers at the coarse resolution.
#![no_main]

use aggfab::geometry::{self, CustomShapeFile, Resolution, ShapeKind, ShapeRequest};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(file) = serde_json::from_slice::<CustomShapeFile>(data) else {
        return;
    };
    if file.capsules.len() > 8 {
        return; // the cost grows with the count; 8 already covers every pairing case
    }
    let Ok((shape, metrics, mesh)) = geometry::make_shape(
        ShapeKind::Custom,
        &ShapeRequest::default(),
        Some(file),
        Resolution::Coarse,
    ) else {
        return;
    };
    assert!(!shape.capsules.is_empty());
    for v in [metrics.volume_mm3, metrics.surface_mm2, metrics.sphericity] {
        assert!(v.is_finite() && v > 0.0, "{metrics:?}");
    }
    assert!(mesh.topology().is_closed_manifold(), "mesh not closed");
});
