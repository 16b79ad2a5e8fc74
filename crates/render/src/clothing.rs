//! Painted clothing: where garments sit on the body (per-corner region coordinates, fixed per
//! body model) and what they look like (per-frame garments whose fabric patterns are baked into
//! small tiles). docs/CLOTHING.md describes the regions and the rules.
//!
//! Clothing changes only the RGB image: the label pass never reads any of this, so part, UV and
//! depth stay the body surface.

use crate::srgb::linear_to_srgb_f32;

/// Side of one pattern tile in texels. A tile holds exactly one period of its pattern in both
/// directions, so it repeats seamlessly.
pub const TILE_SIZE: usize = 64;

/// Mip levels of a tile, down to 1x1: distant fabric averages instead of aliasing.
pub const TILE_MIP_LEVELS: u32 = TILE_SIZE.ilog2() + 1;

/// Garment slots the shader knows: top, bottom, shoes, hair.
pub const GARMENT_SLOTS: usize = 4;

/// Where a triangle corner sits for the garment rules. The body model's rest pose defines every
/// value, so garments move with the skin in every pose.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct GarmentCorner {
    /// Pattern coordinates on this corner's garment piece, metres: `[around, along]`, around
    /// the torso, a leg or an arm, and along it.
    pub pattern: [f32; 2],
    /// 0 at the pelvis joint's height, 1 at the neck joint's (rest pose).
    pub torso_height: f32,
    /// Along the arm: 0 shoulder joint, 1 elbow, 2 wrist, 3 hand joint; -1 off the arms.
    pub arm: f32,
    /// Down the leg by height: 0 hip joint, 1 knee, 2 ankle, 3 sole; -1 off the legs.
    pub leg: f32,
    /// Rest position minus the neck joint, metres; the neckline is cut by distance from it.
    pub from_neck: [f32; 3],
}

/// A fabric pattern, in the coordinates of [`GarmentCorner::pattern`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Pattern {
    Solid,
    /// Accent bands taking `accent_fraction` of each period: `across` = bands around the body
    /// or limb (a breton shirt), otherwise bands along it (pinstripes).
    Stripes {
        across: bool,
        accent_fraction: f32,
    },
    /// Gingham: accent bands of half the period both ways, darkest where they cross.
    Checks,
    /// Smooth two-colour noise (melange, camouflage-like blotches), seeded.
    Noise {
        seed: u32,
    },
}

/// The cloth of one garment.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fabric {
    /// Linear RGB albedo in [0, 1] of the ground and of the pattern's accent.
    pub base: [f32; 3],
    pub accent: [f32; 3],
    pub pattern: Pattern,
    /// Pattern period in metres (one tile), > 0.
    pub period_m: f32,
    /// Roughness in [0, 1] (cotton about 0.9, leather about 0.5).
    pub roughness: f32,
}

/// A top: covers the torso above `hem` and the arms up to `sleeve_end`, minus the neckline.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Top {
    /// Torso height of the hem (0 pelvis, 1 neck).
    pub hem: f32,
    /// Arm coordinate where the sleeve ends (0.5 = half the upper arm, 2 = the wrist).
    pub sleeve_end: f32,
    /// Radius of the neck opening around the neck joint, metres.
    pub neck_radius_m: f32,
    /// How far the opening's centre moves down and forward (a scoop or V neck), metres.
    pub neck_drop_m: f32,
    pub fabric: Fabric,
}

/// Trousers, shorts or a skirt: covers below the `waist` down to leg coordinate `hem`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bottom {
    /// Torso height of the waistband.
    pub waist: f32,
    /// Leg coordinate of the hem (1 = the knee, 2 = the ankle).
    pub hem: f32,
    pub fabric: Fabric,
}

/// Shoes: cover the legs below leg coordinate `top` (2 = ankle height).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Shoes {
    pub top: f32,
    pub fabric: Fabric,
}

