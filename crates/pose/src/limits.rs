//! Anatomical joint limits as boxes in the crate's "anatomical Euler" angles.
//!
//! Anatomical Euler angles are `[x, y, z]` degrees in the joint's parent frame, composed as
//! `R = Rz(z) · Ry(y) · Rx(x)` (see [`crate::rotation::from_euler_deg`]). For the body's right-side
//! joints the table values are written *mirrored*: the same numbers mean the same anatomical motion
//! on both sides (e.g. shoulder `z = -90` is "arm down" for either arm). Mirroring through the
//! sagittal plane (x -> -x) keeps an X rotation and negates Y and Z rotations, so a right joint's
//! SMPL rotation is `from_euler_deg([x, -y, -z])`. docs/POSES.md gives the reason for every range.

use crate::joints::{NUM_BODY_POSE_JOINTS, SmplJoint};
use crate::rotation::{Mat3, from_euler_deg};

/// Closed ranges `[min, max]` in degrees for the three anatomical Euler angles of one joint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLimits {
    pub x: [f64; 2],
    pub y: [f64; 2],
    pub z: [f64; 2],
}

impl JointLimits {
    const fn new(x: [f64; 2], y: [f64; 2], z: [f64; 2]) -> Self {
        Self { x, y, z }
    }

    fn ranges(&self) -> [[f64; 2]; 3] {
        [self.x, self.y, self.z]
    }

    pub fn contains(&self, euler_deg: [f64; 3]) -> bool {
        self.ranges()
            .iter()
            .zip(euler_deg)
            .all(|([lo, hi], v)| (*lo..=*hi).contains(&v))
    }

    /// The box grown just enough to hold `euler_deg`.
    pub fn widened_to(&self, euler_deg: [f64; 3]) -> JointLimits {
        let [x, y, z] = [0, 1, 2].map(|i| {
            let [lo, hi] = self.ranges()[i];
            [lo.min(euler_deg[i]), hi.max(euler_deg[i])]
        });
        JointLimits { x, y, z }
    }

    /// Each angle moved to the nearest value inside its range.
    pub fn clamp(&self, euler_deg: [f64; 3]) -> [f64; 3] {
        let r = self.ranges();
        [0, 1, 2].map(|i| euler_deg[i].clamp(r[i][0], r[i][1]))
    }
}

const HIP: JointLimits = JointLimits::new([-130.0, 30.0], [-45.0, 45.0], [-30.0, 75.0]);
const KNEE: JointLimits = JointLimits::new([0.0, 150.0], [-20.0, 20.0], [-5.0, 5.0]);
const ANKLE: JointLimits = JointLimits::new([-40.0, 50.0], [-30.0, 30.0], [-25.0, 25.0]);
const FOOT: JointLimits = JointLimits::new([-45.0, 20.0], [-10.0, 10.0], [-10.0, 10.0]);
const SPINE1: JointLimits = JointLimits::new([-25.0, 40.0], [-20.0, 20.0], [-20.0, 20.0]);
const SPINE2: JointLimits = JointLimits::new([-20.0, 35.0], [-20.0, 20.0], [-20.0, 20.0]);
const SPINE3: JointLimits = JointLimits::new([-15.0, 30.0], [-25.0, 25.0], [-15.0, 15.0]);
const NECK: JointLimits = JointLimits::new([-40.0, 45.0], [-60.0, 60.0], [-35.0, 35.0]);
const HEAD: JointLimits = JointLimits::new([-30.0, 30.0], [-30.0, 30.0], [-20.0, 20.0]);
const COLLAR: JointLimits = JointLimits::new([-15.0, 15.0], [-25.0, 15.0], [-15.0, 30.0]);
const SHOULDER: JointLimits = JointLimits::new([-100.0, 90.0], [-110.0, 60.0], [-95.0, 100.0]);
const ELBOW: JointLimits = JointLimits::new([-80.0, 80.0], [-150.0, 5.0], [-10.0, 10.0]);
const WRIST: JointLimits = JointLimits::new([-40.0, 40.0], [-30.0, 30.0], [-70.0, 70.0]);
const HAND: JointLimits = JointLimits::new([-15.0, 15.0], [-15.0, 15.0], [-45.0, 15.0]);

/// Limits of the 23 body joints in `body_pose` order (SMPL joints 1..=23).
pub const BODY_LIMITS: [JointLimits; NUM_BODY_POSE_JOINTS] = [
    HIP, HIP, SPINE1, KNEE, KNEE, SPINE2, ANKLE, ANKLE, SPINE3, FOOT, FOOT, NECK, COLLAR, COLLAR,
    HEAD, SHOULDER, SHOULDER, ELBOW, ELBOW, WRIST, WRIST, HAND, HAND,
];

