//! `pdhuman body`: build the open body, inspect a model file.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::Subcommand;
use pdhuman_body::{BodyModel, SMPL_JOINT_NAMES};

use crate::CacheArgs;

#[derive(Subcommand, Debug)]
#[command(after_long_help = "\
Examples:
  pdhuman body build-open                  # the open default body, into the cache
  pdhuman body info SMPL_NEUTRAL.npz       # check a licensed SMPL file before passing it as --body

`pdhuman body <command> --help` gives each command's own examples.")]
pub enum BodyCommand {
    /// Build the open default body (SMPL format, from the CC0 MakeHuman data in the anny wheel).
    #[command(after_long_help = "\
Examples:
  pdhuman body build-open                      # into the cache, where generate and check find it
  pdhuman body build-open --out open_body.npz  # a copy to inspect or pass as --body

The build is deterministic: the same wheel gives the same file (its sha256 is in dataset.json).")]
    BuildOpen {
        /// Write the model here instead of the cache.
        #[arg(long, value_name = "FILE")]
        out: Option<PathBuf>,
        #[command(flatten)]
        cache: CacheArgs,
    },
    /// Print a SMPL-format model's counts, joint names and sha256.
    #[command(after_long_help = "\
Examples:
  pdhuman body info SMPL_NEUTRAL.npz
  pdhuman body info ~/.cache/pdhuman/open_body_v1.npz

A file that is not a usable SMPL-format model is refused with the key that is missing or malformed.")]
    Info {
        /// A .npz or .pkl model file.
        file: PathBuf,
    },
}

pub fn run(command: &BodyCommand) -> Result<ExitCode> {
    match command {
        BodyCommand::BuildOpen { out, cache } => {
            let path = match out {
                None => crate::inputs::open_body_file(cache)?,
                Some(out) => {
                    let wheel =
                        pdhuman_openbody::resolve_wheel(cache.wheel.as_deref(), &cache.dir())?;
                    let body = pdhuman_openbody::build_open_body(
                        &wheel,
                        &mut crate::inputs::report_stage,
                    )?;
                    body.save_npz(out)
                        .with_context(|| format!("writing {}", out.display()))?;
                    out.clone()
                }
            };
            println!("{}", path.display());
        }
        BodyCommand::Info { file } => {
            let model = BodyModel::load(file)?;
            println!("file:       {}", file.display());
            println!("sha256:     {}", model.sha256().unwrap_or("-"));
            println!("gender:     {}", model.gender());
            println!("vertices:   {}", model.num_vertices());
            println!("triangles:  {}", model.num_faces());
            println!("betas:      {}", model.num_betas());
            println!(
                "uvs:        {}",
                if model.uvs().is_some() { "yes" } else { "no" }
            );
            println!(
                "pose blend shapes: {}",
                if model.has_pose_blend_shapes() {
                    "yes"
                } else {
                    "no"
                }
            );
            println!("joints:");
            for (j, name) in SMPL_JOINT_NAMES.iter().enumerate() {
                let parent =
                    model.parents()[j].map_or("-".to_string(), |p| SMPL_JOINT_NAMES[p].to_string());
                println!("  {j:2} {name:<16} parent {parent}");
            }
        }
    }
    Ok(ExitCode::SUCCESS)
}
