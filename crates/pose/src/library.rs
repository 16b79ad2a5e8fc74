//! The built-in pose library: named SMPL poses written as per-joint anatomical Euler tables.
//!
//! Angles are degrees, `[x, y, z]`, composed `R = Rz(z) · Ry(y) · Rx(x)` in the parent's frame, with
//! right-side joints written mirrored (see [`crate::limits`]). Joints a pose does not name stay at
//! zero (SMPL's T-pose). Reading guide for the angles, the same on both sides:
//!
//! * hip: `x < 0` thigh forward, `x > 0` back; `z > 0` leg out to the side; `y > 0` toes (or, with
//!   the thigh raised, the knee) turned outwards.
//! * knee: `x > 0` bends (shin backwards). ankle: `x > 0` toes down, `x < 0` toes up. foot: toes.
//! * spine, neck, head: `x > 0` bends forward, `y > 0` turns to the body's left, `z > 0` tilts to
//!   the body's right.
//! * collar: `z > 0` shrugs, `y < 0` brings the shoulder forward.
//! * shoulder: `z` rolls the arm about the forward axis (0 sideways, -90 down, +90 up); `y < 0`
//!   swings it forward (from sideways at `z = 0`, from straight down at `z = -90`, from straight up at
//!   `z = 90`); `x > 0` turns it inwards about its own axis (which decides where the elbow bends to).
//! * elbow: `y < 0` bends (forearm forward for an unturned upper arm). wrist: `z < 0` flexes the hand
//!   towards the palm. hand: `z < 0` curls the fingers.
//! * global orientation (pelvis) uses the plain convention: `x > 0` tips the body forward, `x = -90`
//!   lies it on its back, `z = -90` on its left side.

use crate::joints::{NUM_BODY_POSE_JOINTS, SmplJoint};
use crate::limits::{anatomical_euler, anatomical_rotation, body_joint, euler_solutions};
use crate::rotation::{from_axis_angle, from_euler_deg, to_axis_angle};

/// One pose as anatomical Euler angles (degrees): the global orientation and the 23 body joints in
/// `body_pose` order.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EulerPose {
    pub global_deg: [f64; 3],
    pub body_deg: [[f64; 3]; NUM_BODY_POSE_JOINTS],
}

/// An SMPL pose in axis-angle (radians): what the body model consumes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SmplPose {
    pub global_orient: [f64; 3],
    /// Joints 1..=23, each relative to its parent.
    pub body_pose: [[f64; 3]; NUM_BODY_POSE_JOINTS],
}

impl SmplPose {
    /// The anatomical Euler angles of this pose ([`EulerPose::to_smpl`] recomposes it exactly);
    /// each joint takes the decomposition nearest its limits.
    pub fn to_euler(&self) -> EulerPose {
        let global = euler_solutions(&from_axis_angle(self.global_orient))[0];
        EulerPose {
            global_deg: global,
            body_deg: std::array::from_fn(|slot| {
                anatomical_euler(body_joint(slot), &from_axis_angle(self.body_pose[slot]))
            }),
        }
    }
}

/// One frame of a motion file: its index in the file and its pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotionFrame {
    pub frame: usize,
    pub pose: SmplPose,
}

impl EulerPose {
    /// The pose reflected through the body's sagittal plane (x -> -x): left and right joints swap
    /// their anatomical angles (which are written mirrored, so they carry over unchanged), and the
    /// global orientation keeps its X rotation and negates Y and Z.
    pub fn mirrored(&self) -> EulerPose {
        let [x, y, z] = self.global_deg;
        EulerPose {
            global_deg: [x, -y, -z],
            body_deg: std::array::from_fn(|slot| {
                self.body_deg[body_joint(slot).mirror().index() - 1]
            }),
        }
    }

    pub fn to_smpl(&self) -> SmplPose {
        SmplPose {
            global_orient: to_axis_angle(&from_euler_deg(self.global_deg)),
            body_pose: std::array::from_fn(|slot| {
                to_axis_angle(&anatomical_rotation(body_joint(slot), self.body_deg[slot]))
            }),
        }
    }
}

/// A left/right pair of joints, for table rows that set both sides to the same anatomical angles.
#[derive(Debug, Clone, Copy)]
enum Pair {
    Hip,
    Knee,
    Ankle,
    Foot,
    Collar,
    Shoulder,
    Elbow,
    Wrist,
    Hand,
}

