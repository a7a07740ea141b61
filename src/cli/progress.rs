//! The terminal side of long work: a progress bar for a DEM run (indicatif), shared by `aggfab
//! pack`, `aggfab validate` and the pipeline's pack stage (simulated time against the scene's
//! estimated total, with an ETA and the memory held), and the pipeline's stage lines. The
//! library only reports ([`aggfab::dem::scene::Progress`], [`aggfab::pipeline::Observer`]);
//! drawing is the CLI's.

use aggfab::dem::scene::Progress;
use aggfab::pipeline::{Observer, StageId};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::sync::Mutex;

/// A bar on stderr, or a hidden one when `show` is false (piped output, `--json`).
pub struct DemBar {
    bar: ProgressBar,
}

impl DemBar {
    pub fn new(show: bool) -> DemBar {
        let target = if show {
            ProgressDrawTarget::stderr()
        } else {
            ProgressDrawTarget::hidden()
        };
        let bar = ProgressBar::with_draw_target(Some(1000), target);
        if let Ok(style) =
            ProgressStyle::with_template("{spinner} {elapsed_precise} [{bar:30}] {msg} ETA {eta}")
        {
            bar.set_style(style.progress_chars("=> "));
        }
        DemBar { bar }
    }

    /// The callback a run reports to (position in ms of simulated time).
    pub fn callback(&self) -> impl FnMut(&Progress) + Send + use<> {
        let bar = self.bar.clone();
        move |p: &Progress| {
            let total = p.total_s.max(p.simulated_s).max(1e-9);
            bar.set_length((total * 1000.0) as u64);
            bar.set_position((p.simulated_s * 1000.0) as u64);
            bar.set_message(format!(
                "{} t {:.3}/{:.2} s, {} bodies, {:.0} steps/s, {:.0} MiB",
                p.phase,
                p.simulated_s,
                total,
                p.bodies,
                p.steps_per_s,
                p.memory_bytes as f64 / (1024.0 * 1024.0)
            ));
        }
    }

    /// Removes the bar from the terminal.
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

/// `aggfab run`'s terminal: one line per stage on stderr, and the DEM bar under the pack
/// stage while it runs.
pub struct StageLines {
    bar: Mutex<Option<DemBar>>,
}

impl StageLines {
    pub fn new() -> StageLines {
        StageLines {
            bar: Mutex::new(None),
        }
    }

    fn drop_bar(&self) {
        if let Ok(mut b) = self.bar.lock() {
            if let Some(bar) = b.take() {
                bar.finish();
            }
        }
    }
}

impl Observer for StageLines {
    fn stage_started(&self, stage: StageId) {
        eprint!("aggfab run: {:<10} ...", stage.name());
    }

    fn stage_finished(&self, _stage: StageId, reused: bool, wall_s: f64) {
        self.drop_bar();
        eprintln!(
            " {} ({wall_s:.1} s)",
            if reused { "reused" } else { "done" }
        );
    }

    fn stage_failed(&self, _stage: StageId) {
        self.drop_bar();
        eprintln!(" failed");
    }

    fn dem_progress(&self, p: &Progress) {
        if let Ok(mut b) = self.bar.lock() {
            let bar = b.get_or_insert_with(|| {
                // The packing is nearly all of a run's time: a bar under the stage line.
                eprintln!();
                DemBar::new(true)
            });
            let mut cb = bar.callback();
            cb(p);
        }
    }
}
