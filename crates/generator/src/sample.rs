//! Drawing one sample: shape, pose and a dolly-zoom camera, posed into the camera frame.
//!
//! Every random number of sample i comes from its own stream ([`crate::seed::sample_rng`]), drawn
//! in a fixed order, so the sample is a pure function of (master seed, split, i). A draw that
//! fails a validity test is rejected and the next draw continues the same stream; the reasons are
//! counted and recorded with the sample.

use std::collections::BTreeMap;

use glam::{DMat3, DQuat, DVec3};
use pdhuman_body::{BodyModel, NUM_BODY_JOINTS, SmplParams};
use pdhuman_camera::{BodyExtent, Camera, CameraSampler};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use crate::labels::{VertexFigures, vertex_figures};

/// A pose drawn for a sample, with where it came from (`library:walk#3`, `amass:FILE#120`).
#[derive(Debug, Clone, PartialEq)]
pub struct DrawnPose {
    pub global_orient: [f64; 3],
    pub body_pose: [[f64; 3]; NUM_BODY_JOINTS - 1],
    pub source: String,
}

/// Where poses come from. Implementations must draw only from the given stream.
pub trait PoseProvider: Sync {
    fn draw(&self, rng: &mut ChaCha8Rng) -> DrawnPose;

    /// Whether the posed joints show the body badly intersecting itself (the pose is then
    /// rejected). `height_m` scales the limb thicknesses.
    fn intersects_itself(&self, joints: &[[f64; 3]; NUM_BODY_JOINTS], height_m: f64) -> bool;

    /// The installed motion files the poses come from, for `dataset.json`'s assets.
    fn motion_assets(&self) -> &[MotionAsset] {
        &[]
    }
}

/// A motion file of an installed asset set that poses are drawn from.
#[derive(Debug, Clone, PartialEq)]
pub struct MotionAsset {
    /// `<set>:<file stem>`, e.g. `deepmimic-pybullet:humanoid3d_walk`.
    pub id: String,
    pub sha256: String,
    /// The set's licence.
    pub license: Option<String>,
}

impl PoseProvider for pdhuman_pose::PoseSampler {
    fn draw(&self, rng: &mut ChaCha8Rng) -> DrawnPose {
        let pose = self.sample(rng);
        DrawnPose {
            global_orient: pose.global_orient,
            body_pose: pose.body_pose,
            source: pose.source,
        }
    }

    fn intersects_itself(&self, joints: &[[f64; 3]; NUM_BODY_JOINTS], height_m: f64) -> bool {
        let check = self.sampling().collision;
        check.enabled && pdhuman_pose::intersects_itself(joints, height_m, check.tolerance_m)
    }
}

/// A body's standing height estimated from its rest joints (head to ankles), scaled by the
/// ratio of a nominal adult's height to the same joint span.
fn height_from_rest_joints(rest: &[[f64; 3]; NUM_BODY_JOINTS]) -> f64 {
    const HEAD: usize = 15;
    const ANKLES: [usize; 2] = [7, 8];
    let span =
        |j: &[[f64; 3]; NUM_BODY_JOINTS]| j[HEAD][1] - (j[ANKLES[0]][1] + j[ANKLES[1]][1]) / 2.0;
    pdhuman_pose::ADULT_HEIGHT_M * span(rest) / span(&pdhuman_pose::NOMINAL_REST_JOINTS)
}

/// The per-split settings that drawing needs, resolved from the recipe.
#[derive(Debug, Clone)]
pub struct DrawSettings {
    pub width: u32,
    pub height: u32,
    pub betas_std: f64,
    pub betas_clip: f64,
    pub near_m: f64,
    pub min_visible_fraction: f64,
    /// Accept only `tau_min <= tau < tau_max` (tau from the image, or `tau_vertices` when no
    /// image is rendered).
    pub tau_min: f64,
    pub tau_max: f64,
}

impl DrawSettings {
    /// The settings of the split `spec` of `recipe`.
    pub fn of(recipe: &pdhuman_recipe::Recipe, spec: &pdhuman_recipe::SplitSpec) -> Self {
        DrawSettings {
            width: recipe.image.width,
            height: recipe.image.height,
            betas_std: recipe.body.betas_std,
            betas_clip: recipe.body.betas_clip,
            near_m: recipe.camera.near_m,
            min_visible_fraction: recipe.camera.min_visible_fraction,
            tau_min: spec.tau_min,
            tau_max: spec.tau_max,
        }
    }
}

