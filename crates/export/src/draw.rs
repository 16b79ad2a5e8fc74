//! A small RGB canvas with the few primitives the contact sheet needs (nearest-neighbour tiles,
//! lines, discs, rectangles, text) and the colour maps it shows labels with.
//!
//! Text uses Hack, the monospaced font that `epaint_default_fonts` embeds, rasterised with
//! `ab_glyph`: nothing is loaded at run time, and the pixels do not depend on the machine's fonts.

use ab_glyph::{Font, FontRef, PxScale, ScaleFont};

use crate::ExportError;

pub type Rgb = [u8; 3];

/// The embedded font's bytes (also registered with the plotting backend).
pub const FONT_BYTES: &[u8] = epaint_default_fonts::HACK_REGULAR;
pub const FONT_NAME: &str = "Hack Regular (epaint_default_fonts)";

pub fn font() -> Result<FontRef<'static>, ExportError> {
    FontRef::try_from_slice(FONT_BYTES).map_err(|_| ExportError::Font { name: FONT_NAME })
}

/// A row-major 8-bit RGB image.
#[derive(Debug, Clone, PartialEq)]
pub struct Canvas {
    pub width: u32,
    pub height: u32,
    pub pixels: Vec<u8>,
}

impl Canvas {
    pub fn new(width: u32, height: u32, background: Rgb) -> Self {
        let pixels = background.repeat(width as usize * height as usize);
        Self {
            width,
            height,
            pixels,
        }
    }

    pub fn get(&self, x: u32, y: u32) -> Rgb {
        let i = (y as usize * self.width as usize + x as usize) * 3;
        [self.pixels[i], self.pixels[i + 1], self.pixels[i + 2]]
    }

    /// Sets a pixel; coordinates outside the canvas are ignored, so shapes may overhang.
    pub fn put(&mut self, x: i64, y: i64, colour: Rgb) {
        self.blend(x, y, colour, 1.0);
    }

    /// Mixes `colour` into a pixel with weight `alpha` in [0, 1].
    fn blend(&mut self, x: i64, y: i64, colour: Rgb, alpha: f32) {
        if x < 0 || y < 0 || x >= i64::from(self.width) || y >= i64::from(self.height) {
            return;
        }
        let i = (y as usize * self.width as usize + x as usize) * 3;
        for (dst, src) in self.pixels[i..i + 3].iter_mut().zip(colour) {
            *dst = (f32::from(*dst) + (f32::from(src) - f32::from(*dst)) * alpha.clamp(0.0, 1.0))
                .round() as u8;
        }
    }

    /// Pastes a `src_width` x `src_height` image scaled to `tile` x `tile` pixels at (x0, y0),
    /// nearest neighbour: tile pixel (i, j) shows source pixel (floor((i + 0.5) * W / tile), ...),
    /// so every shown value is a value of the file, never a blend of labels.
    pub fn paste_scaled(
        &mut self,
        x0: u32,
        y0: u32,
        tile: (u32, u32),
        src_width: u32,
        src_height: u32,
        mut colour_at: impl FnMut(usize) -> Rgb,
    ) {
        for j in 0..tile.1 {
            let sy = source_coordinate(j, tile.1, src_height);
            for i in 0..tile.0 {
                let sx = source_coordinate(i, tile.0, src_width);
                self.put(
                    i64::from(x0 + i),
                    i64::from(y0 + j),
                    colour_at(sy as usize * src_width as usize + sx as usize),
                );
            }
        }
    }

    /// A 1-px line from a to b (Bresenham), clipped to `clip` = (x0, y0, x1, y1) exclusive.
    pub fn line(&mut self, a: (i64, i64), b: (i64, i64), colour: Rgb, clip: (i64, i64, i64, i64)) {
        let (dx, dy) = ((b.0 - a.0).abs(), -(b.1 - a.1).abs());
        let (sx, sy) = (
            if a.0 < b.0 { 1 } else { -1 },
            if a.1 < b.1 { 1 } else { -1 },
        );
        let (mut x, mut y, mut err) = (a.0, a.1, dx + dy);
        loop {
            if x >= clip.0 && y >= clip.1 && x < clip.2 && y < clip.3 {
                self.put(x, y, colour);
            }
            if x == b.0 && y == b.1 {
                break;
            }
            let e2 = 2 * err;
            if e2 >= dy {
                err += dy;
                x += sx;
            }
            if e2 <= dx {
                err += dx;
                y += sy;
            }
        }
    }

