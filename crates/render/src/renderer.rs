//! The renderer: resources created once, per-frame encoding, and pipelined readback.

use std::collections::VecDeque;
use std::sync::mpsc;
use std::time::Duration;

use bytemuck::{Pod, Zeroable};
use wgpu::util::DeviceExt;

use crate::clothing::{self, GARMENT_SLOTS, TILE_MIP_LEVELS, TILE_SIZE};
use crate::device::Gpu;
use crate::{
    AdapterSummary, Antialiasing, EnvironmentLibrary, FrameInput, MeshTopology, RenderError,
    RenderedImages, Result, SkinAlbedo,
};

/// Near clipping plane in metres: small enough for limbs a few centimetres from the lens of a
/// camera 0.5 m from the body. The far plane is at infinity (reversed-Z).
pub const NEAR_PLANE_M: f32 = 0.01;

/// How many frames [`Renderer::submit`] keeps in flight before it waits for the oldest.
pub const FRAMES_IN_FLIGHT: usize = 2;

/// Every environment is resampled to this size on upload so all fit one texture array.
const ENVIRONMENT_SIZE: (usize, usize) = (1024, 512);
/// Generous: lavapipe renders a frame in tens of milliseconds; a hung driver should not hang us.
const POLL_TIMEOUT: Duration = Duration::from_secs(120);

const PART_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R8Uint;
const UV_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rg32Float;
const Z_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R32Float;
const RGB_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

const SHADER: &str = include_str!("../../../shaders/render.wgsl");

/// The per-frame uniform block; layout mirrors `Frame` in render.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct FrameUniforms {
    intrinsics: [f32; 4],
    viewport: [f32; 4],
    cam_to_world: [[f32; 4]; 3],
    skin_tone: [f32; 4],
    env: [f32; 4],
    env_index: [u32; 4],
    /// Per garment slot (top, bottom, shoes, hair): region parameters, then fabric parameters.
    garments: [[[f32; 4]; 2]; GARMENT_SLOTS],
    /// Light tint (rgb), w unused.
    light: [f32; 4],
}

/// Static garment coordinates of one triangle corner (vertex buffer 2, body pipeline only).
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct GarmentCornerGpu {
    pattern: [f32; 2],
    region: [f32; 3],
    from_neck: [f32; 3],
}

/// Static attributes of one triangle corner (vertex buffer 0).
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct Corner {
    part: u32,
    uv: [f32; 2],
}

/// Per-frame attributes of one distinct corner (vertex buffer 1), camera frame.
///
/// The posed vertices are gathered per distinct corner on the CPU rather than pulled from a
/// storage buffer in the vertex shader: llvmpipe runs vertex shaders on one thread and
/// storage-buffer loads there made a 27k-triangle draw about 10x slower than plain vertex
/// attributes.
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct PosedCorner {
    position: [f32; 3],
    normal: [f32; 3],
}

/// A render target that is read back, with its padded row pitch.
struct Readable {
    texture: wgpu::Texture,
    /// Created once: the passes attach the same views every frame.
    view: wgpu::TextureView,
    bytes_per_pixel: u32,
    padded_bytes_per_row: u32,
}

/// One set of staging buffers, in the order of `Renderer::readables`.
struct StagingSet {
    buffers: Vec<wgpu::Buffer>,
}

struct InFlight {
    slot: usize,
    /// `None` for the frame of a one-off [`Renderer::render`].
    tag: Option<u64>,
    submission: wgpu::SubmissionIndex,
    mapped: mpsc::Receiver<Result<(), wgpu::BufferAsyncError>>,
}