/// Why a draw was rejected; the names are the keys of the `rejections` counts in records and
/// in `dataset.json`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Rejection {
    /// The dolly-zoom radius fell outside the distance range.
    Radius,
    /// A body vertex was closer to the camera than the near plane (or behind it).
    NearPlane,
    /// Less of the body than the recipe's minimum was inside the image.
    VisibleFraction,
    /// tau outside the split's filter.
    Tau,
    /// The rendered image showed no body pixel.
    EmptyImage,
    /// The pose source rejected the pose (for example a self-intersecting pose).
    Pose,
}

impl Rejection {
    pub fn name(self) -> &'static str {
        match self {
            Rejection::Radius => "radius",
            Rejection::NearPlane => "near_plane",
            Rejection::VisibleFraction => "visible_fraction",
            Rejection::Tau => "tau",
            Rejection::EmptyImage => "empty_image",
            Rejection::Pose => "pose",
        }
    }
}

/// Counts of rejected draws by reason, in a stable order.
pub type RejectionCounts = BTreeMap<&'static str, u64>;

/// One accepted draw: everything about a sample that does not need an image.
#[derive(Debug, Clone)]
pub struct Draw {
    pub betas: Vec<f64>,
    pub pose: DrawnPose,
    /// World-frame SMPL translation (the pelvis sits at the world origin).
    pub transl_world: [f64; 3],
    pub camera: Camera,
    /// Camera-frame SMPL parameters: `forward(params_cam)` is the body in the camera frame.
    pub params_cam: SmplParams,
    pub vertices_cam: Vec<[f64; 3]>,
    pub joints_cam: [[f64; 3]; NUM_BODY_JOINTS],
    pub figures: VertexFigures,
}

impl Draw {
    /// Zolly's T_z: the z of SMPL's `transl` in the camera frame (its online distortion target is
    /// `transl_z / depth`). The pelvis depth is `joints_cam[0][2]`, `J0_z(betas)` more.
    pub fn t_z(&self) -> f64 {
        self.params_cam.transl[2]
    }
}

/// An error that stops the run (as opposed to a rejected draw).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DrawError {
    #[error("body model: {0}")]
    Body(#[from] pdhuman_body::BodyError),
    #[error("camera: {0}")]
    Camera(#[from] pdhuman_camera::CameraError),
    #[error("recipe: {0}")]
    Recipe(String),
    #[error(
        "no valid draw after {attempts} attempts (rejections: {counts:?}); the recipe's ranges \
         and filters cannot be met together"
    )]
    TooManyRejections {
        attempts: u32,
        counts: RejectionCounts,
    },
}

/// Upper bound on draws per sample before the recipe is declared unsatisfiable.
pub const MAX_ATTEMPTS: u32 = 10_000;

/// The state of one sample's stream: drawing continues where it stopped when a rendered image
/// rejects a draw.
pub struct SampleStream<'a> {
    model: &'a BodyModel,
    cameras: &'a CameraSampler,
    poses: &'a dyn PoseProvider,
    settings: &'a DrawSettings,
    rng: ChaCha8Rng,
    attempts: u32,
    pub rejections: RejectionCounts,
}

impl<'a> SampleStream<'a> {
    pub fn new(
        model: &'a BodyModel,
        cameras: &'a CameraSampler,
        poses: &'a dyn PoseProvider,
        settings: &'a DrawSettings,
        seed: u64,
    ) -> Self {
        Self {
            model,
            cameras,
            poses,
            settings,
            rng: crate::seed::sample_rng(seed),
            attempts: 0,
            rejections: BTreeMap::new(),
        }
    }

    /// The stream itself, for draws that follow the geometry (appearance).
    pub fn rng(&mut self) -> &mut ChaCha8Rng {
        &mut self.rng
    }

    /// Counts a rejection decided outside the stream (from the rendered image).
    pub fn reject(&mut self, reason: Rejection) {
        self.count(reason, 1);
    }

    fn count(&mut self, reason: Rejection, n: u64) {
        if n > 0 {
            *self.rejections.entry(reason.name()).or_insert(0) += n;
        }
    }

