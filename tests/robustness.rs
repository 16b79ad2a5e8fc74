//! Robustness: every malformed input in `tests/corpus/` ends in a clear error that names the file
//! and what is wrong, never a panic; and faults during a run (read-only output, a full disk,
//! SIGKILL at many points, a body file changed between runs) lose nothing: `--resume` ends
//! byte-identical to an uninterrupted run. Two `generate` runs on one directory are refused by the
//! lock file: see `a_second_generate_on_the_same_directory_is_refused_while_the_first_runs` in
//! tests/generate.rs.
//!
//! The corpus files are made by `tests/corpus/make_corpus.py` (one defect each; the script says how).

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use crate::util::*;

fn corpus(relative: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/corpus")
        .join(relative)
}

/// Runs `pdhuman ARGS` with backtraces on, so any panic would show one.
fn run_with_backtrace(args: &[&str]) -> Output {
    pdhuman()
        .args(args)
        .env("RUST_BACKTRACE", "1")
        .output()
        .expect("the pdhuman binary runs")
}

/// Asserts the run failed cleanly: non-zero exit, no panic or backtrace, every needle in stderr.
fn assert_refused(out: &Output, what: &str, needles: &[&str]) {
    let err = stderr(out);
    assert!(
        !out.status.success(),
        "{what}: expected a failure, got success:\n{err}"
    );
    assert!(
        out.status.code().is_some(),
        "{what}: killed by a signal ({}):\n{err}",
        out.status
    );
    assert!(
        !err.contains("panicked at") && !err.contains("stack backtrace"),
        "{what}: panicked:\n{err}"
    );
    assert!(
        err.starts_with("error: "),
        "{what}: expected an `error: ` line first:\n{err}"
    );
    for needle in needles {
        assert!(
            err.contains(needle),
            "{what}: expected {needle:?} in:\n{err}"
        );
    }
}

#[test]
fn malformed_body_files_are_refused_with_the_file_and_the_problem() {
    let cases: &[(&str, &[&str])] = &[
        ("truncated.npz", &["zip"]),
        ("not_a_zip.npz", &["zip"]),
        ("empty.npz", &["zip"]),
        ("shape_mismatch.npz", &["shapedirs", "(V, 3, B)"]),
        ("nan_template.npz", &["v_template", "NaN"]),
        ("inf_weights.npz", &["weights", "inf"]),
        ("missing_weights.npz", &["weights"]),
        ("face_out_of_range.npz", &["`f`", "13"]),
        ("bad_parents.npz", &["kintree_table"]),
        ("weights_do_not_sum.npz", &["weights", "sum"]),
        ("string_template.npz", &["v_template"]),
        ("complex_template.npz", &["v_template", "c8"]),
        (
            "huge_header.npz",
            &["v_template", "8000000000000 bytes", "found 8"],
        ),
        ("bad_npy_magic.npz", &["v_template", "magic"]),
        ("bad_npy_header.npz", &["v_template", "Maybe"]),
        ("garbage.pkl", &["pickle"]),
        ("truncated.pkl", &["pickle"]),
        ("list_not_dict.pkl", &["dict"]),
        ("missing_faces.pkl", &["`f`"]),
        ("deep_nesting.pkl", &["nest"]),
    ];
    for (file, needles) in cases {
        let path = corpus(&format!("body/{file}"));
        let out = run_with_backtrace(&["body", "info", &path_str(&path)]);
        let mut all = vec![*file];
        all.extend_from_slice(needles);
        assert_refused(&out, &format!("body info {file}"), &all);
    }
    // The same errors reach `generate --body`, before anything is written.
    let tmp = temp_dir();
    let recipe = recipe("ci-tiny.toml");
    for file in ["huge_header.npz", "deep_nesting.pkl"] {
        let dest = tmp.path().join("out");
        let body = path_str(&corpus(&format!("body/{file}")));
        let out = run_with_backtrace(&[
            "generate",
            "--recipe",
            &recipe,
            "--out",
            &path_str(&dest),
            "--body",
            &body,
            "--quiet",
        ]);
        assert_refused(&out, &format!("generate --body {file}"), &[file]);
        assert!(!dest.exists(), "{file}: nothing is written for a bad body");
    }
}

