//! MMHuman3D HumanData `.npz` files, the annotations Zolly's `HumanImageDataset` loads
//! (contract section 6), written in Rust.
//!
//! `smpl` and `meta` are dicts stored the way numpy stores a dict in an npz (a pickled 0-d object
//! array of ndarrays); everything else is a plain array. Keypoints use MMHuman3D's 190-joint
//! `human_data` convention: the record's `smpl_54` keypoints are filled (which covers every joint of
//! `h36m` too), every other joint has confidence 0 and mask 0. `misc` names the body model.

use std::io::Cursor;

use pdhuman_body::NUM_SMPL_54;
use pdhuman_pyio::{Compression, NpyArray, NpzWriter, Origin, PyIoError};

use crate::manifest::BodyInfo;
use crate::record::{Keypoint, SampleRecord};

/// Joints in MMHuman3D's `human_data` convention.
pub const HUMAN_DATA_JOINTS: usize = 190;

/// Where each `smpl_54` joint goes in `human_data` (MMHuman3D v0.9.0's name tables): the first 22
/// SMPL joints coincide, the hands are 188 and 189, the 21 landmarks 55..=75 and SPIN's 9 extra
/// joints 144..=152.
pub const SMPL_54_TO_HUMAN_DATA: [usize; NUM_SMPL_54] = [
    0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 188, 189, 55, 56,
    57, 58, 59, 60, 61, 62, 63, 64, 65, 66, 67, 68, 69, 70, 71, 72, 73, 74, 75, 144, 145, 146, 147,
    148, 149, 150, 151, 152,
];

/// MMHuman3D's converters store the tight box scaled by this about its centre.
pub const BBOX_SCALE: f64 = 1.2;

/// The tight box `[x, y, w, h]` scaled by [`BBOX_SCALE`] about its centre.
pub fn scaled_bbox([x, y, w, h]: [f64; 4]) -> [f64; 4] {
    let (cx, cy) = (x + w / 2.0, y + h / 2.0);
    let (sw, sh) = (w * BBOX_SCALE, h * BBOX_SCALE);
    [cx - sw / 2.0, cy - sh / 2.0, sw, sh]
}

/// The record's `smpl_54` keypoints; records without the block give the 24 joints only.
pub fn record_smpl_54(record: &SampleRecord) -> Vec<Option<Keypoint>> {
    match &record.keypoints {
        Some(k) => k.smpl_54.clone(),
        None => (0..NUM_SMPL_54)
            .map(|j| {
                (j < record.joints3d_cam.len()).then(|| Keypoint {
                    cam: record.joints3d_cam[j],
                    image: record.joints2d[j],
                })
            })
            .collect(),
    }
}

/// The gender letters MMHuman3D's `meta['gender']` uses.
fn gender_letter(gender: &str) -> &'static str {
    match gender {
        "male" => "m",
        "female" => "f",
        _ => "n",
    }
}

/// The tau written as `distortion_max`: the image's, or `tau_vertices` for records without images.
pub fn record_tau(record: &SampleRecord) -> f64 {
    record.tau.unwrap_or(record.tau_vertices)
}

/// What HumanData keeps of one record, already in the npz's types: about 1 KiB against the
/// record's several, so [`crate::finish`] holds a split's rows, not its records (the full
/// 153,646-sample PDHuman: ~150 MiB of rows).
pub struct HumanDataRow {
    image_path: String,
    image_size: [i32; 2],
    bbox_xywh: [f32; 4],
    k: [f32; 9],
    tau: f32,
    /// Per `smpl_54` joint: u, v and 1 when the joint is inside the image; zeros where the body
    /// does not provide it.
    keypoints2d: [[f32; 3]; NUM_SMPL_54],
    /// Per `smpl_54` joint: x, y, z and 1 where the body provides it.
    keypoints3d: [[f32; 4]; NUM_SMPL_54],
    global_orient: [f32; 3],
    body_pose: Vec<[f32; 3]>,
    betas: Vec<f32>,
    transl: [f32; 3],
    gender: &'static str,
}

impl From<&SampleRecord> for HumanDataRow {
    fn from(r: &SampleRecord) -> Self {
        let f32s = |v: &[f64]| v.iter().map(|&x| x as f32).collect::<Vec<f32>>();
        let [w, h] = r.image_size.map(f64::from);
        let keypoints = record_smpl_54(r);
        Self {
            image_path: rgb_path(r),
            image_size: r.image_size.map(|s| s as i32),
            bbox_xywh: scaled_bbox(r.bbox_xywh).map(|v| v as f32),
            k: std::array::from_fn(|i| r.camera.k[i / 3][i % 3] as f32),
            tau: record_tau(r) as f32,
            keypoints2d: std::array::from_fn(|j| match keypoints[j] {
                Some(Keypoint { image: [u, v], .. }) => {
                    let in_frame = (0.0..w).contains(&u) && (0.0..h).contains(&v);
                    [u as f32, v as f32, f32::from(u8::from(in_frame))]
                }
                None => [0.0; 3],
            }),
            keypoints3d: std::array::from_fn(|j| match keypoints[j] {
                Some(Keypoint { cam: [x, y, z], .. }) => [x as f32, y as f32, z as f32, 1.0],
                None => [0.0; 4],
            }),
            global_orient: r.body.global_orient.map(|v| v as f32),
            body_pose: r
                .body
                .body_pose
                .iter()
                .map(|p| p.map(|v| v as f32))
                .collect(),
            betas: f32s(&r.body.betas),
            transl: r.body.transl.map(|v| v as f32),
            gender: gender_letter(&r.body.gender),
        }
    }
}

