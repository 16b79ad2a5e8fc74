//! `pdhuman generate`: a recipe in, a dataset directory out.
//!
//! Work goes in batches of [`BATCH_SIZE`] samples through three overlapping stages: a drawing
//! thread draws the next batch (shape, pose, camera, forward pass, in parallel within the batch)
//! while the main thread renders this one, keeping two frames in flight and testing each
//! finished frame while the next ones render, and a writing thread encodes and writes the
//! previous one. At most one batch waits between stages, so memory stays flat however many
//! samples a run makes. A sample's result never depends on its batch: every random number comes from the
//! sample's own stream.
//!
//! Crash safety: every file is written under a temporary name and renamed; a sample's record is
//! appended to `samples/{split}.jsonl` only after all its files are in place, so the journal
//! lists exactly the finished samples. `--resume` keeps the records whose files still match their
//! sha256, regenerates the rest, and rewrites the journal in index order: the final bytes equal
//! an uninterrupted run's.

use std::collections::{BTreeMap, BTreeSet};
use std::fs;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use pdhuman_body::BodyModel;
use pdhuman_camera::{CameraSampler, CropBox, WeakPerspective};
use pdhuman_recipe::{Recipe, RgbFormat, SplitSpec};
use pdhuman_render::{
    Backplate, Clothing, EnvironmentLibrary, FrameInput, RenderedImages, Renderer,
};
use rayon::prelude::*;

use crate::appearance::{Appearance, AppearanceSettings, draw_appearance, light_tint};
use crate::files::{self, FileError};
use crate::labels;
use crate::layout::{self, ImageKind};
use crate::manifest::{
    AssetInfo, BodyInfo, DatasetManifest, GeneratorInfo, SCHEMA_VERSION, ShardInfo, SplitSummary,
};
use crate::progress::{Progress, ProgressMode};
use crate::record::{
    AppearanceRecord, BackgroundRecord, BodyRecord, CameraRecord, FileRef, SampleFiles,
    SampleRecord, WeakPerspectiveRecord, sample_id,
};
use crate::sample::{Draw, DrawError, DrawSettings, PoseProvider, Rejection, SampleStream};
use crate::seed::sample_seed;

/// Samples drawn, rendered and written together.
pub const BATCH_SIZE: usize = 32;

/// Time spent in each stage by this process's generator runs, for `pdhuman bench`. Draw, encode
/// and write are summed over the threads that did them (stages overlap, so the sum exceeds the
/// wall time); render is the main thread's time submitting frames and collecting their images,
/// labels and writer wait its time on the image tests and blocked on the writer thread, commit
/// the writer thread's time on fsync and rename.
pub static STAGE_TIMES: StageTimes = StageTimes::new();

/// Nanosecond counters per stage; see [`STAGE_TIMES`].
#[derive(Debug)]
pub struct StageTimes {
    draw: AtomicU64,
    render: AtomicU64,
    labels: AtomicU64,
    writer_wait: AtomicU64,
    encode: AtomicU64,
    write: AtomicU64,
    commit: AtomicU64,
}

/// A reading of [`StageTimes`].
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StageReading {
    /// Sampling, the forward pass (skinning) and the pre-render tests, including redraws.
    pub draw: Duration,
    /// Frame preparation, rendering and readback.
    pub render: Duration,
    /// The distortion image, tau and bounding box of each rendered frame (main thread).
    pub labels: Duration,
    /// The main thread blocked on the writer thread's previous batch.
    pub writer_wait: Duration,
    /// PNG and EXR encoding.
    pub encode: Duration,
    /// Hashing and writing under the temporary names.
    pub write: Duration,
    /// fsync and rename of the staged files (writer thread).
    pub commit: Duration,
}

impl StageTimes {
    const fn new() -> Self {
        StageTimes {
            draw: AtomicU64::new(0),
            render: AtomicU64::new(0),
            labels: AtomicU64::new(0),
            writer_wait: AtomicU64::new(0),
            encode: AtomicU64::new(0),
            write: AtomicU64::new(0),
            commit: AtomicU64::new(0),
        }
    }

