//! Headless wgpu renderer for PDHuman.
//!
//! One [`Renderer`] owns a Vulkan device (Mesa lavapipe on CPU-only machines, any Vulkan GPU
//! otherwise), the body's static topology, the skin albedo and every environment map, uploaded once.
//! Each frame uploads only the posed vertices (camera frame) and one small uniform block, then
//! records its render passes into one command encoder and submits once. With 4x MSAA (the
//! default) there are two passes:
//!
//! 1. **Label pass**, single-sample, at pixel centres: part index (flat per triangle), U and V
//!    (perspective-correct barycentric interpolation of the per-corner texture coordinates) and
//!    the linear camera-space z of the visible surface (perspective-correct interpolation of z is
//!    exact on a planar triangle). Depth test is reversed-Z on Depth32Float with a near plane of
//!    [`NEAR_PLANE_M`] and an infinite far plane. Background: part 0, UV 0, z 0.
//! 2. **RGB pass**, 4x MSAA resolved to 8-bit sRGB:
//!    the environment as background seen through the same pinhole (a view ray per pixel from
//!    K⁻¹ and the camera-to-world rotation, so the background distorts with the lens exactly
//!    like the body), then the body lit by the environment: diffuse from its 9-coefficient
//!    spherical-harmonics irradiance, specular from a mip level chosen by roughness, on the skin
//!    albedo tinted by the frame's skin tone, or on the frame's painted clothing ([`clothing`])
//!    where a garment covers the body. A frame may show a background photograph
//!    ([`background`]) instead of the environment behind the body.
//!
//! # Why RGB and labels are separate passes
//!
//! All attachments of one render pass must have the same sample count, so a multisampled RGB
//! target cannot share a pass with single-sample label targets. Rendering the labels multisampled
//! and resolving them is not an option either: a resolve averages the samples, which would turn
//! a pixel on the boundary between part 3 and part 6 into part 4.5 and blend U, V and z across
//! silhouettes into values that no surface has (integer targets cannot be resolved at all).
//! Labels must be the surface seen through the pixel's centre (dataset contract, section 2), so
//! they come from their own single-sample pass; only RGB is antialiased.
//!
//! Without MSAA ([`Antialiasing::None`]) that reason is gone, and the body is drawn once: a
//! surface pass writes the labels (interpolated exactly as in the label pass) together with
//! what shading needs per pixel (normal, occlusion, the garment slot, where and at which mip
//! level to sample the garment's pattern), and a shading pass then samples the textures and
//! lights every pixel the body covers in one draw over the frame, and draws the background
//! behind it. Shading is deferred because the body's triangles are a few pixels each: lavapipe
//! shades whole 2x2 quads, so a lit, textured shader drawn with the triangles ran several times
//! per covered pixel. Inside the silhouette the result is MSAA's forward shading up to
//! half-float rounding (a test holds both to 2 levels of 255, solid and patterned).
//!
//! With FXAA ([`Antialiasing::Fxaa`], the default) the frame is drawn exactly as without MSAA,
//! and the read-back RGB image is filtered at its geometry edges (an FXAA 3.11-class filter,
//! `fxaa.rs`): edges found on perceptual luma, blended in linear light along them. The labels
//! are the same as without antialiasing; the filter only reads the part labels. A caller may take
//! the filter over ([`Renderer::hand_over_filtering`]) and run it on threads of its own, as the
//! generator does on its encode workers. [`quality`]
//! measures how close each mode comes to a 16x supersampled image.
//!
//! Readback copies every target into padded (256-byte rows) staging buffers in the same
//! submission. Two staging sets let a caller keep two frames in flight: [`Renderer::submit`]
//! queues a frame, [`Renderer::collect`] returns finished frames in submission order.

mod antialiasing;
pub mod background;
pub mod clothing;
mod device;
pub mod environment;
mod fxaa;
pub mod quality;
mod renderer;
pub mod srgb;

pub use antialiasing::{Antialiasing, ParseAntialiasingError};
pub use background::{Background, BackgroundError, BackgroundLibrary, Backplate, BackplateView};
pub use clothing::{
    BakedClothing, Bottom, Clothing, Fabric, GarmentCorner, Hair, Pattern, Shoes, Top,
};
pub use device::AdapterSummary;
pub use environment::{Environment, EnvironmentError, EnvironmentLibrary, EnvironmentMap};
pub use renderer::{FRAMES_IN_FLIGHT, ImageFilter, NEAR_PLANE_M, Renderer, vertex_normals};

/// The body's static mesh: what stays fixed while poses change.
#[derive(Clone, Debug, PartialEq)]
pub struct MeshTopology {
    pub vertex_count: usize,
    pub triangles: Vec<[u32; 3]>,
    /// Texture coordinates of each triangle's three corners, U and V in [0, 1], OBJ convention
    /// (V = 0 at the bottom of the texture image). Per corner so UV seams need no split vertices.
    pub corner_uvs: Vec<[[f32; 2]; 3]>,
    /// SMPL part index 1..=24 of each triangle (0 is reserved for the background).
    pub triangle_parts: Vec<u8>,
    /// Garment coordinates of each triangle's three corners, or empty for a body that cannot be
    /// dressed (frames must then have no clothing).
    pub corner_garments: Vec<[GarmentCorner; 3]>,
    /// Ambient occlusion of each vertex in [0, 1] (1: nothing of the body in the way), a soft
    /// self-shadow on the RGB image only; empty for none.
    pub vertex_occlusion: Vec<f32>,
}