impl Pair {
    fn joints(self) -> [SmplJoint; 2] {
        use SmplJoint::*;
        match self {
            Hip => [LeftHip, RightHip],
            Knee => [LeftKnee, RightKnee],
            Ankle => [LeftAnkle, RightAnkle],
            Foot => [LeftFoot, RightFoot],
            Collar => [LeftCollar, RightCollar],
            Shoulder => [LeftShoulder, RightShoulder],
            Elbow => [LeftElbow, RightElbow],
            Wrist => [LeftWrist, RightWrist],
            Hand => [LeftHand, RightHand],
        }
    }
}

/// One row of a pose table.
#[derive(Debug, Clone, Copy)]
enum Row {
    /// One joint.
    J(SmplJoint, [f64; 3]),
    /// Both joints of a pair, same anatomical angles.
    B(Pair, [f64; 3]),
}

/// A named library pose: global orientation plus table rows.
#[derive(Debug)]
pub struct LibraryPose {
    pub name: &'static str,
    global_deg: [f64; 3],
    rows: &'static [Row],
}

impl LibraryPose {
    pub fn euler(&self) -> EulerPose {
        let mut body_deg = [[0.0; 3]; NUM_BODY_POSE_JOINTS];
        for row in self.rows {
            let (joints, angles): (&[SmplJoint], [f64; 3]) = match row {
                J(joint, angles) => (std::slice::from_ref(joint), *angles),
                B(pair, angles) => (&pair.joints()[..], *angles),
            };
            for joint in joints {
                body_deg[joint.index() - 1] = angles;
            }
        }
        EulerPose {
            global_deg: self.global_deg,
            body_deg,
        }
    }
}

/// The library, in a fixed order (indices are stable within a release; names are the identity).
pub fn library() -> &'static [LibraryPose] {
    LIBRARY
}

/// Looks a library pose up by name.
pub fn library_pose(name: &str) -> Option<&'static LibraryPose> {
    LIBRARY.iter().find(|p| p.name == name)
}

use Pair::*;
use Row::{B, J};
use SmplJoint::{
    Head as HeadJ, LeftAnkle, LeftElbow, LeftFoot, LeftHip, LeftKnee, LeftShoulder, LeftWrist,
    Neck as NeckJ, RightAnkle, RightElbow, RightFoot, RightHand, RightHip, RightKnee,
    RightShoulder, RightWrist, Spine1, Spine2, Spine3,
};

const UPRIGHT: [f64; 3] = [0.0, 0.0, 0.0];

/// Arms hanging with a slight bend: the default for poses that do not use the arms.
const ARMS_DOWN: [Row; 2] = [B(Shoulder, [0.0, -5.0, -78.0]), B(Elbow, [0.0, -12.0, 0.0])];

macro_rules! pose {
    ($name:literal, $global:expr, [$($row:expr),* $(,)?]) => {
        LibraryPose { name: $name, global_deg: $global, rows: &[$($row),*] }
    };
}

