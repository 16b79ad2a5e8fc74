//! A cheap self-intersection test on the 24 posed SMPL joints: limbs, torso and head as capsules.
//!
//! Meant to reject poses that badly intersect themselves (a forearm through the chest, a shin through
//! the other thigh) before anything is rendered. It is deliberately coarse: capsules around joint
//! segments with adult radii scaled by body height, and a penetration tolerance that lets skin-deep
//! contacts (hands on hips, crossed arms, legs together) pass. Capsules that share a joint never count,
//! nor do the pairs in [`NORMAL_CONTACTS`], which touch or overlap in ordinary poses.

use serde::{Deserialize, Serialize};

use crate::joints::{NUM_JOINTS, SmplJoint};
use glam::DVec3;

/// The body height the default radii are sized for, metres.
pub const ADULT_HEIGHT_M: f64 = 1.70;

/// The body parts modelled as capsules.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Capsule {
    Pelvis,
    Abdomen,
    Chest,
    Shoulders,
    Head,
    LeftUpperArm,
    RightUpperArm,
    LeftForearm,
    RightForearm,
    LeftHand,
    RightHand,
    LeftThigh,
    RightThigh,
    LeftShin,
    RightShin,
    LeftFoot,
    RightFoot,
}

/// How a capsule's axis is built from the joints: from joint `a` to `b`, then extended past `b` by
/// `extend` times the segment (heads and hands reach beyond their last joint).
struct CapsuleDef {
    capsule: Capsule,
    a: SmplJoint,
    b: SmplJoint,
    extend: f64,
    /// Radius in metres for a [`ADULT_HEIGHT_M`] adult.
    radius: f64,
}

const fn def(capsule: Capsule, a: SmplJoint, b: SmplJoint, extend: f64, radius: f64) -> CapsuleDef {
    CapsuleDef {
        capsule,
        a,
        b,
        extend,
        radius,
    }
}

use SmplJoint as S;
const CAPSULES: [CapsuleDef; 17] = [
    def(Capsule::Pelvis, S::LeftHip, S::RightHip, 0.0, 0.09),
    def(Capsule::Abdomen, S::Pelvis, S::Spine2, 0.0, 0.11),
    def(Capsule::Chest, S::Spine2, S::Neck, 0.0, 0.12),
    def(Capsule::Shoulders, S::LeftCollar, S::RightCollar, 0.0, 0.06),
    // From the skull base upwards: the segment neck -> head, continued by 0.8 of its length.
    def(Capsule::Head, S::Head, S::Head, 0.8, 0.09),
    def(
        Capsule::LeftUpperArm,
        S::LeftShoulder,
        S::LeftElbow,
        0.0,
        0.045,
    ),
    def(
        Capsule::RightUpperArm,
        S::RightShoulder,
        S::RightElbow,
        0.0,
        0.045,
    ),
    def(Capsule::LeftForearm, S::LeftElbow, S::LeftWrist, 0.0, 0.038),
    def(
        Capsule::RightForearm,
        S::RightElbow,
        S::RightWrist,
        0.0,
        0.038,
    ),
    // SMPL's hand joint sits at the knuckles; the fingers reach about as far again.
    def(Capsule::LeftHand, S::LeftWrist, S::LeftHand, 1.0, 0.03),
    def(Capsule::RightHand, S::RightWrist, S::RightHand, 1.0, 0.03),
    def(Capsule::LeftThigh, S::LeftHip, S::LeftKnee, 0.0, 0.075),
    def(Capsule::RightThigh, S::RightHip, S::RightKnee, 0.0, 0.075),
    def(Capsule::LeftShin, S::LeftKnee, S::LeftAnkle, 0.0, 0.05),
    def(Capsule::RightShin, S::RightKnee, S::RightAnkle, 0.0, 0.05),
    def(Capsule::LeftFoot, S::LeftAnkle, S::LeftFoot, 0.0, 0.04),
    def(Capsule::RightFoot, S::RightAnkle, S::RightFoot, 0.0, 0.04),
];

/// Non-adjacent pairs that overlap in ordinary poses: the upper arms sit against the chest and
/// shoulder girdle, the thighs against the abdomen and each other, and the torso capsules overlap each
/// other by construction.
pub const NORMAL_CONTACTS: [(Capsule, Capsule); 10] = [
    (Capsule::LeftUpperArm, Capsule::Chest),
    (Capsule::RightUpperArm, Capsule::Chest),
    (Capsule::LeftUpperArm, Capsule::Shoulders),
    (Capsule::RightUpperArm, Capsule::Shoulders),
    (Capsule::LeftThigh, Capsule::Abdomen),
    (Capsule::RightThigh, Capsule::Abdomen),
    (Capsule::LeftThigh, Capsule::RightThigh),
    (Capsule::Pelvis, Capsule::Abdomen),
    (Capsule::Shoulders, Capsule::Chest),
    (Capsule::Shoulders, Capsule::Head),
];

