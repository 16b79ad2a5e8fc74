//! Check 7, HumanData: every `humandata/pdhuman_{split}.npz` (all samples, in index order) and
//! `pdhuman_{split}_p{k}.npz` (the protocol's members, in id order) holds exactly what the
//! records say, in MMHuman3D's layout (contract section 6). Floats are compared bit-exactly after
//! the f64 -> f32 rounding the contract's dtypes imply.

use std::path::Path;

use pdhuman_pyio::{NpyArray, NpzReader, PyValue};

use super::protocols::protocol_members;
use crate::dataset::{BodyInfo, H36M, JOINTS, Keypoint, Record, SMPL_54, SplitRecords};
use crate::report::{CheckResult, Probe, Stat};

/// Joints in MMHuman3D's `human_data` convention.
pub const HUMAN_DATA_JOINTS: usize = 190;

/// The `human_data` index of each `smpl_54` joint, by name in MMHuman3D v0.9.0's tables
/// (`keypoints_mapping/{human_data,smpl}.py`): pelvis..right_wrist 0..=21, the hands 188 and 189,
/// nose..right_pinky 55..=75, right_hip_extra..head_extra 144..=152.
pub const SMPL_54_HUMAN_DATA: [usize; SMPL_54] = [
    0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 188, 189, 55, 56,
    57, 58, 59, 60, 61, 62, 63, 64, 65, 66, 67, 68, 69, 70, 71, 72, 73, 74, 75, 144, 145, 146, 147,
    148, 149, 150, 151, 152,
];

/// The `human_data` index of each joint of MMHuman3D's `h36m` convention (`h36m.py`).
pub const H36M_HUMAN_DATA: [usize; H36M] = [
    148, 145, 4, 7, 144, 5, 8, 150, 146, 152, 147, 16, 18, 20, 17, 19, 21,
];

/// MMHuman3D's converters store the tight box scaled by this about its centre.
pub const BBOX_SCALE: f64 = 1.2;

/// What the HumanData check needs beyond the records: which `smpl_54` joints the body provides and
/// how the dataset names the body.
pub struct HumanDataExpectations<'a> {
    pub provided: [bool; SMPL_54],
    pub body: &'a BodyInfo,
}

pub fn check_humandata(
    result: &mut CheckResult,
    root: &Path,
    splits: &[SplitRecords],
    expect: &HumanDataExpectations,
) {
    let mut fewest: Option<[usize; 2]> = None;
    for split in splits {
        let name = &split.info.name;
        let all: Vec<&Record> = split.records.iter().collect();
        let mut files = vec![(format!("humandata/pdhuman_{name}.npz"), all)];
        for (i, &threshold) in split.info.protocols.iter().enumerate() {
            files.push((
                format!("humandata/pdhuman_{name}_p{}.npz", i + 1),
                protocol_members(&split.records, threshold),
            ));
        }
        for (file, rows) in files {
            let mut p = Probe::new(file.clone());
            let counts = check_file(&mut p, &root.join(&file), &file, name, &rows, expect);
            if let Some([smpl_54, h36m]) = counts {
                result.details.push(Stat::count(
                    format!("{file} smpl_54 joints of {SMPL_54}"),
                    smpl_54 as u64,
                ));
                result.details.push(Stat::count(
                    format!("{file} h36m joints of {H36M}"),
                    h36m as u64,
                ));
                let [a, b] = fewest.unwrap_or([smpl_54, h36m]);
                fewest = Some([a.min(smpl_54), b.min(h36m)]);
            }
            result.add(p);
        }
    }
    // The line shows the fewest joints any file provides; the JSON report has every file's.
    if let Some([smpl_54, h36m]) = fewest {
        result.stats.push(Stat::count(
            format!("smpl_54 joints (of {SMPL_54})"),
            smpl_54 as u64,
        ));
        result
            .stats
            .push(Stat::count(format!("h36m joints (of {H36M})"), h36m as u64));
    }
}

fn gender_letter(gender: &str) -> &'static str {
    match gender {
        "male" => "m",
        "female" => "f",
        _ => "n",
    }
}

