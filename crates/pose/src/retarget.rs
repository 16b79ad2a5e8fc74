//! Retargeting BVH motion onto SMPL's 24 joints (method and joint maps: docs/POSES.md).
//!
//! 1. Map SMPL joints to BVH joints by name (CMU or Mixamo skeleton; any `prefix:` is ignored).
//! 2. Align frames: `B` maps SMPL coordinates to BVH coordinates so that the BVH rest skeleton's
//!    left (right hip -> left hip), up (pelvis -> head) and forward axes land on the nominal SMPL
//!    skeleton's.
//! 3. Each mapped SMPL joint `s` takes its world rotation from the BVH joint that carries the bone
//!    to its SMPL child `c`: the BVH parent of `c`'s joint. Unmapped BVH joints on that chain (CMU's
//!    Neck1) thus fold into `s`, the nearest mapped ancestor. In SMPL coordinates that rotation is
//!    `Bᵀ G B`.
//! 4. Rest correction: `C_s` turns the SMPL T-pose bone direction onto the BVH rest bone direction
//!    (e.g. arms down), so `W_s = Bᵀ G B C_s` moves the SMPL bone exactly as the BVH bone moves.
//!    Leaf joints (head, toes, hands) reuse their parent's correction.
//! 5. Local rotations along SMPL's tree: `θ_s = W_parent(s)ᵀ W_s`; the global orientation is `W_0`.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use crate::bvh::Bvh;
use crate::error::PoseError;
use crate::joints::{NOMINAL_REST_JOINTS, NUM_BODY_JOINTS, NUM_JOINTS, PARENTS, SmplJoint};
use crate::library::{MotionFrame, SmplPose};
use crate::rotation::{
    IDENTITY, Mat3, apply, between, cross, dot, mul, normalized, sub, to_axis_angle, transpose,
};

/// Which joint-name map to use for a BVH file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BvhSkeleton {
    /// CMU if the file has a `LowerBack` joint, Mixamo if it has `Spine2`.
    #[default]
    Auto,
    /// The CMU motion-capture database's skeleton (cgspeed BVH conversion).
    Cmu,
    /// Adobe Mixamo's skeleton (`mixamorig:` names).
    Mixamo,
}

impl BvhSkeleton {
    fn label(self) -> &'static str {
        match self {
            BvhSkeleton::Auto => "auto",
            BvhSkeleton::Cmu => "cmu",
            BvhSkeleton::Mixamo => "mixamo",
        }
    }

    /// BVH joint name (without prefix) for every SMPL joint, in SMPL order; `None` = not mapped.
    fn names(self) -> [Option<&'static str>; NUM_JOINTS] {
        let (spine1, spine2, spine3, left_hand, right_hand) = match self {
            BvhSkeleton::Mixamo => ("Spine", "Spine1", "Spine2", None, None),
            _ => (
                "LowerBack",
                "Spine",
                "Spine1",
                Some("LeftFingerBase"),
                Some("RightFingerBase"),
            ),
        };
        [
            Some("Hips"),
            Some("LeftUpLeg"),
            Some("RightUpLeg"),
            Some(spine1),
            Some("LeftLeg"),
            Some("RightLeg"),
            Some(spine2),
            Some("LeftFoot"),
            Some("RightFoot"),
            Some(spine3),
            Some("LeftToeBase"),
            Some("RightToeBase"),
            Some("Neck"),
            Some("LeftShoulder"),
            Some("RightShoulder"),
            Some("Head"),
            Some("LeftArm"),
            Some("RightArm"),
            Some("LeftForeArm"),
            Some("RightForeArm"),
            Some("LeftHand"),
            Some("RightHand"),
            left_hand,
            right_hand,
        ]
    }
}

/// SMPL joints a BVH file may lack: toes and hands then keep zero rotation.
const OPTIONAL: [SmplJoint; 4] = [
    SmplJoint::LeftFoot,
    SmplJoint::RightFoot,
    SmplJoint::LeftHand,
    SmplJoint::RightHand,
];

/// The SMPL child whose bone a joint's rotation is measured on; `None` for leaves.
const DIRECTION_CHILD: [Option<usize>; NUM_JOINTS] = [
    Some(3),
    Some(4),
    Some(5),
    Some(6),
    Some(7),
    Some(8),
    Some(9),
    Some(10),
    Some(11),
    Some(12),
    None,
    None,
    Some(15),
    Some(16),
    Some(17),
    None,
    Some(18),
    Some(19),
    Some(20),
    Some(21),
    Some(22),
    Some(23),
    None,
    None,
];

