//! The open default body: an SMPL-format body model built from the CC0 MakeHuman data shipped in the
//! `anny==0.6.2` wheel, so pdhuman runs without the licensed SMPL model.
//!
//! [`AnnyModel`] is a Rust port of the default `anny.Anny()` forward pass; the SMPL conversion (frame,
//! T-pose template, 24 joints, merged weights, joint regressor, PCA shape space) is described in
//! `docs/OPEN_BODY.md`.

mod anny;
mod anny_bone_data;
mod body_cache;
mod build;
mod calibration;
mod convert;
mod error;
mod landmarks;
mod obj;
mod pca;
mod phenotype;
mod regressor;
mod rig;
mod shapes;
mod textures;
mod topology;
mod wheel;

pub use anny::{AnnyModel, PosedBody, RestBody, nearest_rotation};
pub use body_cache::{OPEN_BODY_FILE, default_cache_dir, ensure_open_body, resolve_wheel};
pub use build::{
    BuildReport, HELD_OUT_SAMPLES, NUM_BETAS, OpenBody, SEED, TRAINING_SAMPLES, YEARS,
    build_open_body,
};
pub use calibration::Calibration;
pub use convert::{JOINT_BONES, smpl_segment, to_smpl, tpose_deltas};
pub use error::OpenBodyError;
pub use phenotype::Phenotype;
pub use topology::Topology;
pub use wheel::{ANNY_VERSION, WHEEL_FILE_NAME, Wheel};
