//! Loading SMPL-format `.npz` and `.pkl` files written by numpy, the errors for broken ones, and
//! `save_npz`.

use std::path::{Path, PathBuf};

use pdhuman_body::{BodyError, BodyModel, Gender};
use pdhuman_testkit::{busy_parts, python, rounded_to_f32, write_smpl_npz, write_smpl_pkl};

/// The error of a load that must fail (without printing a whole model if it does not).
fn expect_error(result: Result<BodyModel, BodyError>) -> BodyError {
    match result {
        Ok(model) => panic!("{} loaded, expected an error", model.origin()),
        Err(err) => err,
    }
}

fn load_error(dir: &tempfile::TempDir, edit: &str) -> (BodyError, PathBuf) {
    let path = write_smpl_npz(dir.path(), "broken.npz", &busy_parts(), edit);
    (expect_error(BodyModel::load(&path)), path)
}

/// The message must let a user find the problem: the file and the key.
fn assert_names(err: &BodyError, path: &Path, key: &str) {
    let message = err.to_string();
    assert!(
        message.contains(&path.display().to_string()),
        "no file in: {message}"
    );
    assert!(message.contains(key), "no `{key}` in: {message}");
}

#[test]
fn loads_a_numpy_written_smpl_file_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let path = write_smpl_npz(dir.path(), "smpl.npz", &busy_parts(), "");
    let model = BodyModel::load(&path).unwrap();
    assert_eq!(model.to_parts(), rounded_to_f32(busy_parts()));
    assert_eq!(model.gender(), Gender::Female);
    assert_eq!(model.extra("tex_eyes").unwrap().data, [0, 255, 1, 2, 3, 4]);
    assert_eq!(model.origin(), path.display().to_string());
    let script =
        "import hashlib, sys; print(hashlib.sha256(open(sys.argv[1], 'rb').read()).hexdigest())";
    let expected = python(script, &[path.as_os_str()]);
    assert_eq!(model.sha256(), Some(expected.trim()));
}

#[test]
fn smplx_layouts_of_posedirs_kintree_and_faces_load_the_same() {
    let dir = tempfile::tempdir().unwrap();
    let edit = r#"
a["posedirs"] = a["posedirs"].reshape(-1, 207).T.copy()
a["kintree_table"][0, 0] = -1
a["f"] = a["f"].astype(np.int32)
a["v_template"] = np.asfortranarray(a["v_template"].astype(np.float64))
del a["gender"]
"#;
    let path = write_smpl_npz(dir.path(), "smplx.npz", &busy_parts(), edit);
    let model = BodyModel::load_with_gender(&path, Some(Gender::Female)).unwrap();
    assert_eq!(model.to_parts(), rounded_to_f32(busy_parts()));
    assert_eq!(BodyModel::load(&path).unwrap().gender(), Gender::Neutral);
}

#[test]
fn a_gender_key_that_contradicts_the_hint_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let path = write_smpl_npz(dir.path(), "female.npz", &busy_parts(), "");
    let err = expect_error(BodyModel::load_with_gender(&path, Some(Gender::Male)));
    assert!(matches!(err, BodyError::Invalid { ref key, .. } if key == "gender"));
    assert_names(&err, &path, "gender");
    let (err, path) = load_error(&dir, r#"a["gender"] = np.array("robot")"#);
    assert!(matches!(err, BodyError::Invalid { ref key, .. } if key == "gender"));
    assert_names(&err, &path, "robot");
}

#[test]
fn truncated_archive_names_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = write_smpl_npz(dir.path(), "cut.npz", &busy_parts(), "");
    let bytes = std::fs::read(&path).unwrap();
    std::fs::write(&path, &bytes[..bytes.len() / 2]).unwrap();
    let err = expect_error(BodyModel::load(&path));
    assert!(matches!(err, BodyError::Npz { .. }), "{err}");
    assert_names(&err, &path, ".npz");
}

