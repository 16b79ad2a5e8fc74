//! A writer for the one EXR layout the dataset ships: a single FLOAT channel, RLE compression,
//! one scan line per block, increasing line order.
//!
//! It exists to save CPU: the `exr` crate's general writer spent about 4 ms per sample (two
//! 512x512 images) converting, splitting, predicting and copying each block through several
//! buffers (`perf`: `pack_rle_tokens`, `separate_bytes_fragments`, `samples_to_differences` and
//! memmoves). This writer does the same work in one pass per block into the output buffer, and
//! its bytes are identical to those `exr` 1.74 writes for this layout (tests below compare the
//! two), so records' hashes and every reader are unaffected. Reading stays with the `exr` crate.
//!
//! The layout follows the OpenEXR file format ("The OpenEXR File Layout", openexr.com) with the
//! header attributes, in the order, that `exr` 1.74 writes them (`meta/header.rs`,
//! `all_named_attributes`).

use exr::error::Error;

/// OpenEXR's magic number.
const MAGIC: [u8; 4] = [0x76, 0x2f, 0x31, 0x01];
/// File format version 2; bit 10 marks names longer than 31 bytes, the other flags stay clear
/// for a single-part scan-line file.
const VERSION: u32 = 2;
const LONG_NAMES_FLAG: u32 = 1 << 10;
/// `compression` attribute values.
const RLE_COMPRESSION: u8 = 1;
/// `lineOrder` attribute value.
const INCREASING_Y: u8 = 0;
/// `chlist` pixel type of 32-bit floats.
const PIXEL_TYPE_FLOAT: i32 = 2;
/// The longest run RLE stores in one token (a count byte of 127 means 128 copies), the
/// longest literal, and the shortest run worth a run token.
const MAX_RUN: usize = 128;
const MAX_LITERAL: usize = 127;
const MIN_RUN: usize = 3;

/// The EXR file of `values` (`width * height` samples, rows top to bottom) as one FLOAT
/// channel named `channel`, RLE compressed. `channel` is an ASCII name of 1 to 255 bytes.
///
/// # Errors
/// A zero width, an image too large for the format's 32-bit sizes, or a channel name that is
/// empty, too long or not ASCII.
pub(crate) fn encode_rle_f32_channel(
    values: &[f32],
    width: u32,
    height: u32,
    channel: &str,
) -> Result<Vec<u8>, Error> {
    debug_assert_eq!(values.len(), width as usize * height as usize);
    // `exr` refuses 0x0 with this error and panics on other zero widths; a zero height gives a
    // file without blocks, as there.
    if width == 0 {
        return Err(Error::Invalid("empty data window".into()));
    }
    let line_bytes = width as usize * 4;
    let (Ok(max_x), Ok(max_y), Ok(_)) = (
        i32::try_from(width - 1),
        i32::try_from(i64::from(height) - 1),
        i32::try_from(line_bytes),
    ) else {
        return Err(Error::Invalid("data window too large".into()));
    };
    if channel.is_empty() || channel.len() > 255 || !channel.is_ascii() {
        return Err(Error::Invalid(
            "channel name must be 1 to 255 ASCII bytes".into(),
        ));
    }

    let mut out = Vec::with_capacity(
        512 + height as usize * (8 + 8 + line_bytes) + line_bytes / MAX_LITERAL + 2,
    );
    write_header(&mut out, channel, max_x, max_y, height);
    let table_start = out.len();
    out.resize(table_start + height as usize * 8, 0);

    let mut predicted = vec![0; line_bytes];
    for (y, row) in values.chunks_exact(width as usize).enumerate() {
        let offset = out.len() as u64;
        out[table_start + y * 8..][..8].copy_from_slice(&offset.to_le_bytes());
        out.extend_from_slice(&(y as i32).to_le_bytes());
        let size_at = out.len();
        out.extend_from_slice(&[0; 4]);
        predict(row, &mut predicted);
        pack_runs(&predicted, &mut out);
        // A block whose RLE is not smaller than its samples is stored uncompressed, as `exr`
        // and OpenEXR do; readers tell the two apart by the size.
        if out.len() - (size_at + 4) >= line_bytes {
            out.truncate(size_at + 4);
            out.extend(row.iter().flat_map(|v| v.to_le_bytes()));
        }
        let size = (out.len() - (size_at + 4)) as u32;
        out[size_at..size_at + 4].copy_from_slice(&size.to_le_bytes());
    }
    Ok(out)
}

