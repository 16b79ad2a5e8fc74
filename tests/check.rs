//! `pdhuman check` end to end: it passes on a freshly generated ci-tiny dataset, and each
//! mutation of a fresh copy of it is caught by the check meant for it, naming the sample.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use serde_json::Value;

use crate::util::*;

/// The ci-tiny dataset, generated once for every test of this module (copies are mutated).
fn tiny() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("check-ci-tiny");
        if dir.exists() {
            std::fs::remove_dir_all(&dir).unwrap();
        }
        generate_tiny(&dir, &[]);
        dir
    })
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        let target = to.join(entry.file_name());
        if entry.file_type().unwrap().is_dir() {
            copy_dir(&entry.path(), &target);
        } else {
            std::fs::copy(entry.path(), &target).unwrap();
        }
    }
}

/// A fresh copy of the tiny dataset.
fn copy() -> tempfile::TempDir {
    let tmp = temp_dir();
    copy_dir(tiny(), tmp.path());
    tmp
}

/// `pdhuman check DIR --json EXTRA...`: the exit code and the report.
fn check(dir: &Path, extra: &[&str]) -> (i32, Value) {
    let dir = path_str(dir);
    let mut args = vec!["check", dir.as_str(), "--json"];
    args.extend_from_slice(extra);
    let out = run(&args);
    let code = out.status.code().expect("pdhuman check exits with a code");
    let report = serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
        panic!(
            "pdhuman check printed no JSON report ({e}):\n{}",
            stderr(&out)
        )
    });
    (code, report)
}

fn result<'a>(report: &'a Value, name: &str) -> &'a Value {
    report["checks"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["name"] == name)
        .unwrap_or_else(|| panic!("no check {name}"))
}

/// The check `name` failed, and its worst offender is `sample`.
fn assert_caught(report: &Value, name: &str, sample: &str) {
    let c = result(report, name);
    assert!(
        c["failed"].as_u64().unwrap() > 0,
        "{name} should fail:\n{report:#}"
    );
    assert_eq!(
        c["worst"]["sample"], sample,
        "{name} names the mutated sample:\n{c:#}"
    );
}

/// Rewrites one record of a split's journal.
fn edit_record(root: &Path, split: &str, index: usize, edit: impl FnOnce(&mut Value)) {
    let mut recs = records(root, split);
    edit(&mut recs[index]);
    let text: String = recs
        .iter()
        .map(|r| format!("{}\n", serde_json::to_string(r).unwrap()))
        .collect();
    std::fs::write(root.join("samples").join(format!("{split}.jsonl")), text).unwrap();
}

/// Replaces a sample's image file and records its new sha256, so only the content check sees it.
fn replace_image(root: &Path, split: &str, index: usize, kind: &str, bytes: &[u8]) {
    let rec = &records(root, split)[index];
    let path = rec["files"][kind]["path"].as_str().unwrap().to_string();
    std::fs::write(root.join(&path), bytes).unwrap();
    let sha = pdhuman_check::files::sha256_hex(bytes);
    edit_record(root, split, index, |r| {
        r["files"][kind]["sha256"] = Value::from(sha)
    });
}

fn image_bytes(root: &Path, split: &str, index: usize, kind: &str) -> Vec<u8> {
    let rec = &records(root, split)[index];
    std::fs::read(root.join(rec["files"][kind]["path"].as_str().unwrap())).unwrap()
}

#[test]
fn a_generated_dataset_passes_every_check() {
    for extra in [&[][..], &["--full"][..]] {
        let (code, report) = check(tiny(), extra);
        assert_eq!(code, 0, "{report:#}");
        assert_eq!(report["failed"], 0);
        assert_eq!(report["passed"], 10);
        assert_eq!(report["samples_checked"], 8);
    }
    let dir = path_str(tiny());
    let text = String::from_utf8(run(&["check", dir.as_str()]).stdout).unwrap();
    assert_eq!(text.lines().last(), Some("10 passed, 0 failed"), "{text}");
    assert_eq!(text.lines().filter(|l| l.contains(" passed, ")).count(), 1);
    let (_, report) = check(tiny(), &[]);
    assert_one_short_line_per_check(&text, &report);
}

