//! The in-memory body model: what a SMPL-format file holds, validated once so that the forward pass
//! can trust it, and stored sparsely where SMPL data is sparse (skinning weights, joint regressor).

use std::collections::BTreeMap;

use crate::error::BodyError;
use crate::joints::{Gender, NUM_BODY_JOINTS, NUM_POSE_BASIS};

/// How far a vertex's skinning weights may sum from 1 (SMPL files store them as float32).
pub const WEIGHT_SUM_TOLERANCE: f64 = 1e-3;

/// Prefixes of the optional per-model texture masks (`(H, W)` uint8) the open-body builder stores.
pub const EXTRA_PREFIXES: [&str; 2] = ["tex_", "skin_"];

/// Texture coordinates: `vt` (T, 2) and, per face, the indices `ft` into `vt`.
#[derive(Clone, Debug, PartialEq)]
pub struct Uvs {
    pub vt: Vec<[f64; 2]>,
    pub ft: Vec<[u32; 3]>,
}

/// An `(H, W)` uint8 image stored with the model (row-major), such as a texture region mask.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Mask {
    pub height: usize,
    pub width: usize,
    pub data: Vec<u8>,
}

/// Everything a SMPL-format model consists of, in plain dense form.
///
/// This is the exchange type between files and [`BodyModel`]: the loaders build it from the file's
/// arrays, builders (the open body) fill it directly, and [`BodyModel::from_parts`] validates it.
#[derive(Clone, Debug, PartialEq)]
pub struct BodyModelParts {
    /// `v_template` (V, 3): the rest-pose mesh at zero shape.
    pub v_template: Vec<[f64; 3]>,
    /// `f` (F, 3): triangles as vertex indices.
    pub faces: Vec<[u32; 3]>,
    /// `vt` and `ft`, when the model has texture coordinates.
    pub uvs: Option<Uvs>,
    /// Row 0 of `kintree_table`: each joint's parent, `None` for the root.
    pub parents: [Option<usize>; NUM_BODY_JOINTS],
    /// `shapedirs` (V, 3, B) in C order.
    pub shapedirs: Vec<f64>,
    /// B, the number of shape components in `shapedirs`.
    pub num_betas: usize,
    /// `posedirs` (V, 3, 207) in C order, or `None` for a model without pose blend shapes.
    pub posedirs: Option<Vec<f64>>,
    /// `J_regressor` (24, V) as one list of `(vertex, weight)` per joint.
    pub j_regressor: Vec<Vec<(u32, f64)>>,
    /// `weights` (V, 24): each vertex's linear-blend-skinning weight per joint.
    pub weights: Vec<[f64; NUM_BODY_JOINTS]>,
    pub gender: Gender,
    /// Arrays named `tex_*` or `skin_*`, kept by name.
    pub extras: BTreeMap<String, Mask>,
}

/// A validated SMPL-family body model (24 joints), ready for [`BodyModel::forward`].
#[derive(Clone, Debug)]
pub struct BodyModel {
    pub(crate) origin: String,
    pub(crate) sha256: Option<String>,
    pub(crate) gender: Gender,
    pub(crate) v_template: Vec<[f64; 3]>,
    pub(crate) faces: Vec<[u32; 3]>,
    pub(crate) uvs: Option<Uvs>,
    pub(crate) parents: [Option<usize>; NUM_BODY_JOINTS],
    pub(crate) num_betas: usize,
    pub(crate) shapedirs: Vec<f64>,
    /// Absent when the file's posedirs are all zero, so the forward pass skips that work.
    pub(crate) posedirs: Option<Vec<f64>>,
    pub(crate) j_regressor: Vec<Vec<(u32, f64)>>,
    pub(crate) skin: SparseWeights,
    pub(crate) extras: BTreeMap<String, Mask>,
}

