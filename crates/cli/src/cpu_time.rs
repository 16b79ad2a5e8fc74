//! CPU time of this process, of the calling thread and of lavapipe's raster threads within it,
//! from /proc (Linux), for `pdhuman bench`. Wall-time figures count waiting for a core as work, so
//! on a shared or busy machine they swing with the load; CPU time says what each part of the run
//! cost.

use std::time::Duration;

/// CPU time (user + system) used so far.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CpuTimes {
    /// By every thread of the process, exited threads included.
    pub process: Duration,
    /// By Mesa llvmpipe's raster threads (`llvmpipe-N`), which shade lavapipe's fragments; none
    /// on a GPU.
    pub raster: Duration,
    /// How many raster threads there are.
    pub raster_threads: usize,
    /// By the thread that asks: in `bench`, the generator's render thread, whose work is serial
    /// and so bounds the rate however many cores (or however fast a GPU) the rest has.
    pub calling_thread: Duration,
}

impl CpuTimes {
    /// The times now, or `None` where /proc cannot be read (off Linux).
    pub fn now() -> Option<Self> {
        let process = ticks(&std::fs::read_to_string("/proc/self/stat").ok()?)?;
        let calling_thread = ticks(&std::fs::read_to_string("/proc/thread-self/stat").ok()?)?;
        let (mut raster, mut raster_threads) = (0, 0);
        for task in std::fs::read_dir("/proc/self/task").ok()?.flatten() {
            let comm = std::fs::read_to_string(task.path().join("comm")).unwrap_or_default();
            if comm.starts_with("llvmpipe-") {
                // A thread may exit between the listing and the read: it then counts as none.
                let stat = std::fs::read_to_string(task.path().join("stat")).unwrap_or_default();
                raster += ticks(&stat).unwrap_or(0);
                raster_threads += 1;
            }
        }
        let tick = clock_tick()?;
        Some(CpuTimes {
            process: tick * process as u32,
            raster: tick * raster as u32,
            raster_threads,
            calling_thread: tick * calling_thread as u32,
        })
    }

    /// The CPU time used between `earlier` and `self`.
    pub fn since(self, earlier: CpuTimes) -> CpuTimes {
        CpuTimes {
            process: self.process.saturating_sub(earlier.process),
            raster: self.raster.saturating_sub(earlier.raster),
            raster_threads: self.raster_threads,
            calling_thread: self.calling_thread.saturating_sub(earlier.calling_thread),
        }
    }
}

/// utime + stime, in clock ticks, of a `/proc/.../stat` line (proc(5): fields 14 and 15; the
/// command name, field 2, is in parentheses and may itself hold spaces and parentheses).
fn ticks(stat: &str) -> Option<u64> {
    let after_name = &stat[stat.rfind(')')? + 1..];
    let fields: Vec<&str> = after_name.split_whitespace().collect();
    // after_name starts at field 3 (state): fields 14 and 15 are at 11 and 12.
    let utime: u64 = fields.get(11)?.parse().ok()?;
    let stime: u64 = fields.get(12)?.parse().ok()?;
    Some(utime + stime)
}

/// The length of the clock tick that /proc counts CPU time in.
fn clock_tick() -> Option<Duration> {
    // SAFETY: sysconf only reads a system constant.
    let per_second = unsafe { libc::sysconf(libc::_SC_CLK_TCK) };
    (per_second > 0).then(|| Duration::from_secs(1) / per_second as u32)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_fields_14_and_15_even_with_parentheses_in_the_name() {
        // proc(5) order from field 3: state ppid pgrp session tty tpgid flags minflt cminflt
        // majflt cmajflt utime stime ...
        let stat = "4242 (odd) name)) S 1 2 3 4 5 6 7 8 9 10 1234 56 0 0 20 0 1";
        assert_eq!(ticks(stat), Some(1290));
        assert_eq!(ticks("4242 (short) S 1 2"), None);
    }

    fn spin(time: Duration) {
        let started = std::time::Instant::now();
        let mut x = 0u64;
        while started.elapsed() < time {
            x = std::hint::black_box(x.wrapping_mul(6364136223846793005).wrapping_add(1));
        }
    }

    #[test]
    fn spinning_shows_as_process_and_calling_thread_cpu_time() {
        let Some(before) = CpuTimes::now() else {
            return; // no /proc here
        };
        spin(Duration::from_millis(300));
        let used = CpuTimes::now().unwrap().since(before);
        // At least most of the 300 ms spun (less only if the machine took the core away).
        assert!(used.process >= Duration::from_millis(100), "{used:?}");
        assert!(
            used.calling_thread >= Duration::from_millis(100),
            "{used:?}"
        );
    }

    #[test]
    fn another_threads_spinning_is_not_the_calling_threads() {
        let Some(before) = CpuTimes::now() else {
            return; // no /proc here
        };
        std::thread::spawn(|| spin(Duration::from_millis(300)))
            .join()
            .unwrap();
        let used = CpuTimes::now().unwrap().since(before);
        assert!(used.process >= Duration::from_millis(100), "{used:?}");
        // Joining sleeps: the calling thread itself used at most a few ticks.
        assert!(used.calling_thread <= Duration::from_millis(50), "{used:?}");
    }
}
