//! The HumanData files as Zolly consumes them: `tests/consumer/zolly_humandata.py` loads them with
//! MMHuman3D v0.9.0's HumanData and convert_kps semantics and checks the smpl_54 and h36m joint
//! counts, the 1.2-scaled box and distortion_max = max(transl_z / depth) from the depth images, on
//! the open body and on a SMPL-format test body (SMPL's 6,890 vertices, regressor files beside it).

use std::path::Path;

use pdhuman_testkit::{
    SMPL_FORMAT_ROOT, smpl_format_body, smpl_format_extra_regressor, smpl_format_h36m_regressor,
    write_regressor_npy, write_smpl_npz,
};
use serde_json::Value;

use crate::util::*;

/// Runs the consumer script on `dir`, expecting `smpl_54` and `h36m` joints in every file.
fn consume(dir: &Path, smpl_54: usize, h36m: usize) -> String {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/consumer/zolly_humandata.py");
    let out = std::process::Command::new("python3")
        .arg(&script)
        .arg(dir)
        .arg(smpl_54.to_string())
        .arg(h36m.to_string())
        .output()
        .expect("python3 with numpy and OpenEXR is installed for the tests");
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "the consumer test failed:\n{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    stdout
}

/// `pdhuman check --json`: exit code and the humandata check's per-file joint counts. Only the
/// humandata check and those named in `may_fail` may fail.
fn humandata_counts(dir: &Path, extra: &[&str], may_fail: &[&str]) -> (i32, Value) {
    let dir = path_str(dir);
    let mut args = vec!["check", dir.as_str(), "--json"];
    args.extend_from_slice(extra);
    let out = run(&args);
    let report: Value = serde_json::from_slice(&out.stdout).unwrap();
    let checks = report["checks"].as_array().unwrap();
    let code = out.status.code().unwrap();
    let failed: Vec<&Value> = checks.iter().filter(|c| c["failed"] != 0).collect();
    assert!(
        failed
            .iter()
            .all(|c| c["name"] == "humandata" || may_fail.iter().any(|m| c["name"] == *m)),
        "only the humandata check may fail here: {failed:#?}"
    );
    let humandata = checks.iter().find(|c| c["name"] == "humandata").unwrap();
    (code, humandata.clone())
}

/// The per-file joint counts, which the JSON report holds in the check's `details`.
fn assert_counts(humandata: &Value, file: &str, smpl_54: f64, h36m: f64) {
    let stat = |name: String| {
        humandata["details"]
            .as_array()
            .unwrap()
            .iter()
            .find(|s| s["name"] == name.as_str())
            .unwrap_or_else(|| panic!("no stat {name} in {humandata:#}"))["value"]
            .as_f64()
            .unwrap()
    };
    assert_eq!(
        stat(format!("humandata/{file} smpl_54 joints of 54")),
        smpl_54
    );
    assert_eq!(stat(format!("humandata/{file} h36m joints of 17")), h36m);
}

#[test]
fn zolly_gets_every_smpl_54_and_h36m_joint_from_the_open_body() {
    let tmp = temp_dir();
    // Without --quiet, so that the warning at the start is printed.
    let (recipe, dir) = (recipe("ci-tiny.toml"), path_str(tmp.path()));
    let out = run_ok(&["generate", "--recipe", &recipe, "--out", &dir]);
    assert!(
        stderr(&out).contains("Zolly's SMPL_NEUTRAL will not reproduce these meshes"),
        "the open body is not SMPL's topology: generate must say so"
    );
    let consumed = consume(tmp.path(), 54, 17);
    assert!(
        consumed.contains("pdhuman_train.npz samples 4 smpl_54 54/54 h36m 17/17"),
        "{consumed}"
    );
    let (code, humandata) = humandata_counts(tmp.path(), &[], &[]);
    assert_eq!(code, 0, "{humandata:#}");
    assert_counts(&humandata, "pdhuman_train.npz", 54.0, 17.0);
    assert_counts(&humandata, "pdhuman_test.npz", 54.0, 17.0);
}