impl BodyModel {
    /// Validates `parts` and builds the model. `origin` names where the data came from (a file path,
    /// or a label such as "open body") and appears in every error message.
    pub fn from_parts(origin: &str, parts: BodyModelParts) -> Result<Self, BodyError> {
        let file = origin;
        let vertex_count = parts.v_template.len();
        if vertex_count == 0 || vertex_count > u32::MAX as usize {
            let expected = "between 1 and 2^32 - 1 vertices (faces index them as uint32)";
            return Err(invalid(file, "v_template", expected, vertex_count));
        }
        check_finite(file, "v_template", parts.v_template.iter().flatten())?;
        check_triangles(file, "f", &parts.faces, vertex_count)?;
        if let Some(uvs) = &parts.uvs {
            check_finite(file, "vt", uvs.vt.iter().flatten())?;
            if uvs.ft.len() != parts.faces.len() {
                return Err(BodyError::Shape {
                    file: file.to_owned(),
                    key: "ft".to_owned(),
                    expected: format!("({}, 3), one row per face of `f`", parts.faces.len()),
                    found: vec![uvs.ft.len(), 3],
                });
            }
            check_triangles(file, "ft", &uvs.ft, uvs.vt.len())?;
        }
        check_tree(file, &parts.parents)?;

        let shape_len = vertex_count * 3 * parts.num_betas;
        if parts.shapedirs.len() != shape_len {
            return Err(flat_shape(
                file,
                "shapedirs",
                format!("(V, 3, B) = ({vertex_count}, 3, {})", parts.num_betas),
                parts.shapedirs.len(),
            ));
        }
        check_finite(file, "shapedirs", &parts.shapedirs)?;

        let posedirs = match parts.posedirs {
            Some(posedirs) => {
                if posedirs.len() != vertex_count * 3 * NUM_POSE_BASIS {
                    return Err(flat_shape(
                        file,
                        "posedirs",
                        format!("(V, 3, {NUM_POSE_BASIS}) = ({vertex_count}, 3, {NUM_POSE_BASIS})"),
                        posedirs.len(),
                    ));
                }
                check_finite(file, "posedirs", &posedirs)?;
                posedirs
                    .iter()
                    .any(|&value| value != 0.0)
                    .then_some(posedirs)
            }
            None => None,
        };

        let j_regressor = sparse_rows(
            file,
            "J_regressor",
            parts.j_regressor,
            NUM_BODY_JOINTS,
            vertex_count,
        )?;

        if parts.weights.len() != vertex_count {
            return Err(BodyError::Shape {
                file: file.to_owned(),
                key: "weights".to_owned(),
                expected: format!("(V, 24) = ({vertex_count}, 24), V from `v_template`"),
                found: vec![parts.weights.len(), NUM_BODY_JOINTS],
            });
        }
        let skin = sparse_weights(file, &parts.weights)?;

        for (name, mask) in &parts.extras {
            if !EXTRA_PREFIXES.iter().any(|prefix| name.starts_with(prefix)) {
                return Err(invalid(
                    file,
                    name,
                    "an extra array name starting with `tex_` or `skin_`",
                    name,
                ));
            }
            if mask.data.len() != mask.height * mask.width {
                return Err(flat_shape(
                    file,
                    name,
                    format!("(H, W) = ({}, {}) uint8 values", mask.height, mask.width),
                    mask.data.len(),
                ));
            }
        }

        Ok(Self {
            origin: origin.to_owned(),
            sha256: None,
            gender: parts.gender,
            v_template: parts.v_template,
            faces: parts.faces,
            uvs: parts.uvs,
            parents: parts.parents,
            num_betas: parts.num_betas,
            shapedirs: parts.shapedirs,
            posedirs,
            j_regressor,
            skin,
            extras: parts.extras,
        })
    }

    /// The model in dense form again (posedirs as `None` when the model has none).
    pub fn to_parts(&self) -> BodyModelParts {
        let weights = (0..self.num_vertices())
            .map(|vertex| {
                let mut row = [0.0; NUM_BODY_JOINTS];
                for &(joint, weight) in self.skin_weights(vertex) {
                    row[usize::from(joint)] = weight;
                }
                row
            })
            .collect();
        BodyModelParts {
            v_template: self.v_template.clone(),
            faces: self.faces.clone(),
            uvs: self.uvs.clone(),
            parents: self.parents,
            shapedirs: self.shapedirs.clone(),
            num_betas: self.num_betas,
            posedirs: self.posedirs.clone(),
            j_regressor: self.j_regressor.clone(),
            weights,
            gender: self.gender,
            extras: self.extras.clone(),
        }
    }

