//! A libFuzzer-free fuzzing harness: replays each target's seeds (`fuzz/seeds/TARGET/`) and corpus
//! (`fuzz/corpus/TARGET/`), then mutates those inputs
//! with a seeded RNG for a bounded time. It needs neither nightly Rust nor a C++ toolchain, so it
//! runs wherever the workspace builds; `cargo fuzz` (coverage-guided) is the stronger tool where
//! it is available, and `scripts/fuzz.sh` prefers it.
//!
//!     fuzz-replay [--seconds S] [--seed N] [TARGET...]
//!
//! A panic is caught, its input saved as `fuzz/artifacts/TARGET/crash-<fnv64>` and reported; the
//! exit code is 1 if any target failed. An abort (stack overflow, failed allocation) cannot be
//! caught: the input being run is always in `SCRATCH/current-TARGET` (the harness prints the
//! path; SCRATCH is `/dev/shm/pdhuman-fuzz-PID` where that exists), so it is kept.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};

use pdhuman_fuzz::{TARGETS, scratch_root};

/// Inputs grow by insertion; beyond this they are cut back so executions stay fast.
const MAX_INPUT: usize = 1 << 16;

fn main() -> ExitCode {
    let mut seconds = 10.0f64;
    let mut seed = 1u64;
    let mut chosen = Vec::new();
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        let number = |value: Option<String>| value.and_then(|v| v.parse::<f64>().ok());
        match arg.as_str() {
            "--seconds" => match number(args.next()) {
                Some(s) if s >= 0.0 => seconds = s,
                _ => return usage("--seconds needs a number >= 0"),
            },
            "--seed" => match args.next().and_then(|v| v.parse().ok()) {
                Some(s) => seed = s,
                None => return usage("--seed needs a whole number"),
            },
            name if TARGETS.iter().any(|(t, _)| *t == name) => chosen.push(name.to_string()),
            other => return usage(&format!("unknown target or option {other:?}")),
        }
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    // Panics are expected and reported per input; the default hook would print each backtrace.
    std::panic::set_hook(Box::new(|_| {}));
    let scratch = scratch_root();
    std::fs::create_dir_all(&scratch).expect("the scratch directory is writable");
    println!("inputs being run are kept in {}/current-TARGET until the target finishes", scratch.display());
    let mut failed = false;
    for (name, target) in TARGETS.iter().filter(|(t, _)| chosen.is_empty() || chosen.iter().any(|c| c == t)) {
        // The committed seeds, then whatever earlier runs (cargo fuzz included) added to corpus/.
        let mut corpus = read_corpus(&root.join("seeds").join(name));
        corpus.extend(read_corpus(&root.join("corpus").join(name)));
        let artifacts = root.join("artifacts").join(name);
        std::fs::create_dir_all(&artifacts).expect("fuzz/artifacts is writable");
        let current = scratch.join(format!("current-{name}"));
        let mut fuzzer = Fuzzer { target: *target, artifacts, current, crashes: 0, executions: 0 };
        for input in &corpus {
            fuzzer.run(input);
        }
        let mut rng = Rng::new(seed ^ fnv64(name.as_bytes()));
        let deadline = Instant::now() + Duration::from_secs_f64(seconds);
        let pool: Vec<Vec<u8>> = if corpus.is_empty() { vec![Vec::new()] } else { corpus };
        while Instant::now() < deadline {
            let mut input = pool[rng.below(pool.len())].clone();
            for _ in 0..1 + rng.below(8) {
                mutate(&mut input, &pool, &mut rng);
            }
            fuzzer.run(&input);
        }
        let _ = std::fs::remove_file(&fuzzer.current);
        println!(
            "{name}: {} corpus inputs, {} executions in {seconds} s, {} crashes",
            pool.len(),
            fuzzer.executions,
            fuzzer.crashes
        );
        failed |= fuzzer.crashes > 0;
    }
    let _ = std::fs::remove_dir_all(&scratch);
    if failed { ExitCode::FAILURE } else { ExitCode::SUCCESS }
}

fn usage(problem: &str) -> ExitCode {
    let names: Vec<&str> = TARGETS.iter().map(|(t, _)| *t).collect();
    eprintln!("fuzz-replay: {problem}\nusage: fuzz-replay [--seconds S] [--seed N] [{}]", names.join("|"));
    ExitCode::from(2)
}