/// A headless renderer for one body topology at one image size.
pub struct Renderer {
    gpu: Gpu,
    width: u32,
    height: u32,
    triangles: Vec<[u32; 3]>,
    vertex_count: usize,
    environment_count: usize,
    coarsest_mip: f32,
    corners: wgpu::Buffer,
    /// The mesh vertex of each distinct corner, to gather its posed position and normal.
    corner_vertices: Vec<u32>,
    /// Three distinct corners per triangle, in the mesh's triangle order.
    indices: wgpu::Buffer,
    index_count: u32,
    posed_corners: wgpu::Buffer,
    garment_corners: wgpu::Buffer,
    /// Whether the mesh has garment coordinates, i.e. frames may be dressed.
    dressable: bool,
    /// One layer per garment slot, rewritten for each dressed frame.
    pattern_tiles: wgpu::Texture,
    /// The frame-sized backplate texture, or 1x1 when the library has no backgrounds.
    backplate: wgpu::Texture,
    uniforms: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
    passes: PassLayout,
    /// The two backgrounds are two pipelines, not one shader branching on a flag: see the
    /// note above `backplate_fs` in render.wgsl.
    environment_pipeline: wgpu::RenderPipeline,
    backplate_pipeline: wgpu::RenderPipeline,
    body_pipeline: wgpu::RenderPipeline,
    /// RGB (resolved), part, UV, z: the targets copied to staging buffers.
    readables: [Readable; 4],
    rgb_depth: wgpu::TextureView,
    staging: Vec<StagingSet>,
    in_flight: VecDeque<InFlight>,
    ready: VecDeque<(u64, RenderedImages)>,
    /// Per-vertex normals and the expanded corners, reused every frame.
    normal_scratch: Vec<[f32; 3]>,
    corner_scratch: Vec<PosedCorner>,
    /// The prepared frame's pattern tile mip chains per garment slot (`None`: slot unused).
    tile_scratch: [Option<Vec<Vec<u8>>>; GARMENT_SLOTS],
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
        let (parts, resources) = gpu.scoped("renderer set-up", || {
            Ok(Self::create(
                &gpu,
                (width, height),
                mesh,
                environments,
                (albedo_width, albedo_height, &albedo),
                antialiasing.samples(),
            ))
        })?;
        Ok(Renderer {
            width,
            height,
            triangles: mesh.triangles.clone(),
            vertex_count: mesh.vertex_count,
            environment_count: environments.len(),
            coarsest_mip: parts.coarsest_mip,
            index_count: parts.index_count,
            normal_scratch: vec![[0.0; 3]; mesh.vertex_count],
            corner_scratch: vec![PosedCorner::zeroed(); parts.corner_vertices.len()],
            in_flight: VecDeque::new(),
            ready: VecDeque::new(),
            tile_scratch: Default::default(),
            corners: parts.corners,
            corner_vertices: parts.corner_vertices,
            indices: parts.indices,
            posed_corners: parts.posed_corners,
            garment_corners: parts.garment_corners,
            dressable: !mesh.corner_garments.is_empty(),
            pattern_tiles: parts.pattern_tiles,
            backplate: parts.backplate,
            uniforms: parts.uniforms,
            bind_group: parts.bind_group,
            passes: resources.passes,
            environment_pipeline: resources.environment_pipeline,
            backplate_pipeline: resources.backplate_pipeline,
            body_pipeline: resources.body_pipeline,
            readables: resources.readables,
            rgb_depth: resources.rgb_depth,
            staging: resources.staging,
            gpu,
        })
    }

    fn create(
        gpu: &Gpu,
        (width, height): (u32, u32),
        mesh: &MeshTopology,
        environments: &EnvironmentLibrary,
        albedo: (u32, u32, &[u8]),
        samples: u32,
    ) -> (Buffers, Resources) {
        let device = &gpu.device;
        let DistinctCorners {
            vertices: corner_vertices,
            corners,
            garments: garment_corners,
            indices,
        } = DistinctCorners::of(mesh);
        let corner_buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("triangle corners"),
            contents: bytemuck::cast_slice(&corners),
            usage: wgpu::BufferUsages::VERTEX,
        });
        let index_buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("triangle indices"),
            contents: bytemuck::cast_slice(&indices),
            usage: wgpu::BufferUsages::INDEX,
        });
        let garment_buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("garment corners"),
            contents: bytemuck::cast_slice(&garment_corners),
            usage: wgpu::BufferUsages::VERTEX,
        });
        let posed_corners = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("posed corners"),
            size: (corners.len() * size_of::<PosedCorner>()) as u64,
            usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let uniforms = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("frame uniforms"),
            size: size_of::<FrameUniforms>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });

        let (env_view, env_sh, mip_count) = upload_environments(gpu, environments);
        let albedo_view = upload_albedo(gpu, albedo);
        let env_sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("environment sampler"),
            // Longitude wraps; latitude must not (the top row is the zenith, not the nadir).
            address_mode_u: wgpu::AddressMode::Repeat,
            address_mode_v: wgpu::AddressMode::ClampToEdge,
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            mipmap_filter: wgpu::MipmapFilterMode::Linear,
            ..Default::default()
        });
        let albedo_sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("albedo sampler"),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            ..Default::default()
        });
        let pattern_tiles = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("pattern tiles"),
            size: wgpu::Extent3d {
                width: TILE_SIZE as u32,
                height: TILE_SIZE as u32,
                depth_or_array_layers: GARMENT_SLOTS as u32,
            },
            mip_level_count: TILE_MIP_LEVELS,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            // sRGB codes keep dark cloth free of 8-bit banding; sampling returns linear albedo.
            format: wgpu::TextureFormat::Rgba8UnormSrgb,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        });
        let pattern_view = pattern_tiles.create_view(&wgpu::TextureViewDescriptor {
            dimension: Some(wgpu::TextureViewDimension::D2Array),
            ..Default::default()
        });
        let pattern_sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("pattern sampler"),
            // A tile is one period of its pattern: it repeats both ways.
            address_mode_u: wgpu::AddressMode::Repeat,
            address_mode_v: wgpu::AddressMode::Repeat,
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            mipmap_filter: wgpu::MipmapFilterMode::Linear,
            ..Default::default()
        });
        let (plate_width, plate_height) = if environments.backgrounds().is_empty() {
            (1, 1)
        } else {
            (width, height)
        };
        let backplate = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("backplate"),
            size: wgpu::Extent3d {
                width: plate_width,
                height: plate_height,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Rgba8UnormSrgb,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        });
        let backplate_view = backplate.create_view(&Default::default());

        let visibility = wgpu::ShaderStages::VERTEX_FRAGMENT;
        let entry = |binding, ty| wgpu::BindGroupLayoutEntry {
            binding,
            visibility,
            ty,
            count: None,
        };
        let storage = wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only: true },
            has_dynamic_offset: false,
            min_binding_size: None,
        };
        let float_texture = |view_dimension| wgpu::BindingType::Texture {
            sample_type: wgpu::TextureSampleType::Float { filterable: true },
            view_dimension,
            multisampled: false,
        };
        let sampler = wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering);
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("frame bindings"),
            entries: &[
                entry(
                    0,
                    wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                ),
                entry(1, float_texture(wgpu::TextureViewDimension::D2Array)),
                entry(2, sampler),
                entry(3, storage),
                entry(4, float_texture(wgpu::TextureViewDimension::D2)),
                entry(5, sampler),
                entry(6, float_texture(wgpu::TextureViewDimension::D2Array)),
                entry(7, sampler),
                entry(8, float_texture(wgpu::TextureViewDimension::D2)),
            ],
        });
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("frame bindings"),
            layout: &layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: uniforms.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(&env_view),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: wgpu::BindingResource::Sampler(&env_sampler),
                },
                wgpu::BindGroupEntry {
                    binding: 3,
                    resource: env_sh.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 4,
                    resource: wgpu::BindingResource::TextureView(&albedo_view),
                },
                wgpu::BindGroupEntry {
                    binding: 5,
                    resource: wgpu::BindingResource::Sampler(&albedo_sampler),
                },
                wgpu::BindGroupEntry {
                    binding: 6,
                    resource: wgpu::BindingResource::TextureView(&pattern_view),
                },
                wgpu::BindGroupEntry {
                    binding: 7,
                    resource: wgpu::BindingResource::Sampler(&pattern_sampler),
                },
                wgpu::BindGroupEntry {
                    binding: 8,
                    resource: wgpu::BindingResource::TextureView(&backplate_view),
                },
            ],
        });
        let resources = Resources::new(device, &layout, (width, height), samples);
        let buffers = Buffers {
            corners: corner_buffer,
            corner_vertices,
            indices: index_buffer,
            index_count: indices.len() as u32,
            posed_corners,
            garment_corners: garment_buffer,
            pattern_tiles,
            backplate,
            uniforms,
            bind_group,
            coarsest_mip: (mip_count - 1) as f32,
        };
        (buffers, resources)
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
                (Some(tag), images) => self.ready.push_back((tag, images)),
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
        if let Some(done) = self.ready.pop_front() {
            return Ok(Some(done));
        }
        while !self.in_flight.is_empty() {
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
        self.ready.pop_front()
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
        self.wait(submission, "rendering")
    }

    fn enqueue(&mut self, frame: &FrameInput, tag: Option<u64>) -> Result<()> {
        if self.in_flight.len() >= FRAMES_IN_FLIGHT {
            match self.finish_oldest()? {
                (Some(tag), images) => self.ready.push_back((tag, images)),
                (None, _) => {
                    unreachable!("render() always finishes its own frame before returning")
                }
            }
        }
        let slot = (0..FRAMES_IN_FLIGHT)
            .find(|s| self.in_flight.iter().all(|f| f.slot != *s))
            .expect("fewer than FRAMES_IN_FLIGHT frames are in flight, so a slot is free");
        let uniforms = self.prepare_frame(frame)?;
        let (submission, mapped) = self.gpu.scoped("frame submission", || {
            self.write_frame(&uniforms, frame);
            let encoder = self.encode(frame.backplate.is_some(), Some(slot));
            let submission = self.gpu.queue.submit([encoder.finish()]);
            let (sender, mapped) = mpsc::channel();
            for buffer in &self.staging[slot].buffers {
                let sender = sender.clone();
                buffer.map_async(wgpu::MapMode::Read, .., move |result| {
                    // The receiver lives until the frame is finished; a send can only fail if
                    // the renderer was dropped, when nobody needs the result.
                    let _ = sender.send(result);
                });
            }
            Ok((submission, mapped))
        })?;
        self.in_flight.push_back(InFlight {
            slot,
            tag,
            submission,
            mapped,
        });
        Ok(())
    }

    fn wait(&self, submission: wgpu::SubmissionIndex, stage: &'static str) -> Result<()> {
        let poll = self.gpu.device.poll(wgpu::PollType::Wait {
            submission_index: Some(submission),
            timeout: Some(POLL_TIMEOUT),
        });
        match poll {
            Ok(_) => self.gpu.check_uncaptured(stage),
            Err(wgpu::PollError::Timeout) => Err(RenderError::Timeout {
                stage,
                seconds: POLL_TIMEOUT.as_secs(),
            }),
            Err(e) => Err(RenderError::Gpu {
                stage,
                message: e.to_string(),
            }),
        }
    }

    fn finish_oldest(&mut self) -> Result<(Option<u64>, RenderedImages)> {
        let Some(frame) = self.in_flight.pop_front() else {
            return Err(RenderError::Gpu {
                stage: "readback",
                message: "no frame is in flight".into(),
            });
        };
        self.wait(frame.submission, "readback")?;
        let buffers = &self.staging[frame.slot].buffers;
        for _ in buffers {
            match frame.mapped.try_recv() {
                Ok(Ok(())) => {}
                Ok(Err(e)) => {
                    return Err(RenderError::Gpu {
                        stage: "readback",
                        message: e.to_string(),
                    });
                }
                Err(_) => {
                    return Err(RenderError::Gpu {
                        stage: "readback",
                        message: "a staging buffer was not mapped after its submission finished"
                            .into(),
                    });
                }
            }
        }
        let mut planes = Vec::with_capacity(buffers.len());
        for (buffer, readable) in buffers.iter().zip(&self.readables) {
            let mapped = buffer.get_mapped_range(..).map_err(|e| RenderError::Gpu {
                stage: "readback",
                message: e.to_string(),
            })?;
            let row = (self.width * readable.bytes_per_pixel) as usize;
            let mut plane = Vec::with_capacity(row * self.height as usize);
            for y in 0..self.height as usize {
                let start = y * readable.padded_bytes_per_row as usize;
                plane.extend_from_slice(&mapped[start..start + row]);
            }
            drop(mapped);
            buffer.unmap();
            planes.push(plane);
        }
        let [rgba, part, uv, depth]: [Vec<u8>; 4] =
            planes.try_into().expect("one plane per readable target");
        let images = RenderedImages {
            width: self.width,
            height: self.height,
            rgb: rgba
                .chunks_exact(4)
                .flat_map(|p| [p[0], p[1], p[2]])
                .collect(),
            part,
            uv: uv
                .chunks_exact(8)
                .map(|c| [f32_at(c, 0), f32_at(c, 4)])
                .collect(),
            depth: depth.chunks_exact(4).map(|c| f32_at(c, 0)).collect(),
        };
        Ok((frame.tag, images))
    }

    /// Validates the frame, computes its normals into the scratch buffer and its uniforms.
    fn prepare_frame(&mut self, frame: &FrameInput) -> Result<FrameUniforms> {
        validate_frame(frame, self.vertex_count, self.environment_count)?;
        let plate = self.backplate.size();
        let plate_size = (plate.width == self.width && plate.height == self.height)
            .then_some((self.width, self.height));
        validate_materials(frame, self.dressable, plate_size)?;
        vertex_normals(
            frame.vertices_cam,
            &self.triangles,
            &mut self.normal_scratch,
        );
        for (slot, &v) in self.corner_scratch.iter_mut().zip(&self.corner_vertices) {
            *slot = PosedCorner {
                position: frame.vertices_cam[v as usize],
                normal: self.normal_scratch[v as usize],
            };
        }
        let r = frame.camera_to_world;
        let rotation = frame.environment_rotation_deg.to_radians();
        Ok(FrameUniforms {
            intrinsics: [frame.fx, frame.fy, frame.cx, frame.cy],
            viewport: [
                self.width as f32,
                self.height as f32,
                NEAR_PLANE_M,
                frame.exposure,
            ],
            cam_to_world: [0, 1, 2].map(|i| [r[i][0], r[i][1], r[i][2], 0.0]),
            skin_tone: [
                frame.skin_tone[0],
                frame.skin_tone[1],
                frame.skin_tone[2],
                1.0,
            ],
            env: [
                rotation.cos(),
                rotation.sin(),
                self.coarsest_mip,
                frame.roughness,
            ],
            env_index: [frame.environment as u32, 0, 0, 0],
            garments: self.prepare_garments(frame),
            light: [
                frame.light_tint[0],
                frame.light_tint[1],
                frame.light_tint[2],
                0.0,
            ],
        })
    }

    /// Bakes the frame's pattern tiles into the scratch slots and returns each slot's uniforms:
    /// region parameters, then (1 when worn, 1 / period, roughness, 0).
    fn prepare_garments(&mut self, frame: &FrameInput) -> [[[f32; 4]; 2]; GARMENT_SLOTS] {
        let slots = frame.clothing.map(|c| c.slots()).unwrap_or_default();
        let mut uniforms = [[[0.0; 4]; 2]; GARMENT_SLOTS];
        for ((slot, tiles), out) in slots.iter().zip(&mut self.tile_scratch).zip(&mut uniforms) {
            *tiles = slot.map(|(_, fabric)| clothing::tile_mips(&clothing::pattern_tile(fabric)));
            if let Some((region, fabric)) = slot {
                *out = [*region, [1.0, 1.0 / fabric.period_m, fabric.roughness, 0.0]];
            }
        }
        uniforms
    }

    /// Queues the upload of the prepared vertices, uniforms, pattern tiles and the frame's
    /// backplate ahead of the next submission.
    fn write_frame(&self, uniforms: &FrameUniforms, frame: &FrameInput) {
        for (layer, tiles) in self.tile_scratch.iter().enumerate() {
            for (level, texels) in tiles.iter().flatten().enumerate() {
                let side = (TILE_SIZE >> level) as u32;
                self.gpu.queue.write_texture(
                    wgpu::TexelCopyTextureInfo {
                        texture: &self.pattern_tiles,
                        mip_level: level as u32,
                        origin: wgpu::Origin3d {
                            x: 0,
                            y: 0,
                            z: layer as u32,
                        },
                        aspect: wgpu::TextureAspect::All,
                    },
                    texels,
                    wgpu::TexelCopyBufferLayout {
                        offset: 0,
                        bytes_per_row: Some(side * 4),
                        rows_per_image: Some(side),
                    },
                    wgpu::Extent3d {
                        width: side,
                        height: side,
                        depth_or_array_layers: 1,
                    },
                );
            }
        }
        if let Some(plate) = frame.backplate {
            self.gpu.queue.write_texture(
                self.backplate.as_image_copy(),
                &plate.rgba,
                wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(plate.width * 4),
                    rows_per_image: Some(plate.height),
                },
                self.backplate.size(),
            );
        }
        self.gpu.queue.write_buffer(
            &self.posed_corners,
            0,
            bytemuck::cast_slice(&self.corner_scratch),
        );
        self.gpu
            .queue
            .write_buffer(&self.uniforms, 0, bytemuck::bytes_of(uniforms));
    }

    /// Records both passes, the background from the backplate or the environment, and, with a
    /// staging slot, the copies of every readable target.
    fn encode(&self, backplate: bool, readback_slot: Option<usize>) -> wgpu::CommandEncoder {
        let mut encoder = self
            .gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("frame"),
            });
        let [rgb, part, uv, z] = &self.readables;
        let clear = |view| {
            Some(wgpu::RenderPassColorAttachment {
                view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                    store: wgpu::StoreOp::Store,
                },
            })
        };
        let depth = |view| {
            Some(wgpu::RenderPassDepthStencilAttachment {
                view,
                // Reversed-Z: 0 is infinitely far.
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(0.0),
                    store: wgpu::StoreOp::Discard,
                }),
                stencil_ops: None,
            })
        };
        let rgb_attachment = |view, resolve_target, store| {
            Some(wgpu::RenderPassColorAttachment {
                view,
                depth_slice: None,
                resolve_target,
                ops: wgpu::Operations {
                    // The background covers every pixel, so nothing needs clearing to a value.
                    load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                    store,
                },
            })
        };
        let mut pass = match &self.passes {
            PassLayout::Multisampled {
                label_pipeline,
                label_depth,
                msaa,
            } => {
                {
                    let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                        label: Some("labels"),
                        color_attachments: &[clear(&part.view), clear(&uv.view), clear(&z.view)],
                        depth_stencil_attachment: depth(label_depth),
                        timestamp_writes: None,
                        occlusion_query_set: None,
                        multiview_mask: None,
                    });
                    pass.set_pipeline(label_pipeline);
                    pass.set_bind_group(0, &self.bind_group, &[]);
                    pass.set_vertex_buffer(0, self.corners.slice(..));
                    pass.set_vertex_buffer(1, self.posed_corners.slice(..));
                    pass.set_index_buffer(self.indices.slice(..), wgpu::IndexFormat::Uint32);
                    pass.draw_indexed(0..self.index_count, 0, 0..1);
                }
                // Only the resolved image is kept.
                encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("rgb"),
                    color_attachments: &[rgb_attachment(
                        msaa,
                        Some(&rgb.view),
                        wgpu::StoreOp::Discard,
                    )],
                    depth_stencil_attachment: depth(&self.rgb_depth),
                    timestamp_writes: None,
                    occlusion_query_set: None,
                    multiview_mask: None,
                })
            }
            PassLayout::SinglePass => encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("rgb and labels"),
                color_attachments: &[
                    rgb_attachment(&rgb.view, None, wgpu::StoreOp::Store),
                    clear(&part.view),
                    clear(&uv.view),
                    clear(&z.view),
                ],
                depth_stencil_attachment: depth(&self.rgb_depth),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            }),
        };
        pass.set_bind_group(0, &self.bind_group, &[]);
        pass.set_pipeline(if backplate {
            &self.backplate_pipeline
        } else {
            &self.environment_pipeline
        });
        pass.draw(0..3, 0..1);
        pass.set_pipeline(&self.body_pipeline);
        pass.set_vertex_buffer(0, self.corners.slice(..));
        pass.set_vertex_buffer(1, self.posed_corners.slice(..));
        pass.set_vertex_buffer(2, self.garment_corners.slice(..));
        pass.set_index_buffer(self.indices.slice(..), wgpu::IndexFormat::Uint32);
        pass.draw_indexed(0..self.index_count, 0, 0..1);
        drop(pass);
        if let Some(slot) = readback_slot {
            for (readable, buffer) in self.readables.iter().zip(&self.staging[slot].buffers) {
                encoder.copy_texture_to_buffer(
                    readable.texture.as_image_copy(),
                    wgpu::TexelCopyBufferInfo {
                        buffer,
                        layout: wgpu::TexelCopyBufferLayout {
                            offset: 0,
                            bytes_per_row: Some(readable.padded_bytes_per_row),
                            rows_per_image: Some(self.height),
                        },
                    },
                    readable.texture.size(),
                );
            }
        }
        encoder
    }
}