/// A BVH file's frames as SMPL poses.
#[derive(Debug, Clone)]
pub struct RetargetedMotion {
    pub file: PathBuf,
    /// The map that was used (never `Auto`).
    pub skeleton: BvhSkeleton,
    /// Frames `0, stride, 2·stride, ...` with their index in the file.
    pub frames: Vec<MotionFrame>,
}

/// Retargets every `stride`-th frame of `bvh` onto SMPL.
pub fn retarget_bvh(
    bvh: &Bvh,
    skeleton: BvhSkeleton,
    stride: usize,
) -> Result<RetargetedMotion, PoseError> {
    if stride == 0 {
        return Err(PoseError::Motion {
            file: bvh.file.clone(),
            what: "frame stride".into(),
            expected: "at least 1".into(),
            found: "0".into(),
        });
    }
    let plan = Plan::new(bvh, skeleton)?;
    let frames = (0..bvh.frame_count())
        .step_by(stride)
        .map(|frame| MotionFrame {
            frame,
            pose: plan.pose(bvh, frame),
        })
        .collect();
    Ok(RetargetedMotion {
        file: bvh.file.clone(),
        skeleton: plan.skeleton,
        frames,
    })
}

/// Everything about a file's retargeting that does not change per frame.
struct Plan {
    skeleton: BvhSkeleton,
    /// BVH joint whose global rotation drives each SMPL joint (`None`: unmapped, zero local rotation).
    source: [Option<usize>; NUM_JOINTS],
    /// Rest correction `C_s` per SMPL joint.
    correction: [Mat3; NUM_JOINTS],
    /// SMPL coordinates -> BVH coordinates.
    align: Mat3,
}

impl Plan {
    fn new(bvh: &Bvh, requested: BvhSkeleton) -> Result<Self, PoseError> {
        let bare: Vec<&str> = bvh
            .joints
            .iter()
            .map(|j| j.name.rsplit(':').next().unwrap_or(&j.name))
            .collect();
        let skeleton = match requested {
            BvhSkeleton::Auto if bare.contains(&"LowerBack") => BvhSkeleton::Cmu,
            BvhSkeleton::Auto if bare.contains(&"Spine2") => BvhSkeleton::Mixamo,
            BvhSkeleton::Auto => {
                return Err(skeleton_error(
                    bvh,
                    requested,
                    format!(
                        "cannot tell the skeleton: expected a CMU joint \"LowerBack\" or a Mixamo \
                         joint \"Spine2\"; joints present: {}",
                        list(&bare)
                    ),
                ));
            }
            other => other,
        };

        let mut mapped = [None; NUM_JOINTS];
        for (s, name) in skeleton.names().iter().enumerate() {
            let Some(name) = name else { continue };
            let hits: Vec<usize> = (0..bare.len()).filter(|&i| bare[i] == *name).collect();
            match hits.as_slice() {
                [one] => mapped[s] = Some(*one),
                [] if OPTIONAL.contains(&SmplJoint::ALL[s]) => {}
                [] => {
                    return Err(skeleton_error(
                        bvh,
                        skeleton,
                        format!(
                            "missing joint {name:?} (SMPL {}); joints present: {}",
                            SmplJoint::ALL[s].name(),
                            list(&bare)
                        ),
                    ));
                }
                _ => {
                    return Err(skeleton_error(
                        bvh,
                        skeleton,
                        format!("joint name {name:?} appears {} times", hits.len()),
                    ));
                }
            }
        }
        check_ancestry(bvh, skeleton, &mapped)?;

        let rest = bvh.rest_positions();
        let joint = |s: SmplJoint| mapped[s.index()].map(|i| rest[i]);
        let frame_of = |pos: &dyn Fn(SmplJoint) -> Option<[f64; 3]>| -> Option<Mat3> {
            body_frame(
                pos(SmplJoint::Pelvis)?,
                pos(SmplJoint::Head)?,
                pos(SmplJoint::LeftHip)?,
                pos(SmplJoint::RightHip)?,
            )
        };
        let bvh_frame = frame_of(&joint).ok_or_else(|| {
            skeleton_error(
                bvh,
                skeleton,
                "the rest pose has no up (hips to head) or left (right to left hip) direction"
                    .into(),
            )
        })?;
        let smpl_frame =
            frame_of(&|s: SmplJoint| Some(NOMINAL_REST_JOINTS[s.index()])).unwrap_or(IDENTITY);
        let align = mul(&bvh_frame, &transpose(&smpl_frame));
        let align_t = transpose(&align);

        let mut source = [None; NUM_JOINTS];
        let mut correction = [IDENTITY; NUM_JOINTS];
        for s in 0..NUM_JOINTS {
            let Some(own) = mapped[s] else { continue };
            let child = DIRECTION_CHILD[s].and_then(|c| mapped[c].map(|bvh_child| (c, bvh_child)));
            match child {
                Some((c, bvh_child)) => {
                    let carrier = bvh.joints[bvh_child].parent.unwrap_or(own);
                    source[s] = Some(carrier);
                    let bvh_dir = normalized(apply(&align_t, bvh.joints[bvh_child].offset));
                    let smpl_dir = normalized(sub(NOMINAL_REST_JOINTS[c], NOMINAL_REST_JOINTS[s]));
                    if let (Some(from), Some(to)) = (smpl_dir, bvh_dir) {
                        correction[s] = between(from, to);
                    }
                }
                None => {
                    source[s] = Some(own);
                    correction[s] = PARENTS[s].map_or(IDENTITY, |p| correction[p]);
                }
            }
        }
        Ok(Self {
            skeleton,
            source,
            correction,
            align,
        })
    }

