//! Re-encodes the images of a generated dataset with every lossless PNG and EXR setting, timing
//! each on one thread and reporting the mean file size, so the settings in `files.rs` can be
//! chosen on real frames: `cargo run --release -p pdhuman-format --example encoders -- DATASET [N]`
//! (the first N samples of the training split, default 16). Results in `docs/PERFORMANCE.md`.
//! The shipped EXR writer (`encode_exr_channel`, this crate's own) is timed beside the `exr`
//! crate's RLE writer, whose bytes it reproduces.

use std::error::Error;
use std::hint::black_box;
use std::path::Path;
use std::time::{Duration, Instant};

use exr::prelude::*;
use pdhuman_format::files::{
    decode_exr_channel, encode_exr_channel, encode_exr_channel_with, encode_iuv_png,
    encode_mask_png, encode_rgb_png, sha256_hex,
};
use png::{DeflateCompression, Filter};

/// One sample's decoded images.
struct Frames {
    width: u32,
    height: u32,
    rgb: Vec<u8>,
    /// The IUV image's 16-bit samples, big-endian as in the file.
    iuv_be: Vec<u8>,
    /// The part and UV buffers the renderer hands the IUV encoder, rebuilt from the IUV image.
    part: Vec<u8>,
    uv: Vec<[f32; 2]>,
    depth: Vec<f32>,
    distortion: Vec<f32>,
    /// The person mask, 0 and 255.
    mask: Vec<u8>,
}

fn main() -> std::result::Result<(), Box<dyn Error>> {
    let mut args = std::env::args().skip(1);
    let dataset = args.next().ok_or("usage: encoders DATASET [N]")?;
    let count: usize = args.next().map_or(Ok(16), |n| n.parse())?;
    let frames = (0..count)
        .map(|i| load(Path::new(&dataset), i))
        .collect::<std::result::Result<Vec<_>, _>>()?;
    println!("{count} samples of {dataset}; per image: fastest of 3 passes, mean size");

    let filters = [
        ("NoFilter", Filter::NoFilter),
        ("Sub", Filter::Sub),
        ("Up", Filter::Up),
        ("Avg", Filter::Avg),
        ("Paeth", Filter::Paeth),
        ("Adaptive", Filter::Adaptive),
    ];
    let deflates = [
        ("fdeflate", DeflateCompression::FdeflateUltraFast),
        ("zlib 1", DeflateCompression::Level(1)),
        ("zlib 6", DeflateCompression::Level(6)),
    ];
    println!(
        "{:<22} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9}",
        "PNG", "RGB8 ms", "RGB8 KiB", "IUV16 ms", "IUV16 KiB", "mask ms", "mask KiB"
    );
    for (deflate_name, deflate) in deflates {
        for (filter_name, filter) in filters {
            let encode =
                |data: &[u8], f: &Frames, color, depth| png(data, f, color, depth, deflate, filter);
            let rgb = measure(&frames, |f| {
                encode(&f.rgb, f, png::ColorType::Rgb, png::BitDepth::Eight)
            });
            let iuv = measure(&frames, |f| {
                encode(&f.iuv_be, f, png::ColorType::Rgb, png::BitDepth::Sixteen)
            });
            let mask = measure(&frames, |f| {
                encode(&f.mask, f, png::ColorType::Grayscale, png::BitDepth::Eight)
            });
            println!(
                "{:<22} {:>9.2} {:>9.0} {:>9.2} {:>9.0} {:>9.2} {:>9.1}",
                format!("{deflate_name}, {filter_name}"),
                rgb.0,
                rgb.1,
                iuv.0,
                iuv.1,
                mask.0,
                mask.1
            );
        }
    }

    println!(
        "{:<22} {:>9} {:>9} {:>9} {:>9}",
        "EXR float32", "depth ms", "depth KiB", "dist ms", "dist KiB"
    );
    let compressions = [
        ("uncompressed", Compression::Uncompressed),
        ("RLE", Compression::RLE),
        ("ZIP1", Compression::ZIP1),
        ("ZIP16", Compression::ZIP16),
        ("PIZ", Compression::PIZ),
    ];
    for (name, compression) in compressions {
        let depth = measure(&frames, |f| exr_file(&f.depth, f, compression, "Z"));
        let dist = measure(&frames, |f| exr_file(&f.distortion, f, compression, "Y"));
        println!(
            "{name:<22} {:>9.2} {:>9.0} {:>9.2} {:>9.0}",
            depth.0, depth.1, dist.0, dist.1
        );
    }

    // The shipped writer against the exr crate's RLE writer (same bytes), alternated so that
    // load from other jobs on the machine falls on both alike.
    println!(
        "{:<22} {:>9} {:>9} {:>9} {:>9}",
        "RLE writers", "depth ms", "depth KiB", "dist ms", "dist KiB"
    );
    for round in 1..=3 {
        for (name, shipped) in [("exr crate", false), ("files.rs", true)] {
            let encode = |values: &[f32], f: &Frames, channel| {
                if shipped {
                    encode_exr_channel(values, f.width, f.height, channel).unwrap()
                } else {
                    exr_file(values, f, Compression::RLE, channel)
                }
            };
            let depth = measure(&frames, |f| encode(&f.depth, f, "Z"));
            let dist = measure(&frames, |f| encode(&f.distortion, f, "Y"));
            println!(
                "{:<22} {:>9.2} {:>9.0} {:>9.2} {:>9.0}",
                format!("{name}, round {round}"),
                depth.0,
                depth.1,
                dist.0,
                dist.1
            );
        }
    }

    println!("the encoders in files.rs, from the generator's buffers:");
    type Encoder = fn(&Frames) -> Vec<u8>;
    let shipped: [(&str, Encoder); 4] = [
        ("RGB PNG", |f| {
            encode_rgb_png(&f.rgb, f.width, f.height).unwrap()
        }),
        ("IUV PNG (incl. quantising)", |f| {
            encode_iuv_png(&f.part, &f.uv, f.width, f.height).unwrap()
        }),
        ("mask PNG", |f| {
            encode_mask_png(&f.mask, f.width, f.height).unwrap()
        }),
        ("depth EXR", |f| {
            encode_exr_channel(&f.depth, f.width, f.height, "Z").unwrap()
        }),
    ];
    for (name, encode) in shipped {
        let (ms, kib) = measure(&frames, encode);
        println!("{name:<28} {ms:>7.2} ms {kib:>7.0} KiB");
    }
    let files: Vec<Vec<u8>> = frames
        .iter()
        .map(|f| encode_rgb_png(&f.rgb, f.width, f.height).unwrap())
        .collect();
    let bytes: usize = files.iter().map(Vec::len).sum();
    let started = Instant::now();
    for file in &files {
        black_box(sha256_hex(file));
    }
    let seconds = started.elapsed().as_secs_f64();
    println!(
        "sha256: {:.0} MB/s ({:.2} ms per MB)",
        bytes as f64 / seconds / 1e6,
        seconds * 1e3 / (bytes as f64 / 1e6)
    );
    Ok(())
}

