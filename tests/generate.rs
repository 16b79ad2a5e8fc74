//! `pdhuman generate` end to end: the contract's files, determinism, shards, resume, HumanData.

use std::path::Path;

use sha2::Digest;

use crate::util::*;

fn image_paths(root: &Path, split: &str) -> Vec<[String; 5]> {
    records(root, split)
        .iter()
        .map(|r| {
            ["rgb", "iuv", "depth", "distortion", "mask"]
                .map(|k| r["files"][k]["path"].as_str().unwrap().to_string())
        })
        .collect()
}

fn read_exr_channel(path: &Path) -> pdhuman_format::files::ExrChannel {
    pdhuman_format::files::decode_exr_channel(&std::fs::read(path).unwrap())
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[test]
fn tiny_dataset_has_the_contract_files_and_exact_labels() {
    let tmp = temp_dir();
    let root = tmp.path();
    generate_tiny(root, &[]);
    for split in ["train", "test"] {
        let recs = records(root, split);
        assert_eq!(recs.len(), 4, "{split} holds the recipe's 4 samples");
        for (i, (rec, [rgb, iuv, depth, distortion, mask])) in
            recs.iter().zip(image_paths(root, split)).enumerate()
        {
            assert_eq!(rec["index"], i as u64);
            assert_eq!(rec["id"], format!("{i:08}"));
            let rgb = image::open(root.join(&rgb)).unwrap();
            assert_eq!(
                (rgb.width(), rgb.height(), rgb.color()),
                (128, 128, image::ColorType::Rgb8)
            );
            let iuv = image::open(root.join(&iuv)).unwrap();
            assert_eq!(
                (iuv.width(), iuv.height(), iuv.color()),
                (128, 128, image::ColorType::Rgb16)
            );
            let z = read_exr_channel(&root.join(&depth));
            assert_eq!((z.name.as_str(), z.width, z.height), ("Z", 128, 128));
            let d = read_exr_channel(&root.join(&distortion));
            assert_eq!((d.name.as_str(), d.width, d.height), ("Y", 128, 128));

            // distortion = T_z / z on body pixels (correctly rounded), 0 elsewhere; tau is its max.
            let t_z = rec["T_z"].as_f64().unwrap();
            let iuv = iuv.into_rgb16();
            let mut max = 0f32;
            for (k, (&zk, &dk)) in z.values.iter().zip(&d.values).enumerate() {
                let part = iuv.as_raw()[3 * k];
                assert_eq!(part > 0, zk > 0.0, "mask and depth agree at pixel {k}");
                let expected = if zk > 0.0 {
                    (t_z / f64::from(zk)) as f32
                } else {
                    0.0
                };
                assert_eq!(dk, expected, "{split} {i} pixel {k}");
                max = max.max(dk);
            }
            assert_eq!(rec["tau"].as_f64().unwrap() as f32, max);

            // The person mask: 8-bit grey at the image size, 0 and 255 only, 255 on every body
            // pixel, and the file the record's sha256 names.
            assert_eq!(mask, format!("images/{split}/mask/{i:08}.png"));
            let mask_bytes = std::fs::read(root.join(&mask)).unwrap();
            assert_eq!(
                rec["files"]["mask"]["sha256"].as_str().unwrap(),
                hex::encode(sha2::Sha256::digest(&mask_bytes)),
                "{split} {i}: the record's mask sha256"
            );
            let mask = image::load_from_memory(&mask_bytes).unwrap();
            assert_eq!(
                (mask.width(), mask.height(), mask.color()),
                (128, 128, image::ColorType::L8)
            );
            let mask = mask.into_luma8().into_raw();
            assert!(
                mask.iter().all(|&m| m == 0 || m == 255),
                "{split} {i}: mask values 0 and 255 only"
            );
            let body = iuv.as_raw().chunks_exact(3).map(|px| px[0] > 0);
            for (k, (is_body, m)) in body.zip(&mask).enumerate() {
                assert!(
                    !is_body || *m == 255,
                    "{split} {i}: body pixel {k} is a mask pixel"
                );
            }
            assert!(mask.contains(&255), "{split} {i}: the person is seen");

            let tau = rec["tau"].as_f64().unwrap();
            let (lo, hi) = if split == "test" {
                (1.4, 5.0)
            } else {
                (1.0, 5.0)
            };
            assert!(
                (lo..hi).contains(&tau),
                "{split} tau {tau} passes the recipe filter"
            );
        }
    }
    // Protocol files hold exactly the test samples with tau >= each threshold; p1 is the whole
    // test split, as in PDHuman.
    let recs = records(root, "test");
    for (k, threshold) in [1.4, 1.8, 2.2, 2.6, 3.0].iter().enumerate() {
        let listed =
            std::fs::read_to_string(root.join(format!("protocols/test_p{}.txt", k + 1))).unwrap();
        let expected: String = recs
            .iter()
            .filter(|r| r["tau"].as_f64().unwrap() >= *threshold)
            .map(|r| format!("{}\n", r["id"].as_str().unwrap()))
            .collect();
        assert_eq!(listed, expected, "protocol {}", k + 1);
        if k == 0 {
            assert_eq!(listed.lines().count(), recs.len());
        }
    }
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(root.join("dataset.json")).unwrap()).unwrap();
    assert_eq!(manifest["complete"], true);
    assert_eq!(manifest["body"]["kind"], "open");
    assert_eq!(
        manifest["renderer"]["backend"]
            .as_str()
            .map(str::to_lowercase),
        Some("vulkan".to_string())
    );
}