impl CapsuleDef {
    /// The joints a capsule is attached to; capsules sharing one are adjacent. The head capsule
    /// hangs on the neck as well, since its axis is built from the neck.
    fn attached(&self) -> [SmplJoint; 2] {
        match self.capsule {
            Capsule::Head => [S::Neck, S::Head],
            _ => [self.a, self.b],
        }
    }

    fn axis(&self, joints: &[[f64; 3]; NUM_JOINTS]) -> ([f64; 3], [f64; 3]) {
        let (a, b) = (joints[self.a.index()], joints[self.b.index()]);
        let base = match self.capsule {
            Capsule::Head => joints[S::Neck.index()],
            _ => a,
        };
        let end = [0, 1, 2].map(|i| b[i] + self.extend * (b[i] - base[i]));
        (a, end)
    }
}

/// Two capsules that overlap by more than the tolerance.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Interpenetration {
    pub a: Capsule,
    pub b: Capsule,
    /// Sum of radii minus the distance between the axes, metres.
    pub depth_m: f64,
}

/// Settings for rejecting self-intersecting poses (part of [`crate::PoseSampling`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CollisionCheck {
    /// Whether the generator rejects poses that intersect themselves.
    pub enabled: bool,
    /// Overlap of two capsules, in metres, tolerated as skin contact.
    pub tolerance_m: f64,
}

impl Default for CollisionCheck {
    fn default() -> Self {
        Self {
            enabled: true,
            tolerance_m: 0.02,
        }
    }
}

/// Every pair of non-adjacent capsules (outside [`NORMAL_CONTACTS`]) that overlaps by more than
/// `tolerance_m`, in a fixed order. Radii are the adult defaults scaled by `body_height_m` /
/// [`ADULT_HEIGHT_M`]; pass [`ADULT_HEIGHT_M`] when the height is unknown.
pub fn self_intersections(
    joints: &[[f64; 3]; NUM_JOINTS],
    body_height_m: f64,
    tolerance_m: f64,
) -> Vec<Interpenetration> {
    let scale = body_height_m / ADULT_HEIGHT_M;
    let axes: Vec<_> = CAPSULES.iter().map(|c| c.axis(joints)).collect();
    let mut found = Vec::new();
    for i in 0..CAPSULES.len() {
        for j in i + 1..CAPSULES.len() {
            let (ci, cj) = (&CAPSULES[i], &CAPSULES[j]);
            let adjacent = ci.attached().iter().any(|a| cj.attached().contains(a));
            let normal = NORMAL_CONTACTS.iter().any(|&(p, q)| {
                (p, q) == (ci.capsule, cj.capsule) || (q, p) == (ci.capsule, cj.capsule)
            });
            if adjacent || normal {
                continue;
            }
            let distance = segment_distance(axes[i], axes[j]);
            let depth = (ci.radius + cj.radius) * scale - distance;
            if depth > tolerance_m {
                found.push(Interpenetration {
                    a: ci.capsule,
                    b: cj.capsule,
                    depth_m: depth,
                });
            }
        }
    }
    found
}

/// True when [`self_intersections`] finds anything.
pub fn intersects_itself(
    joints: &[[f64; 3]; NUM_JOINTS],
    body_height_m: f64,
    tolerance_m: f64,
) -> bool {
    !self_intersections(joints, body_height_m, tolerance_m).is_empty()
}

