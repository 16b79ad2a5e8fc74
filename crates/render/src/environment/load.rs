//! Environment maps from `.exr` and `.hdr` files: sizes checked from the header before decoding,
//! then decoded straight into a [`Reducer`] (unusable texels clamped to 0 and counted, large maps
//! box-averaged on the way), so a bad file fails before any sample is written and a large one
//! never needs its full size in memory.
//!
//! Peak memory per file: the reduced map as f64 sums (under 2048 x 1024 texels, at most 48 MiB),
//! plus for EXR one decoded block (at most 256 scanlines) and for Radiance HDR, whose decoder
//! returns the whole image, 12 bytes per texel (384 MiB for 8192 x 4096). At most
//! [`FILES_DECODED_AT_ONCE`] files are decoded at a time.

use std::io::BufReader;
use std::path::{Path, PathBuf};

use rayon::prelude::*;
use sha2::{Digest, Sha256};

use super::Environment;
use super::reduce::Reducer;

/// How many files decode in parallel: enough for the cores of a generator's start-up, few enough
/// that large Radiance HDR files (their decoder holds the whole image) stay within memory.
const FILES_DECODED_AT_ONCE: usize = 4;

/// The widest map read: 16384x8192 texels, a "16k" HDRI. Decoders allocate what a header claims,
/// so the claim is checked against this before anything is decoded.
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
}

/// Every `.exr` and `.hdr` file of `folder`, sorted by file name, with ids `file/{file name}`;
/// see [`super::EnvironmentLibrary::from_folder`].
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
    files(&paths, "file")
}

/// Each of `paths`, in order, with ids `{id_prefix}/{file name}`. Up to
/// [`FILES_DECODED_AT_ONCE`] files decode side by side (decoding the maps was the longest step of
/// a generator's start-up); each map depends on its file alone, and the error reported is the
/// first in `paths` order.
pub(super) fn files(
    paths: &[PathBuf],
    id_prefix: &str,
) -> Result<Vec<Environment>, EnvironmentError> {
    let mut environments = Vec::with_capacity(paths.len());
    for group in paths.chunks(FILES_DECODED_AT_ONCE) {
        let decoded: Vec<_> = group.par_iter().map(|p| load_file(p, id_prefix)).collect();
        for environment in decoded {
            environments.push(environment?);
        }
    }
    Ok(environments)
}

#[derive(Clone, Copy, PartialEq)]
enum Format {
    OpenExr,
    RadianceHdr,
}

impl Format {
    fn name(self) -> &'static str {
        match self {
            Format::OpenExr => "OpenEXR",
            Format::RadianceHdr => "Radiance HDR",
        }
    }
}

fn load_file(path: &Path, id_prefix: &str) -> Result<Environment, EnvironmentError> {
    let extension = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase());
    let format = match extension.as_deref() {
        Some("exr") => Format::OpenExr,
        Some("hdr") => Format::RadianceHdr,
        _ => {
            return Err(EnvironmentError::Unsupported {
                path: path.to_path_buf(),
            });
        }
    };
    let read_error = |source| EnvironmentError::Read {
        path: path.to_path_buf(),
        source,
    };
    let decode_error = |message: String| EnvironmentError::Decode {
        path: path.to_path_buf(),
        format: format.name(),
        message,
    };
    let open = || {
        std::fs::File::open(path)
            .map(BufReader::new)
            .map_err(read_error)
    };
    let (width, height) = match format {
        Format::OpenExr => exr_size(open()?),
        Format::RadianceHdr => hdr_size(open()?),
    }
    .map_err(decode_error)?;
    if width > MAX_MAP_WIDTH || height > MAX_MAP_WIDTH / 2 {
        return Err(EnvironmentError::TooLarge {
            path: path.to_path_buf(),
            width,
            height,
        });
    }
    let reducer = match format {
        Format::OpenExr => decode_exr(open()?).map_err(|e| decode_error(e.to_string()))?,
        Format::RadianceHdr => decode_hdr(open()?).map_err(|e| decode_error(e.to_string()))?,
    };
    let (width, height) = reducer.source_size();
    if width != 2 * height || height == 0 {
        return Err(EnvironmentError::NotEquirectangular {
            path: path.to_path_buf(),
            width,
            height,
        });
    }
    let (map, clamped_texels) = reducer.finish();
    let mut hasher = Sha256::new();
    std::io::copy(&mut open()?, &mut hasher).map_err(read_error)?;
    let file_name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    Ok(Environment {
        id: format!("{id_prefix}/{file_name}"),
        sha256: hex::encode(hasher.finalize()),
        clamped_texels,
        calibrated_exposure: map.calibrated_exposure(),
        map,
    })
}

