//! What the wardrobe makes of sampled people (`pdhuman bench --garments N`): the mix of what
//! they wear, the size of their garment meshes, the time to dress and pose them, and how deep
//! garment vertices end up inside the posed body by an independent inside test (the winding
//! number, not the push-out's nearest-vertex test), apart for poses whose body intersects itself.

use std::collections::BTreeMap;
use std::time::Instant;

use glam::Vec3;
use pdhuman_camera::CameraSampler;
use pdhuman_format::Split;
use pdhuman_pose::{ADULT_HEIGHT_M, intersects_itself};
use pdhuman_recipe::GarmentStyle;
use pdhuman_wardrobe::inside::{Penetration, penetration};
use pdhuman_wardrobe::{Named, SLOT_BOTTOM, SLOT_HAIR, Wardrobe};
use rayon::prelude::*;

use crate::appearance::{AppearanceSettings, draw_appearance};
use crate::dressing::CameraBody;
use crate::generate::Inputs;
use crate::sample::{DrawError, DrawSettings, SampleStream};
use crate::seed::sample_seed;

/// Penetration by class: tops, trousers and shoes; skirts and dresses; hair.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Classes {
    pub poses: usize,
    pub garments: Penetration,
    pub skirts: Penetration,
    pub hair: Penetration,
}

/// The report of [`measure_garments`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GarmentReport {
    pub samples: usize,
    /// How many samples wear each top, bottom, hair style and footwear, by category.
    pub worn: BTreeMap<&'static str, BTreeMap<&'static str, usize>>,
    pub mean_vertices: f64,
    pub mean_triangles: f64,
    /// CPU milliseconds per sample, summed over threads.
    pub dress_ms: f64,
    pub pose_ms: f64,
    /// Share of garment vertices the push-out moved.
    pub pushed_share: f64,
    /// Poses whose body does not intersect itself (the capsule test), and those that do.
    pub clean: Classes,
    pub self_intersecting: Classes,
}

/// One sample's measurements.
struct One {
    kinds: [&'static str; 4],
    vertices: usize,
    triangles: usize,
    dress_ms: f64,
    pose_ms: f64,
    pushed: usize,
    self_intersecting: bool,
    classes: Classes,
}

/// Dresses the first `count` training samples of `inputs`' recipe (drawn as `generate` draws
/// them, records-only) and measures them; `points` garment vertices per sample (evenly spread
/// over the mesh) get the inside test.
pub fn measure_garments(
    inputs: &Inputs,
    wardrobe: &Wardrobe,
    count: u64,
    points: usize,
) -> Result<GarmentReport, DrawError> {
    let recipe = inputs.recipe;
    let cameras = CameraSampler::new(&recipe.camera.ranges)?;
    let settings = DrawSettings::of(recipe, &recipe.splits.train);
    let spec = &recipe.appearance;
    let look = AppearanceSettings {
        environment_count: inputs.environments.len(),
        background_count: 0,
        background_probability: 0.0,
        clothing: spec.clothing,
        wardrobe: (spec.garments == GarmentStyle::Geometry).then_some(&spec.wardrobe),
    };
    let triangles = inputs.model.faces();
    // The capsule test's radii scale with the body's rest height.
    let (low, high) = inputs
        .model
        .v_template()
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(p[1]), hi.max(p[1]))
        });
    let height = if high > low {
        high - low
    } else {
        ADULT_HEIGHT_M
    };
    let ones = (0..count)
        .into_par_iter()
        .map(|index| {
            let seed = sample_seed(recipe.seed, Split::Train, index);
            let mut stream =
                SampleStream::new(inputs.model, &cameras, inputs.poses, &settings, seed);
            let draw = stream.next_draw(true)?;
            let appearance = draw_appearance(stream.rng(), &look);
            let (Some(painted), Some(worn)) = (appearance.clothing(), &appearance.wardrobe) else {
                return Ok(None);
            };
            let g = &worn.garments;
            let kinds = [
                g.top.map_or("none", |t| t.0.name()),
                g.bottom.map_or("none", |b| b.0.name()),
                g.hair.style.name(),
                g.shoes.name(),
            ];
            let started = Instant::now();
            let mesh = wardrobe.dress(&painted, g);
            let dressed = Instant::now();
            let posed = CameraBody::of(&draw, triangles).dress(&mesh, wardrobe, &draw);
            let dress_ms = (dressed - started).as_secs_f64() * 1e3;
            let pose_ms = dressed.elapsed().as_secs_f64() * 1e3;
            let body: Vec<Vec3> = draw
                .vertices_cam
                .iter()
                .map(|p| Vec3::from(p.map(|c| c as f32)))
                .collect();
            let skirt = g.bottom.is_some_and(|b| b.0.is_skirt());
            let mut classes = Classes::default();
            let step = (posed.positions.len() / points.max(1)).max(1);
            for (i, p) in posed.positions.iter().enumerate().step_by(step) {
                let result = penetration(&body, triangles, &[Vec3::from(*p)]);
                let class = match mesh.slots()[i] {
                    SLOT_HAIR => &mut classes.hair,
                    SLOT_BOTTOM if skirt => &mut classes.skirts,
                    _ => &mut classes.garments,
                };
                class.add(result);
            }
            let self_intersecting = intersects_itself(&draw.joints_cam, height, 0.02);
            Ok(Some(One {
                kinds,
                vertices: mesh.vertex_count(),
                triangles: mesh.triangle_count(),
                dress_ms,
                pose_ms,
                pushed: posed.pushed,
                self_intersecting,
                classes,
            }))
        })
        .collect::<Result<Vec<_>, DrawError>>()?;
    let mut report = GarmentReport::default();
    let mut vertices = 0usize;
    let mut pushed = 0usize;
    for one in ones.into_iter().flatten() {
        report.samples += 1;
        for (category, kind) in ["tops", "bottoms", "hair", "shoes"]
            .into_iter()
            .zip(one.kinds)
        {
            *report
                .worn
                .entry(category)
                .or_default()
                .entry(kind)
                .or_default() += 1;
        }
        vertices += one.vertices;
        pushed += one.pushed;
        report.mean_triangles += one.triangles as f64;
        report.dress_ms += one.dress_ms;
        report.pose_ms += one.pose_ms;
        let into = if one.self_intersecting {
            &mut report.self_intersecting
        } else {
            &mut report.clean
        };
        into.poses += 1;
        for (total, class) in [
            (&mut into.garments, one.classes.garments),
            (&mut into.skirts, one.classes.skirts),
            (&mut into.hair, one.classes.hair),
        ] {
            total.add(class);
        }
    }
    let n = report.samples.max(1) as f64;
    report.mean_vertices = vertices as f64 / n;
    report.mean_triangles /= n;
    report.dress_ms /= n;
    report.pose_ms /= n;
    report.pushed_share = pushed as f64 / vertices.max(1) as f64;
    Ok(report)
}
