//! `pdhuman dollyzoom`: the paper's Sup. Mat. dolly-zoom table over a pose set
//! ([`dolly_zoom_pose_table`]) or on one standing body ([`dolly_zoom_table`]).
//!
//! The body stands in the zero pose with the arms lowered ([`ARM_LOWERING_DEG`] about the body's
//! forward axis at each shoulder, so they hang beside the torso instead of the T-pose). A camera
//! looks at the pelvis from the front at distance T_z, and its focal length grows with T_z so that
//! the body keeps its size in the 224x224 image (a dolly zoom): `f = FILL * 224 * T_z / height`,
//! the body's height spanning [`FILL`] of the frame at the pelvis depth.
//!
//! Reported per T_z: tau, the largest `T_z / z` over the visible surface, from a ray cast through
//! every pixel centre (and, for comparison, over all vertices); and the mean distance in pixels
//! between the weak-perspective image (exact at the pelvis depth: `f X / T_z`) and the perspective
//! image (`f X / Z`) of the 24 joints.

use pdhuman_body::{BodyModel, SmplParams};
use rayon::prelude::*;
use serde::Serialize;

use crate::error::CheckError;
use crate::raycast::{Intrinsics, RayCastError, RayCaster};

pub const IMAGE_PX: u32 = 224;
/// The near plane of the pose-set table, the default recipe's `camera.near_m`.
pub const NEAR_M: f64 = 0.01;
/// The fraction of the image height the body spans at the pelvis depth.
pub const FILL: f64 = 0.8;
/// Each arm is lowered this far from the T-pose, about the body's forward (+Z) axis.
pub const ARM_LOWERING_DEG: f64 = 70.0;
pub const DISTANCES_M: [f64; 9] = [0.5, 0.75, 1.0, 2.0, 4.0, 8.0, 12.0, 16.0, 20.0];
pub const PAPER_TAU: [f64; 9] = [3.06, 1.69, 1.41, 1.16, 1.07, 1.04, 1.02, 1.02, 1.01];
pub const PAPER_ERROR_PX: [f64; 9] = [30.56, 10.46, 7.38, 3.54, 1.76, 0.88, 0.59, 0.44, 0.35];

/// SMPL joints of the shoulders (`body_pose` rows are joint - 1).
const LEFT_SHOULDER: usize = 16;
const RIGHT_SHOULDER: usize = 17;

/// One row of the table.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DollyZoomRow {
    pub t_z_m: f64,
    pub fov_deg: f64,
    pub focal_px: f64,
    /// Largest `T_z / z` over the surface seen through the pixel centres.
    pub tau: f64,
    /// Largest `T_z / z` over all vertices.
    pub tau_vertices: f64,
    /// Mean |weak-perspective - perspective| over the 24 joints, in pixels of the 224 image.
    pub joint_error_px: f64,
    pub paper_tau: f64,
    pub paper_error_px: f64,
    /// Poses averaged in this row (1 for the standing table).
    pub poses: usize,
}

/// The standing pose: zero pose and shape, arms lowered beside the body.
pub fn standing_pose() -> SmplParams {
    let angle = ARM_LOWERING_DEG.to_radians();
    let mut params = SmplParams::default();
    // The left arm points along +X in the T-pose; a negative turn about +Z takes it toward -Y
    // (down), and the mirrored turn lowers the right arm.
    params.body_pose[LEFT_SHOULDER - 1] = [0.0, 0.0, -angle];
    params.body_pose[RIGHT_SHOULDER - 1] = [0.0, 0.0, angle];
    params
}

/// The table for `model` in [`standing_pose`].
pub fn dolly_zoom_table(model: &BodyModel) -> Result<Vec<DollyZoomRow>, CheckError> {
    let posed = model.forward(&standing_pose())?;
    DISTANCES_M
        .iter()
        .enumerate()
        .map(|(i, &t_z)| {
            let mut row = dolly_zoom_row(&posed.vertices, model.faces(), &posed.joints, t_z)
                .map_err(|source| CheckError::Mesh {
                    path: model.origin().into(),
                    source,
                })?;
            row.paper_tau = PAPER_TAU[i];
            row.paper_error_px = PAPER_ERROR_PX[i];
            Ok(row)
        })
        .collect()
}

