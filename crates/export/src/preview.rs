//! `pdhuman preview`: a contact sheet with one row per sample, to see at a glance what a dataset
//! holds and whether its labels line up: the RGB image with the 2D joints, the skeleton and the
//! box drawn on it; the part index as a palette colour; U and V as red and green; the distortion
//! image (T_z / z) in viridis with its colour bar; the depth (near bright); the person mask
//! (white where the body is, blue where only what the person wears is). Under each row: the
//! sample id, FoV, T_z and tau.
//!
//! Tiles are scaled nearest-neighbour, so every label pixel shown is a value of the file (see
//! [`crate::draw::Canvas::paste_scaled`]); away from the drawn marks the RGB tile is the RGB file
//! at the tile's scale, pixel for pixel.

use pdhuman_body::SMPL_PARENTS;
use pdhuman_format::Split;
use pdhuman_format::humandata::record_tau;
use pdhuman_format::record::SampleRecord;

use crate::ExportError;
use crate::draw::{Canvas, Rgb, font, part_colour, viridis};
use crate::source::{Dataset, SampleImages};

pub const MARGIN: u32 = 8;
pub const GAP: u32 = 6;
pub const HEADER_HEIGHT: u32 = 22;
pub const CAPTION_HEIGHT: u32 = 22;
/// The distortion colour bar: a 10 px ramp and its labels.
pub const COLOUR_BAR_WIDTH: u32 = 48;
const RAMP_WIDTH: u32 = 10;
const TEXT_SIZE: f32 = 13.0;
const BACKGROUND: Rgb = [24, 24, 24];
const TEXT: Rgb = [235, 235, 235];
pub const BONE: Rgb = [255, 255, 255];
pub const JOINT_VISIBLE: Rgb = [40, 230, 60];
pub const JOINT_HIDDEN: Rgb = [255, 60, 60];
pub const BOX: Rgb = [255, 210, 0];
/// Mask pixels without a body part: what the person wears.
pub const MASK_WORN: Rgb = [70, 140, 255];
/// Joint discs' radius at the tile's scale.
pub const JOINT_RADIUS: i64 = 2;

/// The columns of a row, left to right (the colour bar sits between distortion and depth).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Column {
    Rgb,
    Parts,
    Uv,
    Distortion,
    Depth,
    Mask,
}

impl Column {
    pub const ALL: [Column; 6] = [
        Column::Rgb,
        Column::Parts,
        Column::Uv,
        Column::Distortion,
        Column::Depth,
        Column::Mask,
    ];

    fn title(self) -> &'static str {
        match self {
            Column::Rgb => "RGB, joints, box",
            Column::Parts => "part I",
            Column::Uv => "U red, V green",
            Column::Distortion => "T_z / z",
            Column::Depth => "depth",
            Column::Mask => "mask, blue: worn",
        }
    }
}

/// Where everything goes on the sheet; public so that tests and users can find a tile.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SheetLayout {
    /// Tile size in pixels (the image's aspect ratio at the chosen width).
    pub tile: (u32, u32),
    pub rows: u32,
}

impl SheetLayout {
    /// Tiles `tile_width` pixels wide for images of `image_size` = [W, H].
    pub fn new(image_size: [u32; 2], tile_width: u32, rows: u32) -> Self {
        let height = (u64::from(tile_width) * u64::from(image_size[1]))
            .div_ceil(u64::from(image_size[0].max(1)))
            .max(1) as u32;
        Self {
            tile: (tile_width, height),
            rows,
        }
    }

    /// Top-left pixel of `column`'s tile in `row`.
    pub fn tile_origin(&self, row: u32, column: Column) -> (u32, u32) {
        let index = Column::ALL.iter().position(|&c| c == column).unwrap_or(0) as u32;
        let bar = if index >= 4 {
            COLOUR_BAR_WIDTH + GAP
        } else {
            0
        };
        (
            MARGIN + index * (self.tile.0 + GAP) + bar,
            MARGIN + HEADER_HEIGHT + row * (self.tile.1 + CAPTION_HEIGHT + GAP),
        )
    }

