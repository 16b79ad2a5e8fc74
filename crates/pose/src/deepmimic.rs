//! DeepMimic motion clips (the `humanoid3d_*.txt` files pybullet ships in
//! `pybullet_data/data/motions/`) retargeted onto SMPL's 24 joints.
//!
//! A clip is JSON: `{"Loop": ..., "Frames": [[44 numbers], ...]}`. Each frame is, in the order of
//! pybullet's `HumanoidPoseInterpolator`: the frame duration, the root position (3), the root
//! orientation and the chest, neck and right hip rotations (quaternions, `w x y z`), the right knee
//! (one angle), the right ankle and right shoulder (quaternions), the right elbow (one angle), then
//! the left hip, knee, ankle, shoulder and elbow the same way. Rotations are local to the parent
//! link; knees and elbows turn about their link's z axis, in radians.
//!
//! The DeepMimic humanoid is Y-up and faces +X, its right side at +Z, with the arms hanging down in
//! its rest pose. SMPL is Y-up and faces +Z, its left at +X, with the arms out sideways (T-pose).
//! [`DEEPMIMIC_TO_SMPL`] (`Ry(-90°)`) maps the humanoid's coordinates onto SMPL's, so a rotation
//! `R` reads `M R Mᵀ` in SMPL's frame. How each SMPL joint is filled (docs/POSES.md):
//!
//! * pelvis: the root orientation; hips, knees, ankles: the humanoid's own joints, one for one;
//! * spine1, spine2, spine3: a third each of the chest rotation (same axis, so the three compose to
//!   it exactly); neck and head: half each of the neck rotation;
//! * collars and shoulders: together the humanoid's shoulder, turned from its arms-down rest onto
//!   SMPL's T-pose ([`arm_rest`]); the collar takes a share of the arm's elevation and forward
//!   reach ([`collar_share`]), the shoulder the rest, so the arm points exactly where the clip's does;
//! * elbows: the humanoid's elbow angle about the same (turned) hinge axis;
//! * wrists and hands: a relaxed hand (slight flexion, fingers a little curled), since the humanoid's
//!   hands are rigid;
//! * toes: flat on the floor while the heel lifts (push-off, kneeling on the toes), else straight.

use std::path::{Path, PathBuf};

use glam::DVec3;
use serde::Deserialize;

use crate::error::PoseError;
use crate::joints::{NUM_BODY_POSE_JOINTS, SmplJoint};
use crate::library::{MotionFrame, SmplPose};
use crate::limits::anatomical_rotation;
use crate::rotation::{
    IDENTITY, Mat3, about_axis, apply, from_axis_angle, mul, normalized, rot_z, to_axis_angle,
    transpose,
};

/// Numbers per frame.
pub const DEEPMIMIC_FRAME_LEN: usize = 44;

/// The humanoid's coordinates (forward +X, up +Y, right +Z) to SMPL's (left +X, up +Y, forward
/// +Z): `Ry(-90°)`, i.e. `(x, y, z) -> (-z, y, x)`.
pub const DEEPMIMIC_TO_SMPL: Mat3 = [[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]];

/// pybullet loads `humanoid/humanoid.urdf` with `globalScaling = 0.25`: the URDF's link offsets
/// times this are the metres the clips' root positions are in.
const URDF_SCALE: f64 = 0.25;
/// From the URDF: hip below the root (right at +Z), knee below the hip, ankle below the knee.
const HIP_OFFSET: [f64; 3] = [0.0, 0.0, 0.339548];
const THIGH: [f64; 3] = [0.0, -1.686184, 0.0];
const SHIN: [f64; 3] = [0.0, -1.63948, 0.0];
/// The foot box (centre (0.18, -0.09, 0), size 0.708 x 0.22 x 0.36 below the ankle): its sole's
/// toe and heel edges.
const TOE_TIP: [f64; 3] = [0.534, -0.2, 0.0];
const HEEL: [f64; 3] = [-0.174, -0.2, 0.0];
/// A toe tip this close to the floor (y = 0) counts as standing on it.
const FLOOR_CONTACT_M: f64 = 0.03;
/// The SMPL toe joint's extension limit (docs/POSES.md, foot x down to -45).
const MAX_TOE_EXTENSION_DEG: f64 = 45.0;
/// A relaxed hand: wrist flexed towards the palm, fingers curled (anatomical z, degrees).
const WRIST_FLEXION_DEG: f64 = -10.0;
const HAND_CURL_DEG: f64 = -20.0;
/// Shares of the arm's motion the collar takes (degrees of shrug per degree of elevation from
/// hanging down, degrees of protraction per degree of forward reach).
const COLLAR_SHRUG_PER_DEG: f64 = 0.15;
const COLLAR_PROTRACTION_PER_DEG: f64 = 0.1;

