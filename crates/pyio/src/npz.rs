//! `.npz` archives: a zip (stored or deflated) of `name.npy` members, as `np.savez` writes them.

use std::fs::File;
use std::io::{Read, Seek, Write};
use std::path::Path;

use zip::write::SimpleFileOptions;
use zip::{CompressionMethod, DateTime, ZipArchive, ZipWriter};

use crate::array::NpyArray;
use crate::error::{Origin, PyIoError, Result};
use crate::npy::{parse_preamble, preamble};
use crate::pickle::write::object_array_of_dict;
use crate::pickle::{PyValue, load_pickle_from_bytes};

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

    /// Reads an object-array member (`|O`, e.g. `np.savez(path, smpl=dict(...))`) without executing
    /// it: a 0-d array gives its element (the dict), a 1-d array a [`PyValue::List`].
    pub fn get_pickled(&mut self, name: &str) -> Result<PyValue> {
        let bytes = self.read_member(name)?;
        let origin = self.origin.child(name);
        let (header, data_start) = parse_preamble(&bytes, &origin)?;
        if header.descr != "|O" {
            return Err(PyIoError::NpyHeader {
                origin,
                field: "descr",
                expected: "'|O' (a pickled object array)".into(),
                found: format!("{:?}", header.descr),
            });
        }
        load_pickle_from_bytes(&bytes[data_start..], &origin)
    }

    /// The raw bytes of one member.
    fn read_member(&mut self, name: &str) -> Result<Vec<u8>> {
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

/// Deflate's largest compression ratio (a 258-byte match in a 2-bit code, about 1032:1), so no
/// member inflates to more than this many times its compressed size.
const MAX_DEFLATE_RATIO: u64 = 1032;

/// The most bytes a member's declared size pre-allocates, however large it claims to be.
const MAX_PREALLOCATION: u64 = 1 << 30;

/// Reads member `index` completely. The declared size caps the read (a lying size is caught by the
/// zip crate's CRC and length checks) and pre-allocates the buffer, but only up to what the
/// member's compressed bytes could inflate to and at most [`MAX_PREALLOCATION`], so a lying header
/// cannot make a small file allocate much. Growing the buffer instead cost a tenth of loading a
/// body model (its copies and page faults).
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
    let inflatable = member.compressed_size().saturating_mul(MAX_DEFLATE_RATIO);
    let preallocation = declared.min(inflatable).min(MAX_PREALLOCATION);
    let mut bytes = Vec::with_capacity(usize::try_from(preallocation).unwrap_or(0));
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

/// How members are stored: `Stored` is `np.savez`, `Deflated` is `np.savez_compressed`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Compression {
    Stored,
    Deflated,
}

/// Writes an `.npz` archive. The output is byte-deterministic: members appear in the order added, with
/// a fixed timestamp (1980-01-01 00:00) and fixed permissions, so identical inputs give identical files.
pub struct NpzWriter<W: Write + Seek = File> {
    zip: ZipWriter<W>,
    origin: Origin,
    compression: Compression,
    names: Vec<String>,
}

impl NpzWriter<File> {
    /// Creates (or truncates) `path`. Callers wanting atomic output write to a temporary path and rename.
    pub fn create(path: impl AsRef<Path>, compression: Compression) -> Result<Self> {
        let path = path.as_ref();
        let origin = Origin::file(path);
        let file = File::create(path).map_err(|source| PyIoError::Io {
            origin: origin.clone(),
            action: "create",
            source,
        })?;
        Ok(Self::new(file, compression, origin))
    }
}

impl<W: Write + Seek> NpzWriter<W> {
    /// Writes to any seekable writer (e.g. a `Cursor<Vec<u8>>`); `origin` names it in errors.
    pub fn new(writer: W, compression: Compression, origin: Origin) -> Self {
        Self {
            zip: ZipWriter::new(writer),
            origin,
            compression,
            names: Vec::new(),
        }
    }

    /// Adds `array` as member `name.npy` (numpy's key `name`).
    pub fn add(&mut self, name: &str, array: &NpyArray) -> Result<()> {
        self.start(name, array.npy_size())?;
        let origin = self.origin.child(name);
        array
            .write_npy(&mut self.zip)
            .map_err(|source| PyIoError::Io {
                origin,
                action: "write",
                source,
            })
    }