fn f32_at(bytes: &[u8], offset: usize) -> f32 {
    f32::from_le_bytes([
        bytes[offset],
        bytes[offset + 1],
        bytes[offset + 2],
        bytes[offset + 3],
    ])
}

/// Buffers and bindings created once, and the figures derived from them.
/// The mesh's triangle corners with duplicates merged, for indexed drawing: a corner is its
/// vertex, its triangle's part, its UV and its garment coordinates, so corners on UV seams and
/// part boundaries stay apart. Every corner of a triangle carries the triangle's part, so the
/// flat-interpolated part is right whichever corner is the provoking one. Merging shades each
/// distinct corner once instead of three times per triangle: llvmpipe runs vertex work on one
/// thread, where it was the bound on the frame.
struct DistinctCorners {
    /// Mesh vertex of each distinct corner.
    vertices: Vec<u32>,
    corners: Vec<Corner>,
    garments: Vec<GarmentCornerGpu>,
    indices: Vec<u32>,
}

impl DistinctCorners {
    fn of(mesh: &MeshTopology) -> Self {
        let mut merged = Self {
            vertices: Vec::new(),
            corners: Vec::new(),
            garments: Vec::new(),
            indices: Vec::with_capacity(mesh.triangles.len() * 3),
        };
        // Keyed by the corner's bytes: identical attributes, bit for bit, are one corner.
        let mut seen: std::collections::HashMap<(u32, [u32; 3], [u32; 8]), u32> =
            std::collections::HashMap::new();
        for (t, (triangle, uvs)) in mesh.triangles.iter().zip(&mesh.corner_uvs).enumerate() {
            for k in 0..3 {
                let corner = Corner {
                    part: u32::from(mesh.triangle_parts[t]),
                    uv: uvs[k],
                };
                // Never read for colour on undressable meshes (they reject clothing), but the
                // body pipeline always binds the buffer.
                let garment =
                    mesh.corner_garments
                        .get(t)
                        .map_or_else(GarmentCornerGpu::zeroed, |g| GarmentCornerGpu {
                            pattern: g[k].pattern,
                            region: [g[k].torso_height, g[k].arm, g[k].leg],
                            from_neck: g[k].from_neck,
                        });
                let vertex = triangle[k];
                let next = merged.vertices.len() as u32;
                let key = (vertex, bytemuck::cast(corner), bytemuck::cast(garment));
                let index = *seen.entry(key).or_insert_with(|| {
                    merged.vertices.push(vertex);
                    merged.corners.push(corner);
                    merged.garments.push(garment);
                    next
                });
                merged.indices.push(index);
            }
        }
        merged
    }
}

