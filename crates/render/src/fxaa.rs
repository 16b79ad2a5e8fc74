//! The post-process antialiasing of [`crate::Antialiasing::Fxaa`]: an FXAA 3.11-class filter
//! (Lottes, "FXAA", NVIDIA white paper 2009, and the FXAA 3.11 quality algorithm, 2011), written
//! for this renderer and run on the read-back RGB image. The labels never pass through it: the
//! filter only reads the part labels and the person mask, to find the geometry edges it smooths.
//!
//! It runs on the CPU because it touches so few pixels: only those whose part label or person
//! mask differs from a 4-neighbour's (the silhouette, a garment's, hair's or shoe's outline
//! against the background, a limb in front of the body, a seam between parts), a few thousand per
//! frame. Everything else is already filtered where it is drawn (environment and
//! patterns by mip maps, the photograph is an image) and keeps its drawn bytes exactly. As a
//! render pass on lavapipe the same filter cost about 10 ms of CPU a frame even when every
//! fragment was discarded (docs/PERFORMANCE.md), against about 2 ms here, on the encode
//! workers (0.2 ms of it finding the edge pixels, the rest filtering them; 8 frames of the
//! default recipe, at 4722b46); on a GPU either is small next to PNG encoding.
//!
//! Colours are blended in linear light, as partial coverage blends them (and as the 16x
//! reference of [`crate::quality`] averages); edges are found on perceptual luma, the square root
//! of linear luma (gamma 2, within a few 1/255 of the sRGB curve), so dark and bright silhouettes
//! get the same thresholds.

use std::sync::OnceLock;

use crate::RenderedImages;
use crate::srgb::{linear_to_srgb_f32, srgb_to_linear};

/// A pixel is left alone when the contrast of its cross of neighbours is under the larger of
/// these: an absolute floor (dark noise) and a fraction of the brightest luma.
const EDGE_THRESHOLD_MIN: f32 = 0.0312;
const EDGE_THRESHOLD: f32 = 0.125;
/// Weight of the sub-pixel blend for features thinner than a pixel (FXAA's default 0.75).
const SUBPIXEL_QUALITY: f32 = 0.75;
/// Steps each way along an edge while searching for its two ends: 1 px near the pixel and longer
/// further away, so the ends of long, nearly horizontal silhouettes are found in few fetches.
const STEP_LENGTHS: [f32; 8] = [1.0, 1.0, 1.0, 1.5, 2.0, 2.0, 4.0, 8.0];

/// Filters `images.rgb` in place at its geometry edges, from the unfiltered image.
pub(crate) fn filter_geometry_edges(images: &mut RenderedImages) {
    let image = Linear::new(images);
    let width = image.width;
    let edges = geometry_edges(&surface_labels(images), width, image.height);
    let filtered: Vec<(usize, [u8; 3])> = edges
        .into_iter()
        .filter_map(|pixel| {
            let rgb = filter_pixel(&image, pixel % width, pixel / width)?;
            Some((pixel, rgb.map(linear_to_srgb_f32)))
        })
        .collect();
    for (pixel, rgb) in filtered {
        images.rgb[3 * pixel..3 * pixel + 3].copy_from_slice(&rgb);
    }
}

/// Each pixel's part label (0..=24) with the person mask as a sixth bit, so that an edge of either
/// is an edge of the result. Undressed, the mask is exactly the body (its parts), so the edges are
/// the part edges alone and the filtered bytes those of the parts alone.
fn surface_labels(images: &RenderedImages) -> Vec<u8> {
    images
        .part
        .iter()
        .zip(&images.mask)
        .map(|(&part, &mask)| part | (u8::from(mask != 0) << 5))
        .collect()
}

/// The row-major indices of the pixels with a 4-neighbour of another label: both pixels of
/// every step of a staircase edge. Found a row at a time by comparing whole rows with the rows
/// above and below and with themselves shifted by a pixel, loops the compiler vectorises, then
/// skipping 8 pixels at a time where none differs: 0.2 ms a 512x512 frame against 0.8 to 1.4 ms
/// for testing each pixel's four neighbours (docs/PERFORMANCE.md).
fn geometry_edges(part: &[u8], width: usize, height: usize) -> Vec<usize> {
    let mut edges = Vec::new();
    let mut differs = vec![0u8; width];
    for (y, row) in part.chunks_exact(width).enumerate() {
        differs.fill(0);
        if y > 0 {
            mark_differences(&mut differs, row, &part[(y - 1) * width..y * width]);
        }
        if y + 1 < height {
            mark_differences(&mut differs, row, &part[(y + 1) * width..(y + 2) * width]);
        }
        mark_differences(&mut differs[..width - 1], &row[..width - 1], &row[1..]);
        mark_differences(&mut differs[1..], &row[1..], &row[..width - 1]);
        for (chunk_index, chunk) in differs.chunks(8).enumerate() {
            if chunk.iter().all(|&d| d == 0) {
                continue;
            }
            let start = y * width + 8 * chunk_index;
            edges.extend(
                chunk
                    .iter()
                    .enumerate()
                    .filter(|&(_, &d)| d != 0)
                    .map(|(x, _)| start + x),
            );
        }
    }
    edges
}

