//! What the checker reads from a dataset directory: `dataset.json` and the sample records, parsed
//! with the checker's own types (it shares no code with the generator).

use std::path::{Path, PathBuf};

use serde_json::Value;

use crate::error::CheckError;
use crate::json::{Field, SchemaError};

/// SMPL joints per record.
pub const JOINTS: usize = 24;

/// The five images of a sample, in the contract's order.
pub const IMAGE_KINDS: [&str; 5] = ["rgb", "iuv", "depth", "distortion", "mask"];

/// The body model a dataset names.
#[derive(Debug, Clone, PartialEq)]
pub struct BodyInfo {
    /// `open` (built from the anny wheel) or `file` (supplied by the user).
    pub kind: String,
    pub file_name: String,
    pub sha256: String,
    /// The mesh's vertex count.
    pub vertices: u64,
    /// Whether the body provides SMPL's 21 vertex landmarks, the 9 extra joints and the 17 H36M
    /// joints (the landmark flags; the records and HumanData follow them).
    pub landmarks: bool,
    pub extra_joints: bool,
    pub h36m_joints: bool,
}

/// An input file or generated asset `dataset.json` lists, with the sha256 of its bytes.
#[derive(Debug, Clone, PartialEq)]
pub struct AssetRef {
    /// `environment`, `background`, `keypoint_regressor`, `motion`, ...
    pub kind: String,
    pub id: String,
    pub sha256: String,
}

/// One split as `dataset.json` and its recipe describe it.
#[derive(Debug, Clone, PartialEq)]
pub struct SplitInfo {
    pub name: String,
    /// Half-open index range held by this directory.
    pub range: [u64; 2],
    pub done: u64,
    /// The split's tau filter `tau_min <= tau < tau_max`.
    pub tau_range: [f64; 2],
    /// Protocol thresholds, p1 first.
    pub protocols: Vec<f64>,
}

/// The parts of `dataset.json` the checks need.
#[derive(Debug, Clone, PartialEq)]
pub struct Manifest {
    pub complete: bool,
    /// False for `records-only` datasets (no images).
    pub has_images: bool,
    pub body: BodyInfo,
    pub image_size: [u32; 2],
    /// `png` or `jpg`.
    pub rgb_extension: &'static str,
    pub fov_range_deg: [f64; 2],
    pub distance_range_m: [f64; 2],
    pub near_m: f64,
    pub splits: Vec<SplitInfo>,
    pub assets: Vec<AssetRef>,
    /// The recipe's `appearance.environments`: `default`, `procedural` or a folder as written
    /// (relative to the recipe's directory).
    pub environments: String,
}

impl Manifest {
    /// Reads the manifest's fields from parsed `dataset.json`.
    pub fn from_json(value: &Value) -> Result<Self, SchemaError> {
        let root = Field::root(value);
        let mode = root.get("mode");
        let has_images = match mode.str()? {
            "images" => true,
            "records-only" => false,
            other => {
                return Err(SchemaError {
                    path: "mode".into(),
                    expected: "\"images\" or \"records-only\"".into(),
                    found: format!("{other:?}"),
                });
            }
        };
        let body = root.get("body");
        let recipe = root.get("recipe");
        let image = recipe.get("image");
        let rgb_format = image.get("rgb_format");
        let rgb_extension = match rgb_format.str()? {
            "png" => "png",
            "jpeg" => "jpg",
            other => {
                return Err(SchemaError {
                    path: rgb_format.path().into(),
                    expected: "\"png\" or \"jpeg\"".into(),
                    found: format!("{other:?}"),
                });
            }
        };
        let camera = recipe.get("camera");
        let splits_field = root.get("splits");
        let names: Vec<String> = match splits_field.value()? {
            Value::Object(map) => map.keys().cloned().collect(),
            other => {
                return Err(SchemaError {
                    path: "splits".into(),
                    expected: "an object of splits".into(),
                    found: crate::json::describe(other),
                });
            }
        };
        let splits = names
            .into_iter()
            .map(|name| {
                let summary = splits_field.get(&name);
                let spec = recipe.get("splits").get(&name);
                let range = summary.get("range").array::<2>()?;
                Ok(SplitInfo {
                    range: [range[0] as u64, range[1] as u64],
                    done: summary.get("done").u64()?,
                    tau_range: [spec.get("tau_min").f64()?, spec.get("tau_max").f64()?],
                    protocols: spec.get("protocols").vec_f64()?,
                    name,
                })
            })
            .collect::<Result<Vec<_>, SchemaError>>()?;
        let assets = root
            .get("assets")
            .items()?
            .iter()
            .map(|asset| {
                Ok(AssetRef {
                    kind: asset.get("kind").str()?.to_string(),
                    id: asset.get("id").str()?.to_string(),
                    sha256: asset.get("sha256").str()?.to_string(),
                })
            })
            .collect::<Result<Vec<_>, SchemaError>>()?;
        Ok(Manifest {
            complete: root.get("complete").bool()?,
            has_images,
            body: BodyInfo {
                kind: body.get("kind").str()?.to_string(),
                file_name: body.get("file_name").str()?.to_string(),
                sha256: body.get("sha256").str()?.to_string(),
                vertices: body.get("vertices").u64()?,
                landmarks: body.get("landmarks").bool()?,
                extra_joints: body.get("extra_joints").bool()?,
                h36m_joints: body.get("h36m_joints").bool()?,
            },
            image_size: [
                image.get("width").u64()? as u32,
                image.get("height").u64()? as u32,
            ],
            rgb_extension,
            fov_range_deg: support(&camera.get("fov_deg"))?,
            distance_range_m: support(&camera.get("distance_m"))?,
            near_m: camera.get("near_m").f64()?,
            splits,
            assets,
            environments: recipe
                .get("appearance")
                .get("environments")
                .str()?
                .to_string(),
        })
    }
}

