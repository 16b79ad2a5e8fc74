//! Pose statistics of a dataset's records: how many distinct poses a split holds, and the reach
//! (how far the body's nearest vertex stands in front of the pelvis along the camera's axis),
//! which sets tau at a given T_z (docs/POSES.md, "Reach and diversity").

use std::collections::BTreeMap;

use serde::Serialize;

use crate::record::SampleRecord;

/// How many samples the distinct-pose count looks at (the first of the split).
pub const DISTINCT_POSE_SAMPLES: usize = 2000;
/// Two poses whose root-aligned joints are this close on average (metres per joint) are one.
pub const DISTINCT_POSE_RADIUS_M: f64 = 0.10;

/// The pose figures of one split.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PoseStats {
    /// Samples the distinct count looked at (at most [`DISTINCT_POSE_SAMPLES`]).
    pub samples: usize,
    /// Greedy clusters at [`DISTINCT_POSE_RADIUS_M`] over those samples.
    pub distinct_poses: usize,
    /// Reach over every record of the split, all pose sources together, then per source kind
    /// (`library`, `deepmimic`, ...: the `pose_source` before its `:`).
    pub reach: BTreeMap<String, Reach>,
}

/// Quantiles of the reach, metres.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Reach {
    pub samples: usize,
    pub mean_m: f64,
    pub p10_m: f64,
    pub p50_m: f64,
    pub p90_m: f64,
}

/// How far the record's nearest vertex stands in front of its pelvis along the camera's axis.
pub fn reach_m(record: &SampleRecord) -> f64 {
    record.pelvis_cam[2] - record.min_depth_m
}

/// The record's 24 joints in the body's own upright frame ([`upright_joints`]).
pub fn root_aligned_joints(record: &SampleRecord) -> Vec<[f64; 3]> {
    upright_joints(
        &record.joints3d_cam,
        &record.camera.r,
        record.camera.t,
        record.body.global_orient_world,
    )
}

/// Camera-frame joints back in the world frame (`X_world = Rᵀ (X_cam - t)`), the pelvis (the
/// first joint) at the origin, and turned about the world's up axis so that the body's heading
/// (from its world orientation `global_orient_world`) is +Z. Tilt is kept (lying and standing
/// differ), heading is not (a walk seen from any side is the same pose).
pub fn upright_joints(
    joints_cam: &[[f64; 3]],
    r: &[[f64; 3]; 3],
    t: [f64; 3],
    global_orient_world: [f64; 3],
) -> Vec<[f64; 3]> {
    let world: Vec<[f64; 3]> = joints_cam
        .iter()
        .map(|j| {
            let d = [j[0] - t[0], j[1] - t[1], j[2] - t[2]];
            [0, 1, 2].map(|c| r[0][c] * d[0] + r[1][c] * d[1] + r[2][c] * d[2])
        })
        .collect();
    let Some(pelvis) = world.first().copied() else {
        return world;
    };
    let orient = rotation(global_orient_world);
    // The heading from the pelvis's forward (+Z) and left (+X, turned onto forward) axes, so it
    // stays defined for a body lying down (forward vertical) or upside down on its side.
    let (forward, left) = ([orient[0][2], orient[2][2]], [orient[0][0], orient[2][0]]);
    let heading = [forward[0] - left[1], forward[1] + left[0]];
    let yaw = heading[0].atan2(heading[1]);
    let (s, c) = yaw.sin_cos();
    world
        .iter()
        .map(|p| {
            let d = [p[0] - pelvis[0], p[1] - pelvis[1], p[2] - pelvis[2]];
            // Ry(-yaw): the heading (sin yaw, cos yaw) goes to +Z.
            [c * d[0] - s * d[2], d[1], s * d[0] + c * d[2]]
        })
        .collect()
}