static LIBRARY: &[LibraryPose] = &[
    // --- standing -------------------------------------------------------------------------------
    pose!("t_pose", UPRIGHT, []),
    pose!("a_pose", UPRIGHT, [B(Shoulder, [0.0, 0.0, -45.0])]),
    pose!(
        "stand_relaxed",
        UPRIGHT,
        [
            ARMS_DOWN[0],
            ARMS_DOWN[1],
            B(Hip, [0.0, 5.0, 3.0]),
            B(Wrist, [0.0, 0.0, -5.0]),
            B(Hand, [0.0, 0.0, -15.0]),
        ]
    ),
    pose!(
        "stand_attention",
        UPRIGHT,
        [B(Shoulder, [0.0, 0.0, -82.0]), B(Elbow, [0.0, -5.0, 0.0])]
    ),
    pose!(
        "stand_contrapposto",
        UPRIGHT,
        [
            J(LeftHip, [-8.0, 0.0, 4.0]),
            J(LeftKnee, [14.0, 0.0, 0.0]),
            J(LeftAnkle, [6.0, 0.0, 0.0]),
            J(Spine1, [0.0, 0.0, -4.0]),
            J(Spine3, [0.0, 0.0, 4.0]),
            J(NeckJ, [0.0, 10.0, 3.0]),
            B(Shoulder, [0.0, 0.0, -78.0]),
            B(Elbow, [0.0, -15.0, 0.0]),
        ]
    ),
    pose!(
        "stand_hands_on_hips",
        UPRIGHT,
        [
            B(Shoulder, [66.0, 16.0, -50.0]),
            B(Elbow, [0.0, -90.0, 0.0]),
            B(Wrist, [0.0, 25.0, 40.0]),
        ]
    ),
    pose!(
        "stand_crossed_arms",
        UPRIGHT,
        [
            J(LeftShoulder, [50.0, -30.0, -85.0]),
            J(RightShoulder, [40.0, -20.0, -85.0]),
            J(LeftElbow, [0.0, -110.0, 0.0]),
            J(RightElbow, [0.0, -100.0, 0.0]),
            B(Wrist, [0.0, 25.0, 0.0]),
        ]
    ),
    pose!(
        "stand_look_around",
        UPRIGHT,
        [
            ARMS_DOWN[0],
            ARMS_DOWN[1],
            J(Spine3, [0.0, 15.0, 0.0]),
            J(NeckJ, [-5.0, 45.0, 0.0]),
        ]
    ),
    pose!(
        "stand_one_leg",
        UPRIGHT,
        [
            J(LeftHip, [-60.0, 0.0, 5.0]),
            J(LeftKnee, [90.0, 0.0, 0.0]),
            J(LeftAnkle, [20.0, 0.0, 0.0]),
            B(Shoulder, [0.0, 0.0, -30.0]),
            B(Elbow, [0.0, -10.0, 0.0]),
        ]
    ),
    pose!(
        "arms_up",
        UPRIGHT,
        [
            B(Collar, [0.0, 0.0, 15.0]),
            B(Shoulder, [0.0, 0.0, 80.0]),
            B(Elbow, [0.0, -5.0, 0.0]),
        ]
    ),
    pose!(
        "arms_up_v",
        UPRIGHT,
        [B(Shoulder, [0.0, -10.0, 50.0]), B(Elbow, [0.0, -5.0, 0.0])]
    ),
    // --- gestures: waving, pointing ----------------------------------------------------------------
    pose!(
        "wave_left",
        UPRIGHT,
        [
            J(LeftShoulder, [-90.0, 0.0, 20.0]),
            J(LeftElbow, [0.0, -100.0, 0.0]),
            J(LeftWrist, [0.0, 0.0, 10.0]),
            J(RightShoulder, [0.0, -5.0, -78.0]),
            J(RightElbow, [0.0, -12.0, 0.0]),
            J(NeckJ, [0.0, 10.0, 0.0]),
        ]
    ),
    pose!(
        "wave_right",
        UPRIGHT,
        [
            J(RightShoulder, [-90.0, -10.0, 30.0]),
            J(RightElbow, [0.0, -90.0, 0.0]),
            J(RightWrist, [0.0, 0.0, -15.0]),
            J(LeftShoulder, [0.0, -5.0, -78.0]),
            J(LeftElbow, [0.0, -12.0, 0.0]),
            J(NeckJ, [0.0, -10.0, 0.0]),
        ]
    ),
    pose!(
        "point_forward_right",
        UPRIGHT,
        [
            J(RightShoulder, [0.0, -80.0, 5.0]),
            J(RightElbow, [0.0, -3.0, 0.0]),
            J(RightHand, [0.0, 0.0, -40.0]),
            J(LeftShoulder, [0.0, -5.0, -78.0]),
            J(LeftElbow, [0.0, -12.0, 0.0]),
        ]
    ),
    pose!(
        "point_forward_left",
        UPRIGHT,
        [
            J(LeftShoulder, [0.0, -75.0, 15.0]),
            J(LeftElbow, [0.0, -5.0, 0.0]),
            J(SmplJoint::LeftHand, [0.0, 0.0, -40.0]),
            J(RightShoulder, [0.0, 0.0, -80.0]),
            J(Spine3, [0.0, -10.0, 0.0]),
        ]
    ),
    pose!(
        "point_side_left",
        UPRIGHT,
        [
            J(LeftShoulder, [0.0, -20.0, 10.0]),
            J(SmplJoint::LeftHand, [0.0, 0.0, -40.0]),
            J(RightShoulder, [0.0, -5.0, -78.0]),
            J(RightElbow, [0.0, -12.0, 0.0]),
            J(NeckJ, [0.0, 45.0, 0.0]),
        ]
    ),
    // --- reaching towards the camera (+Z), the strongest perspective distortion ---------------------
    pose!(
        "reach_forward_both",
        UPRIGHT,
        [
            B(Shoulder, [0.0, -85.0, 0.0]),
            B(Elbow, [0.0, -5.0, 0.0]),
            J(Spine2, [5.0, 0.0, 0.0]),
        ]
    ),
    pose!(
        "reach_forward_left",
        UPRIGHT,
        [
            J(LeftShoulder, [0.0, -85.0, 5.0]),
            J(LeftElbow, [0.0, -5.0, 0.0]),
            J(Spine2, [8.0, -10.0, 0.0]),
            J(Spine3, [5.0, -10.0, 0.0]),
            J(RightShoulder, [0.0, 0.0, -80.0]),
            J(RightElbow, [0.0, -10.0, 0.0]),
        ]
    ),
    pose!(
        "reach_forward_right",
        UPRIGHT,
        [
            J(RightShoulder, [0.0, -85.0, 5.0]),
            J(RightElbow, [0.0, -5.0, 0.0]),
            J(Spine2, [8.0, 10.0, 0.0]),
            J(Spine3, [5.0, 10.0, 0.0]),
            J(LeftShoulder, [0.0, 0.0, -80.0]),
            J(LeftElbow, [0.0, -10.0, 0.0]),
        ]
    ),
    pose!(
        "reach_forward_lean",
        [20.0, 0.0, 0.0],
        [
            J(LeftHip, [-30.0, 0.0, 0.0]),
            J(LeftKnee, [10.0, 0.0, 0.0]),
            J(RightHip, [-10.0, 0.0, 0.0]),
            J(LeftAnkle, [0.0, 0.0, 0.0]),
            J(RightAnkle, [-10.0, 0.0, 0.0]),
            J(Spine1, [5.0, 0.0, 0.0]),
            J(NeckJ, [-25.0, 0.0, 0.0]),
            B(Shoulder, [0.0, -70.0, 85.0]),
            B(Elbow, [0.0, -5.0, 0.0]),
        ]
    ),
    pose!(
        "selfie_right",
        UPRIGHT,
        [
            J(RightShoulder, [0.0, -63.0, 80.0]),
            J(RightElbow, [0.0, -15.0, 0.0]),
            J(RightWrist, [0.0, 0.0, 30.0]),
            J(LeftShoulder, [0.0, -5.0, -78.0]),
            J(LeftElbow, [0.0, -12.0, 0.0]),
            J(NeckJ, [-10.0, -15.0, 0.0]),
            J(HeadJ, [-10.0, 0.0, 0.0]),
        ]
    ),
    pose!(
        "selfie_left",
        UPRIGHT,
        [
            J(LeftShoulder, [0.0, -60.0, 75.0]),
            J(LeftElbow, [0.0, -25.0, 0.0]),
            J(LeftWrist, [0.0, 0.0, 30.0]),
            J(RightShoulder, [0.0, 0.0, -80.0]),
            J(NeckJ, [-10.0, 15.0, 5.0]),
            J(HeadJ, [-5.0, 0.0, 0.0]),
        ]
    ),
    // --- walking: heel strike and mid-stance on each leg, arms swinging opposite -------------------
    pose!(
        "walk_contact_left",
        UPRIGHT,
        [
            J(LeftHip, [-25.0, 0.0, 0.0]),
            J(LeftKnee, [5.0, 0.0, 0.0]),
            J(LeftAnkle, [-5.0, 0.0, 0.0]),
            J(RightHip, [15.0, 0.0, 0.0]),
            J(RightKnee, [10.0, 0.0, 0.0]),
            J(RightAnkle, [15.0, 0.0, 0.0]),
            J(RightFoot, [-20.0, 0.0, 0.0]),
            J(RightShoulder, [0.0, -20.0, -85.0]),
            J(RightElbow, [0.0, -25.0, 0.0]),
            J(LeftShoulder, [0.0, 18.0, -85.0]),
            J(LeftElbow, [0.0, -12.0, 0.0]),
            J(Spine3, [0.0, 5.0, 0.0]),
        ]
    ),
    pose!(
        "walk_midstance_left",
        UPRIGHT,
        [
            J(LeftHip, [-2.0, 0.0, 0.0]),
            J(LeftKnee, [5.0, 0.0, 0.0]),
            J(RightHip, [-20.0, 0.0, 0.0]),
            J(RightKnee, [45.0, 0.0, 0.0]),
            J(RightAnkle, [-10.0, 0.0, 0.0]),
            B(Shoulder, [0.0, -3.0, -85.0]),
            B(Elbow, [0.0, -15.0, 0.0]),
        ]
    ),
    pose!(
        "walk_contact_right",
        UPRIGHT,
        [
            J(RightHip, [-25.0, 0.0, 0.0]),
            J(RightKnee, [5.0, 0.0, 0.0]),
            J(RightAnkle, [-5.0, 0.0, 0.0]),
            J(LeftHip, [15.0, 0.0, 0.0]),
            J(LeftKnee, [10.0, 0.0, 0.0]),
            J(LeftAnkle, [15.0, 0.0, 0.0]),
            J(LeftFoot, [-20.0, 0.0, 0.0]),
            J(LeftShoulder, [0.0, -20.0, -85.0]),
            J(LeftElbow, [0.0, -25.0, 0.0]),
            J(RightShoulder, [0.0, 18.0, -85.0]),
            J(RightElbow, [0.0, -12.0, 0.0]),
            J(Spine3, [0.0, -5.0, 0.0]),
        ]
    ),
    pose!(
        "walk_midstance_right",
        UPRIGHT,
        [
            J(RightHip, [-2.0, 0.0, 0.0]),
            J(RightKnee, [5.0, 0.0, 0.0]),
            J(LeftHip, [-20.0, 0.0, 0.0]),
            J(LeftKnee, [45.0, 0.0, 0.0]),
            J(LeftAnkle, [-10.0, 0.0, 0.0]),
            B(Shoulder, [0.0, 3.0, -85.0]),
            B(Elbow, [0.0, -15.0, 0.0]),
        ]
    ),
    // --- running: flight (knee drive) and stance on each leg, elbows at ~90 degrees -----------------
    pose!(
        "run_flight_left",
        [6.0, 0.0, 0.0],
        [
            J(LeftHip, [-55.0, 0.0, 0.0]),
            J(LeftKnee, [80.0, 0.0, 0.0]),
            J(LeftAnkle, [-10.0, 0.0, 0.0]),
            J(RightHip, [20.0, 0.0, 0.0]),
            J(RightKnee, [70.0, 0.0, 0.0]),
            J(RightAnkle, [30.0, 0.0, 0.0]),
            J(RightShoulder, [0.0, -40.0, -80.0]),
            J(RightElbow, [0.0, -95.0, 0.0]),
            J(LeftShoulder, [0.0, 35.0, -80.0]),
            J(LeftElbow, [0.0, -90.0, 0.0]),
            J(Spine1, [8.0, 0.0, 0.0]),
            J(Spine3, [0.0, 8.0, 0.0]),
        ]
    ),
    pose!(
        "run_stance_left",
        [6.0, 0.0, 0.0],
        [
            J(LeftHip, [-10.0, 0.0, 0.0]),
            J(LeftKnee, [35.0, 0.0, 0.0]),
            J(LeftAnkle, [-10.0, 0.0, 0.0]),
            J(RightHip, [-20.0, 0.0, 0.0]),
            J(RightKnee, [100.0, 0.0, 0.0]),
            J(RightAnkle, [20.0, 0.0, 0.0]),
            J(RightShoulder, [0.0, -15.0, -80.0]),
            J(LeftShoulder, [0.0, 15.0, -80.0]),
            B(Elbow, [0.0, -90.0, 0.0]),
            J(Spine1, [8.0, 0.0, 0.0]),
        ]
    ),
    pose!(
        "run_flight_right",
        [6.0, 0.0, 0.0],
        [
            J(RightHip, [-55.0, 0.0, 0.0]),
            J(RightKnee, [80.0, 0.0, 0.0]),
            J(RightAnkle, [-10.0, 0.0, 0.0]),
            J(LeftHip, [20.0, 0.0, 0.0]),
            J(LeftKnee, [70.0, 0.0, 0.0]),
            J(LeftAnkle, [30.0, 0.0, 0.0]),
            J(LeftShoulder, [0.0, -40.0, -80.0]),
            J(LeftElbow, [0.0, -95.0, 0.0]),
            J(RightShoulder, [0.0, 35.0, -80.0]),
            J(RightElbow, [0.0, -90.0, 0.0]),
            J(Spine1, [8.0, 0.0, 0.0]),
            J(Spine3, [0.0, -8.0, 0.0]),
        ]
    ),
    pose!(
        "run_stance_right",
        [6.0, 0.0, 0.0],
        [
            J(RightHip, [-10.0, 0.0, 0.0]),
            J(RightKnee, [35.0, 0.0, 0.0]),
            J(RightAnkle, [-10.0, 0.0, 0.0]),
            J(LeftHip, [-20.0, 0.0, 0.0]),
            J(LeftKnee, [100.0, 0.0, 0.0]),
            J(LeftAnkle, [20.0, 0.0, 0.0]),
            J(LeftShoulder, [0.0, -15.0, -80.0]),
            J(RightShoulder, [0.0, 15.0, -80.0]),
            B(Elbow, [0.0, -90.0, 0.0]),
            J(Spine1, [8.0, 0.0, 0.0]),
        ]
    ),
    // --- sitting -------------------------------------------------------------------------------------
    pose!(
        "sit_chair",
        UPRIGHT,
        [
            B(Hip, [-90.0, 5.0, 3.0]),
            B(Knee, [90.0, 0.0, 0.0]),
            J(Spine1, [5.0, 0.0, 0.0]),
            B(Shoulder, [0.0, -30.0, -80.0]),
            B(Elbow, [0.0, -60.0, 0.0]),
        ]
    ),
    pose!(
        "sit_chair_lean_back",
        [-12.0, 0.0, 0.0],
        [
            B(Hip, [-80.0, 8.0, 3.0]),
            B(Knee, [80.0, 0.0, 0.0]),
            B(Ankle, [0.0, 0.0, 0.0]),
            J(NeckJ, [10.0, 0.0, 0.0]),
            B(Shoulder, [0.0, 10.0, -85.0]),
            B(Elbow, [0.0, -50.0, 0.0]),
        ]
    ),
    pose!(
        "sit_chair_reach",
        UPRIGHT,
        [
            B(Hip, [-90.0, 5.0, 3.0]),
            B(Knee, [90.0, 0.0, 0.0]),
            J(Spine1, [15.0, 0.0, 0.0]),
            B(Shoulder, [0.0, -80.0, -10.0]),
            B(Elbow, [0.0, -10.0, 0.0]),
        ]
    ),
    pose!(
        "sit_floor_legs_forward",
        [-10.0, 0.0, 0.0],
        [
            B(Hip, [-80.0, 0.0, 5.0]),
            B(Knee, [5.0, 0.0, 0.0]),
            J(Spine1, [10.0, 0.0, 0.0]),
            B(Shoulder, [0.0, 30.0, -80.0]),
            B(Elbow, [0.0, -5.0, 0.0]),
        ]
    ),
    // --- squatting, kneeling, lunging ---------------------------------------------------------------
    pose!(
        "squat_deep",
        [15.0, 0.0, 0.0],
        [
            B(Hip, [-110.0, 20.0, 10.0]),
            B(Knee, [130.0, 0.0, 0.0]),
            B(Ankle, [-35.0, 0.0, 0.0]),
            J(Spine1, [10.0, 0.0, 0.0]),
            J(NeckJ, [-15.0, 0.0, 0.0]),
            B(Shoulder, [0.0, -75.0, -15.0]),
            B(Elbow, [0.0, -10.0, 0.0]),
        ]
    ),
    pose!(
        "squat_half",
        [20.0, 0.0, 0.0],
        [
            B(Hip, [-85.0, 10.0, 5.0]),
            B(Knee, [90.0, 0.0, 0.0]),
            B(Ankle, [-25.0, 0.0, 0.0]),
            J(NeckJ, [-15.0, 0.0, 0.0]),
            B(Shoulder, [0.0, -80.0, -10.0]),
            B(Elbow, [0.0, -10.0, 0.0]),
        ]
    ),
    pose!(
        "kneel_both",
        UPRIGHT,
        [
            B(Hip, [0.0, 0.0, 3.0]),
            B(Knee, [90.0, 0.0, 0.0]),
            B(Foot, [-30.0, 0.0, 0.0]),
            ARMS_DOWN[0],
            ARMS_DOWN[1],
        ]
    ),
    pose!(
        "kneel_one_knee_left",
        UPRIGHT,
        [
            J(LeftHip, [0.0, 0.0, 3.0]),
            J(LeftKnee, [90.0, 0.0, 0.0]),
            J(LeftFoot, [-35.0, 0.0, 0.0]),
            J(RightHip, [-90.0, 5.0, 5.0]),
            J(RightKnee, [90.0, 0.0, 0.0]),
            J(RightShoulder, [0.0, -40.0, -80.0]),
            J(RightElbow, [0.0, -60.0, 0.0]),
            J(LeftShoulder, [0.0, -5.0, -78.0]),
            J(LeftElbow, [0.0, -12.0, 0.0]),
        ]
    ),
    pose!(
        "kneel_one_knee_right",
        UPRIGHT,
        [
            J(RightHip, [0.0, 0.0, 3.0]),
            J(RightKnee, [90.0, 0.0, 0.0]),
            J(RightFoot, [-35.0, 0.0, 0.0]),
            J(LeftHip, [-90.0, 5.0, 5.0]),
            J(LeftKnee, [90.0, 0.0, 0.0]),
            J(LeftShoulder, [0.0, -40.0, -80.0]),
            J(LeftElbow, [0.0, -60.0, 0.0]),
            J(RightShoulder, [0.0, -5.0, -78.0]),
            J(RightElbow, [0.0, -12.0, 0.0]),
        ]
    ),
    pose!(
        "lunge_forward_left",
        UPRIGHT,
        [
            J(LeftHip, [-80.0, 0.0, 5.0]),
            J(LeftKnee, [90.0, 0.0, 0.0]),
            J(LeftAnkle, [-10.0, 0.0, 0.0]),
            J(RightHip, [25.0, 0.0, 3.0]),
            J(RightKnee, [60.0, 0.0, 0.0]),
            J(RightAnkle, [30.0, 0.0, 0.0]),
            J(RightFoot, [-40.0, 0.0, 0.0]),
            ARMS_DOWN[0],
            ARMS_DOWN[1],
        ]
    ),
    // --- bending forward ---------------------------------------------------------------------------
    pose!(
        "bend_forward",
        [60.0, 0.0, 0.0],
        [
            B(Hip, [-60.0, 0.0, 0.0]),
            J(Spine1, [10.0, 0.0, 0.0]),
            J(Spine2, [10.0, 0.0, 0.0]),
            J(Spine3, [10.0, 0.0, 0.0]),
            J(NeckJ, [-20.0, 0.0, 0.0]),
            B(Shoulder, [0.0, -80.0, -10.0]),
            B(Elbow, [0.0, -10.0, 0.0]),
        ]
    ),
    pose!(
        "bend_forward_hands_on_knees",
        [45.0, 0.0, 0.0],
        [
            B(Hip, [-55.0, 0.0, 3.0]),
            B(Knee, [20.0, 0.0, 0.0]),
            B(Ankle, [-10.0, 0.0, 0.0]),
            J(NeckJ, [-25.0, 0.0, 0.0]),
            B(Shoulder, [0.0, -45.0, -80.0]),
            B(Elbow, [0.0, -10.0, 0.0]),
        ]
    ),
    // --- lying ----------------------------------------------------------------------------------
    pose!(
        "lie_back",
        [-90.0, 0.0, 0.0],
        [
            B(Shoulder, [0.0, 0.0, -70.0]),
            B(Knee, [5.0, 0.0, 0.0]),
            B(Ankle, [20.0, 0.0, 0.0]),
        ]
    ),
    pose!(
        "lie_back_arms_up",
        [-90.0, 0.0, 0.0],
        [
            B(Shoulder, [0.0, 0.0, 80.0]),
            B(Elbow, [0.0, -20.0, 0.0]),
            J(LeftKnee, [40.0, 0.0, 0.0]),
            J(LeftHip, [-30.0, 0.0, 0.0]),
            B(Ankle, [20.0, 0.0, 0.0]),
        ]
    ),
    pose!(
        "lie_side_left",
        [0.0, 0.0, -90.0],
        [
            B(Hip, [-40.0, 0.0, 0.0]),
            B(Knee, [60.0, 0.0, 0.0]),
            B(Shoulder, [0.0, -70.0, -30.0]),
            B(Elbow, [0.0, -40.0, 0.0]),
            J(NeckJ, [0.0, 0.0, 15.0]),
        ]
    ),
    pose!(
        "lie_side_right",
        [0.0, 0.0, 90.0],
        [
            B(Hip, [-40.0, 0.0, 0.0]),
            B(Knee, [60.0, 0.0, 0.0]),
            B(Shoulder, [0.0, -70.0, -30.0]),
            B(Elbow, [0.0, -40.0, 0.0]),
            J(NeckJ, [0.0, 0.0, -15.0]),
        ]
    ),
    pose!(
        "lie_front",
        [90.0, 0.0, 0.0],
        [
            B(Shoulder, [0.0, 0.0, -80.0]),
            J(NeckJ, [-10.0, 55.0, 0.0]),
            B(Ankle, [40.0, 0.0, 0.0]),
        ]
    ),
    // --- jumping, kicking ------------------------------------------------------------------------
    pose!(
        "jump_tuck",
        [5.0, 0.0, 0.0],
        [
            B(Hip, [-90.0, 5.0, 5.0]),
            B(Knee, [110.0, 0.0, 0.0]),
            B(Ankle, [20.0, 0.0, 0.0]),
            B(Shoulder, [0.0, -60.0, -20.0]),
            B(Elbow, [0.0, -20.0, 0.0]),
        ]
    ),
    pose!(
        "jump_star",
        UPRIGHT,
        [
            B(Shoulder, [0.0, 0.0, 45.0]),
            B(Hip, [0.0, 0.0, 30.0]),
            B(Ankle, [20.0, 0.0, 0.0]),
        ]
    ),
    pose!(
        "jump_takeoff",
        UPRIGHT,
        [
            B(Shoulder, [0.0, -30.0, 85.0]),
            B(Hip, [5.0, 0.0, 0.0]),
            B(Ankle, [40.0, 0.0, 0.0]),
            B(Foot, [-20.0, 0.0, 0.0]),
            J(NeckJ, [-15.0, 0.0, 0.0]),
        ]
    ),
    pose!(
        "kick_front_right",
        [-10.0, 0.0, 0.0],
        [
            J(RightHip, [-80.0, 0.0, 0.0]),
            J(RightKnee, [10.0, 0.0, 0.0]),
            J(RightAnkle, [30.0, 0.0, 0.0]),
            J(LeftHip, [10.0, 0.0, 0.0]),
            J(LeftKnee, [10.0, 0.0, 0.0]),
            B(Shoulder, [0.0, -20.0, -40.0]),
            B(Elbow, [0.0, -30.0, 0.0]),
        ]
    ),
];

