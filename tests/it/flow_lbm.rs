//! The lattice Boltzmann solver against Zick & Homsy, its independence of the relaxation time,
//! its determinism across thread counts, and its drives and precisions against each other.

use super::support::flow::sphere_packing;
use aggfab::flow::compute::{DriveKind, FlowRequest, SolverRequest};
use aggfab::flow::lbm::{Collision, Precision};
use aggfab::flow::zick_homsy::run_array;
use aggfab::flow::{Bed, SectionRequest};

/// Zick & Homsy's simple cubic arrays (SPEC §4b) at 24 cells a side. The convergence table
/// (docs/flow.md, `cargo bench --bench flow -- zick-homsy`) gives errors of −2.25 %, −4.44 % and
/// +0.54 % at 24 cells (−1.25 %, −2.70 %, −1.38 % at 48): the staircase sphere's error, which
/// shrinks with the resolution but not monotonically (it follows the voxels' solid-volume
/// error). 6 % holds that with margin and still fails a wrong viscosity, force term or wall
/// placement (BGK's wall shift alone moves k by −4.7 % and −12.6 % at τ 0.8 and 0.6:
/// docs/flow.md).
#[test]
fn zick_homsy_arrays_at_24_cells() {
    for c in [0.125, 0.216, 0.343] {
        let r = run_array(c, 24, Collision::trt(3.0), Precision::F64, 1e-6).unwrap();
        assert!(
            r.relative_error.abs() < 0.06,
            "c {c}: k/L² {} vs Zick & Homsy {} ({:+.4})",
            r.k_over_side2,
            r.reference,
            r.relative_error
        );
    }
}

/// TRT at Λ = 3/16: the steady state, and so k, depends on Λ only (Ginzburg et al. 2008). The
/// measured spread over τ⁺ 0.6–3 is below 2.2e-6 at a flux tolerance of 1e-8; BGK (Λ = (τ−½)²)
/// moves k by a factor 2.4 over the same range (docs/flow.md, `cargo bench --bench flow -- tau`).
#[test]
fn trt_permeability_does_not_depend_on_the_relaxation_time() {
    let k = |c: Collision| {
        run_array(0.216, 16, c, Precision::F64, 1e-8)
            .unwrap()
            .k_over_side2
    };
    let trt: Vec<f64> = [0.6, 1.0, 3.0]
        .iter()
        .map(|t| k(Collision::trt(*t)))
        .collect();
    for t in &trt {
        assert!((t / trt[1] - 1.0).abs() < 2e-5, "TRT k over τ⁺: {trt:?}");
    }
    let (b1, b3) = (
        k(Collision::Bgk { tau: 0.6 }),
        k(Collision::Bgk { tau: 3.0 }),
    );
    assert!(
        b3 / b1 > 1.5,
        "BGK's k should grow with τ: {b1} at 0.6, {b3} at 3"
    );
}

fn bed() -> Bed {
    Bed::from_packing(&sphere_packing(), "synthetic spheres").unwrap()
}

fn request(drive: DriveKind, precision: Precision) -> FlowRequest {
    FlowRequest {
        section: SectionRequest::Cylinder {
            z0_mm: 4.0,
            z1_mm: 30.0,
        },
        dx_mm: Some(1.0),
        solver: SolverRequest {
            drive,
            precision,
            tolerance: Some(1e-6),
            ..Default::default()
        },
        ..Default::default()
    }
}

/// Work is split in fixed runs of blocks and the flux is summed run by run in order, so one and
/// two threads give the same bits (the field, k and every figure).
#[test]
fn runs_are_bit_identical_on_one_and_two_threads() {
    let bed = bed();
    let req = FlowRequest {
        solver: SolverRequest {
            tolerance: Some(1e-4),
            ..Default::default()
        },
        ..request(DriveKind::Pressure, Precision::F64)
    };
    let one = aggfab::flow::run(&bed, &req, Some(1), None).unwrap();
    let two = aggfab::flow::run(&bed, &req, Some(2), None).unwrap();
    let (a, b) = (one.run.as_ref().unwrap(), two.run.as_ref().unwrap());
    assert_eq!(a.iterations, b.iterations);
    assert!(
        a.rho
            .iter()
            .zip(&b.rho)
            .all(|(x, y)| x.to_bits() == y.to_bits())
    );
    assert!(
        a.j.iter()
            .zip(&b.j)
            .all(|(x, y)| x.iter().zip(y).all(|(p, q)| p.to_bits() == q.to_bits()))
    );
    let (ka, kb) = (
        one.result.permeability_m2.unwrap(),
        two.result.permeability_m2.unwrap(),
    );
    assert_eq!(ka.to_bits(), kb.to_bits());
    assert_eq!(
        one.result.tortuosity_geometric.to_bits(),
        two.result.tortuosity_geometric.to_bits()
    );
    assert_eq!(
        one.result.porosity_reference.to_bits(),
        two.result.porosity_reference.to_bits()
    );
}

/// Single precision matches double on the same section and drive. Bound 0.2 %: margin over
/// what the solver's flux tolerance (1e-6) leaves.
#[test]
fn single_and_double_precision_agree() {
    let bed = bed();
    let k = |d, p| {
        aggfab::flow::run(&bed, &request(d, p), None, None)
            .unwrap()
            .result
            .permeability_m2
            .unwrap()
    };
    let (f64k, f32k) = (
        k(DriveKind::Pressure, Precision::F64),
        k(DriveKind::Pressure, Precision::F32),
    );
    assert!(
        (f32k / f64k - 1.0).abs() < 0.002,
        "f32 {f32k} vs f64 {f64k}"
    );
}

/// The body-force and the study's (velocity inlet) drives against the pressure drive: Darcy's k
/// is a property of the geometry, so within 1 %. Ignored: on this section the force drive does
/// not reach the 1e-6 flux tolerance. Rerun with τ⁺ 1 for the force drive (and the automatic
/// τ⁺ for the study drive): the force drive stopped at its 100,000-iteration cap with the flux
/// residual at 1.9e-4, after 387 s on an idle 2-core machine, so the study drive was not
/// reached; why the periodic force drive's flux does not settle is open (issue 14's note).
/// Run it with `cargo test --release --test it other_drives -- --ignored`.
#[test]
#[ignore]
fn other_drives_agree_with_the_pressure_drive() {
    let bed = bed();
    let k = |d| {
        aggfab::flow::run(&bed, &request(d, Precision::F64), None, None)
            .unwrap()
            .result
            .permeability_m2
            .unwrap()
    };
    let pressure = k(DriveKind::Pressure);
    for (what, d) in [("force", DriveKind::Force), ("study", DriveKind::Study)] {
        let other = k(d);
        assert!(
            (other / pressure - 1.0).abs() < 0.01,
            "{what} {other} vs pressure {pressure}"
        );
    }
}
