//! The crate's one error type. Every message names the file (and the wheel member where there is
//! one), what was expected and what was found, so a user can tell a wrong download from a bug.

use std::path::PathBuf;

/// Everything that can go wrong finding the anny wheel, reading it and building the open body.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum OpenBodyError {
    /// A file could not be opened, read, written or renamed.
    #[error("{}: cannot {action}: {source}", path.display())]
    Io {
        path: PathBuf,
        action: &'static str,
        #[source]
        source: std::io::Error,
    },
    /// The file is not a readable zip archive (a wrong file, or a truncated download).
    #[error("{}: not a readable wheel (zip archive): {source}; delete it and download anny==0.6.2 again", path.display())]
    NotAZip {
        path: PathBuf,
        #[source]
        source: zip::result::ZipError,
    },
    /// A wheel member could not be read (corrupt or truncated data, bad CRC, bad gzip stream).
    #[error("{} [{member}]: cannot read this member of the wheel: {detail}", path.display())]
    Member {
        path: PathBuf,
        member: String,
        detail: String,
    },
    /// The wheel lacks a member the build needs (it is not the anny 0.6.2 wheel).
    #[error("{} [{member}]: missing from the wheel; expected the anny 0.6.2 wheel (anny-0.6.2-py3-none-any.whl)", path.display())]
    MissingMember { path: PathBuf, member: String },
    /// A member's content is not what anny 0.6.2 ships (parse error or inconsistent data).
    #[error("{} [{member}]: {what}: expected {expected}, found {found}", path.display())]
    Content {
        path: PathBuf,
        member: String,
        what: String,
        expected: String,
        found: String,
    },
    /// A torch checkpoint inside the wheel could not be decoded.
    #[error("{} [{member}]: {source}", path.display())]
    Torch {
        path: PathBuf,
        member: String,
        #[source]
        source: Box<pdhuman_pyio::PyIoError>,
    },
    /// A JPEG texture inside the wheel could not be decoded.
    #[error("{} [{member}]: cannot decode the image: {source}", path.display())]
    Image {
        path: PathBuf,
        member: String,
        #[source]
        source: image::ImageError,
    },
    /// A phenotype value is outside what the loaded model can evaluate.
    #[error("phenotype {name}: expected {expected}, found {found}")]
    Phenotype {
        name: &'static str,
        expected: String,
        found: String,
    },
    /// A pose argument has the wrong size.
    #[error("{what}: expected {expected}, found {found}")]
    Argument {
        what: &'static str,
        expected: String,
        found: String,
    },
    /// A numerical step of the build failed (a degenerate decomposition); this points at bad data.
    #[error("building the open body: {what}: {detail}")]
    Numerical { what: String, detail: String },
    /// `pip` could not download the wheel.
    #[error("cannot download anny==0.6.2 into {}: {detail}; download it by hand with `python3 -m pip download anny==0.6.2 --no-deps -d {}` or set PDHUMAN_ANNY_WHEEL to its path", cache_dir.display(), cache_dir.display())]
    Download { cache_dir: PathBuf, detail: String },
    /// The built model was rejected by the body crate (a bug in the conversion).
    #[error("the converted open body is not a valid SMPL-format model: {0}")]
    Body(Box<pdhuman_body::BodyError>),
    /// Writing the `.npz` failed.
    #[error("{}: cannot write the open body: {source}", path.display())]
    Write {
        path: PathBuf,
        #[source]
        source: Box<pdhuman_pyio::PyIoError>,
    },
}

impl From<pdhuman_body::BodyError> for OpenBodyError {
    fn from(error: pdhuman_body::BodyError) -> Self {
        Self::Body(Box::new(error))
    }
}
