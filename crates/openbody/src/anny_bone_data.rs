//! Anny's precomputed bone data (`cached/anny.pth`): bone heads and rest-orientation covariances of the
//! template and per blend shape, and the fixed reference orientations of the `local-ref` pose.

use nalgebra::{Matrix3, Vector3};
use pdhuman_pyio::{NpyArray, Origin, load_torch_from_bytes};

use crate::error::OpenBodyError;
use crate::shapes::ShapeSpec;
use crate::wheel::Wheel;

const MEMBER: &str = "cached/anny.pth";

/// Anny's precomputed bone data, with blend-shape rows already matched (by label) to the phenotype
/// shapes.
#[derive(Clone, Debug)]
pub struct AnnyBoneData {
    /// The 104 bones of the anny rig, in rig order.
    pub bone_labels: Vec<String>,
    /// `template_bone_heads` (J, 3).
    pub heads: Vec<Vector3<f64>>,
    /// `bone_template_orientation_matrices` (J, 3, 3): the rest orientation before Procrustes.
    pub orientation_covariances: Vec<Matrix3<f64>>,
    /// `reference_bone_orientations` (J, 3, 3): `U_j` of the `local-ref` pose.
    pub reference_orientations: Vec<Matrix3<f64>>,
    /// Per phenotype shape, its `bone_heads_blendshapes` row (J vectors).
    pub head_shapes: Vec<Vec<Vector3<f64>>>,
    /// Per phenotype shape, its `bone_orientation_blendshapes` row (J matrices).
    pub covariance_shapes: Vec<Vec<Matrix3<f64>>>,
}

impl AnnyBoneData {
    pub fn load(wheel: &Wheel, shapes: &[ShapeSpec]) -> Result<Self, OpenBodyError> {
        let bytes = wheel.read_data(MEMBER)?;
        let member = format!("anny/data/{MEMBER}");
        let origin = Origin::member(wheel.path(), member.clone());
        let torch_error = |source: pdhuman_pyio::PyIoError| OpenBodyError::Torch {
            path: wheel.path().to_path_buf(),
            member: member.clone(),
            source: Box::new(source),
        };
        let root = load_torch_from_bytes(&bytes, &origin).map_err(torch_error)?;
        let get = |key: &str| root.require(key).map_err(|e| torch_error(e.at(&origin)));
        let array = |key: &str, dims: &[usize]| -> Result<Vec<f64>, OpenBodyError> {
            let value = get(key)?;
            let found = value
                .as_array()
                .ok_or_else(|| wheel.content_error(MEMBER, key, "a tensor", value.describe()))?;
            check_shape(wheel, key, found, dims)?;
            found.to_f64().map_err(|e| torch_error(e.at(&origin)))
        };
        let strings = |key: &str| -> Result<Vec<String>, OpenBodyError> {
            let value = get(key)?;
            let items = value.as_items().ok_or_else(|| {
                wheel.content_error(MEMBER, key, "a list of str", value.describe())
            })?;
            items
                .iter()
                .map(|item| {
                    item.as_str().map(str::to_string).ok_or_else(|| {
                        wheel.content_error(MEMBER, key, "str items", item.describe())
                    })
                })
                .collect()
        };

        let bone_labels = strings("bone_labels")?;
        let bones = bone_labels.len();
        let labels = strings("blendshape_labels")?;
        let rows = labels.len();
        let heads = vectors(&array("template_bone_heads", &[bones, 3])?);
        let orientation_covariances = matrices(&array(
            "bone_template_orientation_matrices",
            &[bones, 3, 3],
        )?);
        let reference_orientations =
            matrices(&array("reference_bone_orientations", &[bones, 3, 3])?);
        let head_rows = array("bone_heads_blendshapes", &[rows, bones, 3])?;
        let covariance_rows = array("bone_orientation_blendshapes", &[rows, bones, 3, 3])?;

        let mut head_shapes = Vec::with_capacity(shapes.len());
        let mut covariance_shapes = Vec::with_capacity(shapes.len());
        for shape in shapes {
            let row = labels
                .iter()
                .position(|l| *l == shape.label)
                .ok_or_else(|| {
                    wheel.content_error(
                        MEMBER,
                        "blendshape_labels",
                        format!("an entry {}", shape.label),
                        "none",
                    )
                })?;
            head_shapes.push(vectors(&head_rows[row * bones * 3..][..bones * 3]));
            covariance_shapes.push(matrices(&covariance_rows[row * bones * 9..][..bones * 9]));
        }
        Ok(Self {
            bone_labels,
            heads,
            orientation_covariances,
            reference_orientations,
            head_shapes,
            covariance_shapes,
        })
    }
}

fn check_shape(
    wheel: &Wheel,
    key: &str,
    array: &NpyArray,
    dims: &[usize],
) -> Result<(), OpenBodyError> {
    let shape = array.shape();
    if shape == dims {
        return Ok(());
    }
    Err(wheel.content_error(MEMBER, key, format!("shape {dims:?}"), format!("{shape:?}")))
}

fn vectors(flat: &[f64]) -> Vec<Vector3<f64>> {
    flat.chunks_exact(3).map(Vector3::from_row_slice).collect()
}

fn matrices(flat: &[f64]) -> Vec<Matrix3<f64>> {
    flat.chunks_exact(9).map(Matrix3::from_row_slice).collect()
}