    /// The totals so far; subtract two readings to time one run.
    pub fn read(&self) -> StageReading {
        let get = |c: &AtomicU64| Duration::from_nanos(c.load(Ordering::Relaxed));
        StageReading {
            draw: get(&self.draw),
            render: get(&self.render),
            labels: get(&self.labels),
            writer_wait: get(&self.writer_wait),
            encode: get(&self.encode),
            write: get(&self.write),
            commit: get(&self.commit),
        }
    }

    fn add(counter: &AtomicU64, since: Instant) {
        counter.fetch_add(since.elapsed().as_nanos() as u64, Ordering::Relaxed);
    }
}

impl std::ops::Sub for StageReading {
    type Output = StageReading;
    /// The time between two readings (saturating, so a reading taken out of order gives zero).
    fn sub(self, earlier: StageReading) -> StageReading {
        StageReading {
            draw: self.draw.saturating_sub(earlier.draw),
            render: self.render.saturating_sub(earlier.render),
            labels: self.labels.saturating_sub(earlier.labels),
            writer_wait: self.writer_wait.saturating_sub(earlier.writer_wait),
            encode: self.encode.saturating_sub(earlier.encode),
            write: self.write.saturating_sub(earlier.write),
            commit: self.commit.saturating_sub(earlier.commit),
        }
    }
}

/// What a dataset is made from.
pub struct Inputs<'a> {
    /// The resolved recipe, with command-line overrides (seed, counts) already applied.
    pub recipe: &'a Recipe,
    pub model: &'a BodyModel,
    pub body: BodyInfo,
    pub poses: &'a dyn PoseProvider,
    pub environments: &'a EnvironmentLibrary,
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
    pub splits: Vec<&'static str>,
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
        "{dir} holds a pdhuman dataset made with a different {field}; choose another directory, or pass --force to overwrite it"
    )]
    DifferentDataset { dir: PathBuf, field: &'static str },
    #[error(
        "{dir} already holds this dataset ({state}); pass --resume to continue or verify it, or --force to regenerate it"
    )]
    Exists { dir: PathBuf, state: &'static str },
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
    Manifest(#[from] crate::manifest::ManifestError),
    #[error("{split} sample {index}: {source}")]
    Draw {
        split: String,
        index: u64,
        source: DrawError,
    },
    #[error("background of {split} sample {index}: {source}")]
    Background {
        split: String,
        index: u64,
        source: pdhuman_render::BackgroundError,
    },
    #[error("rendering {split} sample {index}: {source}")]
    Render {
        split: String,
        index: u64,
        source: pdhuman_render::RenderError,
    },
    #[error("camera of {split} sample {index}: {source}")]
    Camera {
        split: String,
        index: u64,
        source: pdhuman_camera::CameraError,
    },
    #[error("finishing the dataset: {0}")]
    Finish(#[from] crate::finish::FinishError),
}

/// What a finished run made.
#[derive(Debug, Clone)]
pub struct Summary {
    pub manifest: DatasetManifest,
}

/// Runs the generator. With `renderer = None` only records are made (`--records-only`).
pub fn generate(
    inputs: &Inputs,
    options: &RunOptions,
    mut renderer: Option<&mut Renderer>,
) -> Result<Summary, GenerateError> {
    let mut manifest = initial_manifest(inputs, options, renderer.as_deref())?;
    prepare_directory(&options.out_dir, &manifest, options)?;
    let lock = lock_directory(&options.out_dir)?;
    // Whatever an interrupted run left half-written is never part of a dataset.
    crate::journal::remove_temp_files(&options.out_dir)?;
    write_manifest(&options.out_dir, &manifest)?;

    let cameras = CameraSampler::new(&inputs.recipe.camera.ranges).map_err(|source| {
        GenerateError::Camera {
            split: String::new(),
            index: 0,
            source,
        }
    })?;
    for &split in &options.splits {
        let summary = run_split(inputs, options, &cameras, split, renderer.as_deref_mut())?;
        manifest.splits.insert(split.to_string(), summary);
        write_manifest(&options.out_dir, &manifest)?;
    }
    crate::finish::finish_dataset(&options.out_dir, &mut manifest)?;
    // A finished dataset holds only the contract's files; the lock goes with the run.
    let lock_path = options.out_dir.join(layout::LOCK_FILE);
    fs::remove_file(&lock_path).map_err(|source| GenerateError::Io {
        path: lock_path,
        source,
    })?;
    drop(lock);
    Ok(Summary { manifest })
}

fn split_spec<'r>(recipe: &'r Recipe, split: &str) -> &'r SplitSpec {
    if split == "test" {
        &recipe.splits.test
    } else {
        &recipe.splits.train
    }
}

