//! The frame's render targets: the four readable images and the depth buffers.

use super::readback::{Readable, Readables};

pub(super) const PART_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R8Uint;
pub(super) const UV_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rg32Float;
pub(super) const Z_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R32Float;
pub(super) const RGB_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;
/// The person mask: 1 where the body or a garment covers the pixel centre.
pub(super) const MASK_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R8Unorm;
pub(super) const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
/// The surface pass's normal and material targets (deferred shading, without MSAA). Half floats:
/// with the labels they fit the 32 bytes per pixel that every WebGPU device allows for a pass's
/// colour targets, and their 11-bit precision is finer than the 8-bit image they shade (a
/// pattern coordinate within its period to 1/32 of a tile texel).
pub(super) const SURFACE_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;

/// The targets every frame renders into (the label pass's own are in
/// [`super::pipelines::PassLayout`]).
pub(super) struct Targets {
    /// RGB (resolved), part, UV, z, the person mask: the targets copied to staging buffers.
    pub readables: Readables,
    /// The depth buffer of the RGB pass, with its sample count (without MSAA, also of the
    /// surface pass before it).
    pub rgb_depth: wgpu::TextureView,
}

impl Targets {
    pub fn new(device: &wgpu::Device, size: (u32, u32), samples: u32) -> Self {
        Targets {
            readables: [
                Readable::new(
                    device,
                    "rgb",
                    RGB_FORMAT,
                    size,
                    wgpu::TextureUsages::empty(),
                ),
                Readable::new(
                    device,
                    "part",
                    PART_FORMAT,
                    size,
                    wgpu::TextureUsages::empty(),
                ),
                // The shading pass reads the surface pass's UV to sample the skin, and its z to
                // place each pixel's point.
                Readable::new(
                    device,
                    "uv",
                    UV_FORMAT,
                    size,
                    wgpu::TextureUsages::TEXTURE_BINDING,
                ),
                Readable::new(
                    device,
                    "z",
                    Z_FORMAT,
                    size,
                    wgpu::TextureUsages::TEXTURE_BINDING,
                ),
                Readable::new(
                    device,
                    "mask",
                    MASK_FORMAT,
                    size,
                    wgpu::TextureUsages::empty(),
                ),
            ],
            rgb_depth: attachment(device, size, "rgb depth", DEPTH_FORMAT, samples),
        }
    }
}

/// A render attachment that is never read back.
pub(super) fn attachment(
    device: &wgpu::Device,
    size: (u32, u32),
    label: &str,
    format: wgpu::TextureFormat,
    samples: u32,
) -> wgpu::TextureView {
    texture(
        device,
        size,
        label,
        format,
        samples,
        wgpu::TextureUsages::RENDER_ATTACHMENT,
    )
}

/// A render attachment that a later pass of the frame reads (the surface targets).
pub(super) fn sampled_attachment(
    device: &wgpu::Device,
    size: (u32, u32),
    label: &str,
    format: wgpu::TextureFormat,
) -> wgpu::TextureView {
    let usage = wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING;
    texture(device, size, label, format, 1, usage)
}

fn texture(
    device: &wgpu::Device,
    (width, height): (u32, u32),
    label: &str,
    format: wgpu::TextureFormat,
    samples: u32,
    usage: wgpu::TextureUsages,
) -> wgpu::TextureView {
    device
        .create_texture(&wgpu::TextureDescriptor {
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
        .create_view(&Default::default())
}
