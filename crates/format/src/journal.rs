//! `samples/{split}.jsonl` as a crash-safe journal.
//!
//! During a run, finished samples are appended (one JSON line each, flushed and synced per
//! batch); a crash can at worst leave a truncated last line. On resume the journal is read back,
//! records whose files no longer match their sha256 are dropped (and so regenerated), and the
//! journal is rewritten atomically in index order; when the split is done, the records that run
//! appended are sorted in among them ([`sort_by_index`]) without holding the records in memory.

use std::collections::BTreeMap;
use std::fs;
use std::io::{BufRead, BufReader, BufWriter, Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use crate::files::{self, FileError, sha256_hex};
use crate::record::SampleRecord;

/// Why a journal could not be read, written or sorted.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum JournalError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: line {line} is not a sample record: {source}")]
    NotARecord {
        path: PathBuf,
        line: usize,
        source: serde_json::Error,
    },
    #[error(transparent)]
    File(#[from] FileError),
}

/// An open journal, appending.
pub struct Journal {
    path: PathBuf,
    out: BufWriter<fs::File>,
}

impl Journal {
    pub fn append(path: &Path) -> Result<Self, JournalError> {
        let io = |source| JournalError::Io {
            path: path.to_path_buf(),
            source,
        };
        if let Some(parent) = path.parent() {
            fs::create_dir_all(parent).map_err(io)?;
        }
        let file = fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(path)
            .map_err(io)?;
        Ok(Self {
            path: path.to_path_buf(),
            out: BufWriter::new(file),
        })
    }

    pub fn push(&mut self, record: &SampleRecord) -> Result<(), JournalError> {
        let line = record_line(record);
        self.out
            .write_all(line.as_bytes())
            .map_err(|source| JournalError::Io {
                path: self.path.clone(),
                source,
            })
    }

    /// Makes every pushed record durable.
    pub fn flush(&mut self) -> Result<(), JournalError> {
        let io = |source| JournalError::Io {
            path: self.path.clone(),
            source,
        };
        self.out.flush().map_err(io)?;
        self.out.get_ref().sync_data().map_err(io)
    }
}

/// One record as a journal line.
pub fn record_line(record: &SampleRecord) -> String {
    let mut line =
        serde_json::to_string(record).expect("records are plain data with finite numbers");
    line.push('\n');
    line
}

/// Rewrites the journal to hold exactly `records` (in the order given) atomically.
pub fn rewrite<'r>(
    path: &Path,
    records: impl Iterator<Item = &'r SampleRecord>,
) -> Result<(), FileError> {
    let text: String = records.map(record_line).collect();
    files::write_atomic(path, text.as_bytes())
}

/// Puts the journal's lines in index order, atomically, holding only each line's index and
/// position in memory (24 bytes a sample), so memory stays flat however long the split. A run
/// appends its samples in index order after the records a resume kept, so only a resumed
/// journal is out of order; a sorted one is left untouched. Lines are copied byte for byte.
pub fn sort_by_index(path: &Path) -> Result<(), JournalError> {
    #[derive(serde::Deserialize)]
    struct IndexOnly {
        index: u64,
    }
    let io = |source| JournalError::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut reader = BufReader::new(fs::File::open(path).map_err(io)?);
    // (index, byte offset, length) of every line.
    let mut lines: Vec<(u64, u64, usize)> = Vec::new();
    let mut offset = 0;
    let mut line = String::new();
    loop {
        line.clear();
        let len = reader.read_line(&mut line).map_err(io)?;
        if len == 0 {
            break;
        }
        let index = serde_json::from_str::<IndexOnly>(&line)
            .map_err(|source| JournalError::NotARecord {
                path: path.to_path_buf(),
                line: lines.len() + 1,
                source,
            })?
            .index;
        lines.push((index, offset, len));
        offset += len as u64;
    }
    if lines.is_sorted_by_key(|&(index, ..)| index) {
        return Ok(());
    }
    lines.sort_by_key(|&(index, ..)| index);
    let mut source = reader.into_inner();
    files::write_atomic_with(path, |file| {
        let mut out = BufWriter::new(file);
        let mut bytes = Vec::new();
        for &(_, offset, len) in &lines {
            source.seek(SeekFrom::Start(offset))?;
            bytes.resize(len, 0);
            source.read_exact(&mut bytes)?;
            out.write_all(&bytes)?;
        }
        out.flush()
    })?;
    Ok(())
}

