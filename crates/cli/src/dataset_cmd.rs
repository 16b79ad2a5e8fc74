//! `pdhuman merge` and `pdhuman stats`: commands on finished dataset directories.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use clap::Args;

#[derive(Args, Debug)]
#[command(after_long_help = "\
Example (a Slurm job array of 64 tasks, then one merge):
  pdhuman generate --recipe manifests/pdhuman.toml --out shards/$SLURM_ARRAY_TASK_ID --shard auto/64
  pdhuman merge --out pdhuman shards/*")]
pub struct MergeArgs {
    /// The merged dataset directory (new or empty).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Shard directories made by `generate --shard K/N` from the same recipe, seed and body.
    #[arg(required = true, value_name = "SHARD_DIR")]
    shards: Vec<PathBuf>,
}

#[derive(Args, Debug)]
pub struct StatsArgs {
    /// The dataset directory.
    dir: PathBuf,
    /// Also write PNG plots into DIR: tau with the protocol thresholds, FoV against T_z, and the
    /// f, FoV, T_z, azimuth and elevation distributions beside the paper's means.
    #[arg(long, value_name = "DIR")]
    plots: Option<PathBuf>,
}

pub fn run_merge(args: &MergeArgs) -> Result<ExitCode> {
    let manifest = pdhuman_format::merge::merge(&args.out, &args.shards)?;
    for (split, s) in &manifest.splits {
        eprintln!(
            "{split}: {} samples merged into {}",
            s.done,
            args.out.display()
        );
    }
    Ok(ExitCode::SUCCESS)
}

pub fn run_stats(args: &StatsArgs) -> Result<ExitCode> {
    let columns = pdhuman_format::stats::dataset_columns(&args.dir)?;
    let manifest = pdhuman_format::manifest::DatasetManifest::read(&args.dir)?;
    let width = manifest
        .and_then(|m| m.recipe["image"]["width"].as_u64())
        .unwrap_or(512) as u32;
    print!("{}", pdhuman_format::stats::render_table(&columns, width));
    if let Some(dir) = &args.plots {
        let dataset = pdhuman_export::source::Dataset::open(&args.dir)?;
        let written = pdhuman_export::plots::write_plots(&dataset, dir)?;
        eprintln!("{} plots in {}", written.len(), dir.display());
    }
    Ok(ExitCode::SUCCESS)
}
