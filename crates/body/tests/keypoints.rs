//! The keypoints beyond the 24 joints: smplx's landmark ids and the regressor files beside a SMPL
//! body (written by numpy), a body file's own keypoint keys, and the errors that name what is missing.

use pdhuman_body::{
    BodyKeypoints, BodyModel, EXTRA_FILE, H36M_FILE, NUM_SMPL_54, SMPL_LANDMARK_VERTICES,
    SMPL_VERTEX_COUNT,
};
use sha2::Digest as _;

use pdhuman_testkit::{
    smpl_format_body, smpl_format_extra_regressor, smpl_format_h36m_regressor, stick_figure,
    write_regressor_npy, write_smpl_npz,
};

#[test]
fn a_smpl_topology_body_takes_smplx_ids_and_the_regressor_files_beside_it() {
    let dir = tempfile::tempdir().unwrap();
    let parts = smpl_format_body(10);
    assert_eq!(parts.v_template.len(), SMPL_VERTEX_COUNT);
    let path = write_smpl_npz(dir.path(), "SMPL_NEUTRAL.npz", &parts, "");
    let model = BodyModel::load(&path).unwrap();

    // Without the files: an error naming the missing file and the fix.
    let message = BodyKeypoints::load(&path, &model).unwrap_err().to_string();
    let expected_file = dir.path().join(EXTRA_FILE).display().to_string();
    assert!(message.contains(&expected_file), "{message}");
    assert!(message.contains("next to the model file"), "{message}");
    write_regressor_npy(
        dir.path(),
        EXTRA_FILE,
        &smpl_format_extra_regressor(),
        SMPL_VERTEX_COUNT,
    );
    let message = BodyKeypoints::load(&path, &model).unwrap_err().to_string();
    assert!(message.contains(H36M_FILE), "{message}");
    write_regressor_npy(
        dir.path(),
        H36M_FILE,
        &smpl_format_h36m_regressor(),
        SMPL_VERTEX_COUNT,
    );

    let keypoints = BodyKeypoints::load(&path, &model).unwrap();
    assert_eq!(keypoints.landmarks, Some(SMPL_LANDMARK_VERTICES));
    // The files the keypoints depend on, with the sha256 of their bytes, for dataset.json.
    let sha = |name: &str| {
        let bytes = std::fs::read(dir.path().join(name)).unwrap();
        hex::encode(sha2::Sha256::digest(bytes))
    };
    let files: Vec<(String, String)> = keypoints
        .regressor_files
        .iter()
        .map(|f| (f.file_name(), f.sha256.clone()))
        .collect();
    assert_eq!(
        files,
        [
            (EXTRA_FILE.to_string(), sha(EXTRA_FILE)),
            (H36M_FILE.to_string(), sha(H36M_FILE)),
        ]
    );
    let posed = model.forward(&Default::default()).unwrap();
    let smpl_54 = keypoints.smpl_54(&posed.vertices, &posed.joints);
    assert_eq!(smpl_54.len(), NUM_SMPL_54);
    assert!(smpl_54.iter().all(Option::is_some));
    assert_eq!(smpl_54[0], Some(posed.joints[0]));
    assert_eq!(smpl_54[24], Some(posed.vertices[332])); // nose
    assert_eq!(smpl_54[45], Some(posed.joints[2])); // right_hip_extra = the right hip here
    let h36m = keypoints.h36m(&posed.vertices).unwrap();
    assert_eq!(h36m.len(), 17);
    assert_eq!(h36m[2], posed.joints[4]); // left_knee
}

#[test]
fn a_regressor_file_of_the_wrong_shape_names_the_file_and_the_shape() {
    let dir = tempfile::tempdir().unwrap();
    let path = write_smpl_npz(dir.path(), "m.npz", &smpl_format_body(2), "");
    let model = BodyModel::load(&path).unwrap();
    write_regressor_npy(
        dir.path(),
        EXTRA_FILE,
        &smpl_format_extra_regressor()[..8],
        SMPL_VERTEX_COUNT,
    );
    write_regressor_npy(
        dir.path(),
        H36M_FILE,
        &smpl_format_h36m_regressor(),
        SMPL_VERTEX_COUNT,
    );
    let message = BodyKeypoints::load(&path, &model).unwrap_err().to_string();
    assert!(
        message.contains(EXTRA_FILE) && message.contains("(9, V)"),
        "{message}"
    );
}

#[test]
fn a_body_file_carries_its_own_keypoints_or_none() {
    let dir = tempfile::tempdir().unwrap();
    let parts = stick_figure(2, false);
    // Another topology without keys of its own provides nothing beyond the 24 joints.
    let plain = write_smpl_npz(dir.path(), "plain.npz", &parts, "");
    let model = BodyModel::load(&plain).unwrap();
    assert_eq!(
        BodyKeypoints::load(&plain, &model).unwrap(),
        BodyKeypoints::default()
    );

    let own = write_smpl_npz(
        dir.path(),
        "own.npz",
        &parts,
        "a['landmark_vertex_ids'] = np.arange(21, dtype=np.int64)\n\
         a['J_regressor_extra'] = np.eye(9, 24, 3, dtype=np.float32)\n\
         a['J_regressor_h36m'] = np.eye(17, 24, dtype=np.float32)",
    );
    let model = BodyModel::load(&own).unwrap();
    let keypoints = BodyKeypoints::load(&own, &model).unwrap();
    assert!(
        keypoints.regressor_files.is_empty(),
        "the body file is the only file its own keypoints depend on"
    );
    let posed = model.forward(&Default::default()).unwrap();
    let smpl_54 = keypoints.smpl_54(&posed.vertices, &posed.joints);
    assert_eq!(smpl_54[24 + 20], Some(posed.vertices[20]));
    assert_eq!(smpl_54[45], Some(posed.vertices[3]));
    let arrays = keypoints.arrays(model.num_vertices()).unwrap();
    assert_eq!(arrays.len(), 3);

    let partial = write_smpl_npz(
        dir.path(),
        "partial.npz",
        &parts,
        "a['J_regressor_extra'] = np.eye(9, 24, dtype=np.float32)",
    );
    let model = BodyModel::load(&partial).unwrap();
    let message = BodyKeypoints::load(&partial, &model)
        .unwrap_err()
        .to_string();
    assert!(
        message.contains("partial.npz") && message.contains("landmark_vertex_ids"),
        "{message}"
    );
}
