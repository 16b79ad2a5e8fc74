//! `pdhuman bench`: end-to-end and per-stage throughput of the generator on this machine.
//!
//! The end-to-end figure is a real `generate` run (every file, record and fsync) into a scratch
//! directory; the per-stage figures are the generator's own stage counters for that run. Skinning
//! and the renderer alone are then timed in isolation, so a slow stage can be told apart from
//! contention between stages.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use clap::Args;
use pdhuman_body::{BodyModel, SmplParams};
use pdhuman_format::Split;
use pdhuman_generator::generate::{Inputs, RunOptions, Shard, generate};
use pdhuman_generator::progress::ProgressMode;
use pdhuman_generator::scene;
use pdhuman_recipe::Recipe;
use pdhuman_render::{Antialiasing, FrameInput};

use crate::CacheArgs;
use crate::bench_quality;
use crate::cpu_time::CpuTimes;
use crate::inputs::{load_body, load_environments, load_poses};
use pdhuman_generator::garment_report;

#[derive(Args, Debug)]
#[command(after_long_help = "\
Examples:
  pdhuman bench                               # 200 samples at 512x512 from manifests/pdhuman.toml
  pdhuman bench --count 1000 --size 256
  pdhuman bench --antialiasing none           # the RGB image without antialiasing
  pdhuman bench --quality 8 --frames 30       # none, fxaa and msaa4 against a 16x reference
  pdhuman bench --garments 1000               # what 1,000 people wear, and how deep it sits in them
  LP_NUM_THREADS=1 RAYON_NUM_THREADS=1 pdhuman bench   # compare thread splits

The machine's load average is printed with the figures: on a shared machine, compare runs made
under the same load, and prefer the CPU-time figures. The render thread's share of them is
serial work (submitting, reading back and testing each frame): on a GPU, where nothing else
waits on it, the rate it alone allows is the ceiling of the run.")]
pub struct BenchArgs {
    /// The recipe whose camera, body and appearance settings are measured.
    #[arg(long, value_name = "FILE", default_value = "manifests/pdhuman.toml")]
    recipe: PathBuf,
    /// Training samples to generate end to end.
    #[arg(long, value_name = "N", default_value_t = 200)]
    count: u64,
    /// Image width and height in pixels (overrides the recipe's).
    #[arg(long, value_name = "S", default_value_t = 512)]
    size: u32,
    /// Antialiasing of the RGB image, fxaa, msaa4 or none (overrides the recipe's).
    #[arg(long, value_name = "MODE")]
    antialiasing: Option<Antialiasing>,
    /// Instead of the end-to-end run: PSNR of none, fxaa and msaa4 against a 16x supersampled
    /// reference, on the silhouette band and the whole image, over the standing body and N scenes
    /// drawn from the recipe, with each mode's render frames/s.
    #[arg(long, value_name = "N")]
    quality: Option<u64>,
    /// Instead of the end-to-end run: dress N sampled people (no rendering) and report what they
    /// wear, their garment meshes, the CPU time to dress and pose them, and how deep garment
    /// vertices sit inside the posed body by a winding-number test, apart for cloth over skin the
    /// pose buries in the body (where the body intersects itself), and the share of garment pixels
    /// where skin shows through (ray-cast on every 4th row and column).
    #[arg(long, value_name = "N")]
    garments: Option<u64>,
    /// Garment vertices per person that get the inside test (with --garments).
    #[arg(long, value_name = "N", default_value_t = 300)]
    test_points: usize,
    /// Frames for the isolated renderer figures.
    #[arg(long, value_name = "N", default_value_t = 60)]
    frames: u32,
    /// Scratch directory for the dataset (must not exist; removed afterwards)
    /// [default: a new directory under the system temp directory].
    #[arg(long, value_name = "DIR")]
    scratch: Option<PathBuf>,
    #[command(flatten)]
    cache: CacheArgs,
}