    /// The sheet's size in pixels.
    pub fn size(&self) -> (u32, u32) {
        let (x, _) = self.tile_origin(0, Column::Mask);
        let width = x + self.tile.0 + MARGIN;
        let height =
            MARGIN + HEADER_HEIGHT + self.rows * (self.tile.1 + CAPTION_HEIGHT + GAP) + MARGIN
                - GAP;
        (width, height)
    }
}

/// What to show.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PreviewOptions {
    pub split: Split,
    /// The first `count` samples of the split (fewer if it holds fewer).
    pub count: usize,
    /// Tile width in pixels; `None`: the image width, at most 256.
    pub tile_width: Option<u32>,
}

/// Draws the contact sheet of `options.count` samples.
pub fn contact_sheet(dataset: &Dataset, options: &PreviewOptions) -> Result<Canvas, ExportError> {
    if options.count == 0 {
        return Err(ExportError::Option {
            option: "--count",
            expected: "at least 1".into(),
            found: "0".into(),
        });
    }
    if options.tile_width == Some(0) {
        return Err(ExportError::Option {
            option: "--tile",
            expected: "at least 1 pixel".into(),
            found: "0".into(),
        });
    }
    let records = dataset.records(options.split)?;
    let shown: Vec<&SampleRecord> = records.iter().take(options.count).collect();
    let Some(first) = shown.first() else {
        return Err(ExportError::Option {
            option: "--split",
            expected: "a split with samples".into(),
            found: format!("{} with none", options.split),
        });
    };
    let tile_width = options.tile_width.unwrap_or(first.image_size[0].min(256));
    let layout = SheetLayout::new(first.image_size, tile_width, shown.len() as u32);
    let (width, height) = layout.size();
    let mut canvas = Canvas::new(width, height, BACKGROUND);
    let font = font()?;
    for column in Column::ALL {
        let (x, _) = layout.tile_origin(0, column);
        canvas.text(
            &font,
            x as f32,
            MARGIN as f32 + 2.0,
            TEXT_SIZE,
            column.title(),
            TEXT,
        );
    }
    for (row, record) in shown.iter().enumerate() {
        if record.image_size != first.image_size {
            return Err(ExportError::Content {
                path: pdhuman_format::layout::samples_path(&dataset.root, first.split),
                expected: format!(
                    "every sample {}x{} like the first",
                    first.image_size[0], first.image_size[1]
                ),
                found: format!(
                    "sample {} is {}x{}",
                    record.id, record.image_size[0], record.image_size[1]
                ),
            });
        }
        let images = dataset.load_images(record, "preview")?;
        draw_row(&mut canvas, &font, &layout, row as u32, record, &images);
    }
    Ok(canvas)
}

