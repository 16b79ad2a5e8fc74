//! `pdhuman`: regenerates PDHuman, the perspective-distorted human dataset of Zolly (ICCV 2023).
//!
//! The binary only parses arguments, resolves inputs and reports errors; every command's work
//! lives in the library crates.

mod assets_cmd;
mod bench_cmd;
mod bench_quality;
mod body_cmd;
mod check_cmd;
mod cpu_time;
mod dataset_cmd;
mod dollyzoom_cmd;
mod export_cmd;
mod generate_cmd;
mod inputs;
mod preview_cmd;
mod split_arg;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand};

/// Regenerates PDHuman: SMPL-format bodies seen through wide-angle lenses at close range, with
/// RGB, IUV, depth and distortion (T_z / depth) images and person masks, keypoints, SMPL
/// parameters, cameras, tau-split protocols and HumanData annotations that Zolly's loader reads.
///
/// Start with:  pdhuman generate --recipe manifests/ci-tiny.toml --out out/ci-tiny
///
/// Logs: RUST_LOG=warn (or e.g. wgpu_hal=info,naga=warn) prints wgpu's and naga's messages on
/// stderr; add WGPU_DEBUG=1 for the Vulkan driver's own.
#[derive(Parser, Debug)]
#[command(name = "pdhuman", version, about, long_about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Generate a dataset from a recipe (see manifests/ for the full PDHuman and a tiny CI recipe).
    Generate(generate_cmd::GenerateArgs),
    /// Measure end-to-end and per-stage generator throughput, renderer frame rates and peak memory.
    Bench(bench_cmd::BenchArgs),
    /// Join the shard directories of `generate --shard K/N` into one dataset.
    Merge(dataset_cmd::MergeArgs),
    /// Print the paper's statistics table (per protocol: samples, tau, mean f, FoV, T_z).
    Stats(dataset_cmd::StatsArgs),
    /// Prove every label of a dataset right with an independent CPU reference.
    Check(check_cmd::CheckArgs),
    /// Reproduce the paper's dolly-zoom table (mean tau and weak-perspective error against T_z)
    /// over a pose set, or on one standing body.
    Dollyzoom(dollyzoom_cmd::DollyzoomArgs),
    /// Build, inspect or locate body models.
    #[command(subcommand)]
    Body(body_cmd::BodyCommand),
    /// Draw a contact sheet: per sample RGB with joints and box, IUV, distortion, depth, mask.
    Preview(preview_cmd::PreviewArgs),
    /// Export a dataset as WebDataset shards, COCO keypoints or a sample's glTF scene.
    #[command(subcommand)]
    Export(export_cmd::ExportCommand),
    /// Install or list the asset sets in the cache (PolyHaven's CC0 HDRIs, DeepMimic's clips).
    #[command(subcommand)]
    Assets(assets_cmd::AssetsCommand),
}

/// Where the open body and the anny wheel are cached.
#[derive(Args, Debug, Clone)]
struct CacheArgs {
    /// Cache directory for the open body and the anny wheel
    /// [default: $PDHUMAN_CACHE_DIR, else $XDG_CACHE_HOME/pdhuman, else ~/.cache/pdhuman].
    #[arg(long, value_name = "DIR")]
    cache_dir: Option<PathBuf>,
    /// The anny 0.6.2 wheel to build the open body from [default: $PDHUMAN_ANNY_WHEEL, else the
    /// cache, else `pip download anny==0.6.2 --no-deps` into the cache].
    #[arg(long, value_name = "FILE")]
    wheel: Option<PathBuf>,
}

impl CacheArgs {
    fn dir(&self) -> PathBuf {
        cache_dir(self.cache_dir.as_ref())
    }
}

/// `--cache-dir` when given, else the default cache directory.
fn cache_dir(explicit: Option<&PathBuf>) -> PathBuf {
    explicit
        .cloned()
        .unwrap_or_else(pdhuman_openbody::default_cache_dir)
}

fn main() -> ExitCode {
    quiet_mesa_warnings();
    ignore_file_size_signal();
    keep_freed_memory_for_reuse();
    let cli = Cli::parse();
    install_logger(matches!(&cli.command, Command::Generate(args) if args.quiet));
    let result = match cli.command {
        Command::Generate(args) => generate_cmd::run(&args),
        Command::Bench(args) => bench_cmd::run(&args),
        Command::Merge(args) => dataset_cmd::run_merge(&args),
        Command::Stats(args) => dataset_cmd::run_stats(&args),
        Command::Check(args) => check_cmd::run_check(&args),
        Command::Dollyzoom(args) => dollyzoom_cmd::run(&args),
        Command::Body(command) => body_cmd::run(&command),
        Command::Preview(args) => preview_cmd::run(&args),
        Command::Export(command) => export_cmd::run(&command),
        Command::Assets(command) => assets_cmd::run(&command),
    };
    match result {
        Ok(code) => code,
        Err(err) => {
            eprintln!("error: {err}");
            for cause in err.chain().skip(1) {
                eprintln!("  caused by: {cause}");
            }
            ExitCode::from(2)
        }
    }
}

/// wgpu, naga and the Vulkan driver report through the `log` crate, which drops every message
/// until a logger is installed. `RUST_LOG` (e.g. `warn`, `wgpu_hal=info,naga=warn`) chooses what
/// reaches stderr; unset, nothing is logged, and `generate --quiet` stays silent either way.
/// The Vulkan driver's own messages need wgpu's debug messenger too: `WGPU_DEBUG=1`.
fn install_logger(quiet: bool) {
    if !quiet {
        env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("off")).init();
    }
}

/// A write past the file-size limit (`ulimit -f`) raises SIGXFSZ, whose default action kills the
/// process without a word. Ignored, the write fails with EFBIG instead, so the run stops with an
/// error naming the file, as on a full disk, and `--resume` continues it.
fn ignore_file_size_signal() {
    // SAFETY: SIG_IGN installs no handler code; called first thing in main, before any other
    // thread is spawned.
    #[cfg(unix)]
    unsafe {
        libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
    }
}

/// Every frame allocates and frees a few megabytes of image planes. glibc hands blocks that
/// large straight back to the kernel (mmap/munmap), so each new frame page-faults its memory in
/// again: 7% of the generator's CPU and 10% of its wall time at 512x512 (docs/PERFORMANCE.md).
/// Raising the mmap and trim thresholds keeps freed blocks in the heap for the next frame.
fn keep_freed_memory_for_reuse() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only changes allocator parameters; called before any other thread exists.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 64 << 20);
        libc::mallopt(libc::M_TRIM_THRESHOLD, 256 << 20);
    }
}

/// Mesa's Vulkan WSI prints "XDG_RUNTIME_DIR is invalid or not set" on every start of a headless
/// session without one; point it at the temp directory before any thread exists.
fn quiet_mesa_warnings() {
    if std::env::var_os("XDG_RUNTIME_DIR").is_none() {
        // SAFETY: called first thing in main, before any other thread is spawned.
        unsafe { std::env::set_var("XDG_RUNTIME_DIR", std::env::temp_dir()) };
    }
}