#[test]
fn the_same_recipe_and_seed_give_byte_identical_datasets() {
    let (a, b) = (temp_dir(), temp_dir());
    generate_tiny(a.path(), &[]);
    generate_tiny(b.path(), &[]);
    let ha = tree_hashes(a.path());
    assert!(
        ha.len() > 40,
        "a full dataset was written ({} files)",
        ha.len()
    );
    assert_same_tree(b.path(), a.path());
    // A different seed gives different samples.
    let c = temp_dir();
    generate_tiny(c.path(), &["--seed", "1"]);
    assert_ne!(
        tree_hashes(c.path())["samples/train.jsonl"],
        ha["samples/train.jsonl"]
    );
}

#[test]
fn humandata_loads_in_numpy_with_the_contract_keys_and_consistent_keypoints() {
    let tmp = temp_dir();
    generate_tiny(tmp.path(), &[]);
    let root = path_str(tmp.path());
    let out = python(&format!(
        r#"
import numpy as np, json, os
root = {root:?}
for name in ["pdhuman_train.npz", "pdhuman_test.npz", "pdhuman_test_p1.npz"]:
    d = np.load(os.path.join(root, "humandata", name), allow_pickle=True)
    n = int(d["__data_len__"])
    assert d["image_path"].dtype.kind == "U" and d["image_path"].shape == (n,)
    assert d["image_size"].dtype == np.int32 and d["image_size"].shape == (n, 2)
    for key, shape in [("bbox_xywh", (n, 5)), ("K", (n, 3, 3)), ("focal_length", (n, 2)), ("distortion_max", (n,)),
                       ("keypoints2d", (n, 190, 3)), ("keypoints3d", (n, 190, 4))]:
        assert d[key].dtype == np.float32, (key, d[key].dtype)
        assert d[key].shape == shape, (key, d[key].shape)
    for key in ["keypoints2d_mask", "keypoints3d_mask"]:
        assert d[key].dtype == np.uint8 and d[key].shape == (190,) and d[key].sum() == 54
    smpl = d["smpl"].item()
    assert isinstance(smpl, dict)
    for key, shape in [("global_orient", (n, 3)), ("body_pose", (n, 23, 3)), ("betas", (n, 10)), ("transl", (n, 3))]:
        assert isinstance(smpl[key], np.ndarray) and smpl[key].dtype == np.float32 and smpl[key].shape == shape, key
    assert d["meta"].item()["gender"].shape == (n,)
    assert str(d["config"]) == "pdhuman" and bool(d["__key_strict__"]) is False and bool(d["__keypoints_compressed__"]) is False
    # Projecting keypoints3d with K gives keypoints2d at every provided joint.
    m = d["keypoints3d_mask"].astype(bool)
    p = d["keypoints3d"][:, m, :3].astype(np.float64)
    uv = np.einsum("nij,nkj->nki", d["K"].astype(np.float64), p)
    uv = uv[..., :2] / uv[..., 2:]
    assert np.abs(uv - d["keypoints2d"][:, m, :2]).max() < 1e-2, np.abs(uv - d["keypoints2d"][:, m, :2]).max()
    assert np.all(d["focal_length"][:, 0] == d["K"][:, 0, 0])
    for path in d["image_path"]:
        assert os.path.exists(os.path.join(root, path)), path
    print(name, n)
"#
    ));
    assert!(out.contains("pdhuman_train.npz 4"), "{out}");
}