#[test]
fn shapedirs_with_the_wrong_vertex_count_is_a_shape_error() {
    let dir = tempfile::tempdir().unwrap();
    let (err, path) = load_error(&dir, r#"a["shapedirs"] = a["shapedirs"][:-1]"#);
    assert!(
        matches!(err, BodyError::Shape { ref key, ref found, .. } if key == "shapedirs" && found == &[63, 3, 4]),
        "{err}"
    );
    assert_names(&err, &path, "`shapedirs`");
    assert!(err.to_string().contains("V = 64"), "{err}");
}

#[test]
fn nan_values_name_the_key_and_index() {
    let dir = tempfile::tempdir().unwrap();
    let (err, path) = load_error(&dir, r#"a["v_template"][3, 1] = np.nan"#);
    assert!(
        matches!(err, BodyError::NonFinite { ref key, index: 10, .. } if key == "v_template"),
        "{err}"
    );
    assert_names(&err, &path, "`v_template`");
    let (err, _) = load_error(&dir, r#"a["weights"][5, 2] = np.inf"#);
    assert!(
        matches!(err, BodyError::NonFinite { ref key, index: 122, .. } if key == "weights"),
        "{err}"
    );
}

#[test]
fn a_missing_key_says_what_was_expected() {
    let dir = tempfile::tempdir().unwrap();
    let (err, path) = load_error(&dir, r#"del a["weights"]"#);
    assert!(
        matches!(err, BodyError::MissingKey { ref key, .. } if key == "weights"),
        "{err}"
    );
    assert_names(&err, &path, "`weights`");
    assert!(err.to_string().contains("skinning weights"));
    let (err, _) = load_error(&dir, r#"del a["ft"]"#);
    assert!(
        matches!(err, BodyError::MissingKey { ref key, .. } if key == "ft"),
        "{err}"
    );
}

#[test]
fn face_indices_out_of_range_are_rejected() {
    let dir = tempfile::tempdir().unwrap();
    let (err, path) = load_error(&dir, r#"a["f"][2, 1] = V + 5"#);
    assert!(
        matches!(err, BodyError::IndexOutOfRange { ref key, row: 2, found: 69, count: 64, .. } if key == "f"),
        "{err}"
    );
    assert_names(&err, &path, "`f`");
    let (err, _) = load_error(
        &dir,
        r#"a["f"] = a["f"].astype(np.int64); a["f"][0, 0] = -1"#,
    );
    assert!(
        matches!(err, BodyError::IndexOutOfRange { found: -1, .. }),
        "{err}"
    );
}

#[test]
fn non_numeric_arrays_are_dtype_errors() {
    let dir = tempfile::tempdir().unwrap();
    let (err, path) = load_error(&dir, r#"a["J_regressor"] = np.full((24, V), "x")"#);
    assert!(
        matches!(err, BodyError::Dtype { ref key, .. } if key == "J_regressor"),
        "{err}"
    );
    assert_names(&err, &path, "`J_regressor`");
    assert!(err.to_string().contains("<U1"), "{err}");
    let (err, _) = load_error(&dir, r#"a["tex_eyes"] = a["tex_eyes"].astype(np.float32)"#);
    assert!(
        matches!(err, BodyError::Dtype { ref key, .. } if key == "tex_eyes"),
        "{err}"
    );
}

#[test]
fn a_kintree_that_is_not_a_tree_is_rejected() {
    let dir = tempfile::tempdir().unwrap();
    let (err, path) = load_error(&dir, r#"a["kintree_table"][0, 5] = 7"#);
    assert!(matches!(err, BodyError::Kintree { .. }), "{err}");
    assert_names(&err, &path, "`kintree_table`");
    assert!(err.to_string().contains("joint 5 with parent 7"), "{err}");
    let (err, _) = load_error(&dir, r#"a["kintree_table"][0, 4] = 30"#);
    assert!(err.to_string().contains("found 30"), "{err}");
    let (err, _) = load_error(&dir, r#"a["kintree_table"][1, 3] = 9"#);
    assert!(err.to_string().contains("row 1"), "{err}");
    let (err, _) = load_error(&dir, r#"a["kintree_table"] = a["kintree_table"][:, :23]"#);
    assert!(
        matches!(err, BodyError::Shape { ref key, .. } if key == "kintree_table"),
        "{err}"
    );
}

#[test]
fn negative_or_unnormalised_weights_are_rejected() {
    let dir = tempfile::tempdir().unwrap();
    let (err, path) = load_error(&dir, r#"a["weights"][24, :2] = [1.5, -0.5]"#);
    assert!(
        matches!(
            err,
            BodyError::NegativeWeight {
                vertex: 24,
                joint: 1,
                ..
            }
        ),
        "{err}"
    );
    assert_names(&err, &path, "`weights`");
    let (err, _) = load_error(&dir, r#"a["weights"][30] *= 1.01"#);
    assert!(
        matches!(err, BodyError::WeightSum { vertex: 30, .. }),
        "{err}"
    );
}

#[test]
fn unknown_extensions_and_missing_files_are_reported() {
    let dir = tempfile::tempdir().unwrap();
    let err = expect_error(BodyModel::load(dir.path().join("model.obj")));
    assert!(
        matches!(err, BodyError::Extension { ref found, .. } if found == "obj"),
        "{err}"
    );
    let missing = dir.path().join("absent.npz");
    let err = expect_error(BodyModel::load(&missing));
    assert!(matches!(err, BodyError::Read { .. }), "{err}");
    assert_names(&err, &missing, "absent.npz");
}

#[test]
fn an_smpl_style_pickle_loads_to_the_same_model_as_the_npz() {
    let dir = tempfile::tempdir().unwrap();
    let npz = write_smpl_npz(dir.path(), "smpl.npz", &busy_parts(), "");
    let pkl = write_smpl_pkl(dir.path(), "smpl.pkl", &busy_parts(), "");
    let from_npz = BodyModel::load(&npz).unwrap();
    let from_pkl = BodyModel::load_with_gender(&pkl, Some(Gender::Female)).unwrap();
    assert_eq!(from_pkl.to_parts(), from_npz.to_parts());
    assert_ne!(from_pkl.sha256(), from_npz.sha256());
    assert_eq!(BodyModel::load(&pkl).unwrap().gender(), Gender::Neutral);
}

#[test]
fn an_unreadable_pickle_explains_how_to_convert_it() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("SMPL_MALE.pkl");
    std::fs::write(&path, b"\x80\x02not a pickle").unwrap();
    let err = expect_error(BodyModel::load_with_gender(&path, Some(Gender::Male)));
    assert!(matches!(err, BodyError::Pickle { .. }), "{err}");
    let message = err.to_string();
    for needle in [
        "smplx.SMPL(",
        "gender=\"male\"",
        "SMPL_MALE.npz",
        "np.savez",
        "lbs_weights",
    ] {
        assert!(message.contains(needle), "no {needle:?} in: {message}");
    }

    // An object pyio does not know (here a collections.Counter) gets the same advice.
    let edit = "import collections; d['J_regressor'] = collections.Counter()";
    let path = write_smpl_pkl(dir.path(), "coo.pkl", &busy_parts(), edit);
    let err = expect_error(BodyModel::load(&path));
    assert!(
        matches!(err, BodyError::Pickle { ref reason, .. } if reason.contains("J_regressor")),
        "{err}"
    );
}

#[test]
fn the_conversion_snippet_is_valid_python() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("SMPL.pkl");
    std::fs::write(&path, b"\x80\x02not a pickle").unwrap();
    let BodyError::Pickle { snippet, .. } = expect_error(BodyModel::load(&path)) else {
        panic!("an unreadable pickle is a pickle error")
    };
    let program = snippet
        .split("<<'PY'\n")
        .nth(1)
        .unwrap()
        .trim_end()
        .trim_end_matches("PY");
    python(
        "import ast, sys; ast.parse(sys.argv[1])",
        &[program.as_ref()],
    );
}

#[test]
fn save_npz_round_trips_and_is_deterministic() {
    let dir = tempfile::tempdir().unwrap();
    let parts = rounded_to_f32(busy_parts());
    let model = BodyModel::from_parts("busy", parts.clone()).unwrap();
    let path = dir.path().join("saved.npz");
    model.save_npz(&path).unwrap();
    let loaded = BodyModel::load(&path).unwrap();
    assert_eq!(loaded.to_parts(), parts);

    let again = dir.path().join("again.npz");
    loaded.save_npz(&again).unwrap();
    assert_eq!(
        std::fs::read(&again).unwrap(),
        std::fs::read(&path).unwrap()
    );
    assert!(!dir.path().join("saved.npz.tmp").exists());
}

#[test]
fn saved_files_have_the_smpl_keys_dtypes_and_shapes_for_numpy() {
    let dir = tempfile::tempdir().unwrap();
    let parts = rounded_to_f32(busy_parts());
    let path = dir.path().join("saved.npz");
    BodyModel::from_parts("busy", parts.clone())
        .unwrap()
        .save_npz(&path)
        .unwrap();
    // numpy checks the layout smplx reads, then re-saves the arrays itself; loading numpy's copy
    // shows numpy read every value we wrote.
    let resaved = dir.path().join("resaved.npz");
    let script = r#"
import sys
import numpy as np
d = np.load(sys.argv[1])
V = 64
expected = {
    "v_template": ("<f4", (V, 3)), "f": ("<i8", (62, 3)), "shapedirs": ("<f4", (V, 3, 4)),
    "posedirs": ("<f4", (V, 3, 207)), "J_regressor": ("<f4", (24, V)), "weights": ("<f4", (V, 24)),
    "kintree_table": ("<i8", (2, 24)), "vt": ("<f4", (10, 2)), "ft": ("<i8", (62, 3)),
    "gender": ("<U6", ()), "tex_eyes": ("|u1", (2, 3)),
}
assert sorted(d.files) == sorted(expected), d.files
for key, (dtype, shape) in expected.items():
    assert (d[key].dtype.str, d[key].shape) == (dtype, shape), (key, d[key].dtype.str, d[key].shape)
assert str(d["gender"]) == "female"
assert d["kintree_table"][0, 0] == -1 and list(d["kintree_table"][1]) == list(range(24))
assert np.reshape(d["posedirs"], [-1, 207]).T.shape == (207, 3 * V)
np.savez(sys.argv[2], **{k: d[k] for k in d.files})
"#;
    python(script, &[path.as_os_str(), resaved.as_os_str()]);
    assert_eq!(BodyModel::load(&resaved).unwrap().to_parts(), parts);
}

#[test]
fn a_model_without_pose_blend_shapes_saves_zero_posedirs_and_reloads_without_them() {
    let dir = tempfile::tempdir().unwrap();
    let mut parts = rounded_to_f32(busy_parts());
    parts.posedirs = None;
    let path = dir.path().join("open.npz");
    BodyModel::from_parts("open", parts.clone())
        .unwrap()
        .save_npz(&path)
        .unwrap();
    let loaded = BodyModel::load(&path).unwrap();
    assert!(!loaded.has_pose_blend_shapes());
    assert_eq!(loaded.to_parts(), parts);
}

#[test]
fn saving_into_a_missing_directory_names_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("no/such/dir/model.npz");
    let model = BodyModel::from_parts("busy", busy_parts()).unwrap();
    let err = model.save_npz(&path).unwrap_err();
    assert!(matches!(err, BodyError::Write { .. }), "{err}");
    assert!(err.to_string().contains("model.npz"), "{err}");
}