struct Buffers {
    corners: wgpu::Buffer,
    corner_vertices: Vec<u32>,
    indices: wgpu::Buffer,
    index_count: u32,
    posed_corners: wgpu::Buffer,
    garment_corners: wgpu::Buffer,
    pattern_tiles: wgpu::Texture,
    backplate: wgpu::Texture,
    uniforms: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
    /// Index of the environment maps' 1x1 mip level.
    coarsest_mip: f32,
}

/// How a frame's passes are laid out, by antialiasing.
enum PassLayout {
    /// 4x MSAA: a single-sample label pass, then the RGB pass into `msaa`, resolved into the RGB
    /// readable. Labels cannot share a multisampled pass (see the crate docs).
    Multisampled {
        label_pipeline: wgpu::RenderPipeline,
        label_depth: wgpu::TextureView,
        msaa: wgpu::TextureView,
    },
    /// No MSAA: one single-sample pass in which the body writes the RGB image and the labels at
    /// once, so its vertices are shaded and binned once instead of twice.
    SinglePass,
}

/// Pipelines, targets and staging buffers that depend on the image size.
struct Resources {
    passes: PassLayout,
    /// The two backgrounds are two pipelines, not one shader branching on a flag: see the
    /// note above `backplate_fs` in render.wgsl.
    environment_pipeline: wgpu::RenderPipeline,
    backplate_pipeline: wgpu::RenderPipeline,
    body_pipeline: wgpu::RenderPipeline,
    readables: [Readable; 4],
    rgb_depth: wgpu::TextureView,
    staging: Vec<StagingSet>,
}

