//! The pipeline without a GPU: a fake renderer returns frames built from what it is given.

use std::collections::VecDeque;
use std::path::Path;
use std::time::Duration;

use pdhuman_body::{BodyKeypoints, BodyModel, NUM_BODY_JOINTS};
use pdhuman_camera::CameraSampler;
use pdhuman_format::Split;
use pdhuman_format::finish::read_records;
use pdhuman_format::manifest::BodyInfo;
use pdhuman_format::record::{CameraRecord, SampleRecord};
use pdhuman_recipe::Recipe;
use pdhuman_render::{EnvironmentLibrary, FrameInput, ImageFilter, RenderError, RenderedImages};
use rand_chacha::ChaCha8Rng;

use super::{FrameRenderer, GenerateError, Inputs, RunOptions, Shard, generate};
use crate::appearance::{Appearance, AppearanceSettings, draw_appearance};
use crate::progress::ProgressMode;
use crate::sample::tests::skeleton_model;
use crate::sample::{Draw, DrawSettings, DrawnPose, PoseProvider, Rejection, SampleStream};
use crate::seed::sample_seed;
use pdhuman_recipe::GarmentStyle;

/// The rest pose, never self-intersecting.
struct RestPose;

impl PoseProvider for RestPose {
    fn draw(&self, _rng: &mut ChaCha8Rng) -> DrawnPose {
        DrawnPose {
            global_orient: [0.0; 3],
            body_pose: [[0.0; 3]; NUM_BODY_JOINTS - 1],
            source: "rest".into(),
        }
    }

    fn intersects_itself(&self, _joints: &[[f64; 3]; NUM_BODY_JOINTS], _height_m: f64) -> bool {
        false
    }
}

/// Fails the submission of one tag the second time it comes (its redraw), after frames of other
/// samples have gone to the test thread: the run must stop with that sample's error, not hang.
struct FailingRenderer {
    inner: FakeRenderer,
    fails: u64,
}

impl FrameRenderer for FailingRenderer {
    fn adapter_json(&self) -> serde_json::Value {
        self.inner.adapter_json()
    }

    fn submit(&mut self, frame: &FrameInput, tag: u64) -> Result<(), RenderError> {
        if tag == self.fails && self.inner.submitted.contains(&tag) {
            return Err(RenderError::InvalidFrame {
                field: "vertices_cam",
                expected: "a frame this renderer can draw".into(),
                found: "the test's refusal".into(),
            });
        }
        self.inner.submit(frame, tag)
    }

    fn take_finished(&mut self) -> Option<(u64, RenderedImages)> {
        self.inner.take_finished()
    }

    fn collect(&mut self) -> Result<Option<(u64, RenderedImages)>, RenderError> {
        self.inner.collect()
    }

    fn hand_over_filtering(&mut self) -> ImageFilter {
        self.inner.hand_over_filtering()
    }
}

#[test]
fn a_render_error_stops_the_run_with_its_sample_and_records_nothing_of_it() {
    let fixture = Fixture::new(6);
    let dir = tempfile::tempdir().unwrap();
    let mut renderer = FailingRenderer {
        inner: FakeRenderer::default(),
        fails: 4,
    };
    let err = generate(
        &fixture.inputs(),
        &fixture.train_options(dir.path()),
        Some(&mut renderer),
    )
    .expect_err("the refused frame fails the run");
    assert!(
        matches!(err, GenerateError::Render { index: 4, .. }),
        "{err}"
    );
    assert!(err.to_string().contains("train sample 4"), "{err}");
    assert!(!journal_indices(dir.path()).contains(&4));
}

/// The first frame of every tag shows no body; later ones show one body pixel at half the
/// pelvis depth (vertex 0 of the skeleton model is the pelvis), so their tau is 2 T_z / pelvis z,
/// and a person mask of that pixel and the one to its right (a garment beside the body). Two
/// frames stay in flight, as on a GPU.
#[derive(Default)]
struct FakeRenderer {
    submitted: Vec<u64>,
    in_flight: VecDeque<(u64, RenderedImages)>,
}

/// The pixel (64, 64) of [`FakeRenderer`]'s 128x128 frames.
const BODY_PIXEL: usize = 64 * 128 + 64;

impl FrameRenderer for FakeRenderer {
    fn adapter_json(&self) -> serde_json::Value {
        serde_json::json!({"name": "fake"})
    }