    /// A filled disc of `radius` pixels around the pixel containing (cx, cy).
    pub fn disc(&mut self, cx: i64, cy: i64, radius: i64, colour: Rgb, clip: (i64, i64, i64, i64)) {
        for y in cy - radius..=cy + radius {
            for x in cx - radius..=cx + radius {
                let inside = (x - cx).pow(2) + (y - cy).pow(2) <= radius * radius;
                if inside && x >= clip.0 && y >= clip.1 && x < clip.2 && y < clip.3 {
                    self.put(x, y, colour);
                }
            }
        }
    }

    /// The outline of the rectangle with corners (x0, y0) and (x1, y1), inclusive.
    pub fn rectangle(
        &mut self,
        (x0, y0): (i64, i64),
        (x1, y1): (i64, i64),
        colour: Rgb,
        clip: (i64, i64, i64, i64),
    ) {
        for (a, b) in [
            ((x0, y0), (x1, y0)),
            ((x1, y0), (x1, y1)),
            ((x1, y1), (x0, y1)),
            ((x0, y1), (x0, y0)),
        ] {
            self.line(a, b, colour, clip);
        }
    }

    /// Writes `text` with its top-left corner at (x, y), `size` pixels high.
    pub fn text(&mut self, font: &FontRef<'_>, x: f32, y: f32, size: f32, text: &str, colour: Rgb) {
        let scaled = font.as_scaled(PxScale::from(size));
        let mut caret = x;
        for c in text.chars() {
            let glyph = scaled.scaled_glyph(c);
            let advance = scaled.h_advance(glyph.id);
            let glyph = ab_glyph::Glyph {
                position: ab_glyph::point(caret, y + scaled.ascent()),
                ..glyph
            };
            if let Some(outline) = font.outline_glyph(glyph) {
                let bounds = outline.px_bounds();
                outline.draw(|gx, gy, coverage| {
                    self.blend(
                        bounds.min.x as i64 + i64::from(gx),
                        bounds.min.y as i64 + i64::from(gy),
                        colour,
                        coverage,
                    );
                });
            }
            caret += advance;
        }
    }

    /// Width in pixels of `text` at `size` (the font is monospaced, but ask it anyway).
    pub fn text_width(font: &FontRef<'_>, size: f32, text: &str) -> f32 {
        let scaled = font.as_scaled(PxScale::from(size));
        text.chars()
            .map(|c| scaled.h_advance(scaled.glyph_id(c)))
            .sum()
    }

    pub fn encode_png(&self) -> Result<Vec<u8>, ExportError> {
        pdhuman_format::files::encode_rgb_png(&self.pixels, self.width, self.height)
            .map_err(ExportError::from)
    }
}

/// The source pixel that tile pixel `i` of `tile` pixels shows, for a source `source` pixels long.
pub fn source_coordinate(i: u32, tile: u32, source: u32) -> u32 {
    (((u64::from(i) * 2 + 1) * u64::from(source)) / (u64::from(tile) * 2))
        .min(u64::from(source.saturating_sub(1))) as u32
}

/// Viridis at nine evenly spaced stops (matplotlib's perceptually uniform map, whose sRGB stops
/// are public domain); values in between are interpolated linearly.
const VIRIDIS: [Rgb; 9] = [
    [0x44, 0x01, 0x54],
    [0x47, 0x2d, 0x7b],
    [0x3b, 0x52, 0x8b],
    [0x2c, 0x72, 0x8e],
    [0x21, 0x91, 0x8c],
    [0x28, 0xae, 0x80],
    [0x5e, 0xc9, 0x62],
    [0xad, 0xdc, 0x30],
    [0xfd, 0xe7, 0x25],
];

/// Viridis at `t` in [0, 1] (clamped).
pub fn viridis(t: f64) -> Rgb {
    let x = t.clamp(0.0, 1.0) * (VIRIDIS.len() - 1) as f64;
    let k = (x.floor() as usize).min(VIRIDIS.len() - 2);
    let f = x - k as f64;
    std::array::from_fn(|c| {
        (f64::from(VIRIDIS[k][c]) * (1.0 - f) + f64::from(VIRIDIS[k + 1][c]) * f).round() as u8
    })
}