#[test]
fn shards_merged_equal_the_single_run_and_mismatched_shards_are_refused() {
    let (whole, s0, s1, merged) = (temp_dir(), temp_dir(), temp_dir(), temp_dir());
    generate_tiny(whole.path(), &[]);
    generate_tiny(s0.path(), &["--shard", "0/2"]);
    generate_tiny(s1.path(), &["--shard", "1/2"]);
    let out = merged.path().join("m");
    run_ok(&[
        "merge",
        "--out",
        &path_str(&out),
        &path_str(s0.path()),
        &path_str(s1.path()),
    ]);
    assert_same_tree(&out, whole.path());

    // A shard made with another seed does not belong to the same dataset.
    let other = temp_dir();
    generate_tiny(other.path(), &["--shard", "1/2", "--seed", "9"]);
    let refused = run(&[
        "merge",
        "--out",
        &path_str(&merged.path().join("x")),
        &path_str(s0.path()),
        &path_str(other.path()),
    ]);
    assert_eq!(refused.status.code(), Some(2));
    // The error names the field and both values; the recipe's own copy of the seed is not
    // listed again.
    let message = stderr(&refused);
    assert!(
        message.contains("differ in seed") && message.contains("\n  seed: 0 vs 9"),
        "{message}"
    );
    assert!(!message.contains("recipe.seed"), "{message}");
    // Both halves of the same shard are not a whole either.
    let twice = run(&[
        "merge",
        "--out",
        &path_str(&merged.path().join("y")),
        &path_str(s0.path()),
        &path_str(s0.path()),
    ]);
    assert!(!twice.status.success());
}

#[test]
fn resume_regenerates_a_corrupt_image_and_ends_byte_identical() {
    let (reference, damaged) = (temp_dir(), temp_dir());
    generate_tiny(reference.path(), &[]);
    generate_tiny(damaged.path(), &[]);
    let [rgb, _, depth, _, _] = image_paths(damaged.path(), "test").remove(1);
    std::fs::write(damaged.path().join(&rgb), b"not a png").unwrap();
    std::fs::remove_file(damaged.path().join(&depth)).unwrap();
    let [.., mask] = image_paths(damaged.path(), "train").remove(2);
    let mut flipped = std::fs::read(damaged.path().join(&mask)).unwrap();
    *flipped.last_mut().unwrap() ^= 1;
    std::fs::write(damaged.path().join(&mask), flipped).unwrap();
    generate_tiny(damaged.path(), &["--resume"]);
    assert_same_tree(damaged.path(), reference.path());
}

#[test]
fn a_run_killed_mid_way_resumes_to_the_same_bytes() {
    use std::time::{Duration, Instant};
    let (reference, killed) = (temp_dir(), temp_dir());
    let recipe = recipe("ci-tiny.toml");
    let args = |dir: &Path| {
        vec![
            "generate".to_string(),
            "--recipe".into(),
            recipe.clone(),
            "--out".into(),
            path_str(dir),
            "--quiet".into(),
            "--count".into(),
            "48".into(),
        ]
    };
    run_ok(
        &args(reference.path())
            .iter()
            .map(String::as_str)
            .collect::<Vec<_>>(),
    );
    let mut child = pdhuman().args(args(killed.path())).spawn().unwrap();
    // Kill as soon as the first batch of records is durable, well before the run ends.
    let journal = killed.path().join("samples/train.jsonl");
    let deadline = Instant::now() + Duration::from_secs(120);
    while std::fs::metadata(&journal).map_or(true, |m| m.len() == 0) && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let manifest = std::fs::read_to_string(killed.path().join("dataset.json")).unwrap();
    assert!(
        manifest.contains("\"complete\": false"),
        "the run was interrupted before it finished"
    );
    let mut resume = args(killed.path());
    resume.push("--resume".into());
    run_ok(&resume.iter().map(String::as_str).collect::<Vec<_>>());
    assert_same_tree(killed.path(), reference.path());
}