impl Resources {
    fn new(
        device: &wgpu::Device,
        layout: &wgpu::BindGroupLayout,
        (width, height): (u32, u32),
        samples: u32,
    ) -> Self {
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("render.wgsl"),
            source: wgpu::ShaderSource::Wgsl(SHADER.into()),
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("frame"),
            bind_group_layouts: &[Some(layout)],
            immediate_size: 0,
        });
        let corner_layout = wgpu::VertexBufferLayout {
            array_stride: size_of::<Corner>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &wgpu::vertex_attr_array![0 => Uint32, 1 => Float32x2],
        };
        let posed_layout = wgpu::VertexBufferLayout {
            array_stride: size_of::<PosedCorner>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &wgpu::vertex_attr_array![2 => Float32x3, 3 => Float32x3],
        };
        let garment_layout = wgpu::VertexBufferLayout {
            array_stride: size_of::<GarmentCornerGpu>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &wgpu::vertex_attr_array![4 => Float32x2, 5 => Float32x3, 6 => Float32x3],
        };
        let depth_state = |write, compare| wgpu::DepthStencilState {
            format: DEPTH_FORMAT,
            depth_write_enabled: Some(write),
            depth_compare: Some(compare),
            stencil: Default::default(),
            bias: Default::default(),
        };
        let target = |format| {
            Some(wgpu::ColorTargetState {
                format,
                blend: None,
                write_mask: wgpu::ColorWrites::ALL,
            })
        };
        let pipeline = |label,
                        vs,
                        fs,
                        buffers: &[Option<wgpu::VertexBufferLayout>],
                        targets: &[Option<wgpu::ColorTargetState>],
                        depth,
                        samples| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(label),
                layout: Some(&pipeline_layout),
                vertex: wgpu::VertexState {
                    module: &module,
                    entry_point: Some(vs),
                    compilation_options: Default::default(),
                    buffers,
                },
                // No culling: the ray-cast ground truth is two-sided and winding is not trusted.
                primitive: wgpu::PrimitiveState {
                    cull_mode: None,
                    ..Default::default()
                },
                depth_stencil: Some(depth),
                multisample: wgpu::MultisampleState {
                    count: samples,
                    ..Default::default()
                },
                fragment: Some(wgpu::FragmentState {
                    module: &module,
                    entry_point: Some(fs),
                    compilation_options: Default::default(),
                    targets,
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let corners = [Some(corner_layout.clone()), Some(posed_layout.clone())];
        let dressed_corners = [
            Some(corner_layout),
            Some(posed_layout),
            Some(garment_layout),
        ];
        let single_pass = samples == 1;
        // In the single pass the background leaves the label targets at their clear values.
        let untouched = |format| {
            Some(wgpu::ColorTargetState {
                format,
                blend: None,
                write_mask: wgpu::ColorWrites::empty(),
            })
        };
        let background_targets: &[_] = if single_pass {
            &[
                target(RGB_FORMAT),
                untouched(PART_FORMAT),
                untouched(UV_FORMAT),
                untouched(Z_FORMAT),
            ]
        } else {
            &[target(RGB_FORMAT)]
        };
        let background = |label, fs| {
            pipeline(
                label,
                "background_vs",
                fs,
                &[],
                background_targets,
                depth_state(false, wgpu::CompareFunction::Always),
                samples,
            )
        };
        let environment_pipeline = background("environment background", "environment_fs");
        let backplate_pipeline = background("backplate background", "backplate_fs");
        let label_targets = [target(PART_FORMAT), target(UV_FORMAT), target(Z_FORMAT)];
        let body_pipeline = if single_pass {
            pipeline(
                "body and labels",
                "body_vs",
                "body_labels_fs",
                &dressed_corners,
                &[
                    target(RGB_FORMAT),
                    label_targets[0].clone(),
                    label_targets[1].clone(),
                    label_targets[2].clone(),
                ],
                depth_state(true, wgpu::CompareFunction::Greater),
                1,
            )
        } else {
            pipeline(
                "body",
                "body_vs",
                "body_fs",
                &dressed_corners,
                &[target(RGB_FORMAT)],
                depth_state(true, wgpu::CompareFunction::Greater),
                samples,
            )
        };

        let texture = |label, format, samples, usage| {
            device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size: wgpu::Extent3d {
                    width,
                    height,
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: samples,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats: &[],
            })
        };
        let readable_usage = wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC;
        let readable = |label, format: wgpu::TextureFormat| {
            let bytes_per_pixel = format.block_copy_size(None).unwrap_or(4);
            let texture = texture(label, format, 1, readable_usage);
            Readable {
                view: texture.create_view(&Default::default()),
                texture,
                bytes_per_pixel,
                padded_bytes_per_row: (width * bytes_per_pixel)
                    .next_multiple_of(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT),
            }
        };
        let readables = [
            readable("rgb", RGB_FORMAT),
            readable("part", PART_FORMAT),
            readable("uv", UV_FORMAT),
            readable("z", Z_FORMAT),
        ];
        let attachment = wgpu::TextureUsages::RENDER_ATTACHMENT;
        let view = |t: wgpu::Texture| t.create_view(&Default::default());
        let staging = (0..FRAMES_IN_FLIGHT)
            .map(|_| StagingSet {
                buffers: readables
                    .iter()
                    .map(|r| {
                        device.create_buffer(&wgpu::BufferDescriptor {
                            label: Some("staging"),
                            size: (r.padded_bytes_per_row * height) as u64,
                            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
                            mapped_at_creation: false,
                        })
                    })
                    .collect(),
            })
            .collect();
        let passes = if single_pass {
            PassLayout::SinglePass
        } else {
            PassLayout::Multisampled {
                label_pipeline: pipeline(
                    "labels",
                    "label_vs",
                    "label_fs",
                    &corners,
                    &label_targets,
                    depth_state(true, wgpu::CompareFunction::Greater),
                    1,
                ),
                label_depth: view(texture("label depth", DEPTH_FORMAT, 1, attachment)),
                msaa: view(texture("rgb msaa", RGB_FORMAT, samples, attachment)),
            }
        };
        Resources {
            passes,
            environment_pipeline,
            backplate_pipeline,
            body_pipeline,
            rgb_depth: view(texture("rgb depth", DEPTH_FORMAT, samples, attachment)),
            readables,
            staging,
        }
    }
}

