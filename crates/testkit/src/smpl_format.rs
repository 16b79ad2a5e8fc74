//! A renderable synthetic body with SMPL's vertex count, so that the code paths for SMPL's topology
//! (smplx's landmark vertex ids, the regressor files beside the model) run without the licensed model.

use pdhuman_body::{BodyModelParts, NUM_BODY_JOINTS, SMPL_PARENTS, SMPL_VERTEX_COUNT};

use crate::body::{STICK_FIGURE_JOINTS, add_vertex, marker_parts};

/// Where the body's root joint sits at rest: near SMPL's own (about 0.2 m below the origin and
/// 3 cm in front), so SMPL's `transl` differs from the pelvis as on SMPL.
pub const SMPL_FORMAT_ROOT: [f64; 3] = [0.002, -0.21, 0.028];

/// Half the thickness of each limb box (metres).
const LIMB_HALF_WIDTH: f64 = 0.045;

/// The stick figure moved so its pelvis is at [`SMPL_FORMAT_ROOT`], fleshed out with one box per
/// bone (skinned to the bone's parent joint) and boxes past the head, hands and feet, then padded
/// with unreferenced vertices at their joints to SMPL's 6,890 vertices. Zero shape space of
/// `num_betas` components, no pose blend shapes.
pub fn smpl_format_body(num_betas: usize) -> BodyModelParts {
    let offset: [f64; 3] = std::array::from_fn(|k| SMPL_FORMAT_ROOT[k] - STICK_FIGURE_JOINTS[0][k]);
    let joints: [[f64; 3]; NUM_BODY_JOINTS] =
        STICK_FIGURE_JOINTS.map(|j| std::array::from_fn(|k| j[k] + offset[k]));
    let mut parts = marker_parts(&joints, num_betas, false);
    for (joint, parent) in SMPL_PARENTS.iter().enumerate() {
        if let Some(parent) = *parent {
            add_box(&mut parts, joints[parent], joints[joint], parent);
        }
    }
    let beyond = |joint: usize, step: [f64; 3]| {
        (
            joints[joint],
            std::array::from_fn(|k| joints[joint][k] + step[k]),
        )
    };
    for (joint, step) in [
        (15, [0.0, 0.16, 0.0]),
        (10, [0.0, 0.0, 0.1]),
        (11, [0.0, 0.0, 0.1]),
        (22, [0.09, 0.0, 0.0]),
        (23, [-0.09, 0.0, 0.0]),
    ] {
        let (from, to) = beyond(joint, step);
        add_box(&mut parts, from, to, joint);
    }
    let mut pad = 0;
    while parts.v_template.len() < SMPL_VERTEX_COUNT {
        let joint = pad % NUM_BODY_JOINTS;
        add_vertex(&mut parts, joints[joint], &[(joint, 1.0)]);
        pad += 1;
    }
    parts
}

/// An axis-aligned box around the segment `from`-`to`, `LIMB_HALF_WIDTH` thicker on every side,
/// skinned wholly to `joint`, its triangles wound to face outwards.
fn add_box(parts: &mut BodyModelParts, from: [f64; 3], to: [f64; 3], joint: usize) {
    let lo: [f64; 3] = std::array::from_fn(|k| from[k].min(to[k]) - LIMB_HALF_WIDTH);
    let hi: [f64; 3] = std::array::from_fn(|k| from[k].max(to[k]) + LIMB_HALF_WIDTH);
    let corner = |bits: usize| -> [f64; 3] {
        std::array::from_fn(|k| if bits >> k & 1 == 1 { hi[k] } else { lo[k] })
    };
    let first = parts.v_template.len() as u32;
    for bits in 0..8 {
        add_vertex(parts, corner(bits), &[(joint, 1.0)]);
    }
    let centre: [f64; 3] = std::array::from_fn(|k| (lo[k] + hi[k]) / 2.0);
    // Each face: the four corners with axis `k` fixed at `side`, in cyclic order.
    for k in 0..3 {
        let (a, b) = ((k + 1) % 3, (k + 2) % 3);
        for side in 0..2 {
            let quad = [(0, 0), (1, 0), (1, 1), (0, 1)].map(|(i, j)| side << k | i << a | j << b);
            for tri in [[quad[0], quad[1], quad[2]], [quad[0], quad[2], quad[3]]] {
                let [p, q, r] = tri.map(corner);
                let normal = cross(sub(q, p), sub(r, p));
                let outward = sub(p, centre);
                let wound = if dot(normal, outward) > 0.0 {
                    tri
                } else {
                    [tri[0], tri[2], tri[1]]
                };
                parts.faces.push(wound.map(|bits| first + bits as u32));
            }
        }
    }
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    std::array::from_fn(|k| a[k] - b[k])
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Rows of a `J_regressor_extra.npy` for [`smpl_format_body`], over its joint marker vertices
/// (vertex j sits at joint j): SPIN's nine joints as simple combinations of SMPL joints.
pub fn smpl_format_extra_regressor() -> Vec<Vec<(u32, f64)>> {
    vec![
        vec![(2, 1.0)],               // right_hip_extra
        vec![(1, 1.0)],               // left_hip_extra
        vec![(12, 0.5), (15, 0.5)],   // neck_extra
        vec![(15, 1.0)],              // headtop
        vec![(1, 0.5), (2, 0.5)],     // pelvis_extra
        vec![(16, 0.5), (17, 0.5)],   // thorax_extra
        vec![(3, 0.5), (6, 0.5)],     // spine_extra
        vec![(12, 0.25), (15, 0.75)], // jaw_extra
        vec![(15, 1.0)],              // head_extra
    ]
}

/// Rows of a `J_regressor_h36m.npy` for [`smpl_format_body`], in MMHuman3D's H36M order.
pub fn smpl_format_h36m_regressor() -> Vec<Vec<(u32, f64)>> {
    let extra = smpl_format_extra_regressor();
    let joint = |j: u32| vec![(j, 1.0)];
    vec![
        extra[4].clone(),
        joint(1),
        joint(4),
        joint(7),
        joint(2),
        joint(5),
        joint(8),
        extra[6].clone(),
        extra[2].clone(),
        extra[8].clone(),
        extra[3].clone(),
        joint(16),
        joint(18),
        joint(20),
        joint(17),
        joint(19),
        joint(21),
    ]
}
