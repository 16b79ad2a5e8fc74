//! From Anny to SMPL's conventions: the frame, the T-pose, the 24 joints and the skinning segments.

use nalgebra::{Matrix3, Matrix4, Rotation3, Vector3};
use pdhuman_body::{NUM_BODY_JOINTS, SMPL_PARENTS};

use crate::anny::{AnnyModel, RestBody};
use crate::error::OpenBodyError;

/// The Anny bone whose head is each SMPL joint, in SMPL's joint order.
///
/// Spine: Anny's heads above the pelvis are spine04 8.6 cm, spine03 16 cm, spine02 25 cm, spine01 39 cm;
/// SMPL's spine1/2/3 sit about 11, 25 and 30 cm above its pelvis, and SMPL's neck and collars hang off
/// spine3 as Anny's hang off spine01. Feet: the middle toe's base (the ball of the foot). Hands: the
/// middle finger's knuckle, where SMPL's hand joint is.
pub const JOINT_BONES: [&str; NUM_BODY_JOINTS] = [
    "root",
    "upperleg01.L",
    "upperleg01.R",
    "spine04",
    "lowerleg01.L",
    "lowerleg01.R",
    "spine02",
    "foot.L",
    "foot.R",
    "spine01",
    "toe3-1.L",
    "toe3-1.R",
    "neck01",
    "clavicle.L",
    "clavicle.R",
    "head",
    "upperarm01.L",
    "upperarm01.R",
    "lowerarm01.L",
    "lowerarm01.R",
    "wrist.L",
    "wrist.R",
    "finger3-1.L",
    "finger3-1.R",
];

/// The SMPL joint whose rotation moves Anny bone `label`: the joint at the start of the body segment the
/// bone lies in. `None` for a bone this table does not know.
pub fn smpl_segment(label: &str) -> Option<usize> {
    let (base, side) = match (label.strip_suffix(".L"), label.strip_suffix(".R")) {
        (Some(base), _) => (base, Some(0)),
        (_, Some(base)) => (base, Some(1)),
        _ => (label, None),
    };
    // Left joints have odd-looking but fixed offsets in SMPL's order; the right one is the next index.
    let sided = |left: usize| side.map(|s| left + s);
    let starts = |prefix: &str| base.starts_with(prefix);
    match (base, side) {
        ("root" | "spine05", None) | ("pelvis", Some(_)) => Some(0),
        ("upperleg01" | "upperleg02", _) => sided(1),
        ("spine04" | "spine03", None) => Some(3),
        ("lowerleg01" | "lowerleg02", _) => sided(4),
        ("spine02", None) => Some(6),
        ("foot", _) => sided(7),
        ("spine01", None) => Some(9),
        _ if starts("toe") => sided(10),
        ("neck01" | "neck02" | "neck03", None) => Some(12),
        ("clavicle" | "shoulder01", _) => sided(13),
        ("head", None) | ("eye", Some(_)) => Some(15),
        ("upperarm01" | "upperarm02", _) => sided(16),
        ("lowerarm01" | "lowerarm02", _) => sided(18),
        ("wrist", _) => sided(20),
        _ if starts("metacarpal") => sided(20),
        _ if starts("finger") => sided(22),
        _ => None,
    }
}

/// The SMPL segment of every bone of `model`, or an error naming the first unknown bone.
pub fn bone_segments(model: &AnnyModel) -> Result<Vec<usize>, OpenBodyError> {
    model
        .rig
        .labels
        .iter()
        .map(|label| {
            smpl_segment(label).ok_or_else(|| OpenBodyError::Argument {
                what: "anny bone to SMPL segment table",
                expected: "a segment for every bone".into(),
                found: format!("no entry for {label}"),
            })
        })
        .collect()
}

/// Anny's frame (Z up, facing -Y, left at +X) to SMPL's (Y up, facing +Z, left at +X): a proper rotation.
pub fn to_smpl(p: &Vector3<f64>) -> [f64; 3] {
    [p.x, p.z, -p.y]
}

/// Where each arm segment starts and which bone ends it: upper arm (shoulder to elbow), forearm (elbow
/// to wrist), hand (wrist to the middle knuckle).
const ARM_SEGMENTS: [(&str, &str); 3] = [
    ("upperarm01", "lowerarm01"),
    ("lowerarm01", "wrist"),
    ("wrist", "finger3-1"),
];