/// Hair painted on the scalp: the head above a hairline that rises from the nape to the
/// forehead (`from_neck.y > hairline_m + HAIRLINE_SLOPE * from_neck.z`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hair {
    /// Height of the hairline above the neck joint, metres, over the neck joint's plane
    /// (about 0.1 m: 7 cm up on the nape at the back of the head, 19 cm at the forehead).
    pub hairline_m: f32,
    pub fabric: Fabric,
}

/// How much the hairline rises per metre towards the face, so it sits low on the nape and high
/// on the forehead.
pub const HAIRLINE_SLOPE: f32 = 0.7;

/// One frame's outfit and hair; where nothing covers, the skin shows. Where garments overlap,
/// shoes cover trousers and the top covers the waistband.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Clothing {
    pub top: Option<Top>,
    pub bottom: Option<Bottom>,
    pub shoes: Option<Shoes>,
    pub hair: Option<Hair>,
}

/// An outfit with its garments' pattern tiles baked: what a frame is dressed in. Baking the tiles
/// (about 0.5 ms of CPU a frame) is done by whoever makes the frame, so a caller can do it off its
/// render thread, whose serial work bounds the rate on a fast GPU: the generator bakes while it
/// draws, and the renderer only uploads the tiles.
#[derive(Clone, Debug, PartialEq)]
pub struct BakedClothing {
    clothing: Clothing,
    /// Per garment slot in the shader's order, its tile's mip chain as sRGB-encoded RGBA8 (level 0
    /// first), `None` where nothing is worn.
    tiles: [Option<Vec<Vec<u8>>>; GARMENT_SLOTS],
}

impl BakedClothing {
    pub fn new(clothing: Clothing) -> Self {
        let tiles = clothing
            .slots()
            .map(|slot| slot.map(|(_, fabric)| tile_mips(&pattern_tile(fabric))));
        BakedClothing { clothing, tiles }
    }

    pub fn clothing(&self) -> &Clothing {
        &self.clothing
    }

    pub(crate) fn tiles(&self) -> &[Option<Vec<Vec<u8>>>; GARMENT_SLOTS] {
        &self.tiles
    }
}

impl Clothing {
    /// The garments in the shader's slot order, and each one's region parameters.
    pub(crate) fn slots(&self) -> [Option<([f32; 4], &Fabric)>; GARMENT_SLOTS] {
        [
            self.top.as_ref().map(|t| {
                (
                    [t.hem, t.sleeve_end, t.neck_radius_m, t.neck_drop_m],
                    &t.fabric,
                )
            }),
            self.bottom
                .as_ref()
                .map(|b| ([b.waist, b.hem, 0.0, 0.0], &b.fabric)),
            self.shoes
                .as_ref()
                .map(|s| ([s.top, 0.0, 0.0, 0.0], &s.fabric)),
            self.hair
                .as_ref()
                .map(|h| ([h.hairline_m, HAIRLINE_SLOPE, 0.0, 0.0], &h.fabric)),
        ]
    }
}

/// Why a fabric cannot be drawn.
pub(crate) fn validate_fabric(fabric: &Fabric) -> Result<(), (&'static str, String, String)> {
    let unit = |c: &f32| (0.0..=1.0).contains(c);
    if !fabric.base.iter().chain(&fabric.accent).all(unit) {
        return Err((
            "colours",
            "linear RGB components in [0, 1]".into(),
            format!("base {:?}, accent {:?}", fabric.base, fabric.accent),
        ));
    }
    if !(fabric.period_m.is_finite() && fabric.period_m > 0.0) {
        return Err((
            "period_m",
            "a finite period > 0 metres".into(),
            fabric.period_m.to_string(),
        ));
    }
    if !unit(&fabric.roughness) {
        return Err((
            "roughness",
            "a value in [0, 1]".into(),
            fabric.roughness.to_string(),
        ));
    }
    if let Pattern::Stripes {
        accent_fraction, ..
    } = fabric.pattern
        && !unit(&accent_fraction)
    {
        return Err((
            "accent_fraction",
            "a fraction in [0, 1]".into(),
            accent_fraction.to_string(),
        ));
    }
    Ok(())
}

