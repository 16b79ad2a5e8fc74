//! The drawing stage: a sample's geometry and look from its own stream, before rendering, and
//! again after a rendered image rejected it.

use std::time::Instant;

use pdhuman_recipe::GarmentStyle;
use pdhuman_render::{Backplate, BakedClothing, GarmentGeometry};
use pdhuman_wardrobe::{GarmentMesh, PosedGarments};
use rayon::prelude::*;

use crate::appearance::{Appearance, AppearanceSettings, draw_appearance};
use crate::dressing::CameraBody;
use crate::sample::{Draw, Rejection, SampleStream};
use crate::seed::sample_seed;

use super::GenerateError;
use super::pipeline::SplitRun;
use super::timing::Stage;

/// A drawn sample waiting for (or back from) the renderer.
pub(super) struct Pending<'a> {
    pub index: u64,
    pub seed: u64,
    pub stream: SampleStream<'a>,
    pub draw: Draw,
    pub appearance: Appearance,
    /// The photograph cut for this frame (rendered samples with a background only).
    pub backplate: Option<Backplate>,
    /// The outfit with its pattern tiles baked (rendered samples only): baked here, on the
    /// drawing threads, not on the render thread, whose serial work bounds the rate on a fast
    /// GPU.
    pub clothing: Option<BakedClothing>,
    /// The draw's body as the renderer takes it (rendered samples only), made here on the
    /// drawing threads for the renderer and the garments both.
    pub body: Option<CameraBody>,
    /// The outfit's garments with geometry, posed on that body (rendered samples with a wardrobe
    /// only), dressed here on the drawing threads too.
    pub garments: Option<Dressed>,
}

/// An outfit's garment mesh and its posed vertices in the camera frame.
pub(super) struct Dressed {
    pub mesh: GarmentMesh,
    pub posed: PosedGarments,
}

impl Dressed {
    /// The renderer's view of the garments.
    pub fn geometry(&self) -> GarmentGeometry<'_> {
        GarmentGeometry {
            positions: &self.posed.positions,
            normals: &self.posed.normals,
            pattern: self.mesh.pattern(),
            slots: self.mesh.slots(),
            occlusion: self.mesh.occlusion(),
            triangles: self.mesh.triangles(),
        }
    }
}

/// Draws the samples `batch` of the split, in parallel.
pub(super) fn draw_batch<'a>(
    run: &'a SplitRun,
    batch: &[u64],
) -> Result<Vec<Pending<'a>>, GenerateError> {
    batch
        .par_iter()
        .map(|&index| draw_sample(run, index))
        .collect()
}

/// The first accepted draw of sample `index`.
pub(super) fn draw_sample<'a>(run: &'a SplitRun, index: u64) -> Result<Pending<'a>, GenerateError> {
    let started = Instant::now();
    let inputs = run.inputs;
    let seed = sample_seed(inputs.recipe.seed, run.split, index);
    let mut stream =
        SampleStream::new(inputs.model, run.cameras, inputs.poses, &run.settings, seed);
    let draw = stream
        .next_draw(run.records_only)
        .map_err(|source| GenerateError::Draw {
            split: run.split,
            index,
            source,
        })?;
    let Look {
        appearance,
        backplate,
        clothing,
        body,
        garments,
    } = draw_look(run, &mut stream, &draw, index)?;
    run.clock.add(Stage::Draw, started);
    Ok(Pending {
        index,
        seed,
        stream,
        draw,
        appearance,
        backplate,
        clothing,
        body,
        garments,
    })
}

/// Counts `reason` against the sample and replaces its draw and look with the next ones from
/// its stream, to be rendered again.
pub(super) fn redraw(
    run: &SplitRun,
    pending: &mut Pending,
    reason: Rejection,
) -> Result<(), GenerateError> {
    let started = Instant::now();
    pending.stream.reject(reason);
    let index = pending.index;
    pending.draw = pending
        .stream
        .next_draw(run.records_only)
        .map_err(|source| GenerateError::Draw {
            split: run.split,
            index,
            source,
        })?;
    let look = draw_look(run, &mut pending.stream, &pending.draw, index)?;
    (
        pending.appearance,
        pending.backplate,
        pending.clothing,
        pending.body,
        pending.garments,
    ) = (
        look.appearance,
        look.backplate,
        look.clothing,
        look.body,
        look.garments,
    );
    run.clock.add(Stage::Draw, started);
    Ok(())
}

/// A sample's appearance, and for a rendered sample what the renderer takes of it.
struct Look {
    appearance: Appearance,
    backplate: Option<Backplate>,
    clothing: Option<BakedClothing>,
    body: Option<CameraBody>,
    garments: Option<Dressed>,
}

/// Draws a sample's appearance (after its camera, from its stream) and, when the sample is
/// rendered, makes its body's mesh for the renderer, bakes its clothing, dresses it and, with a
/// photograph behind it, cuts the photograph's backplate.
fn draw_look(
    run: &SplitRun,
    stream: &mut SampleStream,
    draw: &Draw,
    index: u64,
) -> Result<Look, GenerateError> {
    let inputs = run.inputs;
    let spec = &inputs.recipe.appearance;
    let backgrounds = inputs.environments.backgrounds();
    let settings = AppearanceSettings {
        environment_count: inputs.environments.len(),
        background_count: backgrounds.len(),
        background_probability: spec.background_probability,
        clothing: spec.clothing,
        wardrobe: (spec.garments == GarmentStyle::Geometry).then_some(&spec.wardrobe),
    };
    let mut appearance = draw_appearance(stream.rng(), &settings);
    // The drawn exposure is a variation around the map's calibrated one (docs/SCENES.md).
    if let Some(environment) = inputs.environments.get(appearance.environment) {
        appearance.exposure *= environment.calibrated_exposure;
    }
    let backplate = match (&appearance.background, run.records_only) {
        (Some(choice), false) => {
            let image = &inputs.recipe.image;
            let photo = backgrounds
                .get(choice.index)
                .expect("drawn photograph indices are below the library's size");
            let plate = photo
                .backplate(image.width, image.height, &choice.view())
                .map_err(|source| GenerateError::Background {
                    split: run.split,
                    index,
                    source,
                })?;
            Some(plate)
        }
        _ => None,
    };
    let (body, painted) = if run.records_only {
        (None, None)
    } else {
        (
            Some(CameraBody::of(draw, inputs.model.faces())),
            appearance.clothing(),
        )
    };
    let garments = match (inputs.wardrobe, &appearance.wardrobe, &painted, &body) {
        (Some(wardrobe), Some(look), Some(painted), Some(body)) => {
            let mesh = wardrobe.dress(painted, &look.garments);
            let posed = body.dress(&mesh, wardrobe, draw);
            Some(Dressed { mesh, posed })
        }
        _ => None,
    };
    Ok(Look {
        appearance,
        backplate,
        clothing: painted.map(BakedClothing::new),
        body,
        garments,
    })
}
