//! Small synthetic SMPL-format models for the tests: SMPL's 24-joint tree with one marker vertex
//! per joint (so `J_regressor` picks joint j's location from vertex j), plus whatever vertices a
//! test adds.

use std::collections::BTreeMap;

use crate::joints::{Gender, NUM_BODY_JOINTS, NUM_POSE_BASIS, SMPL_PARENTS};
use crate::model::BodyModelParts;

/// Rest locations of the 24 joints: a plausible stick figure in SMPL's frame (Y up, left at +X).
pub(crate) const JOINTS: [[f64; 3]; NUM_BODY_JOINTS] = [
    [0.0, 0.9, 0.0],      // pelvis
    [0.1, 0.85, 0.0],     // left_hip
    [-0.1, 0.85, 0.0],    // right_hip
    [0.0, 1.0, -0.02],    // spine1
    [0.11, 0.45, 0.01],   // left_knee
    [-0.11, 0.45, 0.01],  // right_knee
    [0.0, 1.12, -0.01],   // spine2
    [0.12, 0.06, -0.02],  // left_ankle
    [-0.12, 0.06, -0.02], // right_ankle
    [0.0, 1.2, 0.0],      // spine3
    [0.13, 0.0, 0.1],     // left_foot
    [-0.13, 0.0, 0.1],    // right_foot
    [0.0, 1.45, 0.0],     // neck
    [0.08, 1.38, 0.0],    // left_collar
    [-0.08, 1.38, 0.0],   // right_collar
    [0.0, 1.55, 0.03],    // head
    [0.2, 1.4, 0.0],      // left_shoulder
    [-0.2, 1.4, 0.0],     // right_shoulder
    [0.5, 1.4, 0.0],      // left_elbow
    [-0.5, 1.4, 0.0],     // right_elbow
    [0.75, 1.4, 0.0],     // left_wrist
    [-0.75, 1.4, 0.0],    // right_wrist
    [0.83, 1.4, 0.0],     // left_hand
    [-0.83, 1.4, 0.0],    // right_hand
];

/// The marker-vertex model with `num_betas` zero shape components and, if asked, zero posedirs.
pub(crate) fn marker_model(num_betas: usize, with_posedirs: bool) -> BodyModelParts {
    let mut parts = BodyModelParts {
        v_template: Vec::new(),
        faces: Vec::new(),
        uvs: None,
        parents: SMPL_PARENTS,
        shapedirs: Vec::new(),
        num_betas,
        posedirs: with_posedirs.then(Vec::new),
        j_regressor: (0..NUM_BODY_JOINTS as u32)
            .map(|j| vec![(j, 1.0)])
            .collect(),
        weights: Vec::new(),
        gender: Gender::Neutral,
        extras: BTreeMap::new(),
    };
    for (joint, location) in JOINTS.iter().enumerate() {
        add_vertex(&mut parts, *location, &[(joint, 1.0)]);
    }
    parts
}

/// Appends a vertex with the given skinning weights and zero blend shapes; returns its index.
pub(crate) fn add_vertex(
    parts: &mut BodyModelParts,
    location: [f64; 3],
    weights: &[(usize, f64)],
) -> usize {
    let mut row = [0.0; NUM_BODY_JOINTS];
    for &(joint, weight) in weights {
        row[joint] = weight;
    }
    parts.v_template.push(location);
    parts.weights.push(row);
    let num_betas = parts.num_betas;
    parts
        .shapedirs
        .extend(std::iter::repeat_n(0.0, 3 * num_betas));
    if let Some(posedirs) = &mut parts.posedirs {
        posedirs.extend(std::iter::repeat_n(0.0, 3 * NUM_POSE_BASIS));
    }
    parts.v_template.len() - 1
}

/// A deterministic pseudo-random value in [-1, 1) (tests need varied but reproducible data).
pub(crate) fn noise(seed: u64) -> f64 {
    let mut x = seed
        .wrapping_mul(0x9E37_79B9_7F4A_7C15)
        .wrapping_add(0x2545_F491_4F6C_DD1D);
    x ^= x >> 33;
    x = x.wrapping_mul(0xFF51_AFD7_ED55_8CCD);
    x ^= x >> 33;
    (x >> 11) as f64 / (1u64 << 52) as f64 - 1.0
}
