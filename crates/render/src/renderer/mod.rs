//! The renderer: resources created once, per-frame encoding, and pipelined readback.
//!
//! One module per concern: the GPU-side structs ([`gpu_types`]), the binding tables
//! ([`bindings`]), what is uploaded once ([`scene`], [`mesh`]), the textures each frame repaints
//! ([`materials`]), pipelines and targets ([`pipelines`], [`targets`]), one frame's preparation
//! and passes ([`frame`]), readback ([`readback`]) and input checks ([`validate`]).

mod bindings;
mod frame;
mod gpu_types;
mod materials;
mod mesh;
mod pipelines;
mod readback;
mod scene;
mod targets;
mod validate;

use bindings::BindGroups;
use materials::FrameTextures;
pub use mesh::vertex_normals;
use mesh::{GarmentBuffers, MeshBuffers};
use pipelines::{PassLayout, Pipelines};
use readback::Readback;
use scene::{SceneResources, bake_albedo};
use targets::Targets;
use validate::validate_mesh;

use crate::device::Gpu;
use crate::fxaa;
use crate::{
    AdapterSummary, Antialiasing, EnvironmentLibrary, FrameInput, MeshTopology, RenderError,
    RenderedImages, Result, SkinAlbedo,
};

/// Near clipping plane in metres: small enough for limbs a few centimetres from the lens of a
/// camera 0.5 m from the body. The far plane is at infinity (reversed-Z).
pub const NEAR_PLANE_M: f32 = 0.01;

/// How many frames [`Renderer::submit`] keeps in flight before it waits for the oldest.
pub const FRAMES_IN_FLIGHT: usize = 2;

/// A headless renderer for one body topology at one image size.
pub struct Renderer {
    gpu: Gpu,
    width: u32,
    height: u32,
    /// Per environment, the irradiance SH its frames' uniforms carry.
    irradiance_sh: Vec<[[f32; 4]; 9]>,
    /// Index of the environment maps' 1x1 mip level.
    coarsest_mip: f32,
    /// The filter applied to each frame as it is read back: FXAA under [`Antialiasing::Fxaa`],
    /// until a caller takes it over ([`Renderer::hand_over_filtering`]).
    readback_filter: ImageFilter,
    mesh: MeshBuffers,
    garments: GarmentBuffers,
    textures: FrameTextures,
    bind_groups: BindGroups,
    pipelines: Pipelines,
    passes: PassLayout,
    targets: Targets,
    readback: Readback,
}

impl Renderer {
    /// Opens the Vulkan device and uploads everything that does not change per frame.
    pub fn new(
        width: u32,
        height: u32,
        mesh: &MeshTopology,
        skin: &SkinAlbedo,
        environments: &EnvironmentLibrary,
        antialiasing: Antialiasing,
    ) -> Result<Self> {
        validate_mesh(mesh)?;
        let (albedo_width, albedo_height, albedo) = bake_albedo(skin)?;
        let gpu = Gpu::open()?;
        let limits = gpu.device.limits();
        let max = limits.max_texture_dimension_2d;
        if width == 0 || height == 0 || width > max || height > max {
            return Err(RenderError::InvalidSize { width, height, max });
        }
        if environments.is_empty() || environments.len() > limits.max_texture_array_layers as usize
        {
            return Err(RenderError::EnvironmentCount {
                found: environments.len(),
                max: limits.max_texture_array_layers,
            });
        }
        let size = (width, height);
        let samples = antialiasing.samples();
        let (
            mesh,
            (irradiance_sh, coarsest_mip),
            textures,
            bind_groups,
            (pipelines, passes),
            targets,
            readback,
        ) = gpu.scoped("renderer set-up", || {
            let device = &gpu.device;
            let albedo = (albedo_width, albedo_height, albedo.as_slice());
            let scene = SceneResources::upload(&gpu, environments, albedo);
            let backplates = !environments.backgrounds().is_empty();
            let textures = FrameTextures::new(device, size, backplates);
            let bind_groups = BindGroups::new(device, &scene, &textures);
            let targets = Targets::new(device, size, samples);
            let pipelines = Pipelines::new(
                device,
                bind_groups.layouts(),
                size,
                samples,
                &targets.readables,
            );
            let readback = Readback::new(device, &targets.readables);
            Ok((
                MeshBuffers::new(device, mesh),
                (scene.irradiance_sh, scene.coarsest_mip),
                textures,
                bind_groups,
                pipelines,
                targets,
                readback,
            ))
        })?;
        Ok(Renderer {
            garments: GarmentBuffers::new(&gpu.device),
            gpu,
            width,
            height,
            irradiance_sh,
            coarsest_mip,
            readback_filter: ImageFilter {
                fxaa: antialiasing == Antialiasing::Fxaa,
            },
            mesh,
            textures,
            bind_groups,
            pipelines,
            passes,
            targets,
            readback,
        })
    }