struct Fuzzer {
    target: fn(&[u8]),
    artifacts: PathBuf,
    /// The input being run, on disk in case the target aborts the process.
    current: PathBuf,
    crashes: usize,
    executions: u64,
}

impl Fuzzer {
    fn run(&mut self, input: &[u8]) {
        self.executions += 1;
        std::fs::write(&self.current, input).expect("the scratch directory is writable");
        let target = self.target;
        if let Err(payload) = catch_unwind(AssertUnwindSafe(|| target(input))) {
            let message = payload
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| payload.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default();
            let path = self.artifacts.join(format!("crash-{:016x}", fnv64(input)));
            std::fs::write(&path, input).expect("fuzz/artifacts is writable");
            if self.crashes < 5 {
                println!("  panic ({} bytes, saved as {}): {message}", input.len(), path.display());
            }
            self.crashes += 1;
        }
    }
}

fn read_corpus(dir: &Path) -> Vec<Vec<u8>> {
    let Ok(entries) = std::fs::read_dir(dir) else { return Vec::new() };
    let mut paths: Vec<PathBuf> = entries.filter_map(|e| e.ok().map(|e| e.path())).filter(|p| p.is_file()).collect();
    paths.sort();
    paths.iter().filter_map(|p| std::fs::read(p).ok()).collect()
}

/// Values that sit on the edges of sizes and counts: zero, one, sign bits, all ones and a
/// claim of 10^12 elements.
const INTERESTING: [u64; 9] = [0, 1, 0x7f, 0x80, 0xff, 0x7fff_ffff, 0xffff_ffff, 1_000_000_000_000, u64::MAX];

fn mutate(input: &mut Vec<u8>, pool: &[Vec<u8>], rng: &mut Rng) {
    let len = input.len();
    match rng.below(9) {
        0 if len > 0 => {
            let i = rng.below(len);
            input[i] ^= 1 << rng.below(8);
        }
        1 if len > 0 => {
            let i = rng.below(len);
            input[i] = rng.next() as u8;
        }
        2 if len > 0 => {
            // An interesting integer, little-endian, of 1, 2, 4 or 8 bytes.
            let width = [1, 2, 4, 8][rng.below(4)].min(len);
            let at = rng.below(len - width + 1);
            let value = INTERESTING[rng.below(INTERESTING.len())].to_le_bytes();
            input[at..at + width].copy_from_slice(&value[..width]);
        }
        3 if len > 0 => {
            let start = rng.below(len);
            let end = (start + 1 + rng.below(16)).min(len);
            input.drain(start..end);
        }
        4 if len > 0 => {
            // Duplicate a chunk (repeats headers, nests brackets).
            let start = rng.below(len);
            let end = (start + 1 + rng.below(64)).min(len);
            let chunk = input[start..end].to_vec();
            let at = rng.below(len + 1);
            input.splice(at..at, chunk);
        }
        5 => {
            let at = rng.below(len + 1);
            let bytes: Vec<u8> = (0..1 + rng.below(8)).map(|_| rng.next() as u8).collect();
            input.splice(at..at, bytes);
        }
        6 if len > 0 => input.truncate(rng.below(len)),
        7 => {
            // Splice the tail of another corpus entry onto a prefix of this one.
            let other = &pool[rng.below(pool.len())];
            if !other.is_empty() {
                let keep = rng.below(len + 1);
                let from = rng.below(other.len());
                input.truncate(keep);
                input.extend_from_slice(&other[from..]);
            }
        }
        _ if len > 0 => {
            // An ASCII digit run: numbers in text formats (BVH, TOML, npy headers).
            let i = rng.below(len);
            let digits: Vec<u8> = (0..1 + rng.below(12)).map(|_| b'0' + rng.below(10) as u8).collect();
            input.splice(i..(i + 1).min(len), digits);
        }
        _ => input.push(rng.next() as u8),
    }
    input.truncate(MAX_INPUT);
}

/// xorshift64*: tiny, seeded, and the same stream on every machine.
struct Rng(u64);

impl Rng {
    fn new(seed: u64) -> Self {
        Self(seed | 1)
    }

    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }

    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

/// FNV-1a, to name crash files by their content.
fn fnv64(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| (h ^ u64::from(b)).wrapping_mul(0x100_0000_01b3))
}
