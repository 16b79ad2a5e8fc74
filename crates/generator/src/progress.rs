//! Progress reporting for long runs: a bar on a terminal, periodic plain lines otherwise (logs,
//! CI, Slurm), nothing with `--quiet`.

use std::io::IsTerminal;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressStyle};

/// How to report progress.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ProgressMode {
    /// A bar when stderr is a terminal, else a line every [`LINE_INTERVAL`].
    Auto,
    Quiet,
}

/// Plain progress lines are printed this often.
pub const LINE_INTERVAL: Duration = Duration::from_secs(10);

/// Reports the progress of one split.
pub struct Progress {
    label: String,
    total: u64,
    /// Samples a resumed run found finished: they count toward the position, never the rate.
    already_done: u64,
    started: Instant,
    last_line: Instant,
    bar: Option<ProgressBar>,
    quiet: bool,
}

impl Progress {
    pub fn new(mode: ProgressMode, label: &str, total: u64, already_done: u64) -> Self {
        let quiet = mode == ProgressMode::Quiet;
        // The bar shows our own rate and ETA in its message: indicatif's estimator would count
        // the resumed samples' jump in position as work done in the first second.
        let bar = (!quiet && std::io::stderr().is_terminal()).then(|| {
            let bar = ProgressBar::new(total);
            bar.set_style(
                ProgressStyle::with_template("{prefix:>6} [{bar:30}] {pos}/{len} {msg}")
                    .expect("static template is valid")
                    .progress_chars("=> "),
            );
            bar.set_prefix(label.to_string());
            bar.set_position(already_done);
            bar
        });
        let now = Instant::now();
        Self {
            label: label.to_string(),
            total,
            already_done,
            started: now,
            last_line: now,
            bar,
            quiet,
        }
    }

    /// Called after each batch with the running totals.
    pub fn update(&mut self, done: u64, rejected: u64) {
        let pace = Pace::of_this_run(
            done.saturating_sub(self.already_done),
            self.total.saturating_sub(done),
            self.started.elapsed(),
        );
        if let Some(bar) = &self.bar {
            bar.set_position(done);
            bar.set_message(format!("{pace}, rejected {rejected}"));
        } else if !self.quiet && (self.last_line.elapsed() >= LINE_INTERVAL || done == self.total) {
            self.last_line = Instant::now();
            eprintln!(
                "{}: {done}/{} samples, {pace}, {rejected} draws rejected",
                self.label, self.total
            );
        }
    }

    pub fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish();
        }
    }
}

/// This run's rate and the time it still needs.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Pace {
    per_second: f64,
    /// `None` until this run has made a sample.
    eta_seconds: Option<f64>,
}

impl Pace {
    /// Only the samples made since this run started count, so a resumed run's earlier samples
    /// neither inflate the rate nor shorten the ETA.
    fn of_this_run(made: u64, remaining: u64, elapsed: Duration) -> Self {
        let per_second = made as f64 / elapsed.as_secs_f64().max(1e-9);
        Self {
            per_second,
            eta_seconds: (made > 0).then(|| remaining as f64 / per_second),
        }
    }
}

impl std::fmt::Display for Pace {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.eta_seconds {
            Some(eta) => write!(f, "{:.1}/s, ETA {eta:.0} s", self.per_second),
            None => write!(f, "{:.1}/s, ETA unknown", self.per_second),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_resumed_run_counts_only_its_own_samples() {
        // 1,000 of 2,000 were done before; this run made 50 in 10 s: 5/s, 950 left => 190 s.
        let done = 1_050;
        let pace = Pace::of_this_run(done - 1_000, 2_000 - done, Duration::from_secs(10));
        assert_eq!(pace.per_second, 5.0);
        assert_eq!(pace.eta_seconds, Some(190.0));
        assert_eq!(pace.to_string(), "5.0/s, ETA 190 s");
    }

    #[test]
    fn before_its_first_sample_a_run_has_no_eta() {
        let pace = Pace::of_this_run(0, 300, Duration::from_secs(4));
        assert_eq!(pace.per_second, 0.0);
        assert_eq!(pace.eta_seconds, None);
        assert_eq!(pace.to_string(), "0.0/s, ETA unknown");
    }
}
