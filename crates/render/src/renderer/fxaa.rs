//! The FXAA post-process pass of [`crate::Antialiasing::Fxaa`]: the frame is drawn as without
//! antialiasing, its RGB image is copied, and this pass filters the copy back into the readable
//! target at the geometry edges only (shaders/fxaa.wgsl), within the body's bounding box
//! ([`edge_region`]): its cost follows the body's size on screen, not the image's. The labels
//! never pass through it: the filter only reads the part labels, to find the edges it smooths.

use super::NEAR_PLANE_M;
use super::bindings::{BindGroupTable, Binding};
use super::readback::Readable;
use super::targets::RGB_FORMAT;
use crate::FrameInput;

/// The filter's shader, kept next to the code that binds it.
pub(super) const SHADER: &str = include_str!("../../shaders/fxaa.wgsl");

/// The filter's only bind group: the unfiltered image, the bilinear sampler of its fetches
/// between texels, and the part labels that say which pixels are at a geometry edge.
pub(super) const BINDINGS: BindGroupTable<3> = BindGroupTable {
    group: 0,
    label: "fxaa bindings",
    bindings: [
        Binding {
            binding: 0,
            name: "source",
            visibility: wgpu::ShaderStages::FRAGMENT,
            ty: wgpu::BindingType::Texture {
                sample_type: wgpu::TextureSampleType::Float { filterable: true },
                view_dimension: wgpu::TextureViewDimension::D2,
                multisampled: false,
            },
        },
        Binding {
            binding: 1,
            name: "source_sampler",
            visibility: wgpu::ShaderStages::FRAGMENT,
            ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
        },
        Binding {
            binding: 2,
            name: "part",
            visibility: wgpu::ShaderStages::FRAGMENT,
            ty: wgpu::BindingType::Texture {
                sample_type: wgpu::TextureSampleType::Uint,
                view_dimension: wgpu::TextureViewDimension::D2,
                multisampled: false,
            },
        },
    ],
};

/// The copy of the unfiltered image, the filter's pipeline and the bind group that reads it.
pub(super) struct FxaaPass {
    /// Each frame's RGB image before filtering, copied from the readable target: the filter
    /// reads its neighbourhood while it writes the target.
    unfiltered: wgpu::Texture,
    pipeline: wgpu::RenderPipeline,
    bind_group: wgpu::BindGroup,
}

impl FxaaPass {
    /// The filter for images of the given size, gated by the frame's `part` label target.
    pub fn new(
        device: &wgpu::Device,
        (width, height): (u32, u32),
        part: &wgpu::TextureView,
    ) -> Self {
        let unfiltered = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("rgb unfiltered"),
            size: wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: RGB_FORMAT,
            usage: wgpu::TextureUsages::COPY_DST | wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        });
        // Bilinear between texels; clamped so the edge search never wraps across the image.
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("fxaa source"),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            ..Default::default()
        });
        let layout = BINDINGS.layout(device);
        let bind_group = BINDINGS.bind_group(
            device,
            &layout,
            [
                (
                    "source",
                    wgpu::BindingResource::TextureView(
                        &unfiltered.create_view(&Default::default()),
                    ),
                ),
                ("source_sampler", wgpu::BindingResource::Sampler(&sampler)),
                ("part", wgpu::BindingResource::TextureView(part)),
            ],
        );
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("fxaa.wgsl"),
            source: wgpu::ShaderSource::Wgsl(SHADER.into()),
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("fxaa"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("fxaa"),
            layout: Some(&pipeline_layout),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("fullscreen_vs"),
                compilation_options: Default::default(),
                buffers: &[],
            },
            primitive: Default::default(),
            depth_stencil: None,
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some("fxaa_fs"),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format: RGB_FORMAT,
                    blend: None,
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            multiview_mask: None,
            cache: None,
        });
        FxaaPass {
            unfiltered,
            pipeline,
            bind_group,
        }
    }

    /// Records the filter of `rgb`, the frame's drawn image, in place: the image is copied, and
    /// the pixels at geometry edges inside the body's bounding box are filtered from the copy.
    /// Every other pixel keeps its drawn value exactly.
    pub fn record(&self, encoder: &mut wgpu::CommandEncoder, rgb: &Readable, frame: &FrameInput) {
        let size = self.unfiltered.size();
        let Some(region) = edge_region(frame, (size.width, size.height)) else {
            return;
        };
        encoder.copy_texture_to_texture(
            rgb.texture.as_image_copy(),
            self.unfiltered.as_image_copy(),
            size,
        );
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("fxaa"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: &rgb.view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Load,
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: None,
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(BINDINGS.group, &self.bind_group, &[]);
        let PixelRect {
            x,
            y,
            width,
            height,
        } = region;
        pass.set_scissor_rect(x, y, width, height);
        pass.draw(0..3, 0..1);
    }
}

/// A rectangle of whole pixels: columns `x..x + width`, rows `y..y + height`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct PixelRect {
    pub x: u32,
    pub y: u32,
    pub width: u32,
    pub height: u32,
}

/// The pixels whose part label can differ from a 4-neighbour's, for an image of `size`: the
/// bounding box of the body's projected vertices, one pixel wider on every side, clamped to the
/// image. A covered pixel's centre lies inside a projected triangle, hence inside that box, as
/// long as every vertex is in front of the near plane; when one is not, clipping can put the
/// silhouette anywhere, and the whole image is returned. `None` when no pixel can be at an edge.
pub(super) fn edge_region(frame: &FrameInput, (width, height): (u32, u32)) -> Option<PixelRect> {
    let whole = PixelRect {
        x: 0,
        y: 0,
        width,
        height,
    };
    let (mut low, mut high) = ([f32::INFINITY; 2], [f32::NEG_INFINITY; 2]);
    for &[x, y, z] in frame.vertices_cam {
        if !(z > NEAR_PLANE_M) {
            return Some(whole);
        }
        let pixel = [frame.fx * x / z + frame.cx, frame.fy * y / z + frame.cy];
        for axis in 0..2 {
            low[axis] = low[axis].min(pixel[axis]);
            high[axis] = high[axis].max(pixel[axis]);
        }
    }
    // Whole pixels from one left of the box's first to one right of its last (a pixel at the
    // box's edge can have its neighbour outside), as a half-open range within 0..extent.
    let span = |axis: usize, extent: u32| {
        let first = (low[axis].floor() - 1.0).max(0.0);
        let end = (high[axis].ceil() + 1.0).min(extent as f32);
        (first < end).then(|| (first as u32, (end - first) as u32))
    };
    let ((x, width), (y, height)) = (span(0, width)?, span(1, height)?);
    Some(PixelRect {
        x,
        y,
        width,
        height,
    })
}
