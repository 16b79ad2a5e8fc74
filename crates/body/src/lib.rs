//! SMPL-format body models: loading and validating `.npz`/`.pkl` files in the layout the `smplx`
//! Python package reads, the forward pass (shape and pose blend shapes, joint regression, linear
//! blend skinning) in f64, per-triangle part labels, and writing a model back to `.npz`.

mod error;
mod file;
mod forward;
mod joints;
mod keypoints;
mod model;
mod parts;

pub use error::BodyError;
pub use forward::{PosedBody, RestShape, SmplParams};
pub use joints::{
    Gender, NUM_BODY_JOINTS, NUM_POSE_BASIS, SMPL_JOINT_NAMES, SMPL_PARENTS, UnknownGender,
};
pub use keypoints::{
    BodyKeypoints, EXTRA_FILE, EXTRA_JOINT_NAMES, EXTRA_KEY, H36M_FILE, H36M_JOINT_NAMES, H36M_KEY,
    LANDMARK_NAMES, LANDMARKS_KEY, NUM_EXTRA_JOINTS, NUM_H36M_JOINTS, NUM_LANDMARKS, NUM_SMPL_54,
    Regressor, RegressorFile, SMPL_LANDMARK_VERTICES, SMPL_VERTEX_COUNT,
};
pub use model::{BodyModel, BodyModelParts, EXTRA_PREFIXES, Mask, Uvs, WEIGHT_SUM_TOLERANCE};