#[cfg(test)]
mod tests {
    use super::*;
    use crate::collision::{ADULT_HEIGHT_M, self_intersections};
    use crate::joints::NOMINAL_REST_JOINTS;
    use crate::limits::tests::rotation_within_limits;
    use crate::rotation::from_axis_angle;
    use crate::test_support::posed_joints;

    #[test]
    fn library_has_at_least_forty_distinct_named_poses() {
        let names: std::collections::BTreeSet<_> = LIBRARY.iter().map(|p| p.name).collect();
        assert_eq!(names.len(), LIBRARY.len(), "duplicate names");
        assert!(LIBRARY.len() >= 40, "{} poses", LIBRARY.len());
        // Distinct as poses, not only as names: every pair differs by more than 5 degrees somewhere.
        for (i, a) in LIBRARY.iter().enumerate() {
            for b in &LIBRARY[i + 1..] {
                let (ea, eb) = (a.euler(), b.euler());
                let differs = (0..NUM_BODY_POSE_JOINTS)
                    .flat_map(|j| (0..3).map(move |k| (j, k)))
                    .any(|(j, k)| (ea.body_deg[j][k] - eb.body_deg[j][k]).abs() > 5.0)
                    || (0..3).any(|k| (ea.global_deg[k] - eb.global_deg[k]).abs() > 5.0);
                assert!(differs, "{} and {} are the same pose", a.name, b.name);
            }
        }
        assert!(library_pose("selfie_right").is_some() && library_pose("nope").is_none());
    }