/// Shortest distance between segments `p0-p1` and `q0-q1` (clamped closest points; handles
/// degenerate and parallel segments).
fn segment_distance((p0, p1): ([f64; 3], [f64; 3]), (q0, q1): ([f64; 3], [f64; 3])) -> f64 {
    let [p0, p1, q0, q1] = [p0, p1, q0, q1].map(DVec3::from);
    let d1 = p1 - p0;
    let d2 = q1 - q0;
    let r = p0 - q0;
    let (a, e, f) = (d1.dot(d1), d2.dot(d2), d2.dot(r));
    const EPS: f64 = 1e-12;
    let (s, t) = if a <= EPS && e <= EPS {
        (0.0, 0.0)
    } else if a <= EPS {
        (0.0, (f / e).clamp(0.0, 1.0))
    } else {
        let c = d1.dot(r);
        if e <= EPS {
            ((-c / a).clamp(0.0, 1.0), 0.0)
        } else {
            let b = d1.dot(d2);
            let denom = a * e - b * b;
            let mut s = if denom > EPS {
                ((b * f - c * e) / denom).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let mut t = (b * s + f) / e;
            if t < 0.0 {
                t = 0.0;
                s = (-c / a).clamp(0.0, 1.0);
            } else if t > 1.0 {
                t = 1.0;
                s = ((b - c) / a).clamp(0.0, 1.0);
            }
            (s, t)
        }
    };
    let cp = p0 + d1 * s;
    let cq = q0 + d2 * t;
    (cp - cq).length()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::joints::NOMINAL_REST_JOINTS;
    use crate::library::library_pose;
    use crate::test_support::posed_joints;

    #[test]
    fn t_pose_and_a_walking_pose_are_clean() {
        assert!(self_intersections(&NOMINAL_REST_JOINTS, ADULT_HEIGHT_M, 0.02).is_empty());
        let walk = library_pose("walk_contact_left").unwrap().euler().to_smpl();
        let joints = posed_joints(&NOMINAL_REST_JOINTS, &walk);
        assert!(!intersects_itself(&joints, ADULT_HEIGHT_M, 0.02));
    }

    #[test]
    fn a_forearm_through_the_torso_is_flagged() {
        // Built by hand: the left elbow in front of the chest, the wrist behind the back, the forearm
        // through (0, 0.381, -0.0285), the midpoint of the chest axis spine2 -> neck.
        let mut joints = NOMINAL_REST_JOINTS;
        joints[18] = [0.05, 0.381, 0.2415];
        joints[20] = [-0.05, 0.381, -0.2985];
        joints[22] = [-0.07, 0.381, -0.38];
        let hits = self_intersections(&joints, ADULT_HEIGHT_M, 0.02);
        let chest = hits
            .iter()
            .find(|h| (h.a, h.b) == (Capsule::Chest, Capsule::LeftForearm))
            .unwrap_or_else(|| panic!("no chest/forearm hit in {hits:?}"));
        // The forearm axis crosses the chest axis: depth = sum of radii.
        assert!((chest.depth_m - (0.12 + 0.038)).abs() < 1e-9, "{chest:?}");
        assert!(intersects_itself(&joints, ADULT_HEIGHT_M, 0.02));
    }

    #[test]
    fn adjacent_and_normal_contacts_do_not_count_and_height_scales_radii() {
        // Upper arm hanging against the chest is a normal contact.
        let mut joints = NOMINAL_REST_JOINTS;
        joints[18] = [0.17, 0.20, -0.045];
        joints[20] = [0.30, 0.00, -0.045];
        joints[22] = [0.33, -0.07, -0.045];
        assert!(self_intersections(&joints, ADULT_HEIGHT_M, 0.02).is_empty());
        // Two feet 0.07 m apart (axes): radii 0.04 + 0.04 overlap by 0.01, under the tolerance for an
        // adult, over it for a body twice as tall.
        let mut joints = NOMINAL_REST_JOINTS;
        joints[7] = [0.035, -0.844, -0.053];
        joints[10] = [0.035, -0.903, 0.077];
        joints[8] = [-0.035, -0.844, -0.053];
        joints[11] = [-0.035, -0.903, 0.077];
        let hits = self_intersections(&joints, ADULT_HEIGHT_M, 0.02);
        assert!(
            hits.iter()
                .all(|h| (h.a, h.b) != (Capsule::LeftFoot, Capsule::RightFoot))
        );
        let tall = self_intersections(&joints, 2.0 * ADULT_HEIGHT_M, 0.02);
        let feet = tall
            .iter()
            .find(|h| (h.a, h.b) == (Capsule::LeftFoot, Capsule::RightFoot))
            .unwrap_or_else(|| panic!("{tall:?}"));
        assert!((feet.depth_m - (0.16 - 0.07)).abs() < 1e-9, "{feet:?}");
    }

    #[test]
    fn segment_distance_matches_closed_forms() {
        let d = |p: [[f64; 3]; 2], q: [[f64; 3]; 2]| segment_distance((p[0], p[1]), (q[0], q[1]));
        // Skew perpendicular lines one unit apart.
        assert!(
            (d(
                [[0., 0., 0.], [1., 0., 0.]],
                [[0.5, -1., 1.], [0.5, 1., 1.]]
            ) - 1.0)
                .abs()
                < 1e-12
        );
        // Parallel, overlapping.
        assert!(
            (d([[0., 0., 0.], [2., 0., 0.]], [[1., 3., 0.], [3., 3., 0.]]) - 3.0).abs() < 1e-12
        );
        // Endpoint to endpoint.
        let e = d([[0., 0., 0.], [1., 0., 0.]], [[2., 1., 0.], [3., 1., 0.]]);
        assert!((e - 2f64.sqrt()).abs() < 1e-12);
        // Degenerate segment (a point) against a segment.
        assert!(
            (d([[0., 1., 0.], [0., 1., 0.]], [[-1., 0., 0.], [1., 0., 0.]]) - 1.0).abs() < 1e-12
        );
    }
}
