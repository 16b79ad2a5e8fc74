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
    started: Instant,
    last_line: Instant,
    bar: Option<ProgressBar>,
    quiet: bool,
}

impl Progress {
    pub fn new(mode: ProgressMode, label: &str, total: u64, already_done: u64) -> Self {
        let quiet = mode == ProgressMode::Quiet;
        let bar = (!quiet && std::io::stderr().is_terminal()).then(|| {
            let bar = ProgressBar::new(total);
            bar.set_style(
                ProgressStyle::with_template(
                    "{prefix:>6} [{bar:30}] {pos}/{len} {per_sec} ETA {eta} {msg}",
                )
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
            started: now,
            last_line: now,
            bar,
            quiet,
        }
    }

    /// Called after each batch with the running totals.
    pub fn update(&mut self, done: u64, rejected: u64) {
        if let Some(bar) = &self.bar {
            bar.set_position(done);
            bar.set_message(format!("rejected {rejected}"));
        } else if !self.quiet && (self.last_line.elapsed() >= LINE_INTERVAL || done == self.total) {
            self.last_line = Instant::now();
            let rate = done as f64 / self.started.elapsed().as_secs_f64().max(1e-9);
            let eta = if rate > 0.0 {
                (self.total - done) as f64 / rate
            } else {
                f64::INFINITY
            };
            eprintln!(
                "{}: {done}/{} samples, {rate:.1}/s, ETA {eta:.0} s, {rejected} draws rejected",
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