    /// The file path (or in-memory label) this model came from.
    pub fn origin(&self) -> &str {
        &self.origin
    }

    /// Lowercase hex SHA-256 of the model file's bytes; `None` for a model built in memory.
    pub fn sha256(&self) -> Option<&str> {
        self.sha256.as_deref()
    }

    pub fn gender(&self) -> Gender {
        self.gender
    }

    pub fn num_vertices(&self) -> usize {
        self.v_template.len()
    }

    pub fn num_faces(&self) -> usize {
        self.faces.len()
    }

    /// Number of shape components B; shorter `betas` are zero-padded, longer ones are an error.
    pub fn num_betas(&self) -> usize {
        self.num_betas
    }

    pub fn v_template(&self) -> &[[f64; 3]] {
        &self.v_template
    }

    pub fn faces(&self) -> &[[u32; 3]] {
        &self.faces
    }

    pub fn uvs(&self) -> Option<&Uvs> {
        self.uvs.as_ref()
    }

    pub fn parents(&self) -> &[Option<usize>; NUM_BODY_JOINTS] {
        &self.parents
    }

    /// Whether posedirs has any nonzero entry (the open body has none).
    pub fn has_pose_blend_shapes(&self) -> bool {
        self.posedirs.is_some()
    }

    /// The nonzero `(joint, weight)` skinning weights of `vertex`. Panics if `vertex` is not below
    /// [`BodyModel::num_vertices`].
    pub fn skin_weights(&self, vertex: usize) -> &[(u8, f64)] {
        &self.skin.entries[self.skin.offsets[vertex]..self.skin.offsets[vertex + 1]]
    }

    /// The nonzero `(vertex, weight)` entries of `J_regressor` row `joint`, by vertex index.
    /// Panics if `joint` is not below 24.
    pub fn j_regressor_row(&self, joint: usize) -> &[(u32, f64)] {
        &self.j_regressor[joint]
    }

    /// The `tex_*` / `skin_*` masks stored with the model, by name.
    pub fn extras(&self) -> &BTreeMap<String, Mask> {
        &self.extras
    }

    pub fn extra(&self, name: &str) -> Option<&Mask> {
        self.extras.get(name)
    }
}

fn invalid(file: &str, key: &str, expected: &str, found: impl ToString) -> BodyError {
    BodyError::Invalid {
        file: file.to_owned(),
        key: key.to_owned(),
        expected: expected.to_owned(),
        found: found.to_string(),
    }
}

fn flat_shape(file: &str, key: &str, expected: String, found_len: usize) -> BodyError {
    BodyError::Shape {
        file: file.to_owned(),
        key: key.to_owned(),
        expected: format!("{expected} (flattened)"),
        found: vec![found_len],
    }
}

/// Rejects NaN and infinities, naming the first offending flat index.
pub(crate) fn check_finite<'a>(
    file: &str,
    key: &str,
    values: impl IntoIterator<Item = &'a f64>,
) -> Result<(), BodyError> {
    match values
        .into_iter()
        .enumerate()
        .find(|(_, value)| !value.is_finite())
    {
        Some((index, &value)) => Err(BodyError::NonFinite {
            file: file.to_owned(),
            key: key.to_owned(),
            index,
            value,
        }),
        None => Ok(()),
    }
}

fn check_triangles(
    file: &str,
    key: &str,
    triangles: &[[u32; 3]],
    count: usize,
) -> Result<(), BodyError> {
    for (row, triangle) in triangles.iter().enumerate() {
        if let Some(&found) = triangle.iter().find(|&&index| index as usize >= count) {
            return Err(BodyError::IndexOutOfRange {
                file: file.to_owned(),
                key: key.to_owned(),
                row,
                found: i64::from(found),
                count,
            });
        }
    }
    Ok(())
}