/// Fastest of three passes over every frame, as ms per image, and the mean size in KiB.
fn measure(frames: &[Frames], encode: impl Fn(&Frames) -> Vec<u8>) -> (f64, f64) {
    let mut fastest = Duration::MAX;
    let mut bytes = 0;
    for _ in 0..3 {
        let started = Instant::now();
        bytes = frames
            .iter()
            .map(|f| black_box(encode(f)).len())
            .sum::<usize>();
        fastest = fastest.min(started.elapsed());
    }
    let n = frames.len() as f64;
    (fastest.as_secs_f64() * 1e3 / n, bytes as f64 / 1024.0 / n)
}

fn png(
    data: &[u8],
    f: &Frames,
    color: png::ColorType,
    depth: png::BitDepth,
    deflate: DeflateCompression,
    filter: Filter,
) -> Vec<u8> {
    let mut out = Vec::new();
    let mut encoder = png::Encoder::new(&mut out, f.width, f.height);
    encoder.set_color(color);
    encoder.set_depth(depth);
    encoder.set_deflate_compression(deflate);
    encoder.set_filter(filter);
    let mut writer = encoder.write_header().unwrap();
    writer.write_image_data(data).unwrap();
    writer.finish().unwrap();
    out
}

fn exr_file(
    values: &[f32],
    f: &Frames,
    compression: Compression,
    channel: &'static str,
) -> Vec<u8> {
    encode_exr_channel_with(values, f.width, f.height, channel, compression).unwrap()
}

fn iuv_buffers(iuv_be: &[u8]) -> (Vec<u8>, Vec<[f32; 2]>) {
    iuv_be
        .chunks_exact(6)
        .map(|px| {
            let value = |k: usize| u16::from_be_bytes([px[2 * k], px[2 * k + 1]]);
            (
                value(0) as u8,
                [f32::from(value(1)) / 65535.0, f32::from(value(2)) / 65535.0],
            )
        })
        .unzip()
}

fn load(dataset: &Path, index: usize) -> std::result::Result<Frames, Box<dyn Error>> {
    let images = dataset.join("images/train");
    let id = format!("{index:08}");
    let rgb = image::open(images.join(format!("rgb/{id}.png")))?.into_rgb8();
    let iuv = image::open(images.join(format!("iuv/{id}.png")))?.into_rgb16();
    let iuv_be: Vec<u8> = iuv.as_raw().iter().flat_map(|v| v.to_be_bytes()).collect();
    let (part, uv) = iuv_buffers(&iuv_be);
    Ok(Frames {
        width: rgb.width(),
        height: rgb.height(),
        rgb: rgb.into_raw(),
        iuv_be,
        part,
        uv,
        depth: read_exr(&images.join(format!("depth/{id}.exr")))?,
        distortion: read_exr(&images.join(format!("distortion/{id}.exr")))?,
        mask: image::open(images.join(format!("mask/{id}.png")))?
            .into_luma8()
            .into_raw(),
    })
}

fn read_exr(path: &Path) -> std::result::Result<Vec<f32>, Box<dyn Error>> {
    let read = decode_exr_channel(&std::fs::read(path)?)
        .map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(read.values)
}
