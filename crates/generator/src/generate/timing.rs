//! Time spent in each stage of one run, for `pdhuman bench`.

use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

/// Time spent in each stage by one generator run. Draw, encode and write are summed over the
/// threads that did them (stages overlap, so the sum exceeds the wall time); render is the main
/// thread's time submitting frames and collecting their images, labels and writer wait its time
/// on the image tests and blocked on the writer thread, commit the writer thread's time on fsync
/// and rename.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StageTimes {
    /// Sampling, the forward pass (skinning) and the pre-render tests, including redraws.
    pub draw: Duration,
    /// Frame preparation, rendering and readback.
    pub render: Duration,
    /// The distortion image, tau and bounding box of each rendered frame (main thread).
    pub labels: Duration,
    /// The main thread blocked on the writer thread's previous batch.
    pub writer_wait: Duration,
    /// PNG and EXR encoding.
    pub encode: Duration,
    /// Hashing and writing under the temporary names.
    pub write: Duration,
    /// fsync and rename of the staged files (writer thread).
    pub commit: Duration,
}

/// The stages a run times.
#[derive(Debug, Clone, Copy)]
pub(super) enum Stage {
    Draw,
    Render,
    Labels,
    WriterWait,
    Encode,
    Write,
    Commit,
}

/// Nanosecond counters per stage of one run, added to from every thread of the run.
#[derive(Debug, Default)]
pub(super) struct StageClock {
    nanos: [AtomicU64; 7],
}

impl StageClock {
    /// Adds the time since `since` to `stage`.
    pub(super) fn add(&self, stage: Stage, since: Instant) {
        self.nanos[stage as usize].fetch_add(since.elapsed().as_nanos() as u64, Ordering::Relaxed);
    }

    /// The totals so far.
    pub(super) fn read(&self) -> StageTimes {
        let get =
            |stage: Stage| Duration::from_nanos(self.nanos[stage as usize].load(Ordering::Relaxed));
        StageTimes {
            draw: get(Stage::Draw),
            render: get(Stage::Render),
            labels: get(Stage::Labels),
            writer_wait: get(Stage::WriterWait),
            encode: get(Stage::Encode),
            write: get(Stage::Write),
            commit: get(Stage::Commit),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stage_counters_accumulate_elapsed_time() {
        let clock = StageClock::default();
        let since = Instant::now() - Duration::from_millis(20);
        clock.add(Stage::Encode, since);
        clock.add(Stage::Encode, since);
        let reading = clock.read();
        assert!(reading.encode >= Duration::from_millis(40), "{reading:?}");
        assert_eq!(
            (reading.draw, reading.render, reading.write),
            (Duration::ZERO, Duration::ZERO, Duration::ZERO)
        );
    }
}
