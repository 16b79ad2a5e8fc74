//! The first stage: make sure the output directory may be written, and hold it for the run.

use std::fs;
use std::path::Path;

use pdhuman_format::diff::Difference;
use pdhuman_format::files;
use pdhuman_format::layout;
use pdhuman_format::manifest::{DatasetManifest, ShardInfo};

use super::{GenerateError, RunOptions};

/// Refuses to write over something that is not this dataset, unless forced. Returns the
/// dataset already there, if any, whose splits this run keeps.
///
/// Splits may be built one after another (`--split test`, then `--split train`): a split the
/// directory does not hold yet is new work, while one it holds is only continued with
/// `--resume`, so a finished split is never redone by accident.
pub(super) fn prepare_directory(
    dir: &Path,
    manifest: &DatasetManifest,
    options: &RunOptions,
) -> Result<Option<DatasetManifest>, GenerateError> {
    let io = |source| GenerateError::Io {
        path: dir.to_path_buf(),
        source,
    };
    if !dir.exists() {
        fs::create_dir_all(dir).map_err(io)?;
        return Ok(None);
    }
    if options.force {
        return Ok(None);
    }
    // A lock file and half-written temporary files are what a run killed before its first
    // rename leaves behind: such a directory still counts as empty.
    let empty = fs::read_dir(dir).map_err(io)?.all(|e| {
        e.is_ok_and(|e| e.file_name() == layout::LOCK_FILE || files::is_temp_file(&e.path()))
    });
    if empty {
        return Ok(None);
    }
    let Some(existing) = DatasetManifest::read(dir)? else {
        return Err(GenerateError::NotEmpty {
            dir: dir.to_path_buf(),
        });
    };
    let mut differences = existing.identity_differences(manifest);
    if existing.shard != manifest.shard {
        let shard = |s: Option<ShardInfo>| {
            s.map_or("none (the whole dataset)".to_string(), |s| {
                format!("{}/{}", s.index, s.count)
            })
        };
        differences.0.push(Difference::new(
            "shard",
            shard(existing.shard),
            shard(manifest.shard),
        ));
    }
    if !differences.is_empty() {
        return Err(GenerateError::DifferentDataset {
            dir: dir.to_path_buf(),
            differences,
        });
    }
    let repeated = manifest
        .splits
        .keys()
        .find_map(|split| existing.splits.get_key_value(split));
    if let Some((&split, held)) = repeated
        && !options.resume
    {
        let state = if held.is_complete() {
            "complete"
        } else {
            "interrupted"
        };
        return Err(GenerateError::Exists {
            dir: dir.to_path_buf(),
            split,
            state,
        });
    }
    Ok(Some(existing))
}

/// Holds an exclusive lock on `DIR/.pdhuman.lock` for the whole run, so a second `generate` on
/// the same directory is refused instead of interleaving its writes. The operating system
/// releases the lock when the process ends, however it ends, so a killed run never leaves a
/// stale lock behind.
pub(super) fn lock_directory(dir: &Path) -> Result<fs::File, GenerateError> {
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

/// Ends the run's hold on `dir`: a finished dataset holds only the contract's files, so the
/// lock file goes with the run.
pub(super) fn unlock_directory(dir: &Path, lock: fs::File) -> Result<(), GenerateError> {
    let lock_path = dir.join(layout::LOCK_FILE);
    fs::remove_file(&lock_path).map_err(|source| GenerateError::Io {
        path: lock_path,
        source,
    })?;
    drop(lock);
    Ok(())
}
