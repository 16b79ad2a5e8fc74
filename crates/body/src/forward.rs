//! The SMPL forward pass (smplx's `lbs()`), in f64: shape blend shapes, joint regression, pose blend
//! shapes, the rigid transforms along the kinematic tree, and linear blend skinning.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::BodyError;
use crate::joints::{NUM_BODY_JOINTS, NUM_POSE_BASIS};
use crate::model::BodyModel;

type Mat3 = [[f64; 3]; 3];

/// SMPL parameters for one body. Rotations are axis-angle vectors (radians, Rodrigues), relative to
/// the parent joint; `body_pose[i]` is joint `i + 1`. `Default` is the zero pose at zero shape.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SmplParams {
    /// Shape coefficients; fewer than the model's components are zero-padded.
    pub betas: Vec<f64>,
    pub global_orient: [f64; 3],
    pub body_pose: [[f64; 3]; NUM_BODY_JOINTS - 1],
    /// Added to every vertex and joint after skinning.
    pub transl: [f64; 3],
}

/// A posed body in the model's world frame (metres).
#[derive(Clone, Debug, PartialEq)]
pub struct PosedBody {
    pub vertices: Vec<[f64; 3]>,
    /// Posed joint locations (smplx `J_transformed` + `transl`); `joints[0]` = J0(betas) + transl.
    pub joints: [[f64; 3]; NUM_BODY_JOINTS],
}

impl SmplParams {
    fn check_finite(&self) -> Result<(), BodyError> {
        let fields: [(&'static str, &[f64]); 4] = [
            ("betas", &self.betas),
            ("global_orient", &self.global_orient),
            ("body_pose", self.body_pose.as_flattened()),
            ("transl", &self.transl),
        ];
        for (field, values) in fields {
            if let Some((index, &found)) = values.iter().enumerate().find(|(_, v)| !v.is_finite()) {
                return Err(BodyError::NonFiniteParameter {
                    field,
                    index,
                    found,
                });
            }
        }
        Ok(())
    }

    /// Joint `j`'s rotation relative to its parent.
    fn axis_angle(&self, joint: usize) -> [f64; 3] {
        match joint {
            0 => self.global_orient,
            _ => self.body_pose[joint - 1],
        }
    }
}

impl BodyModel {
    /// Poses the body: SMPL's `lbs()` followed by the translation, exactly as smplx computes it (in
    /// f64, and with an exact Rodrigues formula instead of smplx's `+1e-8` norm guard, which only
    /// matters below float32 precision).
    pub fn forward(&self, params: &SmplParams) -> Result<PosedBody, BodyError> {
        params.check_finite()?;
        let v_shaped = self.shaped_vertices(&params.betas)?;
        let rest = self.regress_joints(&v_shaped);

        let local: [Mat3; NUM_BODY_JOINTS] =
            std::array::from_fn(|joint| rodrigues(params.axis_angle(joint)));

        // Joint j moves points x to W_j (x - J_j) + p_j, with W_j its world rotation and p_j its
        // posed location. Stored as M_j = W_j - I and d_j = p_j - J_j, both exactly zero in the rest
        // pose, so the zero pose reproduces the template bit for bit.
        let mut world = [IDENTITY; NUM_BODY_JOINTS];
        let mut displacement = [[0.0; 3]; NUM_BODY_JOINTS];
        world[0] = local[0];
        for joint in 1..NUM_BODY_JOINTS {
            // from_parts guarantees every joint but the root a parent that precedes it.
            let parent = self.parents[joint].unwrap_or(0);
            world[joint] = mat_mul(&world[parent], &local[joint]);
            let bone = sub(rest[joint], rest[parent]);
            displacement[joint] = add(
                displacement[parent],
                mat_vec(&minus_identity(&world[parent]), bone),
            );
        }
        // Skinning uses x -> (Σw) x + (Σw M_j) x + Σw c_j with c_j = d_j - M_j J_j: smplx's
        // T = Σ w_j A_j applied to x, regrouped.
        let blend: [Mat3; NUM_BODY_JOINTS] = std::array::from_fn(|j| minus_identity(&world[j]));
        let offset: [[f64; 3]; NUM_BODY_JOINTS] =
            std::array::from_fn(|j| sub(displacement[j], mat_vec(&blend[j], rest[j])));

        let pose_feature = self.posedirs.as_ref().map(|_| pose_feature(&local));
        let transl = params.transl;
        let vertices = v_shaped
            .par_iter()
            .enumerate()
            .map(|(vertex, &shaped)| {
                let posed = match (&self.posedirs, &pose_feature) {
                    (Some(posedirs), Some(feature)) => {
                        let basis = &posedirs[vertex * 3 * NUM_POSE_BASIS..][..3 * NUM_POSE_BASIS];
                        std::array::from_fn(|k| {
                            shaped[k]
                                + blend_dot(&basis[k * NUM_POSE_BASIS..][..NUM_POSE_BASIS], feature)
                        })
                    }
                    _ => shaped,
                };
                let mut weight_sum = 0.0;
                let mut rotation = [[0.0; 3]; 3];
                let mut shift = [0.0; 3];
                for &(joint, weight) in self.skin_weights(vertex) {
                    let joint = usize::from(joint);
                    weight_sum += weight;
                    for r in 0..3 {
                        for c in 0..3 {
                            rotation[r][c] += weight * blend[joint][r][c];
                        }
                        shift[r] += weight * offset[joint][r];
                    }
                }
                let turned = mat_vec(&rotation, posed);
                std::array::from_fn(|k| weight_sum * posed[k] + turned[k] + shift[k] + transl[k])
            })
            .collect();

        let joints = std::array::from_fn(|j| add(add(rest[j], displacement[j]), transl));
        Ok(PosedBody { vertices, joints })
    }