    /// Adds `name.npy` holding a 0-d object array whose element is the dict `entries` (in this order),
    /// exactly what `np.savez(path, name=dict(...))` stores; numpy reads it back with
    /// `np.load(path, allow_pickle=True)[name].item()`.
    pub fn add_pickled_dict(&mut self, name: &str, entries: &[(&str, &NpyArray)]) -> Result<()> {
        if let Some(key) = entries
            .iter()
            .enumerate()
            .find_map(|(i, (k, _))| entries[..i].iter().any(|(e, _)| e == k).then_some(*k))
        {
            return Err(PyIoError::Value {
                origin: self.origin.child(name),
                what: "pickled dict".into(),
                expected: "distinct keys".into(),
                found: format!("{key:?} twice"),
            });
        }
        let mut bytes = preamble("|O", &[]);
        bytes.extend(object_array_of_dict(entries));
        self.start(name, bytes.len() as u64)?;
        let origin = self.origin.child(name);
        self.zip.write_all(&bytes).map_err(|source| PyIoError::Io {
            origin,
            action: "write",
            source,
        })
    }

    /// Writes the zip central directory and returns the underlying writer.
    pub fn finish(self) -> Result<W> {
        let origin = self.origin;
        let mut inner = self.zip.finish().map_err(|source| PyIoError::Zip {
            origin: origin.clone(),
            source,
        })?;
        inner.flush().map_err(|source| PyIoError::Io {
            origin,
            action: "flush",
            source,
        })?;
        Ok(inner)
    }

    fn start(&mut self, name: &str, size: u64) -> Result<()> {
        if name.is_empty() || self.names.iter().any(|n| n == name) {
            return Err(PyIoError::Value {
                origin: self.origin.clone(),
                what: "npz member name".into(),
                expected: "a non-empty name not used before".into(),
                found: format!("{name:?}"),
            });
        }
        let method = match self.compression {
            Compression::Stored => CompressionMethod::Stored,
            Compression::Deflated => CompressionMethod::Deflated,
        };
        let options = SimpleFileOptions::default()
            .compression_method(method)
            .last_modified_time(DateTime::default())
            .unix_permissions(0o644)
            .large_file(size >= u64::from(u32::MAX));
        self.zip
            .start_file(format!("{name}.npy"), options)
            .map_err(|source| PyIoError::Zip {
                origin: self.origin.child(name),
                source,
            })?;
        self.names.push(name.to_string());
        Ok(())
    }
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

#[cfg(test)]
mod writer_tests {
    use super::*;
    use crate::array::ArrayData;
    use crate::test_python::{python, temp_dir};

    /// One array per supported dtype, with edge values, plus 0-d scalars.
    fn arrays() -> Vec<(&'static str, NpyArray)> {
        vec![
            (
                "f32",
                NpyArray::from_f32(&[2, 2], vec![1.5, -0.0, f32::MAX, 1e-40]).unwrap(),
            ),
            (
                "f64",
                NpyArray::from_f64(&[3], vec![std::f64::consts::PI, f64::MIN_POSITIVE, -1e300])
                    .unwrap(),
            ),
            ("i32", NpyArray::from_i32(&[2], vec![i32::MIN, 7]).unwrap()),
            (
                "i64",
                NpyArray::from_i64(&[1, 2], vec![i64::MAX, -5]).unwrap(),
            ),
            ("u8", NpyArray::from_u8(&[3], vec![0, 128, 255]).unwrap()),
            (
                "bool",
                NpyArray::from_bool(&[2], vec![true, false]).unwrap(),
            ),
            (
                "str",
                NpyArray::from_strings(&[2], vec!["left_hip".into(), "\u{e9}\u{1f600}".into()])
                    .unwrap(),
            ),
            ("empty", NpyArray::from_f32(&[0, 3], vec![]).unwrap()),
            (
                "big_u64",
                NpyArray::new(vec![1], ArrayData::U64(vec![u64::MAX])).unwrap(),
            ),
            ("flag", NpyArray::scalar_bool(true)),
            ("count", NpyArray::scalar_i64(-42)),
            ("name", NpyArray::scalar_str("pdhuman")),
        ]
    }

    fn write(path: &Path, compression: Compression) {
        let arrays = arrays();
        let mut npz = NpzWriter::create(path, compression).unwrap();
        for (name, array) in &arrays {
            npz.add(name, array).unwrap();
        }
        let smpl: Vec<(&str, &NpyArray)> = arrays.iter().map(|(n, a)| (*n, a)).collect();
        npz.add_pickled_dict("smpl", &smpl).unwrap();
        npz.finish().unwrap();
    }