/// The forward pass walks joints in index order, so every parent must come before its children.
fn check_tree(file: &str, parents: &[Option<usize>; NUM_BODY_JOINTS]) -> Result<(), BodyError> {
    let problem = |problem: String| BodyError::Kintree {
        file: file.to_owned(),
        problem,
    };
    if let Some(parent) = parents[0] {
        return Err(problem(format!(
            "expected joint 0 to be the root without a parent, found parent {parent}"
        )));
    }
    for (joint, parent) in parents.iter().enumerate().skip(1) {
        match parent {
            None => {
                return Err(problem(format!(
                    "expected only joint 0 to have no parent, found joint {joint} without one"
                )));
            }
            Some(parent) if *parent >= joint => {
                return Err(problem(format!(
                    "expected each parent to precede its child, found joint {joint} with parent {parent}"
                )));
            }
            Some(_) => {}
        }
    }
    Ok(())
}

/// Sorts each row of the regressor `key` by vertex and drops zeros, so equal regressors compare
/// equal however they were given; `expected_rows` joints, indices below `vertex_count`.
pub(crate) fn sparse_rows(
    file: &str,
    key: &str,
    rows: Vec<Vec<(u32, f64)>>,
    expected_rows: usize,
    vertex_count: usize,
) -> Result<Vec<Vec<(u32, f64)>>, BodyError> {
    if rows.len() != expected_rows {
        return Err(BodyError::Shape {
            file: file.to_owned(),
            key: key.to_owned(),
            expected: format!("({expected_rows}, V) = ({expected_rows}, {vertex_count})"),
            found: vec![rows.len(), vertex_count],
        });
    }
    rows.into_iter()
        .enumerate()
        .map(|(joint, mut row)| {
            check_finite(file, key, row.iter().map(|(_, weight)| weight))?;
            row.retain(|&(_, weight)| weight != 0.0);
            row.sort_by_key(|&(vertex, _)| vertex);
            for pair in row.windows(2) {
                if pair[0].0 == pair[1].0 {
                    return Err(invalid(
                        file,
                        key,
                        "at most one entry per (joint, vertex)",
                        format!("two entries for joint {joint}, vertex {}", pair[0].0),
                    ));
                }
            }
            if let Some(&(vertex, _)) = row
                .last()
                .filter(|(vertex, _)| *vertex as usize >= vertex_count)
            {
                return Err(BodyError::IndexOutOfRange {
                    file: file.to_owned(),
                    key: key.to_owned(),
                    row: joint,
                    found: i64::from(vertex),
                    count: vertex_count,
                });
            }
            Ok(row)
        })
        .collect()
}

/// Skinning weights without the zeros (SMPL vertices have at most a handful of nonzero weights):
/// vertex `v`'s `(joint, weight)` pairs are `entries[offsets[v]..offsets[v + 1]]`.
#[derive(Clone, Debug)]
pub(crate) struct SparseWeights {
    offsets: Vec<usize>,
    entries: Vec<(u8, f64)>,
}

fn sparse_weights(
    file: &str,
    weights: &[[f64; NUM_BODY_JOINTS]],
) -> Result<SparseWeights, BodyError> {
    check_finite(file, "weights", weights.iter().flatten())?;
    let mut offsets = Vec::with_capacity(weights.len() + 1);
    let mut entries = Vec::new();
    offsets.push(0);
    for (vertex, row) in weights.iter().enumerate() {
        if let Some((joint, &found)) = row.iter().enumerate().find(|(_, weight)| **weight < 0.0) {
            return Err(BodyError::NegativeWeight {
                file: file.to_owned(),
                vertex,
                joint,
                found,
            });
        }
        let sum: f64 = row.iter().sum();
        if (sum - 1.0).abs() > WEIGHT_SUM_TOLERANCE {
            return Err(BodyError::WeightSum {
                file: file.to_owned(),
                vertex,
                found: sum,
                tolerance: WEIGHT_SUM_TOLERANCE,
            });
        }
        entries.extend(
            (0u8..)
                .zip(row)
                .filter(|(_, weight)| **weight != 0.0)
                .map(|(joint, &weight)| (joint, weight)),
        );
        offsets.push(entries.len());
    }
    Ok(SparseWeights { offsets, entries })
}