/// What one row of a HumanData array should hold, computed from its record.
type RowValues = fn(&Record) -> Vec<f32>;

/// The records one HumanData file holds, in its row order.
struct FileRows<'a> {
    file: &'a str,
    split: &'a str,
    records: &'a [&'a Record],
}

/// Compares `array` (shape `[N, rest...]`) row by row with `expected(record)`, bit-exactly in f32.
fn compare_rows(
    p: &mut Probe,
    rows: &FileRows<'_>,
    key: &str,
    array: &NpyArray,
    rest: &[usize],
    expected: impl Fn(&Record) -> Vec<f32>,
) {
    let FileRows {
        file,
        split,
        records: rows,
    } = *rows;
    let mut shape = vec![rows.len()];
    shape.extend_from_slice(rest);
    if !p.equal(
        &format!("{file} {key} shape"),
        None,
        array.shape().to_vec(),
        shape,
    ) {
        return;
    }
    let values = match array.to_f32() {
        Ok(v) => v,
        Err(e) => {
            return p.require(&format!("{file} {key}"), None, false, || {
                (e.to_string(), "a numeric array".into())
            });
        }
    };
    let per_row: usize = rest.iter().product();
    for (row, record) in rows.iter().enumerate() {
        let want = expected(record);
        let have = &values[row * per_row..(row + 1) * per_row];
        if let Some(at) = (0..per_row).find(|&i| have[i].to_bits() != want[i].to_bits()) {
            p.fail_for(
                format!("{split}/{}", record.id),
                &format!("{file} {key} (row {row}, flat element {at})"),
                have[at].to_string(),
                want[at].to_string(),
            );
        }
    }
}

fn f32s(values: impl IntoIterator<Item = f64>) -> Vec<f32> {
    values.into_iter().map(|v| v as f32).collect()
}

/// The record's `smpl_54` keypoints (the 24 joints alone for a record without the block).
fn smpl_54(r: &Record) -> Vec<Option<Keypoint>> {
    match &r.keypoints {
        Some(k) => k.smpl_54.clone(),
        None => (0..SMPL_54)
            .map(|j| {
                (j < JOINTS).then(|| Keypoint {
                    cam: r.joints3d_cam[j],
                    image: r.joints2d[j],
                })
            })
            .collect(),
    }
}