#[test]
fn malformed_recipes_are_refused_with_the_file_and_the_field() {
    let cases: &[(&str, &[&str])] = &[
        ("syntax_error.toml", &["TOML"]),
        ("unknown_key.toml", &["fov", "fov_deg"]),
        ("nan_fov.toml", &["camera.fov_deg", "NaN"]),
        ("wrong_type.toml", &["seed", "\"zero\""]),
        ("negative_count.toml", &["splits.train.count", "-4"]),
        ("huge_image.toml", &["image.width", "1000000"]),
        ("not_utf8.toml", &["UTF-8"]),
        ("bad_pose_source.toml", &["pose", "kinect"]),
    ];
    let tmp = temp_dir();
    for (file, needles) in cases {
        let dest = tmp.path().join("out");
        let path = corpus(&format!("recipe/{file}"));
        let out = run_with_backtrace(&[
            "generate",
            "--recipe",
            &path_str(&path),
            "--out",
            &path_str(&dest),
            "--quiet",
        ]);
        let mut all = vec![*file];
        all.extend_from_slice(needles);
        assert_refused(&out, &format!("recipe {file}"), &all);
        assert!(
            !dest.exists(),
            "{file}: nothing is written for a bad recipe"
        );
    }
}

/// Writes a one-sample-per-split recipe with `extra` appended, in `dir`.
fn recipe_with(dir: &Path, name: &str, extra: &str) -> PathBuf {
    let path = dir.join(name);
    let text = format!(
        "name = \"robustness\"\n[image]\nwidth = 64\nheight = 64\n[splits.train]\ncount = 1\n[splits.test]\ncount = 1\n{extra}"
    );
    std::fs::write(&path, text).unwrap();
    path
}

/// Runs `generate` on a recipe and asserts it is refused before the output directory exists.
fn assert_generate_refused(dir: &Path, recipe: &Path, what: &str, needles: &[&str]) {
    let dest = dir.join("out");
    let out = run_with_backtrace(&[
        "generate",
        "--recipe",
        &path_str(recipe),
        "--out",
        &path_str(&dest),
        "--quiet",
    ]);
    assert_refused(&out, what, needles);
    assert!(!dest.exists(), "{what}: nothing is written for a bad input");
}

#[test]
fn malformed_motion_files_are_refused_with_the_file_the_key_or_line() {
    let bvh: &[(&str, &[&str])] = &[
        ("truncated.bvh", &["5 frame rows", "2 rows"]),
        ("nan_value.bvh", &[":19:", "frame 0", "\"nan\""]),
        ("short_row.bvh", &[":19:", "9 values", "8 values"]),
        ("huge_frame_count.bvh", &["1000000000000 frame rows"]),
        ("no_hierarchy.bvh", &[":1:", "HIERARCHY", "MOTION"]),
        ("unknown_skeleton.bvh", &["skeleton"]),
        ("not_utf8.bvh", &["UTF-8"]),
        ("deep_nesting.bvh", &["nest"]),
    ];
    let amass: &[(&str, &[&str])] = &[
        ("bad_width.npz", &["poses", "(T, 72)", "[2, 70]"]),
        ("nan_pose.npz", &["poses", "NaN", "row 0, column 40"]),
        ("trans_mismatch.npz", &["trans", "(2, 3)", "[3, 3]"]),
        ("missing_poses.npz", &["poses", "trans"]),
        ("string_poses.npz", &["poses"]),
        ("truncated.npz", &["zip"]),
        ("zero_framerate.npz", &["mocap_framerate", "positive"]),
    ];
    let tmp = temp_dir();
    for (kind, cases) in [("bvh", bvh), ("amass", amass)] {
        for (file, needles) in cases {
            let motion = path_str(&corpus(&format!("{kind}/{file}")));
            let source =
                format!("[pose]\n[[pose.sources]]\nkind = \"{kind}\"\nfiles = [{motion:?}]\n");
            let recipe = recipe_with(tmp.path(), "motion.toml", &source);
            let mut all = vec![*file];
            all.extend_from_slice(needles);
            assert_generate_refused(tmp.path(), &recipe, &format!("{kind} {file}"), &all);
        }
    }
}