    fn submit(&mut self, frame: &FrameInput, tag: u64) -> Result<(), RenderError> {
        let (width, height) = (128, 128);
        let pixels = (width * height) as usize;
        let mut depth = vec![0.0; pixels];
        let mut mask = vec![0; pixels];
        if self.submitted.contains(&tag) {
            depth[BODY_PIXEL] = frame.vertices_cam[0][2] / 2.0;
            mask[BODY_PIXEL..BODY_PIXEL + 2].fill(255);
        }
        self.submitted.push(tag);
        let images = RenderedImages {
            width,
            height,
            rgb: vec![90; pixels * 3],
            part: vec![0; pixels],
            uv: vec![[0.0; 2]; pixels],
            depth,
            mask,
        };
        self.in_flight.push_back((tag, images));
        Ok(())
    }

    fn take_finished(&mut self) -> Option<(u64, RenderedImages)> {
        if self.in_flight.len() > 2 {
            self.in_flight.pop_front()
        } else {
            None
        }
    }

    fn collect(&mut self) -> Result<Option<(u64, RenderedImages)>, RenderError> {
        Ok(self.in_flight.pop_front())
    }

    fn hand_over_filtering(&mut self) -> ImageFilter {
        ImageFilter::NONE
    }
}

struct Fixture {
    recipe: Recipe,
    model: BodyModel,
    keypoints: BodyKeypoints,
    environments: EnvironmentLibrary,
}

impl Fixture {
    fn new(train_count: u64) -> Self {
        let mut recipe = Recipe::from_str(
            include_str!("../../../../manifests/ci-tiny.toml"),
            "manifests/ci-tiny.toml",
        )
        .unwrap();
        recipe.splits.train.count = train_count;
        Fixture {
            recipe,
            model: skeleton_model(),
            keypoints: BodyKeypoints::default(),
            environments: EnvironmentLibrary::procedural(),
        }
    }

    fn inputs(&self) -> Inputs<'_> {
        Inputs {
            recipe: &self.recipe,
            model: &self.model,
            keypoints: &self.keypoints,
            body: BodyInfo {
                kind: "file".into(),
                file_name: "skeleton.npz".into(),
                sha256: "0".repeat(64),
                vertices: self.model.num_vertices(),
                landmarks: false,
                extra_joints: false,
                h36m_joints: false,
            },
            poses: &RestPose,
            environments: &self.environments,
            wardrobe: None,
        }
    }

    fn train_options(&self, out_dir: &Path) -> RunOptions {
        RunOptions {
            out_dir: out_dir.to_path_buf(),
            splits: vec![Split::Train],
            shard: Shard::WHOLE,
            resume: false,
            force: false,
            progress: ProgressMode::Quiet,
        }
    }

    /// Sample `index` of the train split drawn afresh from its stream: the draw after
    /// `rejected` (counted against the stream first, as a failed image test does), or the first.
    fn fresh_draw(
        &self,
        index: u64,
        rejected: Option<Rejection>,
        records_only: bool,
    ) -> (Draw, Appearance) {
        let recipe = &self.recipe;
        let cameras = CameraSampler::new(&recipe.camera.ranges).unwrap();
        let settings = DrawSettings {
            width: 128,
            height: 128,
            betas_std: recipe.body.betas_std,
            betas_clip: recipe.body.betas_clip,
            near_m: recipe.camera.near_m,
            min_visible_fraction: recipe.camera.min_visible_fraction,
            tau_min: recipe.splits.train.tau_min,
            tau_max: recipe.splits.train.tau_max,
        };
        let look = AppearanceSettings {
            environment_count: self.environments.len(),
            background_count: 0,
            background_probability: 1.0,
            clothing: true,
            wardrobe: (recipe.appearance.garments == GarmentStyle::Geometry)
                .then_some(&recipe.appearance.wardrobe),
        };
        let seed = sample_seed(recipe.seed, Split::Train, index);
        let mut stream = SampleStream::new(&self.model, &cameras, &RestPose, &settings, seed);
        let mut draw = stream.next_draw(records_only).unwrap();
        let mut appearance = draw_appearance(stream.rng(), &look);
        if let Some(reason) = rejected {
            stream.reject(reason);
            draw = stream.next_draw(records_only).unwrap();
            appearance = draw_appearance(stream.rng(), &look);
        }
        (draw, appearance)
    }
}

