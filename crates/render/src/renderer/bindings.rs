//! The shader's resource bindings, declared once: each table below gives the binding number, the
//! WGSL variable, the stages and the binding type of every `@group(g) @binding(b) var` in the
//! crate's `shaders/render.wgsl`, and both the bind-group layout and the bind group are built
//! from it. A unit test parses the WGSL and checks it against the tables, so neither side can
//! drift.
//!
//! Three groups: [`SCENE`] holds what stays bound for the renderer's life (environments, albedo,
//! pattern tiles, backplate, samplers; the textures' contents may change per frame, the bindings
//! never do), [`FRAME`] the per-frame uniform block, and [`SURFACE`], without MSAA only, the
//! surface pass's targets that the shading pass reads.

use super::gpu_types::FrameUniforms;
use super::materials::FrameTextures;
use super::scene::SceneResources;

/// One `var` of the shader.
pub(super) struct Binding {
    pub binding: u32,
    /// The WGSL variable's name.
    pub name: &'static str,
    pub visibility: wgpu::ShaderStages,
    pub ty: wgpu::BindingType,
}

/// The bindings of one bind group, in binding order.
pub(super) struct BindGroupTable<const N: usize> {
    /// The `@group` index, also the slot the group is set to in each pass.
    pub group: u32,
    pub label: &'static str,
    pub bindings: [Binding; N],
}

const STAGES: wgpu::ShaderStages = wgpu::ShaderStages::VERTEX_FRAGMENT;
const FILTERING_SAMPLER: wgpu::BindingType =
    wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering);

const fn float_texture(view_dimension: wgpu::TextureViewDimension) -> wgpu::BindingType {
    wgpu::BindingType::Texture {
        sample_type: wgpu::TextureSampleType::Float { filterable: true },
        view_dimension,
        multisampled: false,
    }
}

/// A float texture read with `textureLoad` only (z and UV, f32 targets, are not filterable).
const UNFILTERED_TEXTURE: wgpu::BindingType = wgpu::BindingType::Texture {
    sample_type: wgpu::TextureSampleType::Float { filterable: false },
    view_dimension: wgpu::TextureViewDimension::D2,
    multisampled: false,
};

const fn binding(binding: u32, name: &'static str, ty: wgpu::BindingType) -> Binding {
    Binding {
        binding,
        name,
        visibility: STAGES,
        ty,
    }
}

/// Group 0: bound for the renderer's life.
pub(super) const SCENE: BindGroupTable<7> = BindGroupTable {
    group: 0,
    label: "scene bindings",
    bindings: [
        binding(
            0,
            "env_maps",
            float_texture(wgpu::TextureViewDimension::D2Array),
        ),
        binding(1, "env_sampler", FILTERING_SAMPLER),
        binding(
            2,
            "albedo_map",
            float_texture(wgpu::TextureViewDimension::D2),
        ),
        binding(3, "albedo_sampler", FILTERING_SAMPLER),
        binding(
            4,
            "pattern_tiles",
            float_texture(wgpu::TextureViewDimension::D2Array),
        ),
        binding(5, "pattern_sampler", FILTERING_SAMPLER),
        binding(
            6,
            "backplate",
            float_texture(wgpu::TextureViewDimension::D2),
        ),
    ],
};

/// Group 1: what each frame writes.
pub(super) const FRAME: BindGroupTable<1> = BindGroupTable {
    group: 1,
    label: "frame bindings",
    bindings: [binding(
        0,
        "frame",
        wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: false,
            min_binding_size: None,
        },
    )],
};

/// Group 2: the surface pass's normal, material, z and UV, set in the shading pass only (a pass
/// that renders into a texture cannot also bind it).
pub(super) const SURFACE: BindGroupTable<4> = BindGroupTable {
    group: 2,
    label: "surface bindings",
    bindings: [
        binding(0, "surface_normal", UNFILTERED_TEXTURE),
        binding(1, "surface_material", UNFILTERED_TEXTURE),
        binding(2, "surface_z", UNFILTERED_TEXTURE),
        binding(3, "surface_uv", UNFILTERED_TEXTURE),
    ],
};

impl<const N: usize> BindGroupTable<N> {
    pub fn layout(&self, device: &wgpu::Device) -> wgpu::BindGroupLayout {
        let entries = self
            .bindings
            .each_ref()
            .map(|b| wgpu::BindGroupLayoutEntry {
                binding: b.binding,
                visibility: b.visibility,
                ty: b.ty,
                count: None,
            });
        device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some(self.label),
            entries: &entries,
        })
    }

    /// The bind group of `resources`, given with their WGSL names in the table's order.
    ///
    /// # Panics
    ///
    /// If a name differs from the table's: a programming error, caught by any test that opens
    /// a renderer.
    pub fn bind_group(
        &self,
        device: &wgpu::Device,
        layout: &wgpu::BindGroupLayout,
        resources: [(&str, wgpu::BindingResource<'_>); N],
    ) -> wgpu::BindGroup {
        let entries = self
            .bindings
            .each_ref()
            .into_iter()
            .zip(resources)
            .map(|(b, (name, resource))| {
                assert_eq!(name, b.name, "{}: resources out of table order", self.label);
                wgpu::BindGroupEntry {
                    binding: b.binding,
                    resource,
                }
            })
            .collect::<Vec<_>>();
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(self.label),
            layout,
            entries: &entries,
        })
    }
}