/// One clip as read from its file.
#[derive(Debug, Clone)]
pub struct DeepMimicClip {
    pub file: PathBuf,
    /// `"wrap"` (a cycle) or `"none"`.
    pub looping: String,
    pub frames: Vec<[f64; DEEPMIMIC_FRAME_LEN]>,
}

#[derive(Deserialize)]
struct ClipFile {
    #[serde(rename = "Loop", default)]
    looping: String,
    #[serde(rename = "Frames")]
    frames: Vec<Vec<f64>>,
}

/// Reads and checks a clip file.
pub fn read_deepmimic(path: impl AsRef<Path>) -> Result<DeepMimicClip, PoseError> {
    let path = path.as_ref();
    let text = std::fs::read_to_string(path).map_err(|source| PoseError::Io {
        file: path.to_path_buf(),
        source,
    })?;
    parse_deepmimic(&text, path)
}

/// Parses a clip's JSON text; `file` names it in errors.
pub fn parse_deepmimic(text: &str, file: &Path) -> Result<DeepMimicClip, PoseError> {
    let invalid = |what: String, expected: &str, found: String| PoseError::Motion {
        file: file.to_path_buf(),
        what,
        expected: expected.to_string(),
        found,
    };
    let parsed: ClipFile = serde_json::from_str(text).map_err(|e| {
        invalid(
            "clip".into(),
            "DeepMimic JSON: {\"Loop\": ..., \"Frames\": [[44 numbers], ...]}",
            e.to_string(),
        )
    })?;
    if parsed.frames.is_empty() {
        return Err(invalid(
            "Frames".into(),
            "at least one frame",
            "none".into(),
        ));
    }
    let mut frames = Vec::with_capacity(parsed.frames.len());
    for (i, row) in parsed.frames.iter().enumerate() {
        let frame: [f64; DEEPMIMIC_FRAME_LEN] = row.as_slice().try_into().map_err(|_| {
            invalid(
                format!("Frames[{i}]"),
                "44 numbers (duration, root position, root and 12 joint rotations)",
                format!("{} numbers", row.len()),
            )
        })?;
        for (q, start) in QUATERNIONS {
            let norm = frame[start..start + 4].iter().map(|c| c * c).sum::<f64>();
            if norm.is_nan() || norm <= 1e-6 {
                return Err(invalid(
                    format!("Frames[{i}][{start}..{}] ({q})", start + 4),
                    "a non-zero quaternion (w, x, y, z)",
                    format!("{:?}", &frame[start..start + 4]),
                ));
            }
        }
        frames.push(frame);
    }
    Ok(DeepMimicClip {
        file: file.to_path_buf(),
        looping: parsed.looping,
        frames,
    })
}

/// The quaternions of a frame and where they start.
const QUATERNIONS: [(&str, usize); 9] = [
    ("root", 4),
    ("chest", 8),
    ("neck", 12),
    ("right hip", 16),
    ("right ankle", 21),
    ("right shoulder", 25),
    ("left hip", 30),
    ("left ankle", 35),
    ("left shoulder", 39),
];

/// Where one side's joints sit in a frame.
struct Side {
    hip: usize,
    knee: usize,
    ankle: usize,
    shoulder: usize,
    elbow: usize,
    /// +1 for the humanoid's right (+Z), -1 for its left.
    z_sign: f64,
    smpl: [SmplJoint; 9],
}

