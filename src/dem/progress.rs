//! A terminal progress bar for a DEM run (indicatif), shared by `aggfab pack`, `aggfab validate`
//! and the pipeline's pack stage: simulated time against the scene's estimated total.

use super::scene::Progress;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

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
                "{} t {:.3}/{:.2} s, {} bodies, {:.0} steps/s",
                p.phase, p.simulated_s, total, p.bodies, p.steps_per_s
            ));
        }
    }

    /// Removes the bar from the terminal.
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}