#[test]
fn malformed_environment_maps_are_refused_with_the_file_and_the_problem() {
    let cases: &[(&str, &[&str])] = &[
        ("truncated.exr", &["OpenEXR"]),
        ("not_2to1.hdr", &["2:1", "3x2"]),
        ("garbage.hdr", &["Radiance HDR"]),
        ("huge_claim.hdr", &["2000000x1000000", "at most 16384x8192"]),
        ("huge_claim.exr", &["65536x32768", "at most 16384x8192"]),
        (
            "unsupported.png",
            &["appearance.environments", "no .exr or .hdr"],
        ),
    ];
    let tmp = temp_dir();
    for (file, needles) in cases {
        let folder = tmp.path().join(format!("maps-{file}"));
        std::fs::create_dir(&folder).unwrap();
        std::fs::copy(corpus(&format!("environment/{file}")), folder.join(file)).unwrap();
        let recipe = recipe_with(
            tmp.path(),
            "maps.toml",
            &format!("[appearance]\nenvironments = {:?}\n", path_str(&folder)),
        );
        let mut all = vec![*file];
        all.extend_from_slice(needles);
        assert_generate_refused(tmp.path(), &recipe, &format!("environment {file}"), &all);
    }
}

/// Negative and infinite texels (lossy compressions leave them) are not refused: they read as 0
/// and `dataset.json` counts them per map.
#[test]
fn maps_with_unusable_texels_load_and_dataset_json_counts_them() {
    let tmp = temp_dir();
    let folder = tmp.path().join("maps");
    std::fs::create_dir(&folder).unwrap();
    for file in ["negative.exr", "infinite.exr"] {
        std::fs::copy(corpus(&format!("environment/{file}")), folder.join(file)).unwrap();
    }
    let recipe = recipe_with(
        tmp.path(),
        "maps.toml",
        &format!("[appearance]\nenvironments = {:?}\n", path_str(&folder)),
    );
    let out = tmp.path().join("out");
    let result = run(&[
        "generate",
        "--recipe",
        &path_str(&recipe),
        "--out",
        &path_str(&out),
        "--records-only",
        "--count",
        "2",
        "--quiet",
    ]);
    assert!(result.status.success(), "{}", stderr(&result));
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("dataset.json")).unwrap()).unwrap();
    let counts: Vec<(String, u64)> = manifest["assets"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|a| a["kind"] == "environment")
        .map(|a| {
            (
                a["id"].as_str().unwrap().to_owned(),
                a["clamped_texels"].as_u64().unwrap(),
            )
        })
        .collect();
    // Each corpus map is 4x2 texels, every one of them negative or infinite.
    assert_eq!(
        counts,
        [
            ("file/infinite.exr".to_owned(), 8),
            ("file/negative.exr".to_owned(), 8)
        ]
    );
}

#[test]
fn malformed_wheels_are_refused_with_the_file_and_the_member() {
    let cases: &[(&str, &[&str])] = &[
        ("not_a_zip.whl", &["zip"]),
        ("wrong_version.whl", &["METADATA", "0.6.2", "0.5.0"]),
        ("metadata_only.whl", &["anny/data/"]),
        ("truncated.whl", &["zip"]),
        ("huge_size.whl", &["METADATA"]),
    ];
    let tmp = temp_dir();
    for (file, needles) in cases {
        let dest = tmp.path().join("model.npz");
        let wheel = path_str(&corpus(&format!("wheel/{file}")));
        let cache = path_str(&tmp.path().join("cache"));
        let args = [
            "body",
            "build-open",
            "--wheel",
            &wheel,
            "--cache-dir",
            &cache,
            "--out",
            &path_str(&dest),
        ];
        let out = run_with_backtrace(&args);
        let mut all = vec![*file];
        all.extend_from_slice(needles);
        assert_refused(&out, &format!("wheel {file}"), &all);
        assert!(
            !dest.exists(),
            "{file}: no model is written from a bad wheel"
        );
    }
}

// ---- faults during a run ----

