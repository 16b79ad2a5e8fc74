//! The synthetic bodies: the stick figure, its busy variant, and the helpers to grow them.

use std::collections::BTreeMap;

use pdhuman_body::{
    BodyModelParts, Gender, Mask, NUM_BODY_JOINTS, NUM_POSE_BASIS, SMPL_PARENTS, Uvs,
};

/// Rest locations of the 24 joints: a plausible stick figure in SMPL's frame (Y up, left at +X).
pub const STICK_FIGURE_JOINTS: [[f64; 3]; NUM_BODY_JOINTS] = [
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

/// The stick figure: [`marker_parts`] at [`STICK_FIGURE_JOINTS`].
pub fn stick_figure(num_betas: usize, with_posedirs: bool) -> BodyModelParts {
    marker_parts(&STICK_FIGURE_JOINTS, num_betas, with_posedirs)
}

/// One marker vertex per joint at `joints`, skinned wholly to its joint and regressing it, with
/// `num_betas` zero shape components and, if asked, zero posedirs; no faces, UVs or extras.
pub fn marker_parts(
    joints: &[[f64; 3]; NUM_BODY_JOINTS],
    num_betas: usize,
    with_posedirs: bool,
) -> BodyModelParts {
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
    for (joint, location) in joints.iter().enumerate() {
        add_vertex(&mut parts, *location, &[(joint, 1.0)]);
    }
    parts
}

/// Appends a vertex with the given skinning weights and zero blend shapes; returns its index.
pub fn add_vertex(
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
pub fn noise(seed: u64) -> f64 {
    let mut x = seed
        .wrapping_mul(0x9E37_79B9_7F4A_7C15)
        .wrapping_add(0x2545_F491_4F6C_DD1D);
    x ^= x >> 33;
    x = x.wrapping_mul(0xFF51_AFD7_ED55_8CCD);
    x ^= x >> 33;
    (x >> 11) as f64 / (1u64 << 52) as f64 - 1.0
}

/// A model whose every array is busy: random shapedirs and posedirs, vertices blended over two
/// joints (weights that sum to exactly 1), faces, UVs, a mask and a gender.
pub fn busy_parts() -> BodyModelParts {
    let mut parts = stick_figure(4, true);
    for i in 0..40u64 {
        let joint = (i as usize * 7) % NUM_BODY_JOINTS;
        let other = (joint + 5) % NUM_BODY_JOINTS;
        let location = std::array::from_fn(|k| noise(i * 3 + k as u64));
        add_vertex(&mut parts, location, &[(joint, 0.75), (other, 0.25)]);
    }
    for (i, value) in parts.shapedirs.iter_mut().enumerate() {
        *value = 0.01 * noise(1000 + i as u64);
    }
    for (i, value) in parts.posedirs.iter_mut().flatten().enumerate() {
        *value = 0.01 * noise(50_000 + i as u64);
    }
    parts.j_regressor[15] = vec![(30, 0.25), (31, 0.5), (40, 0.25)];
    let vertex_count = parts.v_template.len() as u32;
    parts.faces = (0..vertex_count - 2).map(|i| [i, i + 1, i + 2]).collect();
    parts.uvs = Some(Uvs {
        vt: (0..10u64)
            .map(|i| [noise(7000 + i).abs(), noise(8000 + i).abs()])
            .collect(),
        ft: (0..parts.faces.len() as u32)
            .map(|i| [i % 10, (i + 3) % 10, (i + 7) % 10])
            .collect(),
    });
    parts.gender = Gender::Female;
    parts.extras.insert(
        "tex_eyes".to_owned(),
        Mask {
            height: 2,
            width: 3,
            data: vec![0, 255, 1, 2, 3, 4],
        },
    );
    parts
}

/// `parts` as a float32 file stores it: every float rounded to the nearest f32.
pub fn rounded_to_f32(mut parts: BodyModelParts) -> BodyModelParts {
    let round = |value: &mut f64| *value = *value as f32 as f64;
    parts.v_template.iter_mut().flatten().for_each(round);
    parts.shapedirs.iter_mut().for_each(round);
    parts.posedirs.iter_mut().flatten().for_each(round);
    parts
        .j_regressor
        .iter_mut()
        .flatten()
        .for_each(|(_, weight)| round(weight));
    parts.weights.iter_mut().flatten().for_each(round);
    if let Some(uvs) = &mut parts.uvs {
        uvs.vt.iter_mut().flatten().for_each(round);
    }
    parts
}
