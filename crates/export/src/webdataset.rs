//! `pdhuman export webdataset`: tar shards in the layout WebDataset streams (one sample = the
//! consecutive members sharing a key), for training at scale without millions of small files.
//!
//! Per sample, in this order: `{id}.rgb.png` (`.rgb.jpg` for JPEG datasets), `{id}.iuv.png`,
//! `{id}.depth.exr`, `{id}.distortion.exr`, `{id}.mask.png` (the dataset's files, byte for byte)
//! and `{id}.json` (the sample's record). Shards are `{split}-{NNNNNN}.tar`. Every member has
//! mode 0644, uid and gid 0, no user or group name and mtime 0, so the same dataset gives the
//! same shard bytes.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use pdhuman_format::Split;
use pdhuman_format::files::sha256_hex;
use pdhuman_format::layout::ImageKind;
use pdhuman_format::record::SampleRecord;

use crate::ExportError;
use crate::source::Dataset;

/// Samples per shard unless `--shard-size` says otherwise.
pub const DEFAULT_SHARD_SIZE: usize = 1000;

/// One written shard.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Shard {
    pub path: PathBuf,
    pub samples: usize,
}

/// Writes the shards of `splits` (all of the dataset's when empty) into `out_dir`.
pub fn export_webdataset(
    dataset: &Dataset,
    splits: &[Split],
    out_dir: &Path,
    shard_size: usize,
) -> Result<Vec<Shard>, ExportError> {
    if shard_size == 0 {
        return Err(ExportError::Option {
            option: "--shard-size",
            expected: "at least 1 sample".into(),
            found: "0".into(),
        });
    }
    let splits = if splits.is_empty() {
        dataset.splits()
    } else {
        splits.to_vec()
    };
    std::fs::create_dir_all(out_dir).map_err(|source| ExportError::WriteIo {
        path: out_dir.to_path_buf(),
        source,
    })?;
    let mut shards = Vec::new();
    for &split in &splits {
        let records = dataset.records(split)?;
        for (n, chunk) in records.chunks(shard_size).enumerate() {
            let path = out_dir.join(format!("{split}-{n:06}.tar"));
            write_shard(dataset, chunk, &path)?;
            shards.push(Shard {
                path,
                samples: chunk.len(),
            });
        }
    }
    Ok(shards)
}

/// Streams one shard to a temporary sibling and renames it into place, so a shard under its final
/// name is always complete.
fn write_shard(
    dataset: &Dataset,
    records: &[SampleRecord],
    path: &Path,
) -> Result<(), ExportError> {
    let tmp = path.with_file_name(format!(
        ".{}.tmp",
        path.file_name()
            .map(|n| n.to_string_lossy())
            .unwrap_or_default()
    ));
    let io = |source| ExportError::WriteIo {
        path: path.to_path_buf(),
        source,
    };
    let file = File::create(&tmp).map_err(io)?;
    let result = (|| {
        let mut builder = tar::Builder::new(BufWriter::new(file));
        for record in records {
            for (name, bytes) in sample_members(dataset, record)? {
                append(&mut builder, &name, &bytes).map_err(io)?;
            }
        }
        let mut writer = builder.into_inner().map_err(io)?;
        writer.flush().map_err(io)?;
        let file = writer.into_inner().map_err(|e| io(e.into_error()))?;
        file.sync_data().map_err(io)?;
        std::fs::rename(&tmp, path).map_err(io)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// The members of one sample, in order, each file checked against the record's sha256 so a
/// corrupt dataset is never packed.
fn sample_members(
    dataset: &Dataset,
    record: &SampleRecord,
) -> Result<Vec<(String, Vec<u8>)>, ExportError> {
    let files = dataset.files(record, "export webdataset")?;
    let mut members = Vec::with_capacity(files.len() + 1);
    for (kind, file) in ImageKind::ALL.map(ImageKind::folder).into_iter().zip(files) {
        let path = dataset.root.join(&file.path);
        let bytes = std::fs::read(&path).map_err(|source| ExportError::Read {
            path: path.clone(),
            source,
        })?;
        let found = sha256_hex(&bytes);
        if found != file.sha256 {
            return Err(ExportError::Content {
                path,
                expected: format!("sha256 {} (the record's)", file.sha256),
                found: format!("sha256 {found}"),
            });
        }
        let extension = Path::new(&file.path)
            .extension()
            .map(|e| e.to_string_lossy().into_owned())
            .unwrap_or_default();
        members.push((format!("{}.{kind}.{extension}", record.id), bytes));
    }
    let json = serde_json::to_vec(record).map_err(|source| ExportError::Content {
        path: dataset.root.join("samples"),
        expected: format!("record {}/{} serialisable as JSON", record.split, record.id),
        found: source.to_string(),
    })?;
    members.push((format!("{}.json", record.id), json));
    Ok(members)
}

/// One regular-file member with fixed metadata.
fn append(builder: &mut tar::Builder<impl Write>, name: &str, bytes: &[u8]) -> std::io::Result<()> {
    let mut header = tar::Header::new_ustar();
    header.set_path(name)?;
    header.set_size(bytes.len() as u64);
    header.set_entry_type(tar::EntryType::Regular);
    header.set_mode(0o644);
    header.set_uid(0);
    header.set_gid(0);
    header.set_mtime(0);
    header.set_username("")?;
    header.set_groupname("")?;
    header.set_cksum();
    builder.append(&header, bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn members_have_fixed_metadata_and_round_trip() {
        let mut builder = tar::Builder::new(Vec::new());
        append(&mut builder, "00000007.json", b"{\"a\":1}").unwrap();
        append(&mut builder, "00000007.rgb.png", &[1, 2, 3]).unwrap();
        let bytes = builder.into_inner().unwrap();
        // 512-byte header + one padded data block per member, then two zero blocks.
        assert_eq!(bytes.len(), 2 * (512 + 512) + 1024);
        let mut archive = tar::Archive::new(bytes.as_slice());
        let mut seen = Vec::new();
        for entry in archive.entries().unwrap() {
            let mut entry = entry.unwrap();
            let header = entry.header().clone();
            assert_eq!(
                (
                    header.mode().unwrap(),
                    header.uid().unwrap(),
                    header.gid().unwrap(),
                    header.mtime().unwrap()
                ),
                (0o644, 0, 0, 0)
            );
            let mut data = Vec::new();
            std::io::Read::read_to_end(&mut entry, &mut data).unwrap();
            seen.push((entry.path().unwrap().display().to_string(), data));
        }
        assert_eq!(
            seen,
            vec![
                ("00000007.json".to_string(), b"{\"a\":1}".to_vec()),
                ("00000007.rgb.png".to_string(), vec![1, 2, 3])
            ]
        );
    }
}