/// A file of a sample with its recorded hash.
#[derive(Debug, Clone, PartialEq)]
pub struct FileRef {
    pub path: String,
    pub sha256: String,
}

#[derive(Debug, Clone, PartialEq)]
pub struct CameraRecord {
    pub k: [[f64; 3]; 3],
    pub fov_deg: f64,
    pub focal_px: f64,
    pub r: [[f64; 3]; 3],
    pub t: [f64; 3],
    pub position_world: [f64; 3],
    pub distance_m: f64,
    pub azimuth_deg: f64,
    pub elevation_deg: f64,
    pub roll_deg: f64,
    pub look_at_offset: [f64; 3],
}

#[derive(Debug, Clone, PartialEq)]
pub struct BodyRecord {
    pub model_sha256: String,
    pub gender: String,
    pub betas: Vec<f64>,
    pub global_orient: [f64; 3],
    pub body_pose: [[f64; 3]; JOINTS - 1],
    pub transl: [f64; 3],
    pub global_orient_world: [f64; 3],
    pub transl_world: [f64; 3],
}

#[derive(Debug, Clone, PartialEq)]
pub struct WeakRecord {
    /// `[x, y, size]` of the square crop in full-image pixels.
    pub crop: [f64; 3],
    pub s: f64,
    pub tx: f64,
    pub ty: f64,
    pub f_crop: f64,
}

/// A recorded keypoint: camera-frame point and pixel projection.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Keypoint {
    pub cam: [f64; 3],
    pub image: [f64; 2],
}

/// The record's `keypoints` block: `smpl_54` (54 entries, `None` for a joint not provided) and the
/// H36M regressor's 17 joints when the body has one.
#[derive(Debug, Clone, PartialEq)]
pub struct KeypointsRecord {
    pub smpl_54: Vec<Option<Keypoint>>,
    pub h36m: Option<Vec<Keypoint>>,
}

/// Joints of `smpl_54` and of the H36M regressor.
pub const SMPL_54: usize = 54;
pub const H36M: usize = 17;

fn keypoint(field: &Field) -> Result<Option<Keypoint>, SchemaError> {
    if field.is_null() {
        return Ok(None);
    }
    Ok(Some(Keypoint {
        cam: field.get("cam").array()?,
        image: field.get("image").array()?,
    }))
}

fn keypoints_record(field: &Field) -> Result<Option<KeypointsRecord>, SchemaError> {
    // Records written before the block existed have no `keypoints` key.
    if field.is_null() || field.value().is_err() {
        return Ok(None);
    }
    let smpl_54 = field
        .get("smpl_54")
        .items_exact(SMPL_54)?
        .iter()
        .map(keypoint)
        .collect::<Result<Vec<_>, _>>()?;
    let h36m_field = field.get("h36m");
    let h36m = if h36m_field.is_null() {
        None
    } else {
        let joints = h36m_field.items_exact(H36M)?;
        let mut out = Vec::with_capacity(H36M);
        for joint in &joints {
            out.push(keypoint(joint)?.ok_or_else(|| SchemaError {
                path: joint.path().into(),
                expected: "a keypoint {cam, image}".into(),
                found: "null".into(),
            })?);
        }
        Some(out)
    };
    Ok(Some(KeypointsRecord { smpl_54, h36m }))
}

