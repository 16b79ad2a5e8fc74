//! Environment maps from `.exr` and `.hdr` files: sizes checked from the header before decoding,
//! then the shape and every texel validated, so a bad file fails before any sample is written.

use std::io::Cursor;
use std::path::{Path, PathBuf};

use sha2::{Digest, Sha256};

use super::{Environment, EnvironmentMap};

/// The widest map read: 16384x8192 texels, a "16k" HDRI (1.6 GB as f32 RGB). Decoders allocate
/// what a header claims, so the claim is checked against this before anything is decoded.
const MAX_MAP_WIDTH: usize = 16384;

#[derive(Debug, thiserror::Error)]
pub enum EnvironmentError {
    #[error("environment folder {path}: cannot be read: {source}")]
    Folder {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("environment folder {path}: expected at least one .exr or .hdr file, found none")]
    EmptyFolder { path: PathBuf },
    #[error(
        "environment file {path}: unsupported type; expected a .exr or .hdr equirectangular map"
    )]
    Unsupported { path: PathBuf },
    #[error("environment file {path}: cannot be read: {source}")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("environment file {path}: not a valid {format} image: {message}")]
    Decode {
        path: PathBuf,
        format: &'static str,
        message: String,
    },
    #[error(
        "environment file {path}: expected a 2:1 equirectangular map, found {width}x{height} texels"
    )]
    NotEquirectangular {
        path: PathBuf,
        width: usize,
        height: usize,
    },
    #[error(
        "environment file {path}: header claims {width}x{height} texels; expected a map of at most {MAX_MAP_WIDTH}x{} texels",
        MAX_MAP_WIDTH / 2
    )]
    TooLarge {
        path: PathBuf,
        width: usize,
        height: usize,
    },
    #[error(
        "environment file {path}: texel ({col}, {row}) has radiance {value:?}; expected finite values >= 0"
    )]
    BadRadiance {
        path: PathBuf,
        col: usize,
        row: usize,
        value: [f32; 3],
    },
}

/// Every `.exr` and `.hdr` file of `folder`, sorted by file name; see
/// [`super::EnvironmentLibrary::from_folder`].
pub(super) fn folder(folder: &Path) -> Result<Vec<Environment>, EnvironmentError> {
    let folder_error = |source| EnvironmentError::Folder {
        path: folder.to_path_buf(),
        source,
    };
    let mut paths = Vec::new();
    for entry in std::fs::read_dir(folder).map_err(folder_error)? {
        let entry = entry.map_err(folder_error)?;
        let path = entry.path();
        let hidden = entry.file_name().to_string_lossy().starts_with('.');
        if !hidden && !path.is_dir() {
            paths.push(path);
        }
    }
    paths.sort();
    if paths.is_empty() {
        return Err(EnvironmentError::EmptyFolder {
            path: folder.to_path_buf(),
        });
    }
    paths.iter().map(|p| load_file(p)).collect()
}

fn load_file(path: &Path) -> Result<Environment, EnvironmentError> {
    let extension = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase());
    let format = match extension.as_deref() {
        Some("exr") => "OpenEXR",
        Some("hdr") => "Radiance HDR",
        _ => {
            return Err(EnvironmentError::Unsupported {
                path: path.to_path_buf(),
            });
        }
    };
    let bytes = std::fs::read(path).map_err(|source| EnvironmentError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    let decode_error = |message: String| EnvironmentError::Decode {
        path: path.to_path_buf(),
        format,
        message,
    };
    let (width, height) = if format == "OpenEXR" {
        exr_size(&bytes)
    } else {
        hdr_size(&bytes)
    }
    .map_err(decode_error)?;
    if width > MAX_MAP_WIDTH || height > MAX_MAP_WIDTH / 2 {
        return Err(EnvironmentError::TooLarge {
            path: path.to_path_buf(),
            width,
            height,
        });
    }
    let map = if format == "OpenEXR" {
        decode_exr(&bytes).map_err(|e| decode_error(e.to_string()))?
    } else {
        let image = image::load_from_memory_with_format(&bytes, image::ImageFormat::Hdr)
            .map_err(|e| decode_error(e.to_string()))?
            .to_rgb32f();
        EnvironmentMap {
            width: image.width() as usize,
            height: image.height() as usize,
            texels: image.pixels().map(|p| p.0).collect(),
        }
    };
    if map.width != 2 * map.height || map.height == 0 {
        return Err(EnvironmentError::NotEquirectangular {
            path: path.to_path_buf(),
            width: map.width,
            height: map.height,
        });
    }
    if let Some(i) = map
        .texels
        .iter()
        .position(|t| t.iter().any(|c| !c.is_finite() || *c < 0.0))
    {
        return Err(EnvironmentError::BadRadiance {
            path: path.to_path_buf(),
            col: i % map.width,
            row: i / map.width,
            value: map.texels[i],
        });
    }
    let file_name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    Ok(Environment {
        id: format!("file/{file_name}"),
        sha256: hex::encode(Sha256::digest(&bytes)),
        map,
    })
}

/// The largest width and height among an EXR's layers, from its header alone.
fn exr_size(bytes: &[u8]) -> Result<(usize, usize), String> {
    let meta = exr::meta::MetaData::read_from_buffered(Cursor::new(bytes), false)
        .map_err(|e| e.to_string())?;
    Ok(meta.headers.iter().fold((0, 0), |(w, h), header| {
        (
            w.max(header.layer_size.width()),
            h.max(header.layer_size.height()),
        )
    }))
}

/// A Radiance HDR's size, from its header alone.
fn hdr_size(bytes: &[u8]) -> Result<(usize, usize), String> {
    let (width, height) =
        image::ImageReader::with_format(Cursor::new(bytes), image::ImageFormat::Hdr)
            .into_dimensions()
            .map_err(|e| e.to_string())?;
    Ok((width as usize, height as usize))
}

