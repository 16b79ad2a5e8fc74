//! Forward kinematics of the 24 joints for tests: posed joint positions from a rest skeleton, the
//! textbook recursion `G_j = G_parent R_j`, `p_j = p_parent + G_parent (rest_j - rest_parent)`.

use std::path::Path;
use std::process::Command;

use glam::DVec3;

use crate::joints::{NUM_JOINTS, PARENTS};
use crate::library::SmplPose;
use crate::rotation::{IDENTITY, Mat3, apply, from_axis_angle, mul};

/// Global rotations of all 24 joints.
pub(crate) fn global_rotations(pose: &SmplPose) -> [Mat3; NUM_JOINTS] {
    let mut global = [IDENTITY; NUM_JOINTS];
    for j in 0..NUM_JOINTS {
        let local = if j == 0 {
            from_axis_angle(pose.global_orient)
        } else {
            from_axis_angle(pose.body_pose[j - 1])
        };
        global[j] = match PARENTS[j] {
            Some(p) => mul(&global[p], &local),
            None => local,
        };
    }
    global
}

/// Posed joint positions, pelvis at the origin.
pub(crate) fn posed_joints(
    rest: &[[f64; 3]; NUM_JOINTS],
    pose: &SmplPose,
) -> [[f64; 3]; NUM_JOINTS] {
    let global = global_rotations(pose);
    let mut out = [[0.0; 3]; NUM_JOINTS];
    for j in 1..NUM_JOINTS {
        if let Some(p) = PARENTS[j] {
            let bone = apply(
                &global[p],
                (DVec3::from(rest[j]) - DVec3::from(rest[p])).to_array(),
            );
            out[j] = [0, 1, 2].map(|i| out[p][i] + bone[i]);
        }
    }
    out
}

/// Runs python3 with numpy: `arrays` is Python code defining a dict `d` of arrays; it is saved
/// with `np.savez`, the way AMASS files are written.
pub(crate) fn write_npz(path: &Path, arrays: &str) {
    let script = format!(
        "import numpy as np\nfrom math import *\n{arrays}\nnp.savez({:?}, **d)\n",
        path.display().to_string()
    );
    let out = Command::new("python3")
        .arg("-c")
        .arg(&script)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}
