//! SMPL-format model files: reading `.npz` (and `.pkl`) in the layout the `smplx` package reads, and
//! writing a model back to `.npz`.

use std::collections::BTreeMap;
use std::io::Cursor;
use std::path::Path;

use pdhuman_pyio::{
    ArrayData, Compression, DType, NpyArray, NpzReader, NpzWriter, Origin, PyValue,
    load_pickle_from_bytes,
};
use sha2::{Digest, Sha256};

use crate::error::BodyError;
use crate::joints::{Gender, NUM_BODY_JOINTS, NUM_POSE_BASIS};
use crate::model::{BodyModel, BodyModelParts, EXTRA_PREFIXES, Mask, Uvs};

impl BodyModel {
    /// Loads and validates a SMPL-format `.npz` or `.pkl` model. The gender comes from the file's
    /// optional `gender` key, else it is neutral.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, BodyError> {
        Self::load_with_gender(path, None)
    }

    /// As [`BodyModel::load`], for files without a `gender` key whose gender the caller knows (the
    /// original SMPL `.pkl` files carry it only in their names). A `gender` key that disagrees with
    /// `gender_hint` is an error.
    pub fn load_with_gender(
        path: impl AsRef<Path>,
        gender_hint: Option<Gender>,
    ) -> Result<Self, BodyError> {
        let path = path.as_ref();
        let extension = path
            .extension()
            .map(|ext| ext.to_string_lossy().to_ascii_lowercase())
            .unwrap_or_default();
        if extension != "npz" && extension != "pkl" {
            return Err(BodyError::Extension {
                file: path.to_path_buf(),
                found: extension,
            });
        }
        let bytes = std::fs::read(path).map_err(|source| BodyError::Read {
            file: path.to_path_buf(),
            source,
        })?;
        let sha256 = hex::encode(Sha256::digest(&bytes));
        let file = path.display().to_string();
        let parts = if extension == "npz" {
            let reader =
                NpzReader::new(Cursor::new(bytes), Origin::file(path)).map_err(|source| {
                    BodyError::Npz {
                        file: path.to_path_buf(),
                        source: Box::new(source),
                    }
                })?;
            read_parts(
                &file,
                &mut NpzArrays {
                    file: &file,
                    reader,
                },
                gender_hint,
            )?
        } else {
            let unreadable = |reason: String| pickle_unreadable(path, &reason, gender_hint);
            let root = load_pickle_from_bytes(&bytes, &Origin::file(path))
                .map_err(|source| unreadable(source.to_string()))?;
            if root.as_dict().is_none() {
                let found = root.describe();
                return Err(unreadable(format!(
                    "expected a dict of SMPL arrays at the top level, found {found}"
                )));
            }
            let mut arrays = PickleArrays {
                path,
                gender_hint,
                root,
            };
            read_parts(&file, &mut arrays, gender_hint)?
        };
        let mut model = Self::from_parts(&file, parts)?;
        model.sha256 = Some(sha256);
        Ok(model)
    }

    /// Writes the model as an SMPL-format `.npz` that smplx-style readers and [`BodyModel::load`]
    /// read: float32 arrays as the SMPL files have them, int64 `f`, `ft` and `kintree_table` (root
    /// parent -1), `gender` as a string, posedirs as zeros when the model has none (smplx requires
    /// the key), and the extras. Deflated and byte-deterministic; written to a temporary file and
    /// renamed, so an interrupted save never leaves a half-written model under `path`.
    pub fn save_npz(&self, path: impl AsRef<Path>) -> Result<(), BodyError> {
        let path = path.as_ref();
        let encode_error = |source| BodyError::Encode {
            file: path.to_path_buf(),
            source: Box::new(source),
        };
        let mut writer = NpzWriter::new(
            Cursor::new(Vec::new()),
            Compression::Deflated,
            Origin::file(path),
        );
        for (key, array) in self.smpl_arrays() {
            let array = array.map_err(encode_error)?;
            writer.add(key, &array).map_err(encode_error)?;
        }
        for (key, mask) in &self.extras {
            let array = NpyArray::from_u8(&[mask.height, mask.width], mask.data.clone());
            writer
                .add(key, &array.map_err(encode_error)?)
                .map_err(encode_error)?;
        }
        let bytes = writer.finish().map_err(encode_error)?.into_inner();

        let mut temporary = path.as_os_str().to_owned();
        temporary.push(".tmp");
        let write_error = |source| BodyError::Write {
            file: path.to_path_buf(),
            source,
        };
        std::fs::write(&temporary, bytes).map_err(write_error)?;
        std::fs::rename(&temporary, path).map_err(write_error)
    }

    /// The SMPL keys in a fixed order, as numpy arrays.
    fn smpl_arrays(&self) -> Vec<(&'static str, pdhuman_pyio::Result<NpyArray>)> {
        let vertex_count = self.num_vertices();
        let to_f32 = |values: &[f64]| values.iter().map(|&value| value as f32).collect();
        let to_i64 = |triangles: &[[u32; 3]]| {
            triangles
                .as_flattened()
                .iter()
                .map(|&i| i64::from(i))
                .collect()
        };
        let face_shape = [self.faces.len(), 3];

        let posedirs = match &self.posedirs {
            Some(posedirs) => to_f32(posedirs),
            None => vec![0.0; vertex_count * 3 * NUM_POSE_BASIS],
        };
        let mut j_regressor = vec![0.0; NUM_BODY_JOINTS * vertex_count];
        for (joint, row) in self.j_regressor.iter().enumerate() {
            for &(vertex, weight) in row {
                j_regressor[joint * vertex_count + vertex as usize] = weight as f32;
            }
        }
        let mut weights = vec![0.0; vertex_count * NUM_BODY_JOINTS];
        for vertex in 0..vertex_count {
            for &(joint, weight) in self.skin_weights(vertex) {
                weights[vertex * NUM_BODY_JOINTS + usize::from(joint)] = weight as f32;
            }
        }
        let parent_row = self.parents.map(|parent| parent.map_or(-1, |p| p as i64));
        let kintree = parent_row
            .into_iter()
            .chain(0..NUM_BODY_JOINTS as i64)
            .collect();

        let mut arrays = vec![
            (
                "v_template",
                NpyArray::from_f32(&[vertex_count, 3], to_f32(self.v_template.as_flattened())),
            ),
            ("f", NpyArray::from_i64(&face_shape, to_i64(&self.faces))),
            (
                "shapedirs",
                NpyArray::from_f32(&[vertex_count, 3, self.num_betas], to_f32(&self.shapedirs)),
            ),
            (
                "posedirs",
                NpyArray::from_f32(&[vertex_count, 3, NUM_POSE_BASIS], posedirs),
            ),
            (
                "J_regressor",
                NpyArray::from_f32(&[NUM_BODY_JOINTS, vertex_count], j_regressor),
            ),
            (
                "weights",
                NpyArray::from_f32(&[vertex_count, NUM_BODY_JOINTS], weights),
            ),
            (
                "kintree_table",
                NpyArray::from_i64(&[2, NUM_BODY_JOINTS], kintree),
            ),
        ];
        if let Some(uvs) = &self.uvs {
            arrays.push((
                "vt",
                NpyArray::from_f32(&[uvs.vt.len(), 2], to_f32(uvs.vt.as_flattened())),
            ));
            arrays.push(("ft", NpyArray::from_i64(&face_shape, to_i64(&uvs.ft))));
        }
        arrays.push(("gender", Ok(NpyArray::scalar_str(self.gender.as_str()))));
        arrays
    }
}

