//! The FXAA post-process pass of [`crate::Antialiasing::Fxaa`]: the single-pass layout draws the
//! RGB image into [`FxaaPass::unfiltered`] instead of the readable target, and this fullscreen
//! pass filters it into the readable target (shaders/fxaa.wgsl). The labels are drawn as without
//! antialiasing and never pass through it: the filter only reads the part labels, to find the
//! geometry edges it smooths.

use super::bindings::{BindGroupTable, Binding};
use super::targets::RGB_FORMAT;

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

/// The unfiltered image, the filter's pipeline and the bind group that reads the image.
pub(super) struct FxaaPass {
    /// The geometry pass's RGB attachment: sRGB like the readable target, so the geometry
    /// pipelines are the same as without antialiasing.
    pub unfiltered: wgpu::TextureView,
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
        let unfiltered = device
            .create_texture(&wgpu::TextureDescriptor {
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
                usage: wgpu::TextureUsages::RENDER_ATTACHMENT
                    | wgpu::TextureUsages::TEXTURE_BINDING,
                view_formats: &[],
            })
            .create_view(&Default::default());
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
                ("source", wgpu::BindingResource::TextureView(&unfiltered)),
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

    /// Records the filter from [`FxaaPass::unfiltered`] into `output` (every pixel is written).
    pub fn record(&self, encoder: &mut wgpu::CommandEncoder, output: &wgpu::TextureView) {
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("fxaa"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: output,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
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
        pass.draw(0..3, 0..1);
    }
}