/// Checks one file; returns how many `smpl_54` and `h36m` joints its masks provide.
fn check_file(
    p: &mut Probe,
    path: &Path,
    file: &str,
    split: &str,
    rows: &[&Record],
    expect: &HumanDataExpectations,
) -> Option<[usize; 2]> {
    let mut npz = match NpzReader::open(path) {
        Ok(npz) => npz,
        Err(e) => {
            p.require("HumanData file", None, false, || {
                (format!("unreadable: {e}"), "a readable npz".into())
            });
            return None;
        }
    };
    let mut get = |key: &str, p: &mut Probe| match npz.get(key) {
        Ok(a) => Some(a),
        Err(e) => {
            p.require(&format!("{file} {key}"), None, false, || {
                (e.to_string(), "present".into())
            });
            None
        }
    };
    let n = rows.len();
    let file_rows = FileRows {
        file,
        split,
        records: rows,
    };
    if let Some(a) = get("__data_len__", p) {
        p.equal(
            &format!("{file} __data_len__"),
            None,
            a.to_i64().ok(),
            Some(vec![n as i64]),
        );
    }
    for key in ["__key_strict__", "__keypoints_compressed__"] {
        if let Some(a) = get(key, p) {
            p.equal(
                &format!("{file} {key}"),
                None,
                a.to_i64().ok(),
                Some(vec![0]),
            );
        }
    }
    if let Some(a) = get("config", p) {
        p.equal(
            &format!("{file} config"),
            None,
            a.to_strings().ok(),
            Some(vec!["pdhuman".to_string()]),
        );
    }
    if let Some(a) = get("image_path", p) {
        match a.to_strings() {
            Ok(paths) if paths.len() == n => {
                for (row, (have, record)) in paths.iter().zip(rows).enumerate() {
                    let want = record.files.as_ref().map_or("", |f| f[0].path.as_str());
                    if have != want {
                        p.fail_for(
                            format!("{split}/{}", record.id),
                            &format!("{file} image_path (row {row})"),
                            have.clone(),
                            want.to_string(),
                        );
                    }
                }
            }
            Ok(paths) => p.fail_for(
                file.to_string(),
                &format!("{file} image_path length"),
                paths.len().to_string(),
                n.to_string(),
            ),
            Err(e) => p.require(&format!("{file} image_path"), None, false, || {
                (e.to_string(), "a <U string array".into())
            }),
        }
    }
    if let Some(a) = get("image_size", p) {
        compare_rows(p, &file_rows, "image_size", &a, &[2], |r| {
            r.image_size.map(|s| s as f32).to_vec()
        });
    }
    if let Some(a) = get("bbox_xywh", p) {
        compare_rows(p, &file_rows, "bbox_xywh", &a, &[5], |r| {
            let [x, y, w, h] = r.bbox_xywh;
            let (sw, sh) = (w * BBOX_SCALE, h * BBOX_SCALE);
            f32s([x + w / 2.0 - sw / 2.0, y + h / 2.0 - sh / 2.0, sw, sh, 1.0])
        });
    }
    if let Some(a) = get("K", p) {
        compare_rows(p, &file_rows, "K", &a, &[3, 3], |r| {
            f32s(r.camera.k.into_iter().flatten())
        });
    }
    if let Some(a) = get("focal_length", p) {
        compare_rows(p, &file_rows, "focal_length", &a, &[2], |r| {
            f32s([r.camera.k[0][0], r.camera.k[1][1]])
        });
    }
    if let Some(a) = get("distortion_max", p) {
        compare_rows(p, &file_rows, "distortion_max", &a, &[], |r| {
            f32s([r.protocol_tau()])
        });
    }
    if let Some(a) = get("keypoints2d", p) {
        compare_rows(
            p,
            &file_rows,
            "keypoints2d",
            &a,
            &[HUMAN_DATA_JOINTS, 3],
            |r| {
                let mut out = vec![0f32; HUMAN_DATA_JOINTS * 3];
                let [w, h] = r.image_size.map(f64::from);
                for (j, k) in smpl_54(r).into_iter().enumerate() {
                    if let Some(Keypoint { image: [u, v], .. }) = k {
                        let conf = if (0.0..w).contains(&u) && (0.0..h).contains(&v) {
                            1.0
                        } else {
                            0.0
                        };
                        let at = SMPL_54_HUMAN_DATA[j] * 3;
                        out[at..at + 3].copy_from_slice(&[u as f32, v as f32, conf]);
                    }
                }
                out
            },
        );
    }
    if let Some(a) = get("keypoints3d", p) {
        compare_rows(
            p,
            &file_rows,
            "keypoints3d",
            &a,
            &[HUMAN_DATA_JOINTS, 4],
            |r| {
                let mut out = vec![0f32; HUMAN_DATA_JOINTS * 4];
                for (j, k) in smpl_54(r).into_iter().enumerate() {
                    if let Some(Keypoint { cam: [x, y, z], .. }) = k {
                        let at = SMPL_54_HUMAN_DATA[j] * 4;
                        out[at..at + 4].copy_from_slice(&[x as f32, y as f32, z as f32, 1.0]);
                    }
                }
                out
            },
        );
    }
    // The mask holds every joint the body provides (a file that lacks one fails here).
    let mut mask = vec![0i64; HUMAN_DATA_JOINTS];
    for (j, &provided) in expect.provided.iter().enumerate() {
        if provided {
            mask[SMPL_54_HUMAN_DATA[j]] = 1;
        }
    }
    let mut counts = None;
    for key in ["keypoints2d_mask", "keypoints3d_mask"] {
        if let Some(a) = get(key, p) {
            let have = a.to_i64().ok();
            if let Some(have) = have.as_ref().filter(|h| h.len() == HUMAN_DATA_JOINTS) {
                let present = |indices: &[usize]| indices.iter().filter(|&&i| have[i] == 1).count();
                counts = Some([present(&SMPL_54_HUMAN_DATA), present(&H36M_HUMAN_DATA)]);
            }
            p.equal(
                &format!("{file} {key} (1 for every joint the body provides)"),
                None,
                (a.shape().to_vec(), have),
                (vec![HUMAN_DATA_JOINTS], Some(mask.clone())),
            );
        }
    }
    check_misc(p, &mut npz, file, expect.body);
    match npz.get_pickled("smpl") {
        Err(e) => p.require(&format!("{file} smpl"), None, false, || {
            (e.to_string(), "a pickled dict".into())
        }),
        Ok(smpl) => {
            let betas = rows.first().map_or(10, |r| r.body.betas.len());
            let entries: [(&str, Vec<usize>, RowValues); 4] = [
                ("global_orient", vec![3], |r| f32s(r.body.global_orient)),
                ("body_pose", vec![JOINTS - 1, 3], |r| {
                    f32s(r.body.body_pose.into_iter().flatten())
                }),
                ("betas", vec![betas], |r| f32s(r.body.betas.iter().copied())),
                ("transl", vec![3], |r| f32s(r.body.transl)),
            ];
            for (key, rest, expected) in entries {
                match smpl.get(key).map(PyValue::to_array) {
                    Some(Ok(a)) => {
                        compare_rows(p, &file_rows, &format!("smpl.{key}"), &a, &rest, expected)
                    }
                    _ => p.require(&format!("{file} smpl.{key}"), None, false, || {
                        (smpl.describe(), format!("a dict with an array `{key}`"))
                    }),
                }
            }
        }
    }
    match npz.get_pickled("meta") {
        Err(e) => p.require(&format!("{file} meta"), None, false, || {
            (e.to_string(), "a pickled dict".into())
        }),
        Ok(meta) => {
            let genders = meta
                .get("gender")
                .and_then(|g| g.to_array().ok())
                .and_then(|a| a.to_strings().ok());
            let want: Vec<String> = rows
                .iter()
                .map(|r| gender_letter(&r.body.gender).to_string())
                .collect();
            p.equal(&format!("{file} meta.gender"), None, genders, Some(want));
        }
    }
    counts
}