/// A model file's named arrays, whatever the container holds them in.
trait ModelArrays {
    /// All keys, in file order.
    fn keys(&self) -> Vec<String>;
    /// The array under `key`, or `None` when the file has no such key.
    fn array(&mut self, key: &str) -> Result<Option<NpyArray>, BodyError>;
}

struct NpzArrays<'a> {
    file: &'a str,
    reader: NpzReader<Cursor<Vec<u8>>>,
}

impl ModelArrays for NpzArrays<'_> {
    fn keys(&self) -> Vec<String> {
        self.reader.names().to_vec()
    }

    fn array(&mut self, key: &str) -> Result<Option<NpyArray>, BodyError> {
        if !self.reader.contains(key) {
            return Ok(None);
        }
        self.reader
            .get(key)
            .map(Some)
            .map_err(conversion_error(self.file, key))
    }
}

/// An SMPL `.pkl`: a dict whose values are numpy arrays, chumpy `Ch` objects (`x` holds the array)
/// and, for `J_regressor`, a scipy sparse matrix; all of which pyio turns into arrays.
struct PickleArrays<'a> {
    path: &'a Path,
    gender_hint: Option<Gender>,
    root: PyValue,
}

impl ModelArrays for PickleArrays<'_> {
    fn keys(&self) -> Vec<String> {
        let pairs = self.root.as_dict().unwrap_or_default();
        pairs
            .iter()
            .filter_map(|(key, _)| key.as_str().map(str::to_owned))
            .collect()
    }

    fn array(&mut self, key: &str) -> Result<Option<NpyArray>, BodyError> {
        match self.root.get(key) {
            None => Ok(None),
            Some(PyValue::Str(text)) => Ok(Some(NpyArray::scalar_str(text))),
            // An object pyio cannot turn into an array: smplx's own loader may still manage.
            Some(value) => value.to_array().map(Some).map_err(|source| {
                let reason = format!("key `{key}`: {source}");
                pickle_unreadable(self.path, &reason, self.gender_hint)
            }),
        }
    }
}