fn decode_exr(bytes: &[u8]) -> Result<EnvironmentMap, exr::error::Error> {
    use exr::prelude::*;
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .rgba_channels(
            |resolution, _| EnvironmentMap {
                width: resolution.width(),
                height: resolution.height(),
                texels: vec![[0.0; 3]; resolution.width() * resolution.height()],
            },
            |map: &mut EnvironmentMap, pos, (r, g, b, _a): (f32, f32, f32, f32)| {
                map.texels[pos.y() * map.width + pos.x()] = [r, g, b];
            },
        )
        .first_valid_layer()
        .all_attributes()
        .from_buffered(Cursor::new(bytes))?;
    Ok(image.layer_data.channel_data.pixels)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::EnvironmentLibrary;

    fn write_exr(path: &Path, width: usize, height: usize, value: f32) {
        exr::prelude::write_rgb_file(path, width, height, |_, _| (value, value * 0.5, 0.0))
            .unwrap();
    }

    #[test]
    fn folder_loads_exr_and_hdr_sorted_with_hashes() {
        let dir = tempfile::tempdir().unwrap();
        write_exr(&dir.path().join("b_sky.exr"), 64, 32, 2.0);
        let hdr = image::Rgb32FImage::from_pixel(32, 16, image::Rgb([0.5, 1.5, 3.0]));
        image::DynamicImage::ImageRgb32F(hdr)
            .save(dir.path().join("a_room.hdr"))
            .unwrap();
        std::fs::write(dir.path().join(".DS_Store"), b"junk").unwrap();
        let library = EnvironmentLibrary::from_folder(dir.path()).unwrap();
        let ids: Vec<_> = library.iter().map(|e| e.id.as_str()).collect();
        assert_eq!(ids, ["file/a_room.hdr", "file/b_sky.exr"]);
        let room = library.get(0).unwrap();
        assert_eq!((room.map.width, room.map.height), (32, 16));
        assert_eq!(room.map.texels[5], [0.5, 1.5, 3.0]);
        let sky = library.get(1).unwrap();
        assert_eq!(sky.map.texels[100], [2.0, 1.0, 0.0]);
        let bytes = std::fs::read(dir.path().join("b_sky.exr")).unwrap();
        assert_eq!(sky.sha256, hex::encode(Sha256::digest(&bytes)));
    }

    #[test]
    fn folder_errors_name_the_folder_or_file() {
        let dir = tempfile::tempdir().unwrap();
        let missing = dir.path().join("nope");
        let err = EnvironmentLibrary::from_folder(&missing).unwrap_err();
        assert!(matches!(err, EnvironmentError::Folder { .. }));
        assert!(err.to_string().contains("nope"), "{err}");

        let err = EnvironmentLibrary::from_folder(dir.path()).unwrap_err();
        assert!(matches!(err, EnvironmentError::EmptyFolder { .. }), "{err}");

        std::fs::write(dir.path().join("broken.exr"), b"not an exr").unwrap();
        let err = EnvironmentLibrary::from_folder(dir.path()).unwrap_err();
        assert!(
            matches!(
                err,
                EnvironmentError::Decode {
                    format: "OpenEXR",
                    ..
                }
            ),
            "{err}"
        );
        assert!(err.to_string().contains("broken.exr"), "{err}");
        std::fs::remove_file(dir.path().join("broken.exr")).unwrap();

        std::fs::write(dir.path().join("notes.txt"), b"hello").unwrap();
        let err = EnvironmentLibrary::from_folder(dir.path()).unwrap_err();
        assert!(matches!(err, EnvironmentError::Unsupported { .. }), "{err}");
        assert!(err.to_string().contains("notes.txt"), "{err}");
        std::fs::remove_file(dir.path().join("notes.txt")).unwrap();

        write_exr(&dir.path().join("square.exr"), 32, 32, 1.0);
        let err = EnvironmentLibrary::from_folder(dir.path()).unwrap_err();
        assert!(
            matches!(
                err,
                EnvironmentError::NotEquirectangular {
                    width: 32,
                    height: 32,
                    ..
                }
            ),
            "{err}"
        );
        std::fs::remove_file(dir.path().join("square.exr")).unwrap();

        // Found by fuzzing (fuzz/ target `environment`): a header claiming 65536x32768 texels
        // made the decoder allocate them (an abort, not an error). Now the claim is refused from
        // the header, for both formats.
        let claims: [(&str, &[u8], (usize, usize)); 2] = [
            (
                "huge.exr",
                include_bytes!("../../../../tests/corpus/environment/huge_claim.exr"),
                (65536, 32768),
            ),
            (
                "huge.hdr",
                b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 1000000 +X 2000000\n\x80\x40\x20\x80",
                (2_000_000, 1_000_000),
            ),
        ];
        for (name, bytes, claimed) in claims {
            std::fs::write(dir.path().join(name), bytes).unwrap();
            let err = EnvironmentLibrary::from_folder(dir.path()).unwrap_err();
            assert!(
                matches!(err, EnvironmentError::TooLarge { width, height, .. } if (width, height) == claimed),
                "{name}: {err}"
            );
            assert!(
                err.to_string().contains(name) && err.to_string().contains("16384x8192"),
                "{err}"
            );
            std::fs::remove_file(dir.path().join(name)).unwrap();
        }

        write_exr(&dir.path().join("negative.exr"), 32, 16, -1.0);
        let err = EnvironmentLibrary::from_folder(dir.path()).unwrap_err();
        assert!(
            matches!(err, EnvironmentError::BadRadiance { col: 0, row: 0, .. }),
            "{err}"
        );
    }
}