/// One line of `samples/{split}.jsonl`.
#[derive(Debug, Clone, PartialEq)]
pub struct Record {
    pub id: String,
    pub split: String,
    pub index: u64,
    /// rgb, iuv, depth, distortion, mask; `None` for records-only datasets.
    pub files: Option<[FileRef; 5]>,
    pub image_size: [u32; 2],
    pub camera: CameraRecord,
    pub body: BodyRecord,
    pub pelvis_cam: [f64; 3],
    pub t_z: f64,
    pub transl_z: f64,
    pub joints3d_cam: [[f64; 3]; JOINTS],
    pub joints2d: [[f64; 2]; JOINTS],
    pub joints_visible: [bool; JOINTS],
    /// `None` for a record without the block (written before it existed).
    pub keypoints: Option<KeypointsRecord>,
    pub bbox_xywh: [f64; 4],
    pub weak: WeakRecord,
    pub tau: Option<f64>,
    pub tau_vertices: f64,
    pub min_depth_m: f64,
    pub visible_vertex_fraction: f64,
    pub truncated: bool,
}

fn fixed<T: Copy + Default, const N: usize>(values: Vec<T>) -> [T; N] {
    let mut out = [T::default(); N];
    out.copy_from_slice(&values[..N]);
    out
}

impl Record {
    pub fn from_json(value: &Value) -> Result<Self, SchemaError> {
        let root = Field::root(value);
        let files_field = root.get("files");
        let file = |kind: &str| -> Result<FileRef, SchemaError> {
            let f = files_field.get(kind);
            Ok(FileRef {
                path: f.get("path").str()?.to_string(),
                sha256: f.get("sha256").str()?.to_string(),
            })
        };
        let files = if files_field.is_null() {
            None
        } else {
            let [rgb, iuv, depth, distortion, mask] = IMAGE_KINDS.map(file);
            Some([rgb?, iuv?, depth?, distortion?, mask?])
        };
        let size = root.get("image_size").array::<2>()?;
        let camera = root.get("camera");
        let body = root.get("body");
        let weak = root.get("weak_perspective");
        let visible = root
            .get("joints_visible")
            .items_exact(JOINTS)?
            .iter()
            .map(Field::bool)
            .collect::<Result<Vec<bool>, _>>()?;
        Ok(Record {
            id: root.get("id").str()?.to_string(),
            split: root.get("split").str()?.to_string(),
            index: root.get("index").u64()?,
            files,
            image_size: [size[0] as u32, size[1] as u32],
            camera: CameraRecord {
                k: camera.get("K").mat3()?,
                fov_deg: camera.get("fov_deg").f64()?,
                focal_px: camera.get("focal_px").f64()?,
                r: camera.get("R").mat3()?,
                t: camera.get("t").array()?,
                position_world: camera.get("position_world").array()?,
                distance_m: camera.get("distance_m").f64()?,
                azimuth_deg: camera.get("azimuth_deg").f64()?,
                elevation_deg: camera.get("elevation_deg").f64()?,
                roll_deg: camera.get("roll_deg").f64()?,
                look_at_offset: camera.get("look_at_offset").array()?,
            },
            body: BodyRecord {
                model_sha256: body.get("model_sha256").str()?.to_string(),
                gender: body.get("gender").str()?.to_string(),
                betas: body.get("betas").vec_f64()?,
                global_orient: body.get("global_orient").array()?,
                body_pose: fixed(body.get("body_pose").rows::<3>(JOINTS - 1)?),
                transl: body.get("transl").array()?,
                global_orient_world: body.get("global_orient_world").array()?,
                transl_world: body.get("transl_world").array()?,
            },
            pelvis_cam: root.get("pelvis_cam").array()?,
            t_z: root.get("T_z").f64()?,
            transl_z: root.get("transl_z").f64()?,
            joints3d_cam: fixed(root.get("joints3d_cam").rows::<3>(JOINTS)?),
            joints2d: fixed(root.get("joints2d").rows::<2>(JOINTS)?),
            joints_visible: fixed(visible),
            keypoints: keypoints_record(&root.get("keypoints"))?,
            bbox_xywh: root.get("bbox_xywh").array()?,
            weak: WeakRecord {
                crop: weak.get("crop").array()?,
                s: weak.get("s").f64()?,
                tx: weak.get("tx").f64()?,
                ty: weak.get("ty").f64()?,
                f_crop: weak.get("f_crop").f64()?,
            },
            tau: root.get("tau").opt_f64()?,
            tau_vertices: root.get("tau_vertices").f64()?,
            min_depth_m: root.get("min_depth_m").f64()?,
            visible_vertex_fraction: root.get("visible_vertex_fraction").f64()?,
            truncated: root.get("truncated").bool()?,
        })
    }

    /// The tau a protocol and HumanData use: the image's, or the vertices' without images.
    pub fn protocol_tau(&self) -> f64 {
        self.tau.unwrap_or(self.tau_vertices)
    }
}