/// The error for a pickle this crate cannot read, with a conversion recipe that uses smplx's own
/// loader (which needs `chumpy` to unpickle the original SMPL files).
fn pickle_unreadable(path: &Path, reason: &str, gender_hint: Option<Gender>) -> BodyError {
    let input = path.display().to_string();
    let output = path.with_extension("npz").display().to_string();
    let gender = gender_hint.unwrap_or_default();
    let snippet = format!(
        r#"    pip install smplx torch "chumpy" "numpy<1.24"  # chumpy, needed to unpickle SMPL, breaks on newer numpy
    python3 - <<'PY'
import numpy as np, smplx
m = smplx.SMPL(model_path={input:?}, gender="{gender}", num_betas=300)
parents = m.parents.numpy().astype(np.int64)
parents[0] = -1
np.savez({output:?},
         v_template=m.v_template.numpy(), shapedirs=m.shapedirs.numpy(),
         posedirs=m.posedirs.numpy(), J_regressor=m.J_regressor.numpy(),
         weights=m.lbs_weights.numpy(), f=np.asarray(m.faces, dtype=np.int64),
         kintree_table=np.stack([parents, np.arange(24)]), gender="{gender}")
PY"#
    );
    BodyError::Pickle {
        file: path.to_path_buf(),
        reason: reason.to_owned(),
        snippet,
    }
}