    /// The next valid draw. `tau_from_vertices` applies the tau filter to `tau_vertices` (records
    /// only); otherwise the caller applies it to the rendered image, and only the lower bound is
    /// checked here: the image's tau never exceeds `tau_vertices` (a pixel's depth interpolates
    /// its triangle's vertex depths, so it is at least the nearest vertex's), so a draw with
    /// `tau_vertices < tau_min` cannot pass and need not be rendered.
    pub fn next_draw(&mut self, tau_from_vertices: bool) -> Result<Draw, DrawError> {
        loop {
            if self.attempts >= MAX_ATTEMPTS {
                return Err(DrawError::TooManyRejections {
                    attempts: self.attempts,
                    counts: self.rejections.clone(),
                });
            }
            self.attempts += 1;
            match self.try_draw(tau_from_vertices)? {
                Ok(draw) => return Ok(draw),
                Err(reason) => self.count(reason, 1),
            }
        }
    }

    fn try_draw(&mut self, tau_from_vertices: bool) -> Result<Result<Draw, Rejection>, DrawError> {
        let s = self.settings;
        let normal = Normal::new(0.0, s.betas_std)
            .map_err(|e| DrawError::Recipe(format!("body.betas_std: {e}")))?;
        // A truncated normal: out-of-range coefficients are redrawn, never clamped, so no value
        // piles up at the bound.
        let betas: Vec<f64> = (0..self.model.num_betas())
            .map(|_| {
                loop {
                    let b = normal.sample(&mut self.rng);
                    if b.abs() <= s.betas_clip {
                        break b;
                    }
                }
            })
            .collect();
        let pose = self.poses.draw(&mut self.rng);
        let shape = self.model.rest_shape(&betas)?;
        let rest = shape.joints();
        let j0 = rest[0];
        let transl_world = [-j0[0], -j0[1], -j0[2]];
        let world = self.model.forward_from(
            &shape,
            &SmplParams {
                betas: betas.clone(),
                global_orient: pose.global_orient,
                body_pose: pose.body_pose,
                transl: transl_world,
            },
        )?;
        if self
            .poses
            .intersects_itself(&world.joints, height_from_rest_joints(rest))
        {
            return Ok(Err(Rejection::Pose));
        }
        let extent = bounding_sphere(&world.vertices);
        let sampled = self
            .cameras
            .sample(&mut self.rng, &extent, s.width, s.height)?;
        self.count(Rejection::Radius, u64::from(sampled.radius_rejections));
        let camera = sampled.camera;

        let to_cam = |p: [f64; 3]| camera.world_to_camera(p);
        let vertices_cam: Vec<[f64; 3]> = world.vertices.iter().map(|&p| to_cam(p)).collect();
        let joints_cam = world.joints.map(to_cam);
        let params_cam = camera_frame_params(&camera, &betas, &pose, transl_world, j0);
        let t_z = params_cam.transl[2];
        let figures = vertex_figures(&vertices_cam, &camera.intrinsics, t_z, s.near_m);
        if figures.min_depth_m < s.near_m || joints_cam.iter().any(|j| j[2] < s.near_m) {
            return Ok(Err(Rejection::NearPlane));
        }
        if figures.visible_vertex_fraction < s.min_visible_fraction {
            return Ok(Err(Rejection::VisibleFraction));
        }
        let tau_rejected = if tau_from_vertices {
            !(s.tau_min..s.tau_max).contains(&figures.tau_vertices)
        } else {
            figures.tau_vertices < s.tau_min
        };
        if tau_rejected {
            return Ok(Err(Rejection::Tau));
        }
        Ok(Ok(Draw {
            betas,
            pose,
            transl_world,
            camera,
            params_cam,
            vertices_cam,
            joints_cam,
            figures,
        }))
    }
}

/// The SMPL parameters that pose the same body directly in the camera frame.
///
/// SMPL places a vertex at `R_g (v - J0) + J0 + transl`. Applying the camera `X -> R X + t` gives
/// `(R R_g)(v - J0) + J0 + transl_cam` with `transl_cam = R (J0 + transl) + t - J0`.
pub fn camera_frame_params(
    camera: &Camera,
    betas: &[f64],
    pose: &DrawnPose,
    transl_world: [f64; 3],
    j0: [f64; 3],
) -> SmplParams {
    let r = DMat3::from_cols_array_2d(&camera.rotation).transpose(); // glam is column-major
    let orient_world = DQuat::from_scaled_axis(DVec3::from_array(pose.global_orient));
    let orient_cam = DQuat::from_mat3(&r) * orient_world;
    let j0 = DVec3::from_array(j0);
    let transl_cam =
        r * (j0 + DVec3::from_array(transl_world)) + DVec3::from_array(camera.translation) - j0;
    SmplParams {
        betas: betas.to_vec(),
        global_orient: orient_cam.normalize().to_scaled_axis().to_array(),
        body_pose: pose.body_pose,
        transl: transl_cam.to_array(),
    }
}