/// Magic number, version and the header attributes, in `exr` 1.74's order, with the display
/// window equal to the data window and the default aspect ratio and screen window.
fn write_header(out: &mut Vec<u8>, channel: &str, max_x: i32, max_y: i32, height: u32) {
    let window = [0, 0, max_x, max_y];
    let flags = if channel.len() > 31 {
        LONG_NAMES_FLAG
    } else {
        0
    };
    out.extend_from_slice(&MAGIC);
    out.extend_from_slice(&(VERSION | flags).to_le_bytes());

    attribute(out, "chunkCount", "int", &(height as i32).to_le_bytes());
    let mut channels = Vec::with_capacity(channel.len() + 18);
    channels.extend_from_slice(channel.as_bytes());
    channels.push(0);
    channels.extend_from_slice(&PIXEL_TYPE_FLOAT.to_le_bytes());
    // pLinear 0 (`exr` guesses perceptual for Y and Z), three reserved bytes, sampling 1x1.
    channels.extend_from_slice(&[0; 4]);
    channels.extend_from_slice(&1i32.to_le_bytes());
    channels.extend_from_slice(&1i32.to_le_bytes());
    channels.push(0);
    attribute(out, "channels", "chlist", &channels);
    attribute(out, "compression", "compression", &[RLE_COMPRESSION]);
    attribute(out, "lineOrder", "lineOrder", &[INCREASING_Y]);
    attribute(out, "displayWindow", "box2i", &le_bytes(window));
    attribute(out, "pixelAspectRatio", "float", &1f32.to_le_bytes());
    attribute(out, "screenWindowCenter", "v2f", &[0; 8]);
    attribute(out, "screenWindowWidth", "float", &1f32.to_le_bytes());
    attribute(out, "dataWindow", "box2i", &le_bytes(window));
    attribute(out, "type", "string", b"scanlineimage");
    out.push(0);
}

fn attribute(out: &mut Vec<u8>, name: &str, kind: &str, value: &[u8]) {
    for text in [name, kind] {
        out.extend_from_slice(text.as_bytes());
        out.push(0);
    }
    out.extend_from_slice(&(value.len() as i32).to_le_bytes());
    out.extend_from_slice(value);
}

fn le_bytes(values: [i32; 4]) -> [u8; 16] {
    let mut bytes = [0; 16];
    for (slot, v) in bytes.chunks_exact_mut(4).zip(values) {
        slot.copy_from_slice(&v.to_le_bytes());
    }
    bytes
}

/// OpenEXR's RLE preprocessing of one block: the little-endian bytes split into the even-indexed
/// half followed by the odd-indexed half, then each byte replaced by its difference to the one
/// before plus 128 (mod 256; the first byte is kept). `predicted` holds `row.len() * 4` bytes.
fn predict(row: &[f32], predicted: &mut [u8]) {
    let (even, odd) = predicted.split_at_mut(row.len() * 2);
    for ((e, o), v) in even
        .chunks_exact_mut(2)
        .zip(odd.chunks_exact_mut(2))
        .zip(row)
    {
        let [b0, b1, b2, b3] = v.to_le_bytes();
        e.copy_from_slice(&[b0, b2]);
        o.copy_from_slice(&[b1, b3]);
    }
    // A previous byte of 128 keeps the first byte as it is.
    let mut previous = 128u8;
    for byte in predicted {
        let current = *byte;
        *byte = current.wrapping_sub(previous).wrapping_add(128);
        previous = current;
    }
}

