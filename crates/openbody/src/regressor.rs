//! The joint regressor: per SMPL joint, a sparse weighting of nearby skin vertices that reproduces the
//! joint from the vertices over the sampled shape space.

use nalgebra::{DMatrix, DVector};
use pdhuman_body::{NUM_BODY_JOINTS, SMPL_PARENTS};
use rayon::prelude::*;

use crate::convert::smpl_children;
use crate::error::OpenBodyError;

/// Vertices per joint: a local ring of skin around the joint. 160 gave 1.5 mm held-out error, 300 gives
/// 0.35 mm (measured with the cutoff below).
pub const SUPPORT_SIZE: usize = 300;
/// Singular values below this fraction of the largest are treated as zero (directions the samples do
/// not determine keep the prior). 1e-4 under-fits (0.9 mm held out), 1e-8 gives the same as 1e-6.
const RELATIVE_CUTOFF: f64 = 1e-6;

/// One body sample: vertices and joints, in the same frame.
pub struct Sample<'a> {
    pub vertices: &'a [[f64; 3]],
    pub joints: &'a [[f64; 3]; NUM_BODY_JOINTS],
}

/// Per joint, the `SUPPORT_SIZE` skin vertices nearest to it in `template` among those skinned mostly
/// to the joint, its parent or its children (so a knee uses thigh and shin skin, never the other leg).
/// Ties in distance are broken by vertex index, so the choice is deterministic.
pub fn supports(
    template: &[[f64; 3]],
    template_joints: &[[f64; 3]; NUM_BODY_JOINTS],
    weights: &[[f64; NUM_BODY_JOINTS]],
    skin: &[bool],
) -> Vec<Vec<u32>> {
    let dominant: Vec<usize> = weights
        .iter()
        .map(|w| (0..NUM_BODY_JOINTS).fold(0, |best, j| if w[j] > w[best] { j } else { best }))
        .collect();
    (0..NUM_BODY_JOINTS)
        .map(|joint| {
            let mut allowed = vec![joint];
            allowed.extend(SMPL_PARENTS[joint]);
            allowed.extend(smpl_children(joint));
            let mut candidates: Vec<(f64, u32)> = (0..template.len())
                .filter(|&v| skin[v] && allowed.contains(&dominant[v]))
                .map(|v| {
                    (
                        squared_distance(template[v], template_joints[joint]),
                        v as u32,
                    )
                })
                .collect();
            candidates.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            candidates
                .into_iter()
                .take(SUPPORT_SIZE)
                .map(|(_, v)| v)
                .collect()
        })
        .collect()
}

fn squared_distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    (0..3).map(|k| (a[k] - b[k]).powi(2)).sum()
}