/// `local-ref` deltas that turn Anny's A-pose into SMPL's T-pose for the body `rest`: each arm segment
/// is rotated, by the smallest rotation, to point straight out along +X (left) or -X (right), so the
/// whole arm lies on one horizontal line from the shoulder. All other bones keep the identity.
pub fn tpose_deltas(
    model: &AnnyModel,
    rest: &RestBody,
) -> Result<Vec<Matrix4<f64>>, OpenBodyError> {
    let mut deltas = model.identity_pose();
    let reference = model.reference_orientations();
    for (side, outward) in [("L", Vector3::x()), ("R", -Vector3::x())] {
        for (start, end) in ARM_SEGMENTS {
            let bone = model.bone(&format!("{start}.{side}"))?;
            let end = model.bone(&format!("{end}.{side}"))?;
            let frames = model.bone_frames(rest, &deltas)?;
            let direction = translation(&frames[end]) - translation(&frames[bone]);
            // A delta acts in the frame its ancestors' deltas leave behind: W_j = (D_0 ... D_j) U_j.
            let inherited: Matrix3<f64> = rotation(&frames[bone]) * reference[bone].transpose();
            let local_from = inherited.transpose() * direction;
            let local_to = inherited.transpose() * outward;
            let turn = Rotation3::rotation_between(&local_from, &local_to).ok_or_else(|| {
                OpenBodyError::Numerical {
                    what: format!("T-pose of {start}.{side}"),
                    detail: format!("the segment points straight inward ({direction:?})"),
                }
            })?;
            deltas[bone]
                .fixed_view_mut::<3, 3>(0, 0)
                .copy_from(turn.matrix());
        }
    }
    Ok(deltas)
}

pub fn translation(m: &Matrix4<f64>) -> Vector3<f64> {
    m.fixed_view::<3, 1>(0, 3).into_owned()
}

fn rotation(m: &Matrix4<f64>) -> Matrix3<f64> {
    m.fixed_view::<3, 3>(0, 0).into_owned()
}

/// Anny's per-bone skinning weights summed per SMPL segment.
pub fn merge_weights(
    bone_weights: &[Vec<(u8, f64)>],
    segments: &[usize],
) -> Vec<[f64; NUM_BODY_JOINTS]> {
    bone_weights
        .iter()
        .map(|weights| {
            let mut merged = [0.0; NUM_BODY_JOINTS];
            for &(bone, w) in weights {
                merged[segments[bone as usize]] += w;
            }
            merged
        })
        .collect()
}

/// The SMPL joints of a posed Anny body: the posed heads of [`JOINT_BONES`], in SMPL's frame.
pub fn smpl_joints(
    frames: &[Matrix4<f64>],
    joint_bones: &[usize; NUM_BODY_JOINTS],
) -> [[f64; 3]; NUM_BODY_JOINTS] {
    joint_bones.map(|b| to_smpl(&translation(&frames[b])))
}

/// Indices of [`JOINT_BONES`] in `model`.
pub fn joint_bone_indices(model: &AnnyModel) -> Result<[usize; NUM_BODY_JOINTS], OpenBodyError> {
    let mut indices = [0; NUM_BODY_JOINTS];
    for (index, label) in indices.iter_mut().zip(JOINT_BONES) {
        *index = model.bone(label)?;
    }
    Ok(indices)
}

/// SMPL's children of each joint.
pub fn smpl_children(joint: usize) -> impl Iterator<Item = usize> {
    (0..NUM_BODY_JOINTS).filter(move |&j| SMPL_PARENTS[j] == Some(joint))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_joint_bone_starts_its_own_segment() {
        for (joint, bone) in JOINT_BONES.iter().enumerate() {
            assert_eq!(smpl_segment(bone), Some(joint), "{bone}");
        }
    }

    #[test]
    fn segments_follow_sides_and_the_hand_split() {
        assert_eq!(smpl_segment("pelvis.R"), Some(0));
        assert_eq!(smpl_segment("toe5-3.R"), Some(11));
        assert_eq!(smpl_segment("metacarpal4.L"), Some(20));
        assert_eq!(smpl_segment("finger1-1.R"), Some(23));
        assert_eq!(smpl_segment("shoulder01.R"), Some(14));
        assert_eq!(smpl_segment("eye.L"), Some(15));
        assert_eq!(smpl_segment("spine03"), Some(3));
        assert_eq!(smpl_segment("upperarm01"), None, "arm bones need a side");
        assert_eq!(smpl_segment("tongue01"), None);
    }

    #[test]
    fn frame_map_is_a_proper_rotation_to_y_up_facing_plus_z() {
        let m = Matrix3::new(1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, -1.0, 0.0);
        let p = Vector3::new(0.3, -0.2, 1.7);
        assert_eq!(to_smpl(&p), <[f64; 3]>::from(m * p));
        assert_eq!(m.determinant(), 1.0);
        // Anny's up (+Z) becomes +Y, its forward (-Y) becomes +Z.
        assert_eq!(to_smpl(&Vector3::z()), [0.0, 1.0, 0.0]);
        assert_eq!(to_smpl(&-Vector3::y()), [0.0, 0.0, 1.0]);
    }

    #[test]
    fn merged_weights_sum_per_segment() {
        let merged = merge_weights(&[vec![(0, 0.25), (1, 0.25), (2, 0.5)]], &[0, 0, 3]);
        assert_eq!(merged[0][0], 0.5);
        assert_eq!(merged[0][3], 0.5);
    }
}