/// A line of a split's journal that could not be used.
#[derive(Debug, Clone, PartialEq)]
pub struct BadLine {
    pub split: String,
    /// 1-based line number.
    pub line: usize,
    /// The record's id when it could be read, for the report.
    pub id: Option<String>,
    pub error: String,
}

/// A split's records, in file order, and the lines that did not parse.
#[derive(Debug, Clone)]
pub struct SplitRecords {
    pub info: SplitInfo,
    pub path: PathBuf,
    pub records: Vec<Record>,
    pub bad_lines: Vec<BadLine>,
}

/// A dataset directory opened for checking.
#[derive(Debug, Clone)]
pub struct Dataset {
    pub root: PathBuf,
    pub manifest: Manifest,
    pub splits: Vec<SplitRecords>,
}

impl Dataset {
    /// Reads `dataset.json` and every split's records. An unreadable directory or manifest is an
    /// error; a record that does not parse is kept as a [`BadLine`] for the schema check.
    pub fn open(root: &Path) -> Result<Self, CheckError> {
        let manifest_path = root.join("dataset.json");
        let text = std::fs::read_to_string(&manifest_path).map_err(|source| CheckError::Io {
            path: manifest_path.clone(),
            source,
        })?;
        let value: Value = serde_json::from_str(&text).map_err(|source| CheckError::Json {
            path: manifest_path.clone(),
            source,
        })?;
        let manifest = Manifest::from_json(&value).map_err(|source| CheckError::Manifest {
            path: manifest_path,
            source,
        })?;
        let splits = manifest
            .splits
            .iter()
            .map(|info| read_split(root, info))
            .collect::<Result<Vec<_>, CheckError>>()?;
        Ok(Dataset {
            root: root.to_path_buf(),
            manifest,
            splits,
        })
    }
}

fn read_split(root: &Path, info: &SplitInfo) -> Result<SplitRecords, CheckError> {
    let path = root.join("samples").join(format!("{}.jsonl", info.name));
    let text = std::fs::read_to_string(&path).map_err(|source| CheckError::Io {
        path: path.clone(),
        source,
    })?;
    let mut records = Vec::new();
    let mut bad_lines = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let bad = |id: Option<String>, error: String| BadLine {
            split: info.name.clone(),
            line: i + 1,
            id,
            error,
        };
        match serde_json::from_str::<Value>(line) {
            Err(e) => bad_lines.push(bad(None, format!("not JSON: {e}"))),
            Ok(value) => match Record::from_json(&value) {
                Ok(record) => records.push(record),
                Err(e) => {
                    let id = value.get("id").and_then(Value::as_str).map(str::to_owned);
                    bad_lines.push(bad(id, e.to_string()));
                }
            },
        }
    }
    Ok(SplitRecords {
        info: info.clone(),
        path,
        records,
        bad_lines,
    })
}

/// The interval a recipe camera key covers: a `[min, max]` pair, or a density table's support
/// (the `range` of a power density, the first and last x of a piecewise-linear one).
fn support(field: &Field<'_>) -> Result<[f64; 2], SchemaError> {
    if !matches!(field.value()?, Value::Object(_)) {
        return field.array::<2>();
    }
    let density = field.get("density");
    match density.str()? {
        "power" => field.get("range").array::<2>(),
        "piecewise_linear" => {
            let points = field.get("points");
            match points.items()?.as_slice() {
                [first, .., last] => Ok([first.array::<2>()?[0], last.array::<2>()?[0]]),
                _ => Err(SchemaError {
                    path: points.path().into(),
                    expected: "at least two [x, weight] points".into(),
                    found: crate::json::describe(points.value()?),
                }),
            }
        }
        other => Err(SchemaError {
            path: density.path().into(),
            expected: "\"power\" or \"piecewise_linear\"".into(),
            found: format!("{other:?}"),
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_camera_key_covers_its_pair_or_its_densitys_support() {
        let camera = serde_json::json!({
            "pair": [10.0, 140.0],
            "power": {"density": "power", "range": [0.3, 1.2], "exponent": 2.0},
            "linear": {"density": "piecewise_linear", "points": [[0.5, 1.0], [1.5, 0.2], [4.0, 0.0]]},
            "beta": {"density": "beta"},
        });
        let root = Field::root(&camera);
        assert_eq!(support(&root.get("pair")).unwrap(), [10.0, 140.0]);
        assert_eq!(support(&root.get("power")).unwrap(), [0.3, 1.2]);
        assert_eq!(support(&root.get("linear")).unwrap(), [0.5, 4.0]);
        let err = support(&root.get("beta")).unwrap_err();
        assert_eq!(err.path, "beta.density");
    }
}