/// The text report: a header, one line per check of the JSON report (in its order, each at most
/// 160 characters, counts without exponents), then the totals.
fn assert_one_short_line_per_check(text: &str, report: &Value) {
    let names: Vec<&str> = report["checks"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["name"].as_str().unwrap())
        .collect();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), names.len() + 2, "{text}");
    for (line, name) in lines[1..=names.len()].iter().zip(&names) {
        assert!(line.starts_with(&format!("{name} ")), "{name}: {line}");
        assert!(
            line.chars().count() <= 160,
            "{} characters: {line}",
            line.chars().count()
        );
        let chars: Vec<char> = line.chars().collect();
        let exponent = chars
            .windows(3)
            .any(|w| w[0].is_ascii_digit() && w[1] == 'e' && w[2].is_ascii_digit());
        assert!(!exponent, "a count in scientific notation: {line}");
    }
}

#[test]
fn a_failing_check_names_its_worst_item_on_its_one_line() {
    let tmp = copy();
    for (split, index, shift) in [("train", 1, 1.0), ("test", 3, 4.0)] {
        edit_record(tmp.path(), split, index, |r| {
            let cx = r["camera"]["K"][0][2].as_f64().unwrap();
            r["camera"]["K"][0][2] = Value::from(cx + shift);
        });
    }
    let dir = path_str(tmp.path());
    let out = run(&["check", dir.as_str()]);
    assert_eq!(out.status.code(), Some(1));
    let text = String::from_utf8(out.stdout).unwrap();
    let (_, report) = check(tmp.path(), &[]);
    assert_one_short_line_per_check(&text, &report);
    let camera = text.lines().find(|l| l.starts_with("camera ")).unwrap();
    assert!(
        camera.contains("FAIL 2 of 8 samples failed; worst: test/00000003 ")
            && camera.ends_with("; 1 more failed: --json"),
        "{camera}"
    );
    // The JSON report lists every failed sample.
    let failures = result(&report, "camera")["failures"].as_array().unwrap();
    let samples: Vec<&str> = failures
        .iter()
        .map(|f| f["sample"].as_str().unwrap())
        .collect();
    assert_eq!(samples, ["test/00000003", "train/00000001"]);
}

#[test]
fn records_only_datasets_skip_the_image_checks_and_pass_the_others() {
    let tmp = temp_dir();
    generate_tiny(tmp.path(), &["--records-only"]);
    let (code, report) = check(tmp.path(), &[]);
    assert_eq!(code, 0, "{report:#}");
    for name in ["images", "zolly_parity"] {
        assert!(
            result(&report, name)["skipped"].is_string(),
            "{name} is skipped"
        );
    }
    assert_eq!(report["passed"], 8);
}