    /// The template with shape blend shapes applied (`v_shaped`), before any pose.
    pub fn shaped_vertices(&self, betas: &[f64]) -> Result<Vec<[f64; 3]>, BodyError> {
        self.check_betas(betas)?;
        let components = self.num_betas;
        Ok(self
            .v_template
            .par_iter()
            .enumerate()
            .map(|(vertex, template)| {
                std::array::from_fn(|k| {
                    let dirs = &self.shapedirs[(vertex * 3 + k) * components..][..betas.len()];
                    template[k] + blend_dot(dirs, betas)
                })
            })
            .collect())
    }

    /// Rest-pose joint locations for a shape: `J_regressor · v_shaped`.
    pub fn rest_joints(&self, betas: &[f64]) -> Result<[[f64; 3]; NUM_BODY_JOINTS], BodyError> {
        Ok(self.regress_joints(&self.shaped_vertices(betas)?))
    }

    fn regress_joints(&self, vertices: &[[f64; 3]]) -> [[f64; 3]; NUM_BODY_JOINTS] {
        std::array::from_fn(|joint| {
            let mut location = [0.0; 3];
            for &(vertex, weight) in &self.j_regressor[joint] {
                for (sum, coordinate) in location.iter_mut().zip(vertices[vertex as usize]) {
                    *sum += weight * coordinate;
                }
            }
            location
        })
    }

