//! Test support: runs python3 with numpy as an independent reference implementation.

use std::process::Command;

/// Runs `script` with `python3 -c`, failing the test with python's stderr if it fails, and with a
/// clear hint if python3 or numpy is missing. Returns stdout.
pub(crate) fn python(script: &str) -> String {
    let output = Command::new("python3")
        .arg("-c")
        .arg(script)
        .output()
        .unwrap_or_else(|e| {
            panic!("these tests need python3 with numpy on PATH; running python3 failed: {e}")
        });
    let stderr = String::from_utf8_lossy(&output.stderr);
    if stderr.contains("No module named 'numpy'") {
        panic!("these tests need numpy: `pip install numpy` (python3 found, numpy missing)");
    }
    assert!(
        output.status.success(),
        "python3 failed:\n{stderr}\nscript:\n{script}"
    );
    String::from_utf8_lossy(&output.stdout).into_owned()
}

/// A fresh temporary directory, removed when dropped.
pub(crate) fn temp_dir() -> tempfile::TempDir {
    tempfile::tempdir().unwrap_or_else(|e| panic!("cannot create a temporary directory: {e}"))
}
