//! `BodyModel::forward`, `shaped_vertices` and `rest_joints` on the stick figure: hand-computed
//! poses, blend shapes, parameter errors, determinism, and agreement with a numpy port of smplx.

use std::f64::consts::FRAC_PI_2;

use pdhuman_body::{
    BodyError, BodyModel, BodyModelParts, NUM_BODY_JOINTS, NUM_POSE_BASIS, SMPL_PARENTS, SmplParams,
};
use pdhuman_testkit::{STICK_FIGURE_JOINTS, add_vertex, busy_parts, noise, python, stick_figure};

const LEFT_HIP: usize = 1;
const LEFT_SHOULDER: usize = 16;
const LEFT_ELBOW: usize = 18;
const LEFT_WRIST: usize = 20;
const LEFT_HAND: usize = 22;

fn assert_close(found: [f64; 3], expected: [f64; 3], tolerance: f64) {
    for k in 0..3 {
        assert!(
            (found[k] - expected[k]).abs() <= tolerance,
            "found {found:?}, expected {expected:?}"
        );
    }
}

fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    std::array::from_fn(|k| a[k] + b[k])
}

fn distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    (0..3).map(|k| (a[k] - b[k]).powi(2)).sum::<f64>().sqrt()
}

fn pose(joint: usize, axis_angle: [f64; 3]) -> SmplParams {
    let mut params = SmplParams::default();
    match joint {
        0 => params.global_orient = axis_angle,
        _ => params.body_pose[joint - 1] = axis_angle,
    }
    params
}

fn busy_model() -> BodyModel {
    BodyModel::from_parts("busy model", busy_parts()).unwrap()
}

#[test]
fn zero_pose_and_zero_shape_give_exactly_the_template_plus_transl() {
    let model = busy_model();
    let transl = [0.5, -1.25, 3.0];
    for betas in [vec![], vec![0.0; 2], vec![0.0; 4]] {
        let params = SmplParams {
            betas,
            transl,
            ..SmplParams::default()
        };
        let posed = model.forward(&params).unwrap();
        for (found, template) in posed.vertices.iter().zip(model.v_template()) {
            assert_eq!(*found, add(*template, transl));
        }
        let rest = model.rest_joints(&[]).unwrap();
        for (found, joint) in posed.joints.iter().zip(rest) {
            assert_eq!(*found, add(joint, transl));
        }
        assert_eq!(rest[3], STICK_FIGURE_JOINTS[3]);
    }
}

#[test]
fn rotating_a_joint_moves_only_its_descendants_and_keeps_bone_lengths() {
    let mut parts = stick_figure(0, false);
    let mut owner = (0..NUM_BODY_JOINTS).collect::<Vec<_>>();
    for i in 0..48u64 {
        let joint = i as usize % NUM_BODY_JOINTS;
        let location = std::array::from_fn(|k| {
            add(STICK_FIGURE_JOINTS[joint], [0.05; 3])[k] * (1.0 + 0.1 * noise(i * 3 + k as u64))
        });
        add_vertex(&mut parts, location, &[(joint, 1.0)]);
        owner.push(joint);
    }
    let model = BodyModel::from_parts("descendants", parts).unwrap();
    let descends_from_hip = |mut joint: usize| loop {
        if joint == LEFT_HIP {
            return true;
        }
        match SMPL_PARENTS[joint] {
            Some(parent) => joint = parent,
            None => return false,
        }
    };

    let posed = model.forward(&pose(LEFT_HIP, [0.4, -0.3, 0.9])).unwrap();
    for (vertex, &joint) in owner.iter().enumerate() {
        let (found, rest) = (posed.vertices[vertex], model.v_template()[vertex]);
        if descends_from_hip(joint) && joint != LEFT_HIP {
            assert!(
                distance(found, rest) > 1e-3,
                "vertex {vertex} of joint {joint} did not move"
            );
        } else if !descends_from_hip(joint) {
            assert_eq!(found, rest, "vertex {vertex} of joint {joint} moved");
        }
    }
    for joint in 1..NUM_BODY_JOINTS {
        let parent = SMPL_PARENTS[joint].unwrap();
        let rest = distance(STICK_FIGURE_JOINTS[joint], STICK_FIGURE_JOINTS[parent]);
        let found = distance(posed.joints[joint], posed.joints[parent]);
        assert!(
            (found - rest).abs() < 1e-12,
            "bone {parent}->{joint}: {found} vs {rest}"
        );
    }
    // The rotated joint itself stays where it is; only the bones below it turn.
    assert_close(posed.joints[LEFT_HIP], STICK_FIGURE_JOINTS[LEFT_HIP], 1e-15);
}

