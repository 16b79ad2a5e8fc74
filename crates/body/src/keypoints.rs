//! Keypoints beyond the 24 kinematic joints, for MMHuman3D's `smpl_54` and `h36m` conventions:
//! SMPL's 21 vertex landmarks (the joints smplx's `VertexJointSelector` appends to the 24) and
//! joints regressed from the mesh by SPIN's `J_regressor_extra.npy` (9 joints) and
//! `J_regressor_h36m.npy` (the 17 Human3.6M joints).
//!
//! A SMPL body (6,890 vertices) takes smplx's landmark vertex ids and needs the two regressor files
//! its users keep beside the model. A body file may carry its own (the open body does), under
//! [`LANDMARKS_KEY`], [`EXTRA_KEY`] and [`H36M_KEY`]. Any other body has none of them.

use std::path::{Path, PathBuf};

use pdhuman_pyio::{NpyArray, NpzReader, Origin};
use sha2::{Digest, Sha256};

use crate::error::BodyError;
use crate::file::{check_shape, floats, integers, nonzero_rows};
use crate::joints::NUM_BODY_JOINTS;
use crate::model::{BodyModel, sparse_rows};

/// The vertex landmarks, in the order SMPL's 45 joints list them after the 24 (MMHuman3D's
/// `SMPL_45_KEYPOINTS[24:]`).
pub const LANDMARK_NAMES: [&str; NUM_LANDMARKS] = [
    "nose",
    "right_eye",
    "left_eye",
    "right_ear",
    "left_ear",
    "left_bigtoe",
    "left_smalltoe",
    "left_heel",
    "right_bigtoe",
    "right_smalltoe",
    "right_heel",
    "left_thumb",
    "left_index",
    "left_middle",
    "left_ring",
    "left_pinky",
    "right_thumb",
    "right_index",
    "right_middle",
    "right_ring",
    "right_pinky",
];
pub const NUM_LANDMARKS: usize = 21;

/// The landmark vertices of SMPL's topology, in [`LANDMARK_NAMES`] order: smplx's
/// `vertex_ids['smplh']` (vchoutas/smplx, `smplx/vertex_ids.py`).
pub const SMPL_LANDMARK_VERTICES: [u32; NUM_LANDMARKS] = [
    332, 6260, 2800, 4071, 583, 3216, 3226, 3387, 6617, 6624, 6787, 2746, 2319, 2445, 2556, 2673,
    6191, 5782, 5905, 6016, 6133,
];

/// Vertices of SMPL's mesh: a body with this many takes [`SMPL_LANDMARK_VERTICES`] and must come
/// with the regressor files.
pub const SMPL_VERTEX_COUNT: usize = 6890;

/// The joints of `J_regressor_extra.npy`, in its row order (MMHuman3D's `SMPL_54_KEYPOINTS[45:]`).
pub const EXTRA_JOINT_NAMES: [&str; NUM_EXTRA_JOINTS] = [
    "right_hip_extra",
    "left_hip_extra",
    "neck_extra",
    "headtop",
    "pelvis_extra",
    "thorax_extra",
    "spine_extra",
    "jaw_extra",
    "head_extra",
];
pub const NUM_EXTRA_JOINTS: usize = 9;

/// The joints of `J_regressor_h36m.npy`, in its row order (MMHuman3D's `H36M_KEYPOINTS`).
pub const H36M_JOINT_NAMES: [&str; NUM_H36M_JOINTS] = [
    "pelvis_extra",
    "left_hip_extra",
    "left_knee",
    "left_ankle",
    "right_hip_extra",
    "right_knee",
    "right_ankle",
    "spine_extra",
    "neck_extra",
    "head_extra",
    "headtop",
    "left_shoulder",
    "left_elbow",
    "left_wrist",
    "right_shoulder",
    "right_elbow",
    "right_wrist",
];
pub const NUM_H36M_JOINTS: usize = 17;

/// `smpl_54`: the 24 joints, the 21 landmarks, the 9 extra joints.
pub const NUM_SMPL_54: usize = NUM_BODY_JOINTS + NUM_LANDMARKS + NUM_EXTRA_JOINTS;

/// The regressor files a SMPL user keeps beside the model (Zolly's and SPIN's `body_models/smpl/`).
pub const EXTRA_FILE: &str = "J_regressor_extra.npy";
pub const H36M_FILE: &str = "J_regressor_h36m.npy";

/// Keys of a body file that carries its own landmarks and regressors.
pub const LANDMARKS_KEY: &str = "landmark_vertex_ids";
pub const EXTRA_KEY: &str = "J_regressor_extra";
pub const H36M_KEY: &str = "J_regressor_h36m";

/// A sparse `(J, V)` joint regressor: joint j = sum of weight * vertex over row j.
#[derive(Clone, Debug, PartialEq)]
pub struct Regressor {
    rows: Vec<Vec<(u32, f64)>>,
}

impl Regressor {
    /// Validates `rows` (`joints` rows, vertex indices below `vertex_count`); `file` and `key` name
    /// the source in errors.
    pub fn new(
        file: &str,
        key: &str,
        rows: Vec<Vec<(u32, f64)>>,
        joints: usize,
        vertex_count: usize,
    ) -> Result<Self, BodyError> {
        Ok(Self {
            rows: sparse_rows(file, key, rows, joints, vertex_count)?,
        })
    }

