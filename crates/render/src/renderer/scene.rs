//! What is uploaded once and bound for the renderer's life: every environment map (one texture
//! array with mips), the baked skin albedo, and the samplers; and each map's irradiance SH, which
//! each frame's uniforms carry.

use rayon::prelude::*;
use wgpu::util::DeviceExt;

use super::validate::validate_masks;
use crate::device::Gpu;
use crate::environment::{ENVIRONMENT_SIZE, EnvironmentMap};
use crate::{EnvironmentLibrary, Result, SkinAlbedo};

/// The scene's textures, buffers and samplers, for the [`super::bindings::SCENE`] group.
pub(super) struct SceneResources {
    pub env_maps: wgpu::TextureView,
    pub env_sampler: wgpu::Sampler,
    /// Per environment, its 9 irradiance SH coefficients (rgb, w unused), copied into the
    /// uniforms of each frame that uses it.
    pub irradiance_sh: Vec<[[f32; 4]; 9]>,
    /// Index of the environment maps' 1x1 mip level.
    pub coarsest_mip: f32,
    pub albedo_map: wgpu::TextureView,
    pub albedo_sampler: wgpu::Sampler,
    pub pattern_sampler: wgpu::Sampler,
}

impl SceneResources {
    /// Uploads `environments` and the albedo baked by [`bake_albedo`] (width, height, RGBA8).
    pub fn upload(gpu: &Gpu, environments: &EnvironmentLibrary, albedo: (u32, u32, &[u8])) -> Self {
        let device = &gpu.device;
        let (env_maps, irradiance_sh, mip_count) = upload_environments(gpu, environments);
        let env_sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("environment sampler"),
            // Longitude wraps; latitude must not (the top row is the zenith, not the nadir).
            address_mode_u: wgpu::AddressMode::Repeat,
            address_mode_v: wgpu::AddressMode::ClampToEdge,
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            mipmap_filter: wgpu::MipmapFilterMode::Linear,
            ..Default::default()
        });
        let albedo_sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("albedo sampler"),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            ..Default::default()
        });
        let pattern_sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("pattern sampler"),
            // A tile is one period of its pattern: it repeats both ways.
            address_mode_u: wgpu::AddressMode::Repeat,
            address_mode_v: wgpu::AddressMode::Repeat,
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            mipmap_filter: wgpu::MipmapFilterMode::Linear,
            ..Default::default()
        });
        SceneResources {
            env_maps,
            env_sampler,
            irradiance_sh,
            coarsest_mip: (mip_count - 1) as f32,
            albedo_map: upload_albedo(gpu, albedo),
            albedo_sampler,
            pattern_sampler,
        }
    }
}

/// One environment as the GPU takes it: its mip chain at the renderer's size in half floats
/// (RGBA, alpha 1), and its irradiance SH.
struct PreparedEnvironment {
    /// Per level, its width, height and texels.
    levels: Vec<(usize, usize, Vec<u16>)>,
    irradiance_sh: [[f32; 4]; 9],
}

impl PreparedEnvironment {
    fn of(map: &EnvironmentMap) -> Self {
        let (width, height) = ENVIRONMENT_SIZE;
        let map = map.resampled(width, height);
        let half_floats = |level: &EnvironmentMap| {
            let texels = level
                .texels
                .iter()
                .flat_map(|t| [t[0], t[1], t[2], 1.0])
                .map(|c| half::f16::from_f32(c).to_bits())
                .collect();
            (level.width, level.height, texels)
        };
        let mut levels = vec![half_floats(&map)];
        levels.extend(map.coarser_levels().iter().map(half_floats));
        PreparedEnvironment {
            levels,
            irradiance_sh: map.irradiance_sh().map(|c| [c[0], c[1], c[2], 0.0]),
        }
    }
}