/// Reads every SMPL key, checking presence, dtype and shape; value checks are `from_parts`'s job.
fn read_parts(
    file: &str,
    source: &mut dyn ModelArrays,
    gender_hint: Option<Gender>,
) -> Result<BodyModelParts, BodyError> {
    let mut take = |key: &str, expected: &str| {
        source.array(key)?.ok_or_else(|| BodyError::MissingKey {
            file: file.to_owned(),
            key: key.to_owned(),
            expected: expected.to_owned(),
        })
    };

    let v_template = take("v_template", "the (V, 3) template vertices")?;
    let vertex_count = first_dim(&v_template);
    let by_vertex = format!("V = {vertex_count} from `v_template`");
    check_shape(file, "v_template", &v_template, &[None, Some(3)], "(V, 3)")?;
    let v_template = triples(&floats(file, "v_template", &v_template)?);

    let faces = take("f", "the (F, 3) triangle vertex indices")?;
    check_shape(file, "f", &faces, &[None, Some(3)], "(F, 3)")?;
    let faces = index_triples(file, "f", &faces, vertex_count)?;

    let shapedirs = take("shapedirs", "the (V, 3, B) shape blend shapes")?;
    let expected = format!("(V, 3, B) with {by_vertex}");
    check_shape(
        file,
        "shapedirs",
        &shapedirs,
        &[Some(vertex_count), Some(3), None],
        &expected,
    )?;
    let num_betas = shapedirs.shape()[2];
    let shapedirs = floats(file, "shapedirs", &shapedirs)?;

    let posedirs = take(
        "posedirs",
        "the pose blend shapes, (V, 3, 207) or (207, 3V)",
    )?;
    let posedirs = vertex_major_posedirs(file, &posedirs, vertex_count)?;

    let j_regressor = take("J_regressor", "the (24, V) joint regressor")?;
    let expected = format!("(24, V) with {by_vertex}");
    let joints_by_vertex = [Some(NUM_BODY_JOINTS), Some(vertex_count)];
    check_shape(
        file,
        "J_regressor",
        &j_regressor,
        &joints_by_vertex,
        &expected,
    )?;
    let j_regressor = nonzero_rows(&floats(file, "J_regressor", &j_regressor)?, vertex_count);

    let weights = take("weights", "the (V, 24) skinning weights")?;
    let expected = format!("(V, 24) with {by_vertex}");
    check_shape(
        file,
        "weights",
        &weights,
        &[Some(vertex_count), Some(NUM_BODY_JOINTS)],
        &expected,
    )?;
    let weights = floats(file, "weights", &weights)?
        .chunks_exact(NUM_BODY_JOINTS)
        .map(|row| std::array::from_fn(|joint| row[joint]))
        .collect();

    let kintree = take("kintree_table", "the (2, 24) kinematic tree")?;
    let expected = "(2, 24): row 0 the parents, row 1 the joint ids";
    check_shape(
        file,
        "kintree_table",
        &kintree,
        &[Some(2), Some(NUM_BODY_JOINTS)],
        expected,
    )?;
    let parents = parents_from_kintree(file, &integers(file, "kintree_table", &kintree)?)?;

    let uvs = match (source.array("vt")?, source.array("ft")?) {
        (None, None) => None,
        (Some(vt), Some(ft)) => {
            check_shape(file, "vt", &vt, &[None, Some(2)], "(T, 2)")?;
            let texcoord_count = first_dim(&vt);
            let vt = floats(file, "vt", &vt)?
                .chunks_exact(2)
                .map(|uv| [uv[0], uv[1]])
                .collect();
            check_shape(file, "ft", &ft, &[None, Some(3)], "(F, 3)")?;
            let ft = index_triples(file, "ft", &ft, texcoord_count)?;
            Some(Uvs { vt, ft })
        }
        (Some(_), None) => return Err(missing_pair(file, "ft", "vt")),
        (None, Some(_)) => return Err(missing_pair(file, "vt", "ft")),
    };

    let gender = match source.array("gender")? {
        Some(array) => {
            let found = file_gender(file, &array)?;
            if let Some(hint) = gender_hint.filter(|&hint| hint != found) {
                return Err(BodyError::Invalid {
                    file: file.to_owned(),
                    key: "gender".to_owned(),
                    expected: format!("`{hint}`, the gender the caller asked for"),
                    found: format!("`{found}`"),
                });
            }
            found
        }
        None => gender_hint.unwrap_or_default(),
    };

    let mut extras = BTreeMap::new();
    for key in source.keys() {
        if EXTRA_PREFIXES.iter().any(|prefix| key.starts_with(prefix)) {
            let mask = source.array(&key)?.ok_or_else(|| BodyError::MissingKey {
                file: file.to_owned(),
                key: key.clone(),
                expected: "the array the file lists under this key".to_owned(),
            })?;
            extras.insert(key.clone(), read_mask(file, &key, mask)?);
        }
    }

    Ok(BodyModelParts {
        v_template,
        faces,
        uvs,
        parents,
        shapedirs,
        num_betas,
        posedirs,
        j_regressor,
        weights,
        gender,
        extras,
    })
}

fn first_dim(array: &NpyArray) -> usize {
    array.shape().first().copied().unwrap_or(0)
}

/// `expected` gives each dimension, `None` where any size is allowed; `description` is the message.
pub(crate) fn check_shape(
    file: &str,
    key: &str,
    array: &NpyArray,
    expected: &[Option<usize>],
    description: &str,
) -> Result<(), BodyError> {
    let shape = array.shape();
    let matches = shape.len() == expected.len()
        && shape
            .iter()
            .zip(expected)
            .all(|(&found, want)| want.is_none_or(|want| want == found));
    if matches {
        Ok(())
    } else {
        Err(BodyError::Shape {
            file: file.to_owned(),
            key: key.to_owned(),
            expected: description.to_owned(),
            found: shape.to_vec(),
        })
    }
}