#[test]
fn zolly_gets_every_joint_and_its_t_z_from_a_smpl_format_body() {
    let tmp = temp_dir();
    let body_dir = tmp.path().join("smpl");
    std::fs::create_dir_all(&body_dir).unwrap();
    let parts = smpl_format_body(10);
    let vertices = parts.v_template.len();
    let body = write_smpl_npz(&body_dir, "SMPL_NEUTRAL.npz", &parts, "");
    let body_arg = path_str(&body);
    let data = tmp.path().join("ds");

    // Without the regressor files beside the model: refused, naming the file and the fix.
    let recipe = recipe("ci-tiny.toml");
    let data_arg = path_str(&data);
    let refused = run(&[
        "generate", "--recipe", &recipe, "--out", &data_arg, "--body", &body_arg, "--quiet",
    ]);
    assert!(!refused.status.success());
    assert!(
        stderr(&refused).contains("J_regressor_extra.npy"),
        "{}",
        stderr(&refused)
    );

    write_regressor_npy(
        &body_dir,
        "J_regressor_extra.npy",
        &smpl_format_extra_regressor(),
        vertices,
    );
    write_regressor_npy(
        &body_dir,
        "J_regressor_h36m.npy",
        &smpl_format_h36m_regressor(),
        vertices,
    );
    let out = generate_tiny(&data, &["--body", &body_arg]);
    assert!(
        !stderr(&out).contains("SMPL_NEUTRAL will not reproduce"),
        "a 6,890-vertex body needs no warning: {}",
        stderr(&out)
    );
    let consumed = consume(&data, 54, 17);
    assert!(
        consumed.contains("pdhuman_test.npz samples 4 smpl_54 54/54 h36m 17/17"),
        "{consumed}"
    );
    // T_z is SMPL's transl z; the pelvis depth, recorded beside it, is J0_z (2.8 cm) more.
    for record in records(&data, "train") {
        let t_z = record["T_z"].as_f64().unwrap();
        assert_eq!(t_z, record["body"]["transl"][2].as_f64().unwrap());
        let pelvis_z = record["pelvis_cam"][2].as_f64().unwrap();
        assert!(
            (pelvis_z - t_z - SMPL_FORMAT_ROOT[2]).abs() < 1e-9,
            "{pelvis_z} - {t_z}"
        );
    }
    // The box body's overlapping limb boxes put depth steps inside Zolly's 56x56 crop cells, more
    // than the zolly_parity budget (tuned on smooth bodies) allows; every other check must pass.
    let (_, humandata) = humandata_counts(&data, &["--body", &body_arg], &["zolly_parity"]);
    assert_eq!(humandata["failed"], 0, "{humandata:#}");
    assert_counts(&humandata, "pdhuman_train.npz", 54.0, 17.0);

    // dataset.json records both regressor files by name with their sha256, and the provenance
    // check compares them with the files beside the body.
    let manifest: Value =
        serde_json::from_str(&std::fs::read_to_string(data.join("dataset.json")).unwrap()).unwrap();
    let regressors: Vec<(&str, &str)> = manifest["assets"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|a| a["kind"] == "keypoint_regressor")
        .map(|a| (a["id"].as_str().unwrap(), a["sha256"].as_str().unwrap()))
        .collect();
    let sha = |name: &str| {
        use sha2::Digest;
        hex::encode(sha2::Sha256::digest(
            std::fs::read(body_dir.join(name)).unwrap(),
        ))
    };
    assert_eq!(
        regressors,
        [
            (
                "J_regressor_extra.npy",
                sha("J_regressor_extra.npy").as_str()
            ),
            ("J_regressor_h36m.npy", sha("J_regressor_h36m.npy").as_str()),
        ]
    );
    let provenance = |report: &Value| {
        report["checks"]
            .as_array()
            .unwrap()
            .iter()
            .find(|c| c["name"] == "provenance")
            .unwrap()
            .clone()
    };
    let data_arg = path_str(&data);
    let check = |what: &str| -> Value {
        let out = run(&[
            "check",
            &data_arg,
            "--json",
            "--body",
            &body_arg,
            "--samples",
            "1",
        ]);
        serde_json::from_slice(&out.stdout).unwrap_or_else(|e| panic!("{what}: {e}"))
    };
    assert_eq!(provenance(&check("the files as made"))["failed"], 0);
    // Another valid H36M regressor (its first joint moved to the next vertex): refused by its
    // sha256, the file named.
    let mut moved = smpl_format_h36m_regressor();
    for entry in &mut moved[0] {
        entry.0 = (entry.0 + 1) % vertices as u32;
    }
    write_regressor_npy(&body_dir, "J_regressor_h36m.npy", &moved, vertices);
    let c = provenance(&check("a changed regressor"));
    assert_eq!(c["failed"], 1, "{c:#}");
    assert_eq!(
        c["worst"]["sample"],
        path_str(&body_dir.join("J_regressor_h36m.npy"))
    );
    assert_eq!(
        c["worst"]["what"],
        "keypoint_regressor J_regressor_h36m.npy sha256 vs dataset.json assets"
    );
}

#[test]
fn a_humandata_file_that_lacks_a_joint_the_body_provides_fails_the_check() {
    let tmp = temp_dir();
    generate_tiny(tmp.path(), &[]);
    let path = tmp.path().join("humandata").join("pdhuman_train.npz");
    // headtop (human_data 147): mask and confidence 0, as a converter without the regressor writes.
    python(&format!(
        r#"
import numpy as np
path = {path:?}
d = dict(np.load(path, allow_pickle=True))
for key in ["keypoints2d_mask", "keypoints3d_mask"]:
    d[key] = d[key].copy(); d[key][147] = 0
d["keypoints2d"] = d["keypoints2d"].copy(); d["keypoints2d"][:, 147] = 0
np.savez_compressed(path[:-4], **d)
"#,
        path = path_str(&path)
    ));
    let (code, humandata) = humandata_counts(tmp.path(), &[], &[]);
    assert_eq!(code, 1);
    assert!(humandata["failed"].as_u64().unwrap() > 0);
    assert_counts(&humandata, "pdhuman_train.npz", 53.0, 16.0);
}
