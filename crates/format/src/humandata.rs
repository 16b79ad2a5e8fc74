//! MMHuman3D HumanData `.npz` files, the annotations Zolly's `HumanImageDataset` loads
//! (contract section 6), written in Rust.
//!
//! `smpl` and `meta` are dicts stored the way numpy stores a dict in an npz (a pickled 0-d object
//! array of ndarrays); everything else is a plain array. Keypoints use MMHuman3D's 190-joint
//! `human_data` convention: the 24 SMPL joints are filled, every other joint has confidence 0 and
//! mask 0.

use std::io::Cursor;

use pdhuman_pyio::{Compression, NpyArray, NpzWriter, Origin, PyIoError};

use crate::record::SampleRecord;

/// Joints in MMHuman3D's `human_data` convention.
pub const HUMAN_DATA_JOINTS: usize = 190;

/// Where each SMPL joint goes in `human_data`: the first 22 names coincide (pelvis ... right_wrist),
/// and `left_hand`/`right_hand` are entries 188 and 189.
pub const SMPL_TO_HUMAN_DATA: [usize; 24] = [
    0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 188, 189,
];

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
    /// Per SMPL joint: u, v and 1 when the joint is inside the image.
    joints2d: [[f32; 3]; 24],
    joints3d_cam: [[f32; 3]; 24],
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
        Self {
            image_path: rgb_path(r),
            image_size: r.image_size.map(|s| s as i32),
            bbox_xywh: r.bbox_xywh.map(|v| v as f32),
            k: std::array::from_fn(|i| r.camera.k[i / 3][i % 3] as f32),
            tau: record_tau(r) as f32,
            joints2d: std::array::from_fn(|j| {
                let [u, v] = r.joints2d[j];
                let in_frame = (0.0..w).contains(&u) && (0.0..h).contains(&v);
                [u as f32, v as f32, f32::from(u8::from(in_frame))]
            }),
            joints3d_cam: std::array::from_fn(|j| r.joints3d_cam[j].map(|v| v as f32)),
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

/// Encodes the HumanData npz of `rows` (in the order given) in memory.
pub fn encode_humandata(rows: &[&HumanDataRow]) -> Result<Vec<u8>, PyIoError> {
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
    for (i, r) in rows.iter().enumerate() {
        for (j, &target) in SMPL_TO_HUMAN_DATA.iter().enumerate() {
            let at2 = (i * HUMAN_DATA_JOINTS + target) * 3;
            kp2d[at2..at2 + 3].copy_from_slice(&r.joints2d[j]);
            let [x, y, z] = r.joints3d_cam[j];
            let at3 = (i * HUMAN_DATA_JOINTS + target) * 4;
            kp3d[at3..at3 + 4].copy_from_slice(&[x, y, z, 1.0]);
        }
    }
    let mut mask = vec![0u8; HUMAN_DATA_JOINTS];
    for &target in &SMPL_TO_HUMAN_DATA {
        mask[target] = 1;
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
