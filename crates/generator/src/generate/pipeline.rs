//! One split through the stages: a drawing thread draws the next batch while the main thread
//! renders and tests this one and a writing thread writes and commits the previous one.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;
use std::time::Instant;

use pdhuman_camera::CameraSampler;
use pdhuman_format::Split;
use pdhuman_format::journal::{self, Journal};
use pdhuman_format::layout;
use pdhuman_format::manifest::SplitSummary;
use pdhuman_format::record::SampleRecord;
use pdhuman_render::ImageFilter;

use crate::progress::Progress;
use crate::sample::DrawSettings;

use super::draw::draw_batch;
use super::render::{FrameRenderer, render_batch};
use super::test::Accepted;
use super::timing::{Stage, StageClock};
use super::write::write_batch;
use super::{BATCH_SIZE, GenerateError, Inputs, RunOptions};

/// What every stage of one split's run reads.
pub(super) struct SplitRun<'a> {
    pub inputs: &'a Inputs<'a>,
    pub cameras: &'a CameraSampler,
    pub settings: DrawSettings,
    pub split: Split,
    /// No renderer: records only, with the tau filter on the vertices.
    pub records_only: bool,
    pub out_dir: &'a Path,
    pub clock: &'a StageClock,
    /// What each rendered image still needs before it is encoded (FXAA, or nothing), applied by
    /// the writer on the encode workers.
    pub image_filter: ImageFilter,
}

impl<'a> SplitRun<'a> {
    pub(super) fn new(
        inputs: &'a Inputs<'a>,
        cameras: &'a CameraSampler,
        split: Split,
        records_only: bool,
        out_dir: &'a Path,
        clock: &'a StageClock,
        image_filter: ImageFilter,
    ) -> Self {
        let recipe = inputs.recipe;
        let spec = super::split_spec(recipe, split);
        let settings = DrawSettings::of(recipe, spec);
        SplitRun {
            inputs,
            cameras,
            settings,
            split,
            records_only,
            out_dir,
            clock,
            image_filter,
        }
    }
}

/// Makes the samples of `run`'s split that the journal does not already hold (on resume), and
/// leaves the journal in index order.
pub(super) fn run_split(
    run: &SplitRun,
    options: &RunOptions,
    mut renderer: Option<&mut (dyn FrameRenderer + '_)>,
) -> Result<SplitSummary, GenerateError> {
    let split = run.split;
    let count = super::split_spec(run.inputs.recipe, split).count;
    let range = options.shard.range(count);
    let journal_path = layout::samples_path(run.out_dir, split);
    // Only the indices done and the rejection counts stay in memory: the records themselves are
    // in the journal, so memory does not grow with the split.
    let mut done = DoneSamples::default();
    {
        let kept = if options.resume {
            journal::verified_records(run.out_dir, &journal_path, range)?
        } else {
            BTreeMap::new()
        };
        journal::rewrite(&journal_path, kept.values())?;
        kept.values().for_each(|record| done.add(record));
    }
    let mut journal = Journal::append(&journal_path)?;

    let todo: Vec<u64> = (range[0]..range[1])
        .filter(|i| !done.indices.contains(i))
        .collect();
    let total = range[1] - range[0];
    let mut progress = Progress::new(options.progress, split.name(), total, done.count());

    std::thread::scope(|scope| -> Result<(), GenerateError> {
        // The next batch is drawn while this one renders: one drawn batch waits at most.
        let (drawn, to_render) = std::sync::mpsc::sync_channel(1);
        scope.spawn(move || {
            for batch in todo.chunks(BATCH_SIZE) {
                let pending = draw_batch(run, batch);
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
                Some(renderer) => render_batch(renderer, run, pending)?,
                None => pending.into_iter().map(Accepted::without_images).collect(),
            };
            if let Some(handle) = writing.take() {
                let waiting = Instant::now();
                let records = handle.join().expect("writer thread does not panic")?;
                run.clock.add(Stage::WriterWait, waiting);
                record_batch(&mut journal, &mut done, records)?;
                progress.update(done.count(), done.rejected());
            }
            writing = Some(scope.spawn(move || write_batch(run, accepted)));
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
    journal::sort_by_index(&journal_path)?;
    Ok(SplitSummary {
        count,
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
    journal: &mut Journal,
    done: &mut DoneSamples,
    records: Vec<SampleRecord>,
) -> Result<(), GenerateError> {
    for record in &records {
        journal.push(record)?;
        done.add(record);
    }
    Ok(journal.flush()?)
}