/// A UV-space coverage mask that tints the skin, e.g. MakeHuman's lips, face or nails masks.
#[derive(Clone, Debug, PartialEq)]
pub struct AlbedoMask {
    pub name: String,
    pub width: u32,
    pub height: u32,
    /// Row-major coverage 0..=255, row 0 at the top of the image (V = 1).
    pub coverage: Vec<u8>,
    /// Linear RGB factor in [0, 1] applied to the skin tone where coverage is 255.
    pub tint: [f32; 3],
}

/// The skin's albedo: the per-frame skin tone times the product of the masks' tints (a plain tone
/// without masks).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SkinAlbedo {
    pub masks: Vec<AlbedoMask>,
}

/// Everything that changes per frame.
#[derive(Clone, Copy, Debug)]
pub struct FrameInput<'a> {
    /// Posed vertices in the OpenCV camera frame (x right, y down, z forward), metres.
    pub vertices_cam: &'a [[f32; 3]],
    /// Their smooth normals ([`vertex_normals`] of `vertices_cam`) when the caller has them
    /// already, computed off the render thread; `None` computes them here.
    pub normals_cam: Option<&'a [[f32; 3]]>,
    /// Intrinsics in pixels; pixel (i, j) has its centre at (i + 0.5, j + 0.5).
    pub fx: f32,
    pub fy: f32,
    pub cx: f32,
    pub cy: f32,
    /// Rotation from the camera frame to the world frame (Y up), i.e. Rᵀ for X_cam = R X_world + t.
    pub camera_to_world: [[f32; 3]; 3],
    /// Index into the renderer's [`EnvironmentLibrary`].
    pub environment: usize,
    /// Rotation of the environment about world +Y, degrees.
    pub environment_rotation_deg: f32,
    /// Linear factor on all radiance before tone mapping.
    pub exposure: f32,
    /// Linear RGB skin albedo in [0, 1].
    pub skin_tone: [f32; 3],
    /// Skin roughness in [0, 1]: 0 mirror-like, 1 fully diffuse-looking reflections.
    pub roughness: f32,
    /// The outfit painted on the body, its tiles baked; `None` shows the skin everywhere.
    pub clothing: Option<&'a BakedClothing>,
    /// Garments, hair and shoes with geometry, drawn over the body in the RGB image and the
    /// person mask only; each vertex wears the fabric of a garment slot `clothing` fills.
    pub garments: Option<GarmentGeometry<'a>>,
    /// A photograph of the frame's size shown behind the body instead of the environment.
    pub backplate: Option<&'a Backplate>,
    /// Linear RGB factor on the environment's light falling on the body (white: none).
    pub light_tint: [f32; 3],
}

/// A frame's garment meshes, posed in the camera frame like the body. The labels never see
/// them: they are drawn after the body, into the RGB image and the person mask only.
#[derive(Clone, Copy, Debug)]
pub struct GarmentGeometry<'a> {
    pub positions: &'a [[f32; 3]],
    pub normals: &'a [[f32; 3]],
    /// Pattern coordinates, metres, as [`GarmentCorner::pattern`] has them.
    pub pattern: &'a [[f32; 2]],
    /// The garment slot (0 top, 1 bottom, 2 shoes, 3 hair) whose fabric each vertex wears.
    pub slots: &'a [u8],
    /// Ambient occlusion per vertex in [0, 1].
    pub occlusion: &'a [f32],
    pub triangles: &'a [[u32; 3]],
}

/// One frame's outputs, row-major, row 0 at the top.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderedImages {
    pub width: u32,
    pub height: u32,
    /// 8-bit sRGB RGB, antialiased as the renderer's [`Antialiasing`] says, `width * height * 3`
    /// bytes.
    pub rgb: Vec<u8>,
    /// Part index at each pixel centre: 0 background, 1..=24 body.
    pub part: Vec<u8>,
    /// Body texture coordinates (U, V) at each pixel centre; (0, 0) on background.
    pub uv: Vec<[f32; 2]>,
    /// Camera-space z in metres of the surface at each pixel centre; 0 on background.
    pub depth: Vec<f32>,
    /// The person at each pixel centre (body, garments, hair, shoes): 255 seen, 0 not; never
    /// antialiased. Every pixel with a body part is a person pixel.
    pub mask: Vec<u8>,
}

/// Everything that can go wrong while setting up or rendering.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    #[error(
        "no Vulkan adapter found: install mesa-vulkan-drivers (lavapipe) or your GPU's Vulkan driver ({reason})"
    )]
    NoVulkanAdapter { reason: String },
    #[error("cannot open a device on {adapter}: {message}")]
    Device { adapter: String, message: String },
    #[error("mesh topology: {field}: expected {expected}, found {found}")]
    InvalidMesh {
        field: &'static str,
        expected: String,
        found: String,
    },
    #[error("skin albedo mask {mask:?}: {field}: expected {expected}, found {found}")]
    InvalidMask {
        mask: String,
        field: &'static str,
        expected: String,
        found: String,
    },
    #[error("frame input: {field}: expected {expected}, found {found}")]
    InvalidFrame {
        field: &'static str,
        expected: String,
        found: String,
    },
    #[error("renderer size: expected width and height in 1..={max}, found {width}x{height}")]
    InvalidSize { width: u32, height: u32, max: u32 },
    #[error("environment library: expected 1..={max} environments, found {found}")]
    EnvironmentCount { found: usize, max: u32 },
    #[error("wgpu {stage}: {message}")]
    Gpu {
        stage: &'static str,
        message: String,
    },
    #[error("GPU did not finish frame {stage} within {seconds} s")]
    Timeout { stage: &'static str, seconds: u64 },
}

pub type Result<T, E = RenderError> = std::result::Result<T, E>;
