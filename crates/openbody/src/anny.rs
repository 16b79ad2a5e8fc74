//! A port of the default `anny.Anny()` forward pass (rig "anny", topology "anny", pose
//! parameterisation "local-ref", no local changes or facial actions), following the numpy spec.

use nalgebra::{Matrix3, Matrix4, Vector3};
use rayon::prelude::*;

use crate::anny_bone_data::AnnyBoneData;
use crate::error::OpenBodyError;
use crate::phenotype::{AGE, Phenotype, age_anchors, shape_coefficient, variation_weights};
use crate::rig::{Rig, parse_skeleton, reduce_rig};
use crate::shapes::{ShapeSpec, SparseShape, parse_target, phenotype_shapes};
use crate::topology::{Topology, build_topology};
use crate::wheel::Wheel;

const BASE_OBJ: &str = "mpfb2/3dobjs/base.obj";
const RIG_JSON: &str = "mpfb2/rigs/standard/rig.default.json";
const WEIGHTS_JSON: &str = "mpfb2/rigs/standard/weights.default.json";

/// The Anny model: mesh, rig, phenotype blend shapes and the precomputed bone data.
///
/// Blend shapes are loaded only for the ages the caller asks for (a shape whose age anchor cannot get a
/// nonzero weight would only cost parse time and memory); evaluating another age is an error.
pub struct AnnyModel {
    pub topology: Topology,
    pub rig: Rig,
    shapes: Vec<ShapeSpec>,
    /// Per shape, its offsets when loaded.
    offsets: Vec<Option<SparseShape>>,
    ages: (f64, f64),
    bone_data: AnnyBoneData,
}

/// The unposed body for one phenotype.
#[derive(Clone, Debug)]
pub struct RestBody {
    pub vertices: Vec<[f64; 3]>,
    /// Bone heads (m).
    pub heads: Vec<Vector3<f64>>,
    /// Bone rest orientations (the nearest rotations to the blended Procrustes covariances).
    pub orientations: Vec<Matrix3<f64>>,
}

/// The posed body.
#[derive(Clone, Debug)]
pub struct PosedBody {
    pub vertices: Vec<[f64; 3]>,
    /// Bone frames `W_j` (rotation and joint position).
    pub bone_poses: Vec<Matrix4<f64>>,
}