const RIGHT: Side = Side {
    hip: 16,
    knee: 20,
    ankle: 21,
    shoulder: 25,
    elbow: 29,
    z_sign: 1.0,
    smpl: [
        SmplJoint::RightHip,
        SmplJoint::RightKnee,
        SmplJoint::RightAnkle,
        SmplJoint::RightFoot,
        SmplJoint::RightCollar,
        SmplJoint::RightShoulder,
        SmplJoint::RightElbow,
        SmplJoint::RightWrist,
        SmplJoint::RightHand,
    ],
};

const LEFT: Side = Side {
    hip: 30,
    knee: 34,
    ankle: 35,
    shoulder: 39,
    elbow: 43,
    z_sign: -1.0,
    smpl: [
        SmplJoint::LeftHip,
        SmplJoint::LeftKnee,
        SmplJoint::LeftAnkle,
        SmplJoint::LeftFoot,
        SmplJoint::LeftCollar,
        SmplJoint::LeftShoulder,
        SmplJoint::LeftElbow,
        SmplJoint::LeftWrist,
        SmplJoint::LeftHand,
    ],
};

/// A unit quaternion `(w, x, y, z)` from `frame[start..start + 4]` as a matrix.
fn quaternion(frame: &[f64; DEEPMIMIC_FRAME_LEN], start: usize) -> Mat3 {
    let [w, x, y, z] = [0, 1, 2, 3].map(|i| frame[start + i]);
    let n = (w * w + x * x + y * y + z * z).sqrt();
    let [w, x, y, z] = [w / n, x / n, y / n, z / n];
    [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - w * z),
            2.0 * (x * z + w * y),
        ],
        [
            2.0 * (x * y + w * z),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - w * x),
        ],
        [
            2.0 * (x * z - w * y),
            2.0 * (y * z + w * x),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ]
}

/// A humanoid rotation in SMPL's frame.
fn to_smpl(r: &Mat3) -> Mat3 {
    mul(&DEEPMIMIC_TO_SMPL, &mul(r, &transpose(&DEEPMIMIC_TO_SMPL)))
}

/// `r` to the power `t` (same axis, `t` times the angle).
fn fraction(r: &Mat3, t: f64) -> Mat3 {
    from_axis_angle(to_axis_angle(r).map(|c| c * t))
}

/// The rotation that takes an SMPL T-pose arm (along +X on the left, -X on the right) to the
/// humanoid's rest arm (straight down), about the forward axis. Shoulder and elbow share it, as
/// upper arm and forearm are in line in both rests.
pub fn arm_rest(joint: SmplJoint) -> Mat3 {
    let quarter = std::f64::consts::FRAC_PI_2;
    if joint.is_right() {
        rot_z(quarter)
    } else {
        rot_z(-quarter)
    }
}

/// The collar's share of an arm whose rotation relative to spine3 is `arm` (collar and shoulder
/// together, from SMPL's T-pose): it shrugs with the arm's elevation above hanging down and comes
/// forward with its forward reach, as the shoulder blade does (anatomical degrees, within the
/// collar's limits).
pub fn collar_share(joint: SmplJoint, arm: &Mat3) -> Mat3 {
    let side = if joint.is_right() { -1.0 } else { 1.0 };
    let direction = apply(arm, [side, 0.0, 0.0]);
    let elevation = direction[1].clamp(-1.0, 1.0).asin().to_degrees();
    let forward = direction[2].clamp(-1.0, 1.0).asin().to_degrees().max(0.0);
    anatomical_rotation(
        joint,
        [
            0.0,
            -COLLAR_PROTRACTION_PER_DEG * forward,
            COLLAR_SHRUG_PER_DEG * (elevation + 90.0),
        ],
    )
}

