//! The crate's error type. Messages name the file, the key, field or line, what was expected and
//! what was found.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PoseError {
    /// A `.npz` archive or one of its members could not be read (the pyio error names file and key).
    #[error(transparent)]
    Npz(#[from] pdhuman_pyio::PyIoError),
    /// A motion file's content (an AMASS key, a frame stride) has the wrong shape or value.
    #[error("{}: {what}: expected {expected}, found {found}", file.display())]
    Motion {
        file: PathBuf,
        what: String,
        expected: String,
        found: String,
    },
    /// A motion file could not be read from disk.
    #[error("{}: cannot read: {source}", file.display())]
    Io {
        file: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// A BVH file does not follow the format.
    #[error("{}:{line}: {what}: expected {expected}, found {found}", file.display())]
    BvhSyntax {
        file: PathBuf,
        line: usize,
        what: String,
        expected: String,
        found: String,
    },
    /// A BVH skeleton cannot be retargeted onto SMPL.
    #[error("{}: skeleton {skeleton}: {problem}", file.display())]
    BvhSkeleton {
        file: PathBuf,
        skeleton: String,
        problem: String,
    },
    /// A pose-sampling setting is out of range.
    #[error("pose sampling field {field}: expected {expected}, found {found}")]
    Setting {
        field: String,
        expected: String,
        found: String,
    },
}