/// `differs[x] |= (a[x] != b[x])`, as 0 or 1.
fn mark_differences(differs: &mut [u8], a: &[u8], b: &[u8]) {
    for ((d, a), b) in differs.iter_mut().zip(a).zip(b) {
        *d |= u8::from(a != b);
    }
}

/// The read-back image in linear light, fetched like a clamped texture.
struct Linear<'a> {
    srgb: &'a [u8],
    width: usize,
    height: usize,
    to_linear: &'static [f32; 256],
}

impl<'a> Linear<'a> {
    fn new(images: &'a RenderedImages) -> Self {
        static TO_LINEAR: OnceLock<[f32; 256]> = OnceLock::new();
        Linear {
            srgb: &images.rgb,
            width: images.width as usize,
            height: images.height as usize,
            to_linear: TO_LINEAR
                .get_or_init(|| std::array::from_fn(|v| srgb_to_linear(v as u8) as f32)),
        }
    }

    /// The texel at column `x`, row `y`, clamped to the image.
    fn texel(&self, x: i64, y: i64) -> [f32; 3] {
        let x = x.clamp(0, self.width as i64 - 1) as usize;
        let y = y.clamp(0, self.height as i64 - 1) as usize;
        let i = 3 * (y * self.width + x);
        [0, 1, 2].map(|c| self.to_linear[self.srgb[i + c] as usize])
    }

    /// The bilinear blend at point `p` in pixel units (texel centres at i + 0.5), clamped to the
    /// image like a sampler's ClampToEdge.
    fn bilinear(&self, p: [f32; 2]) -> [f32; 3] {
        let (x, y) = (p[0] - 0.5, p[1] - 0.5);
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let (x0, y0) = (x0 as i64, y0 as i64);
        let [a, b, c, d] = [
            self.texel(x0, y0),
            self.texel(x0 + 1, y0),
            self.texel(x0, y0 + 1),
            self.texel(x0 + 1, y0 + 1),
        ];
        std::array::from_fn(|k| {
            let top = a[k] + fx * (b[k] - a[k]);
            let bottom = c[k] + fx * (d[k] - c[k]);
            top + fy * (bottom - top)
        })
    }
}

fn luma(linear: [f32; 3]) -> f32 {
    (0.2126 * linear[0] + 0.7152 * linear[1] + 0.0722 * linear[2]).sqrt()
}