    fn check_betas(&self, betas: &[f64]) -> Result<(), BodyError> {
        if betas.len() > self.num_betas {
            return Err(BodyError::TooManyBetas {
                file: self.origin.clone(),
                expected: self.num_betas,
                found: betas.len(),
            });
        }
        match betas.iter().enumerate().find(|(_, beta)| !beta.is_finite()) {
            Some((index, &found)) => Err(BodyError::NonFiniteParameter {
                field: "betas",
                index,
                found,
            }),
            None => Ok(()),
        }
    }
}

const IDENTITY: Mat3 = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

/// Rotation matrix of an axis-angle vector: I + sin(θ)/θ K + (1 - cos θ)/θ² K², K = [r]ₓ.
/// (1 - cos θ) is written 2 sin²(θ/2) to avoid cancellation at small angles.
pub(crate) fn rodrigues(r: [f64; 3]) -> Mat3 {
    let theta = dot(&r, &r).sqrt();
    if theta == 0.0 {
        return IDENTITY;
    }
    let a = theta.sin() / theta;
    let half_sin = (0.5 * theta).sin();
    let b = 2.0 * half_sin * half_sin / (theta * theta);
    let k = [[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]];
    let k2 = mat_mul(&k, &k);
    std::array::from_fn(|i| std::array::from_fn(|j| IDENTITY[i][j] + a * k[i][j] + b * k2[i][j]))
}

/// SMPL's pose feature: `(R_j - I)` row-major for joints 1..=23, concatenated.
fn pose_feature(local: &[Mat3; NUM_BODY_JOINTS]) -> [f64; NUM_POSE_BASIS] {
    let mut feature = [0.0; NUM_POSE_BASIS];
    for (chunk, rotation) in feature.chunks_exact_mut(9).zip(&local[1..]) {
        chunk.copy_from_slice(minus_identity(rotation).as_flattened());
    }
    feature
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// A long dot product (blend-shape bases) summed in four interleaved lanes, so the additions do not
/// wait on each other and vectorise. The order is fixed, so results do not depend on threads.
fn blend_dot(a: &[f64], b: &[f64]) -> f64 {
    let (a_chunks, b_chunks) = (a.chunks_exact(4), b.chunks_exact(4));
    let tail = dot(a_chunks.remainder(), b_chunks.remainder());
    let mut lanes = [0.0; 4];
    for (x, y) in a_chunks.zip(b_chunks) {
        for lane in 0..4 {
            lanes[lane] += x[lane] * y[lane];
        }
    }
    (lanes[0] + lanes[1]) + (lanes[2] + lanes[3]) + tail
}

fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    std::array::from_fn(|k| a[k] + b[k])
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    std::array::from_fn(|k| a[k] - b[k])
}

fn mat_vec(m: &Mat3, v: [f64; 3]) -> [f64; 3] {
    std::array::from_fn(|r| dot(&m[r], &v))
}

fn mat_mul(a: &Mat3, b: &Mat3) -> Mat3 {
    std::array::from_fn(|r| std::array::from_fn(|c| (0..3).map(|k| a[r][k] * b[k][c]).sum()))
}

fn minus_identity(m: &Mat3) -> Mat3 {
    std::array::from_fn(|r| std::array::from_fn(|c| m[r][c] - IDENTITY[r][c]))
}

#[cfg(test)]
mod tests {
    use std::f64::consts::FRAC_PI_2;

    use super::*;
    use crate::joints::SMPL_PARENTS;
    use crate::test_support::{JOINTS, add_vertex, busy_parts, marker_model, noise};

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

    fn distance(a: [f64; 3], b: [f64; 3]) -> f64 {
        dot(&sub(a, b), &sub(a, b)).sqrt()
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
            assert_eq!(rest[3], JOINTS[3]);
        }
    }

