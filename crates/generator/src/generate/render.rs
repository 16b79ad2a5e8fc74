//! The rendering stage: every drawn sample of a batch through the renderer, two frames in
//! flight, each finished frame tested (and its sample redrawn if it fails) while the next render.

use std::collections::{BTreeMap, VecDeque};
use std::sync::mpsc;
use std::time::Instant;

use pdhuman_render::{FrameInput, ImageFilter, RenderError, RenderedImages, Renderer};

use crate::appearance::light_tint;

use super::GenerateError;
use super::draw::Pending;
use super::pipeline::SplitRun;
use super::test::{Accepted, Verdict, test_frame};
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
/// The accepted samples come back in index order.
///
/// Each finished frame goes to a test thread (the image tests, and the redraw of a rejected
/// sample) while this thread submits and collects the next ones: this thread's work is serial,
/// and on a fast GPU it bounds the run (`pdhuman bench` prints the rate it allows). Which thread
/// tests, and in which order the verdicts come in, changes nothing in a sample: each is drawn
/// from its own stream.
pub(super) fn render_batch<'a>(
    renderer: &mut dyn FrameRenderer,
    run: &SplitRun,
    queue: Vec<Pending<'a>>,
) -> Result<Vec<Accepted<'a>>, GenerateError> {
    std::thread::scope(|scope| {
        let (frames, frames_to_test) = mpsc::channel::<(Pending<'a>, RenderedImages)>();
        let (verdicts_out, verdicts) = mpsc::channel();
        scope.spawn(move || {
            for (pending, images) in frames_to_test {
                // A closed channel means the render loop stopped on an error: stop testing.
                if verdicts_out.send(test_frame(run, pending, images)).is_err() {
                    break;
                }
            }
        });
        // Returning drops `frames`, which ends the test thread.
        render_and_test(renderer, run, queue.into(), &frames, &verdicts)
    })
}

/// The render loop of [`render_batch`]: submits what is queued, hands each finished frame to the
/// test thread and takes its verdicts, until every sample is accepted.
fn render_and_test<'a>(
    renderer: &mut dyn FrameRenderer,
    run: &SplitRun,
    mut queue: VecDeque<Pending<'a>>,
    frames: &mpsc::Sender<(Pending<'a>, RenderedImages)>,
    verdicts: &mpsc::Receiver<Result<Verdict<'a>, GenerateError>>,
) -> Result<Vec<Accepted<'a>>, GenerateError> {
    let mut tests = Tests {
        frames,
        in_flight: BTreeMap::new(),
        waiting: 0,
        accepted: Vec::with_capacity(queue.len()),
    };
    loop {
        while let Ok(verdict) = verdicts.try_recv() {
            tests.settle(verdict, &mut queue)?;
        }
        if let Some(pending) = queue.pop_front() {
            let rendering = Instant::now();
            renderer
                .submit(&frame_input(&pending), pending.index)
                .map_err(|source| GenerateError::Render {
                    split: run.split,
                    index: pending.index,
                    source,
                })?;
            run.clock.add(Stage::Render, rendering);
            tests.in_flight.insert(pending.index, pending);
            while let Some((tag, images)) = renderer.take_finished() {
                tests.hand_over(tag, images);
            }
            continue;
        }
        // Nothing to submit: wait for the renderer's oldest frame, or else for a verdict.
        let rendering = Instant::now();
        let finished = renderer
            .collect()
            .map_err(|source| GenerateError::Collect {
                split: run.split,
                source,
            })?;
        run.clock.add(Stage::Render, rendering);
        if let Some((tag, images)) = finished {
            tests.hand_over(tag, images);
        } else if tests.waiting > 0 {
            let verdict = verdicts
                .recv()
                .expect("the test thread sends a verdict for every frame");
            tests.settle(verdict, &mut queue)?;
        } else {
            break;
        }
    }
    let mut accepted = tests.accepted;
    accepted.sort_by_key(|a| a.pending.index);
    Ok(accepted)
}

/// The render loop's books: the samples being rendered, the frames with the test thread, and
/// the samples accepted so far.
struct Tests<'a, 's> {
    frames: &'s mpsc::Sender<(Pending<'a>, RenderedImages)>,
    /// By tag (the sample index), the samples submitted and not yet back.
    in_flight: BTreeMap<u64, Pending<'a>>,
    /// Frames with the test thread whose verdicts have not been taken.
    waiting: usize,
    accepted: Vec<Accepted<'a>>,
}

impl<'a> Tests<'a, '_> {
    /// Sends a finished frame, with its sample, to the test thread.
    fn hand_over(&mut self, tag: u64, images: RenderedImages) {
        let pending = self
            .in_flight
            .remove(&tag)
            .expect("the renderer returns the tags it was given");
        self.frames
            .send((pending, images))
            .expect("the test thread runs until the frames stop");
        self.waiting += 1;
    }

    /// Takes a verdict: an accepted sample is kept, a redrawn one queued to render again.
    fn settle(
        &mut self,
        verdict: Result<Verdict<'a>, GenerateError>,
        queue: &mut VecDeque<Pending<'a>>,
    ) -> Result<(), GenerateError> {
        self.waiting -= 1;
        match verdict? {
            Verdict::Accepted(sample) => self.accepted.push(*sample),
            Verdict::Redrawn(pending) => queue.push_back(*pending),
        }
        Ok(())
    }
}

/// The renderer's view of a drawn sample.
fn frame_input<'v>(pending: &'v Pending) -> FrameInput<'v> {
    let body = pending
        .body
        .as_ref()
        .expect("every sample drawn to be rendered has its body's mesh");
    let camera = &pending.draw.camera;
    let r = camera.rotation;
    let a = &pending.appearance;
    FrameInput {
        vertices_cam: &body.vertices,
        normals_cam: Some(&body.normals),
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
        clothing: pending.clothing.as_ref(),
        garments: pending.garments.as_ref().map(|g| g.geometry()),
        backplate: pending.backplate.as_ref(),
        light_tint: light_tint(pending.backplate.as_ref()).map(|c| c as f32),
    }
}
