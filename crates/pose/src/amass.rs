//! AMASS-style `.npz` motion files: `poses` (T, 72) SMPL, (T, 156) SMPL-H or (T, 165) SMPL-X
//! axis-angle, plus optional `trans` (T, 3), `betas` (N,) and `mocap_framerate` (scalar).
//!
//! AMASS is Z-up; SMPL's frame (ours) is Y-up. The world rotation between them is
//! `C = Rx(-90°)`: `(x, y, z)_amass -> (x, z, -y)_smpl`, so AMASS +Z (up) becomes +Y and AMASS +Y
//! becomes -Z. Only the global orientation and the translation live in the world frame: the
//! orientation becomes `C · R_global`, the translation `C · trans`; body joints are relative to their
//! parents and stay as they are.

use std::path::{Path, PathBuf};

use pdhuman_pyio::{NpyArray, NpzReader, Origin};

use crate::error::PoseError;
use crate::joints::NUM_BODY_POSE_JOINTS;
use crate::library::{MotionFrame, SmplPose};
use crate::rotation::{Mat3, apply, from_axis_angle, mul, to_axis_angle};

/// AMASS (Z-up) world coordinates to SMPL (Y-up) world coordinates.
pub const Z_UP_TO_Y_UP: Mat3 = [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]];

/// The frames of one AMASS file, converted to SMPL's Y-up frame.
#[derive(Debug, Clone)]
pub struct AmassMotion {
    pub file: PathBuf,
    /// Every `stride`-th frame, starting at frame 0, with its index in the file.
    pub frames: Vec<MotionFrame>,
    /// Root translation of each kept frame in Y-up metres, when the file has `trans`. This is
    /// `C · trans`: it moves the pelvis along the right path, offset by the constant `C·J0 - J0`
    /// (J0 the model's rest pelvis), which only matters if translations are mixed with other sources.
    pub trans: Option<Vec<[f64; 3]>>,
    pub betas: Vec<f64>,
    /// `mocap_framerate` (or SMPL-X's `mocap_frame_rate`), frames per second.
    pub framerate: Option<f64>,
}

/// Loads an AMASS-style `.npz`, keeping frames `0, stride, 2·stride, ...`.
pub fn load_amass(path: impl AsRef<Path>, stride: usize) -> Result<AmassMotion, PoseError> {
    let path = path.as_ref();
    let invalid = |what: &str, expected: String, found: String| PoseError::Motion {
        file: path.to_path_buf(),
        what: what.to_string(),
        expected,
        found,
    };
    if stride == 0 {
        return Err(invalid("frame stride", "at least 1".into(), "0".into()));
    }
    let mut npz = NpzReader::open(path)?;

    let poses = npz.get("poses")?;
    let (frames_total, width) = match *poses.shape() {
        [t, w] if matches!(w, 72 | 156 | 165) => (t, w),
        _ => {
            return Err(invalid(
                "key \"poses\"",
                "shape (T, 72) for SMPL, (T, 156) for SMPL-H or (T, 165) for SMPL-X".into(),
                format!("shape {:?}", poses.shape()),
            ));
        }
    };
    if frames_total == 0 {
        return Err(invalid(
            "key \"poses\"",
            "at least one frame".into(),
            "0 frames".into(),
        ));
    }
    let values = finite_values(path, "poses", &poses, width)?;
    // SMPL-H and SMPL-X share SMPL's first 22 joints; SMPL's two hand joints then stay at zero.
    let body_joints_in_file = if width == 72 {
        NUM_BODY_POSE_JOINTS
    } else {
        21
    };

    let trans = if npz.contains("trans") {
        let array = npz.get("trans")?;
        if array.shape() != [frames_total, 3] {
            return Err(invalid(
                "key \"trans\"",
                format!("shape ({frames_total}, 3), one row per frame of \"poses\""),
                format!("shape {:?}", array.shape()),
            ));
        }
        Some(finite_values(path, "trans", &array, 3)?)
    } else {
        None
    };
    let betas = if npz.contains("betas") {
        let array = npz.get("betas")?;
        if array.shape().len() != 1 {
            return Err(invalid(
                "key \"betas\"",
                "a 1-D array".into(),
                format!("shape {:?}", array.shape()),
            ));
        }
        let n = array.len();
        finite_values(path, "betas", &array, n.max(1))?
    } else {
        Vec::new()
    };
    let framerate = ["mocap_framerate", "mocap_frame_rate"]
        .into_iter()
        .find(|key| npz.contains(key))
        .map(|key| -> Result<f64, PoseError> {
            let array = npz.get(key)?;
            let values = array
                .to_f64()
                .map_err(|e| e.at(&Origin::member(path, key)))?;
            let value = match values.as_slice() {
                [v] if v.is_finite() && *v > 0.0 => *v,
                other => {
                    return Err(invalid(
                        &format!("key {key:?}"),
                        "one positive frame rate".into(),
                        format!("{other:?} (shape {:?})", array.shape()),
                    ));
                }
            };
            Ok(value)
        })
        .transpose()?;

    let kept: Vec<usize> = (0..frames_total).step_by(stride).collect();
    let frames = kept
        .iter()
        .map(|&t| {
            let row = &values[t * width..(t + 1) * width];
            let global = mul(&Z_UP_TO_Y_UP, &from_axis_angle([row[0], row[1], row[2]]));
            let mut body_pose = [[0.0; 3]; NUM_BODY_POSE_JOINTS];
            for (slot, rotation) in body_pose.iter_mut().take(body_joints_in_file).enumerate() {
                let c = 3 + 3 * slot;
                *rotation = [row[c], row[c + 1], row[c + 2]];
            }
            MotionFrame {
                frame: t,
                pose: SmplPose {
                    global_orient: to_axis_angle(&global),
                    body_pose,
                },
            }
        })
        .collect();
    let trans = trans.map(|values| {
        kept.iter()
            .map(|&t| {
                apply(
                    &Z_UP_TO_Y_UP,
                    [values[3 * t], values[3 * t + 1], values[3 * t + 2]],
                )
            })
            .collect()
    });
    Ok(AmassMotion {
        file: path.to_path_buf(),
        frames,
        trans,
        betas,
        framerate,
    })
}