/// Centre of the axis-aligned box and the largest distance from it: a bounding sphere that is
/// cheap, deterministic and tight enough for framing.
pub fn bounding_sphere(vertices: &[[f64; 3]]) -> BodyExtent {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in vertices {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let centre = [
        (lo[0] + hi[0]) / 2.0,
        (lo[1] + hi[1]) / 2.0,
        (lo[2] + hi[2]) / 2.0,
    ];
    let radius = vertices
        .iter()
        .map(|p| {
            ((p[0] - centre[0]).powi(2) + (p[1] - centre[1]).powi(2) + (p[2] - centre[2]).powi(2))
                .sqrt()
        })
        .fold(0.0, f64::max);
    BodyExtent {
        centre_world: centre,
        radius_m: radius,
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use pdhuman_camera::{Intrinsics, Orbit};

    /// A skeleton-only model (the test kit's marker body: vertex j sits at joint j, is skinned
    /// only to it and regresses it) on a slanted line of joints, with two small shape components
    /// so betas move the joints.
    pub(crate) fn skeleton_model() -> BodyModel {
        let joints: [[f64; 3]; NUM_BODY_JOINTS] = std::array::from_fn(|j| {
            [
                0.05 * j as f64,
                0.9 - 0.04 * j as f64,
                0.01 * (j % 3) as f64,
            ]
        });
        let mut parts = pdhuman_testkit::marker_parts(&joints, 2, false);
        parts.shapedirs = (0..parts.shapedirs.len())
            .map(|i| 0.001 * (i % 7) as f64)
            .collect();
        parts.faces = vec![[0, 1, 2]];
        BodyModel::from_parts("test skeleton", parts).unwrap()
    }

    #[test]
    fn camera_frame_params_pose_the_same_body_in_the_camera_frame() {
        let model = skeleton_model();
        let betas = vec![0.7, -1.2];
        let mut body_pose = [[0.0; 3]; NUM_BODY_JOINTS - 1];
        for (i, r) in body_pose.iter_mut().enumerate() {
            *r = [0.1 * (i % 4) as f64, -0.05 * (i % 3) as f64, 0.2];
        }
        let pose = DrawnPose {
            global_orient: [0.3, -1.1, 0.4],
            body_pose,
            source: "test".into(),
        };
        let j0 = model.rest_joints(&betas).unwrap()[0];
        let transl_world = [-j0[0], -j0[1], -j0[2]];
        let world = model
            .forward(&SmplParams {
                betas: betas.clone(),
                global_orient: pose.global_orient,
                body_pose,
                transl: transl_world,
            })
            .unwrap();
        let orbit = Orbit {
            distance_m: 2.5,
            azimuth_deg: 40.0,
            elevation_deg: 25.0,
            roll_deg: 7.0,
            look_at_offset: [0.1, -0.05, 0.0],
        };
        let camera = Camera::look_at(
            Intrinsics::from_fov(70.0, 64, 64).unwrap(),
            [0.0, 0.0, 0.0],
            &orbit,
        )
        .unwrap();
        let params = camera_frame_params(&camera, &betas, &pose, transl_world, j0);
        let cam = model.forward(&params).unwrap();
        for (a, b) in cam.vertices.iter().zip(&world.vertices) {
            let expected = camera.world_to_camera(*b);
            for k in 0..3 {
                assert!((a[k] - expected[k]).abs() < 1e-12, "{a:?} vs {expected:?}");
            }
        }
        // The pelvis is J0 + transl, in either frame.
        for k in 0..3 {
            assert!((cam.joints[0][k] - (j0[k] + params.transl[k])).abs() < 1e-12);
        }
    }

    #[test]
    fn bounding_sphere_contains_every_vertex() {
        let verts = [[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [1.0, 1.0, 0.5]];
        let s = bounding_sphere(&verts);
        assert_eq!(s.centre_world, [1.0, 0.5, 0.25]);
        for p in verts {
            let d = ((p[0] - 1.0f64).powi(2) + (p[1] - 0.5f64).powi(2) + (p[2] - 0.25f64).powi(2))
                .sqrt();
            assert!(d <= s.radius_m + 1e-15);
        }
    }
}