/// The table averaged over a pose set, as the paper's was over CMU-MoSh: each pose (zero shape) is
/// turned about the vertical so that its heading faces the camera, keeping its tilt, and every
/// column is the mean over the poses at that T_z. A pose with a vertex nearer the camera than
/// [`NEAR_M`] at a T_z (the camera inside or against the body, which the generator rejects too)
/// is left out of that row; `poses` counts the rest.
pub fn dolly_zoom_pose_table(
    model: &BodyModel,
    poses: &[SmplParams],
) -> Result<Vec<DollyZoomRow>, CheckError> {
    let mut sums = vec![[0.0; 5]; DISTANCES_M.len()];
    let mut counts = vec![0usize; DISTANCES_M.len()];
    for pose in poses {
        let facing = SmplParams {
            global_orient: facing_camera(pose.global_orient),
            ..pose.clone()
        };
        let posed = model.forward(&facing)?;
        let pelvis_z = posed.joints[0][2];
        let reach = posed
            .vertices
            .iter()
            .map(|v| v[2] - pelvis_z)
            .fold(f64::NEG_INFINITY, f64::max);
        for (i, &t_z) in DISTANCES_M.iter().enumerate() {
            if t_z - reach < NEAR_M {
                continue;
            }
            counts[i] += 1;
            let row = dolly_zoom_row(&posed.vertices, model.faces(), &posed.joints, t_z).map_err(
                |source| CheckError::Mesh {
                    path: model.origin().into(),
                    source,
                },
            )?;
            let cells = [
                row.fov_deg,
                row.focal_px,
                row.tau,
                row.tau_vertices,
                row.joint_error_px,
            ];
            for (sum, cell) in sums[i].iter_mut().zip(cells) {
                *sum += cell;
            }
        }
    }
    Ok(DISTANCES_M
        .iter()
        .zip(&sums)
        .enumerate()
        .map(|(i, (&t_z, sum))| {
            let n = counts[i].max(1) as f64;
            DollyZoomRow {
                t_z_m: t_z,
                fov_deg: sum[0] / n,
                focal_px: sum[1] / n,
                tau: sum[2] / n,
                tau_vertices: sum[3] / n,
                joint_error_px: sum[4] / n,
                paper_tau: PAPER_TAU[i],
                paper_error_px: PAPER_ERROR_PX[i],
                poses: counts[i],
            }
        })
        .collect())
}

/// `global_orient` turned about the world's vertical so that the body's heading (its forward
/// axis, or for a body lying down its left axis turned onto forward) points at +Z.
pub fn facing_camera(global_orient: [f64; 3]) -> [f64; 3] {
    let orient = glam::DQuat::from_scaled_axis(glam::DVec3::from(global_orient));
    let (forward, left) = (orient * glam::DVec3::Z, orient * glam::DVec3::X);
    let heading = glam::DVec2::new(forward.x - left.z, forward.z + left.x);
    let yaw = heading.x.atan2(heading.y);
    (glam::DQuat::from_rotation_y(-yaw) * orient)
        .to_scaled_axis()
        .to_array()
}

/// One row for a body given in SMPL's world frame (Y up, facing +Z), seen from the front with the
/// pelvis (`joints[0]`) at depth `t_z`. The paper columns are left at 0.
pub fn dolly_zoom_row(
    vertices: &[[f64; 3]],
    faces: &[[u32; 3]],
    joints: &[[f64; 3]],
    t_z: f64,
) -> Result<DollyZoomRow, RayCastError> {
    let pelvis = joints[0];
    // Camera at pelvis + (0, 0, t_z) looking along -Z: x_cam = X, y_cam = -Y, z_cam = t_z - Z.
    let to_camera = |p: &[f64; 3]| {
        [
            p[0] - pelvis[0],
            -(p[1] - pelvis[1]),
            t_z - (p[2] - pelvis[2]),
        ]
    };
    let (lo, hi) = vertices
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v[1]), hi.max(v[1]))
        });
    let height = hi - lo;
    let focal = FILL * f64::from(IMAGE_PX) * t_z / height;
    let centre = f64::from(IMAGE_PX) / 2.0;
    let k = Intrinsics {
        fx: focal,
        fy: focal,
        cx: centre,
        cy: centre,
    };

    let camera_vertices: Vec<[f64; 3]> = vertices.iter().map(to_camera).collect();
    let as_f32: Vec<[f32; 3]> = camera_vertices
        .iter()
        .map(|v| v.map(|c| c as f32))
        .collect();
    let caster = RayCaster::new(&as_f32, faces)?;
    let nearest = (0..IMAGE_PX)
        .into_par_iter()
        .map(|row| {
            (0..IMAGE_PX)
                .filter_map(|col| caster.cast_pixel(&k, col, row))
                .map(|h| h.z)
                .fold(f64::INFINITY, f64::min)
        })
        .reduce(|| f64::INFINITY, f64::min);
    let tau = if nearest.is_finite() {
        t_z / nearest
    } else {
        0.0
    };
    let tau_vertices = camera_vertices
        .iter()
        .filter(|v| v[2] > 0.0)
        .map(|v| t_z / v[2])
        .fold(0.0, f64::max);

    let errors: Vec<f64> = joints
        .iter()
        .map(|j| {
            let p = to_camera(j);
            let weak = [focal * p[0] / t_z, focal * p[1] / t_z];
            let persp = [focal * p[0] / p[2], focal * p[1] / p[2]];
            ((weak[0] - persp[0]).powi(2) + (weak[1] - persp[1]).powi(2)).sqrt()
        })
        .collect();
    Ok(DollyZoomRow {
        t_z_m: t_z,
        fov_deg: 2.0 * (centre / focal).atan().to_degrees(),
        focal_px: focal,
        tau,
        tau_vertices,
        joint_error_px: errors.iter().sum::<f64>() / errors.len().max(1) as f64,
        paper_tau: 0.0,
        paper_error_px: 0.0,
        poses: 1,
    })
}