/// Encodes the HumanData npz of `rows` (in the order given), posed with `body`, in memory.
pub fn encode_humandata(rows: &[&HumanDataRow], body: &BodyInfo) -> Result<Vec<u8>, PyIoError> {
    let n = rows.len();
    let per = |f: &dyn Fn(&HumanDataRow) -> &[f32]| -> Vec<f32> {
        rows.iter().flat_map(|r| f(r)).copied().collect()
    };

    let image_path =
        NpyArray::from_strings(&[n], rows.iter().map(|r| r.image_path.clone()).collect())?;
    let image_size = NpyArray::from_i32(&[n, 2], rows.iter().flat_map(|r| r.image_size).collect())?;
    let bbox = NpyArray::from_f32(
        &[n, 5],
        rows.iter()
            .flat_map(|r| r.bbox_xywh.into_iter().chain([1.0]))
            .collect(),
    )?;
    let k = NpyArray::from_f32(&[n, 3, 3], per(&|r| &r.k))?;
    let focal = NpyArray::from_f32(
        &[n, 2],
        rows.iter().flat_map(|r| [r.k[0], r.k[4]]).collect(),
    )?;
    let tau = NpyArray::from_f32(&[n], rows.iter().map(|r| r.tau).collect())?;

    let mut kp2d = vec![0f32; n * HUMAN_DATA_JOINTS * 3];
    let mut kp3d = vec![0f32; n * HUMAN_DATA_JOINTS * 4];
    let mut mask = vec![0u8; HUMAN_DATA_JOINTS];
    for (&target, provided) in SMPL_54_TO_HUMAN_DATA.iter().zip(body.provides_smpl_54()) {
        mask[target] = u8::from(provided);
    }
    for (i, r) in rows.iter().enumerate() {
        for (j, &target) in SMPL_54_TO_HUMAN_DATA.iter().enumerate() {
            let at2 = (i * HUMAN_DATA_JOINTS + target) * 3;
            kp2d[at2..at2 + 3].copy_from_slice(&r.keypoints2d[j]);
            let at3 = (i * HUMAN_DATA_JOINTS + target) * 4;
            kp3d[at3..at3 + 4].copy_from_slice(&r.keypoints3d[j]);
        }
    }
    let kp2d = NpyArray::from_f32(&[n, HUMAN_DATA_JOINTS, 3], kp2d)?;
    let kp3d = NpyArray::from_f32(&[n, HUMAN_DATA_JOINTS, 4], kp3d)?;
    let mask = NpyArray::from_u8(&[HUMAN_DATA_JOINTS], mask)?;

    let num_betas = rows.first().map_or(10, |r| r.betas.len());
    let global_orient = NpyArray::from_f32(&[n, 3], per(&|r| &r.global_orient))?;
    let body_pose = NpyArray::from_f32(&[n, 23, 3], per(&|r| r.body_pose.as_flattened()))?;
    let betas = NpyArray::from_f32(&[n, num_betas], per(&|r| &r.betas))?;
    let transl = NpyArray::from_f32(&[n, 3], per(&|r| &r.transl))?;
    let gender = NpyArray::from_strings(&[n], rows.iter().map(|r| r.gender.to_string()).collect())?;

    let mut npz = NpzWriter::new(
        Cursor::new(Vec::new()),
        Compression::Deflated,
        Origin::file("humandata"),
    );
    npz.add("image_path", &image_path)?;
    npz.add("image_size", &image_size)?;
    npz.add("bbox_xywh", &bbox)?;
    npz.add("K", &k)?;
    npz.add("focal_length", &focal)?;
    npz.add("distortion_max", &tau)?;
    npz.add_pickled_dict(
        "smpl",
        &[
            ("global_orient", &global_orient),
            ("body_pose", &body_pose),
            ("betas", &betas),
            ("transl", &transl),
        ],
    )?;
    npz.add("keypoints2d", &kp2d)?;
    npz.add("keypoints2d_mask", &mask)?;
    npz.add("keypoints3d", &kp3d)?;
    npz.add("keypoints3d_mask", &mask)?;
    npz.add_pickled_dict("meta", &[("gender", &gender)])?;
    npz.add("config", &NpyArray::scalar_str("pdhuman"))?;
    // `misc` is a key HumanData supports, so MMHuman3D's loader keeps it without a warning.
    npz.add_pickled_dict(
        "misc",
        &[
            ("body_model", &NpyArray::scalar_str(&body.file_name)),
            ("body_model_kind", &NpyArray::scalar_str(&body.kind)),
            (
                "body_model_vertices",
                &NpyArray::scalar_i64(body.vertices as i64),
            ),
            ("body_model_sha256", &NpyArray::scalar_str(&body.sha256)),
        ],
    )?;
    npz.add("__key_strict__", &NpyArray::scalar_bool(false))?;
    npz.add("__data_len__", &NpyArray::scalar_i64(n as i64))?;
    npz.add("__keypoints_compressed__", &NpyArray::scalar_bool(false))?;
    Ok(npz.finish()?.into_inner())
}

/// The image HumanData points at: the RGB file, relative to the dataset root (`""` for records
/// without images).
fn rgb_path(record: &SampleRecord) -> String {
    record
        .files
        .as_ref()
        .map(|f| f.rgb.path.clone())
        .unwrap_or_default()
}