/// The clip's frames `0, stride, 2·stride, ...` as SMPL poses.
pub fn retarget_deepmimic(
    clip: &DeepMimicClip,
    stride: usize,
) -> Result<Vec<MotionFrame>, PoseError> {
    if stride == 0 {
        return Err(PoseError::Motion {
            file: clip.file.clone(),
            what: "frame stride".into(),
            expected: "at least 1".into(),
            found: "0".into(),
        });
    }
    Ok((0..clip.frames.len())
        .step_by(stride)
        .map(|frame| MotionFrame {
            frame,
            pose: deepmimic_pose(&clip.frames[frame]),
        })
        .collect())
}

/// One frame as an SMPL pose.
pub fn deepmimic_pose(frame: &[f64; DEEPMIMIC_FRAME_LEN]) -> SmplPose {
    let mut body = [IDENTITY; NUM_BODY_POSE_JOINTS];
    let mut set = |joint: SmplJoint, r: Mat3| body[joint.index() - 1] = r;
    let root = quaternion(frame, 4);
    let chest = to_smpl(&quaternion(frame, 8));
    let spine = fraction(&chest, 1.0 / 3.0);
    for joint in [SmplJoint::Spine1, SmplJoint::Spine2, SmplJoint::Spine3] {
        set(joint, spine);
    }
    let neck = fraction(&to_smpl(&quaternion(frame, 12)), 0.5);
    set(SmplJoint::Neck, neck);
    set(SmplJoint::Head, neck);
    for side in [RIGHT, LEFT] {
        let [hip, knee, ankle, foot, collar, shoulder, elbow, wrist, hand] = side.smpl;
        let hip_r = quaternion(frame, side.hip);
        let knee_r = hinge(frame[side.knee]);
        let ankle_r = quaternion(frame, side.ankle);
        set(hip, to_smpl(&hip_r));
        set(knee, to_smpl(&knee_r));
        set(ankle, to_smpl(&ankle_r));
        let foot_world = mul(&mul(&mul(&root, &hip_r), &knee_r), &ankle_r);
        let ankle_at = ankle_position(frame, &root, &hip_r, &knee_r, side.z_sign);
        let toes = toe_extension_deg(ankle_at, &foot_world);
        set(foot, anatomical_rotation(foot, [-toes, 0.0, 0.0]));

        let rest = arm_rest(shoulder);
        let arm = mul(&to_smpl(&quaternion(frame, side.shoulder)), &rest);
        let collar_r = collar_share(collar, &arm);
        set(collar, collar_r);
        set(shoulder, mul(&transpose(&collar_r), &arm));
        let elbow_r = to_smpl(&hinge(frame[side.elbow]));
        set(elbow, mul(&transpose(&rest), &mul(&elbow_r, &rest)));
        set(
            wrist,
            anatomical_rotation(wrist, [0.0, 0.0, WRIST_FLEXION_DEG]),
        );
        set(hand, anatomical_rotation(hand, [0.0, 0.0, HAND_CURL_DEG]));
    }
    SmplPose {
        global_orient: to_axis_angle(&to_smpl(&root)),
        body_pose: body.map(|r| to_axis_angle(&r)),
    }
}

/// A knee or elbow: `angle` radians about the link's z axis.
fn hinge(angle: f64) -> Mat3 {
    about_axis(DVec3::Z, angle)
}

/// The ankle in the clip's world (metres, Y-up, floor at y = 0).
fn ankle_position(
    frame: &[f64; DEEPMIMIC_FRAME_LEN],
    root: &Mat3,
    hip: &Mat3,
    knee: &Mat3,
    z_sign: f64,
) -> DVec3 {
    let scaled = |v: [f64; 3]| DVec3::from(v) * URDF_SCALE;
    let hip_offset = [HIP_OFFSET[0], HIP_OFFSET[1], z_sign * HIP_OFFSET[2]];
    let thigh_world = mul(root, hip);
    let shin_world = mul(&thigh_world, knee);
    DVec3::new(frame[1], frame[2], frame[3])
        + DVec3::from(apply(root, scaled(hip_offset).to_array()))
        + DVec3::from(apply(&thigh_world, scaled(THIGH).to_array()))
        + DVec3::from(apply(&shin_world, scaled(SHIN).to_array()))
}