/// The pose-set table as text, ours beside the paper's; `poses` says what was averaged.
pub fn pose_set_text(rows: &[DollyZoomRow], poses: &str) -> String {
    let mut out = format!(
        "dolly zoom over {poses}, each turned to face the camera, {IMAGE_PX}x{IMAGE_PX}, body height = {FILL} of the frame at the pelvis depth\n\
         means over the poses; tau: max T_z/z over the ray-cast visible surface; error: mean |weak - perspective| of the 24 joints (px)\n\
         (a pose with a vertex within {NEAR_M} m of the camera is left out of that row)\n\
         {:>6} {:>6} {:>8} {}\n",
        "T_z m", "poses", "FoV deg", TAU_AND_ERROR_HEADER
    );
    for r in rows {
        out.push_str(&format!(
            "{:>6.2} {:>6} {:>8.2} {}\n",
            r.t_z_m,
            r.poses,
            r.fov_deg,
            tau_and_error_cells(r)
        ));
    }
    out
}

/// The table as text, ours beside the paper's.
pub fn to_text(rows: &[DollyZoomRow]) -> String {
    let mut out = format!(
        "dolly zoom, {IMAGE_PX}x{IMAGE_PX}, body height = {FILL} of the frame at the pelvis depth, arms lowered {ARM_LOWERING_DEG} deg\n\
         tau: max T_z/z over the ray-cast visible surface; error: mean |weak - perspective| of the 24 joints (px)\n\
         {:>6} {:>8} {:>9} {}\n",
        "T_z m", "FoV deg", "f px", TAU_AND_ERROR_HEADER
    );
    for r in rows {
        out.push_str(&format!(
            "{:>6.2} {:>8.2} {:>9.2} {}\n",
            r.t_z_m,
            r.fov_deg,
            r.focal_px,
            tau_and_error_cells(r)
        ));
    }
    out
}

/// The columns both tables end with: our tau beside the paper's, tau over every vertex, our
/// joint error beside the paper's.
const TAU_AND_ERROR_HEADER: &str = "    tau    paper  tau verts    error px   paper px";

