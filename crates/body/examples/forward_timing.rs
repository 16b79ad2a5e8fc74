//! Times `BodyModel::forward` on synthetic models the size of the open body (13,718 vertices, no
//! pose blend shapes) and of SMPL (6,890 vertices, posedirs), so the per-sample cost is known.
//!
//! `cargo run --release -p pdhuman-body --example forward_timing`

use std::collections::BTreeMap;
use std::time::Instant;

use pdhuman_body::{
    BodyModel, BodyModelParts, Gender, NUM_BODY_JOINTS, NUM_POSE_BASIS, SMPL_PARENTS, SmplParams,
};

/// A model with `vertex_count` vertices, each skinned to four joints, and a 16-vertex regressor per
/// joint, which is about what SMPL files have.
fn synthetic(vertex_count: usize, num_betas: usize, with_posedirs: bool) -> BodyModel {
    let wobble = |i: usize| ((i as f64) * 0.618_034).fract() - 0.5;
    let parts = BodyModelParts {
        v_template: (0..vertex_count)
            .map(|v| [wobble(3 * v), wobble(3 * v + 1) + 1.0, wobble(3 * v + 2)])
            .collect(),
        faces: (0..vertex_count as u32 - 2)
            .map(|i| [i, i + 1, i + 2])
            .collect(),
        uvs: None,
        parents: SMPL_PARENTS,
        shapedirs: (0..vertex_count * 3 * num_betas)
            .map(|i| 0.01 * wobble(i))
            .collect(),
        num_betas,
        posedirs: with_posedirs.then(|| {
            (0..vertex_count * 3 * NUM_POSE_BASIS)
                .map(|i| 0.001 * wobble(i))
                .collect()
        }),
        j_regressor: (0..NUM_BODY_JOINTS)
            .map(|j| {
                (0..16)
                    .map(|k| (((j * 131 + k * 17) % vertex_count) as u32, 1.0 / 16.0))
                    .collect()
            })
            .collect(),
        weights: (0..vertex_count)
            .map(|v| {
                let mut row = [0.0; NUM_BODY_JOINTS];
                for k in 0..4 {
                    row[(v + 5 * k) % NUM_BODY_JOINTS] += 0.25;
                }
                row
            })
            .collect(),
        gender: Gender::Neutral,
        extras: BTreeMap::new(),
    };
    BodyModel::from_parts("synthetic", parts).expect("the synthetic model is valid")
}

fn main() {
    let mut params = SmplParams {
        betas: vec![0.5; 10],
        global_orient: [0.1, 2.0, -0.2],
        transl: [0.1, 0.2, 5.0],
        ..SmplParams::default()
    };
    for (j, rotation) in params.body_pose.iter_mut().enumerate() {
        *rotation = [0.1 * j as f64, -0.05, 0.2];
    }
    let runs = 200;
    for (label, vertices, betas, posedirs) in [
        (
            "open-body size (13718 v, 10 betas, no posedirs)",
            13_718,
            10,
            false,
        ),
        ("SMPL size (6890 v, 10 betas, posedirs)", 6_890, 10, true),
        ("SMPL size (6890 v, 300 betas, posedirs)", 6_890, 300, true),
    ] {
        let model = synthetic(vertices, betas, posedirs);
        let mut checksum = 0.0;
        for _ in 0..10 {
            checksum += model.forward(&params).expect("valid parameters").vertices[0][0];
        }
        let start = Instant::now();
        for _ in 0..runs {
            checksum += model.forward(&params).expect("valid parameters").vertices[0][0];
        }
        let per_call = start.elapsed().as_secs_f64() / runs as f64;
        println!(
            "{label}: {:.3} ms per forward on {} rayon threads (checksum {checksum:.3})",
            per_call * 1e3,
            rayon::current_num_threads()
        );
    }
}