/// Axis-angle to a row-major rotation matrix (Rodrigues).
fn rotation(v: [f64; 3]) -> [[f64; 3]; 3] {
    let angle = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    if angle < 1e-15 {
        return [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    }
    let [x, y, z] = v.map(|c| c / angle);
    let (s, c) = angle.sin_cos();
    let k = 1.0 - c;
    [
        [k * x * x + c, k * x * y - s * z, k * x * z + s * y],
        [k * x * y + s * z, k * y * y + c, k * y * z - s * x],
        [k * x * z - s * y, k * y * z + s * x, k * z * z + c],
    ]
}

/// Mean per-joint distance between two poses of the same joints.
fn mean_joint_distance(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
    let sum: f64 = a
        .iter()
        .zip(b)
        .map(|(p, q)| {
            ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt()
        })
        .sum();
    sum / a.len().max(1) as f64
}

/// Greedy clustering in the poses' order: a pose within `radius_m` (mean per-joint distance) of
/// an existing cluster's first pose joins it, else it starts a new cluster. Returns the count.
pub fn distinct_poses(poses: &[Vec<[f64; 3]>], radius_m: f64) -> usize {
    let mut leaders: Vec<&[[f64; 3]]> = Vec::new();
    for pose in poses {
        if !leaders
            .iter()
            .any(|l| mean_joint_distance(l, pose) < radius_m)
        {
            leaders.push(pose);
        }
    }
    leaders.len()
}

fn reach_of(mut values: Vec<f64>) -> Reach {
    values.sort_by(f64::total_cmp);
    let quantile = |q: f64| {
        if values.is_empty() {
            return 0.0;
        }
        let at = q * (values.len() - 1) as f64;
        let (lo, hi) = (at.floor() as usize, at.ceil() as usize);
        values[lo] + (values[hi] - values[lo]) * (at - lo as f64)
    };
    Reach {
        samples: values.len(),
        mean_m: values.iter().sum::<f64>() / values.len().max(1) as f64,
        p10_m: quantile(0.1),
        p50_m: quantile(0.5),
        p90_m: quantile(0.9),
    }
}

/// The pose figures of one split's records.
pub fn pose_stats(records: &[SampleRecord]) -> PoseStats {
    let items: Vec<PoseItem> = records
        .iter()
        .enumerate()
        .map(|(i, r)| PoseItem {
            // Only the first samples are clustered.
            joints: if i < DISTINCT_POSE_SAMPLES {
                root_aligned_joints(r)
            } else {
                Vec::new()
            },
            kind: r.body.pose_source.split(':').next().unwrap_or_default(),
            reach_m: reach_m(r),
        })
        .collect();
    pose_stats_of(&items)
}

/// What the figures need of a record.
#[derive(Debug, Clone)]
pub struct PoseItem<'a> {
    /// Root-aligned joints ([`upright_joints`]).
    pub joints: Vec<[f64; 3]>,
    /// The pose source's kind (`library`, `deepmimic`).
    pub kind: &'a str,
    pub reach_m: f64,
}

/// The figures of items in the split's order: distinct poses among the first
/// [`DISTINCT_POSE_SAMPLES`], reach over all, then per source kind when there are several.
pub fn pose_stats_of(items: &[PoseItem]) -> PoseStats {
    let first: Vec<Vec<[f64; 3]>> = items
        .iter()
        .take(DISTINCT_POSE_SAMPLES)
        .map(|i| i.joints.clone())
        .collect();
    let mut by_kind: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    for item in items {
        by_kind
            .entry(item.kind.to_owned())
            .or_default()
            .push(item.reach_m);
    }
    let mut reach: BTreeMap<String, Reach> = BTreeMap::new();
    reach.insert(
        "all".into(),
        reach_of(items.iter().map(|i| i.reach_m).collect()),
    );
    if by_kind.len() > 1 {
        reach.extend(by_kind.into_iter().map(|(k, v)| (k, reach_of(v))));
    }
    PoseStats {
        samples: first.len(),
        distinct_poses: distinct_poses(&first, DISTINCT_POSE_RADIUS_M),
        reach,
    }
}