#[test]
fn two_bone_arm_matches_hand_computed_positions() {
    let mut parts = stick_figure(0, false);
    let forearm = add_vertex(&mut parts, [0.6, 1.4, 0.05], &[(LEFT_ELBOW, 1.0)]);
    let blended = add_vertex(
        &mut parts,
        [0.6, 1.4, 0.05],
        &[(LEFT_SHOULDER, 0.5), (LEFT_ELBOW, 0.5)],
    );
    let model = BodyModel::from_parts("arm", parts).unwrap();

    // Elbow alone, 90° about +Y: (x, y, z) -> (z, y, -x) about the elbow at (0.5, 1.4, 0).
    let posed = model
        .forward(&pose(LEFT_ELBOW, [0.0, FRAC_PI_2, 0.0]))
        .unwrap();
    assert_close(posed.vertices[forearm], [0.55, 1.4, -0.1], 1e-15);
    assert_close(posed.joints[LEFT_WRIST], [0.5, 1.4, -0.25], 1e-15);

    // Shoulder 90° about +Z ((x, y, z) -> (-y, x, z) about (0.2, 1.4, 0)) on top of the elbow.
    let mut params = pose(LEFT_ELBOW, [0.0, FRAC_PI_2, 0.0]);
    params.body_pose[LEFT_SHOULDER - 1] = [0.0, 0.0, FRAC_PI_2];
    let posed = model.forward(&params).unwrap();
    assert_close(posed.joints[LEFT_ELBOW], [0.2, 1.7, 0.0], 1e-15);
    assert_close(posed.joints[LEFT_WRIST], [0.2, 1.7, -0.25], 1e-15);
    assert_close(posed.vertices[forearm], [0.2, 1.75, -0.1], 1e-15);
    // Half shoulder-rigid (0.2, 1.8, 0.05), half elbow-rigid (0.2, 1.75, -0.1).
    assert_close(posed.vertices[blended], [0.2, 1.775, -0.025], 1e-15);
}

#[test]
fn global_orient_turns_about_the_pelvis_and_transl_shifts_everything() {
    let mut parts = stick_figure(0, false);
    let chest = add_vertex(&mut parts, [0.0, 1.2, 0.1], &[(9, 1.0)]);
    let model = BodyModel::from_parts("root", parts).unwrap();
    let mut params = pose(0, [0.0, FRAC_PI_2, 0.0]);
    params.transl = [1.0, 2.0, 3.0];
    let posed = model.forward(&params).unwrap();
    assert_eq!(posed.joints[0], add(STICK_FIGURE_JOINTS[0], params.transl));
    // (0, 0.3, 0.1) from the pelvis turns to (0.1, 0.3, 0).
    assert_close(posed.vertices[chest], [1.1, 3.2, 3.0], 1e-15);
}

#[test]
fn shape_blend_shapes_offset_vertices_and_joints_follow_the_regressor() {
    let mut parts = stick_figure(3, false);
    let a = add_vertex(&mut parts, [1.0, 0.0, 0.0], &[(0, 1.0)]);
    let b = add_vertex(&mut parts, [0.0, 1.0, 0.0], &[(0, 1.0)]);
    // shapedirs[v, k, l]
    let dirs = |parts: &mut BodyModelParts, v: usize, k: usize, l: usize, x: f64| {
        parts.shapedirs[(v * 3 + k) * 3 + l] = x
    };
    dirs(&mut parts, a, 0, 0, 2.0);
    dirs(&mut parts, a, 1, 2, -1.0);
    dirs(&mut parts, b, 2, 1, 4.0);
    // The head joint is the midpoint of a and b.
    parts.j_regressor[15] = vec![(a as u32, 0.5), (b as u32, 0.5)];
    let model = BodyModel::from_parts("shape", parts).unwrap();

    let betas = [0.5, 0.25, 2.0];
    let shaped = model.shaped_vertices(&betas).unwrap();
    assert_eq!(shaped[a], [1.0 + 2.0 * 0.5, -2.0, 0.0]);
    assert_eq!(shaped[b], [0.0, 1.0, 4.0 * 0.25]);
    let joints = model.rest_joints(&betas).unwrap();
    assert_eq!(joints[15], [1.0, -0.5, 0.5]);
    assert_eq!(joints[3], STICK_FIGURE_JOINTS[3]);

    // Missing betas are zeros: only beta 0 acts.
    assert_eq!(model.shaped_vertices(&[0.5]).unwrap()[a], [2.0, 0.0, 0.0]);
    // The posed pelvis is J0(betas) + transl whatever the pose.
    let mut params = pose(0, [0.3, 0.2, 0.1]);
    params.betas = betas.to_vec();
    params.body_pose[12] = [1.0, 0.0, 0.0];
    params.transl = [0.0, 0.0, 5.0];
    assert_eq!(
        model.forward(&params).unwrap().joints[0],
        add(STICK_FIGURE_JOINTS[0], params.transl)
    );

    let err = model.rest_joints(&[0.0; 4]).unwrap_err();
    assert!(matches!(
        err,
        BodyError::TooManyBetas {
            expected: 3,
            found: 4,
            ..
        }
    ));
    assert!(err.to_string().contains("shape"), "{err}");
}