/// The limits of a body joint, in anatomical (right-side mirrored) angles. The pelvis has none: its
/// rotation is the global orientation, which any pose (lying, leaning) may take.
pub fn joint_limits(joint: SmplJoint) -> Option<JointLimits> {
    joint.index().checked_sub(1).map(|slot| BODY_LIMITS[slot])
}

/// The body joint for `body_pose` slot `slot` (0..23 -> SMPL joints 1..=23).
pub fn body_joint(slot: usize) -> SmplJoint {
    SmplJoint::ALL[slot + 1]
}

/// A joint's local rotation from its anatomical Euler angles (undoing the right-side mirroring).
pub fn anatomical_rotation(joint: SmplJoint, euler_deg: [f64; 3]) -> Mat3 {
    let [x, y, z] = euler_deg;
    if joint.is_right() {
        from_euler_deg([x, -y, -z])
    } else {
        from_euler_deg([x, y, z])
    }
}

/// The two Euler solutions `[x, y, z]` (degrees) of `R = Rz Ry Rx`: `R[2][0] = -sin y`,
/// `R[2][1] / R[2][2] = tan x`, `R[1][0] / R[0][0] = tan z`. Either recomposes `m`.
pub(crate) fn euler_solutions(m: &Mat3) -> [[f64; 3]; 2] {
    let y = (-m[2][0]).clamp(-1.0, 1.0).asin();
    let x = m[2][1].atan2(m[2][2]);
    let z = m[1][0].atan2(m[0][0]);
    let wrap = |a: f64| (a + 3.0 * 180.0).rem_euclid(360.0) - 180.0;
    let first = [x, y, z].map(f64::to_degrees);
    let second = [
        wrap(first[0] + 180.0),
        wrap(180.0 - first[1]),
        wrap(first[2] + 180.0),
    ];
    [first, second]
}

