//! The render pipelines, all from one shader module, and the layout of a frame's passes.

use super::bindings::SURFACE;
use super::gpu_types::{Corner, GarmentVertexGpu, PosedCorner, ShadingCornerGpu, vertex_layout};
use super::readback::Readables;
use super::targets::{
    DEPTH_FORMAT, MASK_FORMAT, PART_FORMAT, RGB_FORMAT, SURFACE_FORMAT, UV_FORMAT, Z_FORMAT,
    attachment, sampled_attachment,
};

/// The whole shader, kept next to the code that binds it. It holds the rule that no condition
/// may depend on uniforms alone (see the note above `backplate_fs`).
pub(super) const SHADER: &str = include_str!("../../shaders/render.wgsl");

/// The pipelines every frame uses.
pub(super) struct Pipelines {
    /// The two backgrounds are two pipelines, not one shader branching on a flag: see the
    /// note above `backplate_fs` in render.wgsl.
    pub environment: wgpu::RenderPipeline,
    pub backplate: wgpu::RenderPipeline,
    /// The body as the passes draw it: shaded (MSAA), or into the surface targets (deferred).
    pub body: wgpu::RenderPipeline,
    /// The garments, drawn after the body like it, but never into the label targets.
    pub garments: wgpu::RenderPipeline,
}

/// How a frame's passes are laid out, by antialiasing.
pub(super) enum PassLayout {
    /// 4x MSAA: a single-sample label pass, then the RGB pass into `msaa`, resolved into the RGB
    /// readable. Labels cannot share a multisampled pass (see the crate docs).
    Multisampled {
        label_pipeline: wgpu::RenderPipeline,
        /// The garments into the label pass's person mask, and nothing else.
        garment_mask_pipeline: wgpu::RenderPipeline,
        label_depth: wgpu::TextureView,
        msaa: wgpu::TextureView,
    },
    /// No MSAA (FXAA's too: it filters the read-back image): deferred shading. The surface pass
    /// draws the body once into the labels and the surface targets; the shading pass lights
    /// every pixel the body covers in one full-frame draw, then draws the background behind it.
    /// See `body_surface_fs` in render.wgsl for why.
    Deferred {
        shading_pipeline: wgpu::RenderPipeline,
        /// The surface pass's normal-and-occlusion and material targets (see `body_surface_fs`).
        surface_normal: wgpu::TextureView,
        surface_material: wgpu::TextureView,
        /// [`SURFACE`]: those two and the z and UV readables, for the shading pass.
        surface_group: wgpu::BindGroup,
    },
}

