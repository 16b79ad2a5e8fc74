//! Read-only access to the members of the anny wheel, straight from the zip (nothing is unpacked).

use std::fs::File;
use std::io::Read;
use std::path::{Path, PathBuf};

use crate::error::OpenBodyError;

/// The wheel version this crate is written against: member names and data layout are version specific.
pub const ANNY_VERSION: &str = "0.6.2";
/// The wheel's file name as `pip download anny==0.6.2` writes it.
pub const WHEEL_FILE_NAME: &str = "anny-0.6.2-py3-none-any.whl";
/// Every data member lives under this folder of the wheel.
const DATA_PREFIX: &str = "anny/data/";
const METADATA_MEMBER: &str = "anny-0.6.2.dist-info/METADATA";

/// An opened, version-checked anny wheel. Cheap to clone; each reader opens its own file handle so
/// members can be read from several threads.
#[derive(Clone, Debug)]
pub struct Wheel {
    path: PathBuf,
}

impl Wheel {
    /// Opens `path` and checks that it is the anny 0.6.2 wheel (a zip with the right METADATA).
    pub fn open(path: &Path) -> Result<Self, OpenBodyError> {
        let wheel = Self {
            path: path.to_path_buf(),
        };
        let mut archive = wheel.archive()?;
        let metadata = wheel.read_from(&mut archive, METADATA_MEMBER)?;
        let metadata = String::from_utf8_lossy(&metadata);
        let version = metadata
            .lines()
            .find_map(|line| line.strip_prefix("Version:"))
            .map(str::trim);
        if version != Some(ANNY_VERSION) {
            return Err(OpenBodyError::Content {
                path: wheel.path.clone(),
                member: METADATA_MEMBER.into(),
                what: "package version".into(),
                expected: ANNY_VERSION.into(),
                found: version.unwrap_or("no Version line").into(),
            });
        }
        Ok(wheel)
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// A fresh handle on the archive (the zip reader needs `&mut` per read).
    pub fn archive(&self) -> Result<zip::ZipArchive<File>, OpenBodyError> {
        let file = File::open(&self.path).map_err(|source| OpenBodyError::Io {
            path: self.path.clone(),
            action: "open the anny wheel",
            source,
        })?;
        zip::ZipArchive::new(file).map_err(|source| OpenBodyError::NotAZip {
            path: self.path.clone(),
            source,
        })
    }

    /// The bytes of the data member `anny/data/<name>`.
    pub fn read_data(&self, name: &str) -> Result<Vec<u8>, OpenBodyError> {
        let mut archive = self.archive()?;
        self.read_from(&mut archive, &data_member(name))
    }

    /// The bytes of `anny/data/<name>` through an already open archive (for loops over many members).
    pub fn read_data_from(
        &self,
        archive: &mut zip::ZipArchive<File>,
        name: &str,
    ) -> Result<Vec<u8>, OpenBodyError> {
        self.read_from(archive, &data_member(name))
    }

    /// Whether the data member `anny/data/<name>` exists.
    pub fn has_data(&self, archive: &zip::ZipArchive<File>, name: &str) -> bool {
        archive.index_for_name(&data_member(name)).is_some()
    }

    fn read_from(
        &self,
        archive: &mut zip::ZipArchive<File>,
        member: &str,
    ) -> Result<Vec<u8>, OpenBodyError> {
        let mut entry = match archive.by_name(member) {
            Ok(entry) => entry,
            Err(zip::result::ZipError::FileNotFound) => {
                return Err(OpenBodyError::MissingMember {
                    path: self.path.clone(),
                    member: member.into(),
                });
            }
            Err(error) => return Err(self.member_error(member, error.to_string())),
        };
        // The declared size only bounds the read, it is never allocated up front: a header that
        // lies about it can neither make us reserve what it claims nor let a member inflate past
        // it. The zip reader checks the CRC at the end of the stream, so truncation or corruption
        // is an error here too.
        let declared = entry.size();
        let mut bytes = Vec::new();
        (&mut entry)
            .take(declared.saturating_add(1))
            .read_to_end(&mut bytes)
            .map_err(|error| self.member_error(member, error.to_string()))?;
        if bytes.len() as u64 != declared {
            let found = if bytes.len() as u64 > declared {
                "more".to_string()
            } else {
                bytes.len().to_string()
            };
            return Err(self.member_error(
                member,
                format!("its zip header declares {declared} bytes, found {found}"),
            ));
        }
        Ok(bytes)
    }

    /// An error about the data member `anny/data/<name>`.
    pub fn content_error(
        &self,
        name: &str,
        what: &str,
        expected: impl Into<String>,
        found: impl Into<String>,
    ) -> OpenBodyError {
        OpenBodyError::Content {
            path: self.path.clone(),
            member: data_member(name),
            what: what.into(),
            expected: expected.into(),
            found: found.into(),
        }
    }

    /// A read or decode failure of the data member `anny/data/<name>`.
    pub fn data_member_error(&self, name: &str, detail: String) -> OpenBodyError {
        self.member_error(&data_member(name), detail)
    }

    fn member_error(&self, member: &str, detail: String) -> OpenBodyError {
        OpenBodyError::Member {
            path: self.path.clone(),
            member: member.into(),
            detail,
        }
    }
}

fn data_member(name: &str) -> String {
    format!("{DATA_PREFIX}{name}")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A wheel whose only member is METADATA, with the central directory's uncompressed size
    /// replaced by `claimed`.
    fn wheel_claiming(dir: &Path, claimed: Option<u32>) -> PathBuf {
        use std::io::Write;
        let path = dir.join(WHEEL_FILE_NAME);
        let mut zip = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
        let options = zip::write::SimpleFileOptions::default()
            .compression_method(zip::CompressionMethod::Stored);
        zip.start_file(METADATA_MEMBER, options).unwrap();
        zip.write_all(b"Name: anny\nVersion: 0.6.2\n").unwrap();
        let mut bytes = zip.finish().unwrap().into_inner();
        if let Some(claimed) = claimed {
            let central = bytes.windows(4).rposition(|w| w == b"PK\x01\x02").unwrap();
            bytes[central + 24..central + 28].copy_from_slice(&claimed.to_le_bytes());
        }
        std::fs::write(&path, bytes).unwrap();
        path
    }

    #[test]
    fn a_member_size_the_data_does_not_match_is_an_error_not_an_allocation() {
        let dir = tempfile::tempdir().unwrap();
        // The honest wheel opens (and so the test's zip is right).
        let version = Wheel::open(&wheel_claiming(dir.path(), None)).unwrap();
        assert_eq!(version.path(), dir.path().join(WHEEL_FILE_NAME));
        // Found in the input audit of issue 9: a claimed size was reserved before reading,
        // so a claim of 4 GiB (or 10^12 with zip64) exhausted memory instead of failing.
        let err = Wheel::open(&wheel_claiming(dir.path(), Some(u32::MAX))).unwrap_err();
        let message = err.to_string();
        assert!(matches!(err, OpenBodyError::Member { .. }), "{message}");
        assert!(
            message.contains(WHEEL_FILE_NAME) && message.contains(METADATA_MEMBER),
            "{message}"
        );
        assert!(
            message.contains("declares 4294967295 bytes, found 26"),
            "{message}"
        );
    }
}