fn initial_manifest(
    inputs: &Inputs,
    options: &RunOptions,
    renderer: Option<&Renderer>,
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
                rejections: BTreeMap::new(),
            };
            (split.to_string(), summary)
        })
        .collect();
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
            })
            .chain(inputs.environments.backgrounds().iter().map(|b| AssetInfo {
                kind: "background".into(),
                id: b.id.clone(),
                sha256: b.sha256.clone(),
            }))
            .collect(),
        renderer: renderer
            .map(|r| serde_json::to_value(r.adapter()).expect("adapter info serialises")),
        shard: (options.shard != Shard::WHOLE).then_some(ShardInfo {
            index: options.shard.index,
            count: options.shard.count,
        }),
        splits,
    })
}

/// Refuses to write over something that is not this dataset, unless forced.
fn prepare_directory(
    dir: &Path,
    manifest: &DatasetManifest,
    options: &RunOptions,
) -> Result<(), GenerateError> {
    let io = |source| GenerateError::Io {
        path: dir.to_path_buf(),
        source,
    };
    if !dir.exists() {
        return fs::create_dir_all(dir).map_err(io);
    }
    if options.force {
        return Ok(());
    }
    // A lock file and half-written temporary files are what a run killed before its first
    // rename leaves behind: such a directory still counts as empty.
    let empty = fs::read_dir(dir).map_err(io)?.all(|e| {
        e.is_ok_and(|e| e.file_name() == layout::LOCK_FILE || files::is_temp_file(&e.path()))
    });
    if empty {
        return Ok(());
    }
    let Some(existing) = DatasetManifest::read(dir)? else {
        return Err(GenerateError::NotEmpty {
            dir: dir.to_path_buf(),
        });
    };
    if let Some(mismatch) = existing.identity_mismatch(manifest) {
        return Err(GenerateError::DifferentDataset {
            dir: dir.to_path_buf(),
            field: mismatch.field,
        });
    }
    if existing.shard != manifest.shard || existing.splits.keys().ne(manifest.splits.keys()) {
        return Err(GenerateError::DifferentDataset {
            dir: dir.to_path_buf(),
            field: "shard or split selection",
        });
    }
    if !options.resume {
        let state = if existing.complete {
            "complete"
        } else {
            "interrupted"
        };
        return Err(GenerateError::Exists {
            dir: dir.to_path_buf(),
            state,
        });
    }
    Ok(())
}

/// Holds an exclusive lock on `DIR/.pdhuman.lock` for the whole run, so a second `generate` on
/// the same directory is refused instead of interleaving its writes. The operating system
/// releases the lock when the process ends, however it ends, so a killed run never leaves a
/// stale lock behind.
fn lock_directory(dir: &Path) -> Result<fs::File, GenerateError> {
    let path = dir.join(layout::LOCK_FILE);
    let io = |source| GenerateError::Io {
        path: path.clone(),
        source,
    };
    let file = fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&path)
        .map_err(io)?;
    match file.try_lock() {
        Ok(()) => Ok(file),
        Err(fs::TryLockError::WouldBlock) => Err(GenerateError::Locked {
            dir: dir.to_path_buf(),
        }),
        Err(fs::TryLockError::Error(source)) => Err(io(source)),
    }
}

fn write_manifest(dir: &Path, manifest: &DatasetManifest) -> Result<(), GenerateError> {
    files::write_atomic(
        &dir.join(layout::DATASET_JSON),
        manifest.to_json().as_bytes(),
    )?;
    Ok(())
}

/// A drawn sample waiting for (or back from) the renderer.
struct Pending<'a> {
    index: u64,
    seed: u64,
    stream: SampleStream<'a>,
    draw: Draw,
    appearance: Appearance,
    /// The photograph cut for this frame (rendered samples with a background only).
    backplate: Option<Backplate>,
}