#[test]
fn records_only_mode_writes_records_without_images() {
    let tmp = temp_dir();
    generate_tiny(tmp.path(), &["--records-only"]);
    let recs = records(tmp.path(), "train");
    assert_eq!(recs.len(), 4);
    assert!(
        recs.iter()
            .all(|r| r["files"].is_null() && r["tau"].is_null())
    );
    assert!(!tmp.path().join("images").exists());
    let manifest = std::fs::read_to_string(tmp.path().join("dataset.json")).unwrap();
    assert!(manifest.contains("\"mode\": \"records-only\""));
}

#[test]
fn a_non_empty_directory_that_is_not_this_dataset_is_refused() {
    let tmp = temp_dir();
    std::fs::write(tmp.path().join("notes.txt"), b"mine").unwrap();
    let recipe = recipe("ci-tiny.toml");
    let out = run(&[
        "generate",
        "--recipe",
        &recipe,
        "--out",
        &path_str(tmp.path()),
        "--quiet",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("not empty"), "{}", stderr(&out));
    assert_eq!(
        std::fs::read(tmp.path().join("notes.txt")).unwrap(),
        b"mine"
    );
    // Finished dataset + same command without --resume: refused, nothing touched.
    let done = temp_dir();
    generate_tiny(done.path(), &[]);
    let before = tree_hashes(done.path());
    let again = run(&[
        "generate",
        "--recipe",
        &recipe,
        "--out",
        &path_str(done.path()),
        "--quiet",
    ]);
    assert!(
        !again.status.success() && stderr(&again).contains("--resume"),
        "{}",
        stderr(&again)
    );
    assert_eq!(tree_hashes(done.path()), before);
}

#[test]
fn a_second_generate_on_the_same_directory_is_refused_while_the_first_runs() {
    use std::time::{Duration, Instant};
    let tmp = temp_dir();
    let recipe = recipe("ci-tiny.toml");
    let dir = path_str(tmp.path());
    let mut first = pdhuman()
        .args([
            "generate", "--recipe", &recipe, "--out", &dir, "--quiet", "--count", "64",
        ])
        .spawn()
        .unwrap();
    let lock = tmp.path().join(".pdhuman.lock");
    let deadline = Instant::now() + Duration::from_secs(120);
    while !lock.exists() && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(5));
    }
    let second = run(&[
        "generate", "--recipe", &recipe, "--out", &dir, "--quiet", "--count", "64", "--resume",
    ]);
    let first_status = first.wait().unwrap();
    assert!(first_status.success());
    assert!(
        !second.status.success(),
        "the second run must not write while the first holds the lock"
    );
    assert!(
        stderr(&second).contains("another pdhuman generate"),
        "{}",
        stderr(&second)
    );
    assert!(!lock.exists(), "a finished run removes its lock file");
}

#[test]
fn visible_joints_project_onto_the_body_mask() {
    let tmp = temp_dir();
    generate_tiny(tmp.path(), &[]);
    let mut visible = 0;
    for split in ["train", "test"] {
        for (rec, [_, iuv, ..]) in records(tmp.path(), split)
            .iter()
            .zip(image_paths(tmp.path(), split))
        {
            let iuv = image::open(tmp.path().join(iuv)).unwrap().into_rgb16();
            for (j, uv) in rec["joints2d"].as_array().unwrap().iter().enumerate() {
                if !rec["joints_visible"][j].as_bool().unwrap() {
                    continue;
                }
                visible += 1;
                let (u, v) = (uv[0].as_f64().unwrap(), uv[1].as_f64().unwrap());
                // Some pixel centre within 2 px of the projection shows the body.
                let near_mask = (0..iuv.height()).any(|y| {
                    (0..iuv.width()).any(|x| {
                        let d = ((f64::from(x) + 0.5 - u).powi(2)
                            + (f64::from(y) + 0.5 - v).powi(2))
                        .sqrt();
                        d <= 2.0 + std::f64::consts::FRAC_1_SQRT_2 && iuv.get_pixel(x, y)[0] > 0
                    })
                });
                assert!(
                    near_mask,
                    "{split} {} joint {j} at ({u:.1}, {v:.1}) is visible but off the mask",
                    rec["id"]
                );
            }
        }
    }
    assert!(
        visible > 50,
        "the tiny dataset has visible joints to check ({visible})"
    );
}

