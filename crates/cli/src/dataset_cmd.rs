//! `pdhuman merge` and `pdhuman stats`: commands on finished dataset directories.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use clap::Args;
use pdhuman_format::against_paper::{self, Tolerance};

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
#[command(after_long_help = "\
Examples:
  pdhuman stats out/ci-tiny
  pdhuman stats /data/pdhuman --plots /data/pdhuman-plots
  # Gate a regeneration on the paper's table (exit code 1 when a cell is outside):
  pdhuman stats /data/pdhuman --against paper --tolerance 5 --share-tolerance 2
  pdhuman stats /data/pdhuman --against paper --json > stats.json

Rows are the training split and the test protocols p1..p5 (tau >= 1.4 ... 3.0); each cell shows
our mean beside the paper's. Then per split: how many distinct poses its first 2,000 samples hold
(greedy clusters of root-aligned joints at 10 cm mean per-joint distance) and the reach (how far
the nearest vertex stands in front of the pelvis along the camera's axis), by pose source, and what
the people wear: the share in each garment type, hair style and footwear, the share wearing a
garment more than 1 cm off the body, and, from the images of the first 2,000 samples, the clothed
margin (mask pixels beyond the IUV body, over mask pixels). Records-only datasets (generate
--records-only) work too, without the margin: tau then comes from the vertices, which makes stats a
quick check of a recipe before rendering.")]
pub struct StatsArgs {
    /// The dataset directory.
    dir: PathBuf,
    /// Also write PNG plots into DIR: tau with the protocol thresholds, FoV against T_z, and the
    /// f, FoV, T_z, distance, azimuth and elevation distributions beside the paper's means (and
    /// the recipe's density where the key is drawn from one).
    #[arg(long, value_name = "DIR")]
    plots: Option<PathBuf>,
    /// Compare every cell of the statistics table (train and p1..p5 means, the test shares of
    /// p2..p5) with the paper's, print each deviation, and exit with 1 when one is outside.
    #[arg(long, value_enum, value_name = "REFERENCE")]
    against: Option<Reference>,
    /// With --against: the largest relative deviation of a mean, percent.
    #[arg(long, value_name = "PCT", default_value_t = Tolerance::default().mean_pct, requires = "against")]
    tolerance: f64,
    /// With --against: the largest deviation of a test share, percentage points.
    #[arg(long, value_name = "POINTS", default_value_t = Tolerance::default().share_points, requires = "against")]
    share_tolerance: f64,
    /// With --against: print the comparison as JSON instead of text.
    #[arg(long, requires = "against")]
    json: bool,
}

/// What `stats --against` compares with.
#[derive(clap::ValueEnum, Clone, Copy, Debug)]
enum Reference {
    /// The Zolly paper's PDHuman statistics table.
    Paper,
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

/// Per split, from one read of its records: distinct poses among the first samples and the reach
/// (docs/POSES.md), then what the people wear and how far the clothed person stands beyond the
/// bare body (docs/CLOTHING.md).
fn print_split_stats(dir: &std::path::Path) -> Result<()> {
    let dataset = pdhuman_export::source::Dataset::open(dir)?;
    for split in dataset.splits() {
        let records = dataset.records(split)?;
        if records.is_empty() {
            continue;
        }
        let poses = pdhuman_format::stats::poses::pose_stats(&records);
        print!(
            "{}",
            pdhuman_format::stats::poses::render_pose_stats(split.name(), &poses)
        );
        let wear = pdhuman_export::wear::wear_stats(&dataset, &records)?;
        print!(
            "{}",
            pdhuman_export::wear::render_wear_stats(split.name(), &wear)
        );
    }
    Ok(())
}

pub fn run_stats(args: &StatsArgs) -> Result<ExitCode> {
    let columns = pdhuman_format::stats::dataset_columns(&args.dir)?;
    let manifest = pdhuman_format::manifest::DatasetManifest::read(&args.dir)?;
    let width = manifest
        .and_then(|m| m.recipe["image"]["width"].as_u64())
        .unwrap_or(512) as u32;
    let comparison = args.against.map(|Reference::Paper| {
        let tolerance = Tolerance {
            mean_pct: args.tolerance,
            share_points: args.share_tolerance,
        };
        against_paper::compare(&columns, width, tolerance)
    });
    match &comparison {
        Some(comparison) if args.json => println!("{}", serde_json::to_string_pretty(comparison)?),
        Some(comparison) => {
            print!("{}", pdhuman_format::stats::render_table(&columns, width));
            print!("{}", comparison.to_text());
        }
        None => print!("{}", pdhuman_format::stats::render_table(&columns, width)),
    }
    if !args.json {
        print_split_stats(&args.dir)?;
    }
    if let Some(dir) = &args.plots {
        let dataset = pdhuman_export::source::Dataset::open(&args.dir)?;
        let written = pdhuman_export::plots::write_plots(&dataset, dir)?;
        eprintln!("{} plots in {}", written.len(), dir.display());
    }
    Ok(match comparison {
        Some(comparison) if !comparison.within() => ExitCode::from(1),
        _ => ExitCode::SUCCESS,
    })
}