impl AnnyModel {
    /// Reads the mesh, rig, precomputed bone data and the phenotype shapes reachable for anny ages in
    /// `[min_age, max_age]` (a sub-range of [0, 1]) from the wheel. `progress` receives one line per stage.
    pub fn load(
        wheel: &Wheel,
        min_age: f64,
        max_age: f64,
        progress: &mut dyn FnMut(&str),
    ) -> Result<Self, OpenBodyError> {
        if !(0.0 <= min_age && min_age <= max_age && max_age <= 1.0) {
            return Err(OpenBodyError::Argument {
                what: "age range to load",
                expected: "0 <= min_age <= max_age <= 1".into(),
                found: format!("[{min_age}, {max_age}]"),
            });
        }
        let obj_text = wheel.read_data(BASE_OBJ)?;
        let obj_text = std::str::from_utf8(&obj_text)
            .map_err(|e| wheel.content_error(BASE_OBJ, "text", "UTF-8", e.to_string()))?;
        let obj = crate::obj::parse_obj(obj_text).map_err(|e| {
            wheel.content_error(BASE_OBJ, &format!("line {}", e.line), e.expected, e.found)
        })?;
        let topology = build_topology(&obj)
            .map_err(|e| wheel.content_error(BASE_OBJ, e.what, e.expected, e.found))?;
        progress(&format!(
            "mesh: {} vertices, {} triangles",
            topology.template.len(),
            topology.triangles.len()
        ));

        let archive = wheel.archive()?;
        let shapes = phenotype_shapes(|member| wheel.has_data(&archive, member));
        drop(archive);
        let bone_data = AnnyBoneData::load(wheel, &shapes)?;
        let skeleton = parse_skeleton(&wheel.read_data(RIG_JSON)?)
            .map_err(|e| wheel.content_error(RIG_JSON, &e.what, e.expected, e.found))?;
        let rig = reduce_rig(
            &skeleton,
            &bone_data.bone_labels,
            &wheel.read_data(WEIGHTS_JSON)?,
            &topology.base_vertex_indices,
            obj.positions.len(),
        )
        .map_err(|e| wheel.content_error(WEIGHTS_JSON, &e.what, e.expected, e.found))?;
        progress(&format!("rig: {} bones", rig.labels.len()));

        let wanted: Vec<bool> = shapes
            .iter()
            .map(|s| age_reachable(s.age - AGE.start, min_age, max_age))
            .collect();
        // Each worker reads its members through its own archive handle; results keep the shape order.
        let offsets = shapes
            .par_iter()
            .zip(&wanted)
            .map_init(
                || wheel.archive(),
                |archive, (shape, &wanted)| -> Result<Option<SparseShape>, OpenBodyError> {
                    if !wanted {
                        return Ok(None);
                    }
                    let archive = archive.as_mut().map_err(|e| clone_error(e, wheel))?;
                    let bytes = wheel.read_data_from(archive, &shape.member)?;
                    parse_target(&bytes, &topology.base_to_mesh)
                        .map(Some)
                        .map_err(|e| {
                            wheel.content_error(
                                &shape.member,
                                &format!("line {}", e.line),
                                e.expected,
                                e.found,
                            )
                        })
                },
            )
            .collect::<Result<Vec<_>, _>>()?;
        let loaded = offsets.iter().filter(|o| o.is_some()).count();
        progress(&format!(
            "phenotype shapes: {loaded} of {} loaded for ages [{min_age}, {max_age}]",
            shapes.len()
        ));
        Ok(Self {
            topology,
            rig,
            shapes,
            offsets,
            ages: (min_age, max_age),
            bone_data,
        })
    }

    pub fn bone_count(&self) -> usize {
        self.rig.labels.len()
    }

    /// The nonzero phenotype-shape coefficients `(shape, c)` of `phenotype`.
    pub fn coefficients(&self, phenotype: &Phenotype) -> Result<Vec<(usize, f64)>, OpenBodyError> {
        phenotype.validate()?;
        if !(self.ages.0..=self.ages.1).contains(&phenotype.age) {
            return Err(OpenBodyError::Phenotype {
                name: "age",
                expected: format!(
                    "a value in [{}, {}], the ages this model was loaded for",
                    self.ages.0, self.ages.1
                ),
                found: phenotype.age.to_string(),
            });
        }
        let weights = variation_weights(phenotype);
        let mut nonzero = Vec::new();
        for (index, shape) in self.shapes.iter().enumerate() {
            let c = shape_coefficient(&shape.mask, &weights);
            if c != 0.0 {
                nonzero.push((index, c));
            }
        }
        Ok(nonzero)
    }

    /// The rest mesh, bone heads and rest orientations of `phenotype`.
    pub fn rest(&self, phenotype: &Phenotype) -> Result<RestBody, OpenBodyError> {
        let coefficients = self.coefficients(phenotype)?;
        let mut vertices = self.topology.template.clone();
        let mut heads = self.bone_data.heads.clone();
        let mut covariances = self.bone_data.orientation_covariances.clone();
        for &(shape, c) in &coefficients {
            // Guaranteed by the age check in `coefficients`: a shape with c != 0 was loaded.
            let Some(offsets) = &self.offsets[shape] else {
                return Err(OpenBodyError::Numerical {
                    what: format!("shape {}", self.shapes[shape].label),
                    detail: "has a nonzero coefficient but was not loaded".into(),
                });
            };
            for &(v, d) in offsets {
                let p = &mut vertices[v as usize];
                for k in 0..3 {
                    p[k] += c * d[k];
                }
            }
            for (head, delta) in heads.iter_mut().zip(&self.bone_data.head_shapes[shape]) {
                *head += delta * c;
            }
            for (m, delta) in covariances
                .iter_mut()
                .zip(&self.bone_data.covariance_shapes[shape])
            {
                *m += delta * c;
            }
        }
        let orientations = covariances
            .iter()
            .map(nearest_rotation)
            .collect::<Result<Vec<_>, _>>()?;
        Ok(RestBody {
            vertices,
            heads,
            orientations,
        })
    }

