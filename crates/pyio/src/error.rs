//! The one error type of this crate. Every variant says where the data came from ([`Origin`]),
//! and what was expected versus found, so a user can fix the file without reading our code.

use std::fmt;
use std::path::{Path, PathBuf};

/// Where bytes came from: a file, a member (key) inside an archive, both, or neither (in memory).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Origin {
    /// The file on disk, when known.
    pub path: Option<PathBuf>,
    /// The archive member or dictionary key inside that file, when relevant.
    pub member: Option<String>,
}

/// Reads a whole file; the returned origin names it, for errors while decoding the bytes.
pub(crate) fn read_file(path: &Path) -> Result<(Vec<u8>, Origin)> {
    let origin = Origin::file(path);
    match std::fs::read(path) {
        Ok(bytes) => Ok((bytes, origin)),
        Err(source) => Err(PyIoError::Io {
            origin,
            action: "read",
            source,
        }),
    }
}

impl Origin {
    /// A whole file.
    pub fn file(path: impl AsRef<Path>) -> Self {
        Self {
            path: Some(path.as_ref().to_path_buf()),
            member: None,
        }
    }

    /// One member (or key) of a file.
    pub fn member(path: impl AsRef<Path>, member: impl Into<String>) -> Self {
        Self {
            path: Some(path.as_ref().to_path_buf()),
            member: Some(member.into()),
        }
    }

    /// The same file, one level deeper (a member inside this origin's member, e.g. a zip in a zip).
    pub fn child(&self, member: &str) -> Self {
        let member = match &self.member {
            Some(outer) => format!("{outer}/{member}"),
            None => member.to_string(),
        };
        Self {
            path: self.path.clone(),
            member: Some(member),
        }
    }

    fn is_unknown(&self) -> bool {
        self.path.is_none() && self.member.is_none()
    }
}

impl fmt::Display for Origin {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (&self.path, &self.member) {
            (Some(path), Some(member)) => write!(f, "{} [{member}]", path.display()),
            (Some(path), None) => write!(f, "{}", path.display()),
            (None, Some(member)) => write!(f, "<in-memory data> [{member}]"),
            (None, None) => write!(f, "<in-memory data>"),
        }
    }
}

/// Everything that can go wrong reading or writing numpy, pickle and torch files.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PyIoError {
    /// The operating system refused a read or write.
    #[error("{origin}: cannot {action}: {source}")]
    Io {
        origin: Origin,
        action: &'static str,
        #[source]
        source: std::io::Error,
    },
    /// The zip container is truncated, corrupt, or could not be written.
    #[error("{origin}: zip archive error: {source}")]
    Zip {
        origin: Origin,
        #[source]
        source: zip::result::ZipError,
    },
    /// A requested archive member or dictionary key does not exist.
    #[error("{origin}: no entry named {key:?}; present: [{}]", available.join(", "))]
    MissingKey {
        origin: Origin,
        key: String,
        available: Vec<String>,
    },
    /// The data ends before a structure that its header promises.
    #[error(
        "{origin}: truncated {what} at byte {offset}: expected {needed} more bytes, found {available}"
    )]
    Truncated {
        origin: Origin,
        what: &'static str,
        offset: u64,
        needed: u64,
        available: u64,
    },
    /// A `.npy` header is not what numpy writes.
    #[error("{origin}: bad .npy header field {field}: expected {expected}, found {found}")]
    NpyHeader {
        origin: Origin,
        field: &'static str,
        expected: String,
        found: String,
    },
    /// A dtype this crate deliberately does not read (big-endian, object, structured, ...).
    #[error("{origin}: unsupported dtype {descr:?}: {reason}")]
    UnsupportedDtype {
        origin: Origin,
        descr: String,
        reason: &'static str,
    },
    /// The array payload is not exactly `shape` x item size bytes long.
    #[error(
        "{origin}: array data for shape {shape:?} and dtype {dtype}: expected {expected} bytes, found {found}"
    )]
    DataLength {
        origin: Origin,
        shape: Vec<u64>,
        dtype: String,
        expected: u64,
        found: u64,
    },
    /// A pickle stream is structurally wrong (stack underflow, wrong operand type, unknown memo key, ...).
    #[error("{origin}: malformed pickle at byte {offset}: expected {expected}, found {found}")]
    Pickle {
        origin: Origin,
        offset: u64,
        expected: String,
        found: String,
    },
    /// A pickle opcode outside the supported subset.
    #[error("{origin}: unsupported pickle opcode {name} (0x{opcode:02x}) at byte {offset}")]
    UnsupportedOpcode {
        origin: Origin,
        opcode: u8,
        name: &'static str,
        offset: u64,
    },
    /// A value has the wrong type or shape for what the caller asked (conversion, tensor rebuild, writer input).
    #[error("{origin}: {what}: expected {expected}, found {found}")]
    Value {
        origin: Origin,
        what: String,
        expected: String,
        found: String,
    },
}

impl PyIoError {
    /// Attaches `origin` to an error that was raised without one (e.g. by a conversion on an in-memory
    /// value), so callers can say which file a bad array came from. Keeps an origin that is already set.
    pub fn at(mut self, origin: &Origin) -> Self {
        let slot = match &mut self {
            Self::Io { origin, .. }
            | Self::Zip { origin, .. }
            | Self::MissingKey { origin, .. }
            | Self::Truncated { origin, .. }
            | Self::NpyHeader { origin, .. }
            | Self::UnsupportedDtype { origin, .. }
            | Self::DataLength { origin, .. }
            | Self::Pickle { origin, .. }
            | Self::UnsupportedOpcode { origin, .. }
            | Self::Value { origin, .. } => origin,
        };
        if slot.is_unknown() {
            *slot = origin.clone();
        }
        self
    }

    /// Shorthand for a [`PyIoError::Value`] without an origin.
    pub(crate) fn value(
        what: impl Into<String>,
        expected: impl Into<String>,
        found: impl Into<String>,
    ) -> Self {
        Self::Value {
            origin: Origin::default(),
            what: what.into(),
            expected: expected.into(),
            found: found.into(),
        }
    }
}

/// Result alias used throughout the crate.
pub type Result<T> = std::result::Result<T, PyIoError>;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn at_fills_only_a_missing_origin() {
        let err = PyIoError::value("betas", "float", "str").at(&Origin::member("m.npz", "betas"));
        assert_eq!(
            err.to_string(),
            "m.npz [betas]: betas: expected float, found str"
        );
        let kept = err.at(&Origin::file("other.npz"));
        assert!(kept.to_string().starts_with("m.npz [betas]"));
    }

    #[test]
    fn child_nests_members() {
        let inner = Origin::member("w.whl", "anny.pth").child("data.pkl");
        assert_eq!(inner.to_string(), "w.whl [anny.pth/data.pkl]");
    }
}
