//! The 24 SMPL joints: names, parents (docs/ARCHITECTURE.md), sides and a nominal rest skeleton.

use serde::{Deserialize, Serialize};

/// SMPL joints in SMPL order; `as usize` is the SMPL index. Serde names are SMPL's snake_case names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SmplJoint {
    Pelvis,
    LeftHip,
    RightHip,
    Spine1,
    LeftKnee,
    RightKnee,
    Spine2,
    LeftAnkle,
    RightAnkle,
    Spine3,
    LeftFoot,
    RightFoot,
    Neck,
    LeftCollar,
    RightCollar,
    Head,
    LeftShoulder,
    RightShoulder,
    LeftElbow,
    RightElbow,
    LeftWrist,
    RightWrist,
    LeftHand,
    RightHand,
}

/// All 24 SMPL joints, the root included (the body model's count).
pub const NUM_JOINTS: usize = pdhuman_body::NUM_BODY_JOINTS;
/// Joints 1..=23, the ones in `body_pose`.
pub const NUM_BODY_POSE_JOINTS: usize = 23;

impl SmplJoint {
    pub const ALL: [SmplJoint; NUM_JOINTS] = [
        Self::Pelvis,
        Self::LeftHip,
        Self::RightHip,
        Self::Spine1,
        Self::LeftKnee,
        Self::RightKnee,
        Self::Spine2,
        Self::LeftAnkle,
        Self::RightAnkle,
        Self::Spine3,
        Self::LeftFoot,
        Self::RightFoot,
        Self::Neck,
        Self::LeftCollar,
        Self::RightCollar,
        Self::Head,
        Self::LeftShoulder,
        Self::RightShoulder,
        Self::LeftElbow,
        Self::RightElbow,
        Self::LeftWrist,
        Self::RightWrist,
        Self::LeftHand,
        Self::RightHand,
    ];

    pub fn index(self) -> usize {
        self as usize
    }

    /// SMPL's snake_case name, as in recipes and docs.
    pub fn name(self) -> &'static str {
        JOINT_NAMES[self.index()]
    }

    pub fn parent(self) -> Option<SmplJoint> {
        PARENTS[self.index()].map(|p| Self::ALL[p])
    }

    /// True for the joints on the body's right (-X) side, whose Euler angles the pose tables and
    /// limits write mirrored (see [`crate::limits`]).
    pub fn is_right(self) -> bool {
        self.name().starts_with("right_")
    }

    /// The same joint on the other side (itself for the spine, neck, head and pelvis).
    pub fn mirror(self) -> SmplJoint {
        let name = self.name();
        let other = if let Some(rest) = name.strip_prefix("left_") {
            format!("right_{rest}")
        } else if let Some(rest) = name.strip_prefix("right_") {
            format!("left_{rest}")
        } else {
            return self;
        };
        let index = JOINT_NAMES.iter().position(|n| *n == other);
        index.map_or(self, |i| Self::ALL[i])
    }
}

/// SMPL's joint names and kinematic tree (docs/ARCHITECTURE.md), as the body crate defines them.
pub use pdhuman_body::{SMPL_JOINT_NAMES as JOINT_NAMES, SMPL_PARENTS as PARENTS};

/// A nominal adult rest skeleton (T-pose, metres, pelvis at the origin): SMPL-neutral-like joint
/// positions rounded to millimetres and made left/right symmetric. Only bone *directions* and overall
/// proportions are used (BVH rest-pose correction, default capsule sizes, tests); the body model's
/// own joints are what the generator poses.
pub const NOMINAL_REST_JOINTS: [[f64; 3]; NUM_JOINTS] = [
    [0.0, 0.0, 0.0],
    [0.068, -0.091, -0.005],
    [-0.068, -0.091, -0.005],
    [0.0, 0.115, -0.025],
    [0.105, -0.452, -0.016],
    [-0.105, -0.452, -0.016],
    [0.0, 0.250, -0.022],
    [0.088, -0.844, -0.053],
    [-0.088, -0.844, -0.053],
    [0.0, 0.310, 0.0],
    [0.121, -0.903, 0.077],
    [-0.121, -0.903, 0.077],
    [0.0, 0.512, -0.035],
    [0.077, 0.432, -0.020],
    [-0.077, 0.432, -0.020],
    [0.0, 0.662, 0.012],
    [0.166, 0.451, -0.045],
    [-0.166, 0.451, -0.045],
    [0.422, 0.436, -0.070],
    [-0.422, 0.436, -0.070],
    [0.676, 0.445, -0.074],
    [-0.676, 0.445, -0.074],
    [0.762, 0.436, -0.083],
    [-0.762, 0.436, -0.083],
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn enum_order_names_and_parents_agree_with_the_architecture_table() {
        for (i, joint) in SmplJoint::ALL.iter().enumerate() {
            assert_eq!(joint.index(), i);
            let json = serde_json::to_string(joint).unwrap();
            assert_eq!(json, format!("\"{}\"", JOINT_NAMES[i]));
        }
        assert_eq!(SmplJoint::LeftHand.parent(), Some(SmplJoint::LeftWrist));
        assert_eq!(SmplJoint::Head.parent(), Some(SmplJoint::Neck));
        assert_eq!(SmplJoint::LeftCollar.parent(), Some(SmplJoint::Spine3));
        assert!(SmplJoint::RightElbow.is_right() && !SmplJoint::LeftElbow.is_right());
        assert_eq!(SmplJoint::RightElbow.mirror(), SmplJoint::LeftElbow);
        assert_eq!(SmplJoint::LeftCollar.mirror(), SmplJoint::RightCollar);
        assert_eq!(SmplJoint::Spine2.mirror(), SmplJoint::Spine2);
        for joint in SmplJoint::ALL {
            assert_eq!(joint.mirror().mirror(), joint);
            assert_eq!(
                joint.mirror().parent(),
                joint.parent().map(SmplJoint::mirror)
            );
        }
        // Every parent precedes its child, which the forward kinematics rely on.
        assert!(
            PARENTS
                .iter()
                .enumerate()
                .all(|(i, p)| p.is_none_or(|p| p < i))
        );
    }

    #[test]
    fn nominal_skeleton_is_mirror_symmetric() {
        for joint in SmplJoint::ALL.into_iter().filter(|j| j.is_right()) {
            let left_name = joint.name().replace("right_", "left_");
            let left = JOINT_NAMES.iter().position(|n| *n == left_name).unwrap();
            let (r, l) = (
                NOMINAL_REST_JOINTS[joint.index()],
                NOMINAL_REST_JOINTS[left],
            );
            assert_eq!([-r[0], r[1], r[2]], l, "{}", joint.name());
        }
    }
}