pub fn run(args: &BenchArgs) -> Result<ExitCode> {
    if args.count == 0 || args.frames == 0 || args.size == 0 {
        bail!("--count, --frames and --size must be at least 1");
    }
    let mut recipe = Recipe::from_path(&args.recipe)?;
    recipe.image.width = args.size;
    recipe.image.height = args.size;
    recipe.splits.train.count = args.quality.unwrap_or(args.count);
    if let Some(mode) = args.antialiasing {
        recipe.image.antialiasing = mode;
    }
    let scratch = args.scratch.clone().unwrap_or_else(|| {
        std::env::temp_dir().join(format!("pdhuman-bench-{}", std::process::id()))
    });
    if scratch.exists() {
        bail!(
            "--scratch {}: the directory already exists; name a new one (it is removed afterwards)",
            scratch.display()
        );
    }

    let body = load_body(&recipe, None, &args.cache)?;
    let environments = load_environments(&recipe, &args.cache, false)?;
    let poses = load_poses(&recipe, &args.cache, false)?;
    let topology = scene::mesh_topology(&body.model);
    let wardrobe = scene::wardrobe(&recipe, &body.model, &topology)?;
    let inputs = Inputs {
        recipe: &recipe,
        model: &body.model,
        keypoints: &body.keypoints,
        body: body.info.clone(),
        poses: &poses,
        environments: &environments,
        wardrobe: wardrobe.as_ref(),
    };
    if let Some(count) = args.garments {
        let Some(wardrobe) = &wardrobe else {
            bail!(
                "--garments: {} has garments = \"painted\"; there is no geometry to measure",
                args.recipe.display()
            );
        };
        let started = Instant::now();
        let report = garment_report::measure_garments(&inputs, wardrobe, count, args.test_points)?;
        print_garment_report(&report, started.elapsed().as_secs_f64());
        return Ok(ExitCode::SUCCESS);
    }
    let posed = standing_body(&body.model)?;
    let standing = standing_frame(&posed, args.size);
    if args.quality.is_some() {
        let load = load_average();
        println!("machine: {} CPUs, load average {load}", cpu_count());
        bench_quality::run(&inputs, &scratch, &standing, args.frames)?;
        println!("load average after: {}", load_average());
        return Ok(ExitCode::SUCCESS);
    }
    let mut renderer = scene::open_renderer(&recipe, &body.model, &topology, &environments)?;

    println!(
        "machine: {} CPUs, load average {}",
        cpu_count(),
        load_average()
    );
    println!(
        "adapter: {} ({})",
        renderer.adapter().name,
        renderer.adapter().driver_info
    );
    println!(
        "recipe: {} at {}x{}, antialiasing {}, {} train samples",
        args.recipe.display(),
        args.size,
        args.size,
        serde_json::to_value(recipe.image.antialiasing)?,
        args.count
    );

    let options = RunOptions {
        out_dir: scratch.clone(),
        splits: vec![Split::Train],
        shard: Shard::WHOLE,
        resume: false,
        force: false,
        progress: ProgressMode::Quiet,
    };
    let started = Instant::now();
    let cpu_before = CpuTimes::now();
    let generated = generate(&inputs, &options, Some(&mut renderer));
    let wall = started.elapsed();
    let cpu = cpu_used_since(cpu_before);
    let removed = std::fs::remove_dir_all(&scratch);
    let stages = generated?.stage_times;
    removed.with_context(|| format!("removing the scratch dataset {}", scratch.display()))?;

    let per_sample = |d: Duration| format!("{:8.2} ms", d.as_secs_f64() * 1e3 / args.count as f64);
    println!(
        "end to end: {:.2} samples/s ({} samples in {:.1} s)",
        args.count as f64 / wall.as_secs_f64(),
        args.count,
        wall.as_secs_f64()
    );
    if let Some(cpu) = cpu {
        let ms = |d: Duration| d.as_secs_f64() * 1e3 / args.count as f64;
        // On a GPU there are no lavapipe threads to split off.
        let raster = if cpu.raster_threads > 0 {
            format!(
                "lavapipe's {} raster threads {:.1} ms, ",
                cpu.raster_threads,
                ms(cpu.raster)
            )
        } else {
            String::new()
        };
        let rest = cpu.process.saturating_sub(cpu.raster + cpu.calling_thread);
        println!(
            "CPU per sample (user + system): {:.1} ms, of which {raster}the render thread {:.1} ms \
             and everything else {:.1} ms",
            ms(cpu.process),
            ms(cpu.calling_thread),
            ms(rest)
        );
        // The render thread submits, reads back and tests one frame at a time: however many
        // cores encode, and however fast the GPU draws, it cannot go faster than this. A short
        // run can use less than one tick of /proc's clock on it, which bounds nothing.
        if cpu.calling_thread.is_zero() {
            println!("the render thread used less CPU than the clock resolves: no bound to give");
        } else {
            println!(
                "the render thread alone allows at most {:.0} samples/s",
                1e3 / ms(cpu.calling_thread)
            );
        }
    }
    println!("per sample (draw, encode and write are summed over threads; stages overlap):");
    println!(
        "  sample/draw (incl. skinning)  {}",
        per_sample(stages.draw)
    );
    println!(
        "  render + readback (wall)      {}",
        per_sample(stages.render)
    );
    println!(
        "  image tests (tau, bbox)       {}",
        per_sample(stages.labels)
    );
    println!(
        "  waiting for the writer (wall) {}",
        per_sample(stages.writer_wait)
    );
    println!(
        "  encode (PNG, EXR)             {}",
        per_sample(stages.encode)
    );
    println!(
        "  write (sha256, temp files)    {}",
        per_sample(stages.write)
    );
    println!(
        "  commit (fsync, rename; wall)  {}",
        per_sample(stages.commit)
    );

    let skinning = time_skinning(&body.model, 50)?;
    println!(
        "  skinning alone (forward pass) {:8.2} ms",
        skinning.as_secs_f64() * 1e3
    );

    let frame = standing;
    renderer.render(&frame)?; // shader variants are compiled on first use
    let started = Instant::now();
    let cpu_before = CpuTimes::now();
    for _ in 0..args.frames {
        renderer.draw(&frame)?;
    }
    let render_only = (started.elapsed(), cpu_used_since(cpu_before));
    let started = Instant::now();
    let cpu_before = CpuTimes::now();
    for tag in 0..u64::from(args.frames) {
        renderer.submit(&frame, tag)?;
        // Dropped as they come back, as the generator hands them on: kept, --frames 200 held
        // 650 MB of images and the peak memory below read twice the generator's.
        while renderer.take_finished().is_some() {}
    }
    while renderer.collect()?.is_some() {}
    let with_readback = (started.elapsed(), cpu_used_since(cpu_before));
    let rate = |(wall, cpu): (Duration, Option<CpuTimes>)| {
        let frames = f64::from(args.frames);
        let cpu = cpu.map_or(String::new(), |cpu| {
            format!(
                ", {:.1} ms CPU per frame",
                cpu.process.as_secs_f64() * 1e3 / frames
            )
        });
        format!("{:8.1} frames/s{cpu}", frames / wall.as_secs_f64())
    };
    println!(
        "renderer alone ({} frames of a standing body filling ~80% of the height):",
        args.frames
    );
    println!("  render only                   {}", rate(render_only));
    println!("  render + readback, pipelined  {}", rate(with_readback));
    println!("peak memory (VmHWM): {}", peak_memory());
    println!("load average after: {}", load_average());
    Ok(ExitCode::SUCCESS)
}