/// A sample that passed every test, with its images.
struct Accepted<'a> {
    pending: Pending<'a>,
    images: Option<RenderedImages>,
    distortion: Vec<f32>,
    tau: Option<f64>,
    bbox: [f64; 4],
}

fn run_split(
    inputs: &Inputs,
    options: &RunOptions,
    cameras: &CameraSampler,
    split: &'static str,
    mut renderer: Option<&mut Renderer>,
) -> Result<SplitSummary, GenerateError> {
    let recipe = inputs.recipe;
    let spec = split_spec(recipe, split);
    let range = options.shard.range(spec.count);
    let settings = DrawSettings {
        width: recipe.image.width,
        height: recipe.image.height,
        betas_std: recipe.body.betas_std,
        betas_clip: recipe.body.betas_clip,
        near_m: recipe.camera.near_m,
        min_visible_fraction: recipe.camera.min_visible_fraction,
        tau_min: spec.tau_min,
        tau_max: spec.tau_max,
    };
    let journal_path = layout::samples_path(&options.out_dir, split);
    // Only the indices done and the rejection counts stay in memory: the records themselves are
    // in the journal, so memory does not grow with the split.
    let mut done = DoneSamples::default();
    {
        let kept = if options.resume {
            crate::journal::verified_records(&options.out_dir, &journal_path, range)?
        } else {
            BTreeMap::new()
        };
        crate::journal::rewrite(&journal_path, kept.values())?;
        kept.values().for_each(|record| done.add(record));
    }
    let mut journal = crate::journal::Journal::append(&journal_path)?;

    let todo: Vec<u64> = (range[0]..range[1])
        .filter(|i| !done.indices.contains(i))
        .collect();
    let total = range[1] - range[0];
    let mut progress = Progress::new(options.progress, split, total, done.count());

    std::thread::scope(|scope| -> Result<(), GenerateError> {
        // The next batch is drawn while this one renders: one drawn batch waits at most.
        let (drawn, to_render) = std::sync::mpsc::sync_channel(1);
        let records_only = renderer.is_none();
        let settings = &settings;
        scope.spawn(move || {
            for batch in todo.chunks(BATCH_SIZE) {
                let pending = draw_batch(inputs, cameras, settings, split, batch, records_only);
                let failed = pending.is_err();
                // A closed channel means the main thread stopped on an error: stop drawing.
                if drawn.send(pending).is_err() || failed {
                    break;
                }
            }
        });
        let mut writing: Option<
            std::thread::ScopedJoinHandle<Result<Vec<SampleRecord>, GenerateError>>,
        > = None;
        for pending in to_render {
            let pending = pending?;
            let accepted = match renderer.as_deref_mut() {
                Some(renderer) => render_batch(renderer, inputs, split, settings, pending)?,
                None => pending.into_iter().map(records_only_sample).collect(),
            };
            if let Some(handle) = writing.take() {
                let waiting = Instant::now();
                let records = handle.join().expect("writer thread does not panic")?;
                StageTimes::add(&STAGE_TIMES.writer_wait, waiting);
                record_batch(&mut journal, &mut done, records)?;
                progress.update(done.count(), done.rejected());
            }
            let out_dir = options.out_dir.clone();
            writing = Some(scope.spawn(move || write_batch(inputs, &out_dir, split, accepted)));
        }
        if let Some(handle) = writing.take() {
            let records = handle.join().expect("writer thread does not panic")?;
            record_batch(&mut journal, &mut done, records)?;
            progress.update(done.count(), done.rejected());
        }
        Ok(())
    })?;
    progress.finish();
    drop(journal);
    crate::journal::sort_by_index(&journal_path)?;
    Ok(SplitSummary {
        count: spec.count,
        range,
        done: done.count(),
        rejections: done.rejections,
    })
}

/// What the journal of a split holds, without the records: their indices and the draws they
/// rejected, by reason.
#[derive(Default)]
struct DoneSamples {
    indices: BTreeSet<u64>,
    rejections: BTreeMap<String, u64>,
}