    /// The nonzero `(vertex, weight)` entries per joint, by vertex index.
    pub fn rows(&self) -> &[Vec<(u32, f64)>] {
        &self.rows
    }

    /// The joints of a mesh with these vertices.
    pub fn apply(&self, vertices: &[[f64; 3]]) -> Vec<[f64; 3]> {
        self.rows
            .iter()
            .map(|row| {
                let mut joint = [0.0; 3];
                for &(vertex, weight) in row {
                    for (k, value) in joint.iter_mut().enumerate() {
                        *value += weight * vertices[vertex as usize][k];
                    }
                }
                joint
            })
            .collect()
    }

    /// The dense `(J, V)` float32 array, as SPIN's regressor files store it.
    pub fn to_array(&self, vertex_count: usize) -> pdhuman_pyio::Result<NpyArray> {
        let mut dense = vec![0f32; self.rows.len() * vertex_count];
        for (joint, row) in self.rows.iter().enumerate() {
            for &(vertex, weight) in row {
                dense[joint * vertex_count + vertex as usize] = weight as f32;
            }
        }
        NpyArray::from_f32(&[self.rows.len(), vertex_count], dense)
    }

    fn from_array(
        file: &str,
        key: &str,
        array: &NpyArray,
        joints: usize,
        vertex_count: usize,
    ) -> Result<Self, BodyError> {
        let expected = format!("({joints}, V) with V = {vertex_count}, the model's vertices");
        check_shape(
            file,
            key,
            array,
            &[Some(joints), Some(vertex_count)],
            &expected,
        )?;
        let rows = nonzero_rows(&floats(file, key, array)?, vertex_count);
        Self::new(file, key, rows, joints, vertex_count)
    }
}

/// A regressor file read from beside the model, and the sha256 of its bytes (which
/// `dataset.json` records, since the keypoints depend on them).
#[derive(Clone, Debug, PartialEq)]
pub struct RegressorFile {
    pub path: PathBuf,
    pub sha256: String,
}

impl RegressorFile {
    /// The file name, as `dataset.json` names the file (it lies beside the model).
    pub fn file_name(&self) -> String {
        self.path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default()
    }
}

/// Which of the keypoints beyond the 24 joints a body provides, and how.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BodyKeypoints {
    /// The landmark vertices, in [`LANDMARK_NAMES`] order.
    pub landmarks: Option<[u32; NUM_LANDMARKS]>,
    /// `J_regressor_extra`, [`EXTRA_JOINT_NAMES`] rows.
    pub extra: Option<Regressor>,
    /// `J_regressor_h36m`, [`H36M_JOINT_NAMES`] rows.
    pub h36m: Option<Regressor>,
    /// The files beside the model that `extra` and `h36m` were read from ([`EXTRA_FILE`], then
    /// [`H36M_FILE`]); empty when the body file carries its own keypoints or provides none.
    pub regressor_files: Vec<RegressorFile>,
}

impl BodyKeypoints {
    /// The keypoints of the body in `model_path`: the file's own keys when it has them, else (for
    /// SMPL's topology) smplx's landmark ids and the regressor files beside the model, which are then
    /// required. A body of another topology without its own keys provides none.
    pub fn load(model_path: &Path, model: &BodyModel) -> Result<Self, BodyError> {
        let file = model_path.display().to_string();
        let vertex_count = model.num_vertices();
        if let Some(own) = Self::from_model_file(model_path, &file, vertex_count)? {
            return Ok(own);
        }
        if vertex_count != SMPL_VERTEX_COUNT {
            return Ok(Self::default());
        }
        let beside = |name: &str| {
            model_path
                .parent()
                .unwrap_or_else(|| Path::new(""))
                .join(name)
        };
        let read = |name: &str, joints: usize| -> Result<(Regressor, RegressorFile), BodyError> {
            let path = beside(name);
            if !path.is_file() {
                return Err(BodyError::MissingRegressor {
                    file: path,
                    model: model_path.to_path_buf(),
                });
            }
            let shown = path.display().to_string();
            let bytes = std::fs::read(&path).map_err(|source| BodyError::Read {
                file: path.clone(),
                source,
            })?;
            let array =
                NpyArray::from_npy_bytes(&bytes, &Origin::file(&path)).map_err(|source| {
                    BodyError::Array {
                        file: shown.clone(),
                        key: name.to_owned(),
                        source: Box::new(source),
                    }
                })?;
            let regressor = Regressor::from_array(&shown, name, &array, joints, vertex_count)?;
            let sha256 = hex::encode(Sha256::digest(&bytes));
            Ok((regressor, RegressorFile { path, sha256 }))
        };
        let (extra, extra_file) = read(EXTRA_FILE, NUM_EXTRA_JOINTS)?;
        let (h36m, h36m_file) = read(H36M_FILE, NUM_H36M_JOINTS)?;
        Ok(Self {
            landmarks: Some(SMPL_LANDMARK_VERTICES),
            extra: Some(extra),
            h36m: Some(h36m),
            regressor_files: vec![extra_file, h36m_file],
        })
    }