fn dtype_error(file: &str, key: &str, expected: &str, array: &NpyArray) -> BodyError {
    BodyError::Dtype {
        file: file.to_owned(),
        key: key.to_owned(),
        expected: expected.to_owned(),
        found: array.dtype().descr(),
    }
}

fn conversion_error(file: &str, key: &str) -> impl Fn(pdhuman_pyio::PyIoError) -> BodyError {
    move |source: pdhuman_pyio::PyIoError| BodyError::Array {
        file: file.to_owned(),
        key: key.to_owned(),
        source: Box::new(source.at(&Origin::member(file, key))),
    }
}

/// Numbers as f64; booleans and strings are not model data.
/// A dense (rows, V) regressor as its nonzero (vertex, weight) entries per row.
pub(crate) fn nonzero_rows(dense: &[f64], vertex_count: usize) -> Vec<Vec<(u32, f64)>> {
    // (chunks_exact needs a nonzero size; a file without vertices fails in from_parts.)
    dense
        .chunks_exact(vertex_count.max(1))
        .map(|row| {
            (0u32..)
                .zip(row)
                .filter(|(_, weight)| **weight != 0.0)
                .map(|(vertex, &weight)| (vertex, weight))
                .collect()
        })
        .collect()
}

pub(crate) fn floats(file: &str, key: &str, array: &NpyArray) -> Result<Vec<f64>, BodyError> {
    match array.dtype() {
        DType::Bool | DType::Unicode(_) => Err(dtype_error(
            file,
            key,
            "a numeric array (float32 or float64)",
            array,
        )),
        _ => array.to_f64().map_err(conversion_error(file, key)),
    }
}

/// Integers (floats holding whole numbers are accepted, as some converted models store `f` so).
pub(crate) fn integers(file: &str, key: &str, array: &NpyArray) -> Result<Vec<i64>, BodyError> {
    match array.dtype() {
        DType::Bool | DType::Unicode(_) => Err(dtype_error(file, key, "an integer array", array)),
        _ => array.to_i64().map_err(conversion_error(file, key)),
    }
}

fn triples(values: &[f64]) -> Vec<[f64; 3]> {
    values.chunks_exact(3).map(|v| [v[0], v[1], v[2]]).collect()
}

/// Index rows as u32; indices that are negative or too large for u32 are out of range of `count`.
fn index_triples(
    file: &str,
    key: &str,
    array: &NpyArray,
    count: usize,
) -> Result<Vec<[u32; 3]>, BodyError> {
    let indices = integers(file, key, array)?;
    let mut triangles = Vec::with_capacity(indices.len() / 3);
    for (row, triangle) in indices.chunks_exact(3).enumerate() {
        let mut converted = [0u32; 3];
        for (slot, &index) in converted.iter_mut().zip(triangle) {
            *slot = u32::try_from(index).map_err(|_| BodyError::IndexOutOfRange {
                file: file.to_owned(),
                key: key.to_owned(),
                row,
                found: index,
                count,
            })?;
        }
        triangles.push(converted);
    }
    Ok(triangles)
}

/// posedirs in (V, 3, 207) order, from either the SMPL file layout (V, 3, 207) or smplx's
/// reshaped (207, 3V) (element [p, 3v + k] = posedirs[v, k, p]).
fn vertex_major_posedirs(
    file: &str,
    array: &NpyArray,
    vertex_count: usize,
) -> Result<Option<Vec<f64>>, BodyError> {
    let shape = array.shape();
    let values = || floats(file, "posedirs", array);
    let known_layout =
        shape == [vertex_count, 3, NUM_POSE_BASIS] || shape == [NUM_POSE_BASIS, 3 * vertex_count];
    if known_layout && all_zero_floats(array) {
        // What BodyModel::from_parts would drop, dropped before it is widened to f64: the open
        // body's posedirs are 8.5 million zeros (a fifth of its loading time).
        return Ok(None);
    }
    if shape == [vertex_count, 3, NUM_POSE_BASIS] {
        return Ok(Some(values()?));
    }
    if shape == [NUM_POSE_BASIS, 3 * vertex_count] {
        let basis_major = values()?;
        let mut vertex_major = vec![0.0; basis_major.len()];
        for (basis, row) in basis_major.chunks_exact(3 * vertex_count).enumerate() {
            for (coordinate, &value) in row.iter().enumerate() {
                vertex_major[coordinate * NUM_POSE_BASIS + basis] = value;
            }
        }
        return Ok(Some(vertex_major));
    }
    Err(BodyError::Shape {
        file: file.to_owned(),
        key: "posedirs".to_owned(),
        expected: format!(
            "(V, 3, {NUM_POSE_BASIS}) or ({NUM_POSE_BASIS}, 3V) with V = {vertex_count} from `v_template`"
        ),
        found: shape.to_vec(),
    })
}