/// `misc` names the body the `smpl` parameters belong to, as `dataset.json` does.
fn check_misc(p: &mut Probe, npz: &mut NpzReader<std::fs::File>, file: &str, body: &BodyInfo) {
    let misc = match npz.get_pickled("misc") {
        Ok(misc) => misc,
        Err(e) => {
            return p.require(&format!("{file} misc"), None, false, || {
                (e.to_string(), "a pickled dict naming the body model".into())
            });
        }
    };
    let text = |key: &str| {
        misc.get(key)
            .and_then(|v| v.to_array().ok())
            .and_then(|a| a.to_strings().ok())
    };
    for (key, want) in [
        ("body_model", &body.file_name),
        ("body_model_kind", &body.kind),
        ("body_model_sha256", &body.sha256),
    ] {
        p.equal(
            &format!("{file} misc.{key} vs dataset.json"),
            None,
            text(key),
            Some(vec![want.clone()]),
        );
    }
    let vertices = misc
        .get("body_model_vertices")
        .and_then(|v| v.to_array().ok())
        .and_then(|a| a.to_i64().ok());
    p.equal(
        &format!("{file} misc.body_model_vertices vs dataset.json"),
        None,
        vertices,
        Some(vec![body.vertices as i64]),
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn h36m_joints_are_smpl_54_joints_in_human_data() {
        // MMHuman3D's h36m names are all smpl_54 names, so filling smpl_54 fills h36m.
        for index in H36M_HUMAN_DATA {
            assert!(SMPL_54_HUMAN_DATA.contains(&index), "{index}");
        }
        // Appendix A of the research notes: 21 right_wrist, 188 left_hand, 55 nose, 147 headtop.
        assert_eq!(SMPL_54_HUMAN_DATA[21], 21);
        assert_eq!(SMPL_54_HUMAN_DATA[22], 188);
        assert_eq!(SMPL_54_HUMAN_DATA[24], 55);
        assert_eq!(SMPL_54_HUMAN_DATA[48], 147);
    }
}