/// The CPU time used since `before` (`None` where /proc cannot be read).
fn cpu_used_since(before: Option<CpuTimes>) -> Option<CpuTimes> {
    Some(CpuTimes::now()?.since(before?))
}

/// Mean wall time of one forward pass (shape and pose blend shapes, joints, skinning) with a
/// non-trivial pose, on one thread.
fn time_skinning(model: &BodyModel, passes: u32) -> Result<Duration> {
    let mut body_pose = [[0.0; 3]; 23];
    for (j, rotation) in body_pose.iter_mut().enumerate() {
        *rotation = [0.1 * (j % 3) as f64, -0.05 * (j % 5) as f64, 0.08];
    }
    let params = SmplParams {
        betas: vec![0.5; model.num_betas()],
        global_orient: [0.0, 0.3, 0.0],
        body_pose,
        transl: [0.0; 3],
    };
    let started = Instant::now();
    for _ in 0..passes {
        std::hint::black_box(model.forward(std::hint::black_box(&params))?);
    }
    Ok(started.elapsed() / passes)
}

/// The body in its rest pose, 2.5 m in front of a level camera looking along world -Z:
/// `X_cam = (x, -y, 2.5 - z)`.
fn standing_body(model: &BodyModel) -> Result<Vec<[f32; 3]>> {
    let params = SmplParams {
        betas: vec![0.0; model.num_betas()],
        global_orient: [0.0; 3],
        body_pose: [[0.0; 3]; 23],
        transl: [0.0; 3],
    };
    let world = model.forward(&params)?;
    Ok(world
        .vertices
        .iter()
        .map(|v| [v[0] as f32, -v[1] as f32, (2.5 - v[2]) as f32])
        .collect())
}

