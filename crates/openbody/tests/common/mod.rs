//! Shared by the openbody test binaries.

use std::path::PathBuf;

/// The anny 0.6.2 wheel: `PDHUMAN_ANNY_WHEEL`, else the pdhuman cache (where `bash .ci/setup` puts
/// it).
pub fn wheel_path() -> PathBuf {
    if let Some(path) = std::env::var_os("PDHUMAN_ANNY_WHEEL") {
        return PathBuf::from(path);
    }
    let path = pdhuman_openbody::default_cache_dir().join(pdhuman_openbody::WHEEL_FILE_NAME);
    assert!(
        path.is_file(),
        "the anny wheel is missing at {}: run `bash .ci/setup`, or set PDHUMAN_ANNY_WHEEL to the .whl",
        path.display()
    );
    path
}
