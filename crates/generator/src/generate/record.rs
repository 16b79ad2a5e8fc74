//! A sample's record from what was drawn and labelled: the one place that decides which drawn
//! value goes into which field of `samples/{split}.jsonl`.

use pdhuman_camera::WeakPerspective;
use pdhuman_format::record::{
    AppearanceRecord, BackgroundRecord, BodyRecord, CameraRecord, SampleFiles, SampleRecord,
    WeakPerspectiveRecord, sample_id,
};

use crate::appearance::light_tint;
use crate::dressing::WardrobeLook;
use crate::labels::keypoints;
use pdhuman_wardrobe::Named;

use super::Inputs;
use super::draw::Pending;
use super::pipeline::SplitRun;

/// What the labelling of an accepted sample found.
pub(super) struct SampleLabels {
    /// The distortion image's maximum; `None` without an image.
    pub tau: Option<f64>,
    pub bbox: [f64; 4],
    pub weak: WeakPerspective,
    pub joints2d: Vec<[f64; 2]>,
    pub joints_visible: Vec<bool>,
    /// Whether the sample was rendered.
    pub rendered: bool,
}

/// The record of an accepted sample.
pub(super) fn sample_record(
    run: &SplitRun,
    pending: &Pending,
    labels: SampleLabels,
    files: Option<SampleFiles>,
) -> SampleRecord {
    let recipe = run.inputs.recipe;
    let draw = &pending.draw;
    let figures = &draw.figures;
    SampleRecord {
        id: sample_id(pending.index),
        split: run.split,
        index: pending.index,
        seed: pending.seed,
        files,
        image_size: [recipe.image.width, recipe.image.height],
        camera: CameraRecord::from(&draw.camera),
        body: body_record(run.inputs, pending),
        pelvis_cam: draw.joints_cam[0],
        t_z: draw.t_z(),
        transl_z: draw.params_cam.transl[2],
        joints3d_cam: draw.joints_cam.to_vec(),
        joints2d: labels.joints2d,
        joints_visible: labels.joints_visible,
        keypoints: Some(keypoints(
            run.inputs.keypoints,
            &draw.vertices_cam,
            &draw.joints_cam,
            &draw.camera.intrinsics,
        )),
        bbox_xywh: labels.bbox,
        weak_perspective: WeakPerspectiveRecord::from(&labels.weak),
        tau: labels.tau,
        tau_vertices: figures.tau_vertices,
        min_depth_m: figures.min_depth_m,
        visible_vertex_fraction: figures.visible_vertex_fraction,
        truncated: figures.visible_vertex_fraction < 1.0,
        appearance: appearance_record(run.inputs, pending, labels.rendered),
        rejections: pending
            .stream
            .rejections
            .iter()
            .map(|(k, v)| (k.to_string(), *v))
            .collect(),
    }
}

/// The SMPL parameters of the draw, in both frames.
fn body_record(inputs: &Inputs, pending: &Pending) -> BodyRecord {
    let draw = &pending.draw;
    BodyRecord {
        model_sha256: inputs.body.sha256.clone(),
        gender: inputs.recipe.body.gender.to_string(),
        betas: draw.betas.clone(),
        global_orient: draw.params_cam.global_orient,
        body_pose: draw.params_cam.body_pose.to_vec(),
        transl: draw.params_cam.transl,
        global_orient_world: draw.pose.global_orient,
        transl_world: draw.transl_world,
        pose_source: draw.pose.source.clone(),
    }
}

/// The drawn look, with the library's ids for the environment and photograph indices.
fn appearance_record(inputs: &Inputs, pending: &Pending, rendered: bool) -> AppearanceRecord {
    let a = &pending.appearance;
    let environment = inputs
        .environments
        .get(a.environment)
        .map(|e| e.id.clone())
        .unwrap_or_default();
    AppearanceRecord {
        environment,
        environment_rotation_deg: a.environment_rotation_deg,
        exposure: a.exposure,
        skin_tone_position: a.skin_tone_position,
        skin_tone: a.skin_tone,
        roughness: a.roughness,
        background: a.background.map(|b| BackgroundRecord {
            id: inputs
                .environments
                .backgrounds()
                .get(b.index)
                .map(|p| p.id.clone())
                .unwrap_or_default(),
            zoom: b.zoom,
            centre: b.centre,
            mirrored: b.mirrored,
        }),
        // A records-only sample with a photograph has no backplate, whose pixels give the tint.
        light_tint: (rendered || a.background.is_none())
            .then(|| light_tint(pending.backplate.as_ref())),
        clothing: a.outfit.clone(),
        hair: a.hair.clone(),
        garments: a.wardrobe.as_ref().map(WardrobeLook::worn),
        hair_style: a
            .wardrobe
            .as_ref()
            .map(|w| w.garments.hair.style.name().to_owned()),
        shoes: a
            .wardrobe
            .as_ref()
            .map(|w| w.garments.shoes.name().to_owned()),
    }
}
