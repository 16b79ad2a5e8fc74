//! Check 7, HumanData: every `humandata/pdhuman_{split}.npz` (all samples, in index order) and
//! `pdhuman_{split}_p{k}.npz` (the protocol's members, in id order) holds exactly what the
//! records say, in MMHuman3D's layout (contract section 6). Floats are compared bit-exactly after
//! the f64 -> f32 rounding the contract's dtypes imply.

use std::path::Path;

use pdhuman_pyio::{NpyArray, NpzReader, PyValue};

use super::protocols::protocol_members;
use crate::dataset::{JOINTS, Record, SplitRecords};
use crate::report::{CheckResult, Probe};

/// Joints in MMHuman3D's `human_data` convention.
pub const HUMAN_DATA_JOINTS: usize = 190;

/// The `human_data` index of each SMPL joint: the first 22 names coincide, and the hands are 188
/// (left_hand) and 189 (right_hand).
pub fn human_data_index(smpl_joint: usize) -> usize {
    match smpl_joint {
        22 => 188,
        23 => 189,
        j => j,
    }
}

pub fn check_humandata(result: &mut CheckResult, root: &Path, splits: &[SplitRecords]) {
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
            check_file(&mut p, &root.join(&file), &file, name, &rows);
            result.add(p);
        }
    }
}

fn gender_letter(gender: &str) -> &'static str {
    match gender {
        "male" => "m",
        "female" => "f",
        _ => "n",
    }
}

/// Compares `array` (shape `[N, rest...]`) row by row with `expected(record)`, bit-exactly in f32.
fn compare_rows(
    p: &mut Probe,
    file: &str,
    split: &str,
    key: &str,
    array: &NpyArray,
    rest: &[usize],
    rows: &[&Record],
    expected: impl Fn(&Record) -> Vec<f32>,
) {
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

fn check_file(p: &mut Probe, path: &Path, file: &str, split: &str, rows: &[&Record]) {
    let mut npz = match NpzReader::open(path) {
        Ok(npz) => npz,
        Err(e) => {
            return p.require("HumanData file", None, false, || {
                (format!("unreadable: {e}"), "a readable npz".into())
            });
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
        compare_rows(p, file, split, "image_size", &a, &[2], rows, |r| {
            r.image_size.map(|s| s as f32).to_vec()
        });
    }
    if let Some(a) = get("bbox_xywh", p) {
        compare_rows(p, file, split, "bbox_xywh", &a, &[5], rows, |r| {
            f32s(r.bbox_xywh.into_iter().chain([1.0]))
        });
    }
    if let Some(a) = get("K", p) {
        compare_rows(p, file, split, "K", &a, &[3, 3], rows, |r| {
            f32s(r.camera.k.into_iter().flatten())
        });
    }
    if let Some(a) = get("focal_length", p) {
        compare_rows(p, file, split, "focal_length", &a, &[2], rows, |r| {
            f32s([r.camera.k[0][0], r.camera.k[1][1]])
        });
    }
    if let Some(a) = get("distortion_max", p) {
        compare_rows(p, file, split, "distortion_max", &a, &[], rows, |r| {
            f32s([r.protocol_tau()])
        });
    }
    if let Some(a) = get("keypoints2d", p) {
        compare_rows(
            p,
            file,
            split,
            "keypoints2d",
            &a,
            &[HUMAN_DATA_JOINTS, 3],
            rows,
            |r| {
                let mut out = vec![0f32; HUMAN_DATA_JOINTS * 3];
                let [w, h] = r.image_size.map(f64::from);
                for j in 0..JOINTS {
                    let [u, v] = r.joints2d[j];
                    let conf = if (0.0..w).contains(&u) && (0.0..h).contains(&v) {
                        1.0
                    } else {
                        0.0
                    };
                    let at = human_data_index(j) * 3;
                    out[at..at + 3].copy_from_slice(&[u as f32, v as f32, conf]);
                }
                out
            },
        );
    }
    if let Some(a) = get("keypoints3d", p) {
        compare_rows(
            p,
            file,
            split,
            "keypoints3d",
            &a,
            &[HUMAN_DATA_JOINTS, 4],
            rows,
            |r| {
                let mut out = vec![0f32; HUMAN_DATA_JOINTS * 4];
                for j in 0..JOINTS {
                    let [x, y, z] = r.joints3d_cam[j];
                    let at = human_data_index(j) * 4;
                    out[at..at + 4].copy_from_slice(&[x as f32, y as f32, z as f32, 1.0]);
                }
                out
            },
        );
    }
    let mut mask = vec![0i64; HUMAN_DATA_JOINTS];
    for j in 0..JOINTS {
        mask[human_data_index(j)] = 1;
    }
    for key in ["keypoints2d_mask", "keypoints3d_mask"] {
        if let Some(a) = get(key, p) {
            p.equal(
                &format!("{file} {key}"),
                None,
                (a.shape().to_vec(), a.to_i64().ok()),
                (vec![HUMAN_DATA_JOINTS], Some(mask.clone())),
            );
        }
    }
    match npz.get_pickled("smpl") {
        Err(e) => p.require(&format!("{file} smpl"), None, false, || {
            (e.to_string(), "a pickled dict".into())
        }),
        Ok(smpl) => {
            let betas = rows.first().map_or(10, |r| r.body.betas.len());
            let entries: [(&str, Vec<usize>, fn(&Record) -> Vec<f32>); 4] = [
                ("global_orient", vec![3], |r| f32s(r.body.global_orient)),
                ("body_pose", vec![JOINTS - 1, 3], |r| {
                    f32s(r.body.body_pose.into_iter().flatten())
                }),
                ("betas", vec![betas], |r| f32s(r.body.betas.iter().copied())),
                ("transl", vec![3], |r| f32s(r.body.transl)),
            ];
            for (key, rest, expected) in entries {
                match smpl.get(key).map(PyValue::to_array) {
                    Some(Ok(a)) => compare_rows(
                        p,
                        file,
                        split,
                        &format!("smpl.{key}"),
                        &a,
                        &rest,
                        rows,
                        expected,
                    ),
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
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn smpl_joints_map_to_the_human_data_names() {
        // Appendix A of the research notes: 21 right_wrist, 188 left_hand, 189 right_hand.
        assert_eq!(human_data_index(0), 0);
        assert_eq!(human_data_index(21), 21);
        assert_eq!(human_data_index(22), 188);
        assert_eq!(human_data_index(23), 189);
    }
}