/// The fabric's tile as linear RGB, row-major, `TILE_SIZE` squared texels covering one period:
/// column = around, row = along. Each texel is the pattern's average over the texel (exact
/// coverage for stripes and checks), times a faint fixed weave grain so no cloth is flat colour.
pub fn pattern_tile(fabric: &Fabric) -> Vec<[f32; 3]> {
    let n = TILE_SIZE;
    // Fraction of texel [i, i + 1) / n covered by the band [0, width) of a unit period.
    let band = |i: usize, width: f32| {
        let (a, b) = (i as f32 / n as f32, (i + 1) as f32 / n as f32);
        (width.min(b) - a).max(0.0) * n as f32
    };
    let mut texels = Vec::with_capacity(n * n);
    for row in 0..n {
        for col in 0..n {
            let accent = match fabric.pattern {
                Pattern::Solid => 0.0,
                Pattern::Stripes {
                    across,
                    accent_fraction,
                } => band(if across { row } else { col }, accent_fraction),
                Pattern::Checks => 0.5 * (band(row, 0.5) + band(col, 0.5)),
                Pattern::Noise { seed } => {
                    let (x, y) = (col as f32 + 0.5, row as f32 + 0.5);
                    // Two octaves of noise on lattices that divide the tile, so it wraps.
                    let coarse = periodic_noise(seed, x * 4.0 / n as f32, y * 4.0 / n as f32, 4);
                    let fine = periodic_noise(
                        seed ^ 0x9e37_79b9,
                        x * 16.0 / n as f32,
                        y * 16.0 / n as f32,
                        16,
                    );
                    smoothstep(0.35, 0.65, 0.7 * coarse + 0.3 * fine)
                }
            };
            let grain = 1.0 + 0.06 * (hash(col as u32, row as u32, 0x5eed) - 0.5);
            texels.push(
                [0, 1, 2].map(|k| {
                    (fabric.base[k] + (fabric.accent[k] - fabric.base[k]) * accent) * grain
                }),
            );
        }
    }
    texels
}

/// The tile's mip chain as sRGB-encoded RGBA8, level 0 first: each level box-averages the one
/// before in linear space, so a distant stripe pattern shows its mean colour.
pub(crate) fn tile_mips(tile: &[[f32; 3]]) -> Vec<Vec<u8>> {
    let mut levels = Vec::with_capacity(TILE_MIP_LEVELS as usize);
    let mut level = tile.to_vec();
    let mut side = TILE_SIZE;
    loop {
        levels.push(
            level
                .iter()
                .flat_map(|t| {
                    let [r, g, b] = t.map(linear_to_srgb_f32);
                    [r, g, b, 255]
                })
                .collect(),
        );
        if side == 1 {
            return levels;
        }
        let half = side / 2;
        level = (0..half * half)
            .map(|i| {
                let (row, col) = (2 * (i / half), 2 * (i % half));
                let at = |r: usize, c: usize| level[r * side + c];
                let quad = [
                    at(row, col),
                    at(row, col + 1),
                    at(row + 1, col),
                    at(row + 1, col + 1),
                ];
                [0, 1, 2].map(|k| quad.iter().map(|t| t[k]).sum::<f32>() / 4.0)
            })
            .collect();
        side = half;
    }
}

