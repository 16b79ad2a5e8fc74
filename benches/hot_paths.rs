//! The generator's and the checker's hot CPU paths, timed with the standard library (no bench
//! framework): `cargo bench --bench hot_paths [-- FILTER]`. Each case runs for about a second
//! after a warm-up and prints the median and the fastest time per call. Uses the open body from
//! the cache, built from the anny wheel on first use exactly as `pdhuman` does.
//!
//! The images the encoders compress are the label images of the open body seen by the checker's
//! ray caster at 512x512, so their content compresses like real samples, not like noise.

use std::error::Error;
use std::hint::black_box;
use std::time::{Duration, Instant};

use pdhuman_body::{BodyModel, SmplParams};
use pdhuman_check::raycast::{Intrinsics, RayCaster};
use pdhuman_format::files::{encode_exr_channel, encode_iuv_png, encode_mask_png, encode_rgb_png};

/// A named hot path and the closure that runs it once.
type Case<'a> = (&'a str, Box<dyn FnMut() + 'a>);

const SIZE: u32 = 512;

fn main() -> Result<(), Box<dyn Error>> {
    // `cargo bench` passes `--bench`; anything else not starting with '-' filters the cases.
    let filter = std::env::args().skip(1).find(|a| !a.starts_with('-'));
    let cache = pdhuman_openbody::default_cache_dir();
    let body = pdhuman_openbody::ensure_open_body(&cache, None, &mut |s| eprintln!("{s}"))?;
    let model = BodyModel::load(&body)?;
    let params = walking_pose(&model);
    let posed = model.forward(&params)?;
    // The body 2.5 m in front of the camera (OpenCV frame: x right, y down, z forward).
    let camera_frame: Vec<[f32; 3]> = posed
        .vertices
        .iter()
        .map(|v| [v[0] as f32, -v[1] as f32, (2.5 - v[2]) as f32])
        .collect();
    let k = Intrinsics {
        fx: 1.2 * f64::from(SIZE),
        fy: 1.2 * f64::from(SIZE),
        cx: f64::from(SIZE) / 2.0,
        cy: f64::from(SIZE) / 2.0,
    };
    let caster = RayCaster::new(&camera_frame, model.faces())?;
    let labels = LabelImages::cast(&caster, &k);
    let mask: Vec<u8> = labels
        .part
        .iter()
        .map(|&p| if p == 0 { 0 } else { 255 })
        .collect();
    println!(
        "open body: {} vertices, {} triangles; images {SIZE}x{SIZE}, {:.0}% body pixels",
        model.num_vertices(),
        model.faces().len(),
        100.0 * labels.part.iter().filter(|&&p| p != 0).count() as f64 / labels.part.len() as f64
    );

    let mut cases: Vec<Case<'_>> = vec![
        (
            "skinning: forward pass (shape, pose, LBS)",
            Box::new(|| {
                black_box(model.forward(black_box(&params)).unwrap());
            }),
        ),
        (
            "ray cast: BVH build over the posed body",
            Box::new(|| {
                black_box(RayCaster::new(black_box(&camera_frame), model.faces()).unwrap());
            }),
        ),
        (
            "ray cast: 4,096 pixel rays (64x64 grid)",
            Box::new(|| {
                for j in 0..64 {
                    for i in 0..64 {
                        black_box(caster.cast_pixel(&k, i * SIZE / 64, j * SIZE / 64));
                    }
                }
            }),
        ),
        (
            "encode: RGB PNG",
            Box::new(|| {
                black_box(encode_rgb_png(&labels.rgb, SIZE, SIZE).unwrap());
            }),
        ),
        (
            "encode: IUV PNG (16-bit)",
            Box::new(|| {
                black_box(encode_iuv_png(&labels.part, &labels.uv, SIZE, SIZE).unwrap());
            }),
        ),
        (
            "encode: mask PNG (8-bit grey)",
            Box::new(|| {
                black_box(encode_mask_png(&mask, SIZE, SIZE).unwrap());
            }),
        ),
        (
            "encode: depth EXR (float32, RLE)",
            Box::new(|| {
                black_box(encode_exr_channel(&labels.depth, SIZE, SIZE, "Z").unwrap());
            }),
        ),
    ];
    for (name, run) in &mut cases {
        if filter.as_deref().is_some_and(|f| !name.contains(f)) {
            continue;
        }
        let (median, fastest, calls) = time(run.as_mut());
        println!(
            "{name:<44} median {:>9.3} ms  fastest {:>9.3} ms  ({calls} calls)",
            ms(median),
            ms(fastest)
        );
    }
    Ok(())
}

/// Median and fastest time per call over about a second of calls, after three warm-up calls.
fn time(run: &mut dyn FnMut()) -> (Duration, Duration, usize) {
    for _ in 0..3 {
        run();
    }
    let mut times = Vec::new();
    let started = Instant::now();
    while times.len() < 5 || (started.elapsed() < Duration::from_secs(1) && times.len() < 10_000) {
        let t = Instant::now();
        run();
        times.push(t.elapsed());
    }
    times.sort();
    (times[times.len() / 2], times[0], times.len())
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

/// A mid-stride pose with a little of every joint bent, and non-zero shape.
fn walking_pose(model: &BodyModel) -> SmplParams {
    let mut body_pose = [[0.0; 3]; 23];
    for (j, rotation) in body_pose.iter_mut().enumerate() {
        *rotation = [0.1 * (j % 3) as f64, -0.05 * (j % 5) as f64, 0.08];
    }
    SmplParams {
        betas: vec![0.5; model.num_betas()],
        global_orient: [0.0, 0.3, 0.0],
        body_pose,
        transl: [0.0; 3],
    }
}

/// Label-like images of the body from the ray caster: part (triangle index mod 24 + 1), the
/// barycentric weights as UV, camera z, and an RGB shading of z.
struct LabelImages {
    part: Vec<u8>,
    uv: Vec<[f32; 2]>,
    depth: Vec<f32>,
    rgb: Vec<u8>,
}

impl LabelImages {
    fn cast(caster: &RayCaster, k: &Intrinsics) -> Self {
        let n = (SIZE * SIZE) as usize;
        let mut images = LabelImages {
            part: vec![0; n],
            uv: vec![[0.0; 2]; n],
            depth: vec![0.0; n],
            rgb: vec![0; 3 * n],
        };
        for j in 0..SIZE {
            for i in 0..SIZE {
                let p = (j * SIZE + i) as usize;
                let sky = [120, 150, (180 + j / 8) as u8];
                images.rgb[3 * p..3 * p + 3].copy_from_slice(&sky);
                if let Some(hit) = caster.cast_pixel(k, i, j) {
                    let [a, b, _] = hit.barycentric;
                    images.part[p] = (hit.triangle % 24 + 1) as u8;
                    images.uv[p] = [a as f32, b as f32];
                    images.depth[p] = hit.z as f32;
                    let shade = (255.0 * (3.0 - hit.z).clamp(0.0, 1.0)) as u8;
                    images.rgb[3 * p..3 * p + 3].copy_from_slice(&[shade, shade / 2, shade / 3]);
                }
            }
        }
        images
    }
}
