//! The bytes the GPU reads: the uniform block and the vertex buffers' elements, each laid out
//! like its counterpart in the crate's `shaders/render.wgsl`. The size assertions fail the build
//! when a field is added on one side only.

use bytemuck::{Pod, Zeroable};

use crate::clothing::GARMENT_SLOTS;

/// The per-frame uniform block: WGSL `struct Frame` (416 bytes: eight `vec4`s, four `Garment`s,
/// one more `vec4`, nine SH coefficients).
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
pub(super) struct FrameUniforms {
    pub intrinsics: [f32; 4],
    pub viewport: [f32; 4],
    pub cam_to_world: [[f32; 4]; 3],
    pub skin_tone: [f32; 4],
    pub env: [f32; 4],
    pub env_index: [u32; 4],
    /// Per garment slot (top, bottom, shoes, hair).
    pub garments: [GarmentUniforms; GARMENT_SLOTS],
    /// Light tint (rgb), w unused.
    pub light: [f32; 4],
    /// The frame's environment's irradiance SH (rgb, w unused).
    pub irradiance_sh: [[f32; 4]; 9],
}
const _: () = assert!(size_of::<FrameUniforms>() == 416);

/// One garment slot of the uniform block: WGSL `struct Garment` (two `vec4`s, 32 bytes).
#[repr(C)]
#[derive(Clone, Copy, Default, Pod, Zeroable)]
pub(super) struct GarmentUniforms {
    /// The slot's region parameters (clothing.rs).
    pub region: [f32; 4],
    /// 1 when worn, 1 / pattern period in metres, roughness, unused.
    pub fabric: [f32; 4],
}
const _: () = assert!(size_of::<GarmentUniforms>() == 32);

/// Static attributes of one triangle corner (vertex buffer 0): WGSL `struct Corner`, locations 0
/// (`u32`) and 1 (`vec2<f32>`), 12 bytes.
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
pub(super) struct Corner {
    pub part: u32,
    pub uv: [f32; 2],
}
const _: () = assert!(size_of::<Corner>() == 12);

impl Corner {
    pub const ATTRIBUTES: [wgpu::VertexAttribute; 2] =
        wgpu::vertex_attr_array![0 => Uint32, 1 => Float32x2];
}

/// Per-frame attributes of one distinct corner (vertex buffer 1), camera frame: WGSL
/// `struct Corner`, locations 2 and 3 (two `vec3<f32>`, 24 bytes).
///
/// The posed vertices are gathered per distinct corner on the CPU rather than pulled from a
/// storage buffer in the vertex shader: llvmpipe runs vertex shaders on one thread and
/// storage-buffer loads there made a 27k-triangle draw about 10x slower than plain vertex
/// attributes.
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
pub(super) struct PosedCorner {
    pub position: [f32; 3],
    pub normal: [f32; 3],
}
const _: () = assert!(size_of::<PosedCorner>() == 24);

impl PosedCorner {
    pub const ATTRIBUTES: [wgpu::VertexAttribute; 2] =
        wgpu::vertex_attr_array![2 => Float32x3, 3 => Float32x3];
}

/// Static shading attributes of one triangle corner (vertex buffer 2, body pipeline only): its
/// garment coordinates and its vertex's ambient occlusion. WGSL `struct ShadingAttributes`,
/// locations 4 (`vec2<f32>`), 5 and 6 (`vec3<f32>`) and 7 (`f32`), 36 bytes.
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
pub(super) struct ShadingCornerGpu {
    pub pattern: [f32; 2],
    pub region: [f32; 3],
    pub from_neck: [f32; 3],
    pub occlusion: f32,
}
const _: () = assert!(size_of::<ShadingCornerGpu>() == 36);

impl ShadingCornerGpu {
    pub const ATTRIBUTES: [wgpu::VertexAttribute; 4] =
        wgpu::vertex_attr_array![4 => Float32x2, 5 => Float32x3, 6 => Float32x3, 7 => Float32];
}

/// The vertex buffer layout of an array of `T` with `attributes`.
pub(super) fn vertex_layout<T>(
    attributes: &[wgpu::VertexAttribute],
) -> wgpu::VertexBufferLayout<'_> {
    wgpu::VertexBufferLayout {
        array_stride: size_of::<T>() as u64,
        step_mode: wgpu::VertexStepMode::Vertex,
        attributes,
    }
}

/// One garment vertex, posed (vertex buffer 0 of the garment pipelines): WGSL
/// `struct GarmentVertex`, locations 0 (slot, `u32`), 2 and 3 (position and normal, `vec3<f32>`),
/// 4 (pattern, `vec2<f32>`) and 7 (occlusion, `f32`), 40 bytes.
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
pub(super) struct GarmentVertexGpu {
    pub slot: u32,
    pub position: [f32; 3],
    pub normal: [f32; 3],
    pub pattern: [f32; 2],
    pub occlusion: f32,
}
const _: () = assert!(size_of::<GarmentVertexGpu>() == 40);

impl GarmentVertexGpu {
    pub const ATTRIBUTES: [wgpu::VertexAttribute; 5] = wgpu::vertex_attr_array![
        0 => Uint32, 2 => Float32x3, 3 => Float32x3, 4 => Float32x2, 7 => Float32
    ];
}