/// Posing from a rest shape computed beforehand gives forward's body bit for bit, and the shape
/// carries forward's rest joints; a shape of other betas is refused, not posed.
#[test]
fn forward_from_a_rest_shape_is_forward() {
    let model = busy_model();
    let mut params = pose(LEFT_ELBOW, [0.4, -0.2, 0.7]);
    params.global_orient = [0.1, 1.2, -0.3];
    params.betas = vec![0.7, -1.1, 0.3];
    params.transl = [0.2, -0.4, 3.0];
    let shape = model.rest_shape(&params.betas).unwrap();
    assert_eq!(
        model.forward_from(&shape, &params).unwrap(),
        model.forward(&params).unwrap()
    );
    assert_eq!(*shape.joints(), model.rest_joints(&params.betas).unwrap());

    let other = model.rest_shape(&[0.7, -1.1]).unwrap();
    let err = model.forward_from(&other, &params).unwrap_err();
    assert!(matches!(err, BodyError::RestShapeMismatch { .. }), "{err}");
    assert!(err.to_string().contains("busy model"), "{err}");
}

#[test]
fn pose_blend_shapes_follow_the_rotation_matrix_entries() {
    let mut parts = stick_figure(0, true);
    let vertex = add_vertex(&mut parts, [0.0, 0.5, 0.0], &[(0, 1.0)]);
    // Basis index of (R_j - I)[row][col] is 9 (j - 1) + 3 row + col.
    let basis = |row: usize, col: usize| 9 * (LEFT_HAND - 1) + 3 * row + col;
    let posedirs = parts.posedirs.as_mut().unwrap();
    posedirs[(vertex * 3) * NUM_POSE_BASIS + basis(0, 1)] = 2.0;
    posedirs[(vertex * 3 + 2) * NUM_POSE_BASIS + basis(1, 0)] = 3.0;
    let model = BodyModel::from_parts("posedirs", parts).unwrap();
    assert!(model.has_pose_blend_shapes());

    // About +Z: R - I = [[cos-1, -sin, 0], [sin, cos-1, 0], [0, 0, 0]].
    let angle = 0.7_f64;
    let posed = model.forward(&pose(LEFT_HAND, [0.0, 0.0, angle])).unwrap();
    assert_close(
        posed.vertices[vertex],
        [-2.0 * angle.sin(), 0.5, 3.0 * angle.sin()],
        1e-15,
    );
    // The pose feature uses the local rotation: rotating the root does not drive it.
    let posed = model.forward(&pose(0, [0.0, 0.0, angle])).unwrap();
    assert_close(
        posed.vertices[vertex],
        // (0, -0.4, 0) from the pelvis turned by `angle` about +Z.
        add(
            STICK_FIGURE_JOINTS[0],
            [0.4 * angle.sin(), -0.4 * angle.cos(), 0.0],
        ),
        1e-15,
    );
}

#[test]
fn all_zero_posedirs_are_dropped() {
    let model = BodyModel::from_parts("zeros", stick_figure(0, true)).unwrap();
    assert!(!model.has_pose_blend_shapes());
}

#[test]
fn non_finite_parameters_are_rejected_by_field() {
    let model = BodyModel::from_parts("nan", stick_figure(2, false)).unwrap();
    let mut params = SmplParams::default();
    params.body_pose[4][1] = f64::NAN;
    let err = model.forward(&params).unwrap_err();
    assert!(matches!(
        err,
        BodyError::NonFiniteParameter {
            field: "body_pose",
            index: 13,
            ..
        }
    ));
    let params = SmplParams {
        betas: vec![0.0, f64::INFINITY],
        ..SmplParams::default()
    };
    assert!(matches!(
        model.forward(&params).unwrap_err(),
        BodyError::NonFiniteParameter {
            field: "betas",
            index: 1,
            ..
        }
    ));
}