fn draw_row(
    canvas: &mut Canvas,
    font: &ab_glyph::FontRef<'_>,
    layout: &SheetLayout,
    row: u32,
    record: &SampleRecord,
    images: &SampleImages,
) {
    let (w, h) = (images.width, images.height);
    let origin = |column| layout.tile_origin(row, column);
    let (x, y) = origin(Column::Rgb);
    canvas.paste_scaled(x, y, layout.tile, w, h, |i| {
        [
            images.rgb[3 * i],
            images.rgb[3 * i + 1],
            images.rgb[3 * i + 2],
        ]
    });
    draw_annotations(canvas, (x, y), layout.tile, record);

    let (x, y) = origin(Column::Parts);
    canvas.paste_scaled(x, y, layout.tile, w, h, |i| part_colour(images.part[i]));

    let (x, y) = origin(Column::Uv);
    canvas.paste_scaled(x, y, layout.tile, w, h, |i| match images.part[i] {
        0 => [0, 0, 0],
        _ => [
            (images.uv[i][0] >> 8) as u8,
            (images.uv[i][1] >> 8) as u8,
            96,
        ],
    });

    let (lo, hi) = body_range(&images.distortion, &images.part);
    let (x, y) = origin(Column::Distortion);
    canvas.paste_scaled(x, y, layout.tile, w, h, |i| match images.part[i] {
        0 => [0, 0, 0],
        _ => viridis(unit(images.distortion[i], lo, hi)),
    });
    draw_colour_bar(
        canvas,
        font,
        (x + layout.tile.0 + GAP, y),
        layout.tile.1,
        lo,
        hi,
    );

    let (near, far) = body_range(&images.depth, &images.part);
    let (x, y) = origin(Column::Depth);
    canvas.paste_scaled(x, y, layout.tile, w, h, |i| match images.part[i] {
        0 => [0, 0, 0],
        _ => [(255.0 - 200.0 * unit(images.depth[i], near, far)).round() as u8; 3],
    });

    let (x, y) = origin(Column::Mask);
    canvas.paste_scaled(x, y, layout.tile, w, h, |i| {
        mask_colour(images.mask[i], images.part[i])
    });

    let caption = format!(
        "{}/{}   FoV {:.1}°   T_z {:.2} m   tau {:.2}   z {:.2}-{:.2} m",
        record.split,
        record.id,
        record.camera.fov_deg,
        record.t_z,
        record_tau(record),
        near,
        far
    );
    let (x, y) = origin(Column::Rgb);
    canvas.text(
        font,
        x as f32,
        (y + layout.tile.1 + 4) as f32,
        TEXT_SIZE,
        &caption,
        TEXT,
    );
}

/// Skeleton (SMPL's kinematic tree), joints (green where `joints_visible`, red where not) and
/// the tight box, scaled from image pixels to the tile and clipped to it.
fn draw_annotations(
    canvas: &mut Canvas,
    (x0, y0): (u32, u32),
    tile: (u32, u32),
    record: &SampleRecord,
) {
    let [w, h] = record.image_size.map(f64::from);
    let (sx, sy) = (f64::from(tile.0) / w, f64::from(tile.1) / h);
    let to_tile = |[u, v]: [f64; 2]| {
        (
            i64::from(x0) + (u * sx).floor() as i64,
            i64::from(y0) + (v * sy).floor() as i64,
        )
    };
    let clip = (
        i64::from(x0),
        i64::from(y0),
        i64::from(x0 + tile.0),
        i64::from(y0 + tile.1),
    );
    for (joint, parent) in SMPL_PARENTS.iter().enumerate() {
        if let (Some(&a), Some(&b)) = (
            record.joints2d.get(joint),
            parent.and_then(|p| record.joints2d.get(p)),
        ) {
            canvas.line(to_tile(a), to_tile(b), BONE, clip);
        }
    }
    for (joint, &p) in record.joints2d.iter().enumerate() {
        let visible = record.joints_visible.get(joint).copied().unwrap_or(false);
        let (cx, cy) = to_tile(p);
        canvas.disc(
            cx,
            cy,
            JOINT_RADIUS,
            if visible { JOINT_VISIBLE } else { JOINT_HIDDEN },
            clip,
        );
    }
    let [bx, by, bw, bh] = record.bbox_xywh;
    let top_left = to_tile([bx, by]);
    let bottom_right = (
        i64::from(x0) + ((bx + bw) * sx).ceil() as i64 - 1,
        i64::from(y0) + ((by + bh) * sy).ceil() as i64 - 1,
    );
    canvas.rectangle(top_left, bottom_right, BOX, clip);
}

