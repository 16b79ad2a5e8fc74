//! The frame's render targets: the four readable images and the depth buffers.

use super::readback::{Readable, Readables};

pub(super) const PART_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R8Uint;
pub(super) const UV_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rg32Float;
pub(super) const Z_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R32Float;
pub(super) const RGB_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;
pub(super) const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// The targets every frame renders into (the label pass's own are in
/// [`super::pipelines::PassLayout`]).
pub(super) struct Targets {
    /// RGB (resolved), part, UV, z: the targets copied to staging buffers.
    pub readables: Readables,
    /// The depth buffer of the RGB pass, with its sample count.
    pub rgb_depth: wgpu::TextureView,
}

impl Targets {
    pub fn new(device: &wgpu::Device, size: (u32, u32), samples: u32) -> Self {
        Targets {
            readables: [
                Readable::new(device, "rgb", RGB_FORMAT, size),
                Readable::new(device, "part", PART_FORMAT, size),
                Readable::new(device, "uv", UV_FORMAT, size),
                Readable::new(device, "z", Z_FORMAT, size),
            ],
            rgb_depth: attachment(device, size, "rgb depth", DEPTH_FORMAT, samples),
        }
    }
}

/// A render attachment that is never read back.
pub(super) fn attachment(
    device: &wgpu::Device,
    (width, height): (u32, u32),
    label: &str,
    format: wgpu::TextureFormat,
    samples: u32,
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
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            view_formats: &[],
        })
        .create_view(&Default::default())
}
