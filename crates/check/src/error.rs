//! Errors that stop the checker before it can report (exit code 2), as opposed to failed checks.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CheckError {
    #[error("reading {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path} is not JSON: {source}")]
    Json {
        path: PathBuf,
        source: serde_json::Error,
    },
    #[error("{path} is not a pdhuman dataset.json: {source}")]
    Manifest {
        path: PathBuf,
        source: crate::json::SchemaError,
    },
    #[error("loading the body model {path}: {source}")]
    Body {
        path: PathBuf,
        source: pdhuman_body::BodyError,
    },
    #[error("the body model {path} has no triangles or vertices to ray-cast: {source}")]
    Mesh {
        path: PathBuf,
        source: crate::raycast::RayCastError,
    },
    #[error("posing the body model: {0}")]
    Pose(#[from] pdhuman_body::BodyError),
}