impl DoneSamples {
    fn add(&mut self, record: &SampleRecord) {
        self.indices.insert(record.index);
        for (reason, n) in &record.rejections {
            *self.rejections.entry(reason.clone()).or_insert(0) += n;
        }
    }

    fn count(&self) -> u64 {
        self.indices.len() as u64
    }

    fn rejected(&self) -> u64 {
        self.rejections.values().sum()
    }
}

/// Appends a finished batch to the journal and makes it durable.
fn record_batch(
    journal: &mut crate::journal::Journal,
    done: &mut DoneSamples,
    records: Vec<SampleRecord>,
) -> Result<(), GenerateError> {
    for record in &records {
        journal.push(record)?;
        done.add(record);
    }
    journal.flush()
}

fn draw_batch<'a>(
    inputs: &'a Inputs,
    cameras: &'a CameraSampler,
    settings: &'a DrawSettings,
    split: &'static str,
    batch: &[u64],
    records_only: bool,
) -> Result<Vec<Pending<'a>>, GenerateError> {
    batch
        .par_iter()
        .map(|&index| {
            let started = Instant::now();
            let seed = sample_seed(inputs.recipe.seed, split, index);
            let mut stream = SampleStream::new(inputs.model, cameras, inputs.poses, settings, seed);
            let draw = stream
                .next_draw(records_only)
                .map_err(|source| GenerateError::Draw {
                    split: split.into(),
                    index,
                    source,
                })?;
            let (appearance, backplate) =
                draw_look(inputs, &mut stream, records_only, split, index)?;
            StageTimes::add(&STAGE_TIMES.draw, started);
            Ok(Pending {
                index,
                seed,
                stream,
                draw,
                appearance,
                backplate,
            })
        })
        .collect()
}

/// Draws a sample's appearance (after its camera, from its stream) and, when the sample is
/// rendered with a photograph behind it, cuts the photograph's backplate.
fn draw_look(
    inputs: &Inputs,
    stream: &mut SampleStream,
    records_only: bool,
    split: &str,
    index: u64,
) -> Result<(Appearance, Option<Backplate>), GenerateError> {
    let spec = &inputs.recipe.appearance;
    let backgrounds = inputs.environments.backgrounds();
    let settings = AppearanceSettings {
        environment_count: inputs.environments.len(),
        background_count: backgrounds.len(),
        background_probability: spec.background_probability,
        clothing: spec.clothing,
    };
    let appearance = draw_appearance(stream.rng(), &settings);
    let backplate = match (&appearance.background, records_only) {
        (Some(choice), false) => {
            let image = &inputs.recipe.image;
            let photo = backgrounds
                .get(choice.index)
                .expect("drawn photograph indices are below the library's size");
            let plate = photo
                .backplate(image.width, image.height, &choice.view())
                .map_err(|source| GenerateError::Background {
                    split: split.into(),
                    index,
                    source,
                })?;
            Some(plate)
        }
        _ => None,
    };
    Ok((appearance, backplate))
}

fn records_only_sample(pending: Pending) -> Accepted {
    let bbox = pending.draw.figures.projected_bbox.unwrap_or([0.0; 4]);
    Accepted {
        pending,
        images: None,
        distortion: Vec::new(),
        tau: None,
        bbox,
    }
}

fn frame_input<'v>(
    pending: &'v Pending,
    vertices: &'v [[f32; 3]],
    clothing: Option<&'v Clothing>,
) -> FrameInput<'v> {
    let camera = &pending.draw.camera;
    let r = camera.rotation;
    let a = &pending.appearance;
    FrameInput {
        vertices_cam: vertices,
        fx: camera.intrinsics.fx as f32,
        fy: camera.intrinsics.fy as f32,
        cx: camera.intrinsics.cx as f32,
        cy: camera.intrinsics.cy as f32,
        camera_to_world: std::array::from_fn(|i| std::array::from_fn(|j| r[j][i] as f32)),
        environment: a.environment,
        environment_rotation_deg: a.environment_rotation_deg as f32,
        exposure: a.exposure as f32,
        skin_tone: a.skin_tone.map(|c| c as f32),
        roughness: a.roughness as f32,
        clothing,
        backplate: pending.backplate.as_ref(),
        light_tint: light_tint(pending.backplate.as_ref()).map(|c| c as f32),
    }
}

