//! Encoders for the contract's image files, hashing, and atomic writes.
//!
//! Everything is encoded in memory first: the bytes are hashed for the record and written to a
//! temporary name that is renamed into place, so a crash never leaves a truncated file under a final
//! name, and a file's sha256 in the record always describes exactly what was renamed.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

use image::ImageEncoder;
use sha2::{Digest, Sha256};

/// Errors from encoding or writing a dataset file.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FileError {
    /// A buffer's length does not match the image size it was given with.
    #[error("{what}: expected {expected} values for a {width}x{height} image, found {found}")]
    SizeMismatch {
        what: &'static str,
        width: u32,
        height: u32,
        expected: usize,
        found: usize,
    },
    /// A mask holds a value other than 0 and 255 (the contract's mask is never antialiased).
    #[error(
        "{what}: expected only 0 and 255, found {found} at pixel ({col}, {row}) of a {width}x{height} image"
    )]
    NotBinary {
        what: &'static str,
        width: u32,
        height: u32,
        col: u32,
        row: u32,
        found: u8,
    },
    /// The PNG encoder failed.
    #[error("encoding {what}: {source}")]
    Png {
        what: &'static str,
        source: png::EncodingError,
    },
    /// The JPEG encoder failed.
    #[error("encoding {what}: {source}")]
    Image {
        what: &'static str,
        source: image::ImageError,
    },
    /// The EXR encoder failed.
    #[error("encoding {what} EXR: {source}")]
    Exr {
        what: &'static str,
        source: exr::error::Error,
    },
    /// Writing, syncing or renaming the file failed (full disk, read-only directory, ...).
    #[error("writing {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
}

fn check_len(
    what: &'static str,
    width: u32,
    height: u32,
    per_px: usize,
    found: usize,
) -> Result<(), FileError> {
    let expected = width as usize * height as usize * per_px;
    if expected == found {
        Ok(())
    } else {
        Err(FileError::SizeMismatch {
            what,
            width,
            height,
            expected,
            found,
        })
    }
}

/// An 8- or 16-bit PNG of `samples` in `color` (16-bit samples big-endian, as the file stores
/// them).
///
/// Settings chosen by measurement on rendered 512x512 frames (`docs/PERFORMANCE.md`, "CPU
/// stages"): fdeflate's fast deflate with the Paeth filter gives the smallest files of the fast
/// path (as small as adaptive filtering, in less time); zlib's levels save 10-20% of the bytes
/// for 4 to 30 times the time. The png crate is called directly, without `image`'s encoder, so
/// 16-bit samples are written big-endian once instead of being built native-endian and then
/// copied byte-swapped; the bytes are the same.
fn encode_png(
    what: &'static str,
    samples: &[u8],
    width: u32,
    height: u32,
    color: png::ColorType,
    depth: png::BitDepth,
) -> Result<Vec<u8>, FileError> {
    let png_err = |source| FileError::Png { what, source };
    let mut out = Vec::new();
    let mut encoder = png::Encoder::new(&mut out, width, height);
    encoder.set_color(color);
    encoder.set_depth(depth);
    encoder.set_compression(png::Compression::Fast);
    encoder.set_filter(png::Filter::Paeth);
    let mut writer = encoder.write_header().map_err(png_err)?;
    writer.write_image_data(samples).map_err(png_err)?;
    writer.finish().map_err(png_err)?;
    Ok(out)
}

/// 8-bit sRGB RGB PNG from `width * height * 3` bytes.
pub fn encode_rgb_png(rgb: &[u8], width: u32, height: u32) -> Result<Vec<u8>, FileError> {
    check_len("rgb", width, height, 3, rgb.len())?;
    encode_png(
        "rgb png",
        rgb,
        width,
        height,
        png::ColorType::Rgb,
        png::BitDepth::Eight,
    )
}

/// Baseline JPEG RGB, for recipes that ask for smaller RGB files.
pub fn encode_rgb_jpeg(
    rgb: &[u8],
    width: u32,
    height: u32,
    quality: u8,
) -> Result<Vec<u8>, FileError> {
    check_len("rgb", width, height, 3, rgb.len())?;
    let mut out = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, quality)
        .write_image(rgb, width, height, image::ExtendedColorType::Rgb8)
        .map_err(|source| FileError::Image {
            what: "rgb jpeg",
            source,
        })?;
    Ok(out)
}

