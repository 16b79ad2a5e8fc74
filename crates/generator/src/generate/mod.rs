//! `pdhuman generate`: a recipe in, a dataset directory out.
//!
//! The stages, one module each: `directory` (refuse to overwrite, lock), `draw`, `render`
//! (behind [`FrameRenderer`]), `test` (image tests and redraws), `write` (encode, stage,
//! commit) and `record`; `pipeline` runs them for one split.
//!
//! Work goes in batches of [`BATCH_SIZE`] samples through three overlapping stages: a drawing
//! thread draws the next batch (shape, pose, camera, forward pass, in parallel within the batch)
//! while the main thread renders this one, keeping two frames in flight and handing each
//! finished frame to a test thread (the image tests, and the redraw of a rejected sample) while
//! the next ones render, and a writing thread encodes and writes the previous one. At most one batch waits between stages, so memory stays flat however many
//! samples a run makes. A sample's result never depends on its batch: every random number comes from the
//! sample's own stream.
//!
//! Crash safety: every file is written under a temporary name and renamed; a sample's record is
//! appended to `samples/{split}.jsonl` only after all its files are in place, so the journal
//! lists exactly the finished samples. `--resume` keeps the records whose files still match their
//! sha256, regenerates the rest, and rewrites the journal in index order: the final bytes equal
//! an uninterrupted run's.

mod directory;
mod draw;
mod pipeline;
mod record;
mod render;
mod test;
mod timing;
mod write;

#[cfg(test)]
mod tests;

use std::path::PathBuf;

use pdhuman_body::{BodyKeypoints, BodyModel};
use pdhuman_camera::CameraSampler;
use pdhuman_format::files::{self, FileError};
use pdhuman_format::journal::{self, JournalError};
use pdhuman_format::layout;
use pdhuman_format::manifest::{
    AssetInfo, BodyInfo, DatasetManifest, GeneratorInfo, SCHEMA_VERSION, ShardInfo, SplitSummary,
};
use pdhuman_format::{Split, finish};
use pdhuman_recipe::{Recipe, SplitSpec};
use pdhuman_render::{EnvironmentLibrary, ImageFilter};
use pdhuman_wardrobe::Wardrobe;

use crate::progress::ProgressMode;
use crate::sample::{DrawError, PoseProvider};

pub use render::FrameRenderer;
pub use timing::StageTimes;

use directory::{lock_directory, prepare_directory, unlock_directory};
use pipeline::{SplitRun, run_split};
use timing::StageClock;

/// Samples drawn, rendered and written together.
pub const BATCH_SIZE: usize = 32;

/// What a dataset is made from.
pub struct Inputs<'a> {
    /// The resolved recipe, with command-line overrides (seed, counts) already applied.
    pub recipe: &'a Recipe,
    pub model: &'a BodyModel,
    /// The keypoints beyond the 24 joints that the body provides.
    pub keypoints: &'a BodyKeypoints,
    pub body: BodyInfo,
    pub poses: &'a dyn PoseProvider,
    pub environments: &'a EnvironmentLibrary,
    /// Dresses rendered samples in garments with geometry; `None` paints outfits only (the
    /// recipe's `garments = "painted"`, or records only).
    pub wardrobe: Option<&'a Wardrobe>,
}

/// `--shard K/N`: this run makes the K-th of N contiguous index ranges of every split.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    pub index: u64,
    pub count: u64,
}

impl Shard {
    pub const WHOLE: Shard = Shard { index: 0, count: 1 };

    /// The half-open index range of this shard in a split of `total` samples.
    pub fn range(self, total: u64) -> [u64; 2] {
        let bound = |k: u64| ((u128::from(total) * u128::from(k)) / u128::from(self.count)) as u64;
        [bound(self.index), bound(self.index + 1)]
    }
}

/// How to run.
pub struct RunOptions {
    pub out_dir: PathBuf,
    /// The splits to make, in order.
    pub splits: Vec<Split>,
    pub shard: Shard,
    pub resume: bool,
    pub force: bool,
    pub progress: ProgressMode,
}

