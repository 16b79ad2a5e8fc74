//! Bad input at the command line: each a clear error naming the file and the field, a non-zero
//! exit code, and never a panic.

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
    python(&format!(
        r#"
import numpy as np, os, zipfile
d = {dir:?}
V = 8
good = dict(v_template=np.zeros((V, 3)), shapedirs=np.zeros((V, 3, 10)), posedirs=np.zeros((V, 3, 207)),
            J_regressor=np.full((24, V), 1.0 / V), weights=np.tile(np.eye(24)[:1], (V, 1)),
            kintree_table=np.array([[-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19, 20, 21],
                                    list(range(24))]), f=np.array([[0, 1, 2]]))
np.savez(os.path.join(d, "good.npz"), **good)
raw = open(os.path.join(d, "good.npz"), "rb").read()
open(os.path.join(d, "truncated.npz"), "wb").write(raw[: len(raw) // 2])
bad = dict(good); bad["shapedirs"] = np.zeros((V + 1, 3, 10)); np.savez(os.path.join(d, "shape.npz"), **bad)
bad = dict(good); bad["v_template"] = np.full((V, 3), np.nan); np.savez(os.path.join(d, "nan.npz"), **bad)
bad = dict(good); del bad["weights"]; np.savez(os.path.join(d, "missing.npz"), **bad)
"#
    ));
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
fn help_teaches_each_command() {
    for cmd in ["generate", "merge", "stats", "check", "dollyzoom", "body"] {
        let out = run_ok(&[cmd, "--help"]);
        assert!(!out.stdout.is_empty(), "{cmd} --help prints help");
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
