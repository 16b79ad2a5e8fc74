//! Estimates what a fill range does to PDHuman's statistics (contract section 5) before any body
//! model or renderer exists: it samples cameras with the real sampler around a capsule stand-in
//! for a standing 1.75 m body (bounding radius about 0.9 m) and applies the recipe's filters
//! (tau < 5, test tau >= 1.4, at least 60% of the surface points in the frame, nothing nearer
//! than 1 cm). tau is T_z over the smallest surface-point depth, as the contract defines it.
//!
//! `cargo run -p pdhuman-camera --example dolly_zoom_stats -- FILL_MIN FILL_MAX [SAMPLES]`
//! prints one row; with no arguments it prints a grid of fill ranges.

use glam::DVec3;
use pdhuman_camera::{BodyExtent, CameraRanges, CameraSampler, Density};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const NEAR_M: f64 = 0.01;
const MIN_VISIBLE_FRACTION: f64 = 0.6;
const TAU_MAX: f64 = 5.0;
const TEST_TAU_MIN: f64 = 1.4;

/// Surface points of capsules (start, end, radius) approximating a standing body, pelvis at the
/// origin, facing +Z, Y up.
fn stand_in_body(rng: &mut impl Rng) -> Vec<DVec3> {
    let capsules = [
        (DVec3::new(0.0, -0.05, 0.0), DVec3::new(0.0, 0.5, 0.0), 0.15), // torso
        (
            DVec3::new(0.0, 0.68, 0.02),
            DVec3::new(0.0, 0.74, 0.02),
            0.1,
        ), // head
        (
            DVec3::new(0.09, -0.08, 0.0),
            DVec3::new(0.1, -0.88, -0.02),
            0.07,
        ), // legs
        (
            DVec3::new(-0.09, -0.08, 0.0),
            DVec3::new(-0.1, -0.88, -0.02),
            0.07,
        ),
        (
            DVec3::new(0.1, -0.9, 0.0),
            DVec3::new(0.11, -0.92, 0.16),
            0.04,
        ), // feet
        (
            DVec3::new(-0.1, -0.9, 0.0),
            DVec3::new(-0.11, -0.92, 0.16),
            0.04,
        ),
        (
            DVec3::new(0.21, 0.45, 0.0),
            DVec3::new(0.27, -0.1, 0.03),
            0.045,
        ), // arms
        (
            DVec3::new(-0.21, 0.45, 0.0),
            DVec3::new(-0.27, -0.1, 0.03),
            0.045,
        ),
    ];
    let mut points = Vec::new();
    for (a, b, radius) in capsules {
        for _ in 0..400 {
            let along = a + (b - a) * rng.random::<f64>();
            let direction = loop {
                let d = DVec3::new(
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                );
                if (0.01..=1.0).contains(&d.length_squared()) {
                    break d.normalize();
                }
            };
            points.push(along + radius * direction);
        }
    }
    points
}

fn bounding_sphere(points: &[DVec3]) -> BodyExtent {
    let min = points.iter().fold(DVec3::INFINITY, |m, p| m.min(*p));
    let max = points.iter().fold(DVec3::NEG_INFINITY, |m, p| m.max(*p));
    let centre = (min + max) / 2.0;
    let radius_m = points
        .iter()
        .map(|p| (*p - centre).length())
        .fold(0.0, f64::max);
    BodyExtent {
        centre_world: centre.to_array(),
        radius_m,
    }
}

#[derive(Default)]
struct Means {
    count: usize,
    fov: f64,
    focal: f64,
    t_z: f64,
    tau: f64,
}

impl Means {
    fn add(&mut self, fov: f64, focal: f64, t_z: f64, tau: f64) {
        self.count += 1;
        self.fov += fov;
        self.focal += focal;
        self.t_z += t_z;
        self.tau += tau;
    }

    fn row(&self) -> String {
        let n = self.count.max(1) as f64;
        format!(
            "n {:>6}  FoV {:6.1}  f {:6.1}  T_z {:5.2}  tau {:4.2}",
            self.count,
            self.fov / n,
            self.focal / n,
            self.t_z / n,
            self.tau / n
        )
    }
}

fn simulate(fill: [f64; 2], samples: usize) -> Result<String, pdhuman_camera::CameraError> {
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let body = stand_in_body(&mut rng);
    let extent = bounding_sphere(&body);
    let ranges = CameraRanges {
        fill: Density::Uniform(fill),
        ..CameraRanges::default()
    };
    let sampler = CameraSampler::new(&ranges)?;
    let (mut train, mut test, mut p5) = (Means::default(), Means::default(), Means::default());
    let (mut rejections, mut invalid) = (0u64, 0usize);
    for _ in 0..samples {
        let sampled = sampler.sample(&mut rng, &extent, 512, 512)?;
        rejections += u64::from(sampled.radius_rejections);
        let camera = &sampled.camera;
        let t_z = camera.world_to_camera([0.0; 3])[2];
        let (mut z_min, mut inside) = (f64::INFINITY, 0usize);
        for p in &body {
            let p_cam = camera.world_to_camera(p.to_array());
            z_min = z_min.min(p_cam[2]);
            if let Some([u, v]) = camera.intrinsics.project(p_cam) {
                inside += usize::from(
                    p_cam[2] > NEAR_M && (0.0..512.0).contains(&u) && (0.0..512.0).contains(&v),
                );
            }
        }
        let visible = inside as f64 / body.len() as f64;
        if z_min <= NEAR_M || t_z <= 0.0 || visible < MIN_VISIBLE_FRACTION {
            invalid += 1;
            continue;
        }
        let tau = t_z / z_min;
        if tau >= TAU_MAX {
            invalid += 1;
            continue;
        }
        let (fov, focal) = (camera.intrinsics.fov_deg(), camera.intrinsics.fx);
        train.add(fov, focal, t_z, tau);
        if tau >= TEST_TAU_MIN {
            test.add(fov, focal, t_z, tau);
        }
        if tau >= 3.0 {
            p5.add(fov, focal, t_z, tau);
        }
    }
    Ok(format!(
        "fill [{:.2}, {:.2}]  radius rejections/sample {:.2}  invalid {:4.1}%\n  train {}\n  test  {}\n  p5    {}",
        fill[0],
        fill[1],
        rejections as f64 / samples as f64,
        100.0 * invalid as f64 / samples as f64,
        train.row(),
        test.row(),
        p5.row()
    ))
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<f64> = std::env::args()
        .skip(1)
        .map(|a| a.parse())
        .collect::<Result<_, _>>()?;
    let samples = args.get(2).map_or(20_000, |&n| n as usize);
    let fills: Vec<[f64; 2]> = match args.as_slice() {
        [lo, hi, ..] => vec![[*lo, *hi]],
        _ => [0.2, 0.3, 0.4, 0.5]
            .iter()
            .flat_map(|&lo| [0.6, 0.8, 1.0, 1.2].map(|hi| [lo, hi]))
            .collect(),
    };
    for fill in fills {
        println!("{}", simulate(fill, samples)?);
    }
    Ok(())
}
