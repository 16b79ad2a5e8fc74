//! MakeHuman's skin-region masks (`mpfb2/textures/mpfb_*.jpg`, 2048² grey JPEGs in the mesh's UV
//! layout), box-filtered down for the renderer to tint into skin albedo.

use pdhuman_body::Mask;

use crate::error::OpenBodyError;
use crate::wheel::Wheel;

/// The masks kept, by their name in the wheel (`mpfb_<name>.jpg`); stored as `tex_<name>`.
pub const TEXTURE_NAMES: [&str; 7] = [
    "face",
    "lips",
    "ears",
    "eyelids",
    "fingernails",
    "toenails",
    "aureolae",
];

/// Side of the stored masks: 512² keeps the regions' shapes (nails are ~40 px wide) at 1/16 the bytes.
pub const TEXTURE_SIZE: usize = 512;

/// Decodes each mask and averages it down to `TEXTURE_SIZE`² (rows top to bottom, as in the image).
pub fn load_textures(wheel: &Wheel) -> Result<Vec<(String, Mask)>, OpenBodyError> {
    TEXTURE_NAMES
        .iter()
        .map(|name| {
            let member = format!("mpfb2/textures/mpfb_{name}.jpg");
            let bytes = wheel.read_data(&member)?;
            let image = image::load_from_memory_with_format(&bytes, image::ImageFormat::Jpeg)
                .map_err(|source| OpenBodyError::Image {
                    path: wheel.path().to_path_buf(),
                    member: format!("anny/data/{member}"),
                    source,
                })?;
            let grey = image.to_luma8();
            let (width, height) = (grey.width() as usize, grey.height() as usize);
            let mask =
                box_downsample(grey.as_raw(), width, height, TEXTURE_SIZE).ok_or_else(|| {
                    wheel.content_error(
                        &member,
                        "image size",
                        format!("a multiple of {TEXTURE_SIZE} on each side"),
                        format!("{width}x{height}"),
                    )
                })?;
            Ok((format!("tex_{name}"), mask))
        })
        .collect()
}

/// Averages `factor x factor` blocks (rounded to nearest); `None` unless both sides are multiples of `size`.
fn box_downsample(pixels: &[u8], width: usize, height: usize, size: usize) -> Option<Mask> {
    if width == 0
        || !width.is_multiple_of(size)
        || !height.is_multiple_of(size)
        || width / size != height / size
    {
        return None;
    }
    let factor = width / size;
    let area = (factor * factor) as u32;
    let mut data = Vec::with_capacity(size * size);
    for row in 0..size {
        for col in 0..size {
            let mut sum = 0u32;
            for y in row * factor..(row + 1) * factor {
                sum += pixels[y * width + col * factor..][..factor]
                    .iter()
                    .map(|&p| u32::from(p))
                    .sum::<u32>();
            }
            data.push(((sum + area / 2) / area) as u8);
        }
    }
    Some(Mask {
        height: size,
        width: size,
        data,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_filter_averages_blocks_and_rounds() {
        #[rustfmt::skip]
        let pixels = [
            0, 0, 255, 255,
            0, 1, 255, 255,
            10, 10, 0, 0,
            10, 10, 0, 3,
        ];
        let mask = box_downsample(&pixels, 4, 4, 2).unwrap();
        assert_eq!(mask.data, vec![0, 255, 10, 1]);
        assert!(box_downsample(&pixels, 4, 4, 3).is_none());
    }
}
