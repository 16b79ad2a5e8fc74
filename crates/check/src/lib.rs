//! `pdhuman check`: the independent checker of pdhuman datasets.
//!
//! It reads only the dataset directory, the body model file (and the regressor files beside it)
//! and the input files whose sha256 `dataset.json` records, and recomputes every label with
//! its own code: the SMPL forward pass (from `pdhuman-body`) of the recorded parameters,
//! projection with the recorded K, a CPU ray cast ([`raycast`]) of the posed mesh through pixel
//! centres, and Zolly's own 56x56 crop targets. It shares nothing with the generator or the
//! renderer, so a bug there cannot hide itself here.
//!
//! [`dollyzoom`] reproduces the paper's dolly-zoom table.

mod checks;
pub mod dataset;
pub mod dollyzoom;
mod error;
pub mod files;
pub mod geometry;
pub mod json;
pub mod raycast;
pub mod report;

pub use checks::{CheckOptions, H36M_HUMAN_DATA, InputDirs, SMPL_54_HUMAN_DATA, check_dataset};
pub use dataset::{BodyInfo, Dataset, Manifest, Record};
pub use error::CheckError;
pub use report::{CheckResult, Finding, Report};

/// Opens `dir` and checks it against the body model at `body_path` and the input files
/// `inputs` locates.
pub fn check_dir(
    dir: &std::path::Path,
    body_path: &std::path::Path,
    inputs: &InputDirs,
    options: CheckOptions,
) -> Result<Report, CheckError> {
    check_dataset(&Dataset::open(dir)?, body_path, inputs, options)
}
