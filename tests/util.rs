//! Helpers shared by the end-to-end tests.

use std::collections::BTreeMap;
use std::path::Path;
use std::process::{Command, Output};

use sha2::{Digest, Sha256};

/// The built `pdhuman` binary.
pub fn pdhuman() -> Command {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_pdhuman"));
    cmd.env(
        "XDG_RUNTIME_DIR",
        std::env::var("XDG_RUNTIME_DIR").unwrap_or_else(|_| "/tmp".into()),
    );
    cmd
}

/// Runs `pdhuman ARGS...` and returns its output, whatever the exit code.
pub fn run(args: &[&str]) -> Output {
    pdhuman()
        .args(args)
        .output()
        .expect("the pdhuman binary runs")
}

/// Runs `pdhuman ARGS...` and panics with its stderr unless it succeeds.
pub fn run_ok(args: &[&str]) -> Output {
    let out = run(args);
    assert!(
        out.status.success(),
        "pdhuman {args:?} failed ({}):\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

pub fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// The repository's `manifests/` recipe of that name.
pub fn recipe(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("manifests")
        .join(name)
        .display()
        .to_string()
}

/// Generates `manifests/ci-tiny.toml` into `dir` with extra arguments.
pub fn generate_tiny(dir: &Path, extra: &[&str]) -> Output {
    let dir = dir.display().to_string();
    let recipe = recipe("ci-tiny.toml");
    let mut args = vec![
        "generate",
        "--recipe",
        recipe.as_str(),
        "--out",
        dir.as_str(),
        "--quiet",
    ];
    args.extend_from_slice(extra);
    run_ok(&args)
}

/// sha256 of every file under `root`, by relative path (temporary files included, so a
/// leftover would show up as a difference).
pub fn tree_hashes(root: &Path) -> BTreeMap<String, String> {
    let mut out = BTreeMap::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
            } else {
                let rel = path.strip_prefix(root).unwrap().display().to_string();
                out.insert(
                    rel,
                    hex::encode(Sha256::digest(std::fs::read(&path).unwrap())),
                );
            }
        }
    }
    out
}

/// Runs a python3 script with numpy; panics with its output unless it succeeds.
pub fn python(script: &str) -> String {
    let out = Command::new("python3")
        .arg("-c")
        .arg(script)
        .output()
        .expect("python3 is needed for the numpy cross-checks (bash .ci/setup installs numpy)");
    assert!(
        out.status.success(),
        "python failed:\n{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// A fresh temporary directory.
pub fn temp_dir() -> tempfile::TempDir {
    tempfile::tempdir().expect("a temporary directory")
}

/// The records of a split, parsed.
pub fn records(root: &Path, split: &str) -> Vec<serde_json::Value> {
    let text =
        std::fs::read_to_string(root.join("samples").join(format!("{split}.jsonl"))).unwrap();
    text.lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

pub fn path_str(p: &Path) -> String {
    p.display().to_string()
}

/// Asserts two directory trees hold the same files with the same bytes, listing the differences.
pub fn assert_same_tree(actual: &Path, expected: &Path) {
    let (a, e) = (tree_hashes(actual), tree_hashes(expected));
    let differing: Vec<&String> = a
        .keys()
        .chain(e.keys())
        .filter(|k| a.get(*k) != e.get(*k))
        .collect();
    assert!(
        differing.is_empty(),
        "{} and {} differ in: {differing:?}",
        actual.display(),
        expected.display()
    );
}