/// The largest width and height among an EXR's layers, from its header alone.
fn exr_size(reader: BufReader<std::fs::File>) -> Result<(usize, usize), String> {
    let meta = exr::meta::MetaData::read_from_buffered(reader, false).map_err(|e| e.to_string())?;
    Ok(meta.headers.iter().fold((0, 0), |(w, h), header| {
        (
            w.max(header.layer_size.width()),
            h.max(header.layer_size.height()),
        )
    }))
}

/// A Radiance HDR's size, from its header alone.
fn hdr_size(reader: BufReader<std::fs::File>) -> Result<(usize, usize), String> {
    let (width, height) = image::ImageReader::with_format(reader, image::ImageFormat::Hdr)
        .into_dimensions()
        .map_err(|e| e.to_string())?;
    Ok((width as usize, height as usize))
}

/// Decodes block by block into a [`Reducer`]. Not in parallel: blocks then arrive in the file's
/// order, so the f64 sums are the same every run.
fn decode_exr(reader: BufReader<std::fs::File>) -> Result<Reducer, exr::error::Error> {
    use exr::prelude::*;
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .rgba_channels(
            |resolution, _| Reducer::new(resolution.width(), resolution.height()),
            |reducer: &mut Reducer, pos, (r, g, b, _a): (f32, f32, f32, f32)| {
                reducer.add(pos.x(), pos.y(), [r, g, b]);
            },
        )
        .first_valid_layer()
        .all_attributes()
        .non_parallel()
        .from_buffered(reader)?;
    Ok(image.layer_data.channel_data.pixels)
}