/// 16-bit RGB PNG of the contract's IUV image: R = part index, G = round(U * 65535),
/// B = round(V * 65535), all zero on background (part 0).
pub fn encode_iuv_png(
    part: &[u8],
    uv: &[[f32; 2]],
    width: u32,
    height: u32,
) -> Result<Vec<u8>, FileError> {
    check_len("iuv part", width, height, 1, part.len())?;
    check_len("iuv uv", width, height, 1, uv.len())?;
    let mut samples = vec![0u8; part.len() * 6];
    for ((pixel, &p), &[u, v]) in samples.chunks_exact_mut(6).zip(part).zip(uv) {
        // Background stays all zero even where its UV slot holds values.
        if p != 0 {
            pixel[0..2].copy_from_slice(&u16::from(p).to_be_bytes());
            pixel[2..4].copy_from_slice(&quantize_unit(u).to_be_bytes());
            pixel[4..6].copy_from_slice(&quantize_unit(v).to_be_bytes());
        }
    }
    encode_png(
        "iuv png",
        &samples,
        width,
        height,
        png::ColorType::Rgb,
        png::BitDepth::Sixteen,
    )
}

/// 8-bit greyscale PNG of the person mask, `width * height` bytes of 0 or 255, written as given
/// (any other value is an error: the contract's mask is binary, never antialiased).
pub fn encode_mask_png(mask: &[u8], width: u32, height: u32) -> Result<Vec<u8>, FileError> {
    check_len("mask", width, height, 1, mask.len())?;
    // One branch-free pass the compiler vectorises; the position is looked up only on failure.
    if !mask
        .iter()
        .fold(true, |ok, &v| ok & ((v == 0) | (v == 255)))
    {
        let index = mask
            .iter()
            .position(|&v| v != 0 && v != 255)
            .expect("the fold found a value other than 0 and 255");
        return Err(FileError::NotBinary {
            what: "mask",
            width,
            height,
            col: (index % width as usize) as u32,
            row: (index / width as usize) as u32,
            found: mask[index],
        });
    }
    encode_png(
        "mask png",
        mask,
        width,
        height,
        png::ColorType::Grayscale,
        png::BitDepth::Eight,
    )
}

/// `round(x * 65535)` for x in [0, 1], halves away from zero; values outside are clamped (UVs can
/// overshoot by round-off) and NaN gives 0.
///
/// The f32 product is rounded by adding 0.5 in f64, where the sum is exact, and truncating: the
/// same value as `f32::round`, which x86-64's baseline has no instruction for (it calls libm's
/// `roundf`: a sixth of the quantising loop's samples in `perf`).
pub fn quantize_unit(x: f32) -> u16 {
    let scaled = x.clamp(0.0, 1.0) * 65535.0;
    (f64::from(scaled) + 0.5) as u16
}

/// Single-channel float32 EXR (`channel` is "Z" for depth, "Y" for distortion).
///
/// Scan lines in increasing order and single-threaded compression keep the bytes deterministic;
/// the generator parallelises across samples instead. RLE (lossless, read by every OpenEXR
/// reader) was chosen by measurement on rendered 512x512 depth and distortion images
/// (`docs/PERFORMANCE.md`): 2.0 ms and 156 KiB per image against ZIP16's 6.7 ms and 133 KiB, so
/// the two EXRs of a sample cost 9 ms less CPU for 17% more bytes.
///
/// The file is written by this crate's own writer for the layout (`exr_writer.rs`), whose
/// bytes are those of the `exr` crate's writer ([`encode_exr_channel_with`] with RLE) in less
/// time.
pub fn encode_exr_channel(
    values: &[f32],
    width: u32,
    height: u32,
    channel: &'static str,
) -> Result<Vec<u8>, FileError> {
    check_len(channel, width, height, 1, values.len())?;
    crate::exr_writer::encode_rle_f32_channel(values, width, height, channel).map_err(|source| {
        FileError::Exr {
            what: channel,
            source,
        }
    })
}