/// Why a run stopped.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum GenerateError {
    #[error(
        "{dir} is not empty and holds no pdhuman dataset; choose an empty or new directory, or pass --force to write into it anyway"
    )]
    NotEmpty { dir: PathBuf },
    #[error(
        "{dir} holds a pdhuman dataset made with a different {}; choose another directory, or pass --force to overwrite it. What differs (the dataset there vs this run):{differences}",
        differences.summary()
    )]
    DifferentDataset {
        dir: PathBuf,
        differences: pdhuman_format::diff::Differences,
    },
    #[error(
        "{dir} already holds the {split} split of this dataset ({state}); pass --resume to continue or verify it, or --force to regenerate it"
    )]
    Exists {
        dir: PathBuf,
        split: Split,
        state: &'static str,
    },
    #[error(
        "another pdhuman generate is writing into {dir}; wait for it to finish (or stop it) first"
    )]
    Locked { dir: PathBuf },
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error(transparent)]
    File(#[from] FileError),
    #[error(transparent)]
    Journal(#[from] JournalError),
    #[error(transparent)]
    Manifest(#[from] pdhuman_format::manifest::ManifestError),
    #[error("the recipe's camera ranges: {0}")]
    CameraRanges(#[source] pdhuman_camera::CameraError),
    #[error("{split} sample {index}: {source}")]
    Draw {
        split: Split,
        index: u64,
        source: DrawError,
    },
    #[error("background of {split} sample {index}: {source}")]
    Background {
        split: Split,
        index: u64,
        source: pdhuman_render::BackgroundError,
    },
    #[error("rendering {split} sample {index}: {source}")]
    Render {
        split: Split,
        index: u64,
        source: pdhuman_render::RenderError,
    },
    /// Reading a finished frame back failed; the renderer does not say which frame it was.
    #[error("rendering the {split} split: {source}")]
    Collect {
        split: Split,
        source: pdhuman_render::RenderError,
    },
    #[error("camera of {split} sample {index}: {source}")]
    Camera {
        split: Split,
        index: u64,
        source: pdhuman_camera::CameraError,
    },
    #[error("finishing the dataset: {0}")]
    Finish(#[from] finish::FinishError),
}

/// What a finished run made.
#[derive(Debug, Clone)]
pub struct Summary {
    pub manifest: DatasetManifest,
    /// Time spent in each stage of this run.
    pub stage_times: StageTimes,
}

/// Runs the generator. With `renderer = None` only records are made (`--records-only`).
pub fn generate(
    inputs: &Inputs,
    options: &RunOptions,
    mut renderer: Option<&mut dyn FrameRenderer>,
) -> Result<Summary, GenerateError> {
    let dir = options.out_dir.as_path();
    let mut manifest = initial_manifest(inputs, options, renderer.as_deref())?;
    if let Some(existing) = prepare_directory(dir, &manifest, options)? {
        // The splits an earlier run built and this one does not touch stay in the dataset.
        for (split, summary) in existing.splits {
            manifest.splits.entry(split).or_insert(summary);
        }
    }
    let lock = lock_directory(dir)?;
    // Whatever an interrupted run left half-written is never part of a dataset.
    journal::remove_temp_files(dir)?;
    write_manifest(dir, &manifest)?;

    let cameras =
        CameraSampler::new(&inputs.recipe.camera.ranges).map_err(GenerateError::CameraRanges)?;
    let clock = StageClock::default();
    let image_filter = renderer
        .as_deref_mut()
        .map_or(ImageFilter::NONE, |r| r.hand_over_filtering());
    for &split in &options.splits {
        let records_only = renderer.is_none();
        let run = SplitRun::new(
            inputs,
            &cameras,
            split,
            records_only,
            dir,
            &clock,
            image_filter,
        );
        let summary = run_split(&run, options, renderer.as_deref_mut())?;
        manifest.splits.insert(split, summary);
        write_manifest(dir, &manifest)?;
    }
    finish::finish_dataset(dir, &mut manifest)?;
    unlock_directory(dir, lock)?;
    Ok(Summary {
        manifest,
        stage_times: clock.read(),
    })
}

/// The recipe's settings for `split`.
fn split_spec(recipe: &Recipe, split: Split) -> &SplitSpec {
    match split {
        Split::Train => &recipe.splits.train,
        Split::Test => &recipe.splits.test,
    }
}

fn initial_manifest(
    inputs: &Inputs,
    options: &RunOptions,
    renderer: Option<&dyn FrameRenderer>,
) -> Result<DatasetManifest, GenerateError> {
    let recipe = inputs.recipe;
    let splits = options
        .splits
        .iter()
        .map(|&split| {
            let count = split_spec(recipe, split).count;
            let summary = SplitSummary {
                count,
                range: options.shard.range(count),
                done: 0,
                rejections: Default::default(),
            };
            (split, summary)
        })
        .collect();
    let input_files = input_file_assets(inputs)?;
    Ok(DatasetManifest {
        schema_version: SCHEMA_VERSION,
        generator: GeneratorInfo::current(),
        complete: false,
        mode: if renderer.is_some() {
            "images"
        } else {
            "records-only"
        }
        .to_string(),
        recipe: serde_json::to_value(recipe).expect("a recipe serialises to JSON"),
        seed: recipe.seed,
        body: inputs.body.clone(),
        assets: inputs
            .environments
            .iter()
            .map(|e| AssetInfo {
                kind: "environment".into(),
                id: e.id.clone(),
                sha256: e.sha256.clone(),
                clamped_texels: Some(e.clamped_texels),
                exposure_calibration: Some(e.calibrated_exposure),
                license: None,
            })
            .chain(inputs.environments.backgrounds().iter().map(|b| AssetInfo {
                kind: "background".into(),
                id: b.id.clone(),
                sha256: b.sha256.clone(),
                clamped_texels: None,
                exposure_calibration: None,
                license: None,
            }))
            .chain(inputs.poses.motion_assets().iter().map(|m| AssetInfo {
                kind: "motion".into(),
                id: m.id.clone(),
                sha256: m.sha256.clone(),
                clamped_texels: None,
                exposure_calibration: None,
                license: m.license.clone(),
            }))
            .chain(input_files)
            .collect(),
        renderer: renderer.map(FrameRenderer::adapter_json),
        shard: (options.shard != Shard::WHOLE).then_some(ShardInfo {
            index: options.shard.index,
            count: options.shard.count,
        }),
        splits,
    })
}

/// The input files the labels depend on beyond the body model, with the sha256 of their bytes:
/// the keypoint regressor files read from beside a SMPL body (by file name), then the motion
/// files the recipe's `[pose]` names (by the path as written).
fn input_file_assets(inputs: &Inputs) -> Result<Vec<AssetInfo>, GenerateError> {
    let asset = |kind: &str, id: String, sha256: String| AssetInfo {
        kind: kind.into(),
        id,
        sha256,
        ..AssetInfo::default()
    };
    let mut assets: Vec<AssetInfo> = inputs
        .keypoints
        .regressor_files
        .iter()
        .map(|f| asset("keypoint_regressor", f.file_name(), f.sha256.clone()))
        .collect();
    for file in inputs.recipe.pose.motion_files() {
        let path = inputs.recipe.base_dir.join(file);
        let bytes = std::fs::read(&path).map_err(|source| GenerateError::Io {
            path: path.clone(),
            source,
        })?;
        let id = file.display().to_string();
        assets.push(asset("motion_file", id, files::sha256_hex(&bytes)));
    }
    Ok(assets)
}

fn write_manifest(dir: &std::path::Path, manifest: &DatasetManifest) -> Result<(), GenerateError> {
    files::write_atomic(
        &dir.join(layout::DATASET_JSON),
        manifest.to_json().as_bytes(),
    )?;
    Ok(())
}