/// Uploads every environment (resampled to one size, full mip chain) as one texture array, and
/// their irradiance SH as one storage buffer. Returns the view, the buffer and the mip count.
fn upload_environments(
    gpu: &Gpu,
    environments: &EnvironmentLibrary,
) -> (wgpu::TextureView, wgpu::Buffer, u32) {
    let (width, height) = ENVIRONMENT_SIZE;
    let mut sh = Vec::with_capacity(9 * environments.len());
    let mut layers = Vec::with_capacity(environments.len());
    for environment in environments.iter() {
        let map = environment.map.resampled(width, height);
        sh.extend(map.irradiance_sh().map(|c| [c[0], c[1], c[2], 0.0]));
        layers.push(map.mip_chain());
    }
    let mip_count = layers[0].len() as u32;
    let texture = gpu.device.create_texture(&wgpu::TextureDescriptor {
        label: Some("environments"),
        size: wgpu::Extent3d {
            width: width as u32,
            height: height as u32,
            depth_or_array_layers: layers.len() as u32,
        },
        mip_level_count: mip_count,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        // Half floats are filterable everywhere (32-bit floats need an optional feature).
        format: wgpu::TextureFormat::Rgba16Float,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    for (layer, chain) in layers.iter().enumerate() {
        for (level, map) in chain.iter().enumerate() {
            let texels: Vec<u16> = map
                .texels
                .iter()
                .flat_map(|t| [t[0], t[1], t[2], 1.0])
                .map(|c| half::f16::from_f32(c).to_bits())
                .collect();
            gpu.queue.write_texture(
                wgpu::TexelCopyTextureInfo {
                    texture: &texture,
                    mip_level: level as u32,
                    origin: wgpu::Origin3d {
                        x: 0,
                        y: 0,
                        z: layer as u32,
                    },
                    aspect: wgpu::TextureAspect::All,
                },
                bytemuck::cast_slice(&texels),
                wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(map.width as u32 * 8),
                    rows_per_image: Some(map.height as u32),
                },
                wgpu::Extent3d {
                    width: map.width as u32,
                    height: map.height as u32,
                    depth_or_array_layers: 1,
                },
            );
        }
    }
    let view = texture.create_view(&wgpu::TextureViewDescriptor {
        dimension: Some(wgpu::TextureViewDimension::D2Array),
        ..Default::default()
    });
    let sh_buffer = gpu
        .device
        .create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("environment irradiance SH"),
            contents: bytemuck::cast_slice(&sh),
            usage: wgpu::BufferUsages::STORAGE,
        });
    (view, sh_buffer, mip_count)
}

fn upload_albedo(gpu: &Gpu, (width, height, rgba): (u32, u32, &[u8])) -> wgpu::TextureView {
    let texture = gpu.device.create_texture_with_data(
        &gpu.queue,
        &wgpu::TextureDescriptor {
            label: Some("skin albedo"),
            size: wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            // Linear factors (the skin tone is linear too), not sRGB-encoded colours.
            format: wgpu::TextureFormat::Rgba8Unorm,
            usage: wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        },
        wgpu::util::TextureDataOrder::LayerMajor,
        rgba,
    );
    texture.create_view(&Default::default())
}

/// Bakes the masks into one RGBA8 factor image at the largest mask's size (1x1 white without
/// masks): each texel is the product over masks of lerp(1, tint, coverage), masks sampled at the
/// nearest texel of their own resolution.
fn bake_albedo(skin: &SkinAlbedo) -> Result<(u32, u32, Vec<u8>)> {
    for mask in &skin.masks {
        let invalid = |field, expected: &str, found: String| RenderError::InvalidMask {
            mask: mask.name.clone(),
            field,
            expected: expected.into(),
            found,
        };
        if mask.width == 0 || mask.height == 0 {
            return Err(invalid(
                "size",
                "non-zero width and height",
                format!("{}x{}", mask.width, mask.height),
            ));
        }
        let expected_len = mask.width as usize * mask.height as usize;
        if mask.coverage.len() != expected_len {
            return Err(invalid(
                "coverage",
                &format!("{expected_len} bytes (width * height)"),
                mask.coverage.len().to_string(),
            ));
        }
        if mask.tint.iter().any(|c| !(0.0..=1.0).contains(c)) {
            return Err(invalid(
                "tint",
                "components in [0, 1]",
                format!("{:?}", mask.tint),
            ));
        }
    }
    let width = skin.masks.iter().map(|m| m.width).max().unwrap_or(1);
    let height = skin.masks.iter().map(|m| m.height).max().unwrap_or(1);
    let mut rgba = Vec::with_capacity(width as usize * height as usize * 4);
    for row in 0..height {
        for col in 0..width {
            let mut factor = [1.0f32; 3];
            for mask in &skin.masks {
                let mc = (col as u64 * mask.width as u64 / width as u64) as usize;
                let mr = (row as u64 * mask.height as u64 / height as u64) as usize;
                let coverage = mask.coverage[mr * mask.width as usize + mc] as f32 / 255.0;
                for k in 0..3 {
                    factor[k] *= 1.0 + (mask.tint[k] - 1.0) * coverage;
                }
            }
            rgba.extend(factor.map(|f| (f * 255.0).round() as u8));
            rgba.push(255);
        }
    }
    Ok((width, height, rgba))
}