/// A vertical viridis ramp from `hi` (top) to `lo` (bottom) with both values written beside it.
fn draw_colour_bar(
    canvas: &mut Canvas,
    font: &ab_glyph::FontRef<'_>,
    (x0, y0): (u32, u32),
    height: u32,
    lo: f64,
    hi: f64,
) {
    for j in 0..height {
        let t = 1.0 - (f64::from(j) + 0.5) / f64::from(height);
        for i in 0..RAMP_WIDTH {
            canvas.put(i64::from(x0 + i), i64::from(y0 + j), viridis(t));
        }
    }
    let label_x = (x0 + RAMP_WIDTH + 3) as f32;
    canvas.text(
        font,
        label_x,
        y0 as f32,
        TEXT_SIZE - 2.0,
        &format!("{hi:.2}"),
        TEXT,
    );
    canvas.text(
        font,
        label_x,
        (y0 + height) as f32 - TEXT_SIZE,
        TEXT_SIZE - 2.0,
        &format!("{lo:.2}"),
        TEXT,
    );
}

/// The mask tile's colour: white on the body, blue where the mask holds only what the person
/// wears (garments, hair, shoes), black outside the person.
fn mask_colour(mask: u8, part: u8) -> Rgb {
    match (mask, part) {
        (0, _) => [0, 0, 0],
        (_, 0) => MASK_WORN,
        _ => [255, 255, 255],
    }
}

/// Smallest and largest value over body pixels (part > 0); (0, 0) for an image with none.
fn body_range(values: &[f32], part: &[u8]) -> (f64, f64) {
    let body = values
        .iter()
        .zip(part)
        .filter(|(_, p)| **p > 0)
        .map(|(v, _)| f64::from(*v));
    body.fold(None, |acc: Option<(f64, f64)>, v| {
        Some(acc.map_or((v, v), |(lo, hi)| (lo.min(v), hi.max(v))))
    })
    .unwrap_or((0.0, 0.0))
}

/// `value` mapped from [lo, hi] to [0, 1]; 1 when the range is empty.
fn unit(value: f32, lo: f64, hi: f64) -> f64 {
    if hi > lo {
        (f64::from(value) - lo) / (hi - lo)
    } else {
        1.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layout_places_tiles_in_order_without_overlap() {
        let layout = SheetLayout::new([512, 384], 256, 3);
        assert_eq!(layout.tile, (256, 192));
        let (rgb, parts) = (
            layout.tile_origin(1, Column::Rgb),
            layout.tile_origin(1, Column::Parts),
        );
        assert_eq!(
            rgb,
            (MARGIN, MARGIN + HEADER_HEIGHT + 192 + CAPTION_HEIGHT + GAP)
        );
        assert_eq!(parts.0, rgb.0 + 256 + GAP);
        let distortion = layout.tile_origin(0, Column::Distortion);
        let depth = layout.tile_origin(0, Column::Depth);
        assert_eq!(
            depth.0,
            distortion.0 + 256 + GAP + COLOUR_BAR_WIDTH + GAP,
            "room for the colour bar"
        );
        let mask = layout.tile_origin(0, Column::Mask);
        assert_eq!(mask.0, depth.0 + 256 + GAP, "the mask after the depth");
        let (width, height) = layout.size();
        assert_eq!(width, mask.0 + 256 + MARGIN);
        let last = layout.tile_origin(2, Column::Mask);
        assert_eq!(height, last.1 + 192 + CAPTION_HEIGHT + MARGIN);
    }

    #[test]
    fn the_mask_tile_tells_the_body_from_what_is_worn() {
        assert_eq!(mask_colour(255, 7), [255, 255, 255]);
        assert_eq!(mask_colour(255, 0), MASK_WORN);
        assert_eq!(mask_colour(0, 0), [0, 0, 0]);
    }

    #[test]
    fn body_range_ignores_background() {
        assert_eq!(body_range(&[0.0, 2.5, 1.5, 9.0], &[0, 3, 1, 0]), (1.5, 2.5));
        assert_eq!(body_range(&[0.0], &[0]), (0.0, 0.0));
        assert_eq!(unit(2.0, 1.5, 2.5), 0.5);
    }
}
