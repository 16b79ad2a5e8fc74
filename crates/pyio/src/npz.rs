//! `.npz` archives: a zip (stored or deflated) of `name.npy` members, as `np.savez` writes them.

use std::fs::File;
use std::io::{Read, Seek};
use std::path::Path;

use zip::ZipArchive;

use crate::array::NpyArray;
use crate::error::{Origin, PyIoError, Result};

/// Reads members of an `.npz` archive by key (the member name without `.npy`, as `np.load` shows it).
pub struct NpzReader<R: Read + Seek = File> {
    archive: ZipArchive<R>,
    origin: Origin,
    /// Keys in archive order, parallel to the member index in `archive`.
    keys: Vec<String>,
}

impl NpzReader<File> {
    /// Opens an `.npz` file; a truncated or corrupt archive is an error naming the file.
    pub fn open(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let origin = Origin::file(path);
        let file = File::open(path).map_err(|source| PyIoError::Io {
            origin: origin.clone(),
            action: "open",
            source,
        })?;
        Self::new(file, origin)
    }
}

impl<R: Read + Seek> NpzReader<R> {
    /// Reads an archive from any seekable reader (e.g. a `Cursor` over a member of another zip).
    /// `origin` names it in errors.
    pub fn new(reader: R, origin: Origin) -> Result<Self> {
        let archive = ZipArchive::new(reader).map_err(|source| PyIoError::Zip {
            origin: origin.clone(),
            source,
        })?;
        let keys = (0..archive.len())
            .map(|i| archive.name_for_index(i).unwrap_or_default())
            .map(|name| name.strip_suffix(".npy").unwrap_or(name).to_string())
            .collect();
        Ok(Self {
            archive,
            origin,
            keys,
        })
    }

    /// The keys, in archive order.
    pub fn names(&self) -> &[String] {
        &self.keys
    }

    /// True when the archive has a member for `name`.
    pub fn contains(&self, name: &str) -> bool {
        self.keys.iter().any(|k| k == name)
    }

    /// Reads and parses one member. A missing key is an error that lists the keys present.
    pub fn get(&mut self, name: &str) -> Result<NpyArray> {
        let bytes = self.read_member(name)?;
        NpyArray::from_npy_bytes(&bytes, &self.origin.child(name))
    }

    /// The raw bytes of one member (e.g. a pickled object array).
    pub(crate) fn read_member(&mut self, name: &str) -> Result<Vec<u8>> {
        let index =
            self.keys
                .iter()
                .position(|k| k == name)
                .ok_or_else(|| PyIoError::MissingKey {
                    origin: self.origin.clone(),
                    key: name.to_string(),
                    available: self.keys.clone(),
                })?;
        let member_origin = self.origin.child(name);
        read_zip_member(&mut self.archive, index, &member_origin)
    }
}

/// Reads member `index` completely. The declared size only caps the read (a lying size is caught by the
/// zip crate's CRC and length checks); it is never used to pre-allocate.
pub(crate) fn read_zip_member<R: Read + Seek>(
    archive: &mut ZipArchive<R>,
    index: usize,
    origin: &Origin,
) -> Result<Vec<u8>> {
    let zip_error = |source| PyIoError::Zip {
        origin: origin.clone(),
        source,
    };
    let member = archive.by_index(index).map_err(zip_error)?;
    let declared = member.size();
    let mut bytes = Vec::new();
    member
        .take(declared.saturating_add(1))
        .read_to_end(&mut bytes)
        .map_err(|source| PyIoError::Io {
            origin: origin.clone(),
            action: "decompress",
            source,
        })?;
    if bytes.len() as u64 != declared {
        let found = if bytes.len() as u64 > declared {
            "more bytes".to_string()
        } else {
            format!("{} bytes", bytes.len())
        };
        return Err(PyIoError::Value {
            origin: origin.clone(),
            what: "zip member size".into(),
            expected: format!("{declared} bytes, as its zip header declares"),
            found,
        });
    }
    Ok(bytes)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::array::ArrayData;
    use crate::test_python::{python, temp_dir};

    #[test]
    fn reads_savez_and_savez_compressed() {
        let tmp = temp_dir();
        let dir = tmp.path();
        python(&format!(
            r#"
import numpy as np, os
d = {dir:?}
np.savez(os.path.join(d, 's.npz'), a=np.arange(6, dtype=np.int32).reshape(2, 3), b=np.array(['x', 'yz']))
np.savez_compressed(os.path.join(d, 'c.npz'), w=np.linspace(0, 1, 1000), f=np.asfortranarray(np.eye(3, 4)))
"#
        ));
        let mut stored = NpzReader::open(dir.join("s.npz")).unwrap();
        assert_eq!(stored.names(), &["a".to_string(), "b".to_string()]);
        assert!(stored.contains("a") && !stored.contains("a.npy"));
        let a = stored.get("a").unwrap();
        assert_eq!(
            (a.shape(), a.data()),
            (&[2, 3][..], &ArrayData::I32(vec![0, 1, 2, 3, 4, 5]))
        );
        assert_eq!(
            stored.get("b").unwrap().to_strings().unwrap(),
            vec!["x", "yz"]
        );

        let mut deflated = NpzReader::open(dir.join("c.npz")).unwrap();
        let w = deflated.get("w").unwrap().to_f64().unwrap();
        assert_eq!((w.len(), w[0], w[999]), (1000, 0.0, 1.0));
        assert!((w[1] - 1.0 / 999.0).abs() < 1e-15);
        let f = deflated.get("f").unwrap();
        assert_eq!(f.to_f64().unwrap()[..6], [1.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
    }

    #[test]
    fn missing_key_lists_keys_and_corrupt_archives_name_the_file() {
        let tmp = temp_dir();
        let dir = tmp.path();
        let path = dir.join("m.npz");
        python(&format!(
            "import numpy as np; np.savez_compressed({path:?}, betas=np.zeros(10), pose=np.ones(72))"
        ));
        let mut npz = NpzReader::open(&path).unwrap();
        let err = npz.get("trans").unwrap_err().to_string();
        assert!(
            err.contains("m.npz") && err.contains("\"trans\"") && err.contains("betas, pose"),
            "{err}"
        );

        let bytes = std::fs::read(&path).unwrap();
        let truncated = dir.join("truncated.npz");
        std::fs::write(&truncated, &bytes[..bytes.len() / 2]).unwrap();
        let err = NpzReader::open(&truncated).err().unwrap().to_string();
        assert!(err.contains("truncated.npz"), "{err}");

        // Flip bytes inside the compressed data of the first member: the CRC or inflate check must fail.
        let mut corrupt = bytes.clone();
        for b in &mut corrupt[60..90] {
            *b ^= 0x5a;
        }
        let corrupt_path = dir.join("corrupt.npz");
        std::fs::write(&corrupt_path, &corrupt).unwrap();
        let mut npz = NpzReader::open(&corrupt_path).unwrap();
        let err = npz.get("betas").unwrap_err().to_string();
        assert!(err.contains("corrupt.npz [betas]"), "{err}");
    }
}
