//! The files derived from all records of a dataset: `protocols/`, `humandata/` and the final
//! `dataset.json`. Generation and `merge` both end here, so a merged dataset and a single run
//! derive these files from identical records by identical code.

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::files::{self, FileError};
use crate::humandata::{HumanDataRow, encode_humandata, record_tau};
use crate::layout;
use crate::manifest::{BodyInfo, DatasetManifest, SplitSummary};
use crate::protocols::{Protocol, ProtocolEntry, build_protocols, member_list};
use crate::record::SampleRecord;
use crate::split::Split;

#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FinishError {
    #[error("reading {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path} line {line}: not a sample record: {source}")]
    Record {
        path: PathBuf,
        line: usize,
        source: serde_json::Error,
    },
    #[error(transparent)]
    File(#[from] FileError),
    #[error("writing HumanData {path}: {source}")]
    HumanData {
        path: PathBuf,
        source: pdhuman_pyio::PyIoError,
    },
}

/// Reads every record of a split's journal, in file order.
pub fn read_records(root: &Path, split: Split) -> Result<Vec<SampleRecord>, FinishError> {
    let mut records = Vec::new();
    for_each_record(root, split, |record| records.push(record))?;
    Ok(records)
}

/// Hands each record of a split's journal to `use_record`, in file order, one at a time: only
/// one record is in memory however long the split.
pub fn for_each_record(
    root: &Path,
    split: Split,
    mut use_record: impl FnMut(SampleRecord),
) -> Result<(), FinishError> {
    let path = layout::samples_path(root, split);
    let io = |source| FinishError::Io {
        path: path.clone(),
        source,
    };
    let file = std::fs::File::open(&path).map_err(io)?;
    for (i, line) in BufReader::new(file).lines().enumerate() {
        let line = line.map_err(io)?;
        let record = serde_json::from_str(&line).map_err(|source| FinishError::Record {
            path: path.clone(),
            line: i + 1,
            source,
        })?;
        use_record(record);
    }
    Ok(())
}

/// Per split in `protocols.json`.
#[derive(Debug, Serialize)]
struct SplitProtocols {
    samples: usize,
    thresholds: Vec<f64>,
    protocols: Vec<Protocol>,
}

/// Writes protocols, HumanData and `dataset.json` (marked complete when every split holds its
/// whole range).
pub fn finish_dataset(root: &Path, manifest: &mut DatasetManifest) -> Result<(), FinishError> {
    let mut all = BTreeMap::new();
    for &split in manifest.splits.keys() {
        // The compact rows HumanData needs, not the records: memory stays small at full scale.
        let mut entries = Vec::new();
        let mut rows = Vec::new();
        for_each_record(root, split, |r| {
            entries.push(ProtocolEntry {
                id: r.id.clone(),
                tau: record_tau(&r),
                focal_px: r.camera.focal_px,
                fov_deg: r.camera.fov_deg,
                t_z: r.t_z,
            });
            rows.push(HumanDataRow::from(&r));
        })?;
        let thresholds = protocol_thresholds(manifest, split);
        let protocols = build_protocols(&entries, &thresholds);
        for protocol in &protocols {
            files::write_atomic(
                &layout::protocol_list_path(root, split, protocol.k),
                member_list(protocol).as_bytes(),
            )?;
        }
        write_humandata(
            &layout::humandata_path(root, split, None),
            &rows.iter().collect::<Vec<_>>(),
            &manifest.body,
        )?;
        let by_id: BTreeMap<&str, &HumanDataRow> = entries
            .iter()
            .zip(&rows)
            .map(|(entry, row)| (entry.id.as_str(), row))
            .collect();
        for protocol in &protocols {
            let members: Vec<&HumanDataRow> = protocol
                .members
                .iter()
                .filter_map(|id| by_id.get(id.as_str()).copied())
                .collect();
            write_humandata(
                &layout::humandata_path(root, split, Some(protocol.k)),
                &members,
                &manifest.body,
            )?;
        }
        all.insert(
            split,
            SplitProtocols {
                samples: rows.len(),
                thresholds,
                protocols,
            },
        );
    }
    let mut json = serde_json::to_string_pretty(&all).expect("protocol statistics are plain data");
    json.push('\n');
    files::write_atomic(&layout::protocols_json_path(root), json.as_bytes())?;
    manifest.complete = manifest.splits.values().all(SplitSummary::is_complete);
    files::write_atomic(
        &root.join(layout::DATASET_JSON),
        manifest.to_json().as_bytes(),
    )?;
    Ok(())
}

fn protocol_thresholds(manifest: &DatasetManifest, split: Split) -> Vec<f64> {
    manifest.recipe["splits"][split.name()]["protocols"]
        .as_array()
        .map(|values| {
            values
                .iter()
                .filter_map(serde_json::Value::as_f64)
                .collect()
        })
        .unwrap_or_default()
}

fn write_humandata(
    path: &Path,
    rows: &[&HumanDataRow],
    body: &BodyInfo,
) -> Result<(), FinishError> {
    let bytes = encode_humandata(rows, body).map_err(|source| FinishError::HumanData {
        path: path.to_path_buf(),
        source,
    })?;
    files::write_atomic(path, &bytes)?;
    Ok(())
}