    fn pose(&self, bvh: &Bvh, frame: usize) -> SmplPose {
        let global = bvh.global_rotations(frame);
        let align_t = transpose(&self.align);
        let mut world = [IDENTITY; NUM_JOINTS];
        for s in 0..NUM_JOINTS {
            world[s] = match self.source[s] {
                Some(b) => mul(
                    &mul(&align_t, &mul(&global[b], &self.align)),
                    &self.correction[s],
                ),
                None => PARENTS[s].map_or(IDENTITY, |p| world[p]),
            };
        }
        let body_pose: [[f64; 3]; NUM_BODY_JOINTS] = std::array::from_fn(|slot| {
            let s = slot + 1;
            let p = PARENTS[s].unwrap_or(0);
            to_axis_angle(&mul(&transpose(&world[p]), &world[s]))
        });
        SmplPose {
            global_orient: to_axis_angle(&world[0]),
            body_pose,
        }
    }
}

/// Orthonormal body frame as matrix columns (left, up, forward) in the skeleton's coordinates.
fn body_frame(
    pelvis: [f64; 3],
    head: [f64; 3],
    left_hip: [f64; 3],
    right_hip: [f64; 3],
) -> Option<Mat3> {
    let up = normalized(sub(head, pelvis))?;
    let across = sub(left_hip, right_hip);
    let left = normalized(sub(across, up.map(|c| c * dot(across, up))))?;
    let forward = cross(left, up);
    Some([
        [left[0], up[0], forward[0]],
        [left[1], up[1], forward[1]],
        [left[2], up[2], forward[2]],
    ])
}

/// Every mapped joint must hang below the BVH joint of its nearest mapped SMPL ancestor, or the
/// rotations would be measured along the wrong chain.
fn check_ancestry(
    bvh: &Bvh,
    skeleton: BvhSkeleton,
    mapped: &[Option<usize>; NUM_JOINTS],
) -> Result<(), PoseError> {
    for s in 1..NUM_JOINTS {
        let Some(own) = mapped[s] else { continue };
        let mut ancestor = PARENTS[s];
        while let Some(a) = ancestor {
            if mapped[a].is_some() {
                break;
            }
            ancestor = PARENTS[a];
        }
        let Some(bvh_ancestor) = ancestor.and_then(|a| mapped[a]) else {
            continue;
        };
        let mut walk = bvh.joints[own].parent;
        while let Some(j) = walk {
            if j == bvh_ancestor {
                break;
            }
            walk = bvh.joints[j].parent;
        }
        if walk.is_none() {
            return Err(skeleton_error(
                bvh,
                skeleton,
                format!(
                    "joint {:?} (SMPL {}) is expected below {:?}, but is not",
                    bvh.joints[own].name,
                    SmplJoint::ALL[s].name(),
                    bvh.joints[bvh_ancestor].name
                ),
            ));
        }
    }
    Ok(())
}

fn skeleton_error(bvh: &Bvh, skeleton: BvhSkeleton, problem: String) -> PoseError {
    PoseError::BvhSkeleton {
        file: bvh.file.clone(),
        skeleton: skeleton.label().to_string(),
        problem,
    }
}

fn list(names: &[&str]) -> String {
    const SHOWN: usize = 40;
    let mut out = names
        .iter()
        .take(SHOWN)
        .copied()
        .collect::<Vec<_>>()
        .join(", ");
    if names.len() > SHOWN {
        out.push_str(&format!(", ... ({} in all)", names.len()));
    }
    out
}