/// Whether a float array holds only zeros, read in its own type.
fn all_zero_floats(array: &NpyArray) -> bool {
    match array.data() {
        ArrayData::F32(values) => values.iter().all(|&x| x == 0.0),
        ArrayData::F64(values) => values.iter().all(|&x| x == 0.0),
        _ => false,
    }
}

/// Row 0 holds the parents; the root's entry is not a joint index (SMPL writes 2^32 - 1, smplx -1).
/// Row 1 holds the joint ids, which must be 0..23 in order for row 0 to mean what SMPL means.
fn parents_from_kintree(
    file: &str,
    table: &[i64],
) -> Result<[Option<usize>; NUM_BODY_JOINTS], BodyError> {
    let problem = |problem: String| BodyError::Kintree {
        file: file.to_owned(),
        problem,
    };
    let (parents, ids) = table.split_at(NUM_BODY_JOINTS);
    if let Some((joint, &id)) = ids
        .iter()
        .enumerate()
        .find(|&(joint, &id)| id != joint as i64)
    {
        return Err(problem(format!(
            "expected row 1 to list the joint ids 0..23 in order, found {id} at column {joint}"
        )));
    }
    let is_joint = |parent: i64| (0..NUM_BODY_JOINTS as i64).contains(&parent);
    if is_joint(parents[0]) {
        return Err(problem(format!(
            "expected the root (column 0) to have no parent (-1 or 4294967295), found {}",
            parents[0]
        )));
    }
    let mut result = [None; NUM_BODY_JOINTS];
    for (joint, &parent) in parents.iter().enumerate().skip(1) {
        if !is_joint(parent) {
            return Err(problem(format!(
                "expected joint {joint}'s parent to be a joint index below 24, found {parent}"
            )));
        }
        result[joint] = Some(parent as usize);
    }
    Ok(result)
}

fn missing_pair(file: &str, missing: &str, present: &str) -> BodyError {
    BodyError::MissingKey {
        file: file.to_owned(),
        key: missing.to_owned(),
        expected: format!("`vt` and `ft` together, as the file has `{present}`"),
    }
}

fn file_gender(file: &str, array: &NpyArray) -> Result<Gender, BodyError> {
    let strings = match array.dtype() {
        DType::Unicode(_) => array
            .to_strings()
            .map_err(conversion_error(file, "gender"))?,
        _ => return Err(dtype_error(file, "gender", "a string", array)),
    };
    let [text] = strings.as_slice() else {
        return Err(BodyError::Shape {
            file: file.to_owned(),
            key: "gender".to_owned(),
            expected: "a single string".to_owned(),
            found: array.shape().to_vec(),
        });
    };
    text.parse().map_err(|_| BodyError::Invalid {
        file: file.to_owned(),
        key: "gender".to_owned(),
        expected: "`neutral`, `male` or `female`".to_owned(),
        found: format!("`{text}`"),
    })
}

fn read_mask(file: &str, key: &str, array: NpyArray) -> Result<Mask, BodyError> {
    if array.dtype() != DType::U8 {
        return Err(dtype_error(file, key, "uint8 (an (H, W) mask)", &array));
    }
    check_shape(file, key, &array, &[None, None], "(H, W)")?;
    let (height, width) = (array.shape()[0], array.shape()[1]);
    match array.into_data() {
        ArrayData::U8(data) => Ok(Mask {
            height,
            width,
            data,
        }),
        // The dtype was checked above.
        other => Err(BodyError::Dtype {
            file: file.to_owned(),
            key: key.to_owned(),
            expected: "uint8 (an (H, W) mask)".to_owned(),
            found: other.dtype().descr(),
        }),
    }
}