#[test]
fn forward_is_deterministic_across_thread_counts() {
    let model = busy_model();
    let mut params = pose(3, [0.2, 0.1, -0.4]);
    params.body_pose[17] = [1.0, 0.5, 0.0];
    params.betas = vec![1.0, -2.0, 0.5];
    let single = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let reference = single.install(|| model.forward(&params).unwrap());
    let many = rayon::ThreadPoolBuilder::new()
        .num_threads(4)
        .build()
        .unwrap();
    assert_eq!(many.install(|| model.forward(&params).unwrap()), reference);
}

/// An independent numpy port of smplx's `lbs()` (4x4 transforms chained along the tree, then
/// blended), run on a saved model: our regrouped f64 pass must agree to rounding.
#[test]
fn forward_matches_a_numpy_port_of_smplx_lbs() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("busy.npz");
    busy_model().save_npz(&path).unwrap();
    let model = BodyModel::load(&path).unwrap();
    let mut params = SmplParams {
        betas: vec![1.5, -0.5, 2.0],
        global_orient: [0.3, -1.2, 0.4],
        transl: [0.2, -0.1, 4.0],
        ..SmplParams::default()
    };
    for (j, rotation) in params.body_pose.iter_mut().enumerate() {
        *rotation = std::array::from_fn(|k| 0.8 * noise(90_000 + 3 * j as u64 + k as u64));
    }
    let script = r#"
import json, sys
import numpy as np
d = np.load(sys.argv[1])
p = json.loads(sys.argv[2])
f64 = lambda key: d[key].astype(np.float64)
shapedirs, J_regressor, weights = f64("shapedirs"), f64("J_regressor"), f64("weights")
posedirs = np.reshape(f64("posedirs"), [-1, 207]).T
parents = d["kintree_table"][0].copy()
parents[0] = -1
betas = np.zeros(shapedirs.shape[2])
betas[: len(p["betas"])] = p["betas"]
v_shaped = f64("v_template") + np.einsum("l,mkl->mk", betas, shapedirs)
J = J_regressor @ v_shaped
def rodrigues(r):
    angle = np.linalg.norm(r)
    if angle == 0:
        return np.eye(3)
    x, y, z = r / angle
    K = np.array([[0, -z, y], [z, 0, -x], [-y, x, 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K
R = np.stack([rodrigues(np.array(r)) for r in [p["global_orient"]] + p["body_pose"]])
v_posed = v_shaped + ((R[1:] - np.eye(3)).reshape(-1) @ posedirs).reshape(-1, 3)
rel = J.copy()
rel[1:] -= J[parents[1:]]
local = np.zeros((24, 4, 4))
local[:, :3, :3], local[:, :3, 3], local[:, 3, 3] = R, rel, 1
chain = [local[0]]
for i in range(1, 24):
    chain.append(chain[parents[i]] @ local[i])
G = np.stack(chain)
A = G.copy()
A[:, :3, 3] -= np.einsum("jab,jb->ja", G[:, :3, :3], J)
T = np.einsum("vj,jab->vab", weights, A)
verts = np.einsum("vab,vb->va", T[:, :3, :3], v_posed) + T[:, :3, 3] + p["transl"]
print(json.dumps({"vertices": verts.tolist(), "joints": (G[:, :3, 3] + p["transl"]).tolist()}))
"#;
    let json = serde_json::to_string(&params).unwrap();
    let output = python(script, &[path.as_os_str(), json.as_ref()]);
    let expected: serde_json::Value = serde_json::from_str(&output).unwrap();
    let triples =
        |key: &str| -> Vec<[f64; 3]> { serde_json::from_value(expected[key].clone()).unwrap() };
    let posed = model.forward(&params).unwrap();
    let (vertices, joints) = (triples("vertices"), triples("joints"));
    assert_eq!(vertices.len(), posed.vertices.len());
    for (found, expected) in posed.vertices.iter().zip(&vertices) {
        assert_close(*found, *expected, 1e-13);
    }
    for (found, expected) in posed.joints.iter().zip(&joints) {
        assert_close(*found, *expected, 1e-13);
    }
    // The pose really moved things, so the comparison is not trivially about the template.
    assert!(distance(posed.vertices[40], model.v_template()[40]) > 0.1);
}