/// ci-tiny with the procedural environments, whatever the cache holds: the fault tests' file sizes
/// (the full-disk limit stops the run part-way) must not depend on which scenes are installed.
fn procedural_tiny_recipe() -> PathBuf {
    static RECIPE: OnceLock<tempfile::TempDir> = OnceLock::new();
    let dir = RECIPE.get_or_init(|| {
        let dir = temp_dir();
        let text = std::fs::read_to_string(recipe("ci-tiny.toml"))
            .unwrap()
            .replace(
                "environments = \"default\"",
                "environments = \"procedural\"",
            );
        assert!(text.contains("environments = \"procedural\""));
        std::fs::write(dir.path().join("ci-tiny.toml"), text).unwrap();
        dir
    });
    dir.path().join("ci-tiny.toml")
}

/// `generate` of ci-tiny (procedural environments) with `--count N` into `dir`, as arguments.
fn tiny_args(dir: &Path, count: u64, extra: &[&str]) -> Vec<String> {
    let mut args: Vec<String> = [
        "generate",
        "--recipe",
        &path_str(&procedural_tiny_recipe()),
        "--out",
        &path_str(dir),
        "--quiet",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    args.extend(["--count".to_string(), count.to_string()]);
    args.extend(extra.iter().map(|s| s.to_string()));
    args
}

/// Samples per split in the fault tests: one batch each, so a run is short enough to kill a dozen
/// times (killing between batches of a longer run is
/// `a_run_killed_mid_way_resumes_to_the_same_bytes` in tests/generate.rs).
const KILL_COUNT: u64 = 12;

/// The uninterrupted run every interrupted one must end up equal to (made once per test binary).
fn reference() -> &'static Path {
    static REFERENCE: OnceLock<tempfile::TempDir> = OnceLock::new();
    REFERENCE
        .get_or_init(|| {
            let dir = temp_dir();
            let args = tiny_args(dir.path(), KILL_COUNT, &[]);
            run_ok(&args.iter().map(String::as_str).collect::<Vec<_>>());
            dir
        })
        .path()
}

fn journal_lines(dir: &Path, split: &str) -> usize {
    std::fs::read(dir.join("samples").join(format!("{split}.jsonl")))
        .map_or(0, |b| b.iter().filter(|&&c| c == b'\n').count())
}

fn count_files(dir: &Path) -> usize {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return 0;
    };
    entries
        .filter_map(Result::ok)
        .map(|e| {
            if e.path().is_dir() {
                count_files(&e.path())
            } else {
                1
            }
        })
        .sum()
}

