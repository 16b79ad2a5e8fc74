//! `pdhuman bench --quality N`: each antialiasing mode's edges against a 16x supersampled
//! reference (pdhuman_render::quality) on the bench's standing body and N scenes the recipe
//! draws, with each mode's renderer frames/s measured alternately in the same run.

use std::collections::VecDeque;
use std::path::Path;
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use pdhuman_format::Split;
use pdhuman_generator::generate::{FrameRenderer, Inputs, RunOptions, Shard, generate};
use pdhuman_generator::progress::ProgressMode;
use pdhuman_generator::scene;
use pdhuman_recipe::Recipe;
use pdhuman_render::quality::{
    EdgeError, QualityError, REFERENCE_FACTOR, edge_error, supersampled,
};
use pdhuman_render::{
    Antialiasing, EnvironmentLibrary, FrameInput, ImageFilter, RenderError, RenderedImages,
    Renderer,
};

/// Every mode's renderer, and the none-antialiased one at [`REFERENCE_FACTOR`] times the size.
/// As a [`FrameRenderer`] it renders each frame the generator submits in every mode, adds up the
/// errors, and hands the generator the none-antialiased images (for its image tests).
struct QualityProbe {
    modes: Vec<(Antialiasing, Renderer, EdgeError)>,
    reference: Renderer,
    finished: VecDeque<(u64, RenderedImages)>,
    frames: u64,
}

impl QualityProbe {
    fn open(
        recipe: &Recipe,
        model: &pdhuman_body::BodyModel,
        env: &EnvironmentLibrary,
    ) -> Result<Self> {
        let topology = scene::mesh_topology(model);
        let open = |antialiasing, factor: u32| {
            let mut recipe = recipe.clone();
            recipe.image.antialiasing = antialiasing;
            recipe.image.width *= factor;
            recipe.image.height *= factor;
            scene::open_renderer(&recipe, model, &topology, env)
        };
        let modes = [Antialiasing::None, Antialiasing::Fxaa, Antialiasing::Msaa4]
            .into_iter()
            .map(|a| Ok((a, open(a, 1)?, EdgeError::default())))
            .collect::<Result<_, RenderError>>()?;
        Ok(QualityProbe {
            modes,
            reference: open(Antialiasing::None, REFERENCE_FACTOR)?,
            finished: VecDeque::new(),
            frames: 0,
        })
    }

    /// Renders `frame` in every mode and adds its errors; the none-antialiased images back.
    fn measure(&mut self, frame: &FrameInput) -> Result<RenderedImages, RenderError> {
        let reference = self
            .reference
            .render(&supersampled(frame).map_err(gpu_input)?)?;
        let mut unfiltered = None;
        for (antialiasing, renderer, error) in &mut self.modes {
            let images = renderer.render(frame)?;
            *error += edge_error(&images, &reference).map_err(gpu_input)?;
            if *antialiasing == Antialiasing::None {
                unfiltered = Some(images);
            }
        }
        self.frames += 1;
        Ok(unfiltered.expect("the none mode is measured"))
    }
}

/// A frame the quality measurement cannot take, as the renderer error the generator reports.
fn gpu_input(e: QualityError) -> RenderError {
    RenderError::InvalidFrame {
        field: "quality reference",
        expected: "a frame that can be supersampled".into(),
        found: e.to_string(),
    }
}

impl FrameRenderer for QualityProbe {
    fn adapter_json(&self) -> serde_json::Value {
        serde_json::to_value(self.reference.adapter()).expect("adapter info serialises")
    }

    fn submit(&mut self, frame: &FrameInput, tag: u64) -> Result<(), RenderError> {
        let images = self.measure(frame)?;
        self.finished.push_back((tag, images));
        Ok(())
    }

    fn take_finished(&mut self) -> Option<(u64, RenderedImages)> {
        self.finished.pop_front()
    }

    /// The images it returns are the `none` renderer's: nothing to filter.
    fn hand_over_filtering(&mut self) -> ImageFilter {
        ImageFilter::NONE
    }

    fn collect(&mut self) -> Result<Option<(u64, RenderedImages)>, RenderError> {
        Ok(self.finished.pop_front())
    }
}

/// Measures and prints the table. `inputs` are the recipe's (with `scenes` training samples),
/// `standing` the bench's standing-body frame, `frames` how many draws time each mode.
pub fn run(inputs: &Inputs, scratch: &Path, standing: &FrameInput, frames: u32) -> Result<()> {
    let mut probe = QualityProbe::open(inputs.recipe, inputs.model, inputs.environments)?;
    probe.measure(standing)?;
    let options = RunOptions {
        out_dir: scratch.to_path_buf(),
        splits: vec![Split::Train],
        shard: Shard::WHOLE,
        resume: false,
        force: false,
        progress: ProgressMode::Quiet,
    };
    let generated = generate(inputs, &options, Some(&mut probe));
    let removed = std::fs::remove_dir_all(scratch);
    generated?;
    removed.with_context(|| format!("removing the scratch dataset {}", scratch.display()))?;

    // Alternated rounds, so each mode's figure sees the same load on a shared machine.
    const ROUNDS: u32 = 3;
    let per_round = frames.div_ceil(ROUNDS);
    let mut times = vec![Duration::ZERO; probe.modes.len()];
    for _ in 0..ROUNDS {
        for ((_, renderer, _), time) in probe.modes.iter_mut().zip(&mut times) {
            let started = Instant::now();
            for _ in 0..per_round {
                // Read back too: FXAA filters the read-back image.
                renderer.render(standing)?;
            }
            *time += started.elapsed();
        }
    }
    println!(
        "edges against a {0}x{0}-sample-per-pixel reference (linear-light box filter) over {1} \
         frames (the standing body and {2} drawn scenes):",
        REFERENCE_FACTOR,
        probe.frames,
        probe.frames - 1
    );
    println!("  mode    band PSNR (dB)  image PSNR (dB)  render + readback (frames/s)");
    for ((antialiasing, _, error), time) in probe.modes.iter().zip(&times) {
        println!(
            "  {:<6}  {:>14.2}  {:>15.2}  {:>27.1}",
            antialiasing.name(),
            error.band.psnr_db(),
            error.image.psnr_db(),
            f64::from(per_round * ROUNDS) / time.as_secs_f64()
        );
    }
    Ok(())
}