/// A body joint's local rotation as anatomical Euler angles (right-side mirrored), the inverse of
/// [`anatomical_rotation`]: of the two solutions, the one that lies least far outside the joint's
/// box (the first when both are inside), so that a captured pose reads as the limits do.
pub(crate) fn anatomical_euler(joint: SmplJoint, m: &Mat3) -> [f64; 3] {
    let solutions = euler_solutions(m).map(|[x, y, z]| {
        if joint.is_right() {
            [x, -y, -z]
        } else {
            [x, y, z]
        }
    });
    let Some(limits) = joint_limits(joint) else {
        return solutions[0];
    };
    let outside = |e: &[f64; 3]| -> f64 {
        limits
            .ranges()
            .iter()
            .zip(e)
            .map(|([lo, hi], v)| (lo - v).max(v - hi).max(0.0))
            .sum()
    };
    if outside(&solutions[1]) < outside(&solutions[0]) {
        solutions[1]
    } else {
        solutions[0]
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::rotation::from_axis_angle;
    use crate::rotation::{apply, mul, rot_x, rot_y, rot_z};

    /// True when a local rotation matrix has an anatomical Euler decomposition inside the joint's box.
    pub(crate) fn rotation_within_limits(joint: SmplJoint, m: &Mat3, tol_deg: f64) -> bool {
        let Some(limits) = joint_limits(joint) else {
            return true;
        };
        euler_solutions(m).iter().any(|e| {
            let e = if joint.is_right() {
                [e[0], -e[1], -e[2]]
            } else {
                *e
            };
            let widened = JointLimits::new(
                [limits.x[0] - tol_deg, limits.x[1] + tol_deg],
                [limits.y[0] - tol_deg, limits.y[1] + tol_deg],
                [limits.z[0] - tol_deg, limits.z[1] + tol_deg],
            );
            widened.contains(e)
        })
    }

    #[test]
    fn euler_solutions_recover_both_branches() {
        let e = [20.0, -35.0, 70.0];
        let m = from_euler_deg(e);
        let [a, b] = euler_solutions(&m);
        assert!((0..3).all(|i| (a[i] - e[i]).abs() < 1e-9), "{a:?}");
        let mb = mul(
            &rot_z(b[2].to_radians()),
            &mul(&rot_y(b[1].to_radians()), &rot_x(b[0].to_radians())),
        );
        crate::rotation::tests::assert_mat_close(&mb, &m, 1e-12);
    }

    #[test]
    fn anatomical_euler_inverts_anatomical_rotation_inside_the_limits() {
        // Corners and the centre of every joint's box (pulled in 1 degree, off the y = ±90
        // singularity), on both sides: the decomposition returns the angles that made the rotation.
        for slot in 0..NUM_BODY_POSE_JOINTS {
            let joint = body_joint(slot);
            let r = BODY_LIMITS[slot].ranges();
            for corner in 0..9 {
                let e: [f64; 3] = std::array::from_fn(|i| {
                    let [lo, hi] = r[i];
                    let (lo, hi) = ((lo + 1.0).max(-89.0), (hi - 1.0).min(89.0));
                    match corner {
                        8 => 0.5 * (lo + hi),
                        c if c >> i & 1 == 1 => hi,
                        _ => lo,
                    }
                });
                let back = anatomical_euler(joint, &anatomical_rotation(joint, e));
                assert!(
                    (0..3).all(|i| (back[i] - e[i]).abs() < 1e-9),
                    "{}: {e:?} came back as {back:?}",
                    joint.name()
                );
            }
        }
        // A rotation outside the box still recomposes exactly.
        let m = from_axis_angle([0.3, -2.0, 1.1]);
        let back = anatomical_rotation(
            SmplJoint::RightKnee,
            anatomical_euler(SmplJoint::RightKnee, &m),
        );
        crate::rotation::tests::assert_mat_close(&back, &m, 1e-12);
    }

    #[test]
    fn knee_and_elbow_bend_one_way_in_the_expected_direction() {
        // A positive knee angle swings the shin (rest direction -Y) backwards, to -Z.
        let shin = apply(
            &anatomical_rotation(SmplJoint::LeftKnee, [90.0, 0.0, 0.0]),
            [0.0, -1.0, 0.0],
        );
        assert!(shin[2] < -0.99, "{shin:?}");
        assert!(!KNEE.contains([-10.0, 0.0, 0.0]));
        // Elbow flexion (negative y) brings either forearm forward, to +Z, thanks to the mirroring.
        let left = apply(
            &anatomical_rotation(SmplJoint::LeftElbow, [0.0, -90.0, 0.0]),
            [1.0, 0.0, 0.0],
        );
        let right = apply(
            &anatomical_rotation(SmplJoint::RightElbow, [0.0, -90.0, 0.0]),
            [-1.0, 0.0, 0.0],
        );
        assert!(left[2] > 0.99 && right[2] > 0.99, "{left:?} {right:?}");
        assert!(!ELBOW.contains([0.0, 30.0, 0.0]));
        // Shoulder z = -90 lowers either arm to -Y.
        let arm = apply(
            &anatomical_rotation(SmplJoint::RightShoulder, [0.0, 0.0, -90.0]),
            [-1.0, 0.0, 0.0],
        );
        assert!(arm[1] < -0.99, "{arm:?}");
    }

    #[test]
    fn body_limits_follow_smpl_joint_order() {
        for slot in 0..NUM_BODY_POSE_JOINTS {
            let joint = body_joint(slot);
            let kind = joint
                .name()
                .trim_start_matches("left_")
                .trim_start_matches("right_");
            let expected = match kind {
                "hip" => HIP,
                "knee" => KNEE,
                "ankle" => ANKLE,
                "foot" => FOOT,
                "spine1" => SPINE1,
                "spine2" => SPINE2,
                "spine3" => SPINE3,
                "neck" => NECK,
                "head" => HEAD,
                "collar" => COLLAR,
                "shoulder" => SHOULDER,
                "elbow" => ELBOW,
                "wrist" => WRIST,
                "hand" => HAND,
                other => panic!("unexpected joint {other}"),
            };
            assert_eq!(joint_limits(joint), Some(expected), "{}", joint.name());
        }
        assert_eq!(joint_limits(SmplJoint::Pelvis), None);
    }

    #[test]
    fn clamp_moves_only_the_out_of_range_angles() {
        assert_eq!(KNEE.clamp([-12.0, 3.0, 9.0]), [0.0, 3.0, 5.0]);
        assert!(KNEE.contains(KNEE.clamp([400.0, -400.0, 0.0])));
        // Widened to hold a hyperextended knee, the box keeps it and clamps beyond it.
        let captured = KNEE.widened_to([-12.0, 3.0, 9.0]);
        assert_eq!(captured.clamp([-12.0, 3.0, 9.0]), [-12.0, 3.0, 9.0]);
        assert_eq!(captured.clamp([-20.0, 30.0, 12.0]), [-12.0, 20.0, 9.0]);
        assert_eq!(KNEE.widened_to([10.0, 0.0, 0.0]), KNEE);
    }
}
