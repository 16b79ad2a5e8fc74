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
use crate::joints::NUM_BODY_JOINTS;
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
    let body_joints_in_file = if width == 72 { NUM_BODY_JOINTS } else { 21 };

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
            let mut body_pose = [[0.0; 3]; NUM_BODY_JOINTS];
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
