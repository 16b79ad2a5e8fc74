//! How close an antialiased RGB image comes to the image a camera integrating light over each
//! pixel would take: PSNR against a reference rendered without antialiasing at
//! [`REFERENCE_FACTOR`] times the width and height (16 samples per pixel) and box-downsampled,
//! over the whole image and over a band around the silhouette, where antialiasing matters.
//!
//! The 16 samples are averaged in linear light, then encoded to sRGB: light adds linearly over a
//! sensor's pixel, and MSAA's resolve of an sRGB target averages in linear light too, so the
//! reference is what a perfect antialiaser would output.

use crate::srgb::{linear_to_srgb, srgb_to_linear};
use crate::{FrameInput, RenderedImages};

/// Reference pixels per image pixel along each axis.
pub const REFERENCE_FACTOR: u32 = 4;

/// Pixels whose Chebyshev distance to the other side of a body/background boundary in the part
/// image is at most this are in the silhouette band.
pub const BAND_RADIUS_PX: usize = 2;

/// Why an image cannot be compared with its reference.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum QualityError {
    #[error(
        "reference image: expected {expected_width}x{expected_height} ({REFERENCE_FACTOR}x the image's), found {width}x{height}"
    )]
    ReferenceSize {
        expected_width: u32,
        expected_height: u32,
        width: u32,
        height: u32,
    },
    #[error(
        "frame input: backplate: expected none (the photograph is frame-sized, so a supersampled frame cannot show it), found one"
    )]
    Backplate,
}

/// The frame as a camera with [`REFERENCE_FACTOR`] times the pixels each way sees it. With pixel
/// centres at (i + 0.5, j + 0.5), image point (u, v) is reference point (4u, 4v), so fx, fy, cx
/// and cy all scale by 4 and image pixel (i, j) covers reference pixels 4i..4i+3, 4j..4j+3.
pub fn supersampled<'a>(frame: &FrameInput<'a>) -> Result<FrameInput<'a>, QualityError> {
    if frame.backplate.is_some() {
        return Err(QualityError::Backplate);
    }
    let k = REFERENCE_FACTOR as f32;
    Ok(FrameInput {
        fx: k * frame.fx,
        fy: k * frame.fy,
        cx: k * frame.cx,
        cy: k * frame.cy,
        ..*frame
    })
}

/// A sum of squared 8-bit errors over some channel values; sums of several frames add up to one
/// pooled PSNR.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SquaredError {
    pub sum: f64,
    pub values: u64,
}

impl SquaredError {
    /// Peak signal-to-noise ratio in dB for a peak of 255; infinite when nothing differs, NaN
    /// over no values.
    pub fn psnr_db(&self) -> f64 {
        let mse = self.sum / self.values as f64;
        10.0 * (255.0 * 255.0 / mse).log10()
    }

    fn add(&mut self, a: u8, b: u8) {
        let d = f64::from(a) - f64::from(b);
        self.sum += d * d;
        self.values += 1;
    }
}

impl std::ops::AddAssign for SquaredError {
    fn add_assign(&mut self, other: Self) {
        self.sum += other.sum;
        self.values += other.values;
    }
}

/// An image's errors against its reference, in the silhouette band and over the whole image.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EdgeError {
    pub band: SquaredError,
    pub image: SquaredError,
}

impl std::ops::AddAssign for EdgeError {
    fn add_assign(&mut self, other: Self) {
        self.band += other.band;
        self.image += other.image;
    }
}

/// The errors of `image`'s RGB against `reference` (rendered from [`supersampled`]), the band
/// taken from `image`'s part labels.
pub fn edge_error(
    image: &RenderedImages,
    reference: &RenderedImages,
) -> Result<EdgeError, QualityError> {
    let (expected_width, expected_height) = (
        REFERENCE_FACTOR * image.width,
        REFERENCE_FACTOR * image.height,
    );
    if (reference.width, reference.height) != (expected_width, expected_height) {
        return Err(QualityError::ReferenceSize {
            expected_width,
            expected_height,
            width: reference.width,
            height: reference.height,
        });
    }
    let downsampled = box_downsample_srgb(
        &reference.rgb,
        reference.width as usize,
        REFERENCE_FACTOR as usize,
    );
    let band = silhouette_band(&image.part, image.width as usize, BAND_RADIUS_PX);
    let mut error = EdgeError::default();
    for (p, &in_band) in band.iter().enumerate() {
        for c in 3 * p..3 * p + 3 {
            error.image.add(image.rgb[c], downsampled[c]);
            if in_band {
                error.band.add(image.rgb[c], downsampled[c]);
            }
        }
    }
    Ok(error)
}

