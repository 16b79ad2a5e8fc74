//! `pdhuman merge`: joins the directories made by `generate --shard K/N` into one dataset.
//!
//! The shards must come from the same recipe, seed, body model, renderer and generator, and
//! together cover every index of every split exactly once. Records are concatenated in index
//! order, images copied, and the derived files rebuilt by the same code a single run uses, so
//! the result is byte-identical to generating everything at once.

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};

use crate::diff::{Difference, Differences};
use crate::files::{self, FileError};
use crate::finish::{FinishError, finish_dataset, read_records};
use crate::layout;
use crate::manifest::{DatasetManifest, ManifestError, SplitSummary};
use crate::record::SampleRecord;
use crate::split::Split;

#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum MergeError {
    #[error("nothing to merge: give the shard directories to join")]
    NoShards,
    #[error("{dir} holds no pdhuman dataset (no dataset.json)")]
    NotADataset { dir: PathBuf },
    #[error("{dir} is an interrupted run; finish it with `pdhuman generate ... --resume` first")]
    Incomplete { dir: PathBuf },
    #[error(
        "{dir} and {first} differ in {}; only shards of one dataset can be merged. What differs ({first} vs {dir}):{differences}",
        differences.summary()
    )]
    Different {
        dir: PathBuf,
        first: PathBuf,
        differences: Differences,
    },
    #[error("the shards do not cover the {split} split exactly once: {problem}")]
    Coverage { split: Split, problem: String },
    #[error("{dir} is not empty; merge into a new or empty directory")]
    OutputNotEmpty { dir: PathBuf },
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error(transparent)]
    Manifest(#[from] ManifestError),
    #[error(transparent)]
    Finish(#[from] FinishError),
    #[error(transparent)]
    File(#[from] FileError),
}

/// Merges `shards` into `out` and returns the merged `dataset.json`.
pub fn merge(out: &Path, shards: &[PathBuf]) -> Result<DatasetManifest, MergeError> {
    let first_dir = shards.first().ok_or(MergeError::NoShards)?;
    let mut manifests = Vec::with_capacity(shards.len());
    for dir in shards {
        let manifest = DatasetManifest::read(dir)?
            .ok_or_else(|| MergeError::NotADataset { dir: dir.clone() })?;
        if !manifest.complete {
            return Err(MergeError::Incomplete { dir: dir.clone() });
        }
        manifests.push(manifest);
    }
    let first = &manifests[0];
    for (dir, manifest) in shards.iter().zip(&manifests).skip(1) {
        let mut differences = first.identity_differences(manifest);
        if manifest.splits.keys().ne(first.splits.keys()) {
            let names = |m: &DatasetManifest| {
                format!(
                    "{:?}",
                    m.splits.keys().map(|s| s.name()).collect::<Vec<_>>()
                )
            };
            differences
                .0
                .push(Difference::new("splits", names(first), names(manifest)));
        }
        if !differences.is_empty() {
            return Err(MergeError::Different {
                dir: dir.clone(),
                first: first_dir.clone(),
                differences,
            });
        }
    }

    let mut splits = BTreeMap::new();
    for (&split, summary) in &first.splits {
        let mut parts: Vec<(&Path, &SplitSummary)> = shards
            .iter()
            .zip(&manifests)
            .map(|(d, m)| (d.as_path(), &m.splits[&split]))
            .collect();
        parts.sort_by_key(|(_, s)| s.range);
        let mut next = 0;
        for (dir, s) in &parts {
            if s.range[0] != next {
                let problem = if s.range[0] < next {
                    format!("{} repeats indices from {}", dir.display(), s.range[0])
                } else {
                    format!("indices {next}..{} are in no shard", s.range[0])
                };
                return Err(MergeError::Coverage { split, problem });
            }
            next = s.range[1];
        }
        if next != summary.count {
            return Err(MergeError::Coverage {
                split,
                problem: format!("indices {next}..{} are in no shard", summary.count),
            });
        }
        let mut rejections = BTreeMap::new();
        for (_, s) in &parts {
            for (reason, n) in &s.rejections {
                *rejections.entry(reason.clone()).or_insert(0) += n;
            }
        }
        let done = parts.iter().map(|(_, s)| s.done).sum();
        splits.insert(
            split,
            (
                parts
                    .iter()
                    .map(|(d, _)| d.to_path_buf())
                    .collect::<Vec<_>>(),
                SplitSummary {
                    count: summary.count,
                    range: [0, summary.count],
                    done,
                    rejections,
                },
            ),
        );
    }

    prepare_output(out)?;
    let mut merged = first.clone();
    merged.shard = None;
    merged.complete = false;
    for (split, (dirs, summary)) in splits {
        let mut records: Vec<SampleRecord> = Vec::new();
        for dir in &dirs {
            let shard_records = read_records(dir, split)?;
            copy_files(dir, out, &shard_records)?;
            records.extend(shard_records);
        }
        crate::journal::rewrite(&layout::samples_path(out, split), records.iter())?;
        merged.splits.insert(split, summary);
    }
    finish_dataset(out, &mut merged)?;
    Ok(merged)
}

fn prepare_output(out: &Path) -> Result<(), MergeError> {
    let io = |source| MergeError::Io {
        path: out.to_path_buf(),
        source,
    };
    if out.exists() {
        if fs::read_dir(out).map_err(io)?.next().is_some() {
            return Err(MergeError::OutputNotEmpty {
                dir: out.to_path_buf(),
            });
        }
    } else {
        fs::create_dir_all(out).map_err(io)?;
    }
    Ok(())
}

/// Copies a shard's image files (tmp + rename, like every other write).
fn copy_files(from: &Path, to: &Path, records: &[SampleRecord]) -> Result<(), MergeError> {
    for file in records
        .iter()
        .filter_map(|r| r.files.as_ref())
        .flat_map(|f| f.all())
    {
        let source = from.join(&file.path);
        let bytes = fs::read(&source).map_err(|e| MergeError::Io {
            path: source.clone(),
            source: e,
        })?;
        files::write_atomic(&to.join(&file.path), &bytes)?;
    }
    Ok(())
}