    #[test]
    fn rotating_a_joint_moves_only_its_descendants_and_keeps_bone_lengths() {
        let mut parts = marker_model(0, false);
        let mut owner = (0..NUM_BODY_JOINTS).collect::<Vec<_>>();
        for i in 0..48u64 {
            let joint = i as usize % NUM_BODY_JOINTS;
            let location = std::array::from_fn(|k| {
                add(JOINTS[joint], [0.05; 3])[k] * (1.0 + 0.1 * noise(i * 3 + k as u64))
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
            let rest = distance(JOINTS[joint], JOINTS[parent]);
            let found = distance(posed.joints[joint], posed.joints[parent]);
            assert!(
                (found - rest).abs() < 1e-12,
                "bone {parent}->{joint}: {found} vs {rest}"
            );
        }
        // The rotated joint itself stays where it is; only the bones below it turn.
        assert_close(posed.joints[LEFT_HIP], JOINTS[LEFT_HIP], 1e-15);
    }

    #[test]
    fn two_bone_arm_matches_hand_computed_positions() {
        let mut parts = marker_model(0, false);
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
        let mut parts = marker_model(0, false);
        let chest = add_vertex(&mut parts, [0.0, 1.2, 0.1], &[(9, 1.0)]);
        let model = BodyModel::from_parts("root", parts).unwrap();
        let mut params = pose(0, [0.0, FRAC_PI_2, 0.0]);
        params.transl = [1.0, 2.0, 3.0];
        let posed = model.forward(&params).unwrap();
        assert_eq!(posed.joints[0], add(JOINTS[0], params.transl));
        // (0, 0.3, 0.1) from the pelvis turns to (0.1, 0.3, 0).
        assert_close(posed.vertices[chest], [1.1, 3.2, 3.0], 1e-15);
    }

    #[test]
    fn shape_blend_shapes_offset_vertices_and_joints_follow_the_regressor() {
        let mut parts = marker_model(3, false);
        let a = add_vertex(&mut parts, [1.0, 0.0, 0.0], &[(0, 1.0)]);
        let b = add_vertex(&mut parts, [0.0, 1.0, 0.0], &[(0, 1.0)]);
        // shapedirs[v, k, l]
        let dirs =
            |parts: &mut crate::model::BodyModelParts, v: usize, k: usize, l: usize, x: f64| {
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
        assert_eq!(joints[3], JOINTS[3]);

        // Missing betas are zeros: only beta 0 acts.
        assert_eq!(model.shaped_vertices(&[0.5]).unwrap()[a], [2.0, 0.0, 0.0]);
        // The posed pelvis is J0(betas) + transl whatever the pose.
        let mut params = pose(0, [0.3, 0.2, 0.1]);
        params.betas = betas.to_vec();
        params.body_pose[12] = [1.0, 0.0, 0.0];
        params.transl = [0.0, 0.0, 5.0];
        assert_eq!(
            model.forward(&params).unwrap().joints[0],
            add(JOINTS[0], params.transl)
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

    #[test]
    fn pose_blend_shapes_follow_the_rotation_matrix_entries() {
        let mut parts = marker_model(0, true);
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
            add(
                JOINTS[0],
                mat_vec(&rodrigues([0.0, 0.0, angle]), [0.0, -0.4, 0.0]),
            ),
            1e-15,
        );
    }

    #[test]
    fn all_zero_posedirs_are_dropped() {
        let model = BodyModel::from_parts("zeros", marker_model(0, true)).unwrap();
        assert!(!model.has_pose_blend_shapes());
    }

    #[test]
    fn rodrigues_matches_closed_forms() {
        let r = rodrigues([0.0, 0.0, FRAC_PI_2]);
        let expected = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]];
        for (row, expected) in r.iter().zip(expected) {
            assert_close(*row, expected, 1e-15);
        }
        // Half a turn about (1, 1, 0)/√2: R = 2 n nᵀ - I.
        let n = [1.0 / 2f64.sqrt(), 1.0 / 2f64.sqrt(), 0.0];
        let r = rodrigues(n.map(|x| x * std::f64::consts::PI));
        for i in 0..3 {
            let expected = std::array::from_fn(|j| 2.0 * n[i] * n[j] - IDENTITY[i][j]);
            assert_close(r[i], expected, 1e-15);
        }
        // Tiny angles: R = I + K + K²/2 to third order, with no cancellation blow-up
        // (row 0 of K is (0, -r_z, r_y), of K² is (-r_y² - r_z², r_x r_y, r_x r_z)).
        let tiny = rodrigues([1e-9, -2e-9, 3e-9]);
        assert_close(tiny[0], [1.0, -3e-9 - 1e-18, -2e-9 + 1.5e-18], 1e-26);
        assert_eq!(rodrigues([0.0; 3]), IDENTITY);
    }

    #[test]
    fn non_finite_parameters_are_rejected_by_field() {
        let model = BodyModel::from_parts("nan", marker_model(2, false)).unwrap();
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
        let output = crate::test_support::python(script, &[path.as_os_str(), json.as_ref()]);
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
}
