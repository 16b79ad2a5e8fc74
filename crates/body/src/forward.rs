//! The SMPL forward pass (smplx's `lbs()`), in f64: shape blend shapes, joint regression, pose blend
//! shapes, the rigid transforms along the kinematic tree, and linear blend skinning.

use glam::DVec3;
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

/// A body's shape in the rest pose, before any pose (smplx's `v_shaped` and `J`): what posing
/// starts from. A sampler that needs the rest joints before it poses (to place the root, say)
/// computes this once per set of betas instead of twice.
#[derive(Clone, Debug, PartialEq)]
pub struct RestShape {
    betas: Vec<f64>,
    vertices: Vec<[f64; 3]>,
    joints: [[f64; 3]; NUM_BODY_JOINTS],
}

impl RestShape {
    /// The rest-pose joint locations, `J_regressor · v_shaped`.
    pub fn joints(&self) -> &[[f64; 3]; NUM_BODY_JOINTS] {
        &self.joints
    }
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
        self.pose_rest_shape(&self.rest_shape(&params.betas)?, params)
    }

    /// [`Self::forward`] from the rest shape of `params.betas`, already computed: the same
    /// result. A shape of other betas is an error.
    pub fn forward_from(
        &self,
        shape: &RestShape,
        params: &SmplParams,
    ) -> Result<PosedBody, BodyError> {
        params.check_finite()?;
        if shape.betas != params.betas {
            return Err(BodyError::RestShapeMismatch {
                file: self.origin.clone(),
                shape: shape.betas.clone(),
                params: params.betas.clone(),
            });
        }
        self.pose_rest_shape(shape, params)
    }

    fn pose_rest_shape(
        &self,
        shape: &RestShape,
        params: &SmplParams,
    ) -> Result<PosedBody, BodyError> {
        let v_shaped = &shape.vertices;
        let rest = shape.joints.map(DVec3::from);

        let local: [Mat3; NUM_BODY_JOINTS] =
            std::array::from_fn(|joint| rodrigues(params.axis_angle(joint)));

        // Joint j moves points x to W_j (x - J_j) + p_j, with W_j its world rotation and p_j its
        // posed location. Stored as M_j = W_j - I and d_j = p_j - J_j, both exactly zero in the rest
        // pose, so the zero pose reproduces the template bit for bit.
        let mut world = [IDENTITY; NUM_BODY_JOINTS];
        let mut displacement = [DVec3::ZERO; NUM_BODY_JOINTS];
        world[0] = local[0];
        for joint in 1..NUM_BODY_JOINTS {
            // from_parts guarantees every joint but the root a parent that precedes it.
            let parent = self.parents[joint].unwrap_or(0);
            world[joint] = mat_mul(&world[parent], &local[joint]);
            let bone = rest[joint] - rest[parent];
            displacement[joint] =
                displacement[parent] + mat_vec(&minus_identity(&world[parent]), bone);
        }
        // Skinning uses x -> (Σw) x + (Σw M_j) x + Σw c_j with c_j = d_j - M_j J_j: smplx's
        // T = Σ w_j A_j applied to x, regrouped.
        let blend: [Mat3; NUM_BODY_JOINTS] = std::array::from_fn(|j| minus_identity(&world[j]));
        let offset: [DVec3; NUM_BODY_JOINTS] =
            std::array::from_fn(|j| displacement[j] - mat_vec(&blend[j], rest[j]));

        let pose_feature = self.posedirs.as_ref().map(|_| pose_feature(&local));
        let transl = DVec3::from(params.transl);
        let vertices = v_shaped
            .par_iter()
            .enumerate()
            .map(|(vertex, &shaped)| {
                let posed = DVec3::from(match (&self.posedirs, &pose_feature) {
                    (Some(posedirs), Some(feature)) => {
                        let basis = &posedirs[vertex * 3 * NUM_POSE_BASIS..][..3 * NUM_POSE_BASIS];
                        std::array::from_fn(|k| {
                            shaped[k]
                                + blend_dot(&basis[k * NUM_POSE_BASIS..][..NUM_POSE_BASIS], feature)
                        })
                    }
                    _ => shaped,
                });
                let mut weight_sum = 0.0;
                let mut rotation = [[0.0; 3]; 3];
                let mut shift = DVec3::ZERO;
                for &(joint, weight) in self.skin_weights(vertex) {
                    let joint = usize::from(joint);
                    weight_sum += weight;
                    for r in 0..3 {
                        for c in 0..3 {
                            rotation[r][c] += weight * blend[joint][r][c];
                        }
                    }
                    shift += weight * offset[joint];
                }
                let turned = mat_vec(&rotation, posed);
                (weight_sum * posed + turned + shift + transl).to_array()
            })
            .collect();

        let joints = std::array::from_fn(|j| (rest[j] + displacement[j] + transl).to_array());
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

    /// The template's joints (zero shape, rest pose): `J_regressor · v_template`.
    pub fn template_joints(&self) -> [[f64; 3]; NUM_BODY_JOINTS] {
        self.regress_joints(&self.v_template)
    }

    /// Rest-pose joint locations for a shape: `J_regressor · v_shaped`.
    pub fn rest_joints(&self, betas: &[f64]) -> Result<[[f64; 3]; NUM_BODY_JOINTS], BodyError> {
        Ok(self.rest_shape(betas)?.joints)
    }

    /// The shaped rest vertices and their joints for `betas`.
    pub fn rest_shape(&self, betas: &[f64]) -> Result<RestShape, BodyError> {
        let vertices = self.shaped_vertices(betas)?;
        Ok(RestShape {
            betas: betas.to_vec(),
            joints: self.regress_joints(&vertices),
            vertices,
        })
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
    let theta = DVec3::from(r).length();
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

/// A long dot product (blend-shape bases) summed in four interleaved lanes, so the additions do not
/// wait on each other and vectorise. The order is fixed, so results do not depend on threads.
fn blend_dot(a: &[f64], b: &[f64]) -> f64 {
    let (a_chunks, b_chunks) = (a.chunks_exact(4), b.chunks_exact(4));
    let tail: f64 = a_chunks
        .remainder()
        .iter()
        .zip(b_chunks.remainder())
        .map(|(x, y)| x * y)
        .sum();
    let mut lanes = [0.0; 4];
    for (x, y) in a_chunks.zip(b_chunks) {
        for lane in 0..4 {
            lanes[lane] += x[lane] * y[lane];
        }
    }
    (lanes[0] + lanes[1]) + (lanes[2] + lanes[3]) + tail
}

fn mat_vec(m: &Mat3, v: DVec3) -> DVec3 {
    DVec3::from_array(m.map(|row| DVec3::from(row).dot(v)))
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

    fn assert_close(found: [f64; 3], expected: [f64; 3], tolerance: f64) {
        for k in 0..3 {
            assert!(
                (found[k] - expected[k]).abs() <= tolerance,
                "found {found:?}, expected {expected:?}"
            );
        }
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
}
