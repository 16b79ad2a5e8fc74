//! `pdhuman generate`.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use clap::{Args, ValueEnum};
use pdhuman_format::Split;
use pdhuman_generator::generate::{FrameRenderer, Inputs, RunOptions, Shard, generate};
use pdhuman_generator::progress::ProgressMode;
use pdhuman_generator::scene;
use pdhuman_recipe::Recipe;

use crate::CacheArgs;
use crate::inputs::{load_body, load_environments, load_poses, non_smpl_body_warning};

#[derive(Args, Debug)]
#[command(after_long_help = "\
Examples:
  pdhuman generate --recipe manifests/ci-tiny.toml --out out/ci-tiny
  pdhuman generate --recipe manifests/pdhuman.toml --out /data/pdhuman --shard 3/64
  pdhuman generate --recipe manifests/pdhuman.toml --out /data/pdhuman --resume

Sample i of a split depends only on (seed, split, i): shards, thread counts and resumes never
change a byte. In a Slurm job array or a Kubernetes Indexed Job use --shard auto/N: the shard
number comes from SLURM_ARRAY_TASK_ID or JOB_COMPLETION_INDEX, then `pdhuman merge` joins them.")]
pub struct GenerateArgs {
    /// The recipe (TOML), e.g. manifests/pdhuman.toml.
    #[arg(long, value_name = "FILE")]
    recipe: PathBuf,
    /// Output dataset directory (created if missing).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Which split(s) to make.
    #[arg(long, value_enum, default_value_t = SplitChoice::All)]
    split: SplitChoice,
    /// Override the sample count of the chosen split(s).
    #[arg(long, value_name = "N")]
    count: Option<u64>,
    /// Override the recipe's master seed.
    #[arg(long, value_name = "N")]
    seed: Option<u64>,
    /// A SMPL-format model (.npz or .pkl) instead of the recipe's body. A SMPL body (6,890 vertices)
    /// needs J_regressor_extra.npy and J_regressor_h36m.npy in the same folder (SPIN's and Zolly's
    /// body_models/smpl/), for the smpl_54 and h36m keypoints.
    #[arg(long, value_name = "FILE")]
    body: Option<PathBuf>,
    /// Write records (cameras, bodies, keypoints) without rendering images.
    #[arg(long)]
    records_only: bool,
    /// Make shard K of N (0-based): contiguous index ranges of every split. `auto/N` takes K
    /// from SLURM_ARRAY_TASK_ID or JOB_COMPLETION_INDEX.
    #[arg(long, value_name = "K/N")]
    shard: Option<String>,
    /// Continue an interrupted run: keep finished samples whose files match their sha256,
    /// regenerate missing or corrupt ones.
    #[arg(long)]
    resume: bool,
    /// Write into a non-empty directory even if it is not this dataset.
    #[arg(long)]
    force: bool,
    /// No progress output, no notes (e.g. about the body or the environments), and no log
    /// messages even with RUST_LOG set.
    #[arg(long, short)]
    pub quiet: bool,
    #[command(flatten)]
    cache: CacheArgs,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum SplitChoice {
    Train,
    Test,
    All,
}

pub fn run(args: &GenerateArgs) -> Result<ExitCode> {
    let mut recipe = Recipe::from_path(&args.recipe)?;
    let splits: Vec<Split> = match args.split {
        SplitChoice::Train => vec![Split::Train],
        SplitChoice::Test => vec![Split::Test],
        SplitChoice::All => Split::ALL.to_vec(),
    };
    if let Some(seed) = args.seed {
        recipe.seed = seed;
    }
    if let Some(count) = args.count {
        if count == 0 {
            bail!("--count must be at least 1");
        }
        for split in &splits {
            match split {
                Split::Train => recipe.splits.train.count = count,
                Split::Test => recipe.splits.test.count = count,
            }
        }
    }
    let shard = parse_shard(args.shard.as_deref())?;
    // The body and the environment maps share nothing and each takes about a quarter of a second
    // to load (a sixth of the start-up), so they load side by side.
    let (body, environments) = std::thread::scope(|scope| {
        let environments = scope.spawn(|| load_environments(&recipe, &args.cache, args.quiet));
        let body = load_body(&recipe, args.body.as_deref(), &args.cache);
        let environments = environments
            .join()
            .expect("loading environments does not panic");
        (body, environments)
    });
    let body = body?;
    if let Some(warning) = non_smpl_body_warning(&body.info.file_name, body.info.vertices)
        && !args.quiet
    {
        eprintln!("{warning}");
    }
    let environments = environments?;
    let poses = load_poses(&recipe, &args.cache, args.quiet)?;
    let (mut renderer, wardrobe) = if args.records_only {
        (None, None)
    } else {
        let topology = scene::mesh_topology(&body.model);
        (
            Some(scene::open_renderer(
                &recipe,
                &body.model,
                &topology,
                &environments,
            )?),
            scene::wardrobe(&recipe, &body.model, &topology)?,
        )
    };
    let inputs = Inputs {
        recipe: &recipe,
        model: &body.model,
        keypoints: &body.keypoints,
        body: body.info,
        poses: &poses,
        environments: &environments,
        wardrobe: wardrobe.as_ref(),
    };
    let options = RunOptions {
        out_dir: args.out.clone(),
        splits,
        shard,
        resume: args.resume,
        force: args.force,
        progress: if args.quiet {
            ProgressMode::Quiet
        } else {
            ProgressMode::Auto
        },
    };
    let renderer = renderer.as_mut().map(|r| r as &mut dyn FrameRenderer);
    let summary = generate(&inputs, &options, renderer)?;
    if !args.quiet {
        for (split, s) in &summary.manifest.splits {
            let rejected: u64 = s.rejections.values().sum();
            eprintln!(
                "{split}: {} samples in {} ({rejected} draws rejected: {:?})",
                s.done,
                args.out.display(),
                s.rejections
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// `K/N`, or `auto/N` with K from the job scheduler's environment.
fn parse_shard(text: Option<&str>) -> Result<Shard> {
    let Some(text) = text else {
        return Ok(Shard::WHOLE);
    };
    let usage = || format!("--shard {text:?}: expected K/N with 0 <= K < N, e.g. 3/64, or auto/N");
    let (k, n) = text.split_once('/').with_context(usage)?;
    let count: u64 = n
        .trim()
        .parse()
        .ok()
        .filter(|&n| n > 0)
        .with_context(usage)?;
    let index: u64 = if k.trim() == "auto" {
        let (var, value) = ["SLURM_ARRAY_TASK_ID", "JOB_COMPLETION_INDEX"]
            .iter()
            .find_map(|var| std::env::var(var).ok().map(|v| (*var, v)))
            .context(
                "--shard auto/N: neither SLURM_ARRAY_TASK_ID nor JOB_COMPLETION_INDEX is set",
            )?;
        value
            .trim()
            .parse()
            .with_context(|| format!("{var}={value:?} is not a shard number"))?
    } else {
        k.trim().parse().ok().with_context(usage)?
    };
    if index >= count {
        bail!(
            "--shard {text}: shard {index} does not exist; shards are numbered 0..{}",
            count - 1
        );
    }
    Ok(Shard { index, count })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shard_specs_parse_and_bad_ones_are_errors() {
        assert_eq!(
            parse_shard(Some("3/64")).unwrap(),
            Shard {
                index: 3,
                count: 64
            }
        );
        assert_eq!(parse_shard(None).unwrap(), Shard::WHOLE);
        for bad in ["3", "64/64", "a/2", "1/0", "-1/4"] {
            assert!(parse_shard(Some(bad)).is_err(), "{bad}");
        }
    }
}