    /// The file's [`LANDMARKS_KEY`], [`EXTRA_KEY`] and [`H36M_KEY`] (all three or none), or `None`
    /// when it has none of them (or is not an `.npz`).
    fn from_model_file(
        path: &Path,
        file: &str,
        vertex_count: usize,
    ) -> Result<Option<Self>, BodyError> {
        let is_npz = path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("npz"));
        if !is_npz {
            return Ok(None);
        }
        let npz_error = |source| BodyError::Npz {
            file: path.to_path_buf(),
            source: Box::new(source),
        };
        let mut npz = NpzReader::new(
            std::io::Cursor::new(std::fs::read(path).map_err(|source| BodyError::Read {
                file: path.to_path_buf(),
                source,
            })?),
            Origin::file(path),
        )
        .map_err(npz_error)?;
        let keys = [LANDMARKS_KEY, EXTRA_KEY, H36M_KEY];
        let present: Vec<bool> = keys.iter().map(|k| npz.contains(k)).collect();
        if present.iter().all(|p| !p) {
            return Ok(None);
        }
        if let Some(missing) = keys.iter().zip(&present).find(|(_, p)| !**p) {
            return Err(BodyError::MissingKey {
                file: file.to_owned(),
                key: missing.0.to_string(),
                expected: format!("{} together (the file has some of them)", keys.join(", ")),
            });
        }
        let mut get = |key: &str| {
            npz.get(key).map_err(|source| BodyError::Array {
                file: file.to_owned(),
                key: key.to_owned(),
                source: Box::new(source),
            })
        };
        let ids = get(LANDMARKS_KEY)?;
        check_shape(
            file,
            LANDMARKS_KEY,
            &ids,
            &[Some(NUM_LANDMARKS)],
            "(21,) vertex ids",
        )?;
        let ids = integers(file, LANDMARKS_KEY, &ids)?;
        let mut landmarks = [0u32; NUM_LANDMARKS];
        for (slot, (index, &id)) in landmarks.iter_mut().zip(ids.iter().enumerate()) {
            *slot = u32::try_from(id)
                .ok()
                .filter(|&v| (v as usize) < vertex_count)
                .ok_or(BodyError::IndexOutOfRange {
                    file: file.to_owned(),
                    key: LANDMARKS_KEY.to_owned(),
                    row: index,
                    found: id,
                    count: vertex_count,
                })?;
        }
        let extra = get(EXTRA_KEY)?;
        let h36m = get(H36M_KEY)?;
        Ok(Some(Self {
            regressor_files: Vec::new(),
            landmarks: Some(landmarks),
            extra: Some(Regressor::from_array(
                file,
                EXTRA_KEY,
                &extra,
                NUM_EXTRA_JOINTS,
                vertex_count,
            )?),
            h36m: Some(Regressor::from_array(
                file,
                H36M_KEY,
                &h36m,
                NUM_H36M_JOINTS,
                vertex_count,
            )?),
        }))
    }

    /// The arrays a body file carries its own keypoints in ([`Self::load`] reads them back): all
    /// three keys, or none unless the body has all three parts.
    pub fn arrays(
        &self,
        vertex_count: usize,
    ) -> pdhuman_pyio::Result<Vec<(&'static str, NpyArray)>> {
        let (Some(landmarks), Some(extra), Some(h36m)) = (self.landmarks, &self.extra, &self.h36m)
        else {
            return Ok(Vec::new());
        };
        let ids = landmarks.iter().map(|&v| i64::from(v)).collect();
        Ok(vec![
            (LANDMARKS_KEY, NpyArray::from_i64(&[NUM_LANDMARKS], ids)?),
            (EXTRA_KEY, extra.to_array(vertex_count)?),
            (H36M_KEY, h36m.to_array(vertex_count)?),
        ])
    }

    /// The `smpl_54` keypoints of a posed mesh: its 24 joints, then the landmarks and the extra
    /// joints, `None` for those the body does not provide.
    pub fn smpl_54(
        &self,
        vertices: &[[f64; 3]],
        joints: &[[f64; 3]; NUM_BODY_JOINTS],
    ) -> Vec<Option<[f64; 3]>> {
        let landmarks: Vec<Option<[f64; 3]>> = match self.landmarks {
            Some(ids) => ids.iter().map(|&v| Some(vertices[v as usize])).collect(),
            None => vec![None; NUM_LANDMARKS],
        };
        let extra: Vec<Option<[f64; 3]>> = match &self.extra {
            Some(r) => r.apply(vertices).into_iter().map(Some).collect(),
            None => vec![None; NUM_EXTRA_JOINTS],
        };
        joints
            .iter()
            .copied()
            .map(Some)
            .chain(landmarks)
            .chain(extra)
            .collect()
    }

    /// The 17 H36M joints of a posed mesh, when the body has that regressor.
    pub fn h36m(&self, vertices: &[[f64; 3]]) -> Option<Vec<[f64; 3]>> {
        self.h36m.as_ref().map(|r| r.apply(vertices))
    }
}
