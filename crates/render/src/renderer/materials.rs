//! The textures each frame repaints: the garment slots' pattern tiles and the backplate
//! photograph. Their bindings never change (group [`super::bindings::SCENE`]); their texels are
//! rewritten before each frame that uses them.

use super::gpu_types::GarmentUniforms;
use crate::Backplate;
use crate::clothing::{BakedClothing, GARMENT_SLOTS, TILE_MIP_LEVELS, TILE_SIZE};

pub(super) struct FrameTextures {
    /// One layer per garment slot, rewritten for each dressed frame.
    pattern_tiles: wgpu::Texture,
    /// The frame-sized backplate texture, or 1x1 when the library has no backgrounds.
    backplate: wgpu::Texture,
}

impl FrameTextures {
    /// Textures for frames of `size`; `backplates` tells whether frames may show a photograph.
    pub fn new(device: &wgpu::Device, size: (u32, u32), backplates: bool) -> Self {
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
        let (plate_width, plate_height) = if backplates { size } else { (1, 1) };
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
        FrameTextures {
            pattern_tiles,
            backplate,
        }
    }

    pub fn pattern_tiles_view(&self) -> wgpu::TextureView {
        self.pattern_tiles
            .create_view(&wgpu::TextureViewDescriptor {
                dimension: Some(wgpu::TextureViewDimension::D2Array),
                ..Default::default()
            })
    }

    pub fn backplate_view(&self) -> wgpu::TextureView {
        self.backplate.create_view(&Default::default())
    }

    /// The backplate size when it can show photographs of frames of `size`, else `None`.
    pub fn backplate_size(&self, size: (u32, u32)) -> Option<(u32, u32)> {
        let plate = self.backplate.size();
        ((plate.width, plate.height) == size).then_some(size)
    }

    /// Queues the upload of the frame's pattern tiles (the worn slots') and its backplate ahead
    /// of the next submission.
    pub fn write(
        &self,
        queue: &wgpu::Queue,
        clothing: Option<&BakedClothing>,
        backplate: Option<&Backplate>,
    ) {
        let worn = clothing.map_or(&[][..], |c| &c.tiles()[..]);
        for (layer, tiles) in worn.iter().enumerate() {
            for (level, texels) in tiles.iter().flatten().enumerate() {
                let side = (TILE_SIZE >> level) as u32;
                queue.write_texture(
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
        if let Some(plate) = backplate {
            queue.write_texture(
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
    }
}

/// Each garment slot's uniforms: region parameters, then (1 when worn, 1 / period, roughness, 0).
pub(super) fn garment_uniforms(
    clothing: Option<&BakedClothing>,
) -> [GarmentUniforms; GARMENT_SLOTS] {
    let slots = clothing.map(|c| c.clothing().slots()).unwrap_or_default();
    slots.map(|slot| {
        slot.map_or(GarmentUniforms::default(), |(region, fabric)| {
            GarmentUniforms {
                region,
                fabric: [1.0, 1.0 / fabric.period_m, fabric.roughness, 0.0],
            }
        })
    })
}