#[test]
fn an_unreadable_directory_is_an_error_not_a_failed_check() {
    let tmp = temp_dir();
    let out = run(&["check", path_str(&tmp.path().join("missing")).as_str()]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(stderr(&out).contains("dataset.json"), "{}", stderr(&out));
}

#[test]
fn a_scaled_distortion_image_fails_the_image_check() {
    let tmp = copy();
    let root = tmp.path();
    let bytes = image_bytes(root, "test", 0, "distortion");
    let values = pdhuman_check::files::decode_exr(&bytes, "Y", [128, 128]).unwrap();
    let scaled: Vec<f32> = values.iter().map(|v| v * 1.01).collect();
    replace_image(
        root,
        "test",
        0,
        "distortion",
        &pdhuman_format::files::encode_exr_channel(&scaled, 128, 128, "Y").unwrap(),
    );
    let (code, report) = check(root, &[]);
    assert_eq!(code, 1);
    assert_caught(&report, "images", "test/00000000");
}

#[test]
fn a_moved_principal_point_fails_the_camera_check() {
    let tmp = copy();
    edit_record(tmp.path(), "train", 1, |r| {
        let cx = r["camera"]["K"][0][2].as_f64().unwrap();
        r["camera"]["K"][0][2] = Value::from(cx + 1.0);
    });
    let (code, report) = check(tmp.path(), &[]);
    assert_eq!(code, 1);
    assert_caught(&report, "camera", "train/00000001");
}

#[test]
fn swapped_joints_fail_the_body_check() {
    let tmp = copy();
    edit_record(tmp.path(), "train", 2, |r| {
        let joints = r["joints3d_cam"].as_array_mut().unwrap();
        joints.swap(4, 5); // left and right knee
    });
    let (code, report) = check(tmp.path(), &[]);
    assert_eq!(code, 1);
    assert_caught(&report, "body", "train/00000002");
}

#[test]
fn one_flipped_part_index_fails_the_image_check() {
    let tmp = copy();
    let root = tmp.path();
    let bytes = image_bytes(root, "train", 3, "iuv");
    let iuv = pdhuman_check::files::decode_iuv(&bytes, [128, 128]).unwrap();
    let part = |x: usize, y: usize| iuv[3 * (y * 128 + x)];
    // A body pixel inside a region of one part, so no edge can explain the change.
    let (x, y) = (2..126)
        .flat_map(|y| (2..126).map(move |x| (x, y)))
        .find(|&(x, y)| {
            part(x, y) > 0
                && (y - 2..=y + 2).all(|v| (x - 2..=x + 2).all(|u| part(u, v) == part(x, y)))
        })
        .expect("a body region of 5x5 pixels of one part");
    let mut parts: Vec<u8> = (0..128 * 128).map(|i| iuv[3 * i] as u8).collect();
    let uv: Vec<[f32; 2]> = (0..128 * 128)
        .map(|i| [iuv[3 * i + 1], iuv[3 * i + 2]].map(|c| f32::from(c) / 65535.0))
        .collect();
    parts[y * 128 + x] = parts[y * 128 + x] % 24 + 1;
    replace_image(
        root,
        "train",
        3,
        "iuv",
        &pdhuman_format::files::encode_iuv_png(&parts, &uv, 128, 128).unwrap(),
    );
    let (code, report) = check(root, &["--full"]);
    assert_eq!(code, 1);
    assert_caught(&report, "images", "train/00000003");
    assert_eq!(
        result(&report, "images")["worst"]["pixel"],
        serde_json::json!([x, y])
    );
}

/// Sample `index`'s mask, decoded with the checker's own reader.
fn mask_values(root: &Path, split: &str, index: usize) -> Vec<u8> {
    pdhuman_check::files::decode_mask(&image_bytes(root, split, index, "mask"), [128, 128]).unwrap()
}

#[test]
fn a_body_pixel_missing_from_the_mask_fails_the_image_check() {
    let tmp = copy();
    let root = tmp.path();
    let iuv =
        pdhuman_check::files::decode_iuv(&image_bytes(root, "test", 2, "iuv"), [128, 128]).unwrap();
    let mut mask = mask_values(root, "test", 2);
    let pixel = (0..128 * 128)
        .find(|&i| iuv[3 * i] > 0)
        .expect("the sample shows a body");
    assert_eq!(mask[pixel], 255, "the generated mask covers the body");
    mask[pixel] = 0;
    replace_image(
        root,
        "test",
        2,
        "mask",
        &pdhuman_format::files::encode_mask_png(&mask, 128, 128).unwrap(),
    );
    let (code, report) = check(root, &[]);
    assert_eq!(code, 1);
    assert_caught(&report, "images", "test/00000002");
    let worst = &result(&report, "images")["worst"];
    assert_eq!(worst["what"], "mask on a body pixel", "{worst:#}");
    assert_eq!(
        worst["pixel"],
        serde_json::json!([pixel % 128, pixel / 128])
    );
}

#[test]
fn an_antialiased_mask_value_fails_the_image_check() {
    let tmp = copy();
    let root = tmp.path();
    let iuv = pdhuman_check::files::decode_iuv(&image_bytes(root, "train", 0, "iuv"), [128, 128])
        .unwrap();
    let pixel = (0..128 * 128).find(|&i| iuv[3 * i] == 0).unwrap();
    let mut mask = mask_values(root, "train", 0);
    mask[pixel] = 128;
    let mut png = std::io::Cursor::new(Vec::new());
    image::GrayImage::from_raw(128, 128, mask)
        .unwrap()
        .write_to(&mut png, image::ImageFormat::Png)
        .unwrap();
    replace_image(root, "train", 0, "mask", png.get_ref());
    let (code, report) = check(root, &[]);
    assert_eq!(code, 1);
    assert_caught(&report, "images", "train/00000000");
    let worst = &result(&report, "images")["worst"];
    assert_eq!(
        (&worst["what"], &worst["value"], &worst["pixel"]),
        (
            &Value::from("mask value 0 or 255"),
            &Value::from("128"),
            &serde_json::json!([pixel % 128, pixel / 128])
        )
    );
}

#[test]
fn a_changed_mask_file_fails_the_schema_check_by_its_sha256() {
    let tmp = copy();
    let root = tmp.path();
    let path = records(root, "train")[1]["files"]["mask"]["path"]
        .as_str()
        .unwrap()
        .to_string();
    // Another mask of the right size and format, but not the one the record hashed.
    let other = image_bytes(root, "train", 2, "mask");
    assert_ne!(other, image_bytes(root, "train", 1, "mask"));
    std::fs::write(root.join(path), other).unwrap();
    let (code, report) = check(root, &[]);
    assert_eq!(code, 1);
    assert_caught(&report, "schema", "train/00000001");
    assert_eq!(
        result(&report, "schema")["worst"]["what"],
        "files.mask.sha256"
    );
}

#[test]
fn a_mask_of_the_wrong_size_or_kind_fails_the_schema_check() {
    for (index, bytes) in [
        (
            1,
            pdhuman_format::files::encode_mask_png(&[0; 64 * 128], 64, 128).unwrap(),
        ),
        (
            3,
            pdhuman_format::files::encode_rgb_png(&[0; 3 * 128 * 128], 128, 128).unwrap(),
        ),
    ] {
        let tmp = copy();
        let root = tmp.path();
        replace_image(root, "test", index, "mask", &bytes);
        let (code, report) = check(root, &[]);
        assert_eq!(code, 1);
        let sample = format!("test/{index:08}");
        assert_caught(&report, "schema", &sample);
        assert_eq!(
            result(&report, "schema")["worst"]["what"],
            "files.mask format"
        );
    }
}

#[test]
fn a_deleted_file_fails_the_schema_check() {
    let tmp = copy();
    let root = tmp.path();
    let rgb = records(root, "test")[1]["files"]["rgb"]["path"]
        .as_str()
        .unwrap()
        .to_string();
    std::fs::remove_file(root.join(rgb)).unwrap();
    let (code, report) = check(root, &[]);
    assert_eq!(code, 1);
    assert_caught(&report, "schema", "test/00000001");
}

#[test]
fn an_edited_tau_fails_the_tau_check() {
    let tmp = copy();
    edit_record(tmp.path(), "test", 2, |r| {
        let tau = r["tau"].as_f64().unwrap();
        r["tau"] = Value::from(tau * 1.001);
    });
    let (code, report) = check(tmp.path(), &[]);
    assert_eq!(code, 1);
    assert_caught(&report, "tau", "test/00000002");
}

#[test]
fn a_sample_dropped_from_a_protocol_fails_the_protocol_check() {
    let tmp = copy();
    let root = tmp.path();
    let protocols = root.join("protocols");
    let (file, text) = (1..=5)
        .map(|k| protocols.join(format!("test_p{k}.txt")))
        .map(|p| (p.clone(), std::fs::read_to_string(&p).unwrap()))
        .find(|(_, text)| !text.is_empty())
        .expect("ci-tiny's test split has a sample with tau >= 1.4");
    let mut lines: Vec<&str> = text.lines().collect();
    let dropped = lines.remove(0).to_string();
    std::fs::write(
        &file,
        lines.iter().map(|l| format!("{l}\n")).collect::<String>(),
    )
    .unwrap();
    let (code, report) = check(root, &[]);
    assert_eq!(code, 1);
    assert_caught(&report, "protocols", &format!("test/{dropped}"));
}

#[test]
fn a_changed_smpl_parameter_in_humandata_fails_the_humandata_check() {
    use pdhuman_pyio::{Compression, NpyArray, NpzReader, NpzWriter};
    let tmp = copy();
    let path = tmp.path().join("humandata").join("pdhuman_train.npz");
    let mut reader = NpzReader::open(&path).unwrap();
    let names = reader.names().to_vec();
    let out_path = path.with_extension("new.npz");
    let mut writer = NpzWriter::create(&out_path, Compression::Deflated).unwrap();
    for name in names {
        if ["smpl", "meta", "misc"].contains(&name.as_str()) {
            let dict = reader.get_pickled(&name).unwrap();
            let mut entries: Vec<(String, NpyArray)> = dict
                .as_dict()
                .unwrap()
                .iter()
                .map(|(k, v)| (k.as_str().unwrap().to_string(), v.to_array().unwrap()))
                .collect();
            for (key, array) in &mut entries {
                if name == "smpl" && key == "betas" {
                    let mut values = array.to_f32().unwrap();
                    let per_row = values.len() / array.shape()[0];
                    values[per_row] += 0.5; // row 1, beta 0
                    *array = NpyArray::from_f32(array.shape(), values).unwrap();
                }
            }
            let refs: Vec<(&str, &NpyArray)> =
                entries.iter().map(|(k, a)| (k.as_str(), a)).collect();
            writer.add_pickled_dict(&name, &refs).unwrap();
        } else {
            writer.add(&name, &reader.get(&name).unwrap()).unwrap();
        }
    }
    writer.finish().unwrap();
    std::fs::rename(&out_path, &path).unwrap();
    let (code, report) = check(tmp.path(), &[]);
    assert_eq!(code, 1);
    assert_caught(&report, "humandata", "train/00000001");
}

#[test]
fn a_pelvis_depth_recorded_as_t_z_fails_the_body_check() {
    let tmp = copy();
    // The pelvis depth, not SMPL's transl z: on SMPL about 3 cm more.
    edit_record(tmp.path(), "train", 1, |r| {
        let t_z = r["T_z"].as_f64().unwrap();
        r["T_z"] = Value::from(t_z + 0.03);
    });
    let (code, report) = check(tmp.path(), &[]);
    assert_eq!(code, 1);
    assert_caught(&report, "body", "train/00000001");
}

#[test]
fn a_moved_landmark_and_a_dropped_extra_joint_fail_the_body_check() {
    let tmp = copy();
    edit_record(tmp.path(), "train", 1, |r| {
        let x = r["keypoints"]["smpl_54"][24]["cam"][0].as_f64().unwrap();
        r["keypoints"]["smpl_54"][24]["cam"][0] = Value::from(x + 0.01); // the nose, 1 cm aside
    });
    edit_record(tmp.path(), "test", 2, |r| {
        r["keypoints"]["smpl_54"][48] = Value::Null; // headtop
    });
    let (code, report) = check(tmp.path(), &[]);
    assert_eq!(code, 1);
    assert_eq!(result(&report, "body")["failed"], 2, "{report:#}");
}

/// The provenance check's result in a report.
fn provenance(report: &Value) -> &Value {
    result(report, "provenance")
}

#[test]
fn a_landmark_flag_that_the_body_does_not_match_fails_the_provenance_check() {
    let tmp = copy();
    let path = tmp.path().join("dataset.json");
    let mut manifest: Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    assert_eq!(
        manifest["body"]["landmarks"], true,
        "the open body has SMPL's landmarks"
    );
    manifest["body"]["landmarks"] = Value::from(false);
    std::fs::write(&path, serde_json::to_string_pretty(&manifest).unwrap()).unwrap();
    let (code, report) = check(tmp.path(), &[]);
    assert_eq!(code, 1);
    let c = provenance(&report);
    assert_eq!(c["failed"], 1, "{c:#}");
    assert_eq!(
        c["worst"]["what"],
        "body model provides landmarks vs dataset.json body.landmarks"
    );
    assert_eq!(
        (&c["worst"]["value"], &c["worst"]["expected"]),
        (&Value::from("true"), &Value::from("false"))
    );
}

#[test]
fn a_changed_motion_file_fails_the_provenance_check_when_the_recipe_is_given() {
    let tmp = temp_dir();
    let motions = tmp.path().join("motions");
    std::fs::create_dir(&motions).unwrap();
    let motion = motions.join("walk.npz");
    python(&format!(
        "import numpy as np\np = np.zeros((3, 72))\nnp.savez({:?}, poses=p, mocap_framerate=np.array(30.0))",
        path_str(&motion)
    ));
    let text = "name = \"walk\"\n[image]\nwidth = 64\nheight = 64\n\
                [appearance]\nenvironments = \"procedural\"\n\
                [pose]\n[[pose.sources]]\nkind = \"amass\"\nfiles = [\"motions/walk.npz\"]\nstride = 1\n";
    let recipe_file = tmp.path().join("walk.toml");
    std::fs::write(&recipe_file, text).unwrap();
    let data = tmp.path().join("ds");
    run_ok(&[
        "generate",
        "--recipe",
        &path_str(&recipe_file),
        "--out",
        &path_str(&data),
        "--records-only",
        "--count",
        "2",
        "--quiet",
    ]);
    // dataset.json records the motion file by the path the recipe wrote, with its sha256.
    let manifest: Value =
        serde_json::from_str(&std::fs::read_to_string(data.join("dataset.json")).unwrap()).unwrap();
    let recorded: Vec<&Value> = manifest["assets"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|a| a["kind"] == "motion_file")
        .collect();
    let sha = python(&format!(
        "import hashlib\nprint(hashlib.sha256(open({:?}, 'rb').read()).hexdigest())",
        path_str(&motion)
    ));
    assert_eq!(recorded.len(), 1, "{manifest:#}");
    assert_eq!(recorded[0]["id"], "motions/walk.npz");
    assert_eq!(recorded[0]["sha256"], sha.trim());

    // Without the recipe the relative path cannot be found: not compared, and the report says so.
    let (code, report) = check(&data, &[]);
    assert_eq!(code, 0, "{report:#}");
    let c = provenance(&report);
    assert_eq!(c["stats"][0]["name"], "input files not found");
    assert_eq!(c["stats"][0]["value"], 1);
    assert!(
        c["notes"][0].as_str().unwrap().contains("motions/walk.npz"),
        "{c:#}"
    );
    let recipe_arg = path_str(&recipe_file);
    let (code, report) = check(&data, &["--recipe", &recipe_arg]);
    assert_eq!(code, 0, "{report:#}");
    assert_eq!(
        provenance(&report)["passed"],
        2,
        "the body and the motion file"
    );

    // One changed byte: the provenance check fails and names the file.
    let mut bytes = std::fs::read(&motion).unwrap();
    let last = bytes.len() - 1;
    bytes[last] ^= 1;
    std::fs::write(&motion, &bytes).unwrap();
    let (code, report) = check(&data, &["--recipe", &recipe_arg]);
    assert_eq!(code, 1);
    let c = provenance(&report);
    assert_eq!(c["failed"], 1, "{c:#}");
    assert_eq!(c["worst"]["sample"], path_str(&motions.join("walk.npz")));
    assert_eq!(
        c["worst"]["what"],
        "motion_file motions/walk.npz sha256 vs dataset.json assets"
    );
}
