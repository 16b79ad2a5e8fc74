//! The render pipelines, all from one shader module, and the layout of a frame's passes.

use super::gpu_types::{Corner, PosedCorner, ShadingCornerGpu, vertex_layout};
use super::targets::{DEPTH_FORMAT, PART_FORMAT, RGB_FORMAT, UV_FORMAT, Z_FORMAT, attachment};

/// The whole shader, kept next to the code that binds it. It holds the rule that no condition
/// may depend on uniforms alone (see the note above `backplate_fs`).
pub(super) const SHADER: &str = include_str!("../../shaders/render.wgsl");

/// The pipelines every frame uses.
pub(super) struct Pipelines {
    /// The two backgrounds are two pipelines, not one shader branching on a flag: see the
    /// note above `backplate_fs` in render.wgsl.
    pub environment: wgpu::RenderPipeline,
    pub backplate: wgpu::RenderPipeline,
    pub body: wgpu::RenderPipeline,
}

/// How a frame's passes are laid out, by antialiasing.
pub(super) enum PassLayout {
    /// 4x MSAA: a single-sample label pass, then the RGB pass into `msaa`, resolved into the RGB
    /// readable. Labels cannot share a multisampled pass (see the crate docs).
    Multisampled {
        label_pipeline: wgpu::RenderPipeline,
        label_depth: wgpu::TextureView,
        msaa: wgpu::TextureView,
    },
    /// No MSAA: one single-sample pass in which the body writes the RGB image and the labels at
    /// once, so its vertices are shaded and binned once instead of twice (FXAA's too: it filters
    /// the read-back image).
    SinglePass,
}

impl Pipelines {
    /// The pipelines for `samples` per pixel of the RGB target, and the passes they draw in
    /// (with the label pass's own targets under MSAA) for images of `size`.
    pub fn new(
        device: &wgpu::Device,
        bind_group_layouts: [&wgpu::BindGroupLayout; 2],
        size: (u32, u32),
        samples: u32,
    ) -> (Self, PassLayout) {
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("render.wgsl"),
            source: wgpu::ShaderSource::Wgsl(SHADER.into()),
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("frame"),
            bind_group_layouts: &bind_group_layouts.map(Some),
            immediate_size: 0,
        });
        let corner_layout = vertex_layout::<Corner>(&Corner::ATTRIBUTES);
        let posed_layout = vertex_layout::<PosedCorner>(&PosedCorner::ATTRIBUTES);
        let garment_layout = vertex_layout::<ShadingCornerGpu>(&ShadingCornerGpu::ATTRIBUTES);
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
                // Drawn after the body at depth 0 (infinitely far, the clear value): it passes
                // only where nothing nearer was drawn, and writes no depth.
                depth_state(false, wgpu::CompareFunction::GreaterEqual),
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
        let attachment = |label, format, samples| attachment(device, size, label, format, samples);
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
                label_depth: attachment("label depth", DEPTH_FORMAT, 1),
                msaa: attachment("rgb msaa", RGB_FORMAT, samples),
            }
        };
        let pipelines = Pipelines {
            environment: environment_pipeline,
            backplate: backplate_pipeline,
            body: body_pipeline,
        };
        (pipelines, passes)
    }
}
