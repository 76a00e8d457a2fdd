//! Observers only a terminal needs: a progress bar and the Ctrl-C stop.

use std::ops::ControlFlow;
use std::sync::atomic::{AtomicBool, Ordering};

use slung_control::{Observer, StepRecord};

/// Moves a progress bar along the run's physics steps.
pub struct Progress(pub indicatif::ProgressBar);

impl Progress {
    /// A bar for a run of `steps` physics steps.
    pub fn new(steps: u64) -> Self {
        let bar = indicatif::ProgressBar::new(steps);
        bar.set_style(
            indicatif::ProgressStyle::with_template("{spinner} {bar:40} {percent:>3}% simulated, ETA {eta}")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        Self(bar)
    }
}

impl Observer for Progress {
    fn observe(&mut self, r: &StepRecord<'_>) -> ControlFlow<String> {
        // Every thousandth step: the bar's own cost stays invisible next to the physics.
        if r.step.is_multiple_of(1000) {
            self.0.set_position(r.step);
        }
        ControlFlow::Continue(())
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        self.0.finish_and_clear();
    }
}

/// Stops the run once `flag` is set (by the Ctrl-C handler).
pub struct Interrupt<'a>(pub &'a AtomicBool);

impl Observer for Interrupt<'_> {
    fn observe(&mut self, r: &StepRecord<'_>) -> ControlFlow<String> {
        if r.step.is_multiple_of(64) && self.0.load(Ordering::Relaxed) {
            ControlFlow::Break("interrupted".into())
        } else {
            ControlFlow::Continue(())
        }
    }
}