/// OpenEXR's run-length tokens of `data`, appended to `out`: a run of `n` (3 to 128) equal bytes
/// is the count byte `n - 1` and the byte; up to 127 other bytes are the count byte `-len` and
/// the bytes. A literal ends where a run of 3 begins; the choices are those of `exr` 1.74 and
/// OpenEXR's `rleCompress`, so the tokens are the same.
fn pack_runs(data: &[u8], out: &mut Vec<u8>) {
    let n = data.len();
    let mut start = 0;
    while start < n {
        let first = data[start];
        let longest = (n - start).min(MAX_RUN);
        let run = 1 + data[start + 1..start + longest]
            .iter()
            .take_while(|&&b| b == first)
            .count();
        if run >= MIN_RUN {
            out.extend_from_slice(&[(run - 1) as u8, first]);
            start += run;
            continue;
        }
        let mut end = start + run;
        while end < n
            && end - start < MAX_LITERAL
            && !(end + 2 < n && data[end] == data[end + 1] && data[end] == data[end + 2])
        {
            end += 1;
        }
        out.push((end - start).wrapping_neg() as u8);
        out.extend_from_slice(&data[start..end]);
        start = end;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::files::{decode_exr_channel, encode_exr_channel_with};

    /// `exr`'s own writer, the reference.
    fn reference(values: &[f32], width: u32, height: u32, channel: &'static str) -> Vec<u8> {
        encode_exr_channel_with(
            values,
            width,
            height,
            channel,
            exr::compression::Compression::RLE,
        )
        .unwrap()
    }

    /// A small xorshift generator: reproducible images without a dependency.
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> u32 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            (self.0 >> 32) as u32
        }
    }

    /// Images that exercise the literal, run and uncompressed cases: random bits, constants,
    /// special values, long runs broken by noise, depth-like ramps and byte patterns built to
    /// hit runs of exactly 2, 3, 127, 128 and 129 bytes after prediction.
    fn images(width: u32, height: u32, rng: &mut Rng) -> Vec<(&'static str, Vec<f32>)> {
        let n = (width * height) as usize;
        let specials = [
            0.0,
            -0.0,
            f32::NAN,
            -f32::NAN,
            f32::from_bits(0x7fc0_1234),
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::MIN_POSITIVE,
            f32::from_bits(1),
            f32::MAX,
        ];
        let mut run_lengths = [2usize, 3, 4, 31, 32, 33, 127, 128, 129, 1000]
            .iter()
            .cycle();
        let mut runs = Vec::with_capacity(n);
        while runs.len() < n {
            let value = f32::from_bits(rng.next() & 0xff00_00ff);
            let len = *run_lengths.next().unwrap();
            runs.extend(std::iter::repeat_n(value, len.min(n - runs.len())));
        }
        vec![
            (
                "random",
                (0..n).map(|_| f32::from_bits(rng.next())).collect(),
            ),
            ("zero", vec![0.0; n]),
            ("constant", vec![3.25; n]),
            ("nan", vec![f32::NAN; n]),
            (
                "specials",
                (0..n).map(|i| specials[i % specials.len()]).collect(),
            ),
            (
                "specials random",
                (0..n)
                    .map(|_| specials[rng.next() as usize % specials.len()])
                    .collect(),
            ),
            ("runs", runs),
            (
                "depth",
                (0..n)
                    .map(|i| {
                        let (x, y) = ((i as u32 % width) as f32, (i as u32 / width) as f32);
                        if (x - 20.0).powi(2) + (y - 10.0).powi(2) < 150.0 {
                            2.5 + 0.001 * x + 0.0003 * y
                        } else {
                            0.0
                        }
                    })
                    .collect(),
            ),
            (
                "sparse",
                (0..n)
                    .map(|_| {
                        if rng.next().is_multiple_of(50) {
                            rng.next() as f32
                        } else {
                            1.0
                        }
                    })
                    .collect(),
            ),
        ]
    }

    #[test]
    fn bytes_are_those_of_the_exr_crates_writer() {
        let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
        let mut sizes: Vec<(u32, u32)> = [1, 2, 3, 127, 128, 129, 512]
            .iter()
            .flat_map(|&w| (1..=3).chain([512]).map(move |h| (w, h)))
            .collect();
        sizes.extend([(37, 41), (1, 0), (3, 0)]);
        let mut cases = 0;
        for (width, height) in sizes {
            for (name, values) in images(width, height, &mut rng) {
                for channel in ["Z", "Y"] {
                    let ours = encode_rle_f32_channel(&values, width, height, channel).unwrap();
                    // exr 1.74's writer trips its own debug assertion on an empty image (its
                    // offset table is then empty), so the empty cases are compared in release
                    // builds, as CI runs the tests.
                    if height == 0 && cfg!(debug_assertions) {
                        cases += 1;
                        continue;
                    }
                    assert!(
                        ours == reference(&values, width, height, channel),
                        "{name} {width}x{height} {channel}: bytes differ from exr's"
                    );
                    cases += 1;
                }
            }
        }
        assert_eq!(cases, 31 * 9 * 2);
    }

    #[test]
    fn round_trips_the_exact_bits_through_exrs_reader() {
        let mut rng = Rng(7);
        for (width, height) in [(1, 1), (3, 2), (129, 3), (64, 64)] {
            for (name, values) in images(width, height, &mut rng) {
                let bytes = encode_rle_f32_channel(&values, width, height, "Z").unwrap();
                let read = decode_exr_channel(&bytes).unwrap();
                assert_eq!(
                    (read.name.as_str(), read.width, read.height),
                    ("Z", width as usize, height as usize)
                );
                let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&read.values), bits(&values), "{name} {width}x{height}");
            }
        }
    }

    /// Runs and literals at their length limits, checked token by token.
    #[test]
    fn rle_tokens_at_the_length_limits() {
        let tokens = |data: &[u8]| {
            let mut out = Vec::new();
            pack_runs(data, &mut out);
            out
        };
        assert_eq!(tokens(&[]), [] as [u8; 0]);
        assert_eq!(tokens(&[5]), [0xff, 5]);
        assert_eq!(tokens(&[5, 5]), [0xfe, 5, 5]);
        assert_eq!(tokens(&[5, 5, 5]), [2, 5]);
        assert_eq!(tokens(&[1, 5, 5, 5]), [0xff, 1, 2, 5]);
        assert_eq!(tokens(&[1, 5, 5, 2]), [0xfc, 1, 5, 5, 2]);
        assert_eq!(tokens(&[7; 128]), [127, 7]);
        assert_eq!(tokens(&[7; 129]), [127, 7, 0xff, 7]);
        assert_eq!(tokens(&[7; 131]), [127, 7, 2, 7]);
        let literal: Vec<u8> = (0..=127).collect();
        let mut expected = vec![0x81];
        expected.extend(0..127);
        expected.extend([0xff, 127]);
        assert_eq!(tokens(&literal), expected);
    }

    #[test]
    fn degenerate_inputs_are_errors() {
        let message = |w, h| {
            encode_rle_f32_channel(&[], w, h, "Z")
                .unwrap_err()
                .to_string()
        };
        assert_eq!(message(0, 0), "invalid: empty data window");
        assert_eq!(message(0, 3), "invalid: empty data window");
        assert!(encode_rle_f32_channel(&[1.0], 1, 1, "").is_err());
    }
}
