//! `pdhuman dollyzoom`: the paper's dolly-zoom table over a pose set, or on one standing body.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use clap::Args;
use pdhuman_body::{BodyModel, SmplParams};
use pdhuman_check::dollyzoom::{dolly_zoom_pose_table, dolly_zoom_table, pose_set_text, to_text};
use pdhuman_pose::{PoseSampler, PoseSampling, PoseSource};

use crate::CacheArgs;

#[derive(Args, Debug)]
#[command(after_long_help = "\
Examples:
  pdhuman dollyzoom                                   # the default pose mix, 200 poses
  pdhuman dollyzoom --motion walk_poses.npz 02_01.bvh  # your AMASS .npz and BVH files
  pdhuman dollyzoom --standing                         # the one-pose table
  pdhuman dollyzoom --body SMPL_NEUTRAL.npz --json > dollyzoom.json

As the paper did over CMU-MoSh: each pose, turned about the vertical to face the camera, is seen
from the front at T_z from 0.5 m to 20 m, the focal length growing with T_z so the body keeps its
size in a 224x224 image (a dolly zoom). Each row gives the mean over the poses of tau (ray cast)
and of the weak-perspective error of the 24 joints in pixels, beside the Zolly paper's
supplementary table. The default pose mix is the default recipe's: the library and, once
`pdhuman assets fetch` installed them, pybullet's DeepMimic clips.")]
pub struct DollyzoomArgs {
    /// A SMPL-format body model instead of the open body.
    #[arg(long, value_name = "FILE")]
    pub body: Option<PathBuf>,
    /// Print the table as JSON.
    #[arg(long)]
    pub json: bool,
    /// The one-pose table: the zero pose with the arms lowered, seen from the front.
    #[arg(long, conflicts_with_all = ["motion", "poses"])]
    pub standing: bool,
    /// AMASS .npz or BVH motion files to draw the poses from instead of the default mix.
    #[arg(long, value_name = "FILE", num_args = 1..)]
    pub motion: Vec<PathBuf>,
    /// Keep every N-th frame of the motion files.
    #[arg(long, value_name = "N", default_value_t = 10, requires = "motion")]
    pub stride: usize,
    /// How many poses to draw (uniformly over the frames and library poses).
    #[arg(long, value_name = "N", default_value_t = 200)]
    pub poses: usize,
    /// Seed of the pose draws.
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub seed: u64,
    #[command(flatten)]
    pub cache: CacheArgs,
}

/// Prints the dolly-zoom table for `--body FILE` or the open body.
pub fn run(args: &DollyzoomArgs) -> Result<ExitCode> {
    let path = match &args.body {
        Some(path) => path.clone(),
        None => crate::inputs::open_body_file(&args.cache)?,
    };
    let model = BodyModel::load(&path)
        .with_context(|| format!("loading the body model {}", path.display()))?;
    if args.standing {
        let rows = dolly_zoom_table(&model)?;
        if args.json {
            println!("{}", serde_json::to_string_pretty(&rows)?);
        } else {
            print!("{}", to_text(&rows));
        }
        return Ok(ExitCode::SUCCESS);
    }
    if args.poses == 0 {
        bail!("--poses must be at least 1");
    }
    let (sampling, what) = if args.motion.is_empty() {
        (PoseSampling::default(), "the default pose mix".to_owned())
    } else {
        let sources = args
            .motion
            .iter()
            .map(|file| match file.extension().and_then(|e| e.to_str()) {
                Some("npz") => Ok(PoseSource::Amass {
                    weight: 1.0,
                    files: vec![file.clone()],
                    stride: args.stride,
                }),
                Some("bvh") => Ok(PoseSource::Bvh {
                    weight: 1.0,
                    files: vec![file.clone()],
                    stride: args.stride,
                    skeleton: Default::default(),
                }),
                _ => bail!(
                    "--motion {}: expected an AMASS .npz or a BVH .bvh file",
                    file.display()
                ),
            })
            .collect::<Result<Vec<_>>>()?;
        let what = format!("{} motion file(s)", args.motion.len());
        (
            PoseSampling {
                sources,
                ..PoseSampling::default()
            },
            what,
        )
    };
    let clips = pdhuman_generator::poses::default_clips(&args.cache.dir())?;
    let sampler =
        PoseSampler::load_with_clips(&sampling, std::path::Path::new(""), clips.as_deref())
            .context("loading the pose sources")?;
    if sampler.fell_back() {
        eprintln!(
            "note: pybullet's DeepMimic clips are not installed, so the default mix is the library \
             alone; run `pdhuman assets fetch` for captured motion"
        );
    }
    let poses: Vec<SmplParams> =
        pdhuman_generator::poses::draw_poses(&sampler, args.poses, args.seed)
            .into_iter()
            .map(|p| SmplParams {
                global_orient: p.global_orient,
                body_pose: p.body_pose,
                ..SmplParams::default()
            })
            .collect();
    let rows = dolly_zoom_pose_table(&model, &poses)?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&rows)?);
    } else {
        print!(
            "{}",
            pose_set_text(&rows, &format!("{} poses of {what}", poses.len()))
        );
    }
    Ok(ExitCode::SUCCESS)
}
