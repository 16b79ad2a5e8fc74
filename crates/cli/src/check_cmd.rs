//! `pdhuman check`: the independent checker's command.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Result, bail};
use clap::Args;
use pdhuman_check::{CheckOptions, Dataset, InputDirs, check_dataset};

use crate::CacheArgs;
use crate::inputs::non_smpl_body_warning;

#[derive(Args, Debug)]
#[command(after_long_help = "\
Every label is recomputed independently of the renderer: the forward pass from the recorded SMPL
parameters, projection with the recorded K, a CPU ray cast of the posed mesh through pixel centres,
and Zolly's own 56x56 crop targets. The files the labels depend on (the body model, the keypoint
regressors beside a SMPL body, environment maps and motion files) are compared with the sha256
that dataset.json records, where they are found. Exit code 0 only when every check passed.

One line per check: its verdict, counts, and the worst item (or, passing, the closest to its
tolerance). --json gives every failed item, per-file statistics and what was not compared.

Examples:
  pdhuman check out/ci-tiny
  pdhuman check /data/pdhuman --samples 500 --json > check.json
  pdhuman check /data/pdhuman --body SMPL_NEUTRAL.npz --recipe manifests/pdhuman.toml --full")]
pub struct CheckArgs {
    /// The dataset directory.
    pub dir: PathBuf,
    /// Print the report as JSON.
    #[arg(long)]
    pub json: bool,
    /// Ray-cast every pixel instead of a sample of pixels.
    #[arg(long)]
    pub full: bool,
    /// Check only the first N samples of each split.
    #[arg(long, value_name = "N")]
    pub samples: Option<usize>,
    /// The body model file, if not where dataset.json says (the cache, for the open body).
    #[arg(long, value_name = "FILE")]
    pub body: Option<PathBuf>,
    /// The recipe the dataset was made from: its relative paths (an environment folder, motion
    /// files) resolve against its directory, so those files' sha256 are compared too.
    #[arg(long, value_name = "FILE")]
    pub recipe: Option<PathBuf>,
    #[command(flatten)]
    pub cache: CacheArgs,
}

/// Runs the checker; exit code 0 when every check passed, 1 when one failed (errors that stop
/// the checker, such as an unreadable directory, return `Err` and exit with 2).
pub fn run_check(args: &CheckArgs) -> Result<ExitCode> {
    let dataset = Dataset::open(&args.dir)?;
    let body_path = match (&args.body, dataset.manifest.body.kind.as_str()) {
        (Some(path), _) => path.clone(),
        (None, "open") => crate::inputs::open_body_file(&args.cache)?,
        (None, "file") => bail!(
            "{}: the dataset was posed with the user's body model {:?} (dataset.json body.kind = \"file\"); pass that file with --body FILE",
            args.dir.display(),
            dataset.manifest.body.file_name
        ),
        (None, other) => bail!(
            "{}: dataset.json body.kind is {other:?}, expected \"open\" or \"file\"; pass the body model with --body FILE",
            args.dir.display()
        ),
    };
    let options = CheckOptions {
        full: args.full,
        samples: args.samples,
    };
    let body = &dataset.manifest.body;
    if let Some(warning) = non_smpl_body_warning(&body.file_name, body.vertices as usize) {
        eprintln!("{warning}");
    }
    if let Some(recipe) = args.recipe.as_ref().filter(|r| !r.is_file()) {
        bail!(
            "--recipe {}: no such file (the recipe the dataset was made from)",
            recipe.display()
        );
    }
    let cache = args.cache.dir();
    let inputs = InputDirs {
        recipe_dir: args
            .recipe
            .as_ref()
            .map(|recipe| recipe.parent().unwrap_or(Path::new("")).to_path_buf()),
        asset_sets: pdhuman_assets::all_sets()
            .into_iter()
            .map(|set| {
                let dir = set.install_dir(&cache);
                (set.name, dir)
            })
            .collect(),
    };
    let report = check_dataset(&dataset, &body_path, &inputs, options)?;
    if args.json {
        println!("{}", report.to_json());
    } else {
        print!("{}", report.to_text());
    }
    Ok(if report.ok() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}