/// [`encode_exr_channel`]'s file written by the `exr` crate, with any lossless compression: for
/// measuring the alternatives (`examples/encoders.rs`), and with RLE the reference the shipped
/// writer's bytes are tested against.
pub fn encode_exr_channel_with(
    values: &[f32],
    width: u32,
    height: u32,
    channel: &'static str,
    compression: exr::compression::Compression,
) -> Result<Vec<u8>, FileError> {
    use exr::prelude::*;
    check_len(channel, width, height, 1, values.len())?;
    let encoding = Encoding {
        compression,
        blocks: Blocks::ScanLines,
        line_order: LineOrder::Increasing,
    };
    let channels = AnyChannels::sort(SmallVec::from_vec(vec![AnyChannel::new(
        channel,
        FlatSamples::F32(values.to_vec()),
    )]));
    let layer = Layer::new(
        (width as usize, height as usize),
        LayerAttributes::default(),
        encoding,
        channels,
    );
    let mut out = std::io::Cursor::new(Vec::new());
    Image::from_layer(layer)
        .write()
        .non_parallel()
        .to_buffered(&mut out)
        .map_err(|source| FileError::Exr {
            what: channel,
            source,
        })?;
    Ok(out.into_inner())
}

/// The one float32 channel of an EXR in [`encode_exr_channel`]'s layout, as read back.
#[derive(Debug, Clone, PartialEq)]
pub struct ExrChannel {
    pub name: String,
    pub width: usize,
    pub height: usize,
    /// Row-major, `width * height` values, bit for bit as stored.
    pub values: Vec<f32>,
}

/// Why an EXR is not a single float32 channel.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ExrReadError {
    /// The `exr` crate could not read the file.
    #[error("undecodable EXR: {0}")]
    Undecodable(#[from] exr::error::Error),
    /// The file is an EXR, but not one layer holding one float32 channel.
    #[error("expected one layer with one float32 channel, found {found}")]
    Layout { found: String },
}

/// Reads an EXR in [`encode_exr_channel`]'s layout back through the `exr` crate: every reader
/// of our depth and distortion files (export, the tests, the encoder measurements) goes through
/// here, and checks the size and channel name it expects against the result. The checker alone
/// reads them with its own code (`pdhuman_check::files`), so that it depends on nothing of the
/// writer's side.
pub fn decode_exr_channel(bytes: &[u8]) -> Result<ExrChannel, ExrReadError> {
    use exr::prelude::*;
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .all_layers()
        .all_attributes()
        .from_buffered(std::io::Cursor::new(bytes))?;
    let layout = |found: String| ExrReadError::Layout { found };
    let mut layers = image.layer_data;
    if layers.len() != 1 {
        return Err(layout(format!("{} layers", layers.len())));
    }
    let layer = layers.remove(0);
    let mut channels = layer.channel_data.list;
    if channels.len() != 1 {
        let names: Vec<String> = channels.iter().map(|c| c.name.to_string()).collect();
        return Err(layout(format!("channels {names:?}")));
    }
    // Taken, not copied: export reads every depth and distortion file of a dataset.
    let channel = channels.remove(0);
    let values = match channel.sample_data {
        FlatSamples::F32(values) => values,
        FlatSamples::F16(_) => return Err(layout("float16 samples".into())),
        FlatSamples::U32(_) => return Err(layout("uint32 samples".into())),
    };
    Ok(ExrChannel {
        name: channel.name.to_string(),
        width: layer.size.x(),
        height: layer.size.y(),
        values,
    })
}

/// Lower-case hex SHA-256 of `bytes`.
pub fn sha256_hex(bytes: &[u8]) -> String {
    hex::encode(Sha256::digest(bytes))
}

/// Writes `bytes` to `path` through a temporary sibling and a rename, after an fsync, so `path`
/// either holds the complete new content or is untouched. Creates missing parent directories.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), FileError> {
    stage(path, bytes)?.commit()?;
    sync_parent(path)
}

/// [`write_atomic`] for content produced piece by piece: `write` fills the temporary file,
/// which then replaces `path`, or is removed if `write` fails.
pub fn write_atomic_with(
    path: &Path,
    write: impl FnOnce(&mut fs::File) -> std::io::Result<()>,
) -> Result<(), FileError> {
    stage_with(path, write)?.commit()?;
    sync_parent(path)
}

/// fsyncs a directory. A rename is durable only once the directory entry it changed is on disk,
/// so whoever records a renamed file as done syncs its directory first.
pub fn sync_directory(dir: &Path) -> Result<(), FileError> {
    fs::File::open(dir)
        .and_then(|d| d.sync_all())
        .map_err(|source| FileError::Io {
            path: dir.to_path_buf(),
            source,
        })
}

fn sync_parent(path: &Path) -> Result<(), FileError> {
    match path.parent() {
        Some(parent) if !parent.as_os_str().is_empty() => sync_directory(parent),
        _ => sync_directory(Path::new(".")),
    }
}