fn standing_frame(vertices: &[[f32; 3]], size: u32) -> FrameInput<'_> {
    // A 1.7 m body at 2.5 m spans 0.68 f pixels: f = 1.2 S fills about 80% of the image height.
    let f = 1.2 * size as f32;
    FrameInput {
        vertices_cam: vertices,
        normals_cam: None,
        fx: f,
        fy: f,
        cx: size as f32 / 2.0,
        cy: size as f32 / 2.0,
        camera_to_world: [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]],
        environment: 0,
        environment_rotation_deg: 30.0,
        exposure: 1.0,
        skin_tone: [0.6, 0.45, 0.35],
        roughness: 0.45,
        clothing: None,
        garments: None,
        backplate: None,
        light_tint: [1.0; 3],
    }
}

fn cpu_count() -> usize {
    std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1)
}

/// The 1, 5 and 15 minute load averages, or "unknown" off Linux.
fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|_| "unknown".into())
}

/// The process's peak resident set (VmHWM in /proc/self/status), or "unknown" off Linux.
fn peak_memory() -> String {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|status| {
            status
                .lines()
                .find(|l| l.starts_with("VmHWM:"))
                .map(|l| l["VmHWM:".len()..].trim().to_string())
        })
        .unwrap_or_else(|| "unknown".into())
}

fn print_garment_report(r: &garment_report::GarmentReport, seconds: f64) {
    println!("{} people dressed and tested in {seconds:.1} s", r.samples);
    for (category, kinds) in &r.worn {
        let shares: Vec<String> = kinds
            .iter()
            .map(|(kind, n)| {
                format!(
                    "{kind} {:.1} %",
                    100.0 * *n as f64 / r.samples.max(1) as f64
                )
            })
            .collect();
        println!("  {category:<8} {}", shares.join(", "));
    }
    println!(
        "garment mesh: {:.0} vertices, {:.0} triangles on average; dress {:.2} ms, pose {:.2} ms CPU per person; push-out moved {:.2} % of the vertices",
        r.mean_vertices,
        r.mean_triangles,
        r.dress_ms,
        r.pose_ms,
        100.0 * r.pushed_share
    );
    println!(
        "skin showing through: {} of {} garment pixels ({:.3} %), every {}th row and column ray-cast",
        r.show_through_pixels,
        r.garment_pixels,
        100.0 * r.show_through_pixels as f64 / r.garment_pixels.max(1) as f64,
        garment_report::SHOW_THROUGH_STRIDE
    );
    println!(
        "the pose buries some tested garment vertex's skin inside the body in {} of {} people",
        r.poses_burying_skin, r.samples
    );
    for (name, c) in [
        ("over skin outside the body", &r.over_clean_skin),
        (
            "over skin the pose buries in the body (the body intersects itself there)",
            &r.over_buried_skin,
        ),
    ] {
        println!("garment vertices {name}:");
        for (class, p) in [
            ("tops, trousers, shoes", &c.garments),
            ("skirts and dresses", &c.skirts),
            ("hair", &c.hair),
        ] {
            println!(
                "  {class:<22} {:>8} vertices tested, {:>6} inside ({:.3} %), deepest {:.1} mm",
                p.tested,
                p.inside,
                100.0 * p.inside as f64 / p.tested.max(1) as f64,
                1e3 * p.max_depth_m
            );
        }
    }
}