/// The scene and frame groups with their layouts, and the uniform buffer the frame group binds.
pub(super) struct BindGroups {
    scene_layout: wgpu::BindGroupLayout,
    scene: wgpu::BindGroup,
    frame_layout: wgpu::BindGroupLayout,
    frame: wgpu::BindGroup,
    /// The uniform block of [`FRAME`], rewritten before each frame's submission.
    pub uniforms: wgpu::Buffer,
}

impl BindGroups {
    pub fn new(device: &wgpu::Device, scene: &SceneResources, textures: &FrameTextures) -> Self {
        let uniforms = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("frame uniforms"),
            size: size_of::<FrameUniforms>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let (pattern_tiles, backplate) = (textures.pattern_tiles_view(), textures.backplate_view());
        let scene_layout = SCENE.layout(device);
        let scene = SCENE.bind_group(
            device,
            &scene_layout,
            [
                (
                    "env_maps",
                    wgpu::BindingResource::TextureView(&scene.env_maps),
                ),
                (
                    "env_sampler",
                    wgpu::BindingResource::Sampler(&scene.env_sampler),
                ),
                (
                    "albedo_map",
                    wgpu::BindingResource::TextureView(&scene.albedo_map),
                ),
                (
                    "albedo_sampler",
                    wgpu::BindingResource::Sampler(&scene.albedo_sampler),
                ),
                (
                    "pattern_tiles",
                    wgpu::BindingResource::TextureView(&pattern_tiles),
                ),
                (
                    "pattern_sampler",
                    wgpu::BindingResource::Sampler(&scene.pattern_sampler),
                ),
                ("backplate", wgpu::BindingResource::TextureView(&backplate)),
            ],
        );
        let frame_layout = FRAME.layout(device);
        let frame = FRAME.bind_group(
            device,
            &frame_layout,
            [("frame", uniforms.as_entire_binding())],
        );
        BindGroups {
            scene_layout,
            scene,
            frame_layout,
            frame,
            uniforms,
        }
    }

    /// Both layouts in group order, for the pipeline layout.
    pub fn layouts(&self) -> [&wgpu::BindGroupLayout; 2] {
        [&self.scene_layout, &self.frame_layout]
    }

    /// Sets both groups on `pass`: bind groups are state of a render pass, so each pass of the
    /// frame sets them again (the groups themselves are never rebuilt).
    pub fn set(&self, pass: &mut wgpu::RenderPass<'_>) {
        pass.set_bind_group(SCENE.group, &self.scene, &[]);
        pass.set_bind_group(FRAME.group, &self.frame, &[]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `(group, binding, name, kind)` of every `@group(g) @binding(b) var` line of the shader,
    /// where kind is the address space of a buffer (`uniform`, `storage, read`) or the type of a
    /// handle without its parameters (`texture_2d`, `sampler`).
    fn wgsl_bindings(source: &str) -> Vec<(u32, u32, String, String)> {
        let declarations: Vec<&str> = source
            .lines()
            .map(str::trim)
            .filter(|l| l.contains("@binding("))
            .collect();
        let parsed: Vec<_> = declarations
            .iter()
            .filter_map(|line| {
                let (group, rest) = line.strip_prefix("@group(")?.split_once(") @binding(")?;
                let (binding, rest) = rest.split_once(") var")?;
                let (space, declaration) = match rest.strip_prefix('<') {
                    Some(rest) => rest.split_once("> ")?,
                    None => ("", rest.trim_start()),
                };
                let (name, ty) = declaration.trim_end_matches(';').split_once(": ")?;
                let kind = if space.is_empty() {
                    ty.split('<').next()?
                } else {
                    space
                };
                Some((
                    group.parse().ok()?,
                    binding.parse().ok()?,
                    name.to_owned(),
                    kind.to_owned(),
                ))
            })
            .collect();
        assert_eq!(
            parsed.len(),
            declarations.len(),
            "every binding line parses: {declarations:#?}"
        );
        parsed
    }

    /// The WGSL kind a binding type is declared with.
    fn wgsl_kind(ty: &wgpu::BindingType) -> &'static str {
        match ty {
            wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Uniform,
                ..
            } => "uniform",
            wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Storage { read_only: true },
                ..
            } => "storage, read",
            wgpu::BindingType::Texture {
                view_dimension: wgpu::TextureViewDimension::D2,
                ..
            } => "texture_2d",
            wgpu::BindingType::Texture {
                view_dimension: wgpu::TextureViewDimension::D2Array,
                ..
            } => "texture_2d_array",
            wgpu::BindingType::Sampler(_) => "sampler",
            other => panic!("no WGSL kind for {other:?} in this test"),
        }
    }

    fn table_rows<const N: usize>(table: &BindGroupTable<N>) -> Vec<(u32, u32, String, String)> {
        table
            .bindings
            .iter()
            .map(|b| {
                (
                    table.group,
                    b.binding,
                    b.name.to_owned(),
                    wgsl_kind(&b.ty).to_owned(),
                )
            })
            .collect()
    }

    #[test]
    fn the_tables_declare_exactly_the_shaders_bindings() {
        let mut expected = table_rows(&SCENE);
        expected.extend(table_rows(&FRAME));
        expected.extend(table_rows(&SURFACE));
        expected.sort();
        let mut found = wgsl_bindings(super::super::pipelines::SHADER);
        found.sort();
        assert_eq!(found, expected);
    }
}