/// A moment in a run at which it is killed.
enum KillPoint {
    /// When the condition on the output directory first holds.
    When(&'static str, fn(&Path) -> bool),
    /// This long after the start (for short delays: start-up takes longer than them).
    After(Duration),
    /// This long after the n-th image file appears: a point in the stream of writes that cannot
    /// come after the run's end, however fast or slow the machine is.
    AfterImages(usize, Duration),
}

impl KillPoint {
    fn label(&self) -> String {
        match self {
            KillPoint::When(what, _) => what.to_string(),
            KillPoint::After(delay) => format!("{delay:?} after the start"),
            KillPoint::AfterImages(n, delay) => format!("{delay:?} after image file {n}"),
        }
    }
}

/// Starts `pdhuman ARGS`, SIGKILLs it at `point`, and returns whether it was still running then.
fn kill_at(args: &[String], dir: &Path, point: &KillPoint) -> bool {
    let mut child: Child = pdhuman().args(args).spawn().unwrap();
    let start = Instant::now();
    let deadline = start + Duration::from_secs(300);
    let mut until = match point {
        KillPoint::After(delay) => start + *delay,
        _ => deadline,
    };
    while Instant::now() < until && child.try_wait().unwrap().is_none() {
        match point {
            KillPoint::When(_, condition) if condition(dir) => break,
            KillPoint::AfterImages(n, delay)
                if until == deadline && count_files(&dir.join("images")) >= *n =>
            {
                until = Instant::now() + *delay;
            }
            _ => {}
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    let running = child.try_wait().unwrap().is_none();
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    running
}

/// Kills a run at each point, resumes it, and compares every byte with the uninterrupted run.
fn kill_resume_and_compare(points: &[KillPoint]) {
    let reference = reference();
    for (k, point) in points.iter().enumerate() {
        let tmp = temp_dir();
        let dir = tmp.path().join("ds");
        let label = point.label();
        assert!(
            kill_at(&tiny_args(&dir, KILL_COUNT, &[]), &dir, point),
            "kill point {k} ({label}): the run ended first"
        );
        let out = pdhuman()
            .args(tiny_args(&dir, KILL_COUNT, &["--resume"]))
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "kill point {k} ({label}): resume failed:\n{}",
            stderr(&out)
        );
        assert_same_tree(&dir, reference);
    }
}

#[test]
fn sigkill_at_each_stage_then_resume_gives_the_same_bytes() {
    kill_resume_and_compare(&[
        KillPoint::When("the lock file exists", |d| d.join(".pdhuman.lock").exists()),
        KillPoint::When("dataset.json exists", |d| d.join("dataset.json").exists()),
        KillPoint::When("train images are being written", |d| {
            count_files(&d.join("images")) >= 6
        }),
        KillPoint::When("train images are half written", |d| {
            count_files(&d.join("images")) >= 4 * KILL_COUNT as usize / 2
        }),
        KillPoint::When("the train journal holds its batch", |d| {
            journal_lines(d, "train") >= 1
        }),
        KillPoint::When(
            "the test journal holds its batch (protocols, HumanData pending)",
            |d| journal_lines(d, "test") >= 1,
        ),
    ]);
}

#[test]
fn sigkill_at_random_moments_then_resume_gives_the_same_bytes() {
    // Drawn once with a seeded RNG (file counts in 1..96, the run's image files; delays in
    // 0..25 ms) and written out, so a failure reproduces.
    let ms = Duration::from_millis;
    kill_resume_and_compare(&[
        KillPoint::After(ms(180)),
        KillPoint::After(ms(740)),
        KillPoint::AfterImages(3, ms(11)),
        KillPoint::AfterImages(19, ms(2)),
        KillPoint::AfterImages(37, ms(23)),
        KillPoint::AfterImages(58, ms(7)),
        KillPoint::AfterImages(71, ms(16)),
        KillPoint::AfterImages(89, ms(0)),
    ]);
}

#[test]
fn a_resume_killed_again_still_ends_byte_identical() {
    let reference = reference();
    let tmp = temp_dir();
    let dir = tmp.path().join("ds");
    let first = KillPoint::When("train images are being written", |d| {
        count_files(&d.join("images")) >= 8
    });
    assert!(kill_at(&tiny_args(&dir, KILL_COUNT, &[]), &dir, &first));
    let resume = tiny_args(&dir, KILL_COUNT, &["--resume"]);
    let second = KillPoint::When("the resume reaches the test split", |d| {
        count_files(&d.join("images").join("test")) >= 4
    });
    assert!(
        kill_at(&resume, &dir, &second),
        "the resume ended before it was killed"
    );
    run_ok(&resume.iter().map(String::as_str).collect::<Vec<_>>());
    assert_same_tree(&dir, reference);
}

/// Every file of `dir` that an uninterrupted run also has under that name holds the same bytes,
/// except the files that record progress (the manifest and the journals): a failed run never
/// leaves a truncated image, protocol or HumanData file behind.
fn assert_nothing_half_written(dir: &Path, reference: &Path) {
    let (done, expected) = (tree_hashes(dir), tree_hashes(reference));
    for (path, hash) in &done {
        let progress =
            path == "dataset.json" || path.starts_with("samples/") || path == ".pdhuman.lock";
        if !progress {
            assert_eq!(
                Some(hash),
                expected.get(path),
                "{path} is not what an uninterrupted run writes"
            );
        }
    }
}

#[test]
fn a_full_disk_fails_cleanly_and_resume_completes_byte_identical() {
    let reference = reference();
    let tmp = temp_dir();
    let dir = tmp.path().join("ds");
    // RLIMIT_FSIZE stands in for a full disk: a write past it fails with EFBIG (pdhuman ignores
    // SIGXFSZ, which would otherwise kill it). The limit lets small files through and stops the
    // first image larger than it, part-way through the run.
    // 30 KiB: with the default camera every training image of ci-tiny fits and the first test
    // distortion EXR (32 KiB) does not.
    let limit_kib = 30;
    let args = tiny_args(&dir, KILL_COUNT, &[]);
    let out = Command::new("sh")
        .arg("-c")
        .arg(format!("ulimit -f {}; exec \"$0\" \"$@\"", limit_kib * 2))
        .arg(env!("CARGO_BIN_EXE_pdhuman"))
        .args(&args[..])
        .env("RUST_BACKTRACE", "1")
        .output()
        .unwrap();
    assert_refused(&out, "generate on a full disk", &["File too large"]);
    assert!(
        count_files(&dir.join("images")) > 0,
        "the limit stopped the run part-way, not at once"
    );
    assert_nothing_half_written(&dir, reference);
    let resume = tiny_args(&dir, KILL_COUNT, &["--resume"]);
    run_ok(&resume.iter().map(String::as_str).collect::<Vec<_>>());
    assert_same_tree(&dir, reference);
}

/// Runs `pdhuman ARGS` with `dir` read-only: as an ordinary user through its permissions; as root
/// (who ignores them) through a read-only bind mount in a private mount namespace, which vanishes
/// with the process. `None` when neither is possible here.
fn run_with_read_only_dir(dir: &Path, args: &[String]) -> Option<Output> {
    if !is_root() {
        let mut perms = std::fs::metadata(dir).unwrap().permissions();
        std::os::unix::fs::PermissionsExt::set_mode(&mut perms, 0o555);
        std::fs::set_permissions(dir, perms).unwrap();
        let out = pdhuman()
            .args(args)
            .env("RUST_BACKTRACE", "1")
            .output()
            .unwrap();
        let mut perms = std::fs::metadata(dir).unwrap().permissions();
        std::os::unix::fs::PermissionsExt::set_mode(&mut perms, 0o755);
        std::fs::set_permissions(dir, perms).unwrap();
        return Some(out);
    }
    let probe = Command::new("unshare").args(["-m", "true"]).output();
    if !probe.is_ok_and(|p| p.status.success()) {
        return None;
    }
    let script = "d=\"$1\"; shift; mount --bind \"$d\" \"$d\" && mount -o remount,ro,bind \"$d\" && exec \"$@\"";
    let out = Command::new("unshare")
        .args(["-m", "sh", "-c", script, "sh"])
        .arg(dir)
        .arg(env!("CARGO_BIN_EXE_pdhuman"))
        .args(args)
        .env("RUST_BACKTRACE", "1")
        .output()
        .unwrap();
    Some(out)
}

fn is_root() -> bool {
    // The owner of a file just created is the effective user.
    let tmp = temp_dir();
    std::os::unix::fs::MetadataExt::uid(&std::fs::metadata(tmp.path()).unwrap()) == 0
}

#[test]
fn a_read_only_output_directory_is_a_clear_error_and_nothing_changes() {
    let reference = reference();
    let tmp = temp_dir();
    // A run interrupted part-way, then resumed into a directory that has become read-only.
    let dir = tmp.path().join("ds");
    let point = KillPoint::When("train images are being written", |d| {
        count_files(&d.join("images")) >= 8
    });
    assert!(kill_at(&tiny_args(&dir, KILL_COUNT, &[]), &dir, &point));
    let before = tree_hashes(&dir);
    let Some(out) = run_with_read_only_dir(&dir, &tiny_args(&dir, KILL_COUNT, &["--resume"]))
    else {
        eprintln!(
            "skipped: running as root without mount namespaces, so no directory can be read-only here"
        );
        return;
    };
    assert_refused(
        &out,
        "resume into a read-only directory",
        &["Read-only file system"],
    );
    assert_eq!(tree_hashes(&dir), before, "a refused run changes nothing");
    // A new dataset inside a read-only directory.
    let parent = tmp.path().join("ro");
    std::fs::create_dir(&parent).unwrap();
    let out = run_with_read_only_dir(&parent, &tiny_args(&parent.join("new"), 4, &[])).unwrap();
    assert_refused(
        &out,
        "generate into a read-only parent",
        &["new", "Read-only file system"],
    );
    assert!(!parent.join("new").exists());
    // Writable again, the interrupted run still resumes to the same bytes.
    run_ok(
        &tiny_args(&dir, KILL_COUNT, &["--resume"])
            .iter()
            .map(String::as_str)
            .collect::<Vec<_>>(),
    );
    assert_same_tree(&dir, reference);
}

#[test]
fn a_body_file_changed_between_runs_is_refused_on_resume() {
    let tmp = temp_dir();
    let built = String::from_utf8(run_ok(&["body", "build-open"]).stdout).unwrap();
    let body = tmp.path().join("body.npz");
    std::fs::copy(built.trim(), &body).unwrap();
    let dir = tmp.path().join("ds");
    let body_arg = path_str(&body);
    let args = tiny_args(&dir, 2, &["--body", &body_arg, "--records-only"]);
    run_ok(&args.iter().map(String::as_str).collect::<Vec<_>>());
    let before = tree_hashes(&dir);
    let resume = tiny_args(
        &dir,
        2,
        &["--body", &body_arg, "--records-only", "--resume"],
    );

    // A flipped byte inside a deflated member: the archive's CRC catches it.
    let mut bytes = std::fs::read(&body).unwrap();
    let original = bytes.clone();
    let middle = bytes.len() / 2;
    bytes[middle] ^= 0x40;
    std::fs::write(&body, &bytes).unwrap();
    let out = run_with_backtrace(&resume.iter().map(String::as_str).collect::<Vec<_>>());
    assert_refused(&out, "resume with a corrupt body file", &["body.npz"]);
    assert_eq!(
        tree_hashes(&dir),
        before,
        "a refused resume changes nothing"
    );

    // A valid model with different bytes: refused by its sha256 in dataset.json, both named.
    std::fs::write(&body, &original).unwrap();
    let root = path_str(tmp.path());
    python(&format!(
        "import numpy as np\nd = dict(np.load({root:?} + '/body.npz'))\nd['v_template'] = d['v_template'] * 1.01\nnp.savez_compressed({root:?} + '/body.npz', **d)\n"
    ));
    let sha = |bytes: &[u8]| {
        use sha2::Digest;
        hex::encode(sha2::Sha256::digest(bytes))
    };
    let difference = format!(
        "\n  body.sha256: {:?} vs {:?}",
        sha(&original),
        sha(&std::fs::read(&body).unwrap())
    );
    let out = run_with_backtrace(&resume.iter().map(String::as_str).collect::<Vec<_>>());
    assert_refused(
        &out,
        "resume with another body",
        &["made with a different body", &difference],
    );
    assert_eq!(
        tree_hashes(&dir),
        before,
        "a refused resume changes nothing"
    );
}

#[test]
fn a_resume_with_a_changed_recipe_names_each_difference_with_both_values() {
    let tmp = temp_dir();
    let camera = "[camera]\nfov_deg = [10, 140]\n";
    let recipe = recipe_with(tmp.path(), "a.toml", camera);
    let dir = path_str(&tmp.path().join("ds"));
    let args = |recipe: &Path, extra: &[&str]| -> Vec<String> {
        let mut args: Vec<String> = [
            "generate",
            "--recipe",
            &path_str(recipe),
            "--out",
            &dir,
            "--records-only",
            "--quiet",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        args.extend(extra.iter().map(|s| s.to_string()));
        args
    };
    run_ok(
        &args(&recipe, &[])
            .iter()
            .map(String::as_str)
            .collect::<Vec<_>>(),
    );
    let before = tree_hashes(&tmp.path().join("ds"));

    let changed = recipe_with(
        tmp.path(),
        "b.toml",
        "[camera]\nfov_deg = [20, 100]\nnear_m = 0.02\n",
    );
    let out = run_with_backtrace(
        &args(&changed, &["--resume", "--seed", "99"])
            .iter()
            .map(String::as_str)
            .collect::<Vec<_>>(),
    );
    assert_refused(
        &out,
        "resume with another recipe",
        &[
            "made with a different recipe and seed",
            "(the dataset there vs this run):",
            "\n  recipe.camera.fov_deg: [10, 140] vs [20, 100]",
            "\n  recipe.camera.near_m: 0.01 vs 0.02",
            "\n  seed: 0 vs 99",
        ],
    );
    assert!(!stderr(&out).contains("recipe.seed"), "{}", stderr(&out));
    assert_eq!(tree_hashes(&tmp.path().join("ds")), before);
}