/// Area-weighted smooth normals in the camera frame. Summed in triangle order, so the result
/// does not depend on threads or hashing. An unused or degenerate vertex faces the camera.
fn vertex_normals(positions: &[[f32; 3]], triangles: &[[u32; 3]], normals: &mut [[f32; 3]]) {
    normals.fill([0.0; 3]);
    for tri in triangles {
        let [a, b, c] = tri.map(|i| positions[i as usize]);
        let e1 = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let e2 = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
        let n = [
            e1[1] * e2[2] - e1[2] * e2[1],
            e1[2] * e2[0] - e1[0] * e2[2],
            e1[0] * e2[1] - e1[1] * e2[0],
        ];
        for &i in tri {
            for k in 0..3 {
                normals[i as usize][k] += n[k];
            }
        }
    }
    for n in normals.iter_mut() {
        let length = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        *n = if length > 0.0 {
            n.map(|c| c / length)
        } else {
            [0.0, 0.0, -1.0]
        };
    }
}

fn validate_mesh(mesh: &MeshTopology) -> Result<()> {
    let invalid = |field, expected: String, found: String| {
        Err(RenderError::InvalidMesh {
            field,
            expected,
            found,
        })
    };
    if mesh.triangles.is_empty() {
        return invalid("triangles", "at least one triangle".into(), "none".into());
    }
    if let Some((t, tri)) = mesh
        .triangles
        .iter()
        .enumerate()
        .find(|(_, t)| t.iter().any(|&v| v as usize >= mesh.vertex_count))
    {
        return invalid(
            "triangles",
            format!("vertex indices < vertex_count {}", mesh.vertex_count),
            format!("triangle {t} = {tri:?}"),
        );
    }
    if mesh.corner_uvs.len() != mesh.triangles.len() {
        return invalid(
            "corner_uvs",
            format!("{} entries (one per triangle)", mesh.triangles.len()),
            mesh.corner_uvs.len().to_string(),
        );
    }
    if let Some(t) = mesh
        .corner_uvs
        .iter()
        .position(|c| c.iter().flatten().any(|x| !x.is_finite()))
    {
        return invalid(
            "corner_uvs",
            "finite U and V".into(),
            format!("triangle {t} = {:?}", mesh.corner_uvs[t]),
        );
    }
    if mesh.triangle_parts.len() != mesh.triangles.len() {
        return invalid(
            "triangle_parts",
            format!("{} entries (one per triangle)", mesh.triangles.len()),
            mesh.triangle_parts.len().to_string(),
        );
    }
    if !mesh.corner_garments.is_empty() && mesh.corner_garments.len() != mesh.triangles.len() {
        return invalid(
            "corner_garments",
            format!(
                "none or {} entries (one per triangle)",
                mesh.triangles.len()
            ),
            mesh.corner_garments.len().to_string(),
        );
    }
    if let Some(t) = mesh.corner_garments.iter().position(|c| {
        c.iter()
            .flat_map(|g| {
                g.pattern
                    .iter()
                    .chain(&g.from_neck)
                    .chain([&g.torso_height, &g.arm, &g.leg])
            })
            .any(|x| !x.is_finite())
    }) {
        return invalid(
            "corner_garments",
            "finite coordinates".into(),
            format!("triangle {t} = {:?}", mesh.corner_garments[t]),
        );
    }
    if let Some(t) = mesh
        .triangle_parts
        .iter()
        .position(|p| !(1..=24).contains(p))
    {
        return invalid(
            "triangle_parts",
            "part indices in 1..=24".into(),
            format!("triangle {t} = {}", mesh.triangle_parts[t]),
        );
    }
    Ok(())
}

/// Checks the frame's clothing, backplate and light tint against what the renderer holds.
/// `backplate` is the image size when the renderer can show backplates.
fn validate_materials(
    frame: &FrameInput,
    dressable: bool,
    backplate: Option<(u32, u32)>,
) -> Result<()> {
    let invalid = |field, expected: String, found: String| {
        Err(RenderError::InvalidFrame {
            field,
            expected,
            found,
        })
    };
    if let Some(clothing) = frame.clothing {
        if !dressable {
            return invalid(
                "clothing",
                "none: the mesh has no garment coordinates".into(),
                "an outfit".into(),
            );
        }
        for (slot, (_, fabric)) in ["top", "bottom", "shoes", "hair"]
            .iter()
            .zip(clothing.slots())
            .filter_map(|(n, s)| Some((n, s?)))
        {
            if let Err((field, expected, found)) = clothing::validate_fabric(fabric) {
                return invalid(
                    "clothing",
                    format!("{slot} fabric {field}: {expected}"),
                    found,
                );
            }
        }
    }
    if let Some(plate) = frame.backplate {
        let Some((width, height)) = backplate else {
            return invalid(
                "backplate",
                "none: the environment library has no backgrounds".into(),
                format!("a {}x{} plate", plate.width, plate.height),
            );
        };
        let bytes = plate.width as usize * plate.height as usize * 4;
        if (plate.width, plate.height) != (width, height) || plate.rgba.len() != bytes {
            return invalid(
                "backplate",
                format!("{width}x{height} RGBA8 (the image size)"),
                format!(
                    "{}x{} with {} bytes",
                    plate.width,
                    plate.height,
                    plate.rgba.len()
                ),
            );
        }
    }
    if frame
        .light_tint
        .iter()
        .any(|c| !(c.is_finite() && *c >= 0.0))
    {
        return invalid(
            "light_tint",
            "finite linear RGB factors >= 0".into(),
            format!("{:?}", frame.light_tint),
        );
    }
    Ok(())
}