    /// Poses `rest` with `local-ref` deltas: one 4x4 `[D_j | d_j]` per bone, identity = Anny's reference
    /// A-pose with the root head at the origin. `D_j` rotates bone j about its head in world-aligned axes
    /// of the reference pose, `d_0` places the root.
    pub fn pose(
        &self,
        rest: &RestBody,
        deltas: &[Matrix4<f64>],
    ) -> Result<PosedBody, OpenBodyError> {
        let bone_poses = self.bone_frames(rest, deltas)?;
        let transforms: Vec<Matrix4<f64>> = bone_poses
            .iter()
            .zip(rest.orientations.iter().zip(&rest.heads))
            .map(|(w, (r, h))| {
                let (w_rotation, w_translation) = split(w);
                let rotation = w_rotation * r.transpose();
                compose(&rotation, &(w_translation - rotation * h))
            })
            .collect();
        let vertices = rest
            .vertices
            .iter()
            .zip(&self.rig.weights)
            .map(|(v, weights)| {
                let mut blend = Matrix4::zeros();
                for &(bone, w) in weights {
                    blend += transforms[bone as usize] * w;
                }
                let p = blend.fixed_view::<3, 3>(0, 0) * Vector3::from(*v)
                    + blend.fixed_view::<3, 1>(0, 3);
                [p.x, p.y, p.z]
            })
            .collect();
        Ok(PosedBody {
            vertices,
            bone_poses,
        })
    }

    /// The posed bone frames `W_j` of `local-ref` deltas (rotation and joint position), without skinning.
    pub fn bone_frames(
        &self,
        rest: &RestBody,
        deltas: &[Matrix4<f64>],
    ) -> Result<Vec<Matrix4<f64>>, OpenBodyError> {
        let bones = self.bone_count();
        if deltas.len() != bones {
            return Err(OpenBodyError::Argument {
                what: "local-ref pose deltas",
                expected: format!("{bones} 4x4 matrices, one per bone"),
                found: deltas.len().to_string(),
            });
        }
        let reference = &self.bone_data.reference_orientations;
        let (h, r) = (&rest.heads, &rest.orientations);
        let mut frames: Vec<Matrix4<f64>> = Vec::with_capacity(bones);
        for (j, delta) in deltas.iter().enumerate() {
            let (rotation, translation) = split(delta);
            let frame = match self.rig.parents[j] {
                None => compose(
                    &(reference[j].transpose() * rotation * reference[j]),
                    &(reference[j].transpose() * translation),
                ),
                Some(p) => {
                    // The child's rest offset in the parent's reference orientation (the root's is the identity).
                    let to_reference = if self.rig.parents[p].is_none() {
                        Matrix3::identity()
                    } else {
                        reference[p] * r[p].transpose()
                    };
                    let offset = to_reference * (h[j] - h[p]);
                    let local = compose(
                        &(reference[p].transpose() * rotation * reference[j]),
                        &(reference[p].transpose() * (translation + offset)),
                    );
                    frames[p] * local
                }
            };
            frames.push(frame);
        }
        Ok(frames)
    }

    /// `rest` followed by `pose`.
    pub fn forward(
        &self,
        phenotype: &Phenotype,
        deltas: &[Matrix4<f64>],
    ) -> Result<PosedBody, OpenBodyError> {
        self.pose(&self.rest(phenotype)?, deltas)
    }

    /// Identity deltas (the reference A-pose).
    pub fn identity_pose(&self) -> Vec<Matrix4<f64>> {
        vec![Matrix4::identity(); self.bone_count()]
    }