    #[test]
    fn every_library_pose_is_inside_the_joint_limits() {
        for pose in LIBRARY {
            let smpl = pose.euler().to_smpl();
            for (slot, rotation) in smpl.body_pose.iter().enumerate() {
                let joint = body_joint(slot);
                assert!(
                    rotation_within_limits(joint, &from_axis_angle(*rotation), 1e-6),
                    "{}: {} outside its limits",
                    pose.name,
                    joint.name()
                );
            }
        }
    }

    #[test]
    fn named_rows_reach_the_intended_joints() {
        // T-pose is the SMPL zero pose; the right arm of "wave_right" is raised, the left one is down.
        let zero = library_pose("t_pose").unwrap().euler().to_smpl();
        assert!(zero.body_pose.iter().flatten().all(|v| *v == 0.0));
        let wave = library_pose("wave_right").unwrap().euler().to_smpl();
        let joints = posed_joints(&NOMINAL_REST_JOINTS, &wave);
        let (right_wrist, right_shoulder) = (joints[21], joints[17]);
        let (left_wrist, left_shoulder) = (joints[20], joints[16]);
        assert!(right_wrist[1] > right_shoulder[1] + 0.15, "{right_wrist:?}");
        assert!(left_wrist[1] < left_shoulder[1] - 0.4, "{left_wrist:?}");
        // Both arms of "reach_forward_both" point at the camera side (+Z).
        let reach = library_pose("reach_forward_both")
            .unwrap()
            .euler()
            .to_smpl();
        let joints = posed_joints(&NOMINAL_REST_JOINTS, &reach);
        assert!(
            joints[20][2] > 0.45 && joints[21][2] > 0.45,
            "{:?} {:?}",
            joints[20],
            joints[21]
        );
        // "lie_back" faces up: the pelvis-to-head axis is horizontal.
        let lying = library_pose("lie_back").unwrap().euler().to_smpl();
        let joints = posed_joints(&NOMINAL_REST_JOINTS, &lying);
        assert!(
            joints[15][1].abs() < 0.1 && joints[15][2] < -0.6,
            "{:?}",
            joints[15]
        );
    }

    #[test]
    fn no_library_pose_intersects_itself() {
        let mut bad = Vec::new();
        for pose in LIBRARY {
            let joints = posed_joints(&NOMINAL_REST_JOINTS, &pose.euler().to_smpl());
            let hits = self_intersections(&joints, ADULT_HEIGHT_M, 0.02);
            if !hits.is_empty() {
                bad.push(format!("{}: {hits:?}", pose.name));
            }
        }
        assert!(bad.is_empty(), "{}", bad.join("\n"));
    }
}