/// Removes the temporary files an interrupted run left behind ([`files::write_atomic`] names
/// them `.NAME.tmp`), so a resumed dataset holds exactly the files of an uninterrupted one.
pub fn remove_temp_files(root: &Path) -> Result<(), JournalError> {
    let mut stack = vec![root.to_path_buf()];
    while let Some(dir) = stack.pop() {
        let io = |source| JournalError::Io {
            path: dir.clone(),
            source,
        };
        for entry in fs::read_dir(&dir).map_err(io)? {
            let path = entry.map_err(io)?.path();
            if path.is_dir() {
                stack.push(path);
            } else if files::is_temp_file(&path) {
                fs::remove_file(&path).map_err(|source| JournalError::Io {
                    path: path.clone(),
                    source,
                })?;
            }
        }
    }
    Ok(())
}

/// The records of the journal at `path` with index in `range` whose files all exist under
/// `root` with the recorded sha256. Lines that do not parse (a line cut short by a crash) are
/// skipped: their samples are simply made again.
pub fn verified_records(
    root: &Path,
    path: &Path,
    range: [u64; 2],
) -> Result<BTreeMap<u64, SampleRecord>, JournalError> {
    let text = match fs::read_to_string(path) {
        Ok(text) => text,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(BTreeMap::new()),
        Err(source) => {
            return Err(JournalError::Io {
                path: path.to_path_buf(),
                source,
            });
        }
    };
    let records: Vec<SampleRecord> = text
        .lines()
        .filter_map(|line| serde_json::from_str(line).ok())
        .collect();
    let verified: Vec<Option<SampleRecord>> = {
        use rayon::prelude::*;
        records
            .into_par_iter()
            .map(|record| {
                let in_range = (range[0]..range[1]).contains(&record.index);
                let intact = record.files.as_ref().is_none_or(|f| {
                    f.all()
                        .iter()
                        .all(|file| file_matches(root, &file.path, &file.sha256))
                });
                (in_range && intact).then_some(record)
            })
            .collect()
    };
    Ok(verified
        .into_iter()
        .flatten()
        .map(|r| (r.index, r))
        .collect())
}

fn file_matches(root: &Path, relative: &str, sha256: &str) -> bool {
    fs::read(root.join(relative)).is_ok_and(|bytes| sha256_hex(&bytes) == sha256)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sort_by_index_merges_a_resumed_journal_byte_for_byte() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("train.jsonl");
        // Kept by a resume (0, 2, 5), then appended by the resumed run (1, 3, 4).
        let line = |i: u64| format!("{{\"index\":{i},\"id\":\"train_{i:06}\",\"x\":[1.5,{i}]}}\n");
        let written: String = [0, 2, 5, 1, 3, 4].map(line).concat();
        fs::write(&path, &written).unwrap();
        sort_by_index(&path).unwrap();
        let sorted: String = (0..6).map(line).collect();
        assert_eq!(fs::read_to_string(&path).unwrap(), sorted);
        // Already sorted: untouched, and no temporary file is left.
        sort_by_index(&path).unwrap();
        assert_eq!(fs::read_to_string(&path).unwrap(), sorted);
        assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn sort_by_index_names_a_line_that_is_not_a_record() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("train.jsonl");
        fs::write(&path, "{\"index\":1}\n{\"index\":0}\nnot json\n").unwrap();
        let err = sort_by_index(&path).unwrap_err().to_string();
        assert!(
            err.contains("train.jsonl") && err.contains("line 3"),
            "{err}"
        );
        assert_eq!(
            fs::read_to_string(&path).unwrap(),
            "{\"index\":1}\n{\"index\":0}\nnot json\n"
        );
    }
}