/// The image crate decodes a Radiance HDR file whole; its texels then go through the
/// [`Reducer`] like an EXR's.
fn decode_hdr(reader: BufReader<std::fs::File>) -> image::ImageResult<Reducer> {
    let image = image::ImageReader::with_format(reader, image::ImageFormat::Hdr)
        .decode()?
        .into_rgb32f();
    let mut reducer = Reducer::new(image.width() as usize, image.height() as usize);
    for (col, row, texel) in image.enumerate_pixels() {
        reducer.add(col as usize, row as usize, texel.0);
    }
    Ok(reducer)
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

    /// Files decode in parallel groups: the maps still come back in file order, each from its
    /// own file, and of several bad files the first in that order is reported.
    #[test]
    fn parallel_decoding_keeps_file_order_and_reports_the_first_bad_file() {
        let dir = tempfile::tempdir().unwrap();
        let count = 2 * FILES_DECODED_AT_ONCE + 1;
        for i in 0..count {
            write_exr(&dir.path().join(format!("map_{i:02}.exr")), 16, 8, i as f32);
        }
        let library = EnvironmentLibrary::from_folder(dir.path()).unwrap();
        assert_eq!(library.len(), count);
        for (i, environment) in library.iter().enumerate() {
            assert_eq!(environment.id, format!("file/map_{i:02}.exr"));
            assert_eq!(environment.map.texels[0], [i as f32, i as f32 * 0.5, 0.0]);
        }
        // One bad file in the second group and one in the third: the second group's is named.
        let first_bad = FILES_DECODED_AT_ONCE + 1;
        for i in [first_bad, 2 * FILES_DECODED_AT_ONCE] {
            std::fs::write(dir.path().join(format!("map_{i:02}.exr")), b"not an exr").unwrap();
        }
        let err = EnvironmentLibrary::from_folder(dir.path()).unwrap_err();
        assert!(
            err.to_string().contains(&format!("map_{first_bad:02}.exr")),
            "{err}"
        );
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
    }

    /// Lossy EXR compressions (PolyHaven's DWAB maps in Debian's blender-data hold 506 texels
    /// down to -0.0016) and broken exports leave unusable texels: each is clamped to 0 and counted,
    /// never refused.
    #[test]
    fn negative_nan_and_infinite_texels_are_clamped_and_counted() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("lossy.exr");
        let bad = |x: usize, y: usize| match (x, y) {
            (3, 1) => Some((-0.0016, 0.5, 0.5)),
            (10, 2) => Some((0.2, -3.9e-5, 4.7)),
            (0, 7) => Some((f32::NAN, 1.0, 1.0)),
            (31, 15) => Some((1.0, f32::INFINITY, 1.0)),
            (5, 5) => Some((f32::NAN, f32::NAN, -1.0)),
            _ => None,
        };
        exr::prelude::write_rgb_file(&path, 32, 16, |x, y| bad(x, y).unwrap_or((1.0, 2.0, 3.0)))
            .unwrap();
        let library = EnvironmentLibrary::from_folder(&path.with_file_name("")).unwrap();
        let map = library.get(0).unwrap();
        assert_eq!(map.clamped_texels, 5);
        for (x, y) in [(3, 1), (10, 2), (0, 7), (31, 15), (5, 5)] {
            assert_eq!(map.map.texels[y * 32 + x], [0.0; 3], "texel ({x}, {y})");
        }
        assert_eq!(map.map.texels[1], [1.0, 2.0, 3.0]);
        let good = map
            .map
            .texels
            .iter()
            .filter(|t| **t == [1.0, 2.0, 3.0])
            .count();
        assert_eq!(good, 32 * 16 - 5);
    }

    /// An 8k map (8192x4096, 403 MB as f32 RGB) loads, box-averaged to the renderer's size while
    /// it is decoded. Written uncompressed with a cheap pattern so the test stays quick.
    #[test]
    fn an_8k_map_loads_reduced_to_the_renderer_size() {
        use exr::prelude::*;
        let dir = tempfile::tempdir().unwrap();
        let (width, height) = (8192, 4096);
        let channels = SpecificChannels::rgb(|pos: Vec2<usize>| {
            let v = if (pos.x() / 8 + pos.y() / 8).is_multiple_of(2) {
                2.0f32
            } else {
                0.0
            };
            (v, 0.5f32, f32::from((pos.y() < 8) as u8))
        });
        let mut layer = Layer::new(
            (width, height),
            LayerAttributes::default(),
            Encoding::UNCOMPRESSED,
            channels,
        );
        layer.encoding.line_order = LineOrder::Increasing;
        Image::from_layer(layer)
            .write()
            .to_file(dir.path().join("big.exr"))
            .unwrap();
        let library = EnvironmentLibrary::from_folder(dir.path()).unwrap();
        let env = library.get(0).unwrap();
        assert_eq!(
            (env.map.width, env.map.height),
            super::super::ENVIRONMENT_SIZE
        );
        assert_eq!(env.clamped_texels, 0);
        // Each output texel averages one 8x8 checker cell: 2 or 0 in red; the top row's blue is 1.
        assert_eq!(env.map.texels[0], [2.0, 0.5, 1.0]);
        assert_eq!(env.map.texels[1], [0.0, 0.5, 1.0]);
        assert_eq!(env.map.texels[1024 * 300 + 7], [0.0, 0.5, 0.0]);
    }
}
