//! Bad input at the command line: each a clear error naming the file and the field, a non-zero
//! exit code, and never a panic.

use pdhuman_testkit::{stick_figure, write_smpl_npz};

use crate::util::*;

/// Asserts a failed run with a clean error message that mentions every `needle`.
fn assert_clear_error(args: &[&str], needles: &[&str]) {
    let out = run(args);
    let err = stderr(&out);
    assert_eq!(
        out.status.code(),
        Some(2),
        "pdhuman {args:?} should fail with exit code 2:\n{err}"
    );
    assert!(
        !err.contains("panicked"),
        "pdhuman {args:?} panicked:\n{err}"
    );
    for needle in needles {
        assert!(
            err.contains(needle),
            "pdhuman {args:?}: expected {needle:?} in:\n{err}"
        );
    }
}

#[test]
fn bad_recipes_name_the_file_and_the_field() {
    let tmp = temp_dir();
    let cases = [
        (
            "unknown.toml",
            "name = \"x\"\n[camera]\nfov = [10, 140]\n",
            vec!["unknown.toml", "fov", "fov_deg"],
        ),
        (
            "fov.toml",
            "name = \"x\"\n[camera]\nfov_deg = [10, 190]\n",
            vec!["fov.toml", "camera.fov_deg"],
        ),
        (
            "minmax.toml",
            "name = \"x\"\n[camera]\ndistance_m = [5, 1]\n",
            vec!["minmax.toml", "camera.distance_m"],
        ),
        (
            "count.toml",
            "name = \"x\"\n[splits.train]\ncount = 0\n",
            vec!["count.toml", "splits.train.count"],
        ),
        ("syntax.toml", "name = \"x\n", vec!["syntax.toml"]),
        (
            "missing.toml",
            "name = \"x\"\n[body]\nmodel = \"no/such/model.npz\"\n",
            vec!["missing.toml", "body.model"],
        ),
    ];
    for (file, text, needles) in cases {
        let path = tmp.path().join(file);
        std::fs::write(&path, text).unwrap();
        let out = tmp.path().join("out");
        assert_clear_error(
            &[
                "generate",
                "--recipe",
                &path_str(&path),
                "--out",
                &path_str(&out),
                "--quiet",
            ],
            &needles,
        );
        assert!(!out.exists(), "{file}: nothing is written for a bad recipe");
    }
}