/// The filtered colour (linear light) of edge pixel (x, y), or `None` where the contrast across
/// it is too low to show.
fn filter_pixel(image: &Linear<'_>, x: usize, y: usize) -> Option<[f32; 3]> {
    let (x, y) = (x as i64, y as i64);
    let l = |dx: i64, dy: i64| luma(image.texel(x + dx, y + dy));
    let (m, n, s, w, e) = (l(0, 0), l(0, -1), l(0, 1), l(-1, 0), l(1, 0));
    let brightest = m.max(n).max(s).max(w).max(e);
    let range = brightest - m.min(n).min(s).min(w).min(e);
    if range < EDGE_THRESHOLD_MIN.max(brightest * EDGE_THRESHOLD) {
        return None;
    }
    let (nw, ne, sw, se) = (l(-1, -1), l(1, -1), l(-1, 1), l(1, 1));

    // Sub-pixel aliasing: how far the centre stands out from its 3x3 low-pass.
    let low_pass = (2.0 * (n + s + w + e) + (nw + ne + sw + se)) / 12.0;
    let contrast = ((low_pass - m).abs() / range).clamp(0.0, 1.0);
    let smooth_contrast = contrast * contrast * (3.0 - 2.0 * contrast);
    let subpixel_blend = smooth_contrast * smooth_contrast * SUBPIXEL_QUALITY;

    // Orientation: second differences down the columns (large across a horizontal edge) against
    // along the rows (large across a vertical one).
    let down_columns =
        (nw - 2.0 * w + sw).abs() + 2.0 * (n - 2.0 * m + s).abs() + (ne - 2.0 * e + se).abs();
    let along_rows =
        (nw - 2.0 * n + ne).abs() + 2.0 * (w - 2.0 * m + e).abs() + (sw - 2.0 * s + se).abs();
    let horizontal = down_columns >= along_rows;
    // The neighbour across the edge: the steeper side of the two.
    let (before, after) = if horizontal { (n, s) } else { (w, e) };
    let toward_after = (after - m).abs() >= (before - m).abs();
    let neighbour = if toward_after { after } else { before };
    let gradient = (before - m).abs().max((after - m).abs());

    let centre = [x as f32 + 0.5, y as f32 + 0.5];
    // One pixel across the edge (toward the neighbour) and one pixel along it.
    let sign = if toward_after { 1.0 } else { -1.0 };
    let (across, along) = if horizontal {
        ([0.0, sign], [1.0, 0.0])
    } else {
        ([sign, 0.0], [0.0, 1.0])
    };
    let offset = |p: [f32; 2], d: [f32; 2], t: f32| [p[0] + t * d[0], p[1] + t * d[1]];

    // Walk along the seam between the pixel and its neighbour, both ways, until the luma of the
    // seam (a bilinear fetch halfway across) departs from the local average: the edge's ends.
    let seam = offset(centre, across, 0.5);
    let seam_luma = 0.5 * (m + neighbour);
    let end_threshold = 0.25 * gradient;
    let walk = |direction: f32| {
        let (mut distance, mut delta) = (0.0, 0.0);
        for step in STEP_LENGTHS {
            distance += step;
            delta = luma(image.bilinear(offset(seam, along, direction * distance))) - seam_luma;
            if delta.abs() >= end_threshold {
                break;
            }
        }
        (distance, delta)
    };
    let (negative_distance, negative_delta) = walk(-1.0);
    let (positive_distance, positive_delta) = walk(1.0);
    let nearer_is_negative = negative_distance < positive_distance;
    let nearer_distance = negative_distance.min(positive_distance);
    let nearer_delta = if nearer_is_negative {
        negative_delta
    } else {
        positive_delta
    };
    // The pixel lies under the edge's slope only if the nearer end turns the other way from the
    // centre; it is then blended by how close it is to that end (0.5 at the end, 0 mid-span).
    let centre_below = m < seam_luma;
    let under_slope = (nearer_delta < 0.0) != centre_below;
    let span = negative_distance + positive_distance;
    let edge_blend = if under_slope {
        0.5 - nearer_distance / span
    } else {
        0.0
    };
    let blend = edge_blend.max(subpixel_blend);
    Some(image.bilinear(offset(centre, across, blend)))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The definition, pixel by pixel: whether a 4-neighbour of (x, y) has another part label.
    fn at_geometry_edge(part: &[u8], width: usize, height: usize, x: usize, y: usize) -> bool {
        let own = part[y * width + x];
        let differs = |x: usize, y: usize| part[y * width + x] != own;
        (x > 0 && differs(x - 1, y))
            || (x + 1 < width && differs(x + 1, y))
            || (y > 0 && differs(x, y - 1))
            || (y + 1 < height && differs(x, y + 1))
    }

    #[test]
    fn the_row_scan_finds_exactly_the_pixels_beside_another_label() {
        use rand::{Rng, SeedableRng};
        // Blobs of labels over a background, on frames down to one pixel wide or high.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        for (width, height) in [(1, 1), (1, 7), (7, 1), (2, 2), (33, 17), (64, 64)] {
            let mut part = vec![0u8; width * height];
            for _ in 0..4 {
                let (cx, cy) = (rng.random_range(0..width), rng.random_range(0..height));
                let (r, label) = (rng.random_range(0..12), rng.random_range(0..25u8));
                for y in cy.saturating_sub(r)..(cy + r + 1).min(height) {
                    for x in cx.saturating_sub(r)..(cx + r + 1).min(width) {
                        if rng.random_bool(0.875) {
                            part[y * width + x] = label;
                        }
                    }
                }
            }
            let expected: Vec<usize> = (0..width * height)
                .filter(|&p| at_geometry_edge(&part, width, height, p % width, p / width))
                .collect();
            assert_eq!(
                geometry_edges(&part, width, height),
                expected,
                "{width}x{height}"
            );
        }
    }

    fn image(width: u32, height: u32, rgb: Vec<u8>, part: Vec<u8>) -> RenderedImages {
        let pixels = (width * height) as usize;
        RenderedImages {
            width,
            height,
            rgb,
            part,
            uv: vec![[0.0; 2]; pixels],
            depth: vec![0.0; pixels],
            mask: vec![0; pixels],
        }
    }

    #[test]
    fn bilinear_fetches_texels_at_their_centres_and_halfway_between() {
        let rgb = vec![0, 0, 0, 255, 255, 255];
        let images = image(2, 1, rgb, vec![0, 0]);
        let linear = Linear::new(&images);
        assert_eq!(linear.bilinear([0.5, 0.5]), [0.0; 3]);
        assert_eq!(linear.bilinear([1.5, 0.5]), [1.0; 3]);
        assert_eq!(linear.bilinear([1.0, 0.5]), [0.5; 3]);
        // Clamped at the borders, like ClampToEdge.
        assert_eq!(linear.bilinear([-3.0, 0.5]), [0.0; 3]);
    }

    /// A black body over a white background with a vertical silhouette one step to the right
    /// halfway down: a staircase of two long runs.
    fn staircase() -> RenderedImages {
        let (width, height) = (16u32, 16u32);
        let mut rgb = vec![255u8; (width * height * 3) as usize];
        let mut part = vec![0u8; (width * height) as usize];
        for y in 0..height as usize {
            let edge = if y < 8 { 8 } else { 9 };
            for x in 0..edge {
                part[y * 16 + x] = 1;
                rgb[3 * (y * 16 + x)..3 * (y * 16 + x) + 3].fill(0);
            }
        }
        image(width, height, rgb, part)
    }

    #[test]
    fn only_pixels_at_a_part_edge_change() {
        let original = staircase();
        let mut filtered = original.clone();
        filter_geometry_edges(&mut filtered);
        let mut changed = 0;
        for y in 0..16usize {
            for x in 0..16usize {
                let p = y * 16 + x;
                let same = filtered.rgb[3 * p..3 * p + 3] == original.rgb[3 * p..3 * p + 3];
                if !at_geometry_edge(&original.part, 16, 16, x, y) {
                    assert!(same, "pixel ({x}, {y}) is off the edge but changed");
                }
                changed += usize::from(!same);
            }
        }
        assert!(changed > 0, "the staircase's step was not smoothed");
        assert_eq!(filtered.part, original.part);
    }

    #[test]
    fn a_garment_outline_is_an_edge_and_the_bare_body_keeps_its_part_edges() {
        // A garment over the background: no body part there, but the mask's staircase.
        let mut dressed = staircase();
        dressed.mask = dressed
            .part
            .iter()
            .map(|&p| if p != 0 { 255 } else { 0 })
            .collect();
        dressed.part.fill(0);
        let mut filtered = dressed.clone();
        filter_geometry_edges(&mut filtered);
        assert_ne!(
            filtered.rgb, dressed.rgb,
            "the garment's outline was not smoothed"
        );
        // The same staircase as body parts with a mask that is exactly the body filters alike.
        let mut bare = staircase();
        bare.mask = dressed.mask.clone();
        let mut parts_only = staircase();
        filter_geometry_edges(&mut bare);
        filter_geometry_edges(&mut parts_only);
        assert_eq!(bare.rgb, parts_only.rgb);
        assert_eq!(bare.rgb, filtered.rgb);
    }

    #[test]
    fn the_pixels_beside_a_step_blend_towards_the_other_side() {
        let mut filtered = staircase();
        filter_geometry_edges(&mut filtered);
        // Next to the step (rows 7 and 8, columns 8 and 9) the vertical edge jumps one pixel: the
        // pixels there are blended, so they lie strictly between black and white.
        let grey = |x: usize, y: usize| {
            let v = filtered.rgb[3 * (y * 16 + x)];
            v > 0 && v < 255
        };
        assert!(grey(8, 7) || grey(8, 8), "no blend at the step");
        // Every pixel moves towards the other side of the edge, never away from it: the body's
        // black can only lighten and the background's white only darken.
        let original = staircase();
        for p in 0..16 * 16 {
            let (before, after) = (original.rgb[3 * p], filtered.rgb[3 * p]);
            assert!(
                (before == 0 && after >= before) || (before == 255 && after <= before),
                "pixel {p}: {before} -> {after}"
            );
        }
    }
}