#[test]
fn a_corrupt_environment_map_fails_before_any_sample_is_written() {
    let tmp = temp_dir();
    let maps = tmp.path().join("maps");
    std::fs::create_dir(&maps).unwrap();
    std::fs::write(maps.join("studio.exr"), b"this is not an EXR file").unwrap();
    let recipe_text = std::fs::read_to_string(recipe("ci-tiny.toml"))
        .unwrap()
        .replace("environments = \"default\"", "environments = \"maps\"");
    let recipe_path = tmp.path().join("envs.toml");
    std::fs::write(&recipe_path, recipe_text).unwrap();
    let out = tmp.path().join("out");
    let result = run(&[
        "generate",
        "--recipe",
        &path_str(&recipe_path),
        "--out",
        &path_str(&out),
        "--quiet",
    ]);
    assert_eq!(result.status.code(), Some(2));
    let err = stderr(&result);
    assert!(
        err.contains("studio.exr") && !err.contains("panicked"),
        "{err}"
    );
    assert!(!out.join("samples").exists(), "no sample was written");
}

#[test]
fn splits_built_one_after_another_equal_one_run_of_both() {
    let whole = temp_dir();
    generate_tiny(whole.path(), &[]);
    let stepwise = temp_dir();
    generate_tiny(stepwise.path(), &["--split", "test"]);
    let recipe = recipe("ci-tiny.toml");
    let dir = path_str(stepwise.path());
    // A split added with another seed or count would not be the same dataset: refused, naming
    // each difference with both values.
    let before = tree_hashes(stepwise.path());
    let mismatched = run(&[
        "generate", "--recipe", &recipe, "--out", &dir, "--split", "train", "--seed", "7",
        "--count", "3", "--quiet",
    ]);
    assert_eq!(mismatched.status.code(), Some(2));
    let message = stderr(&mismatched);
    for needle in [
        "made with a different recipe and seed",
        "\n  recipe.splits.train.count: 4 vs 3",
        "\n  seed: 0 vs 7",
    ] {
        assert!(message.contains(needle), "{needle:?} in:\n{message}");
    }
    assert_eq!(tree_hashes(stepwise.path()), before);
    // The second split is new work: no --resume needed.
    generate_tiny(stepwise.path(), &["--split", "train"]);
    assert_same_tree(stepwise.path(), whole.path());

    // A split the directory already holds is only continued with --resume ...
    let before = tree_hashes(stepwise.path());
    let again = run(&[
        "generate", "--recipe", &recipe, "--out", &dir, "--split", "test", "--quiet",
    ]);
    assert_eq!(again.status.code(), Some(2));
    assert!(
        stderr(&again).contains("the test split") && stderr(&again).contains("--resume"),
        "{}",
        stderr(&again)
    );
    assert_eq!(tree_hashes(stepwise.path()), before);
    // ... and a real mismatch (another seed) is still refused.
    let other = run(&[
        "generate", "--recipe", &recipe, "--out", &dir, "--split", "train", "--seed", "5",
        "--resume", "--quiet",
    ]);
    assert_eq!(other.status.code(), Some(2));
    assert!(
        stderr(&other).contains("made with a different seed")
            && stderr(&other).contains("\n  seed: 0 vs 5"),
        "{}",
        stderr(&other)
    );
    assert_eq!(tree_hashes(stepwise.path()), before);
}

#[test]
fn rust_log_shows_wgpu_and_naga_messages_and_quiet_stays_quiet() {
    let recipe = recipe("ci-tiny.toml");
    let logged = temp_dir();
    let out = pdhuman()
        .env("RUST_LOG", "debug")
        .args([
            "generate",
            "--recipe",
            &recipe,
            "--out",
            &path_str(logged.path()),
        ])
        .args(["--split", "train", "--count", "1"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let log = stderr(&out);
    assert!(
        log.contains("[DEBUG naga"),
        "naga's shader compiler logs:\n{}",
        &log[..log.len().min(2000)]
    );
    assert!(
        log.contains("[DEBUG wgpu"),
        "wgpu logs:\n{}",
        &log[..log.len().min(2000)]
    );

    let quiet = temp_dir();
    let out = pdhuman()
        .env("RUST_LOG", "debug")
        .args([
            "generate",
            "--recipe",
            &recipe,
            "--out",
            &path_str(quiet.path()),
        ])
        .args(["--split", "train", "--count", "1", "--quiet"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    assert_eq!(stderr(&out), "", "--quiet prints nothing, logs included");
}
