//! Progress on stderr: bars only when stderr is a terminal; log lines (every [`LOG_EVERY`])
//! for long jobs either way.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::time::Duration;

/// How often a long job logs its progress.
pub const LOG_EVERY: Duration = Duration::from_secs(10);

/// A bar of `len` steps labelled `what`; hidden when stderr is not a terminal.
pub fn bar(len: u64, what: &str) -> ProgressBar {
    styled(len, what, "{msg:>12} [{bar:40}] {pos}/{len} ({eta})")
}

/// A bar of training epochs: its length is the last epoch that early stopping allows so far
/// (set with [`EpochBound`]), so its ETA is an upper bound, not the maximum epochs' time.
pub fn epochs(max: u64, what: &str) -> ProgressBar {
    styled(
        max,
        what,
        "{msg:>12} [{bar:40}] epoch {pos} of at most {len} (at most {eta} left)",
    )
}

fn styled(len: u64, what: &str, template: &str) -> ProgressBar {
    let pb = ProgressBar::new(len);
    if std::io::stderr().is_terminal() {
        pb.set_draw_target(ProgressDrawTarget::stderr());
    } else {
        pb.set_draw_target(ProgressDrawTarget::hidden());
    }
    pb.set_style(
        ProgressStyle::with_template(template)
            .expect("static template")
            .progress_chars("=> "),
    );
    pb.set_message(what.to_string());
    pb
}

/// The last epoch a training can reach: the maximum, or `patience` epochs after the best
/// validation loss so far, whichever comes first (the trainer's early-stopping rule).
#[derive(Debug, Clone)]
pub struct EpochBound {
    max: usize,
    patience: usize,
    best: Option<(usize, f64)>,
}

impl EpochBound {
    pub fn new(max: usize, patience: usize) -> EpochBound {
        EpochBound {
            max,
            patience,
            best: None,
        }
    }

    /// The bound after `epoch` ended with `val_loss`.
    pub fn after(&mut self, epoch: usize, val_loss: f64) -> usize {
        if self.best.is_none_or(|(_, b)| val_loss < b) {
            self.best = Some((epoch, val_loss));
        }
        self.last()
    }

    /// The bound so far.
    pub fn last(&self) -> usize {
        self.best
            .map_or(self.max, |(e, _)| (e + self.patience).min(self.max))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bound_follows_the_best_epoch() {
        let mut b = EpochBound::new(300, 50);
        assert_eq!(b.last(), 300);
        assert_eq!(b.after(1, 1.0), 51);
        assert_eq!(b.after(2, 0.9), 52);
        assert_eq!(b.after(3, 0.95), 52, "no better: the bound stays");
        assert_eq!(
            b.after(29, 0.5),
            79,
            "the default run's SNN stopped at epoch 79"
        );
        let mut short = EpochBound::new(8, 50);
        assert_eq!(short.after(1, 1.0), 8);
    }
}