    #[test]
    fn round_trip_through_our_reader_and_numpy_and_deterministic_bytes() {
        let tmp = temp_dir();
        let dir = tmp.path();
        for (compression, file) in [
            (Compression::Stored, "s.npz"),
            (Compression::Deflated, "d.npz"),
        ] {
            let path = dir.join(file);
            write(&path, compression);
            let first = std::fs::read(&path).unwrap();
            write(&path, compression);
            assert_eq!(
                first,
                std::fs::read(&path).unwrap(),
                "{file} must be byte-identical across runs"
            );

            let mut npz = NpzReader::open(&path).unwrap();
            let expected = arrays();
            for (name, array) in &expected {
                assert_eq!(&npz.get(name).unwrap(), array, "{file} {name}");
            }
            let dict = npz.get_pickled("smpl").unwrap();
            assert!(
                npz.get_pickled("f32")
                    .unwrap_err()
                    .to_string()
                    .contains("|O")
            );
            for (name, array) in &expected {
                assert_eq!(
                    dict.require(name).unwrap().as_array(),
                    Some(array),
                    "{file} pickled {name}"
                );
            }
        }
        python(&format!(
            r#"
import numpy as np, os
d = {dir:?}
def check(a, dtype, shape, values):
    assert a.dtype == np.dtype(dtype) and a.shape == shape, (a.dtype, a.shape, dtype, shape)
    assert a.tolist() == values, (a.tolist(), values)
def check_all(get):
    check(get('f32'), '<f4', (2, 2), np.array([[1.5, -0.0], [np.finfo(np.float32).max, 1e-40]], np.float32).tolist())
    check(get('f64'), '<f8', (3,), [np.pi, np.finfo(np.float64).tiny, -1e300])
    check(get('i32'), '<i4', (2,), [-2**31, 7])
    check(get('i64'), '<i8', (1, 2), [[2**63 - 1, -5]])
    check(get('u8'), '|u1', (3,), [0, 128, 255])
    check(get('bool'), '|b1', (2,), [True, False])
    check(get('str'), '<U8', (2,), ['left_hip', '\u00e9\U0001f600'])
    check(get('empty'), '<f4', (0, 3), [])
    check(get('big_u64'), '<u8', (1,), [2**64 - 1])
    check(get('flag'), '|b1', (), True)
    check(get('count'), '<i8', (), -42)
    check(get('name'), '<U7', (), 'pdhuman')
for f in ['s.npz', 'd.npz']:
    z = np.load(os.path.join(d, f), allow_pickle=True)
    check_all(lambda k: z[k])
    assert z['smpl'].dtype == object and z['smpl'].shape == ()
    smpl = z['smpl'].item()
    assert isinstance(smpl, dict) and list(smpl) == ['f32', 'f64', 'i32', 'i64', 'u8', 'bool', 'str', 'empty', 'big_u64', 'flag', 'count', 'name']
    check_all(lambda k: smpl[k])
    assert smpl['f32'].dtype == np.float32
import zipfile
infos = zipfile.ZipFile(os.path.join(d, 'd.npz')).infolist()
assert all(i.date_time == (1980, 1, 1, 0, 0, 0) and i.compress_type == zipfile.ZIP_DEFLATED for i in infos)
assert all(i.compress_type == zipfile.ZIP_STORED for i in zipfile.ZipFile(os.path.join(d, 's.npz')).infolist())
print('ok')
"#
        ));
    }

    #[test]
    fn writer_refuses_bad_names() {
        let mut npz = NpzWriter::new(
            std::io::Cursor::new(Vec::new()),
            Compression::Stored,
            Origin::file("out.npz"),
        );
        let a = NpyArray::scalar_i64(1);
        npz.add("a", &a).unwrap();
        assert!(
            npz.add("a", &a)
                .unwrap_err()
                .to_string()
                .contains("out.npz")
        );
        assert!(npz.add("", &a).is_err());
        assert!(
            npz.add_pickled_dict("d", &[("k", &a), ("k", &a)])
                .unwrap_err()
                .to_string()
                .contains("\"k\" twice")
        );
        let bytes = npz.finish().unwrap().into_inner();
        let mut back = NpzReader::new(std::io::Cursor::new(bytes), Origin::default()).unwrap();
        assert_eq!(back.names(), &["a".to_string()]);
        assert_eq!(back.get("a").unwrap(), a);
    }
}