/// The first half of [`write_atomic`]: `bytes` written under the temporary name, not yet
/// durable or in place. The generator stages files on its worker threads, which keeps them
/// busy encoding, and commits them on a thread that has nothing else to do while fsync waits.
pub fn stage(path: &Path, bytes: &[u8]) -> Result<StagedFile, FileError> {
    stage_with(path, |file| file.write_all(bytes))
}

fn stage_with(
    path: &Path,
    write: impl FnOnce(&mut fs::File) -> std::io::Result<()>,
) -> Result<StagedFile, FileError> {
    let io = |source| FileError::Io {
        path: path.to_path_buf(),
        source,
    };
    if let Some(parent) = path.parent() {
        fs::create_dir_all(parent).map_err(io)?;
    }
    let tmp = temp_sibling(path);
    let file = fs::File::create(&tmp).map_err(io)?;
    let mut staged = StagedFile {
        file,
        tmp,
        path: path.to_path_buf(),
        committed: false,
    };
    // On error the staged file is dropped, which removes the temporary file.
    write(&mut staged.file).map_err(io)?;
    Ok(staged)
}

/// A file written under its temporary name by [`stage`]. [`StagedFile::commit`] makes it durable
/// and moves it into place; dropped uncommitted (an error elsewhere in its batch), it removes
/// its temporary file.
#[derive(Debug)]
pub struct StagedFile {
    file: fs::File,
    tmp: PathBuf,
    path: PathBuf,
    committed: bool,
}

impl StagedFile {
    /// The final path the file is renamed to on commit.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// fsync, then rename over the final path: afterwards the final path holds the complete
    /// content, even across a crash.
    pub fn commit(mut self) -> Result<(), FileError> {
        let result = self
            .file
            .sync_data()
            .and_then(|()| fs::rename(&self.tmp, &self.path));
        self.committed = result.is_ok();
        result.map_err(|source| FileError::Io {
            path: self.path.clone(),
            source,
        })
    }
}

impl Drop for StagedFile {
    fn drop(&mut self) {
        if !self.committed {
            // Best effort: a leftover temp file is harmless (resume ignores it) but untidy.
            let _ = fs::remove_file(&self.tmp);
        }
    }
}

/// Whether `path` is a temporary file of [`write_atomic`].
pub fn is_temp_file(path: &Path) -> bool {
    path.file_name()
        .and_then(|n| n.to_str())
        .is_some_and(|n| n.starts_with('.') && n.ends_with(".tmp"))
}