/// Renders every sample of the batch, redrawing those whose images fail a test, until all pass.
/// Each finished frame is tested while the next ones render.
fn render_batch<'a>(
    renderer: &mut Renderer,
    inputs: &Inputs,
    split: &'static str,
    settings: &DrawSettings,
    mut queue: Vec<Pending<'a>>,
) -> Result<Vec<Accepted<'a>>, GenerateError> {
    let render_err = |index, source| GenerateError::Render {
        split: split.into(),
        index,
        source,
    };
    let mut accepted = Vec::with_capacity(queue.len());
    let mut in_flight: BTreeMap<u64, Pending<'a>> = BTreeMap::new();
    let mut test = |tag, images, queue: &mut Vec<Pending<'a>>, in_flight: &mut BTreeMap<_, _>| {
        let pending = in_flight
            .remove(&tag)
            .expect("the renderer returns the tags it was given");
        test_frame(
            inputs,
            split,
            settings,
            pending,
            images,
            &mut accepted,
            queue,
        )
    };
    while !queue.is_empty() {
        for pending in std::mem::take(&mut queue) {
            let rendering = Instant::now();
            let vertices: Vec<[f32; 3]> = pending
                .draw
                .vertices_cam
                .iter()
                .map(|p| p.map(|c| c as f32))
                .collect();
            let clothing = pending.appearance.clothing();
            renderer
                .submit(
                    &frame_input(&pending, &vertices, clothing.as_ref()),
                    pending.index,
                )
                .map_err(|source| render_err(pending.index, source))?;
            StageTimes::add(&STAGE_TIMES.render, rendering);
            in_flight.insert(pending.index, pending);
            while let Some((tag, images)) = renderer.take_finished() {
                test(tag, images, &mut queue, &mut in_flight)?;
            }
        }
        loop {
            let rendering = Instant::now();
            let finished = renderer.collect().map_err(|source| render_err(0, source))?;
            StageTimes::add(&STAGE_TIMES.render, rendering);
            let Some((tag, images)) = finished else { break };
            test(tag, images, &mut queue, &mut in_flight)?;
        }
    }
    accepted.sort_by_key(|a| a.pending.index);
    Ok(accepted)
}

/// The image tests of one rendered frame: an accepted sample joins `accepted`, a rejected one is
/// redrawn from its stream and joins `queue` to be rendered again.
fn test_frame<'a>(
    inputs: &Inputs,
    split: &'static str,
    settings: &DrawSettings,
    mut pending: Pending<'a>,
    images: RenderedImages,
    accepted: &mut Vec<Accepted<'a>>,
    queue: &mut Vec<Pending<'a>>,
) -> Result<(), GenerateError> {
    let testing = Instant::now();
    let t_z = pending.draw.t_z();
    let distortion = labels::distortion_image(&images.depth, t_z);
    let tau = f64::from(labels::tau(&distortion));
    let verdict = match labels::body_bbox(&images.depth, images.width) {
        None => Err(Rejection::EmptyImage),
        Some(_) if !(settings.tau_min..settings.tau_max).contains(&tau) => Err(Rejection::Tau),
        Some(bbox) => Ok(bbox),
    };
    StageTimes::add(&STAGE_TIMES.labels, testing);
    match verdict {
        Ok(bbox) => accepted.push(Accepted {
            pending,
            images: Some(images),
            distortion,
            tau: Some(tau),
            bbox,
        }),
        Err(reason) => {
            let redrawing = Instant::now();
            pending.stream.reject(reason);
            let index = pending.index;
            pending.draw =
                pending
                    .stream
                    .next_draw(false)
                    .map_err(|source| GenerateError::Draw {
                        split: split.into(),
                        index,
                        source,
                    })?;
            (pending.appearance, pending.backplate) =
                draw_look(inputs, &mut pending.stream, false, split, index)?;
            StageTimes::add(&STAGE_TIMES.draw, redrawing);
            queue.push(pending);
        }
    }
    Ok(())
}

