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

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::bvh::Bvh;
use crate::error::PoseError;
use crate::joints::{NOMINAL_REST_JOINTS, NUM_BODY_POSE_JOINTS, NUM_JOINTS, PARENTS, SmplJoint};
use crate::library::{MotionFrame, SmplPose};
use crate::rotation::{IDENTITY, Mat3, apply, between, mul, normalized, to_axis_angle, transpose};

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
                    let bvh_dir = normalized(apply(&align_t, bvh.joints[bvh_child].offset).into());
                    let smpl_dir = normalized(
                        DVec3::from(NOMINAL_REST_JOINTS[c]) - DVec3::from(NOMINAL_REST_JOINTS[s]),
                    );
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
        let body_pose: [[f64; 3]; NUM_BODY_POSE_JOINTS] = std::array::from_fn(|slot| {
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
    let up = normalized(DVec3::from(head) - DVec3::from(pelvis))?;
    let across = DVec3::from(left_hip) - DVec3::from(right_hip);
    let left = normalized(across - up * across.dot(up))?;
    let forward = left.cross(up);
    Some([
        [left.x, up.x, forward.x],
        [left.y, up.y, forward.y],
        [left.z, up.z, forward.z],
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

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::bvh::parse_bvh;
    use crate::rotation::{from_axis_angle, rot_x, rot_y, rot_z};
    use crate::test_support::posed_joints;
    use std::path::Path;

    /// A test skeleton: (name, parent index, rest position in file coordinates, end-site offset).
    pub(crate) struct TestJoint {
        name: String,
        parent: Option<usize>,
        position: [f64; 3],
        end_site: Option<[f64; 3]>,
    }

    const ROOT_CHANNELS: &str = "Xposition Yposition Zposition Zrotation Xrotation Yrotation";
    const CHANNELS: &str = "Zrotation Xrotation Yrotation";

    /// Writes BVH text; `frames` hold (joint name, [z, x, y] degrees) rotations, all else zero.
    pub(crate) fn write_bvh(joints: &[TestJoint], frames: &[Vec<(&str, [f64; 3])>]) -> String {
        fn block(
            joints: &[TestJoint],
            j: usize,
            depth: usize,
            out: &mut String,
            order: &mut Vec<usize>,
        ) {
            order.push(j);
            let pad = "  ".repeat(depth);
            let joint = &joints[j];
            let base = joint.parent.map_or([0.0; 3], |p| joints[p].position);
            let off = (DVec3::from(joint.position) - DVec3::from(base)).to_array();
            let (keyword, channels) = match joint.parent {
                None => ("ROOT", format!("CHANNELS 6 {ROOT_CHANNELS}")),
                Some(_) => ("JOINT", format!("CHANNELS 3 {CHANNELS}")),
            };
            out.push_str(&format!("{pad}{keyword} {}\n{pad}{{\n", joint.name));
            out.push_str(&format!(
                "{pad}  OFFSET {} {} {}\n{pad}  {channels}\n",
                off[0], off[1], off[2]
            ));
            for (c, child) in joints.iter().enumerate() {
                if child.parent == Some(j) {
                    block(joints, c, depth + 1, out, order);
                }
            }
            if let Some(e) = joint.end_site {
                out.push_str(&format!(
                    "{pad}  End Site\n{pad}  {{\n{pad}    OFFSET {} {} {}\n{pad}  }}\n",
                    e[0], e[1], e[2]
                ));
            }
            out.push_str(&format!("{pad}}}\n"));
        }
        let mut out = String::from("HIERARCHY\n");
        // Frame values follow the file's (depth-first) joint order.
        let mut order = Vec::new();
        block(joints, 0, 0, &mut out, &mut order);
        out.push_str(&format!(
            "MOTION\nFrames: {}\nFrame Time: 0.033333\n",
            frames.len()
        ));
        for frame in frames {
            let mut row = vec![0.0; 3];
            for joint in order.iter().map(|&j| &joints[j]) {
                let angles = frame
                    .iter()
                    .find(|(n, _)| *n == joint.name)
                    .map_or([0.0; 3], |(_, a)| *a);
                row.extend(angles);
            }
            let text: Vec<String> = row.iter().map(|v| v.to_string()).collect();
            out.push_str(&text.join(" "));
            out.push('\n');
        }
        out
    }

    /// Rest positions (file coordinates) of the test skeleton, by FK of the test's own joint list:
    /// `P_j = P_parent + G_parent (rest_j - rest_parent)`, `G_j = G_parent Rz Rx Ry`.
    fn bvh_fk(joints: &[TestJoint], frame: &[(&str, [f64; 3])]) -> Vec<[f64; 3]> {
        let mut global = vec![IDENTITY; joints.len()];
        let mut pos = vec![[0.0; 3]; joints.len()];
        for (j, joint) in joints.iter().enumerate() {
            let [z, x, y] = frame
                .iter()
                .find(|(n, _)| *n == joint.name)
                .map_or([0.0; 3], |(_, a)| *a);
            let local = mul(
                &rot_z(z.to_radians()),
                &mul(&rot_x(x.to_radians()), &rot_y(y.to_radians())),
            );
            match joint.parent {
                Some(p) => {
                    let bone =
                        (DVec3::from(joint.position) - DVec3::from(joints[p].position)).to_array();
                    let bone = apply(&global[p], bone);
                    pos[j] = [0, 1, 2].map(|i| pos[p][i] + bone[i]);
                    global[j] = mul(&global[p], &local);
                }
                None => {
                    pos[j] = joint.position;
                    global[j] = local;
                }
            }
        }
        pos
    }

    /// A CMU-style skeleton on the nominal SMPL rest joints (so its rest pose is SMPL's T-pose),
    /// with CMU's extra joints: LHipJoint/RHipJoint at the pelvis, Neck1 between neck and head,
    /// thumbs on a side branch of the hands.
    pub(crate) fn cmu_skeleton() -> Vec<TestJoint> {
        let n = NOMINAL_REST_JOINTS;
        let mut joints: Vec<TestJoint> = Vec::new();
        let add = |name: &str,
                   parent: Option<&str>,
                   position: [f64; 3],
                   end: Option<[f64; 3]>,
                   all: &mut Vec<TestJoint>| {
            let parent = parent.map(|p| all.iter().position(|j| j.name == p).unwrap());
            all.push(TestJoint {
                name: name.into(),
                parent,
                position,
                end_site: end,
            });
        };
        let j = &mut joints;
        add("Hips", None, n[0], None, j);
        for (side, s, sign) in [("Left", "L", 1.0), ("Right", "R", -1.0)] {
            let i = |left: usize, right: usize| if sign > 0.0 { n[left] } else { n[right] };
            add(&format!("{s}HipJoint"), Some("Hips"), n[0], None, j);
            add(
                &format!("{side}UpLeg"),
                Some(&format!("{s}HipJoint")),
                i(1, 2),
                None,
                j,
            );
            add(
                &format!("{side}Leg"),
                Some(&format!("{side}UpLeg")),
                i(4, 5),
                None,
                j,
            );
            add(
                &format!("{side}Foot"),
                Some(&format!("{side}Leg")),
                i(7, 8),
                None,
                j,
            );
            add(
                &format!("{side}ToeBase"),
                Some(&format!("{side}Foot")),
                i(10, 11),
                Some([0.0, 0.0, 0.05]),
                j,
            );
        }
        add("LowerBack", Some("Hips"), n[3], None, j);
        add("Spine", Some("LowerBack"), n[6], None, j);
        add("Spine1", Some("Spine"), n[9], None, j);
        add("Neck", Some("Spine1"), n[12], None, j);
        let neck1 = [0, 1, 2].map(|k| n[12][k] + 0.4 * (n[15][k] - n[12][k]));
        add("Neck1", Some("Neck"), neck1, None, j);
        add("Head", Some("Neck1"), n[15], Some([0.0, 0.1, 0.0]), j);
        for (side, s, sign) in [("Left", "L", 1.0), ("Right", "R", -1.0)] {
            let i = |left: usize, right: usize| if sign > 0.0 { n[left] } else { n[right] };
            add(
                &format!("{side}Shoulder"),
                Some("Spine1"),
                i(13, 14),
                None,
                j,
            );
            add(
                &format!("{side}Arm"),
                Some(&format!("{side}Shoulder")),
                i(16, 17),
                None,
                j,
            );
            add(
                &format!("{side}ForeArm"),
                Some(&format!("{side}Arm")),
                i(18, 19),
                None,
                j,
            );
            add(
                &format!("{side}Hand"),
                Some(&format!("{side}ForeArm")),
                i(20, 21),
                None,
                j,
            );
            add(
                &format!("{side}FingerBase"),
                Some(&format!("{side}Hand")),
                i(22, 23),
                Some([0.05 * sign, 0.0, 0.0]),
                j,
            );
            let wrist = i(20, 21);
            add(
                &format!("{s}Thumb"),
                Some(&format!("{side}Hand")),
                [wrist[0] + 0.02 * sign, wrist[1], wrist[2] + 0.03],
                Some([0.0, 0.0, 0.03]),
                j,
            );
        }
        joints
    }

    fn retarget_text(
        text: &str,
        name: &str,
        skeleton: BvhSkeleton,
    ) -> Result<RetargetedMotion, PoseError> {
        retarget_bvh(&parse_bvh(text, Path::new(name))?, skeleton, 1)
    }

    /// SMPL bone s -> c directions (posed nominal skeleton) against the BVH segments that carry
    /// them, the latter turned into SMPL coordinates by `to_smpl`.
    fn assert_bones_follow(
        joints: &[TestJoint],
        frame: &[(&str, [f64; 3])],
        pose: &SmplPose,
        map: &[Option<&str>; NUM_JOINTS],
        to_smpl: &Mat3,
    ) {
        let smpl = posed_joints(&NOMINAL_REST_JOINTS, pose);
        let bvh = bvh_fk(joints, frame);
        let index = |name: &str| joints.iter().position(|j| j.name.ends_with(name)).unwrap();
        for s in 0..NUM_JOINTS {
            let (Some(c), Some(_)) = (DIRECTION_CHILD[s], map[s]) else {
                continue;
            };
            let Some(child_name) = map[c] else { continue };
            let child = index(child_name);
            let carrier = joints[child].parent.unwrap();
            let bone = (DVec3::from(bvh[child]) - DVec3::from(bvh[carrier])).to_array();
            let want = normalized(apply(to_smpl, bone).into()).unwrap();
            let got = normalized(DVec3::from(smpl[c]) - DVec3::from(smpl[s])).unwrap();
            let angle = want.dot(got).clamp(-1.0, 1.0).acos().to_degrees();
            assert!(
                angle < 1e-4,
                "bone {} -> {}: {angle} degrees off",
                JOINT_NAMES_FOR_TEST[s],
                JOINT_NAMES_FOR_TEST[c]
            );
        }
    }
    use crate::joints::JOINT_NAMES as JOINT_NAMES_FOR_TEST;

    #[test]
    fn cmu_forearm_rotation_becomes_the_smpl_elbow_rotation() {
        let joints = cmu_skeleton();
        let text = write_bvh(&joints, &[vec![], vec![("LeftForeArm", [0.0, 0.0, -90.0])]]);
        let motion = retarget_text(&text, "cmu.bvh", BvhSkeleton::Auto).unwrap();
        assert_eq!(motion.skeleton, BvhSkeleton::Cmu);
        assert_eq!(motion.frames.len(), 2);
        // Rest pose = SMPL's T-pose, so frame 0 is the zero pose.
        let rest = motion.frames[0].pose;
        assert!(
            rest.global_orient
                .iter()
                .chain(rest.body_pose.iter().flatten())
                .all(|v| v.abs() < 1e-9),
            "{rest:?}"
        );
        // Frame 1: Yrotation -90 at LeftForeArm = SMPL left elbow [0, -pi/2, 0], nothing else.
        let bent = motion.frames[1].pose;
        for (slot, r) in bent.body_pose.iter().enumerate() {
            let expected = if slot + 1 == SmplJoint::LeftElbow.index() {
                [0.0, -std::f64::consts::FRAC_PI_2, 0.0]
            } else {
                [0.0; 3]
            };
            assert!(
                (0..3).all(|k| (r[k] - expected[k]).abs() < 1e-9),
                "slot {slot}: {r:?}"
            );
        }
    }

    #[test]
    fn cmu_bones_follow_the_motion_including_unmapped_joints() {
        let joints = cmu_skeleton();
        let frame = vec![
            ("Hips", [10.0, 20.0, 30.0]),
            ("LHipJoint", [5.0, 0.0, 0.0]),
            ("LeftUpLeg", [0.0, -40.0, 10.0]),
            ("RightLeg", [0.0, 60.0, 0.0]),
            ("LowerBack", [0.0, 15.0, 5.0]),
            ("Neck1", [10.0, 20.0, 0.0]),
            ("LeftArm", [-60.0, 0.0, -30.0]),
            ("RightForeArm", [0.0, 10.0, 80.0]),
            ("LeftFoot", [0.0, 20.0, 0.0]),
        ];
        let text = write_bvh(&joints, std::slice::from_ref(&frame));
        let motion = retarget_text(&text, "cmu.bvh", BvhSkeleton::Cmu).unwrap();
        assert_bones_follow(
            &joints,
            &frame,
            &motion.frames[0].pose,
            &BvhSkeleton::Cmu.names(),
            &IDENTITY,
        );
    }

    /// A Mixamo-style skeleton in centimetres, arms hanging down at rest, facing +X instead of +Z.
    fn mixamo_skeleton(facing: &Mat3) -> Vec<TestJoint> {
        let n = NOMINAL_REST_JOINTS;
        let mut joints: Vec<TestJoint> = Vec::new();
        let place = |p: [f64; 3]| apply(facing, p).map(|v| v * 100.0);
        let mut add = |name: &str, parent: Option<&str>, p: [f64; 3], end: Option<[f64; 3]>| {
            let parent = parent.map(|q| {
                joints
                    .iter()
                    .position(|j| j.name == format!("mixamorig:{q}"))
                    .unwrap()
            });
            joints.push(TestJoint {
                name: format!("mixamorig:{name}"),
                parent,
                position: place(p),
                end_site: end.map(place),
            });
        };
        add("Hips", None, n[0], None);
        add("Spine", Some("Hips"), n[3], None);
        add("Spine1", Some("Spine"), n[6], None);
        add("Spine2", Some("Spine1"), n[9], None);
        add("Neck", Some("Spine2"), n[12], None);
        add("Head", Some("Neck"), n[15], Some([0.0, 0.1, 0.0]));
        for (side, sign) in [("Left", 1.0), ("Right", -1.0)] {
            let i = |left: usize, right: usize| if sign > 0.0 { n[left] } else { n[right] };
            add(&format!("{side}UpLeg"), Some("Hips"), i(1, 2), None);
            add(
                &format!("{side}Leg"),
                Some(&format!("{side}UpLeg")),
                i(4, 5),
                None,
            );
            add(
                &format!("{side}Foot"),
                Some(&format!("{side}Leg")),
                i(7, 8),
                None,
            );
            add(
                &format!("{side}ToeBase"),
                Some(&format!("{side}Foot")),
                i(10, 11),
                Some([0.0, 0.0, 0.05]),
            );
            let shoulder = i(16, 17);
            add(&format!("{side}Shoulder"), Some("Spine2"), i(13, 14), None);
            add(
                &format!("{side}Arm"),
                Some(&format!("{side}Shoulder")),
                shoulder,
                None,
            );
            let down = |d: f64| [shoulder[0], shoulder[1] - d, shoulder[2]];
            add(
                &format!("{side}ForeArm"),
                Some(&format!("{side}Arm")),
                down(0.256),
                None,
            );
            add(
                &format!("{side}Hand"),
                Some(&format!("{side}ForeArm")),
                down(0.51),
                None,
            );
            add(
                &format!("{side}HandIndex1"),
                Some(&format!("{side}Hand")),
                down(0.6),
                Some([0.0, -0.03, 0.0]),
            );
        }
        joints
    }

    #[test]
    fn mixamo_arms_down_rest_facing_x_is_corrected() {
        let facing = rot_y(90f64.to_radians());
        let joints = mixamo_skeleton(&facing);
        let frame = vec![
            ("mixamorig:Hips", [0.0, 0.0, 45.0]),
            ("mixamorig:Spine1", [10.0, 5.0, 0.0]),
            ("mixamorig:LeftArm", [30.0, -20.0, 10.0]),
            ("mixamorig:LeftForeArm", [0.0, 70.0, 0.0]),
            ("mixamorig:RightUpLeg", [0.0, -50.0, 0.0]),
            ("mixamorig:RightLeg", [0.0, 70.0, 0.0]),
            ("mixamorig:Neck", [0.0, 0.0, 30.0]),
        ];
        let text = write_bvh(&joints, &[vec![], frame.clone()]);
        let motion = retarget_text(&text, "mixamo.bvh", BvhSkeleton::Auto).unwrap();
        assert_eq!(motion.skeleton, BvhSkeleton::Mixamo);
        let rest = motion.frames[0].pose;
        // The rest facing is absorbed by the alignment: the body faces +Z, upright.
        assert!(
            rest.global_orient.iter().all(|v| v.abs() < 1e-9),
            "{:?}",
            rest.global_orient
        );
        // Arms down at rest: the SMPL upper arms point straight down.
        let smpl = posed_joints(&NOMINAL_REST_JOINTS, &rest);
        let upper = normalized(DVec3::from(smpl[18]) - DVec3::from(smpl[16])).unwrap();
        assert!((upper.y + 1.0).abs() < 1e-9, "{upper:?}");
        // SMPL's left_hand (22) is not in the Mixamo map and stays at zero.
        assert_eq!(motion.frames[1].pose.body_pose[21], [0.0; 3]);
        let to_smpl = transpose(&facing);
        let map = BvhSkeleton::Mixamo.names();
        assert_bones_follow(&joints, &[], &rest, &map, &to_smpl);
        assert_bones_follow(&joints, &frame, &motion.frames[1].pose, &map, &to_smpl);
        // The retargeted global orientation is the Hips rotation seen from SMPL's frame.
        let expected = mul(&to_smpl, &mul(&rot_y(45f64.to_radians()), &facing));
        crate::rotation::tests::assert_mat_close(
            &from_axis_angle(motion.frames[1].pose.global_orient),
            &expected,
            1e-9,
        );
    }

    #[test]
    fn skeleton_problems_are_reported_by_name() {
        let text = write_bvh(&cmu_skeleton(), &[vec![]]);
        let no_forearm = text.replace("JOINT LeftForeArm", "JOINT LeftLowerArm");
        let message = retarget_text(&no_forearm, "cmu.bvh", BvhSkeleton::Cmu)
            .unwrap_err()
            .to_string();
        assert!(
            message.contains("cmu.bvh")
                && message.contains("\"LeftForeArm\"")
                && message.contains("left_elbow"),
            "{message}"
        );
        let message = retarget_text(&text, "cmu.bvh", BvhSkeleton::Mixamo)
            .unwrap_err()
            .to_string();
        assert!(
            message.contains("mixamo") && message.contains("missing joint"),
            "{message}"
        );
        let unknown = text
            .replace("LowerBack", "Back0")
            .replace("JOINT Spine1", "JOINT Chest");
        let message = retarget_text(&unknown, "odd.bvh", BvhSkeleton::Auto)
            .unwrap_err()
            .to_string();
        assert!(
            message.contains("odd.bvh") && message.contains("cannot tell the skeleton"),
            "{message}"
        );
        let message = retarget_bvh(
            &parse_bvh(&text, Path::new("cmu.bvh")).unwrap(),
            BvhSkeleton::Cmu,
            0,
        )
        .unwrap_err()
        .to_string();
        assert!(
            message.contains("cmu.bvh") && message.contains("frame stride"),
            "{message}"
        );
    }
}
