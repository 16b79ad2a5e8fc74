//! `pdhuman check` and `pdhuman dollyzoom`: the independent checker's commands.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use clap::Args;

use crate::CacheArgs;

#[derive(Args, Debug)]
#[command(after_long_help = "\
Every label is recomputed independently of the renderer: the forward pass from the recorded SMPL
parameters, projection with the recorded K, a CPU ray cast of the posed mesh through pixel centres,
and Zolly's own 56x56 crop targets. Exit code 0 only when every check passed.")]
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
    #[command(flatten)]
    pub cache: CacheArgs,
}

#[derive(Args, Debug)]
pub struct DollyzoomArgs {
    /// A SMPL-format body model instead of the open body.
    #[arg(long, value_name = "FILE")]
    pub body: Option<PathBuf>,
    /// Print the table as JSON.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub cache: CacheArgs,
}

pub fn run_check(args: &CheckArgs) -> Result<ExitCode> {
    let _ = args;
    anyhow::bail!("pdhuman check is being written (see crates/check)")
}

pub fn run_dollyzoom(args: &DollyzoomArgs) -> Result<ExitCode> {
    let _ = args;
    anyhow::bail!("pdhuman dollyzoom is being written (see crates/check)")
}