/// Encodes and stages a batch's files on the rayon workers, then commits them (fsync and rename)
/// on this thread, whose waits leave the workers' cores to the other stages. Returns the
/// records once every file is in place; on an error, the files not yet committed are removed.
fn write_batch(
    inputs: &Inputs,
    out_dir: &Path,
    split: &'static str,
    batch: Vec<Accepted>,
) -> Result<Vec<SampleRecord>, GenerateError> {
    let finished: Vec<(SampleRecord, Vec<files::StagedFile>)> = batch
        .into_par_iter()
        .map(|accepted| finish_sample(inputs, out_dir, split, accepted))
        .collect::<Result<_, _>>()?;
    let committing = Instant::now();
    let mut records = Vec::with_capacity(finished.len());
    for (record, staged) in finished {
        for file in staged {
            file.commit()?;
        }
        records.push(record);
    }
    StageTimes::add(&STAGE_TIMES.commit, committing);
    Ok(records)
}

/// Labels, staged files and the record of one accepted sample.
fn finish_sample(
    inputs: &Inputs,
    out_dir: &Path,
    split: &'static str,
    accepted: Accepted,
) -> Result<(SampleRecord, Vec<files::StagedFile>), GenerateError> {
    let Accepted {
        pending,
        images,
        distortion,
        tau,
        bbox,
    } = accepted;
    let recipe = inputs.recipe;
    let draw = &pending.draw;
    let camera = &draw.camera;
    let intrinsics = &camera.intrinsics;
    let id = sample_id(pending.index);
    let camera_err = |source| GenerateError::Camera {
        split: split.into(),
        index: pending.index,
        source,
    };
    let crop = CropBox::around_bbox(bbox, 1.0).map_err(camera_err)?;
    let weak = WeakPerspective::new(intrinsics, draw.t_z(), crop).map_err(camera_err)?;
    let joints2d: Vec<[f64; 2]> = draw
        .joints_cam
        .iter()
        .map(|&j| {
            intrinsics
                .project(j)
                .expect("drawing rejects joints behind the near plane")
        })
        .collect();
    let joints_visible = match &images {
        Some(images) => labels::joints_visible(&draw.joints_cam, intrinsics, &images.depth),
        None => draw
            .joints_cam
            .iter()
            .map(|&j| labels::in_frame(intrinsics, j).is_some())
            .collect(),
    };
    let (files, staged) = match &images {
        Some(images) => {
            let (files, staged) = write_images(out_dir, split, &id, images, &distortion, recipe)?;
            (Some(files), staged)
        }
        None => (None, Vec::new()),
    };
    let a = &pending.appearance;
    let environment = inputs
        .environments
        .get(a.environment)
        .map(|e| e.id.clone())
        .unwrap_or_default();
    let record = SampleRecord {
        id,
        split: split.to_string(),
        index: pending.index,
        seed: pending.seed,
        files,
        image_size: [recipe.image.width, recipe.image.height],
        camera: CameraRecord::from(camera),
        body: BodyRecord {
            model_sha256: inputs.body.sha256.clone(),
            gender: recipe.body.gender.to_string(),
            betas: draw.betas.clone(),
            global_orient: draw.params_cam.global_orient,
            body_pose: draw.params_cam.body_pose.to_vec(),
            transl: draw.params_cam.transl,
            global_orient_world: draw.pose.global_orient,
            transl_world: draw.transl_world,
            pose_source: draw.pose.source.clone(),
        },
        pelvis_cam: draw.joints_cam[0],
        t_z: draw.t_z(),
        transl_z: draw.params_cam.transl[2],
        joints3d_cam: draw.joints_cam.to_vec(),
        joints2d,
        joints_visible,
        bbox_xywh: bbox,
        weak_perspective: WeakPerspectiveRecord::from(&weak),
        tau,
        tau_vertices: draw.figures.tau_vertices,
        min_depth_m: draw.figures.min_depth_m,
        visible_vertex_fraction: draw.figures.visible_vertex_fraction,
        truncated: draw.figures.visible_vertex_fraction < 1.0,
        appearance: AppearanceRecord {
            environment,
            environment_rotation_deg: a.environment_rotation_deg,
            exposure: a.exposure,
            skin_tone_position: a.skin_tone_position,
            skin_tone: a.skin_tone,
            roughness: a.roughness,
            background: a.background.map(|b| BackgroundRecord {
                id: inputs
                    .environments
                    .backgrounds()
                    .get(b.index)
                    .map(|p| p.id.clone())
                    .unwrap_or_default(),
                zoom: b.zoom,
                centre: b.centre,
                mirrored: b.mirrored,
            }),
            light_tint: (images.is_some() || a.background.is_none())
                .then(|| light_tint(pending.backplate.as_ref())),
            clothing: a.outfit.clone(),
            hair: a.hair.clone(),
        },
        rejections: pending
            .stream
            .rejections
            .iter()
            .map(|(k, v)| (k.to_string(), *v))
            .collect(),
    };
    Ok((record, staged))
}