impl Pipelines {
    /// The pipelines for `samples` per pixel of the RGB target, and the passes they draw in
    /// (with the label pass's own targets under MSAA, the surface targets without) for images of
    /// `size`; the deferred shading pass reads the UV and z of `readables`.
    pub fn new(
        device: &wgpu::Device,
        bind_group_layouts: [&wgpu::BindGroupLayout; 2],
        size: (u32, u32),
        samples: u32,
        readables: &Readables,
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
        // A target of the pass that this pipeline leaves as it is (garments and the labels).
        let untouched = |format| {
            Some(wgpu::ColorTargetState {
                format,
                blend: None,
                write_mask: wgpu::ColorWrites::empty(),
            })
        };
        let pipeline = |layout: &wgpu::PipelineLayout,
                        label: &str,
                        vs: &str,
                        fs: &str,
                        buffers: &[Option<wgpu::VertexBufferLayout>],
                        targets: &[Option<wgpu::ColorTargetState>],
                        depth,
                        samples| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(label),
                layout: Some(layout),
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
        let garment_vertices = [Some(vertex_layout::<GarmentVertexGpu>(
            &GarmentVertexGpu::ATTRIBUTES,
        ))];
        // Without MSAA the shading pass also writes the person mask, which the backgrounds
        // leave at 0.
        let background_targets: &[Option<wgpu::ColorTargetState>] = if samples == 1 {
            &[target(RGB_FORMAT), untouched(MASK_FORMAT)]
        } else {
            &[target(RGB_FORMAT)]
        };
        let background = |label, fs| {
            pipeline(
                &pipeline_layout,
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
        let untouched_labels = [
            untouched(PART_FORMAT),
            untouched(UV_FORMAT),
            untouched(Z_FORMAT),
        ];
        let (body_pipeline, garment_pipeline, passes) = if samples == 1 {
            let surface_normal = sampled_attachment(device, size, "surface normal", SURFACE_FORMAT);
            let surface_material =
                sampled_attachment(device, size, "surface material", SURFACE_FORMAT);
            let [_, _, uv_readable, z_readable, _] = readables;
            let surface_layout = SURFACE.layout(device);
            let surface_group = SURFACE.bind_group(
                device,
                &surface_layout,
                [
                    (
                        "surface_normal",
                        wgpu::BindingResource::TextureView(&surface_normal),
                    ),
                    (
                        "surface_material",
                        wgpu::BindingResource::TextureView(&surface_material),
                    ),
                    (
                        "surface_z",
                        wgpu::BindingResource::TextureView(&z_readable.view),
                    ),
                    (
                        "surface_uv",
                        wgpu::BindingResource::TextureView(&uv_readable.view),
                    ),
                ],
            );
            let [scene_layout, frame_layout] = bind_group_layouts;
            let shading_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some("deferred shading"),
                bind_group_layouts: &[
                    Some(scene_layout),
                    Some(frame_layout),
                    Some(&surface_layout),
                ],
                immediate_size: 0,
            });
            let [part, uv, z] = label_targets;
            let body = pipeline(
                &pipeline_layout,
                "body surface",
                "body_vs",
                "body_surface_fs",
                &dressed_corners,
                &[part, uv, z, target(SURFACE_FORMAT), target(SURFACE_FORMAT)],
                depth_state(true, wgpu::CompareFunction::Greater),
                1,
            );
            let [part, uv, z] = untouched_labels;
            let garments = pipeline(
                &pipeline_layout,
                "garment surface",
                "garment_vs",
                "garment_surface_fs",
                &garment_vertices,
                &[part, uv, z, target(SURFACE_FORMAT), target(SURFACE_FORMAT)],
                depth_state(true, wgpu::CompareFunction::Greater),
                1,
            );
            let shading_pipeline = pipeline(
                &shading_layout,
                "body shading",
                "background_vs",
                "body_shading_fs",
                &[],
                &[target(RGB_FORMAT), target(MASK_FORMAT)],
                // One triangle over the frame at depth 0, which passes only where the surface
                // pass left a depth above it: the pixels the body covers.
                depth_state(false, wgpu::CompareFunction::Less),
                1,
            );
            let passes = PassLayout::Deferred {
                shading_pipeline,
                surface_normal,
                surface_material,
                surface_group,
            };
            (body, garments, passes)
        } else {
            let body = pipeline(
                &pipeline_layout,
                "body",
                "body_vs",
                "body_fs",
                &dressed_corners,
                &[target(RGB_FORMAT)],
                depth_state(true, wgpu::CompareFunction::Greater),
                samples,
            );
            let garments = pipeline(
                &pipeline_layout,
                "garments",
                "garment_vs",
                "garment_fs",
                &garment_vertices,
                &[target(RGB_FORMAT)],
                depth_state(true, wgpu::CompareFunction::Greater),
                samples,
            );
            let [part, uv, z] = label_targets;
            let [no_part, no_uv, no_z] = untouched_labels;
            let passes = PassLayout::Multisampled {
                label_pipeline: pipeline(
                    &pipeline_layout,
                    "labels",
                    "label_vs",
                    "label_fs",
                    &corners,
                    &[part, uv, z, target(MASK_FORMAT)],
                    depth_state(true, wgpu::CompareFunction::Greater),
                    1,
                ),
                // The mask is everything the person covers, whatever is in front: no depth.
                garment_mask_pipeline: pipeline(
                    &pipeline_layout,
                    "garment mask",
                    "garment_vs",
                    "garment_mask_fs",
                    &garment_vertices,
                    &[no_part, no_uv, no_z, target(MASK_FORMAT)],
                    depth_state(false, wgpu::CompareFunction::Always),
                    1,
                ),
                label_depth: attachment(device, size, "label depth", DEPTH_FORMAT, 1),
                msaa: attachment(device, size, "rgb msaa", RGB_FORMAT, samples),
            };
            (body, garments, passes)
        };
        let pipelines = Pipelines {
            environment: environment_pipeline,
            backplate: backplate_pipeline,
            body: body_pipeline,
            garments: garment_pipeline,
        };
        (pipelines, passes)
    }
}
