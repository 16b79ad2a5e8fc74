//! The errors of this crate. Every message names the model file (or the in-memory origin), the key,
//! what was expected and what was found, so a user can fix the file without reading code.

use std::path::PathBuf;

/// Everything that can go wrong loading, validating, saving or posing a body model.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BodyError {
    #[error("{file}: cannot read the model file: {source}")]
    Read {
        file: PathBuf,
        #[source]
        source: std::io::Error,
    },

    #[error("{file}: cannot encode the model as .npz: {source}")]
    Encode {
        file: PathBuf,
        #[source]
        source: Box<pdhuman_pyio::PyIoError>,
    },

    #[error("{file}: cannot write the model file: {source}")]
    Write {
        file: PathBuf,
        #[source]
        source: std::io::Error,
    },

    #[error("{file}: not a readable .npz archive: {source}")]
    Npz {
        file: PathBuf,
        #[source]
        source: Box<pdhuman_pyio::PyIoError>,
    },

    #[error("{file}: key `{key}` cannot be read: {source}")]
    Array {
        file: String,
        key: String,
        #[source]
        source: Box<pdhuman_pyio::PyIoError>,
    },

    #[error(
        "{file}: cannot read this pickle ({reason}). Convert it to .npz with the smplx package's own \
         loader, then load the .npz:\n{snippet}"
    )]
    Pickle {
        file: PathBuf,
        reason: String,
        snippet: String,
    },

    #[error("{file}: unsupported model file extension {found:?}, expected `.npz` or `.pkl`")]
    Extension { file: PathBuf, found: String },

    #[error("{file}: key `{key}` is missing, expected {expected}")]
    MissingKey {
        file: String,
        key: String,
        expected: String,
    },

    #[error("{file}: key `{key}` has shape {found:?}, expected {expected}")]
    Shape {
        file: String,
        key: String,
        expected: String,
        found: Vec<usize>,
    },

    #[error("{file}: key `{key}` has dtype {found}, expected {expected}")]
    Dtype {
        file: String,
        key: String,
        expected: String,
        found: String,
    },

    #[error("{file}: key `{key}` holds {value} at flat index {index}, expected finite numbers")]
    NonFinite {
        file: String,
        key: String,
        index: usize,
        value: f64,
    },

    #[error(
        "{file}: key `{key}` row {row} refers to index {found}, expected an index below {count}"
    )]
    IndexOutOfRange {
        file: String,
        key: String,
        row: usize,
        found: i64,
        count: usize,
    },

    #[error(
        "{file}: key `weights` gives vertex {vertex} the weight {found} for joint {joint}, \
         expected weights >= 0"
    )]
    NegativeWeight {
        file: String,
        vertex: usize,
        joint: usize,
        found: f64,
    },

    #[error(
        "{file}: key `weights` row of vertex {vertex} sums to {found}, expected 1 within {tolerance}"
    )]
    WeightSum {
        file: String,
        vertex: usize,
        found: f64,
        tolerance: f64,
    },

    #[error("{file}: key `kintree_table` is not a tree rooted at joint 0: {problem}")]
    Kintree { file: String, problem: String },

    #[error("{file}: key `{key}`: expected {expected}, found {found}")]
    Invalid {
        file: String,
        key: String,
        expected: String,
        found: String,
    },

    #[error(
        "{file}: `betas` has {found} values, expected at most {expected} (the model's shape components)"
    )]
    TooManyBetas {
        file: String,
        expected: usize,
        found: usize,
    },

    #[error(
        "{file}: the rest shape was computed for other betas than the parameters' ({shape:?} against {params:?})"
    )]
    RestShapeMismatch {
        file: String,
        shape: Vec<f64>,
        params: Vec<f64>,
    },

    #[error(
        "{file}: missing; the SMPL body {model} needs it beside the model for the smpl_54 and h36m \
         keypoints. Copy J_regressor_extra.npy and J_regressor_h36m.npy (from SPIN's or Zolly's \
         body_models/smpl/ folder) next to the model file"
    )]
    MissingRegressor { file: PathBuf, model: PathBuf },

    #[error("SMPL parameter `{field}` value {index} is {found}, expected a finite number")]
    NonFiniteParameter {
        field: &'static str,
        index: usize,
        found: f64,
    },
}