/// Encodes the four images, stages them (see [`files::stage`]) and returns their references and
/// the staged files, which the caller commits.
fn write_images(
    out_dir: &Path,
    split: &str,
    id: &str,
    images: &RenderedImages,
    distortion: &[f32],
    recipe: &Recipe,
) -> Result<(SampleFiles, Vec<files::StagedFile>), GenerateError> {
    let (w, h) = (images.width, images.height);
    let encoding = Instant::now();
    let (rgb_bytes, rgb_ext) = match recipe.image.rgb_format {
        RgbFormat::Png => (files::encode_rgb_png(&images.rgb, w, h)?, "png"),
        RgbFormat::Jpeg => (
            files::encode_rgb_jpeg(&images.rgb, w, h, recipe.image.jpeg_quality)?,
            "jpg",
        ),
    };
    let encoded = [
        (ImageKind::Rgb, rgb_ext, rgb_bytes),
        (
            ImageKind::Iuv,
            "png",
            files::encode_iuv_png(&images.part, &images.uv, w, h)?,
        ),
        (
            ImageKind::Depth,
            "exr",
            files::encode_exr_channel(&images.depth, w, h, "Z")?,
        ),
        (
            ImageKind::Distortion,
            "exr",
            files::encode_exr_channel(distortion, w, h, "Y")?,
        ),
    ];
    StageTimes::add(&STAGE_TIMES.encode, encoding);
    let writing = Instant::now();
    let mut refs = Vec::with_capacity(4);
    let mut staged = Vec::with_capacity(4);
    for (kind, ext, bytes) in encoded {
        let path = layout::image_path(split, kind, id, ext);
        staged.push(files::stage(&out_dir.join(&path), &bytes)?);
        refs.push(FileRef {
            path,
            sha256: files::sha256_hex(&bytes),
        });
    }
    StageTimes::add(&STAGE_TIMES.write, writing);
    let [rgb, iuv, depth, distortion] =
        <[FileRef; 4]>::try_from(refs).expect("four images were written");
    Ok((
        SampleFiles {
            rgb,
            iuv,
            depth,
            distortion,
        },
        staged,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stage_readings_subtract_per_stage_and_saturate() {
        let ms = Duration::from_millis;
        let later = StageReading {
            draw: ms(5),
            render: ms(40),
            labels: ms(4),
            writer_wait: ms(1),
            encode: ms(7),
            write: ms(3),
            commit: ms(6),
        };
        let earlier = StageReading {
            draw: ms(2),
            render: ms(10),
            labels: ms(1),
            writer_wait: ms(1),
            encode: ms(9),
            write: ms(3),
            commit: ms(2),
        };
        let expected = StageReading {
            draw: ms(3),
            render: ms(30),
            labels: ms(3),
            writer_wait: ms(0),
            encode: ms(0),
            write: ms(0),
            commit: ms(4),
        };
        assert_eq!(later - earlier, expected);
    }

    #[test]
    fn stage_counters_accumulate_elapsed_time() {
        let counters = StageTimes::new();
        let since = Instant::now() - Duration::from_millis(20);
        StageTimes::add(&counters.encode, since);
        StageTimes::add(&counters.encode, since);
        let reading = counters.read();
        assert!(reading.encode >= Duration::from_millis(40), "{reading:?}");
        assert_eq!(
            (reading.draw, reading.render, reading.write),
            (Duration::ZERO, Duration::ZERO, Duration::ZERO)
        );
    }
}
