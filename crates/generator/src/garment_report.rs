//! What the wardrobe makes of sampled people (`pdhuman bench --garments N`): the mix of what
//! they wear, the size of their garment meshes, the time to dress and pose them, and how deep
//! garment vertices end up inside the posed body by an independent inside test (the winding
//! number, not the push-out's nearest-vertex test), apart for cloth over skin that the pose buries
//! in the body itself; and, ray-cast on a pixel grid by the checker's independent caster, the share
//! of garment pixels where skin shows through cloth the pose buried just under it.

use std::collections::BTreeMap;
use std::time::Instant;

use glam::Vec3;
use pdhuman_camera::CameraSampler;
use pdhuman_check::raycast::{Intrinsics, RayCaster};
use pdhuman_format::Split;
use pdhuman_recipe::GarmentStyle;
use pdhuman_wardrobe::inside::{Penetration, penetration, winding_number};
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
    /// Tested garment vertices over skin outside the body, and over skin the pose buries inside
    /// the body (`Wardrobe::skin_buried`: the body intersects itself there).
    pub over_clean_skin: Classes,
    pub over_buried_skin: Classes,
    /// Samples with at least one tested vertex over buried skin.
    pub poses_burying_skin: usize,
    /// Grid pixels ([`SHOW_THROUGH_STRIDE`]) where a garment is seen, or would be seen but for
    /// skin in front of it, and those where skin shows through: [`show_through`].
    pub garment_pixels: usize,
    pub show_through_pixels: usize,
}

/// Every this many rows and columns of a sample's image, a pixel is cast for [`show_through`].
pub const SHOW_THROUGH_STRIDE: u32 = 4;

/// One sample's measurements.
struct One {
    kinds: [&'static str; 4],
    vertices: usize,
    triangles: usize,
    dress_ms: f64,
    pose_ms: f64,
    pushed: usize,
    /// Over clean skin, over buried skin.
    classes: [Classes; 2],
    /// [`show_through`]'s counts.
    pixels: [usize; 2],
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
            let body = CameraBody::of(&draw, triangles);
            let posed = body.dress(&mesh, wardrobe, &draw);
            let dress_ms = (dressed - started).as_secs_f64() * 1e3;
            let pose_ms = dressed.elapsed().as_secs_f64() * 1e3;
            let skin: Vec<Vec3> = body.vertices.iter().map(|&p| Vec3::from(p)).collect();
            let skirt = g.bottom.is_some_and(|b| b.0.is_skirt());
            let mut classes = [Classes::default(); 2];
            let step = (posed.positions.len() / points.max(1)).max(1);
            for (i, p) in posed.positions.iter().enumerate().step_by(step) {
                let result = penetration(&skin, triangles, &[Vec3::from(*p)]);
                let buried = wardrobe.skin_buried(&skin, &body.normals, mesh.skin_vertex(i));
                let over = &mut classes[usize::from(buried)];
                let class = match mesh.slots()[i] {
                    SLOT_HAIR => &mut over.hair,
                    SLOT_BOTTOM if skirt => &mut over.skirts,
                    _ => &mut over.garments,
                };
                class.add(result);
            }
            let pixels = show_through(
                &draw.camera.intrinsics,
                &body.vertices,
                triangles,
                &posed.positions,
                mesh.triangles(),
            );
            Ok(Some(One {
                kinds,
                vertices: mesh.vertex_count(),
                triangles: mesh.triangle_count(),
                dress_ms,
                pose_ms,
                pushed: posed.pushed,
                classes,
                pixels,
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
        report.poses_burying_skin += usize::from(one.classes[1] != Classes::default());
        report.garment_pixels += one.pixels[0];
        report.show_through_pixels += one.pixels[1];
        for (into, classes) in [&mut report.over_clean_skin, &mut report.over_buried_skin]
            .into_iter()
            .zip(one.classes)
        {
            for (total, class) in [
                (&mut into.garments, classes.garments),
                (&mut into.skirts, classes.skirts),
                (&mut into.hair, classes.hair),
            ] {
                total.add(class);
            }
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

/// On every [`SHOW_THROUGH_STRIDE`]-th pixel of the image, the camera ray against the posed body
/// and the posed garments (camera frame): `[garment pixels, show-through pixels]`. A garment pixel
/// is one whose ray meets a garment before the body, or meets the body first and then a garment
/// point that lies inside the body (winding number): there the cloth would be seen if the pose had
/// not buried it, and skin shows through instead. Cloth behind a body part and outside the body
/// (a shirt behind a hand) is not a garment pixel.
fn show_through(
    intrinsics: &pdhuman_camera::Intrinsics,
    body: &[[f32; 3]],
    body_triangles: &[[u32; 3]],
    garments: &[[f32; 3]],
    garment_triangles: &[[u32; 3]],
) -> [usize; 2] {
    let (Ok(skin), Ok(cloth)) = (
        RayCaster::new(body, body_triangles),
        RayCaster::new(garments, garment_triangles),
    ) else {
        return [0, 0];
    };
    let k = Intrinsics {
        fx: intrinsics.fx,
        fy: intrinsics.fy,
        cx: intrinsics.cx,
        cy: intrinsics.cy,
    };
    let body: Vec<Vec3> = body.iter().map(|&p| Vec3::from(p)).collect();
    let mut counts = [0, 0];
    for j in (0..intrinsics.height).step_by(SHOW_THROUGH_STRIDE as usize) {
        for i in (0..intrinsics.width).step_by(SHOW_THROUGH_STRIDE as usize) {
            let Some(g) = cloth.cast_pixel(&k, i, j) else {
                continue;
            };
            match skin.cast_pixel(&k, i, j) {
                Some(b) if b.z < g.z => {
                    let dir = k.ray_direction(f64::from(i) + 0.5, f64::from(j) + 0.5);
                    let point = Vec3::from(dir.map(|c| (c * g.z) as f32));
                    if winding_number(point, &body, body_triangles) > 0.5 {
                        counts[0] += 1;
                        counts[1] += 1;
                    }
                }
                _ => counts[0] += 1,
            }
        }
    }
    counts
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A square of side 0.6 facing the camera at depth `z`.
    fn square(z: f32) -> (Vec<[f32; 3]>, Vec<[u32; 3]>) {
        let v = vec![
            [-0.3, -0.3, z],
            [0.3, -0.3, z],
            [0.3, 0.3, z],
            [-0.3, 0.3, z],
        ];
        (v, vec![[0, 1, 2], [0, 2, 3]])
    }

    #[test]
    fn show_through_counts_cloth_seen_and_cloth_buried_under_skin() {
        let k = pdhuman_camera::Intrinsics {
            fx: 64.0,
            fy: 64.0,
            cx: 32.0,
            cy: 32.0,
            width: 64,
            height: 64,
        };
        let (body, body_t) = pdhuman_testkit::box_mesh([0.0, 0.0, 3.0], [1.0; 3]);
        let count = |z: f32| {
            let (cloth, cloth_t) = square(z);
            show_through(&k, &body, &body_t, &cloth, &cloth_t)
        };
        // In front of the body, the square is seen on every grid pixel it covers: it spans
        // 64 * 0.6 / 2.4 = 16 pixels, 4 grid columns and rows of stride 4.
        let front = count(2.4);
        assert_eq!(front, [16, 0]);
        // Inside the body, the skin hides all of it: every one of its pixels shows skin through.
        let inside = count(3.2);
        assert!(inside[0] > 0 && inside[1] == inside[0], "{inside:?}");
        // Behind the body and outside it, it is hidden, which is no fault of the cloth.
        assert_eq!(count(4.0), [0, 0]);
    }
}