/// How far the toes bend up to stay flat on the floor: the sole's pitch (heel above toe tip)
/// when the toe tip touches the floor, else 0; degrees, at most the toe joint's limit.
fn toe_extension_deg(ankle: DVec3, foot_world: &Mat3) -> f64 {
    let at = |p: [f64; 3]| ankle + DVec3::from(apply(foot_world, p)) * URDF_SCALE;
    let (toe, heel) = (at(TOE_TIP), at(HEEL));
    let sole = heel - toe;
    let Some(along) = normalized(sole) else {
        return 0.0;
    };
    if toe.y > FLOOR_CONTACT_M || along.y <= 0.0 {
        return 0.0;
    }
    along
        .y
        .clamp(-1.0, 1.0)
        .asin()
        .to_degrees()
        .min(MAX_TOE_EXTENSION_DEG)
}

/// The humanoid's rest pose, the zero frame: identity rotations, root at `height_m`.
#[cfg(test)]
pub(crate) fn rest_frame(height_m: f64) -> [f64; DEEPMIMIC_FRAME_LEN] {
    let mut frame = [0.0; DEEPMIMIC_FRAME_LEN];
    frame[0] = 1.0 / 30.0;
    frame[2] = height_m;
    for (_, start) in QUATERNIONS {
        frame[start] = 1.0;
    }
    frame
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::joints::{NOMINAL_REST_JOINTS, NUM_JOINTS};
    use crate::rotation::{rot_x, rot_y};
    use crate::test_support::{global_rotations, posed_joints};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// The angle between two rotations, degrees.
    fn angle_between(a: &Mat3, b: &Mat3) -> f64 {
        let d = mul(&transpose(a), b);
        let cos = ((d[0][0] + d[1][1] + d[2][2] - 1.0) / 2.0).clamp(-1.0, 1.0);
        cos.acos().to_degrees()
    }

    /// `(w, x, y, z)` of a rotation matrix, written independently of [`quaternion`]: from the
    /// axis-angle vector.
    fn to_quaternion(m: &Mat3) -> [f64; 4] {
        let v = DVec3::from(to_axis_angle(m));
        let angle = v.length();
        let axis = normalized(v).unwrap_or(DVec3::X);
        let (s, c) = (angle / 2.0).sin_cos();
        [c, axis.x * s, axis.y * s, axis.z * s]
    }

    /// The SMPL-frame rotation `r` as a humanoid rotation.
    fn to_humanoid(r: &Mat3) -> Mat3 {
        mul(&transpose(&DEEPMIMIC_TO_SMPL), &mul(r, &DEEPMIMIC_TO_SMPL))
    }

    fn local(pose: &SmplPose, joint: SmplJoint) -> Mat3 {
        from_axis_angle(pose.body_pose[joint.index() - 1])
    }

    /// Writes SMPL poses as a clip: the chest is spine1 spine2 spine3 together, the neck is neck
    /// and head, each shoulder is collar and shoulder turned back to the arms-down rest, knees and
    /// elbows their angle about the hinge (the poses must bend them about it only).
    fn write_clip(poses: &[SmplPose]) -> String {
        let frames: Vec<String> = poses
            .iter()
            .map(|pose| {
                let l = |j| local(pose, j);
                use SmplJoint::*;
                let mut numbers = vec![1.0 / 60.0, 0.0, 0.9, 0.0];
                let quat = |numbers: &mut Vec<f64>, r: Mat3| {
                    numbers.extend(to_quaternion(&to_humanoid(&r)));
                };
                quat(&mut numbers, from_axis_angle(pose.global_orient));
                quat(&mut numbers, mul(&mul(&l(Spine1), &l(Spine2)), &l(Spine3)));
                quat(&mut numbers, mul(&l(Neck), &l(Head)));
                for [hip, knee, ankle, collar, shoulder, elbow] in [
                    [
                        RightHip,
                        RightKnee,
                        RightAnkle,
                        RightCollar,
                        RightShoulder,
                        RightElbow,
                    ],
                    [
                        LeftHip,
                        LeftKnee,
                        LeftAnkle,
                        LeftCollar,
                        LeftShoulder,
                        LeftElbow,
                    ],
                ] {
                    quat(&mut numbers, l(hip));
                    // SMPL knee flexion is +x; the humanoid's hinge is its z, SMPL's -x.
                    numbers.push(-pose.body_pose[knee.index() - 1][0]);
                    quat(&mut numbers, l(ankle));
                    let rest_t = transpose(&arm_rest(shoulder));
                    quat(&mut numbers, mul(&mul(&l(collar), &l(shoulder)), &rest_t));
                    // Elbow flexion is about -y on the left, +y on the right (mirrored).
                    let y = pose.body_pose[elbow.index() - 1][1];
                    numbers.push(if elbow.is_right() { y } else { -y });
                }
                let cells: Vec<String> = numbers.iter().map(|v| format!("{v:.10}")).collect();
                format!("[{}]", cells.join(", "))
            })
            .collect();
        format!(
            "{{\n\"Loop\": \"wrap\",\n\"Frames\":\n[\n{}\n]\n}}\n",
            frames.join(",\n")
        )
    }

    /// A random rotation of up to `max_deg` about a random axis.
    fn random_rotation(rng: &mut ChaCha8Rng, max_deg: f64) -> Mat3 {
        let axis = loop {
            let v = DVec3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            );
            if let Some(a) = normalized(v).filter(|_| v.length() <= 1.0) {
                break a;
            }
        };
        about_axis(axis, rng.random_range(0.0..max_deg).to_radians())
    }

    /// SMPL poses of the shape the clip format carries: free global orientation, hips, ankles,
    /// collars and shoulders; the spine turned in three equal parts, neck and head in two; knees
    /// and elbows bent about their hinge.
    fn random_carried_pose(rng: &mut ChaCha8Rng) -> SmplPose {
        use SmplJoint::*;
        let mut body = [[0.0; 3]; NUM_BODY_POSE_JOINTS];
        let mut set = |j: SmplJoint, r: Mat3| body[j.index() - 1] = to_axis_angle(&r);
        let spine = random_rotation(rng, 25.0);
        for j in [Spine1, Spine2, Spine3] {
            set(j, spine);
        }
        let neck = random_rotation(rng, 30.0);
        set(Neck, neck);
        set(Head, neck);
        for j in [
            LeftHip,
            RightHip,
            LeftAnkle,
            RightAnkle,
            LeftCollar,
            RightCollar,
        ] {
            let r = random_rotation(
                rng,
                if j == LeftCollar || j == RightCollar {
                    15.0
                } else {
                    60.0
                },
            );
            set(j, r);
        }
        for j in [LeftShoulder, RightShoulder] {
            let r = random_rotation(rng, 120.0);
            set(j, r);
        }
        for j in [LeftKnee, RightKnee] {
            set(j, rot_x(rng.random_range(0.0..140f64).to_radians()));
        }
        let flexion = |rng: &mut ChaCha8Rng| rng.random_range(0.0..140f64).to_radians();
        set(LeftElbow, rot_y(-flexion(rng)));
        set(RightElbow, rot_y(flexion(rng)));
        SmplPose {
            global_orient: to_axis_angle(&random_rotation(rng, 180.0)),
            body_pose: body,
        }
    }

    #[test]
    fn smpl_poses_written_as_a_clip_come_back_within_a_degree() {
        use SmplJoint::*;
        let mut rng = ChaCha8Rng::seed_from_u64(21);
        let poses: Vec<SmplPose> = (0..200).map(|_| random_carried_pose(&mut rng)).collect();
        let text = write_clip(&poses);
        let clip = parse_deepmimic(&text, Path::new("roundtrip.txt")).unwrap();
        let back = retarget_deepmimic(&clip, 1).unwrap();
        assert_eq!(back.len(), poses.len());
        let mut worst: f64 = 0.0;
        for (original, frame) in poses.iter().zip(&back) {
            let got = &frame.pose;
            let compare = |a: Mat3, b: Mat3, what: &str| {
                let error = angle_between(&a, &b);
                assert!(
                    error < 1.0,
                    "frame {}: {what} off by {error} deg",
                    frame.frame
                );
                error
            };
            let mut errors = vec![compare(
                from_axis_angle(original.global_orient),
                from_axis_angle(got.global_orient),
                "global orientation",
            )];
            for j in [
                LeftHip, RightHip, LeftKnee, RightKnee, LeftAnkle, RightAnkle, LeftElbow,
                RightElbow, Spine1, Spine2, Spine3, Neck, Head,
            ] {
                errors.push(compare(local(original, j), local(got, j), j.name()));
            }
            for (collar, shoulder) in [(LeftCollar, LeftShoulder), (RightCollar, RightShoulder)] {
                let both = |p: &SmplPose| mul(&local(p, collar), &local(p, shoulder));
                errors.push(compare(both(original), both(got), shoulder.name()));
            }
            worst = errors.into_iter().fold(worst, f64::max);
        }
        // The text keeps 10 decimals: the round trip is far inside the degree.
        assert!(worst < 1e-4, "{worst}");
    }

    /// The frame's meaning checked against the humanoid's anatomy, independently of the writer
    /// above: each side's joints land on SMPL's same side, hinges bend the right way.
    #[test]
    fn each_field_drives_the_smpl_joint_it_names() {
        let rest = deepmimic_pose(&rest_frame(0.9));
        let joints = posed_joints(&NOMINAL_REST_JOINTS, &rest);
        // At rest: upright, facing +Z, arms hanging beside the body (hands below the shoulders).
        assert!(rest.global_orient.iter().all(|c| c.abs() < 1e-12));
        for (wrist, shoulder) in [(20, 16), (21, 17)] {
            let drop = joints[shoulder][1] - joints[wrist][1];
            assert!(
                drop > 0.45,
                "wrist {wrist} only {drop} m below the shoulder"
            );
            assert!((joints[wrist][0] - joints[shoulder][0]).abs() < 0.05);
        }
        let quarter = std::f64::consts::FRAC_PI_2;
        let set_quat = |frame: &mut [f64; 44], start: usize, r: &Mat3| {
            frame[start..start + 4].copy_from_slice(&to_quaternion(r));
        };
        // The right hip (frame[16..20]) turned +90 deg about the humanoid's z swings its thigh
        // to its +X, forward: SMPL's right knee (joint 5) comes in front of the pelvis.
        let mut frame = rest_frame(0.9);
        set_quat(&mut frame, 16, &rot_z(quarter));
        let posed = posed_joints(&NOMINAL_REST_JOINTS, &deepmimic_pose(&frame));
        assert!(posed[5][2] > 0.3 && posed[5][0] < 0.0, "{:?}", posed[5]);
        assert_eq!(posed[4], joints[4], "the left knee moved");
        // A negative right knee angle (frame[20]) bends the shin backwards: SMPL knee x > 0.
        let mut frame = rest_frame(0.9);
        frame[20] = -1.0;
        let pose = deepmimic_pose(&frame);
        let knee = pose.body_pose[SmplJoint::RightKnee.index() - 1];
        assert!(
            (knee[0] - 1.0).abs() < 1e-12 && knee[1].abs() < 1e-12,
            "{knee:?}"
        );
        // The left elbow (frame[43]) flexes the forearm forward: the left wrist comes in front.
        let mut frame = rest_frame(0.9);
        frame[43] = quarter;
        let posed = posed_joints(&NOMINAL_REST_JOINTS, &deepmimic_pose(&frame));
        assert!(posed[20][2] > 0.15 && posed[20][0] > 0.0, "{:?}", posed[20]);
        assert_eq!(posed[21], joints[21], "the right wrist moved");
        // The left shoulder (frame[39..43]) raised sideways to horizontal: the arm points +X in
        // SMPL, the collar shrugs by half of its largest share.
        let mut frame = rest_frame(0.9);
        // The humanoid's left is -Z; raising that arm sideways turns it about its forward +X.
        set_quat(&mut frame, 39, &rot_x(quarter));
        let pose = deepmimic_pose(&frame);
        let globals = global_rotations(&pose);
        let arm = apply(&globals[SmplJoint::LeftShoulder.index()], [1.0, 0.0, 0.0]);
        assert!(arm[0] > 0.999, "{arm:?}");
        let shrug = angle_between(&IDENTITY, &local(&pose, SmplJoint::LeftCollar));
        assert!(
            (shrug - 90.0 * COLLAR_SHRUG_PER_DEG).abs() < 1e-9,
            "{shrug}"
        );
        // Chest and neck are spread: spine1..3 a third each, neck and head half each.
        let mut frame = rest_frame(0.9);
        set_quat(&mut frame, 8, &rot_z(0.6));
        set_quat(&mut frame, 12, &rot_z(0.4));
        let pose = deepmimic_pose(&frame);
        for (j, angle) in [(3, 0.2), (6, 0.2), (9, 0.2), (12, 0.2), (15, 0.2)] {
            let v = DVec3::from(pose.body_pose[j - 1]);
            assert!((v.length() - angle).abs() < 1e-12, "joint {j}: {v:?}");
        }
        assert_eq!(NUM_JOINTS, 24);
    }

    #[test]
    fn toes_stay_flat_on_the_floor_when_the_heel_lifts() {
        // The right ankle plantarflexed 30 deg (toes down: a negative turn about the humanoid's
        // z, which points to its right), the root lowered until the toe tip touches the floor.
        let mut frame = rest_frame(0.0);
        let pitch = 30f64.to_radians();
        frame[21..25].copy_from_slice(&[(-pitch / 2.0).cos(), 0.0, 0.0, (-pitch / 2.0).sin()]);
        let ankle = ankle_position(&frame, &IDENTITY, &IDENTITY, &IDENTITY, 1.0);
        let toe = ankle + DVec3::from(apply(&rot_z(-pitch), TOE_TIP)) * URDF_SCALE;
        frame[2] = -toe.y + 0.01;
        let pose = deepmimic_pose(&frame);
        let toes = pose.body_pose[SmplJoint::RightFoot.index() - 1];
        // The sole pitches 30 deg, so the toes bend up 30 deg: SMPL foot x = -30 deg.
        assert!((toes[0] + pitch).abs() < 1e-9, "{toes:?}");
        // In the air, the same foot keeps its toes straight.
        frame[2] += 0.5;
        let pose = deepmimic_pose(&frame);
        assert_eq!(pose.body_pose[SmplJoint::RightFoot.index() - 1], [0.0; 3]);
        // The left foot, its sole level, needs no bend.
        assert_eq!(pose.body_pose[SmplJoint::LeftFoot.index() - 1], [0.0; 3]);
    }

    #[test]
    fn malformed_clips_are_reported_with_the_frame() {
        let file = Path::new("bad.txt");
        let short = "{\"Loop\": \"wrap\", \"Frames\": [[0.1, 0, 0.9]]}";
        let message = parse_deepmimic(short, file).unwrap_err().to_string();
        assert!(
            message.contains("bad.txt")
                && message.contains("Frames[0]")
                && message.contains("3 numbers"),
            "{message}"
        );
        let mut zero = rest_frame(0.9);
        zero[12] = 0.0;
        let text = format!("{{\"Frames\": [{:?}]}}", zero.to_vec());
        let message = parse_deepmimic(&text, file).unwrap_err().to_string();
        assert!(
            message.contains("neck") && message.contains("non-zero"),
            "{message}"
        );
        let message = parse_deepmimic("{\"Frames\": []}", file)
            .unwrap_err()
            .to_string();
        assert!(message.contains("at least one frame"), "{message}");
        let message = parse_deepmimic("not json", file).unwrap_err().to_string();
        assert!(message.contains("DeepMimic JSON"), "{message}");
    }
}