/// The figures as text lines under a split's name.
pub fn render_pose_stats(split: &str, stats: &PoseStats) -> String {
    let mut out = format!(
        "{split}: {} distinct poses in the first {} samples (greedy, {:.0} cm mean per-joint \
         distance, root-aligned joints)\n",
        stats.distinct_poses,
        stats.samples,
        DISTINCT_POSE_RADIUS_M * 100.0
    );
    out.push_str(&format!(
        "  reach, nearest vertex in front of the pelvis (m): {:>10} {:>7} {:>6} {:>6} {:>6}\n",
        "samples", "mean", "p10", "p50", "p90"
    ));
    for (kind, r) in &stats.reach {
        out.push_str(&format!(
            "  {kind:>50} {:>10} {:>7.3} {:>6.3} {:>6.3} {:>6.3}\n",
            r.samples, r.mean_m, r.p10_m, r.p50_m, r.p90_m
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn greedy_clusters_count_poses_further_apart_than_the_radius() {
        let pose = |dx: f64| vec![[dx, 0.0, 0.0], [dx, 1.0, 0.0]];
        // 0 and 0.05 join (5 cm); 0.15 starts a cluster; 0.2 joins it (5 cm from 0.15, though
        // 20 cm from the first); 0.5 is new.
        let poses = [pose(0.0), pose(0.05), pose(0.15), pose(0.2), pose(0.5)];
        assert_eq!(distinct_poses(&poses, 0.1), 3);
        assert_eq!(distinct_poses(&poses, 0.01), 5);
        assert_eq!(distinct_poses(&poses, 1.0), 1);
        assert_eq!(distinct_poses(&[], 0.1), 0);
    }

    /// World joints as a camera `(r, t)` sees them.
    fn seen(joints_world: &[[f64; 3]], r: [[f64; 3]; 3], t: [f64; 3]) -> Vec<[f64; 3]> {
        joints_world
            .iter()
            .map(|p| [0, 1, 2].map(|i| r[i][0] * p[0] + r[i][1] * p[1] + r[i][2] * p[2] + t[i]))
            .collect()
    }

    #[test]
    fn root_alignment_undoes_the_camera_the_position_and_the_heading() {
        // A pelvis, a head above it and a hand in front (+Z), as a body facing +Z would have.
        let body = [[0.0, 0.0, 0.0], [0.0, 0.6, 0.0], [0.1, 0.3, 0.4]];
        let turn = |yaw: f64| {
            let (s, c) = yaw.sin_cos();
            [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]]
        };
        let apply = |m: &[[f64; 3]; 3], p: [f64; 3]| {
            [0, 1, 2].map(|i| m[i][0] * p[0] + m[i][1] * p[1] + m[i][2] * p[2])
        };
        // The same body turned 70 degrees, moved, and seen by a camera turned about X.
        let yaw = 70f64.to_radians();
        let moved: Vec<[f64; 3]> = body
            .iter()
            .map(|p| {
                let q = apply(&turn(yaw), *p);
                [q[0] + 1.0, q[1] - 0.2, q[2] + 3.0]
            })
            .collect();
        let (s, c) = 0.4f64.sin_cos();
        let camera = [[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]];
        let t = [0.1, 0.2, 2.5];
        let aligned = upright_joints(&seen(&moved, camera, t), &camera, t, [0.0, yaw, 0.0]);
        for (a, b) in aligned.iter().zip(&body) {
            for i in 0..3 {
                assert!((a[i] - b[i]).abs() < 1e-12, "{aligned:?}");
            }
        }
        // Lying on the back (pelvis turned -90 about X: forward points up) and turned 30 degrees
        // about the vertical: the heading comes from the left axis.
        let lying = [[0.0, 0.0, 0.0], [0.0, 0.0, -0.6]];
        let (s, c) = (-std::f64::consts::FRAC_PI_2).sin_cos();
        let tip = [[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]];
        let both = |p: [f64; 3]| apply(&turn(0.5), apply(&tip, p));
        let orient = axis_angle_of_turn_then_tip(0.5);
        let placed: Vec<[f64; 3]> = [[0.0, 0.0, 0.0], [0.0, 0.6, 0.0]]
            .iter()
            .map(|p| both(*p))
            .collect();
        let aligned = upright_joints(&seen(&placed, tip, [0.0; 3]), &tip, [0.0; 3], orient);
        for (a, b) in aligned.iter().zip(&lying) {
            for i in 0..3 {
                assert!((a[i] - b[i]).abs() < 1e-9, "{aligned:?}");
            }
        }
    }

    /// The axis-angle of `Ry(yaw) Rx(-90 deg)`, computed through a quaternion product.
    fn axis_angle_of_turn_then_tip(yaw: f64) -> [f64; 3] {
        let h = -std::f64::consts::FRAC_PI_4;
        let (qy, qx) = (
            [(yaw / 2.0).cos(), 0.0, (yaw / 2.0).sin(), 0.0],
            [h.cos(), h.sin(), 0.0, 0.0],
        );
        let [w, x, y, z] = [
            qy[0] * qx[0] - qy[1] * qx[1] - qy[2] * qx[2] - qy[3] * qx[3],
            qy[0] * qx[1] + qy[1] * qx[0] + qy[2] * qx[3] - qy[3] * qx[2],
            qy[0] * qx[2] - qy[1] * qx[3] + qy[2] * qx[0] + qy[3] * qx[1],
            qy[0] * qx[3] + qy[1] * qx[2] - qy[2] * qx[1] + qy[3] * qx[0],
        ];
        let s = (x * x + y * y + z * z).sqrt();
        let angle = 2.0 * s.atan2(w);
        [x / s * angle, y / s * angle, z / s * angle]
    }

    #[test]
    fn reach_quantiles_and_sources() {
        let mut items = Vec::new();
        for (i, kind) in ["library", "deepmimic"].iter().enumerate() {
            for k in 0..11 {
                items.push(PoseItem {
                    joints: vec![[0.0, 0.0, 0.0], [0.0, 0.0, k as f64]],
                    kind,
                    reach_m: 0.01 * k as f64 + i as f64,
                });
            }
        }
        let stats = pose_stats_of(&items);
        let lib = &stats.reach["library"];
        assert_eq!(lib.samples, 11);
        assert!((lib.p10_m - 0.01).abs() < 1e-12 && (lib.p50_m - 0.05).abs() < 1e-12);
        assert!((lib.p90_m - 0.09).abs() < 1e-12 && (lib.mean_m - 0.05).abs() < 1e-12);
        assert!((stats.reach["deepmimic"].p50_m - 1.05).abs() < 1e-12);
        assert_eq!(stats.reach["all"].samples, 22);
        // 11 distinct joint offsets (0..10 m apart, halved by the mean over 2 joints), twice.
        assert_eq!((stats.samples, stats.distinct_poses), (22, 11));
        let text = render_pose_stats("train", &stats);
        assert!(
            text.contains("deepmimic") && text.contains("11 distinct poses"),
            "{text}"
        );
    }
}