/// Uploads every environment (resampled to one size, full mip chain) as one texture array.
/// Returns the view, each environment's irradiance SH and the mip count. The environments are
/// prepared side by side: one at a time, this was a quarter of a generator's start-up.
fn upload_environments(
    gpu: &Gpu,
    environments: &EnvironmentLibrary,
) -> (wgpu::TextureView, Vec<[[f32; 4]; 9]>, u32) {
    let (width, height) = ENVIRONMENT_SIZE;
    let maps: Vec<&EnvironmentMap> = environments.iter().map(|e| &e.map).collect();
    let layers: Vec<PreparedEnvironment> = maps
        .par_iter()
        .map(|map| PreparedEnvironment::of(map))
        .collect();
    let mip_count = layers[0].levels.len() as u32;
    let texture = gpu.device.create_texture(&wgpu::TextureDescriptor {
        label: Some("environments"),
        size: wgpu::Extent3d {
            width: width as u32,
            height: height as u32,
            depth_or_array_layers: layers.len() as u32,
        },
        mip_level_count: mip_count,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        // Half floats are filterable everywhere (32-bit floats need an optional feature).
        format: wgpu::TextureFormat::Rgba16Float,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    for (layer, prepared) in layers.iter().enumerate() {
        for (level, (level_width, level_height, texels)) in prepared.levels.iter().enumerate() {
            gpu.queue.write_texture(
                wgpu::TexelCopyTextureInfo {
                    texture: &texture,
                    mip_level: level as u32,
                    origin: wgpu::Origin3d {
                        x: 0,
                        y: 0,
                        z: layer as u32,
                    },
                    aspect: wgpu::TextureAspect::All,
                },
                bytemuck::cast_slice(texels),
                wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(*level_width as u32 * 8),
                    rows_per_image: Some(*level_height as u32),
                },
                wgpu::Extent3d {
                    width: *level_width as u32,
                    height: *level_height as u32,
                    depth_or_array_layers: 1,
                },
            );
        }
    }
    let sh = layers.iter().map(|l| l.irradiance_sh).collect();
    let view = texture.create_view(&wgpu::TextureViewDescriptor {
        dimension: Some(wgpu::TextureViewDimension::D2Array),
        ..Default::default()
    });
    (view, sh, mip_count)
}

fn upload_albedo(gpu: &Gpu, (width, height, rgba): (u32, u32, &[u8])) -> wgpu::TextureView {
    let texture = gpu.device.create_texture_with_data(
        &gpu.queue,
        &wgpu::TextureDescriptor {
            label: Some("skin albedo"),
            size: wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            // Linear factors (the skin tone is linear too), not sRGB-encoded colours.
            format: wgpu::TextureFormat::Rgba8Unorm,
            usage: wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        },
        wgpu::util::TextureDataOrder::LayerMajor,
        rgba,
    );
    texture.create_view(&Default::default())
}

/// Bakes the masks into one RGBA8 factor image at the largest mask's size (1x1 white without
/// masks): each texel is the product over masks of lerp(1, tint, coverage), masks sampled at the
/// nearest texel of their own resolution.
pub(super) fn bake_albedo(skin: &SkinAlbedo) -> Result<(u32, u32, Vec<u8>)> {
    validate_masks(skin)?;
    let width = skin.masks.iter().map(|m| m.width).max().unwrap_or(1);
    let height = skin.masks.iter().map(|m| m.height).max().unwrap_or(1);
    let mut rgba = Vec::with_capacity(width as usize * height as usize * 4);
    for row in 0..height {
        for col in 0..width {
            let mut factor = [1.0f32; 3];
            for mask in &skin.masks {
                let mc = (col as u64 * mask.width as u64 / width as u64) as usize;
                let mr = (row as u64 * mask.height as u64 / height as u64) as usize;
                let coverage = mask.coverage[mr * mask.width as usize + mc] as f32 / 255.0;
                for k in 0..3 {
                    factor[k] *= 1.0 + (mask.tint[k] - 1.0) * coverage;
                }
            }
            rgba.extend(factor.map(|f| (f * 255.0).round() as u8));
            rgba.push(255);
        }
    }
    Ok((width, height, rgba))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::AlbedoMask;

    #[test]
    fn albedo_without_masks_is_one_white_texel() {
        assert_eq!(
            bake_albedo(&SkinAlbedo::default()).unwrap(),
            (1, 1, vec![255, 255, 255, 255])
        );
    }

    #[test]
    fn albedo_masks_multiply_their_tints_by_coverage() {
        let lips = AlbedoMask {
            name: "lips".into(),
            width: 2,
            height: 1,
            coverage: vec![255, 0],
            tint: [0.5, 0.2, 0.2],
        };
        // Half coverage everywhere at a coarser resolution: factor lerp(1, 0.6, 0.5) = 0.8.
        let face = AlbedoMask {
            name: "face".into(),
            width: 1,
            height: 1,
            coverage: vec![128],
            tint: [0.6, 0.6, 0.6],
        };
        let (w, h, rgba) = bake_albedo(&SkinAlbedo {
            masks: vec![lips, face],
        })
        .unwrap();
        assert_eq!((w, h), (2, 1));
        let half = 1.0 - 0.4 * 128.0 / 255.0;
        let expect = |f: f32| (f * 255.0).round() as u8;
        assert_eq!(
            &rgba[0..4],
            &[
                expect(0.5 * half),
                expect(0.2 * half),
                expect(0.2 * half),
                255
            ]
        );
        assert_eq!(
            &rgba[4..8],
            &[expect(half), expect(half), expect(half), 255]
        );
    }

    #[test]
    fn bad_masks_name_the_mask_and_field() {
        let mask = AlbedoMask {
            name: "nails".into(),
            width: 2,
            height: 2,
            coverage: vec![0; 3],
            tint: [1.0; 3],
        };
        let err = bake_albedo(&SkinAlbedo { masks: vec![mask] })
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("nails") && err.contains("coverage") && err.contains("4 bytes"),
            "{err}"
        );
    }
}
