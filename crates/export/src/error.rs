//! The crate's one error type: every message names the file or field, what was expected and what
//! was found.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ExportError {
    #[error("{0} holds no pdhuman dataset (no dataset.json)")]
    NotADataset(PathBuf),
    #[error(transparent)]
    Manifest(#[from] pdhuman_format::manifest::ManifestError),
    #[error(transparent)]
    Records(#[from] pdhuman_format::finish::FinishError),
    #[error(transparent)]
    Stats(#[from] pdhuman_format::stats::StatsError),
    #[error(
        "{dir}: the dataset has no {split} split (it holds {})",
        split_names(available)
    )]
    UnknownSplit {
        dir: PathBuf,
        split: pdhuman_format::Split,
        available: Vec<pdhuman_format::Split>,
    },
    #[error("{dir}: split {split} has no sample {id:?} (ids are 8-digit indices, {count} samples)")]
    UnknownSample {
        dir: PathBuf,
        split: pdhuman_format::Split,
        id: String,
        count: usize,
    },
    #[error(
        "{dir}: sample {split}/{id} has no image files (the dataset was generated with --records-only); {what} needs the images"
    )]
    NoImages {
        dir: PathBuf,
        split: pdhuman_format::Split,
        id: String,
        what: &'static str,
    },
    #[error("reading {path}: {source}")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("decoding {path}: {source}")]
    Image {
        path: PathBuf,
        source: image::ImageError,
    },
    #[error("decoding {path}: {source}")]
    Exr {
        path: PathBuf,
        source: pdhuman_format::files::ExrReadError,
    },
    #[error("{path}: expected {expected}, found {found}")]
    Content {
        path: PathBuf,
        expected: String,
        found: String,
    },
    #[error("encoding {what}: {source}")]
    Encode {
        what: &'static str,
        source: image::ImageError,
    },
    #[error(transparent)]
    Write(#[from] pdhuman_format::files::FileError),
    #[error("writing {path}: {source}")]
    WriteIo {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("drawing the plot {plot}: {message}")]
    Plot { plot: String, message: String },
    #[error("the embedded font {name} could not be parsed")]
    Font { name: &'static str },
    #[error("{option}: expected {expected}, found {found}")]
    Option {
        option: &'static str,
        expected: String,
        found: String,
    },
    #[error(
        "body model {file}: its sha256 is {found}, but dataset.json's body.sha256 is {expected}; pass the model the dataset was made with"
    )]
    BodyMismatch {
        file: String,
        expected: String,
        found: String,
    },
    #[error("posing the body of sample {split}/{id}: {source}")]
    Body {
        split: pdhuman_format::Split,
        id: String,
        source: pdhuman_body::BodyError,
    },
}

/// `train and test`, `test`, or `no split` for a message.
fn split_names(splits: &[pdhuman_format::Split]) -> String {
    let names: Vec<&str> = splits.iter().map(|s| s.name()).collect();
    if names.is_empty() {
        "no split".to_string()
    } else {
        names.join(" and ")
    }
}