    /// Bone index by label.
    pub fn bone(&self, label: &str) -> Result<usize, OpenBodyError> {
        self.rig
            .labels
            .iter()
            .position(|l| l == label)
            .ok_or_else(|| OpenBodyError::Argument {
                what: "bone label",
                expected: "one of the 104 anny bones".into(),
                found: label.into(),
            })
    }

    /// Bone reference orientations `U_j` (fixed, shape independent).
    pub fn reference_orientations(&self) -> &[Matrix3<f64>] {
        &self.bone_data.reference_orientations
    }
}

/// Whether some age in `[min, max]` gives age anchor `anchor` a nonzero hat weight: the weight is
/// positive strictly between the neighbouring anchors.
fn age_reachable(anchor: usize, min: f64, max: f64) -> bool {
    let anchors = age_anchors();
    let below = anchor
        .checked_sub(1)
        .map_or(f64::NEG_INFINITY, |i| anchors[i]);
    let above = anchors.get(anchor + 1).copied().unwrap_or(f64::INFINITY);
    below < max && above > min
}

fn clone_error(error: &OpenBodyError, wheel: &Wheel) -> OpenBodyError {
    OpenBodyError::Member {
        path: wheel.path().to_path_buf(),
        member: "(archive)".into(),
        detail: error.to_string(),
    }
}

fn split(m: &Matrix4<f64>) -> (Matrix3<f64>, Vector3<f64>) {
    (
        m.fixed_view::<3, 3>(0, 0).into_owned(),
        m.fixed_view::<3, 1>(0, 3).into_owned(),
    )
}

fn compose(rotation: &Matrix3<f64>, translation: &Vector3<f64>) -> Matrix4<f64> {
    let mut m = Matrix4::identity();
    m.fixed_view_mut::<3, 3>(0, 0).copy_from(rotation);
    m.fixed_view_mut::<3, 1>(0, 3).copy_from(translation);
    m
}

/// The rotation closest to `m` (special orthogonal Procrustes): `U diag(1, 1, det(U V^T)) V^T`, the
/// sign flip on the singular vector of the smallest singular value.
pub fn nearest_rotation(m: &Matrix3<f64>) -> Result<Matrix3<f64>, OpenBodyError> {
    let svd = m.svd(true, true);
    let (Some(mut u), Some(v_t)) = (svd.u, svd.v_t) else {
        return Err(OpenBodyError::Numerical {
            what: "bone orientation SVD".into(),
            detail: format!("did not converge for {m}"),
        });
    };
    let smallest = svd.singular_values.imin();
    if (u * v_t).determinant() < 0.0 {
        u.column_mut(smallest).neg_mut();
    }
    Ok(u * v_t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_rotation_recovers_a_rotation_from_a_scaled_one_and_fixes_reflections() {
        let rotation = nalgebra::Rotation3::from_euler_angles(0.3, -0.7, 1.1).into_inner();
        let scaled = rotation * Matrix3::from_diagonal(&Vector3::new(2.0, 1.5, 0.5));
        assert!((nearest_rotation(&scaled).unwrap() - rotation).norm() < 1e-12);
        let reflected =
            nearest_rotation(&Matrix3::from_diagonal(&Vector3::new(1.0, 2.0, -0.1))).unwrap();
        assert!(
            (reflected - Matrix3::identity()).norm() < 1e-12,
            "{reflected}"
        );
    }

    #[test]
    fn age_reachability_follows_the_hat_supports() {
        // Adults (0.77-0.89) reach only young (anchor 3) and old (anchor 4).
        let reachable: Vec<usize> = (0..5).filter(|&a| age_reachable(a, 0.77, 0.89)).collect();
        assert_eq!(reachable, [3, 4]);
        // Exactly at the young anchor, child and old get weight 0.
        let young = age_anchors()[3];
        let at_young: Vec<usize> = (0..5).filter(|&a| age_reachable(a, young, young)).collect();
        assert_eq!(at_young, [3]);
        assert_eq!(
            (0..5).filter(|&a| age_reachable(a, 0.0, 1.0)).count(),
            4,
            "the newborn is unreachable"
        );
    }
}