fn validate_frame(frame: &FrameInput, vertex_count: usize, environment_count: usize) -> Result<()> {
    let invalid = |field, expected: &str, found: String| {
        Err(RenderError::InvalidFrame {
            field,
            expected: expected.into(),
            found,
        })
    };
    if frame.vertices_cam.len() != vertex_count {
        return invalid(
            "vertices_cam",
            &format!("{vertex_count} vertices (the topology's vertex_count)"),
            frame.vertices_cam.len().to_string(),
        );
    }
    if let Some(i) = frame
        .vertices_cam
        .iter()
        .position(|v| v.iter().any(|c| !c.is_finite()))
    {
        return invalid(
            "vertices_cam",
            "finite coordinates",
            format!("vertex {i} = {:?}", frame.vertices_cam[i]),
        );
    }
    for (field, value) in [("fx", frame.fx), ("fy", frame.fy)] {
        if !(value.is_finite() && value > 0.0) {
            return invalid(field, "a finite focal length > 0 pixels", value.to_string());
        }
    }
    for (field, value) in [
        ("cx", frame.cx),
        ("cy", frame.cy),
        ("environment_rotation_deg", frame.environment_rotation_deg),
    ] {
        if !value.is_finite() {
            return invalid(field, "a finite number", value.to_string());
        }
    }
    let r = frame.camera_to_world;
    let orthonormal = (0..3).all(|i| {
        (0..3).all(|j| {
            let d: f32 = (0..3).map(|k| r[k][i] * r[k][j]).sum();
            (d - if i == j { 1.0 } else { 0.0 }).abs() < 1e-3
        })
    });
    if !orthonormal {
        return invalid(
            "camera_to_world",
            "a rotation matrix (orthonormal)",
            format!("{r:?}"),
        );
    }
    if frame.environment >= environment_count {
        return invalid(
            "environment",
            &format!("an index < {environment_count} (the library's size)"),
            frame.environment.to_string(),
        );
    }
    if !(frame.exposure.is_finite() && frame.exposure > 0.0) {
        return invalid(
            "exposure",
            "a finite factor > 0",
            frame.exposure.to_string(),
        );
    }
    if frame.skin_tone.iter().any(|c| !(0.0..=1.0).contains(c)) {
        return invalid(
            "skin_tone",
            "linear RGB components in [0, 1]",
            format!("{:?}", frame.skin_tone),
        );
    }
    if !(0.0..=1.0).contains(&frame.roughness) {
        return invalid(
            "roughness",
            "a value in [0, 1]",
            frame.roughness.to_string(),
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::AlbedoMask;

    #[test]
    fn albedo_without_masks_is_one_white_texel() {
        assert_eq!(
            bake_albedo(&SkinAlbedo::default()).unwrap(),
            (1, 1, vec![255, 255, 255, 255])
        );
    }

    #[test]
    fn albedo_masks_multiply_their_tints_by_coverage() {
        let lips = AlbedoMask {
            name: "lips".into(),
            width: 2,
            height: 1,
            coverage: vec![255, 0],
            tint: [0.5, 0.2, 0.2],
        };
        // Half coverage everywhere at a coarser resolution: factor lerp(1, 0.6, 0.5) = 0.8.
        let face = AlbedoMask {
            name: "face".into(),
            width: 1,
            height: 1,
            coverage: vec![128],
            tint: [0.6, 0.6, 0.6],
        };
        let (w, h, rgba) = bake_albedo(&SkinAlbedo {
            masks: vec![lips, face],
        })
        .unwrap();
        assert_eq!((w, h), (2, 1));
        let half = 1.0 - 0.4 * 128.0 / 255.0;
        let expect = |f: f32| (f * 255.0).round() as u8;
        assert_eq!(
            &rgba[0..4],
            &[
                expect(0.5 * half),
                expect(0.2 * half),
                expect(0.2 * half),
                255
            ]
        );
        assert_eq!(
            &rgba[4..8],
            &[expect(half), expect(half), expect(half), 255]
        );
    }

    #[test]
    fn bad_masks_name_the_mask_and_field() {
        let mask = AlbedoMask {
            name: "nails".into(),
            width: 2,
            height: 2,
            coverage: vec![0; 3],
            tint: [1.0; 3],
        };
        let err = bake_albedo(&SkinAlbedo { masks: vec![mask] })
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("nails") && err.contains("coverage") && err.contains("4 bytes"),
            "{err}"
        );
    }

    #[test]
    fn normals_of_a_tetrahedron_corner_are_the_normalised_area_weighted_sum() {
        // Two triangles sharing vertex 0: one in the z = 1 plane (normal +z, area 0.5), one in
        // the x = 0 plane (normal along +x, area 1).
        let positions = [
            [0.0, 0.0, 1.0],
            [1.0, 0.0, 1.0],
            [0.0, 1.0, 1.0],
            [0.0, 0.0, 3.0],
            [0.0, 1.0, 1.0],
        ];
        let triangles = [[0, 1, 2], [0, 4, 3]];
        // Stale contents must be overwritten, not accumulated into.
        let mut normals = vec![[9.0; 3]; 5];
        vertex_normals(&positions, &triangles, &mut normals);
        let s = 5.0f32.sqrt();
        let n0 = normals[0];
        assert!(
            (n0[0] - 2.0 / s).abs() < 1e-6 && (n0[2] - 1.0 / s).abs() < 1e-6 && n0[1].abs() < 1e-6,
            "{n0:?}"
        );
        assert_eq!(normals[1], [0.0, 0.0, 1.0]);
    }

    #[test]
    fn mesh_validation_names_the_field() {
        let mesh = MeshTopology {
            vertex_count: 3,
            triangles: vec![[0, 1, 2]],
            corner_uvs: vec![[[0.0; 2]; 3]],
            triangle_parts: vec![25],
            corner_garments: Vec::new(),
        };
        let err = validate_mesh(&mesh).unwrap_err().to_string();
        assert!(
            err.contains("triangle_parts") && err.contains("25"),
            "{err}"
        );
        let mesh = MeshTopology {
            triangles: vec![[0, 1, 3]],
            triangle_parts: vec![1],
            ..mesh
        };
        let err = validate_mesh(&mesh).unwrap_err().to_string();
        assert!(
            err.contains("vertex_count 3") && err.contains("[0, 1, 3]"),
            "{err}"
        );
    }

    #[test]
    fn distinct_corners_merge_only_identical_corners() {
        // Two triangles of a quad share the edge 1-2. Triangle 0 is part 3; triangle 1 is part 3
        // too but has another UV at vertex 2 (a seam); a third triangle on vertex 1 is part 5.
        let mesh = MeshTopology {
            vertex_count: 5,
            triangles: vec![[0, 1, 2], [2, 1, 3], [1, 4, 3]],
            corner_uvs: vec![
                [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]],
                [[0.5, 1.0], [1.0, 0.0], [1.0, 1.0]],
                [[1.0, 0.0], [0.2, 0.2], [1.0, 1.0]],
            ],
            triangle_parts: vec![3, 3, 5],
            corner_garments: Vec::new(),
        };
        let merged = DistinctCorners::of(&mesh);
        // Shared: vertex 1 (part 3, same UV) between triangles 0 and 1. Not shared: vertex 2
        // (UV seam), vertex 1 and 3 in triangle 2 (another part).
        assert_eq!(merged.indices, [0, 1, 2, 3, 1, 4, 5, 6, 7]);
        assert_eq!(merged.vertices, [0, 1, 2, 2, 3, 1, 4, 3]);
        for (t, triangle) in mesh.triangles.iter().enumerate() {
            for k in 0..3 {
                let c = merged.indices[3 * t + k] as usize;
                assert_eq!(merged.vertices[c], triangle[k]);
                assert_eq!(merged.corners[c].part, u32::from(mesh.triangle_parts[t]));
                assert_eq!(merged.corners[c].uv, mesh.corner_uvs[t][k]);
            }
        }
    }
}
