//! `pdhuman export`: a dataset in the formats other tools read (see docs/EXPORTS.md).

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use clap::{Args, Subcommand};
use pdhuman_body::BodyModel;
use pdhuman_export::source::Dataset;
use pdhuman_export::{coco, glb, webdataset};
use pdhuman_format::Split;

use crate::CacheArgs;
use crate::split_arg::{sample_in_split, split_parser};

#[derive(Subcommand, Debug)]
#[command(after_long_help = "\
Examples:
  pdhuman export webdataset out/ci-tiny --out shards          # tar shards for streaming training
  pdhuman export coco out/ci-tiny --out ci-tiny-coco.json     # COCO person keypoints
  pdhuman export gltf out/ci-tiny 00000002 --split test --out sample.glb

`pdhuman export <format> --help` gives each format's options and examples.")]
pub enum ExportCommand {
    /// Tar shards for streaming training: {id}.rgb.png, .iuv.png, .depth.exr, .distortion.exr,
    /// .mask.png, .json.
    Webdataset(WebdatasetArgs),
    /// COCO person keypoints (17 keypoints mapped from SMPL joints), boxes and body masks.
    Coco(CocoArgs),
    /// One sample's posed body and camera as a binary glTF scene (Blender, web viewers).
    Gltf(GltfArgs),
}

#[derive(Args, Debug)]
#[command(after_long_help = "\
Examples:
  pdhuman export webdataset out/ci-tiny --out shards
  pdhuman export webdataset /data/pdhuman --out /data/pdhuman-wds --split train --shard-size 2000

Read the shards with pdhuman_reader's decoders (python/), which keep the 16-bit IUV exact;
webdataset's default PNG decoding truncates it to 8 bits (docs/EXPORTS.md).")]
pub struct WebdatasetArgs {
    /// The dataset directory.
    dir: PathBuf,
    /// The directory for the shards ({split}-000000.tar, ...).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Samples per shard.
    #[arg(long, value_name = "N", default_value_t = webdataset::DEFAULT_SHARD_SIZE)]
    shard_size: usize,
    /// Only these splits (repeatable) [default: all].
    #[arg(long = "split", value_name = "S", value_parser = split_parser())]
    splits: Vec<Split>,
}

#[derive(Args, Debug)]
#[command(after_long_help = "\
Examples:
  pdhuman export coco out/ci-tiny --out ci-tiny-coco.json
  pdhuman export coco /data/pdhuman --split test --out pdhuman-test-coco.json

Image paths in the file are relative to the dataset directory; pycocotools loads it directly.")]
pub struct CocoArgs {
    /// The dataset directory.
    dir: PathBuf,
    /// The JSON file to write.
    #[arg(long, value_name = "FILE.json")]
    out: PathBuf,
    /// Only these splits (repeatable) [default: all].
    #[arg(long = "split", value_name = "S", value_parser = split_parser())]
    splits: Vec<Split>,
}

#[derive(Args, Debug)]
#[command(after_long_help = "\
The body is posed in the dataset's world frame (Y up, as glTF) with the record's world-frame SMPL
parameters; the camera has the record's exact intrinsics (yfov from fy and the image height,
aspectRatio W/H; the full K, R and t are in the camera's extras).

Examples:
  pdhuman export gltf out/ci-tiny 00000002 --split test --out sample.glb
  pdhuman export gltf out/ci-tiny test/00000002 --out sample.glb")]
pub struct GltfArgs {
    /// The dataset directory.
    dir: PathBuf,
    /// The sample: its id (8 digits, e.g. 00000002), or split/id as `check` and `preview` print
    /// it (test/00000002).
    sample: String,
    /// The .glb file to write.
    #[arg(long, value_name = "FILE.glb")]
    out: PathBuf,
    /// The sample's split [default: the one SAMPLE names, else train].
    #[arg(long, value_name = "S", value_parser = split_parser())]
    split: Option<Split>,
    /// The body model file, if not the one dataset.json names (the cache, for the open body).
    #[arg(long, value_name = "FILE")]
    body: Option<PathBuf>,
    #[command(flatten)]
    cache: CacheArgs,
}

pub fn run(command: &ExportCommand) -> Result<ExitCode> {
    match command {
        ExportCommand::Webdataset(args) => {
            let dataset = Dataset::open(&args.dir)?;
            let shards =
                webdataset::export_webdataset(&dataset, &args.splits, &args.out, args.shard_size)?;
            let samples: usize = shards.iter().map(|s| s.samples).sum();
            eprintln!(
                "{}: {} shards, {samples} samples",
                args.out.display(),
                shards.len()
            );
        }
        ExportCommand::Coco(args) => {
            let dataset = Dataset::open(&args.dir)?;
            let file = coco::export_coco(&dataset, &args.splits)?;
            let mut json = serde_json::to_string(&file).context("serialising the COCO file")?;
            json.push('\n');
            pdhuman_format::files::write_atomic(&args.out, json.as_bytes())?;
            eprintln!(
                "{}: {} images, {} person annotations",
                args.out.display(),
                file.images.len(),
                file.annotations.len()
            );
        }
        ExportCommand::Gltf(args) => {
            let (split, id) = sample_in_split(&args.sample, args.split)?;
            let dataset = Dataset::open(&args.dir)?;
            let record = dataset.record(split, &id)?;
            let body_path = match (&args.body, dataset.manifest.body.kind.as_str()) {
                (Some(path), _) => path.clone(),
                (None, "open") => crate::inputs::open_body_file(&args.cache)?,
                (None, kind) => bail!(
                    "{}: the dataset was posed with the body model {:?} (dataset.json body.kind = {kind:?}); pass that file with --body FILE",
                    args.dir.display(),
                    dataset.manifest.body.file_name
                ),
            };
            let model = BodyModel::load(&body_path)
                .with_context(|| format!("loading the body model {}", body_path.display()))?;
            glb::check_body(&dataset.manifest, &model)?;
            pdhuman_format::files::write_atomic(&args.out, &glb::sample_glb(&model, &record)?)?;
            eprintln!(
                "{}: sample {split}/{id} with its camera",
                args.out.display()
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}