fn smoothstep(lo: f32, hi: f32, x: f32) -> f32 {
    let t = ((x - lo) / (hi - lo)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// A deterministic hash of a lattice point, in [0, 1).
fn hash(x: u32, y: u32, seed: u32) -> f32 {
    let mut h = x.wrapping_mul(0x8da6_b343) ^ y.wrapping_mul(0xd816_3841) ^ seed;
    h ^= h >> 13;
    h = h.wrapping_mul(0x5bd1_e995);
    h ^= h >> 15;
    (h & 0xffff) as f32 / 65536.0
}

/// Smooth value noise in [0, 1) whose lattice of `period` cells wraps, so noise evaluated on
/// [0, period)^2 tiles seamlessly.
fn periodic_noise(seed: u32, x: f32, y: f32, period: u32) -> f32 {
    let (cx, cy) = (x.floor(), y.floor());
    let fade = |t: f32| t * t * (3.0 - 2.0 * t);
    let (fx, fy) = (fade(x - cx), fade(y - cy));
    let wrap = |c: f32| (c as i64).rem_euclid(period as i64) as u32;
    let corner = |dx: f32, dy: f32| hash(wrap(cx + dx), wrap(cy + dy), seed);
    let top = corner(0.0, 0.0) + (corner(1.0, 0.0) - corner(0.0, 0.0)) * fx;
    let bottom = corner(0.0, 1.0) + (corner(1.0, 1.0) - corner(0.0, 1.0)) * fx;
    top + (bottom - top) * fy
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fabric(pattern: Pattern) -> Fabric {
        Fabric {
            base: [0.1, 0.2, 0.6],
            accent: [0.9, 0.9, 0.85],
            pattern,
            period_m: 0.05,
            roughness: 0.9,
        }
    }

    /// How far a texel is from base (0) towards accent (1), measured on the red channel with
    /// the grain divided out, which is within 3% of 1.
    fn accent_of(texel: [f32; 3], f: &Fabric) -> f32 {
        (texel[0] - f.base[0]) / (f.accent[0] - f.base[0])
    }

    fn mean(values: impl Iterator<Item = f32>) -> f32 {
        let v: Vec<f32> = values.collect();
        v.iter().sum::<f32>() / v.len() as f32
    }

    #[test]
    fn solid_is_the_base_colour_up_to_the_grain() {
        let f = fabric(Pattern::Solid);
        for t in pattern_tile(&f) {
            for k in 0..3 {
                assert!((t[k] / f.base[k] - 1.0).abs() <= 0.03 + 1e-6, "{t:?}");
            }
        }
    }

    #[test]
    fn stripes_cover_their_fraction_across_or_along() {
        // 0.3 of 64 texels = 19.2: texel 19 is a fifth covered, the exact box average.
        let f = fabric(Pattern::Stripes {
            across: true,
            accent_fraction: 0.3,
        });
        let tile = pattern_tile(&f);
        let row_accent =
            |row: usize| mean((0..TILE_SIZE).map(|c| accent_of(tile[row * TILE_SIZE + c], &f)));
        assert!(row_accent(0) > 0.97 && row_accent(18) > 0.97);
        assert!((row_accent(19) - 0.2).abs() < 0.03, "{}", row_accent(19));
        assert!(row_accent(20).abs() < 0.03 && row_accent(63).abs() < 0.03);
        let overall = mean(tile.iter().map(|&t| accent_of(t, &f)));
        assert!((overall - 0.3).abs() < 0.01, "{overall}");
        // Along: the same bands, by column.
        let g = fabric(Pattern::Stripes {
            across: false,
            accent_fraction: 0.3,
        });
        let tile = pattern_tile(&g);
        assert!(accent_of(tile[5 * TILE_SIZE], &g) > 0.95);
        assert!(accent_of(tile[5 * TILE_SIZE + 40], &g).abs() < 0.05);
    }

    #[test]
    fn checks_have_four_quadrants_of_accent_one_half_half_zero() {
        let f = fabric(Pattern::Checks);
        let tile = pattern_tile(&f);
        let at = |row: usize, col: usize| accent_of(tile[row * TILE_SIZE + col], &f);
        for (row, col, expected) in [(10, 10, 1.0), (10, 50, 0.5), (50, 10, 0.5), (50, 50, 0.0)] {
            assert!(
                (at(row, col) - expected).abs() < 0.04,
                "({row}, {col}): {}",
                at(row, col)
            );
        }
    }

    #[test]
    fn noise_is_seeded_two_coloured_and_wraps_seamlessly() {
        let f = fabric(Pattern::Noise { seed: 11 });
        let tile = pattern_tile(&f);
        assert_eq!(tile, pattern_tile(&f));
        assert_ne!(tile, pattern_tile(&fabric(Pattern::Noise { seed: 12 })));
        let accents: Vec<f32> = tile.iter().map(|&t| accent_of(t, &f)).collect();
        assert!(accents.iter().any(|&a| a > 0.9) && accents.iter().any(|&a| a < 0.1));
        // Across the tile's edge (column 63 to column 0 of the next tile) the noise steps no
        // more than between neighbours inside the tile.
        let n = TILE_SIZE;
        let step = |a: usize, b: usize| (accents[a] - accents[b]).abs();
        let inner = (0..n).flat_map(|r| (0..n - 1).map(move |c| (r, c)));
        let max_inner = inner
            .map(|(r, c)| step(r * n + c, r * n + c + 1))
            .fold(0.0, f32::max);
        let max_edge = (0..n)
            .map(|r| step(r * n + n - 1, r * n))
            .fold(0.0, f32::max);
        assert!(
            max_edge <= max_inner + 0.05,
            "edge {max_edge}, inside {max_inner}"
        );
        let max_edge_rows = (0..n).map(|c| step((n - 1) * n + c, c)).fold(0.0, f32::max);
        assert!(
            max_edge_rows <= max_inner + 0.05,
            "edge {max_edge_rows}, inside {max_inner}"
        );
    }

    #[test]
    fn mips_average_in_linear_light_down_to_one_texel() {
        let f = fabric(Pattern::Stripes {
            across: true,
            accent_fraction: 0.5,
        });
        let mips = tile_mips(&pattern_tile(&f));
        assert_eq!(mips.len() as u32, TILE_MIP_LEVELS);
        assert_eq!(mips[0].len(), TILE_SIZE * TILE_SIZE * 4);
        assert_eq!(mips.last().unwrap().len(), 4);
        // Half base, half accent, averaged in linear light (not in sRGB codes), grain ~0.
        let expected = [0, 1, 2]
            .map(|k| crate::srgb::linear_to_srgb(f64::from((f.base[k] + f.accent[k]) / 2.0)));
        for k in 0..3 {
            let got = mips.last().unwrap()[k];
            assert!(
                got.abs_diff(expected[k]) <= 1,
                "channel {k}: {got} vs {}",
                expected[k]
            );
        }
    }

    /// Baking gives each worn slot its fabric's tile chain and the others none, and bakes fabrics
    /// the renderer will refuse (NaN colours) without failing: the refusal, with the field named,
    /// is the renderer's, at the frame that wears them.
    #[test]
    fn baking_gives_each_worn_slot_its_tile_chain() {
        let top_fabric = fabric(Pattern::Checks);
        let hair_fabric = fabric(Pattern::Solid);
        let baked = BakedClothing::new(Clothing {
            top: Some(Top {
                hem: 0.3,
                sleeve_end: 1.0,
                neck_radius_m: 0.08,
                neck_drop_m: 0.02,
                fabric: top_fabric,
            }),
            hair: Some(Hair {
                hairline_m: 0.1,
                fabric: hair_fabric,
            }),
            ..Default::default()
        });
        let tiles = baked.tiles();
        assert_eq!(tiles[0], Some(tile_mips(&pattern_tile(&top_fabric))));
        assert_eq!(tiles[3], Some(tile_mips(&pattern_tile(&hair_fabric))));
        assert_eq!((tiles[1].as_ref(), tiles[2].as_ref()), (None, None));
        assert_ne!(tiles[0], tiles[3]);

        let mut broken = top_fabric;
        broken.base = [f32::NAN; 3];
        let baked = BakedClothing::new(Clothing {
            hair: Some(Hair {
                hairline_m: 0.1,
                fabric: broken,
            }),
            ..Default::default()
        });
        assert!(validate_fabric(&baked.clothing().hair.unwrap().fabric).is_err());
    }

    #[test]
    fn fabric_validation_names_the_field() {
        let mut f = fabric(Pattern::Solid);
        f.period_m = 0.0;
        assert_eq!(validate_fabric(&f).unwrap_err().0, "period_m");
        let mut f = fabric(Pattern::Stripes {
            across: true,
            accent_fraction: 1.5,
        });
        assert_eq!(validate_fabric(&f).unwrap_err().0, "accent_fraction");
        f.pattern = Pattern::Solid;
        f.base = [1.2, 0.0, 0.0];
        assert_eq!(validate_fabric(&f).unwrap_err().0, "colours");
    }
}