/// A distinct colour for each SMPL part 1..=24 (hues a golden angle apart, alternating
/// brightness so neighbours in the joint order differ); black for background (0).
pub fn part_colour(part: u8) -> Rgb {
    if part == 0 {
        return [0, 0, 0];
    }
    let hue = (f64::from(part - 1) * 0.618_033_988_75).fract() * 6.0;
    let value = if part.is_multiple_of(2) { 0.95 } else { 0.75 };
    let saturation = 0.7;
    let chroma = value * saturation;
    let x = chroma * (1.0 - (hue % 2.0 - 1.0).abs());
    let (r, g, b) = match hue as u32 {
        0 => (chroma, x, 0.0),
        1 => (x, chroma, 0.0),
        2 => (0.0, chroma, x),
        3 => (0.0, x, chroma),
        4 => (x, 0.0, chroma),
        _ => (chroma, 0.0, x),
    };
    let m = value - chroma;
    [r, g, b].map(|c| ((c + m) * 255.0).round() as u8)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_source_pixel_is_the_one_under_the_tile_pixel_centre() {
        // Same size: identity. Half size: every other pixel, taking the second of each pair
        // (centre 0.5 of the tile maps to 1.0 of the source, the boundary, which floors to 1).
        assert_eq!(
            (0..4)
                .map(|i| source_coordinate(i, 4, 4))
                .collect::<Vec<_>>(),
            [0, 1, 2, 3]
        );
        assert_eq!(
            (0..2)
                .map(|i| source_coordinate(i, 2, 4))
                .collect::<Vec<_>>(),
            [1, 3]
        );
        // Double size: each source pixel twice.
        assert_eq!(
            (0..4)
                .map(|i| source_coordinate(i, 4, 2))
                .collect::<Vec<_>>(),
            [0, 0, 1, 1]
        );
    }

    #[test]
    fn viridis_hits_its_stops_and_interpolates_between() {
        assert_eq!(viridis(0.0), [0x44, 0x01, 0x54]);
        assert_eq!(viridis(1.0), [0xfd, 0xe7, 0x25]);
        assert_eq!(viridis(7.0), viridis(1.0));
        // Halfway between stops 0 and 1.
        assert_eq!(viridis(1.0 / 16.0), [70, 23, 104]);
    }

    #[test]
    fn parts_get_24_distinct_colours_and_background_black() {
        let colours: std::collections::BTreeSet<Rgb> = (1..=24).map(part_colour).collect();
        assert_eq!(colours.len(), 24);
        assert!(!colours.contains(&[0, 0, 0]));
        assert_eq!(part_colour(0), [0, 0, 0]);
        // Part 1: hue 0 (red) at value 0.75, saturation 0.7.
        assert_eq!(part_colour(1), [191, 57, 57]);
    }

    #[test]
    fn text_draws_inside_its_box_and_only_there() {
        let font = font().unwrap();
        let mut canvas = Canvas::new(60, 20, [0, 0, 0]);
        canvas.text(&font, 2.0, 2.0, 12.0, "T_z 1.3", [255, 255, 255]);
        let width = Canvas::text_width(&font, 12.0, "T_z 1.3");
        let lit: Vec<(u32, u32)> = (0..20)
            .flat_map(|y| (0..60).map(move |x| (x, y)))
            .filter(|&(x, y)| canvas.get(x, y) != [0, 0, 0])
            .collect();
        assert!(lit.len() > 30, "glyphs were drawn: {} pixels", lit.len());
        assert!(
            lit.iter()
                .all(|&(x, y)| x >= 2 && (x as f32) < 2.0 + width + 1.0 && (2..18).contains(&y)),
            "{lit:?}"
        );
    }

    #[test]
    fn lines_and_rectangles_are_clipped() {
        let mut canvas = Canvas::new(10, 10, [0, 0, 0]);
        canvas.rectangle((2, 2), (12, 6), [255, 0, 0], (0, 0, 8, 8));
        assert_eq!(canvas.get(2, 2), [255, 0, 0]);
        assert_eq!(canvas.get(7, 6), [255, 0, 0]);
        assert_eq!(canvas.get(8, 2), [0, 0, 0], "clipped at x = 8");
        assert_eq!(canvas.get(4, 4), [0, 0, 0], "outline only");
    }
}
