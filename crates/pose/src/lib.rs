//! Where PDHuman's body poses come from: a built-in library of named SMPL poses with anatomical
//! joint limits and seeded perturbations, AMASS-style `.npz` motion files, BVH motion capture and
//! DeepMimic clips retargeted onto SMPL's 24 joints, and a capsule test that rejects self-intersecting poses.
//!
//! Poses are SMPL axis-angle in SMPL's frame (Y up, the body faces +Z, its left at +X): a
//! `global_orient` and 23 `body_pose` rotations, each relative to its parent. docs/POSES.md documents
//! the Euler convention, the limits, the BVH joint maps and the retargeting method.

mod amass;
mod bvh;
mod collision;
mod deepmimic;
mod error;
mod joints;
mod library;
mod limits;
mod retarget;
mod rotation;
mod sampling;
#[cfg(test)]
mod test_support;

pub use amass::{AmassMotion, Z_UP_TO_Y_UP, load_amass};
pub use bvh::{Bvh, BvhChannel, BvhJoint, parse_bvh, read_bvh};
pub use collision::{
    ADULT_HEIGHT_M, Capsule, CollisionCheck, Interpenetration, NORMAL_CONTACTS, intersects_itself,
    self_intersections,
};
pub use deepmimic::{
    DEEPMIMIC_FRAME_LEN, DEEPMIMIC_TO_SMPL, DeepMimicClip, deepmimic_pose, parse_deepmimic,
    read_deepmimic, retarget_deepmimic,
};
pub use error::PoseError;
pub use joints::{
    JOINT_NAMES, NOMINAL_REST_JOINTS, NUM_BODY_POSE_JOINTS, NUM_JOINTS, PARENTS, SmplJoint,
};
pub use library::{EulerPose, LibraryPose, MotionFrame, SmplPose, library, library_pose};
pub use limits::{BODY_LIMITS, JointLimits, anatomical_rotation, joint_limits};
pub use retarget::{BvhSkeleton, RetargetedMotion, retarget_bvh};
pub use sampling::{
    ClipFiles, PoseSampler, PoseSampling, PoseSource, SampledPose, augmented_frame,
    perturbed_library_pose, sample_library_pose,
};
