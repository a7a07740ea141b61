//! One wall class integrated over a whole program: piece by piece (each with its own
//! temperature law), sampled at the output times, stopped once the wall holds no binder.

use super::super::material::DebindingParams;
use super::super::program::Timeline;
use super::super::stiff::{self, StepStats};
use super::DebindSettings;
use super::slab::{ClassSample, SlabModel, Surface};
use super::slab_system::Slab;
use crate::error::{Error, Result};

/// The run of one wall class.
#[derive(Clone, Debug)]
pub struct ClassRun {
    pub thickness_mm: f64,
    pub samples: Vec<ClassSample>,
    pub stats: StepStats,
}

/// Simulates one wall class over a program, sampled at `times` (sorted, within the program).
pub fn simulate_class(
    params: &DebindingParams,
    timeline: &Timeline,
    thickness_mm: f64,
    powder_bed: bool,
    settings: &DebindSettings,
    times: &[f64],
) -> Result<ClassRun> {
    let cells = settings.cells;
    let surface = Surface::for_params(params, powder_bed);
    let mut model = SlabModel::new(params, thickness_mm, surface, cells, timeline.pieces[0]);
    if powder_bed {
        model = model.with_wicking(params.powder_bed_wicking_mm2_per_min / 60.0);
    }
    let mut slab = Slab::new(model);
    let dim = slab.m.dim();
    let m = slab.m.rates.len();
    let mut y = vec![0.0; dim];
    y[..m * cells].iter_mut().for_each(|b| *b = 1.0);
    y[dim - 1] = 1.0;
    let mut samples: Vec<ClassSample> = Vec::with_capacity(times.len());
    let mut next = 0usize;
    let mut stats = StepStats::default();
    let mut h = f64::NAN;
    let mut ybuf = vec![0.0; dim];
    let mut depleted = false;
    for piece in &timeline.pieces {
        slab.m.piece = *piece;
        while next < times.len() && times[next] <= piece.t0_s + 1e-9 {
            samples.push(slab.m.sample(times[next], &y));
            next += 1;
        }
        if depleted {
            // Nothing left to move: the state is frozen, sample it on this piece's law.
            while next < times.len() && times[next] <= piece.t1_s + 1e-9 * piece.t1_s.max(1.0) {
                samples.push(slab.m.sample(times[next].min(piece.t1_s), &y));
                next += 1;
            }
            continue;
        }
        // The observer reads a copy of the fixed model while the integrator drives the slab.
        let model = slab.m.clone();
        // Linear dense output: a cubic Hermite through the end derivatives overshoots wildly on
        // components whose rate constant times the step is huge (the stiff ones).
        let mut observe = |t0: f64, y0: &[f64], _f0: &[f64], t1: f64, y1: &[f64], _f1: &[f64]| {
            while next < times.len() && times[next] <= t1 + 1e-9 * t1.max(1.0) {
                let ts = times[next].min(t1);
                let w = ((ts - t0) / (t1 - t0)).clamp(0.0, 1.0);
                for k in 0..dim {
                    ybuf[k] = y0[k] + w * (y1[k] - y0[k]);
                }
                samples.push(model.sample(ts, &ybuf));
                next += 1;
            }
        };
        stiff::integrate(
            &mut slab,
            piece.t0_s,
            piece.t1_s,
            &mut y,
            &mut h,
            &settings.tolerances,
            &mut stats,
            &mut observe,
        )
        .map_err(|f| {
            Error::numerical(
                format!("debinding of a {thickness_mm} mm wall"),
                format!("the stiff integrator failed: {f}"),
                "loosen the tolerance or use fewer cells; report the case if it persists",
            )
        })?;
        // Everything gone: the rest of the curve is flat, nothing more to integrate.
        // (Absolute values: round-off may leave tiny negative concentrations.)
        let left: f64 = y[..dim - 3].iter().map(|v| v.abs()).sum::<f64>() / cells as f64
            + slab.m.zone * y[dim - 1].abs();
        if left < 1e-12 {
            depleted = true;
        }
    }
    let end = timeline.duration_s();
    while next < times.len() {
        let ts = times[next].min(end);
        slab.m.piece = *timeline.piece_at(ts);
        samples.push(slab.m.sample(ts, &y));
        next += 1;
    }
    Ok(ClassRun {
        thickness_mm,
        samples,
        stats,
    })
}