/// The RGB8 sRGB image of `width` pixels per row reduced by `factor` each way: each output pixel
/// the mean of its factor x factor block in linear light, encoded to sRGB and rounded.
fn box_downsample_srgb(rgb: &[u8], width: usize, factor: usize) -> Vec<u8> {
    let to_linear: Vec<f64> = (0..=255u8).map(srgb_to_linear).collect();
    let height = rgb.len() / (3 * width);
    let (out_width, out_height) = (width / factor, height / factor);
    let block = (factor * factor) as f64;
    let mut out = Vec::with_capacity(3 * out_width * out_height);
    for y in 0..out_height {
        for x in 0..out_width {
            for c in 0..3 {
                let sum: f64 = (0..factor * factor)
                    .map(|s| {
                        let (sx, sy) = (factor * x + s % factor, factor * y + s / factor);
                        to_linear[rgb[3 * (sy * width + sx) + c] as usize]
                    })
                    .sum();
                out.push(linear_to_srgb(sum / block));
            }
        }
    }
    out
}

/// Whether each pixel of the part image (`width` per row) has both body (part > 0) and
/// background within `radius` pixels each way: the pixels a silhouette's antialiasing changes.
fn silhouette_band(part: &[u8], width: usize, radius: usize) -> Vec<bool> {
    let height = part.len() / width;
    let window =
        |centre: usize, len: usize| centre.saturating_sub(radius)..(centre + radius + 1).min(len);
    (0..part.len())
        .map(|p| {
            let (x, y) = (p % width, p / width);
            let mut seen = [false; 2];
            for wy in window(y, height) {
                for wx in window(x, width) {
                    seen[usize::from(part[wy * width + wx] > 0)] = true;
                }
            }
            seen == [true, true]
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn downsampling_averages_blocks_in_linear_light() {
        // A 4x4 block half black, half white is linear 0.5, which sRGB encodes as
        // 255 (1.055 0.5^(1/2.4) - 0.055) = 187.5 -> 188, not the 128 of averaging bytes.
        let mut rgb = vec![0u8; 3 * 8 * 4];
        for y in 0..4 {
            for x in 0..2 {
                rgb[3 * (y * 8 + x)..3 * (y * 8 + x) + 3].copy_from_slice(&[255; 3]);
            }
        }
        // The second block is uniform 100: its mean is itself.
        for y in 0..4 {
            for x in 4..8 {
                rgb[3 * (y * 8 + x)..3 * (y * 8 + x) + 3].copy_from_slice(&[100; 3]);
            }
        }
        assert_eq!(
            box_downsample_srgb(&rgb, 8, 4),
            vec![188, 188, 188, 100, 100, 100]
        );
    }

    #[test]
    fn psnr_matches_its_closed_form() {
        // Every value off by 5: MSE 25, PSNR = 10 log10(255^2 / 25) = 20 log10(51) dB.
        let mut e = SquaredError::default();
        for _ in 0..12 {
            e.add(10, 15);
        }
        assert!((e.psnr_db() - 20.0 * 51f64.log10()).abs() < 1e-12);
        // Half the values exact, half off by 10: MSE 50.
        let mut pooled = SquaredError::default();
        pooled.add(0, 0);
        let mut other = SquaredError::default();
        other.add(0, 10);
        pooled += other;
        assert!((pooled.psnr_db() - 10.0 * (255.0f64 * 255.0 / 50.0).log10()).abs() < 1e-12);
        assert_eq!(
            SquaredError {
                sum: 0.0,
                values: 3
            }
            .psnr_db(),
            f64::INFINITY
        );
    }

    #[test]
    fn the_band_is_the_pixels_within_its_radius_of_both_sides() {
        // 10 pixels wide, body from column 5 on: columns 3..=6 see both sides within 2 pixels.
        let part: Vec<u8> = (0..30).map(|p| u8::from(p % 10 >= 5) * 7).collect();
        let band = silhouette_band(&part, 10, 2);
        for (p, &b) in band.iter().enumerate() {
            assert_eq!(b, (3..=6).contains(&(p % 10)), "pixel {p}");
        }
    }

    #[test]
    fn supersampling_scales_the_intrinsics_so_each_pixel_covers_its_block() {
        let frame = FrameInput {
            vertices_cam: &[],
            normals_cam: None,
            fx: 100.0,
            fy: 90.0,
            cx: 64.0,
            cy: 48.5,
            camera_to_world: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            environment: 0,
            environment_rotation_deg: 0.0,
            exposure: 1.0,
            skin_tone: [0.5; 3],
            roughness: 0.5,
            clothing: None,
            garments: None,
            backplate: None,
            light_tint: [1.0; 3],
        };
        let big = supersampled(&frame).unwrap();
        assert_eq!(
            [big.fx, big.fy, big.cx, big.cy],
            [400.0, 360.0, 256.0, 194.0]
        );
        // A point projecting to the centre of image pixel (3, 7), (3.5, 7.5), lands at (14, 30):
        // the corner shared by reference pixels 12..=15 and 28..=31, the middle of its block.
        let (x, y) = ((3.5 - frame.cx) / frame.fx, (7.5 - frame.cy) / frame.fy);
        assert!((big.fx * x + big.cx - 14.0).abs() < 1e-4);
        assert!((big.fy * y + big.cy - 30.0).abs() < 1e-4);
    }
}