#[test]
fn bad_body_files_name_the_file_and_the_key() {
    let tmp = temp_dir();
    let dir = path_str(tmp.path());
    let body = stick_figure(10, true);
    let good = write_smpl_npz(tmp.path(), "good.npz", &body, "");
    let raw = std::fs::read(&good).unwrap();
    std::fs::write(tmp.path().join("truncated.npz"), &raw[..raw.len() / 2]).unwrap();
    for (file, edit) in [
        ("shape.npz", r#"a["shapedirs"] = np.zeros((V + 1, 3, 10))"#),
        ("nan.npz", r#"a["v_template"][:] = np.nan"#),
        ("missing.npz", r#"del a["weights"]"#),
    ] {
        write_smpl_npz(tmp.path(), file, &body, edit);
    }
    for (file, needles) in [
        ("truncated.npz", vec!["truncated.npz"]),
        ("shape.npz", vec!["shape.npz", "shapedirs"]),
        ("nan.npz", vec!["nan.npz", "v_template"]),
        ("missing.npz", vec!["missing.npz", "weights"]),
    ] {
        assert_clear_error(&["body", "info", &format!("{dir}/{file}")], &needles);
        let out = tmp.path().join(format!("out-{file}"));
        let recipe = recipe("ci-tiny.toml");
        assert_clear_error(
            &[
                "generate",
                "--recipe",
                &recipe,
                "--out",
                &path_str(&out),
                "--body",
                &format!("{dir}/{file}"),
                "--quiet",
            ],
            &needles,
        );
    }
}

#[test]
fn body_info_describes_the_open_body() {
    let out = run_ok(&["body", "build-open"]);
    let path = String::from_utf8(out.stdout).unwrap().trim().to_string();
    let info = String::from_utf8(run_ok(&["body", "info", &path]).stdout).unwrap();
    for needle in [
        "vertices:   13718",
        "triangles:  27420",
        "betas:      10",
        "left_shoulder",
        "sha256:",
    ] {
        assert!(info.contains(needle), "{needle:?} in:\n{info}");
    }
}

#[test]
fn a_split_that_does_not_exist_is_refused_with_the_choices() {
    let tmp = temp_dir();
    let dir = path_str(tmp.path());
    let out = path_str(&tmp.path().join("out"));
    for args in [
        &["preview", &dir, "--out", &out, "--split", "val"][..],
        &[
            "export",
            "webdataset",
            &dir,
            "--out",
            &out,
            "--split",
            "val",
        ],
        &["export", "coco", &dir, "--out", &out, "--split", "val"],
        &[
            "export", "gltf", &dir, "00000001", "--out", &out, "--split", "val",
        ],
    ] {
        assert_clear_error(
            args,
            &["'val'", "--split", "[possible values: train, test]"],
        );
    }
    // A near miss gets a suggestion.
    assert_clear_error(
        &["preview", &dir, "--out", &out, "--split", "tset"],
        &["'tset'", "'test'"],
    );
    // The split a gltf sample names must agree with --split (checked before the dataset is read).
    assert_clear_error(
        &[
            "export",
            "gltf",
            &dir,
            "test/00000001",
            "--out",
            &out,
            "--split",
            "train",
        ],
        &["test/00000001", "--split says train"],
    );
    assert_clear_error(
        &["export", "gltf", &dir, "val/00000001", "--out", &out],
        &["val/00000001", "\"val\""],
    );
}

#[test]
fn help_teaches_each_command() {
    for cmd in [
        &["generate"][..],
        &["bench"],
        &["merge"],
        &["stats"],
        &["check"],
        &["dollyzoom"],
        &["body"],
        &["body", "build-open"],
        &["body", "info"],
        &["preview"],
        &["export"],
        &["export", "webdataset"],
        &["export", "coco"],
        &["export", "gltf"],
        &["assets"],
        &["assets", "fetch"],
        &["assets", "list"],
    ] {
        let args: Vec<&str> = cmd.iter().copied().chain(["--help"]).collect();
        let help = String::from_utf8(run_ok(&args).stdout).unwrap();
        let example = format!("pdhuman {}", cmd.join(" "));
        assert!(
            help.contains("Example") && help.contains(&example),
            "{args:?} shows an example that runs `{example}`:\n{help}"
        );
    }
    let help = String::from_utf8(run_ok(&["generate", "--help"]).stdout).unwrap();
    for needle in [
        "--recipe",
        "--shard",
        "--resume",
        "--records-only",
        "SLURM_ARRAY_TASK_ID",
    ] {
        assert!(help.contains(needle), "{needle} in generate --help");
    }
}

/// `pdhuman assets fetch` where apt cannot get the package (a stub apt-get first on PATH that
/// fails as apt does, exit code 100): a clear error saying what to do, and nothing installed.
#[test]
fn assets_fetch_without_the_package_says_what_to_do() {
    use std::os::unix::fs::PermissionsExt;
    let tmp = tempfile::tempdir().unwrap();
    let bin = tmp.path().join("bin");
    std::fs::create_dir(&bin).unwrap();
    let apt = bin.join("apt-get");
    std::fs::write(
        &apt,
        "#!/bin/sh\necho 'E: Unable to locate package blender-data' >&2\nexit 100\n",
    )
    .unwrap();
    std::fs::set_permissions(&apt, std::fs::Permissions::from_mode(0o755)).unwrap();
    let cache = tmp.path().join("cache");
    let out = pdhuman()
        .args(["assets", "fetch", "--cache-dir", &path_str(&cache)])
        .env("PATH", &bin)
        .output()
        .unwrap();
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    for needle in [
        "apt-get download blender-data",
        "exit status: 100",
        "Unable to locate package",
        "3.4.1+dfsg-2",
        "sudo apt-get update",
    ] {
        assert!(err.contains(needle), "{needle:?} not in {err}");
    }
    assert!(!err.contains("panicked"), "{err}");
    assert!(!cache.join("environments/polyhaven-blender-data").exists());

    let list =
        String::from_utf8(run_ok(&["assets", "list", "--cache-dir", &path_str(&cache)]).stdout)
            .unwrap();
    assert!(
        list.contains("not installed")
            && list.contains(
                "70940108df90c0721799d29f758ca79e67e509d9a2636487e639db7779561524  city.exr"
            ),
        "{list}"
    );
}