fn tau_and_error_cells(r: &DollyZoomRow) -> String {
    format!(
        "{:>7.3} {:>8.2} {:>10.3} {:>11.3} {:>10.2}",
        r.tau, r.paper_tau, r.tau_vertices, r.joint_error_px, r.paper_error_px
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use pdhuman_body::NUM_BODY_JOINTS;
    use pdhuman_testkit::{add_vertex, marker_parts};

    /// A flat body: a 6x8 grid in the plane z = 0, each joint regressed from one vertex and
    /// every vertex skinned to one joint, so any pose that turns about Z keeps it flat.
    fn planar_model() -> BodyModel {
        let (nx, ny) = (6usize, 8usize);
        let grid: Vec<[f64; 3]> = (0..nx * ny)
            .map(|i| {
                [
                    0.1 * (i % nx) as f64 - 0.25,
                    0.2 * (i / nx) as f64 - 0.7,
                    0.0,
                ]
            })
            .collect();
        let markers = std::array::from_fn(|j| grid[j]);
        let mut parts = marker_parts(&markers, 1, false);
        for (v, &location) in grid.iter().enumerate().skip(NUM_BODY_JOINTS) {
            add_vertex(&mut parts, location, &[(v % NUM_BODY_JOINTS, 1.0)]);
        }
        for y in 0..ny - 1 {
            for x in 0..nx - 1 {
                let i = (y * nx + x) as u32;
                let n = nx as u32;
                parts.faces.push([i, i + 1, i + n + 1]);
                parts.faces.push([i, i + n + 1, i + n]);
            }
        }
        BodyModel::from_parts("planar test body", parts).unwrap()
    }

    #[test]
    fn a_planar_body_has_tau_one_and_no_weak_perspective_error() {
        let rows = dolly_zoom_table(&planar_model()).unwrap();
        assert_eq!(rows.len(), DISTANCES_M.len());
        for r in &rows {
            assert!((r.tau - 1.0).abs() < 1e-6, "{r:?}");
            assert!((r.tau_vertices - 1.0).abs() < 1e-12, "{r:?}");
            assert!(r.joint_error_px < 1e-9, "{r:?}");
        }
        // The dolly zoom keeps f / T_z fixed: the FoV narrows as the camera backs away.
        assert!((rows[0].focal_px / 0.5 - rows[8].focal_px / 20.0).abs() < 1e-9);
        assert!(rows[0].fov_deg > rows[8].fov_deg);
        assert_eq!((rows[0].paper_tau, rows[8].paper_error_px), (3.06, 0.35));
    }

    #[test]
    fn the_pose_set_table_is_the_mean_of_the_poses_tables_facing_the_camera() {
        let model = planar_model();
        // Turned about the vertical by 90 degrees, the flat body would be seen edge-on; facing
        // the camera it is flat again: tau 1 and no error, like the unturned one.
        let turned = SmplParams {
            global_orient: [0.0, std::f64::consts::FRAC_PI_2, 0.0],
            ..SmplParams::default()
        };
        let rows = dolly_zoom_pose_table(&model, &[SmplParams::default(), turned]).unwrap();
        for r in &rows {
            assert!(
                (r.tau - 1.0).abs() < 1e-6 && r.joint_error_px < 1e-9,
                "{r:?}"
            );
        }
        assert_eq!(rows[0].paper_tau, 3.06);
        // Tipped forward 20 degrees (kept: only the heading is removed), the body's top comes
        // nearer the camera: every row's tau is that single pose's.
        let tipped = SmplParams {
            global_orient: [0.35, 0.7, 0.0],
            ..SmplParams::default()
        };
        let mean = dolly_zoom_pose_table(&model, &[tipped.clone(), tipped.clone()]).unwrap();
        let upright_tip = SmplParams {
            global_orient: facing_camera(tipped.global_orient),
            ..tipped
        };
        let single = dolly_zoom_table_of(&model, &upright_tip);
        for (m, s) in mean.iter().zip(&single) {
            assert!(
                (m.tau - s.tau).abs() < 1e-12 && m.tau > 1.01,
                "{m:?} vs {s:?}"
            );
        }
        let q = glam::DQuat::from_scaled_axis(glam::DVec3::from(upright_tip.global_orient));
        // The heading (forward, and left turned onto forward) points at the camera, +Z.
        let (forward, left) = (q * glam::DVec3::Z, q * glam::DVec3::X);
        let heading = (forward.x - left.z, forward.z + left.x);
        assert!(heading.0.abs() < 1e-12 && heading.1 > 1.0, "{heading:?}");
    }

    fn dolly_zoom_table_of(model: &BodyModel, pose: &SmplParams) -> Vec<DollyZoomRow> {
        let posed = model.forward(pose).unwrap();
        DISTANCES_M
            .iter()
            .map(|&t_z| dolly_zoom_row(&posed.vertices, model.faces(), &posed.joints, t_z).unwrap())
            .collect()
    }

    #[test]
    fn a_point_nearer_than_the_pelvis_gives_the_closed_form_tau_and_error() {
        // A triangle facing the camera 0.25 m in front of the pelvis plane, and joints: the pelvis
        // at the origin and one joint 0.25 m nearer, 0.3 m to the side.
        let vertices = [[-1.0, -1.0, 0.25], [1.0, -1.0, 0.25], [0.0, 1.5, 0.25]];
        let joints = [[0.0, 0.0, 0.0], [0.3, 0.0, 0.25]];
        let t_z = 1.0;
        let row = dolly_zoom_row(&vertices, &[[0, 1, 2]], &joints, t_z).unwrap();
        assert!((row.tau - 1.0 / 0.75).abs() < 1e-6, "{row:?}");
        let f = FILL * 224.0 * t_z / 2.5;
        // Joint 1: weak f*0.3/1, perspective f*0.3/0.75; the pelvis has no error.
        let expected = (f * 0.3 / 0.75 - f * 0.3) / 2.0;
        assert!(
            (row.joint_error_px - expected).abs() < 1e-9,
            "{} vs {expected}",
            row.joint_error_px
        );
    }
}