    /// The adapter in use, for `dataset.json`.
    pub fn adapter(&self) -> &AdapterSummary {
        &self.gpu.adapter
    }

    /// Image size (width, height) in pixels.
    pub fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    /// Renders one frame and waits for its images. Frames already queued with
    /// [`Renderer::submit`] are finished first and stay available to [`Renderer::collect`].
    pub fn render(&mut self, frame: &FrameInput) -> Result<RenderedImages> {
        self.enqueue(frame, None)?;
        loop {
            match self.finish_oldest()? {
                (None, images) => return Ok(images),
                (Some(tag), images) => self.readback.keep(tag, images),
            }
        }
    }

    /// Queues a frame; its images come back from [`Renderer::collect`] with `tag`. With
    /// [`FRAMES_IN_FLIGHT`] frames already queued, this first waits for the oldest one.
    pub fn submit(&mut self, frame: &FrameInput, tag: u64) -> Result<()> {
        self.enqueue(frame, Some(tag))
    }

    /// The oldest submitted frame's images (waiting for them if needed), or `None` when nothing
    /// is queued.
    pub fn collect(&mut self) -> Result<Option<(u64, RenderedImages)>> {
        if let Some(done) = self.readback.take_ready() {
            return Ok(Some(done));
        }
        while self.readback.has_in_flight() {
            if let (Some(tag), images) = self.finish_oldest()? {
                return Ok(Some((tag, images)));
            }
        }
        Ok(None)
    }

    /// The oldest frame whose images are already back (a full queue finishes its oldest frame
    /// when the next one is submitted), without waiting; `None` when none is. Callers use it to
    /// work on finished frames while the next ones render.
    pub fn take_finished(&mut self) -> Option<(u64, RenderedImages)> {
        self.readback.take_ready()
    }

    /// Renders a frame without reading anything back and waits for the GPU: the raster cost
    /// alone, for benchmarks.
    pub fn draw(&mut self, frame: &FrameInput) -> Result<()> {
        let uniforms = self.prepare_frame(frame)?;
        let submission = self.gpu.scoped("frame submission", || {
            self.write_frame(&uniforms, frame);
            let encoder = self.encode(frame.backplate.is_some(), None);
            Ok(self.gpu.queue.submit([encoder.finish()]))
        })?;
        self.gpu.wait(submission, "rendering")
    }

    fn enqueue(&mut self, frame: &FrameInput, tag: Option<u64>) -> Result<()> {
        if self.readback.is_full() {
            match self.finish_oldest()? {
                (Some(tag), images) => self.readback.keep(tag, images),
                (None, _) => {
                    unreachable!("render() always finishes its own frame before returning")
                }
            }
        }
        let slot = self
            .readback
            .free_slot()
            .expect("fewer than FRAMES_IN_FLIGHT frames are in flight, so a slot is free");
        let uniforms = self.prepare_frame(frame)?;
        let in_flight = self.gpu.scoped("frame submission", || {
            self.write_frame(&uniforms, frame);
            let encoder = self.encode(frame.backplate.is_some(), Some(slot));
            let submission = self.gpu.queue.submit([encoder.finish()]);
            Ok(self.readback.request_mapping(slot, tag, submission))
        })?;
        self.readback.track(in_flight);
        Ok(())
    }

    /// From now on this renderer returns its images unfiltered, and the caller applies the
    /// returned filter to each one (FXAA under [`Antialiasing::Fxaa`], else nothing) on threads
    /// of its own. The generator does, on its encode workers: on the render thread the filter
    /// ran serially between submissions, about 2 ms a frame (measured at 4722b46) that a fast device
    /// waits for.
    pub fn hand_over_filtering(&mut self) -> ImageFilter {
        std::mem::replace(&mut self.readback_filter, ImageFilter::NONE)
    }

    /// Waits for the oldest frame in flight and reads it back, filtered unless a caller took the
    /// filter over.
    fn finish_oldest(&mut self) -> Result<(Option<u64>, RenderedImages)> {
        let (tag, mut images) = self
            .readback
            .finish_oldest(&self.gpu, &self.targets.readables)?;
        self.readback_filter.apply(&mut images);
        Ok((tag, images))
    }
}

/// What a read-back RGB image still needs before it is final: FXAA's edge filter, or nothing.
/// It reads the part labels and changes only the RGB image.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ImageFilter {
    fxaa: bool,
}

impl ImageFilter {
    /// Leaves images as they are.
    pub const NONE: ImageFilter = ImageFilter { fxaa: false };

    pub fn apply(self, images: &mut RenderedImages) {
        if self.fxaa {
            fxaa::filter_geometry_edges(images);
        }
    }
}