/// Solves each joint's weights over its support.
///
/// Two parts, so that large absolute coordinates do not swamp the small shape variations: the weights
/// sum to 1 and reproduce the template's joint exactly (4 linear constraints, met by the smallest change
/// to uniform weights), and within the constraints' null space they fit the training bodies' joint
/// displacements from the template by minimum-norm least squares, truncated below a relative singular
/// value so that directions the samples barely determine keep the uniform prior.
pub fn solve(
    supports: &[Vec<u32>],
    template: &Sample<'_>,
    training: &[Sample<'_>],
) -> Result<Vec<Vec<(u32, f64)>>, OpenBodyError> {
    supports
        .par_iter()
        .enumerate()
        .map(|(joint, support)| {
            let n = support.len();
            let fail = |detail: &str| OpenBodyError::Numerical {
                what: format!("joint regressor of joint {joint} ({n} support vertices)"),
                detail: detail.into(),
            };
            if n < 4 {
                return Err(fail("needs at least 4 skin vertices around the joint"));
            }
            let mut constraints = DMatrix::zeros(4, n);
            let mut constraint_target = DVector::zeros(4);
            constraint_target[0] = 1.0;
            for (i, &v) in support.iter().enumerate() {
                constraints[(0, i)] = 1.0;
                for d in 0..3 {
                    constraints[(d + 1, i)] = template.vertices[v as usize][d];
                }
            }
            for d in 0..3 {
                constraint_target[d + 1] = template.joints[joint][d];
            }
            let uniform = DVector::from_element(n, 1.0 / n as f64);
            let constraint_svd = constraints.clone().svd(true, true);
            let correction = constraint_svd
                .solve(&(&constraint_target - &constraints * &uniform), 1e-12)
                .map_err(fail)?;
            let particular = &uniform + correction;
            // Project out only the constraint directions that are really there (rank may be below 4).
            let largest = constraint_svd.singular_values.max();
            let v_t = constraint_svd
                .v_t
                .as_ref()
                .ok_or_else(|| fail("constraint SVD has no V"))?;
            let mut null_projector = DMatrix::identity(n, n);
            for (row, &sigma) in v_t.row_iter().zip(constraint_svd.singular_values.iter()) {
                if sigma > 1e-12 * largest {
                    null_projector -= row.transpose() * row;
                }
            }

            let rows = 3 * training.len();
            let mut design = DMatrix::zeros(rows, n);
            let mut target = DVector::zeros(rows);
            for (s, sample) in training.iter().enumerate() {
                for d in 0..3 {
                    let row = 3 * s + d;
                    for (i, &v) in support.iter().enumerate() {
                        let v = v as usize;
                        design[(row, i)] = sample.vertices[v][d] - template.vertices[v][d];
                    }
                    target[row] = sample.joints[joint][d] - template.joints[joint][d];
                }
            }
            let residual = &target - &design * &particular;
            let svd = (design * null_projector).svd(true, true);
            let cutoff = RELATIVE_CUTOFF * svd.singular_values.max();
            let step = svd.solve(&residual, cutoff).map_err(fail)?;
            let weights = particular + step;
            Ok(support
                .iter()
                .zip(weights.iter())
                .map(|(&v, &w)| (v, w))
                .collect())
        })
        .collect()
}

/// `sum_i w_i v_i` for one regressor row.
pub fn regress(row: &[(u32, f64)], vertices: &[[f64; 3]]) -> [f64; 3] {
    let mut p = [0.0; 3];
    for &(v, w) in row {
        for k in 0..3 {
            p[k] += w * vertices[v as usize][k];
        }
    }
    p
}

/// The largest distance between regressed and true joints over `samples`.
pub fn max_error(regressor: &[Vec<(u32, f64)>], samples: &[Sample<'_>]) -> f64 {
    samples
        .iter()
        .flat_map(|s| {
            regressor
                .iter()
                .zip(s.joints)
                .map(|(row, joint)| squared_distance(regress(row, s.vertices), *joint).sqrt())
        })
        .fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_a_joint_that_is_an_affine_combination_of_vertices() {
        // Bodies: 6 vertices moving with random-ish coefficients; the joint is 0.7 v0 + 0.3 v3.
        let mut bodies = Vec::new();
        for s in 0..8 {
            let t = s as f64;
            let vertices: Vec<[f64; 3]> = (0..6)
                .map(|v| {
                    [
                        (t * 0.37 + v as f64).sin(),
                        (t * 0.11 * v as f64 + v as f64).cos(),
                        t * 0.05 + v as f64 * 0.2,
                    ]
                })
                .collect();
            let mut joints = [[0.0; 3]; NUM_BODY_JOINTS];
            for k in 0..3 {
                joints[0][k] = 0.7 * vertices[0][k] + 0.3 * vertices[3][k];
            }
            bodies.push((vertices, joints));
        }
        let samples: Vec<Sample<'_>> = bodies
            .iter()
            .map(|(v, j)| Sample {
                vertices: v,
                joints: j,
            })
            .collect();
        let supports: Vec<Vec<u32>> = vec![(0..6).collect(); NUM_BODY_JOINTS];
        let regressor = solve(&supports, &samples[0], &samples[1..]).unwrap();
        let sum: f64 = regressor[0].iter().map(|(_, w)| w).sum();
        assert!((sum - 1.0).abs() < 1e-12, "weights sum to {sum}");
        let error = max_error(&regressor[..1], &samples);
        assert!(error < 1e-9, "error {error}, weights {:?}", regressor[0]);
    }
}
