//! SMPL-format body models: loading and validating `.npz`/`.pkl` files in the layout the `smplx`
//! Python package reads, the forward pass (shape and pose blend shapes, joint regression, linear
//! blend skinning) in f64, per-triangle part labels, and writing a model back to `.npz`.

mod error;
mod file;
mod forward;
mod joints;
mod model;
mod parts;

pub use error::BodyError;
pub use forward::{PosedBody, SmplParams};
pub use joints::{
    Gender, NUM_BODY_JOINTS, NUM_POSE_BASIS, SMPL_JOINT_NAMES, SMPL_PARENTS, UnknownGender,
};
pub use model::{BodyModel, BodyModelParts, EXTRA_PREFIXES, Mask, Uvs, WEIGHT_SUM_TOLERANCE};
