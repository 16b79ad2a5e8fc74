//! The rendering stage: every drawn sample of a batch through the renderer, two frames in
//! flight, each finished frame tested (and its sample redrawn if it fails) while the next render.

use std::collections::BTreeMap;
use std::time::Instant;

use pdhuman_render::{Clothing, FrameInput, ImageFilter, RenderError, RenderedImages, Renderer};

use crate::appearance::light_tint;

use super::GenerateError;
use super::draw::Pending;
use super::pipeline::SplitRun;
use super::test::{Accepted, test_frame};
use super::timing::Stage;

/// What the generator needs of a renderer: frames go in tagged, images come back with their
/// tags, in submission order. [`Renderer`] is the real one; tests use one that returns frames
/// they construct, so the pipeline and its redraws run without a GPU.
pub trait FrameRenderer {
    /// The adapter that renders, as `dataset.json` records it.
    fn adapter_json(&self) -> serde_json::Value;
    /// Queues a frame; its images come back with `tag`.
    fn submit(&mut self, frame: &FrameInput, tag: u64) -> Result<(), RenderError>;
    /// A frame that has already finished, without waiting.
    fn take_finished(&mut self) -> Option<(u64, RenderedImages)>;
    /// The oldest queued frame's images, waiting for them; `None` when nothing is queued.
    fn collect(&mut self) -> Result<Option<(u64, RenderedImages)>, RenderError>;
    /// Takes over the filter its images still need (see [`Renderer::hand_over_filtering`]):
    /// the writer applies it on the encode workers.
    fn hand_over_filtering(&mut self) -> ImageFilter;
}

impl FrameRenderer for Renderer {
    fn adapter_json(&self) -> serde_json::Value {
        serde_json::to_value(self.adapter()).expect("adapter info serialises")
    }

    fn submit(&mut self, frame: &FrameInput, tag: u64) -> Result<(), RenderError> {
        Renderer::submit(self, frame, tag)
    }

    fn take_finished(&mut self) -> Option<(u64, RenderedImages)> {
        Renderer::take_finished(self)
    }

    fn collect(&mut self) -> Result<Option<(u64, RenderedImages)>, RenderError> {
        Renderer::collect(self)
    }

    fn hand_over_filtering(&mut self) -> ImageFilter {
        Renderer::hand_over_filtering(self)
    }
}

/// Renders every sample of the batch, redrawing those whose images fail a test, until all pass.
/// Each finished frame is tested while the next ones render. The accepted samples come back in
/// index order.
pub(super) fn render_batch<'a>(
    renderer: &mut dyn FrameRenderer,
    run: &SplitRun,
    mut queue: Vec<Pending<'a>>,
) -> Result<Vec<Accepted<'a>>, GenerateError> {
    let mut accepted = Vec::with_capacity(queue.len());
    let mut in_flight: BTreeMap<u64, Pending<'a>> = BTreeMap::new();
    let mut test = |tag, images, queue: &mut Vec<Pending<'a>>, in_flight: &mut BTreeMap<_, _>| {
        let pending = in_flight
            .remove(&tag)
            .expect("the renderer returns the tags it was given");
        test_frame(run, pending, images, &mut accepted, queue)
    };
    while !queue.is_empty() {
        for pending in std::mem::take(&mut queue) {
            let rendering = Instant::now();
            let vertices: Vec<[f32; 3]> = pending
                .draw
                .vertices_cam
                .iter()
                .map(|p| p.map(|c| c as f32))
                .collect();
            let clothing = pending.appearance.clothing();
            renderer
                .submit(
                    &frame_input(&pending, &vertices, clothing.as_ref()),
                    pending.index,
                )
                .map_err(|source| GenerateError::Render {
                    split: run.split,
                    index: pending.index,
                    source,
                })?;
            run.clock.add(Stage::Render, rendering);
            in_flight.insert(pending.index, pending);
            while let Some((tag, images)) = renderer.take_finished() {
                test(tag, images, &mut queue, &mut in_flight)?;
            }
        }
        loop {
            let rendering = Instant::now();
            let finished = renderer
                .collect()
                .map_err(|source| GenerateError::Collect {
                    split: run.split,
                    source,
                })?;
            run.clock.add(Stage::Render, rendering);
            let Some((tag, images)) = finished else { break };
            test(tag, images, &mut queue, &mut in_flight)?;
        }
    }
    accepted.sort_by_key(|a| a.pending.index);
    Ok(accepted)
}

/// The renderer's view of a drawn sample.
fn frame_input<'v>(
    pending: &'v Pending,
    vertices: &'v [[f32; 3]],
    clothing: Option<&'v Clothing>,
) -> FrameInput<'v> {
    let camera = &pending.draw.camera;
    let r = camera.rotation;
    let a = &pending.appearance;
    FrameInput {
        vertices_cam: vertices,
        fx: camera.intrinsics.fx as f32,
        fy: camera.intrinsics.fy as f32,
        cx: camera.intrinsics.cx as f32,
        cy: camera.intrinsics.cy as f32,
        camera_to_world: std::array::from_fn(|i| std::array::from_fn(|j| r[j][i] as f32)),
        environment: a.environment,
        environment_rotation_deg: a.environment_rotation_deg as f32,
        exposure: a.exposure as f32,
        skin_tone: a.skin_tone.map(|c| c as f32),
        roughness: a.roughness as f32,
        clothing,
        backplate: pending.backplate.as_ref(),
        light_tint: light_tint(pending.backplate.as_ref()).map(|c| c as f32),
    }
}