/// The array as f64 in C order, rejecting NaN and infinities with the frame (row) and column.
fn finite_values(
    path: &Path,
    key: &str,
    array: &NpyArray,
    row_width: usize,
) -> Result<Vec<f64>, PoseError> {
    let values = array
        .to_f64()
        .map_err(|e| e.at(&Origin::member(path, key)))?;
    if let Some(i) = values.iter().position(|v| !v.is_finite()) {
        return Err(PoseError::Motion {
            file: path.to_path_buf(),
            what: format!("key {key:?}"),
            expected: "finite numbers".into(),
            found: format!(
                "{} at row {}, column {}",
                values[i],
                i / row_width,
                i % row_width
            ),
        });
    }
    Ok(values)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::write_npz;

    /// Python helpers: quaternion product and rotation vector, independent of the crate's code.
    const QUAT: &str = "
def qmul(a, b):
    w1, x1, y1, z1 = a; w2, x2, y2, z2 = b
    return (w1*w2-x1*x2-y1*y2-z1*z2, w1*x2+x1*w2+y1*z2-z1*y2, w1*y2-x1*z2+y1*w2+z1*x2, w1*z2+x1*y2-y1*x2+z1*w2)
def q(axis, deg):
    h = radians(deg) / 2
    return (cos(h),) + tuple(sin(h) * a for a in axis)
def rotvec(qq):
    w, v = qq[0], np.array(qq[1:])
    s = np.linalg.norm(v)
    return v / s * 2 * atan2(s, w) if s > 1e-12 else v * 0
";

    #[test]
    fn smplh_file_converts_z_up_orientation_and_keeps_body_joints() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("walk_poses.npz");
        write_npz(
            &path,
            &format!(
                "{QUAT}
T = 5
poses = np.zeros((T, 156))
# Frame t: standing in AMASS (+90 deg about X puts SMPL's +Y onto Z-up), turned 30*t deg about up.
for t in range(T):
    poses[t, :3] = rotvec(qmul(q((0, 0, 1), 30 * t), q((1, 0, 0), 90)))
poses[:, 3:66] = np.arange(63) * 0.01
poses[:, 66:] = 7.0
d = dict(poses=poses, trans=np.tile([1.0, 2.0, 3.0], (T, 1)), betas=np.arange(16.0),
         mocap_framerate=np.array(120.0), gender=np.array('neutral'))"
            ),
        );
        let motion = load_amass(&path, 2).unwrap();
        assert_eq!(
            motion.frames.iter().map(|f| f.frame).collect::<Vec<_>>(),
            [0, 2, 4]
        );
        assert_eq!(motion.framerate, Some(120.0));
        assert_eq!(motion.betas.len(), 16);
        // AMASS +Y becomes SMPL -Z and +Z becomes +Y: (1, 2, 3) -> (1, 3, -2).
        assert_eq!(motion.trans.as_ref().unwrap()[1], [1.0, 3.0, -2.0]);
        for f in &motion.frames {
            // Standing upright, turned 30*t degrees about SMPL's up axis (+Y).
            let expected_y = (30.0 * f.frame as f64).to_radians();
            let g = f.pose.global_orient;
            assert!(g[0].abs() < 1e-9 && g[2].abs() < 1e-9, "{g:?}");
            assert!((g[1] - expected_y).abs() < 1e-9, "{g:?} vs {expected_y}");
            for slot in 0..21 {
                for k in 0..3 {
                    assert!(
                        (f.pose.body_pose[slot][k] - (3 * slot + k) as f64 * 0.01).abs() < 1e-12
                    );
                }
            }
            // SMPL-H hand columns are not SMPL's hand joints: those stay at zero.
            assert_eq!(f.pose.body_pose[21], [0.0; 3]);
            assert_eq!(f.pose.body_pose[22], [0.0; 3]);
        }
    }

    #[test]
    fn smpl_72_file_keeps_all_23_body_joints() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("smpl.npz");
        write_npz(
            &path,
            "poses = np.zeros((2, 72), dtype=np.float32); poses[:, 3:] = 0.5\nd = dict(poses=poses)",
        );
        let motion = load_amass(&path, 1).unwrap();
        assert_eq!(motion.frames.len(), 2);
        assert_eq!(motion.frames[1].pose.body_pose[22], [0.5; 3]);
        // Zero AMASS orientation (lying along Z-up's Y axis) becomes -90 deg about X in Y-up.
        let g = motion.frames[0].pose.global_orient;
        assert!(
            (g[0] + std::f64::consts::FRAC_PI_2).abs() < 1e-12 && g[1] == 0.0,
            "{g:?}"
        );
        assert!(motion.trans.is_none() && motion.framerate.is_none());
    }

    #[test]
    fn malformed_files_name_the_file_and_key() {
        let dir = tempfile::tempdir().unwrap();
        let cases = [
            (
                "shape.npz",
                "d = dict(poses=np.zeros((4, 70)))",
                vec!["shape.npz", "\"poses\"", "(T, 156)", "[4, 70]"],
            ),
            (
                "nan.npz",
                "p = np.zeros((4, 156)); p[3, 10] = np.nan\nd = dict(poses=p)",
                vec!["nan.npz", "\"poses\"", "finite", "row 3, column 10"],
            ),
            (
                "empty.npz",
                "d = dict(poses=np.zeros((0, 156)))",
                vec!["empty.npz", "\"poses\"", "0 frames"],
            ),
            (
                "nokey.npz",
                "d = dict(trans=np.zeros((4, 3)))",
                vec!["nokey.npz", "\"poses\"", "trans"],
            ),
            (
                "trans.npz",
                "d = dict(poses=np.zeros((4, 156)), trans=np.zeros((3, 3)))",
                vec!["trans.npz", "\"trans\"", "(4, 3)", "[3, 3]"],
            ),
            (
                "rate.npz",
                "d = dict(poses=np.zeros((4, 156)), mocap_framerate=np.array(-1.0))",
                vec!["rate.npz", "mocap_framerate", "positive"],
            ),
        ];
        for (name, arrays, needles) in cases {
            let path = dir.path().join(name);
            write_npz(&path, arrays);
            let message = load_amass(&path, 1).unwrap_err().to_string();
            for needle in needles {
                assert!(
                    message.contains(needle),
                    "{name}: {message:?} lacks {needle:?}"
                );
            }
        }
        let path = dir.path().join("shape.npz");
        let message = load_amass(&path, 0).unwrap_err().to_string();
        assert!(
            message.contains("shape.npz") && message.contains("frame stride"),
            "{message}"
        );
    }
}