fn journal_indices(dir: &Path) -> Vec<u64> {
    read_records(dir, Split::Train)
        .unwrap()
        .iter()
        .map(|r| r.index)
        .collect()
}

#[test]
fn a_frame_that_shows_no_body_is_redrawn_from_the_samples_own_stream() {
    let fixture = Fixture::new(3);
    let dir = tempfile::tempdir().unwrap();
    let mut renderer = FakeRenderer::default();
    generate(
        &fixture.inputs(),
        &fixture.train_options(dir.path()),
        Some(&mut renderer),
    )
    .unwrap();

    // Every sample went to the renderer twice: once drawn, once redrawn.
    let mut submitted = renderer.submitted.clone();
    submitted.sort();
    assert_eq!(submitted, [0, 0, 1, 1, 2, 2]);
    let records = read_records(dir.path(), Split::Train).unwrap();
    assert_eq!(journal_indices(dir.path()), [0, 1, 2]);
    for record in &records {
        let (first, _) = fixture.fresh_draw(record.index, None, false);
        let (redrawn, look) = fixture.fresh_draw(record.index, Some(Rejection::EmptyImage), false);
        assert_eq!(record.camera, CameraRecord::from(&redrawn.camera));
        assert_ne!(record.camera, CameraRecord::from(&first.camera));
        assert_eq!(record.body.betas, redrawn.betas);
        let environment = fixture.environments.get(look.environment).unwrap();
        assert_eq!(
            record.appearance.exposure,
            look.exposure * environment.calibrated_exposure
        );
        assert_eq!(record.appearance.clothing, look.outfit);
        assert_eq!(record.rejections.get("empty_image"), Some(&1));
        // The one body pixel lies at half the pelvis depth; tau = T_z / that depth, 2 when T_z (SMPL's
        // transl z) equals the pelvis depth.
        let tau = record.tau.unwrap();
        let expected = record.t_z / (record.pelvis_cam[2] / 2.0);
        assert!((tau - expected).abs() < 1e-5, "{tau} vs {expected}");
        assert_eq!(record.bbox_xywh, [64.0, 64.0, 1.0, 1.0]);
        let files = record.files.as_ref().unwrap();
        assert!(
            files
                .all()
                .iter()
                .all(|f| dir.path().join(&f.path).is_file())
        );
        // The mask file is the renderer's mask, encoded, and the record holds its hash.
        let mask = std::fs::read(dir.path().join(&files.mask.path)).unwrap();
        let mut expected = vec![0; 128 * 128];
        expected[BODY_PIXEL..BODY_PIXEL + 2].fill(255);
        assert_eq!(
            mask,
            pdhuman_format::files::encode_mask_png(&expected, 128, 128).unwrap()
        );
        assert_eq!(files.mask.sha256, pdhuman_format::files::sha256_hex(&mask));
        assert_eq!(
            files.mask.path,
            format!("images/train/mask/{}.png", record.id)
        );
    }
}

#[test]
fn a_records_only_run_commits_every_sample_in_index_order() {
    // More than one batch, so the drawing, writing and committing threads all take turns.
    let count = super::BATCH_SIZE as u64 + 8;
    let fixture = Fixture::new(count);
    let dir = tempfile::tempdir().unwrap();
    let summary = generate(&fixture.inputs(), &fixture.train_options(dir.path()), None).unwrap();

    assert_eq!(journal_indices(dir.path()), (0..count).collect::<Vec<_>>());
    let records: Vec<SampleRecord> = read_records(dir.path(), Split::Train).unwrap();
    for record in &records {
        assert_eq!(record.split, Split::Train);
        assert_eq!(record.seed, sample_seed(0, Split::Train, record.index));
        assert!(record.files.is_none() && record.tau.is_none());
    }
    for index in [0, count - 1] {
        let (draw, _) = fixture.fresh_draw(index, None, true);
        assert_eq!(
            records[index as usize].camera,
            CameraRecord::from(&draw.camera)
        );
    }
    let train = &summary.manifest.splits[&Split::Train];
    assert_eq!((train.done, train.range), (count, [0, count]));
    assert!(summary.manifest.complete);
    // Timings are this run's: drawing took time, nothing was rendered.
    assert!(summary.stage_times.draw > Duration::ZERO);
    assert_eq!(summary.stage_times.render, Duration::ZERO);
}
