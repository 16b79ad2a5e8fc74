//! Finding the anny wheel, and building the open body once into a cache directory for later runs.

use std::path::{Path, PathBuf};
use std::process::Command;

use crate::build::build_open_body;
use crate::error::OpenBodyError;
use crate::wheel::{WHEEL_FILE_NAME, Wheel};

/// The cached model's file name. The version changes whenever the build's output changes, so a cache
/// written by an older build is never mistaken for the current one.
pub const OPEN_BODY_FILE: &str = "open_body_v2.npz";

/// `PDHUMAN_CACHE_DIR`, else `$XDG_CACHE_HOME/pdhuman`, else `~/.cache/pdhuman`.
pub fn default_cache_dir() -> PathBuf {
    let non_empty = |name| {
        std::env::var_os(name)
            .filter(|v| !v.is_empty())
            .map(PathBuf::from)
    };
    if let Some(dir) = non_empty("PDHUMAN_CACHE_DIR") {
        return dir;
    }
    if let Some(dir) = non_empty("XDG_CACHE_HOME") {
        return dir.join("pdhuman");
    }
    non_empty("HOME")
        .unwrap_or_default()
        .join(".cache")
        .join("pdhuman")
}

/// The anny wheel to build from: `explicit`, else `PDHUMAN_ANNY_WHEEL`, else
/// `cache_dir/anny-0.6.2-py3-none-any.whl`, else downloaded there with
/// `python3 -m pip download anny==0.6.2 --no-deps -d cache_dir`. An explicit or environment path that
/// does not exist is an error (not silently replaced by a download).
pub fn resolve_wheel(explicit: Option<&Path>, cache_dir: &Path) -> Result<PathBuf, OpenBodyError> {
    let given = explicit
        .map(Path::to_path_buf)
        .or_else(|| std::env::var_os("PDHUMAN_ANNY_WHEEL").map(PathBuf::from));
    if let Some(path) = given {
        if path.is_file() {
            return Ok(path);
        }
        return Err(OpenBodyError::Io {
            path,
            action: "find the anny wheel (given explicitly or by PDHUMAN_ANNY_WHEEL)",
            source: std::io::Error::new(std::io::ErrorKind::NotFound, "no such file"),
        });
    }
    let cached = cache_dir.join(WHEEL_FILE_NAME);
    if cached.is_file() {
        return Ok(cached);
    }
    download_wheel(cache_dir)?;
    if cached.is_file() {
        Ok(cached)
    } else {
        Err(OpenBodyError::Download {
            cache_dir: cache_dir.to_path_buf(),
            detail: format!("pip succeeded but {WHEEL_FILE_NAME} is not there"),
        })
    }
}

fn download_wheel(cache_dir: &Path) -> Result<(), OpenBodyError> {
    let download_error = |detail: String| OpenBodyError::Download {
        cache_dir: cache_dir.to_path_buf(),
        detail,
    };
    std::fs::create_dir_all(cache_dir)
        .map_err(|e| download_error(format!("cannot create the directory: {e}")))?;
    let output = Command::new("python3")
        .args(["-m", "pip", "download", "anny==0.6.2", "--no-deps", "-d"])
        .arg(cache_dir)
        .output()
        .map_err(|e| download_error(format!("cannot run python3 (is it installed?): {e}")))?;
    if output.status.success() {
        return Ok(());
    }
    let stderr = String::from_utf8_lossy(&output.stderr);
    let last_lines: Vec<&str> = stderr.lines().rev().take(3).collect();
    let detail = if stderr.contains("No module named pip") {
        "python3 has no pip module (install python3-pip)".to_string()
    } else {
        format!(
            "pip failed ({}): {}",
            output.status,
            last_lines.into_iter().rev().collect::<Vec<_>>().join(" | ")
        )
    };
    Err(download_error(detail))
}

/// The path of the built open body in `cache_dir`, building it from `wheel` (see [`resolve_wheel`]) on
/// first use. The file is written to a temporary name and renamed, so concurrent or interrupted builds
/// never leave a partial model under the final name.
pub fn ensure_open_body(
    cache_dir: &Path,
    wheel: Option<&Path>,
    progress: &mut dyn FnMut(&str),
) -> Result<PathBuf, OpenBodyError> {
    let target = cache_dir.join(OPEN_BODY_FILE);
    if target.is_file() {
        return Ok(target);
    }
    let wheel = resolve_wheel(wheel, cache_dir)?;
    Wheel::open(&wheel)?;
    std::fs::create_dir_all(cache_dir).map_err(|source| OpenBodyError::Io {
        path: cache_dir.to_path_buf(),
        action: "create the cache directory",
        source,
    })?;
    progress(&format!(
        "building {} from {}",
        target.display(),
        wheel.display()
    ));
    build_open_body(&wheel, progress)?.save_npz(&target)?;
    Ok(target)
}