/// `dir/name` → `dir/.name.tmp`: hidden, and never matching a final file name.
fn temp_sibling(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.tmp"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rgb_png_round_trips_through_the_image_crate() {
        let (w, h) = (5, 3);
        let rgb: Vec<u8> = (0..w * h * 3).map(|i| (i * 7 % 256) as u8).collect();
        let png = encode_rgb_png(&rgb, w, h).unwrap();
        let decoded = image::load_from_memory(&png).unwrap();
        assert_eq!(decoded.color(), image::ColorType::Rgb8);
        assert_eq!(decoded.into_rgb8().into_raw(), rgb);
    }

    #[test]
    fn iuv_png_is_16_bit_with_the_contract_channels() {
        let (w, h) = (2, 2);
        let part = [0u8, 3, 24, 1];
        let uv = [[0.3, 0.7], [0.0, 1.0], [0.5, 0.25], [1.0, 0.0]];
        let png = encode_iuv_png(&part, &uv, w, h).unwrap();
        let decoded = image::load_from_memory(&png).unwrap();
        assert_eq!(decoded.color(), image::ColorType::Rgb16);
        let px = decoded.into_rgb16().into_raw();
        // Background is all zero even though its UV slot held values.
        assert_eq!(&px[0..3], &[0, 0, 0]);
        assert_eq!(&px[3..6], &[3, 0, 65535]);
        assert_eq!(&px[6..9], &[24, 32768, 16384]); // round(0.5*65535) = 32768, round(0.25*65535) = 16384
        assert_eq!(&px[9..12], &[1, 65535, 0]);
    }

    /// The PNG encoder before the png crate was called directly: `image`'s, fed native-endian
    /// samples, which it byte-swaps. The files must not change.
    fn png_via_image(samples: &[u8], w: u32, h: u32, color: image::ExtendedColorType) -> Vec<u8> {
        use image::codecs::png::{CompressionType, FilterType, PngEncoder};
        let mut out = Vec::new();
        PngEncoder::new_with_quality(&mut out, CompressionType::Fast, FilterType::Paeth)
            .write_image(samples, w, h, color)
            .unwrap();
        out
    }

    /// A 64x48 frame with a body-like blob of parts and smooth UVs around a background, and
    /// UVs that overshoot [0, 1] by round-off.
    fn iuv_frame() -> (u32, u32, Vec<u8>, Vec<[f32; 2]>) {
        let (w, h) = (64u32, 48u32);
        let mut part = Vec::new();
        let mut uv = Vec::new();
        for y in 0..h {
            for x in 0..w {
                let inside = (x as i32 - 30).pow(2) + (y as i32 - 22).pow(2) < 400;
                part.push(if inside {
                    (1 + (x / 5 + y / 7) % 24) as u8
                } else {
                    0
                });
                let u = x as f32 / (w - 1) as f32 * 1.0000002 - 1e-7;
                uv.push([u, (y * 37 % 101) as f32 / 100.0]);
            }
        }
        (w, h, part, uv)
    }

    #[test]
    fn png_bytes_are_those_of_the_image_crates_encoder() {
        let (w, h, part, uv) = iuv_frame();
        let native: Vec<u8> = part
            .iter()
            .zip(&uv)
            .flat_map(|(&p, &[u, v])| {
                let (g, b) = if p == 0 {
                    (0, 0)
                } else {
                    (quantize_unit(u), quantize_unit(v))
                };
                [u16::from(p), g, b].into_iter().flat_map(u16::to_ne_bytes)
            })
            .collect();
        assert_eq!(
            encode_iuv_png(&part, &uv, w, h).unwrap(),
            png_via_image(&native, w, h, image::ExtendedColorType::Rgb16)
        );
        let rgb: Vec<u8> = (0..w * h * 3)
            .map(|i| (i / 3 % 61 + i % 3 * 40) as u8)
            .collect();
        assert_eq!(
            encode_rgb_png(&rgb, w, h).unwrap(),
            png_via_image(&rgb, w, h, image::ExtendedColorType::Rgb8)
        );
    }

    #[test]
    fn quantize_unit_rounds_exactly_as_f32_round() {
        let reference = |x: f32| (x.clamp(0.0, 1.0) * 65535.0).round() as u16;
        // Every f32 within 64 ulps of each rounding boundary (k + 0.5) / 65535, where adding
        // 0.5 in f32 would go wrong, then a sweep of [0, 1] and the values outside it.
        for k in 0..65535u32 {
            let boundary = ((f64::from(k) + 0.5) / 65535.0) as f32;
            for offset in -64i32..=64 {
                let x = f32::from_bits(boundary.to_bits().wrapping_add_signed(offset));
                assert_eq!(quantize_unit(x), reference(x), "{x:e}");
            }
        }
        for bits in (0..=1.0f32.to_bits()).step_by(97) {
            let x = f32::from_bits(bits);
            assert_eq!(quantize_unit(x), reference(x), "{x:e}");
        }
        for x in [
            -0.0,
            -1e-9,
            -3.0,
            1.0000001,
            7.0,
            f32::INFINITY,
            f32::NEG_INFINITY,
        ] {
            assert_eq!(quantize_unit(x), reference(x), "{x:e}");
        }
        assert_eq!(quantize_unit(f32::NAN), 0);
    }

    #[test]
    fn exr_round_trips_exact_floats_in_the_named_channel() {
        let (w, h) = (4, 3);
        let values: Vec<f32> = (0..12)
            .map(|i| {
                if i % 5 == 0 {
                    0.0
                } else {
                    1.0 / (i as f32 + 0.37)
                }
            })
            .collect();
        let bytes = encode_exr_channel(&values, w, h, "Z").unwrap();
        let read_back = decode_exr_channel(&bytes).unwrap();
        assert_eq!(
            read_back,
            ExrChannel {
                name: "Z".into(),
                width: 4,
                height: 3,
                values: values.clone(),
            }
        );
        // Deterministic bytes.
        assert_eq!(bytes, encode_exr_channel(&values, w, h, "Z").unwrap());
    }

    #[test]
    fn exrs_of_another_layout_are_refused_by_name() {
        use exr::prelude::*;
        let write = |image: Image<Layer<AnyChannels<FlatSamples>>>| {
            let mut out = std::io::Cursor::new(Vec::new());
            image.write().to_buffered(&mut out).unwrap();
            out.into_inner()
        };
        let layer = |channels: Vec<AnyChannel<FlatSamples>>| {
            Image::from_layer(Layer::new(
                (2, 1),
                LayerAttributes::default(),
                Encoding::UNCOMPRESSED,
                AnyChannels::sort(SmallVec::from_vec(channels)),
            ))
        };
        let two = write(layer(vec![
            AnyChannel::new("Y", FlatSamples::F32(vec![1.0, 2.0])),
            AnyChannel::new("Z", FlatSamples::F32(vec![1.0, 2.0])),
        ]));
        let half = write(layer(vec![AnyChannel::new(
            "Z",
            FlatSamples::F16(vec![f16::ONE; 2]),
        )]));
        for (bytes, expected) in [
            (two, r#"channels ["Y", "Z"]"#),
            (half, "float16 samples"),
            (b"not an exr".to_vec(), "undecodable EXR"),
        ] {
            let message = decode_exr_channel(&bytes).unwrap_err().to_string();
            assert!(message.contains(expected), "{message}");
        }
    }

    #[test]
    fn mask_png_is_8_bit_grey_with_the_values_given() {
        let (w, h) = (4, 3);
        let mask: Vec<u8> = (0..w * h)
            .map(|i| if i % 3 == 1 { 255 } else { 0 })
            .collect();
        let png = encode_mask_png(&mask, w, h).unwrap();
        let decoded = image::load_from_memory(&png).unwrap();
        assert_eq!(decoded.color(), image::ColorType::L8);
        assert_eq!((decoded.width(), decoded.height()), (w, h));
        assert_eq!(decoded.into_luma8().into_raw(), mask);
        assert_eq!(
            png,
            png_via_image(&mask, w, h, image::ExtendedColorType::L8),
            "the same settings as the other PNGs"
        );
    }

    #[test]
    fn a_mask_value_other_than_0_and_255_is_refused_with_its_pixel() {
        let mut mask = vec![0u8; 6];
        mask[4] = 128;
        let err = encode_mask_png(&mask, 3, 2).unwrap_err().to_string();
        assert!(
            err.contains("found 128 at pixel (1, 1) of a 3x2 image"),
            "{err}"
        );
        let err = encode_mask_png(&[255; 5], 3, 2).unwrap_err().to_string();
        assert!(err.contains("expected 6"), "{err}");
    }

    #[test]
    fn size_mismatch_is_an_error_not_a_panic() {
        let err = encode_rgb_png(&[0; 5], 2, 2).unwrap_err();
        assert!(err.to_string().contains("expected 12"), "{err}");
    }

    #[test]
    fn write_atomic_replaces_content_and_leaves_no_temp_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("sub/a.bin");
        write_atomic(&path, b"first").unwrap();
        write_atomic(&path, b"second").unwrap();
        assert_eq!(fs::read(&path).unwrap(), b"second");
        let names: Vec<_> = fs::read_dir(path.parent().unwrap())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, vec![std::ffi::OsString::from("a.bin")]);
    }

    #[test]
    fn a_staged_file_appears_only_when_committed_and_vanishes_when_dropped() {
        let dir = tempfile::tempdir().unwrap();
        let names = || -> Vec<String> {
            let mut n: Vec<_> = fs::read_dir(dir.path())
                .unwrap()
                .map(|e| e.unwrap().file_name().into_string().unwrap())
                .collect();
            n.sort();
            n
        };
        let kept = dir.path().join("kept.bin");
        let staged = stage(&kept, b"kept").unwrap();
        let dropped = stage(&dir.path().join("dropped.bin"), b"dropped").unwrap();
        assert!(
            !kept.exists(),
            "a staged file is not in place before its commit"
        );
        assert_eq!(names(), [".dropped.bin.tmp", ".kept.bin.tmp"]);
        staged.commit().unwrap();
        drop(dropped);
        assert_eq!(names(), ["kept.bin"]);
        assert_eq!(fs::read(&kept).unwrap(), b"kept");
    }

    #[test]
    fn a_directory_syncs_and_a_missing_one_is_an_error_naming_it() {
        let dir = tempfile::tempdir().unwrap();
        sync_directory(dir.path()).unwrap();
        let missing = dir.path().join("gone");
        let err = sync_directory(&missing).unwrap_err().to_string();
        assert!(err.contains(&missing.display().to_string()), "{err}");
    }

    #[test]
    fn sha256_matches_a_known_digest() {
        // sha256("abc") from FIPS 180-2.
        assert_eq!(
            sha256_hex(b"abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
    }
}
