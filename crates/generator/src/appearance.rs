//! How a sample looks: environment, its rotation and exposure, skin tone and roughness, the
//! painted outfit (docs/CLOTHING.md) and, optionally, a background photograph.
//!
//! Drawn from the sample's own stream after its camera, so appearance is as reproducible as the
//! geometry. Every draw takes the same number of random numbers whatever the recipe's settings
//! (clothing off, no photographs), so switching a setting changes only what it governs.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use pdhuman_format::record::{FabricRecord, Garment, Outfit};
use pdhuman_recipe::WardrobeMix;

use crate::dressing::{WardrobeLook, draw_wardrobe};
use pdhuman_render::srgb::srgb_to_linear;
use pdhuman_render::{
    Backplate, BackplateView, Bottom, Clothing, Fabric, Hair, Pattern, Shoes, Top,
};

/// Linear-RGB skin albedos from light to dark (roughly the Fitzpatrick scale I–VI, measured
/// skin reflectances converted to linear sRGB). Each draw blends two neighbours so tones are
/// continuous, not six fixed colours.
pub const SKIN_TONES: [[f64; 3]; 6] = [
    [0.85, 0.64, 0.54],
    [0.74, 0.52, 0.41],
    [0.60, 0.40, 0.29],
    [0.43, 0.27, 0.18],
    [0.26, 0.15, 0.09],
    [0.13, 0.07, 0.045],
];

/// A sample's exposure variation around its map's calibrated exposure (a linear factor), drawn
/// log-uniformly: 1.6x either way, about two thirds of a stop.
pub const EXPOSURE_RANGE: [f64; 2] = [1.0 / 1.6, 1.6];
/// Skin roughness range.
pub const ROUGHNESS_RANGE: [f64; 2] = [0.45, 0.75];

/// Garment colours as sRGB codes (what a shop calls them in the comments), chosen to cover
/// everyday clothing: neutrals, denims, darks, brights and pastels.
const TOP_COLOURS: [[u8; 3]; 18] = [
    [242, 242, 240], // white
    [30, 30, 32],    // black
    [138, 140, 142], // heather grey
    [31, 42, 68],    // navy
    [47, 93, 168],   // royal blue
    [140, 180, 216], // sky blue
    [178, 34, 34],   // red
    [109, 31, 43],   // burgundy
    [232, 160, 180], // pink
    [212, 160, 23],  // mustard
    [107, 107, 58],  // olive
    [46, 94, 62],    // forest green
    [42, 127, 127],  // teal
    [224, 123, 57],  // orange
    [168, 156, 200], // lavender
    [237, 227, 200], // cream
    [107, 74, 50],   // brown
    [240, 128, 112], // coral
];
const BOTTOM_COLOURS: [[u8; 3]; 14] = [
    [59, 85, 120],   // denim
    [36, 46, 68],    // dark denim
    [122, 147, 176], // light denim
    [28, 28, 30],    // black
    [58, 60, 64],    // charcoal
    [195, 176, 145], // khaki
    [216, 203, 176], // beige
    [90, 90, 53],    // olive
    [34, 44, 72],    // navy
    [90, 64, 48],    // brown
    [125, 127, 130], // grey
    [232, 232, 230], // white
    [90, 30, 40],    // burgundy
    [176, 136, 80],  // camel
];
const HAIR_COLOURS: [[u8; 3]; 7] = [
    [20, 17, 15],    // black
    [45, 30, 20],    // dark brown
    [85, 60, 40],    // brown
    [130, 95, 60],   // light brown
    [200, 165, 110], // blonde
    [120, 50, 25],   // auburn
    [150, 148, 145], // grey
];
const SHOE_COLOURS: [[u8; 3]; 7] = [
    [240, 240, 238], // white
    [26, 26, 26],    // black
    [90, 58, 34],    // brown leather
    [154, 107, 64],  // tan
    [128, 128, 128], // grey
    [34, 41, 74],    // navy
    [165, 42, 42],   // red
];

/// What the recipe allows a draw to use.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AppearanceSettings<'a> {
    pub environment_count: usize,
    /// Background photographs available (0: always the environment).
    pub background_count: usize,
    /// Probability of a photograph when there are any.
    pub background_probability: f64,
    pub clothing: bool,
    /// The mix garments with geometry are drawn from; `None` paints the outfit only.
    pub wardrobe: Option<&'a WardrobeMix>,
}

/// One sample's appearance.
#[derive(Debug, Clone, PartialEq)]
pub struct Appearance {
    /// The environment that lights the body (and is the background without a photograph).
    pub environment: usize,
    pub environment_rotation_deg: f64,
    /// The factor the environment's radiance is multiplied by before the tone curve. Drawn here
    /// from [`EXPOSURE_RANGE`]; the generator multiplies in the map's calibrated exposure.
    pub exposure: f64,
    /// Where the skin tone sits on [`SKIN_TONES`]: 0 the lightest entry, 5 the darkest.
    pub skin_tone_position: f64,
    pub skin_tone: [f64; 3],
    pub roughness: f64,
    pub background: Option<BackgroundChoice>,
    pub outfit: Option<Outfit>,
    /// Short hair painted on the scalp (type `hair`, region `hairline_m`); `None` is bald.
    pub hair: Option<Garment>,
    /// The outfit's garments, hair and shoes with geometry; `None` for painted outfits.
    pub wardrobe: Option<WardrobeLook>,
}

/// A background photograph and the part of it the frame shows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BackgroundChoice {
    /// Index into the library's photographs.
    pub index: usize,
    pub zoom: f64,
    pub centre: [f64; 2],
    pub mirrored: bool,
}

impl BackgroundChoice {
    pub fn view(&self) -> BackplateView {
        BackplateView {
            zoom: self.zoom as f32,
            centre: self.centre.map(|c| c as f32),
            mirrored: self.mirrored,
        }
    }
}

/// Draws an appearance within `settings`.
pub fn draw_appearance(rng: &mut ChaCha8Rng, settings: &AppearanceSettings) -> Appearance {
    let environment = rng.random_range(0..settings.environment_count.max(1));
    let environment_rotation_deg = rng.random_range(0.0..360.0);
    let exposure = (rng.random_range(EXPOSURE_RANGE[0].ln()..EXPOSURE_RANGE[1].ln())).exp();
    let skin_tone_position = rng.random_range(0.0..(SKIN_TONES.len() - 1) as f64);
    let (i, t) = (
        skin_tone_position.floor() as usize,
        skin_tone_position.fract(),
    );
    let skin_tone =
        std::array::from_fn(|c| SKIN_TONES[i][c] * (1.0 - t) + SKIN_TONES[i + 1][c] * t);
    let roughness = rng.random_range(ROUGHNESS_RANGE[0]..ROUGHNESS_RANGE[1]);

    let use_photo = rng.random::<f64>() < settings.background_probability;
    let photo = rng.random::<f64>();
    let background = BackgroundChoice {
        index: (photo * settings.background_count as f64) as usize,
        zoom: rng.random_range(1.0..1.5),
        centre: [rng.random(), rng.random()],
        mirrored: rng.random(),
    };
    let background = (use_photo && settings.background_count > 0).then_some(background);
    let outfit = draw_outfit(rng);
    let bald = rng.random::<f64>() < 0.08;
    let hairline_m = rng.random_range(0.09..0.12);
    let hair_fabric = draw_fabric(rng, &HAIR_COLOURS, [0.0, 0.0, 0.0, 1.0], [0.5, 0.7]);
    let hair = Garment {
        kind: "hair".into(),
        region: region(&[("hairline_m", hairline_m)]),
        fabric: hair_fabric,
    };
    let mut outfit = settings.clothing.then_some(outfit);
    let mut worn_hair = (!bald).then(|| hair.clone());
    // After every draw of the painted look, so `garments = "painted"` keeps its bytes.
    let wardrobe = settings
        .wardrobe
        .map(|mix| draw_wardrobe(rng, mix, &mut outfit, &mut worn_hair, &hair));
    Appearance {
        environment,
        environment_rotation_deg,
        exposure,
        skin_tone_position,
        skin_tone,
        roughness,
        background,
        outfit,
        hair: worn_hair,
        wardrobe,
    }
}

impl Appearance {
    /// The outfit and hair as the renderer paints them; `None` when there is neither.
    pub fn clothing(&self) -> Option<Clothing> {
        if self.outfit.is_none() && self.hair.is_none() {
            return None;
        }
        let mut clothing = self
            .outfit
            .as_ref()
            .map(outfit_clothing)
            .unwrap_or_default();
        clothing.hair = self.hair.as_ref().map(|h| Hair {
            hairline_m: limit(h, "hairline_m"),
            fabric: fabric(&h.fabric),
        });
        Some(clothing)
    }
}

/// The factor on the environment's light for a frame with a photograph behind the body: half
/// white, half the photograph's mean colour at unit luminance, so the body takes the colour cast
/// of the scene around it without changing brightness. White without a photograph.
pub fn light_tint(backplate: Option<&Backplate>) -> [f64; 3] {
    let Some(plate) = backplate else {
        return [1.0; 3];
    };
    let mean = plate.mean_linear.map(f64::from);
    let luminance = 0.2126 * mean[0] + 0.7152 * mean[1] + 0.0722 * mean[2];
    if luminance <= 1e-6 {
        return [1.0; 3];
    }
    mean.map(|c| 0.5 + 0.5 * c / luminance)
}

fn draw_outfit(rng: &mut ChaCha8Rng) -> Outfit {
    // Top: short sleeves a little more often than long.
    let long_sleeves = rng.random::<f64>() < 0.45;
    let short_end = rng.random_range(0.3..0.65);
    let long_end = rng.random_range(1.85..2.0);
    let hem = rng.random_range(0.02..0.2);
    let scoop = rng.random::<f64>() < 0.3;
    let neck_radius_m = rng.random_range(0.075..0.1);
    let drop = rng.random_range(0.0..1.0);
    let neck_drop_m = if scoop {
        0.03 + 0.05 * drop
    } else {
        0.01 * drop
    };
    let top_fabric = draw_fabric(rng, &TOP_COLOURS, [0.45, 0.25, 0.15, 0.15], [0.75, 0.95]);
    let top = Garment {
        kind: if long_sleeves {
            "long_sleeve_top"
        } else {
            "short_sleeve_top"
        }
        .into(),
        region: region(&[
            ("hem", hem),
            (
                "sleeve_end",
                if long_sleeves { long_end } else { short_end },
            ),
            ("neck_radius_m", neck_radius_m),
            ("neck_drop_m", neck_drop_m),
        ]),
        fabric: top_fabric,
    };

    // Bottom: trousers, shorts or a skirt; the hem range depends on the type.
    let kind = rng.random::<f64>();
    let (bottom_kind, hem_range) = if kind < 0.55 {
        ("trousers", [1.85, 1.97])
    } else if kind < 0.8 {
        ("shorts", [0.4, 0.75])
    } else {
        ("skirt", [0.45, 1.3])
    };
    let waist = rng.random_range(0.12..0.3);
    let leg_hem = hem_range[0] + (hem_range[1] - hem_range[0]) * rng.random::<f64>();
    let bottom = Garment {
        kind: bottom_kind.into(),
        region: region(&[("waist", waist), ("hem", leg_hem)]),
        fabric: draw_fabric(rng, &BOTTOM_COLOURS, [0.55, 0.05, 0.1, 0.3], [0.7, 0.95]),
    };

    // Shoes on nine bodies in ten, from high-tops to low shoes.
    let shod = rng.random::<f64>() < 0.9;
    let shoe_top = rng.random_range(1.8..2.3);
    let shoe_fabric = draw_fabric(rng, &SHOE_COLOURS, [0.8, 0.0, 0.0, 0.2], [0.35, 0.7]);
    let shoes = shod.then(|| Garment {
        kind: "shoes".into(),
        region: region(&[("top", shoe_top)]),
        fabric: shoe_fabric,
    });
    Outfit { top, bottom, shoes }
}

fn region(entries: &[(&str, f64)]) -> std::collections::BTreeMap<String, f64> {
    entries.iter().map(|&(k, v)| (k.to_string(), v)).collect()
}

/// A fabric: a palette colour with a little jitter, a pattern by `weights` (solid, stripes,
/// checks, noise), an accent colour and period suited to the pattern, roughness in `roughness`.
/// Always draws the same count of numbers.
fn draw_fabric(
    rng: &mut ChaCha8Rng,
    palette: &[[u8; 3]],
    weights: [f64; 4],
    roughness: [f64; 2],
) -> FabricRecord {
    let base_entry = palette[rng.random_range(0..palette.len())];
    let base = jittered(rng, base_entry);
    let accent_entry = palette[rng.random_range(0..palette.len())];
    let accent_colour = jittered(rng, accent_entry);
    let contrast =
        [[245, 245, 242], [20, 20, 22]][rng.random_range(0..2)].map(|c: u8| srgb_to_linear(c));
    let shade = rng.random_range(0.45..0.75);
    let choice = rng.random::<f64>() * weights.iter().sum::<f64>();
    let across = rng.random::<f64>() < 0.7;
    let accent_fraction = rng.random_range(0.2..0.5);
    let seed = rng.random::<u32>() >> 8;
    let period_unit = rng.random::<f64>();
    let rough = rng.random_range(roughness[0]..roughness[1]);
    let contrasting = rng.random::<f64>() < 0.5;
    let mut cumulative = 0.0;
    let kind = weights
        .iter()
        .position(|w| {
            cumulative += w;
            choice < cumulative
        })
        .unwrap_or(0);
    let lerp = |range: [f64; 2]| range[0] + (range[1] - range[0]) * period_unit;
    let pattern_accent = if contrasting { contrast } else { accent_colour };
    let (pattern, parameter, accent, period_m) = match kind {
        1 => (
            if across {
                "stripes_across"
            } else {
                "stripes_along"
            },
            accent_fraction,
            pattern_accent,
            lerp([0.015, 0.08]),
        ),
        2 => ("checks", 0.0, pattern_accent, lerp([0.02, 0.1])),
        // Melange: the same colour, darker, in smooth blotches.
        3 => (
            "noise",
            f64::from(seed),
            base.map(|c| c * shade),
            lerp([0.08, 0.3]),
        ),
        _ => ("solid", 0.0, base, 0.2),
    };
    FabricRecord {
        colour: base,
        accent,
        pattern: pattern.into(),
        pattern_parameter: parameter,
        period_m,
        roughness: rough,
    }
}

/// A palette colour in linear RGB, scaled by a random brightness and per-channel tint of a few
/// percent, clamped to [0, 1].
fn jittered(rng: &mut ChaCha8Rng, srgb: [u8; 3]) -> [f64; 3] {
    let brightness = rng.random_range(0.85..1.15);
    let tint: [f64; 3] = std::array::from_fn(|_| rng.random_range(0.94..1.06));
    std::array::from_fn(|k| (srgb_to_linear(srgb[k]) * brightness * tint[k]).clamp(0.0, 1.0))
}

/// A recorded fabric as the renderer paints it.
fn fabric(record: &FabricRecord) -> Fabric {
    let pattern = match record.pattern.as_str() {
        "stripes_across" | "stripes_along" => Pattern::Stripes {
            across: record.pattern == "stripes_across",
            accent_fraction: record.pattern_parameter as f32,
        },
        "checks" => Pattern::Checks,
        "noise" => Pattern::Noise {
            seed: record.pattern_parameter as u32,
        },
        _ => Pattern::Solid,
    };
    Fabric {
        base: record.colour.map(|c| c as f32),
        accent: record.accent.map(|c| c as f32),
        pattern,
        period_m: record.period_m as f32,
        roughness: record.roughness as f32,
    }
}

/// A region limit of `garment` (0 when the garment has no such limit).
fn limit(garment: &Garment, key: &str) -> f32 {
    garment.region.get(key).copied().unwrap_or_default() as f32
}

/// The outfit as the renderer paints it.
fn outfit_clothing(outfit: &Outfit) -> Clothing {
    Clothing {
        top: Some(Top {
            hem: limit(&outfit.top, "hem"),
            sleeve_end: limit(&outfit.top, "sleeve_end"),
            neck_radius_m: limit(&outfit.top, "neck_radius_m"),
            neck_drop_m: limit(&outfit.top, "neck_drop_m"),
            fabric: fabric(&outfit.top.fabric),
        }),
        bottom: Some(Bottom {
            waist: limit(&outfit.bottom, "waist"),
            hem: limit(&outfit.bottom, "hem"),
            fabric: fabric(&outfit.bottom.fabric),
        }),
        shoes: outfit.shoes.as_ref().map(|s| Shoes {
            top: limit(s, "top"),
            fabric: fabric(&s.fabric),
        }),
        hair: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use pdhuman_format::record::{GARMENT_TYPES, PATTERNS};
    use rand::SeedableRng;

    const SETTINGS: AppearanceSettings = AppearanceSettings {
        environment_count: 3,
        background_count: 0,
        background_probability: 1.0,
        clothing: true,
        wardrobe: None,
    };

    fn draws(settings: &AppearanceSettings, n: usize) -> Vec<Appearance> {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        (0..n)
            .map(|_| draw_appearance(&mut rng, settings))
            .collect()
    }

    #[test]
    fn draws_stay_in_range_and_span_light_to_dark() {
        let draws = draws(&SETTINGS, 2000);
        assert!(draws.iter().all(|a| a.environment < 3));
        assert!((0..3).all(|e| draws.iter().any(|a| a.environment == e)));
        assert!(
            draws
                .iter()
                .all(|a| (EXPOSURE_RANGE[0]..EXPOSURE_RANGE[1]).contains(&a.exposure))
        );
        let luminance = |a: &Appearance| a.skin_tone.iter().sum::<f64>();
        let lightest = draws.iter().map(luminance).fold(0.0, f64::max);
        let darkest = draws.iter().map(luminance).fold(f64::INFINITY, f64::min);
        // Within 10% of the palette's ends.
        assert!(lightest > 0.9 * SKIN_TONES[0].iter().sum::<f64>());
        assert!(darkest < 1.2 * SKIN_TONES[5].iter().sum::<f64>());
        assert!(draws.iter().all(|a| a.background.is_none()));
    }

    #[test]
    fn outfits_use_every_type_and_pattern_with_valid_fabrics() {
        let draws = draws(&SETTINGS, 2000);
        let garments: Vec<&Garment> = draws
            .iter()
            .flat_map(|a| a.outfit.as_ref().unwrap().garments())
            .collect();
        for kind in GARMENT_TYPES {
            assert!(
                garments.iter().any(|g| g.kind == kind),
                "{kind} never drawn"
            );
        }
        for pattern in PATTERNS {
            assert!(
                garments.iter().any(|g| g.fabric.pattern == pattern),
                "{pattern} never drawn"
            );
        }
        for g in &garments {
            let f = &g.fabric;
            assert!(
                f.colour
                    .iter()
                    .chain(&f.accent)
                    .all(|c| (0.0..=1.0).contains(c)),
                "{g:?}"
            );
            assert!(
                f.period_m > 0.0 && (0.0..=1.0).contains(&f.roughness),
                "{g:?}"
            );
        }
        // Region limits keep to the documented ranges for each type.
        for a in &draws {
            let outfit = a.outfit.as_ref().unwrap();
            let sleeve = outfit.top.region["sleeve_end"];
            match outfit.top.kind.as_str() {
                "short_sleeve_top" => assert!((0.3..0.65).contains(&sleeve)),
                _ => assert!((1.85..2.0).contains(&sleeve)),
            }
            let hem = outfit.bottom.region["hem"];
            let range = match outfit.bottom.kind.as_str() {
                "trousers" => 1.85..1.97,
                "shorts" => 0.4..0.75,
                _ => 0.45..1.3,
            };
            assert!(range.contains(&hem), "{outfit:?}");
        }
        let shod = draws
            .iter()
            .filter(|a| a.outfit.as_ref().unwrap().shoes.is_some())
            .count();
        assert!((1700..1900).contains(&shod), "{shod} of 2000 wear shoes");
    }

    /// Settings change only what they govern: the same stream gives the same skin, light and
    /// (when worn) the same outfit with clothing off or photographs on.
    #[test]
    fn settings_do_not_shift_the_stream() {
        let dressed = draws(&SETTINGS, 50);
        let bare = draws(
            &AppearanceSettings {
                clothing: false,
                ..SETTINGS
            },
            50,
        );
        let photos = draws(
            &AppearanceSettings {
                background_count: 4,
                background_probability: 0.5,
                ..SETTINGS
            },
            50,
        );
        for ((d, b), p) in dressed.iter().zip(&bare).zip(&photos) {
            assert!(b.outfit.is_none());
            assert_eq!(
                (d.skin_tone, d.exposure, d.environment),
                (b.skin_tone, b.exposure, b.environment)
            );
            assert_eq!((&d.outfit, d.skin_tone), (&p.outfit, p.skin_tone));
        }
        let with_photo: Vec<_> = photos.iter().filter_map(|p| p.background).collect();
        assert!(
            with_photo.len() > 10 && with_photo.len() < 40,
            "{}",
            with_photo.len()
        );
        assert!(
            with_photo
                .iter()
                .all(|b| b.index < 4 && (1.0..1.5).contains(&b.zoom))
        );
    }

    #[test]
    fn the_rendered_outfit_carries_the_drawn_values() {
        let a = &draws(&SETTINGS, 1)[0];
        let outfit = a.outfit.as_ref().unwrap();
        let clothing = a.clothing().unwrap();
        let top = clothing.top.unwrap();
        assert_eq!(top.sleeve_end, outfit.top.region["sleeve_end"] as f32);
        assert_eq!(top.fabric.base, outfit.top.fabric.colour.map(|c| c as f32));
        assert_eq!(
            clothing.bottom.unwrap().hem,
            outfit.bottom.region["hem"] as f32
        );
        assert_eq!(clothing.shoes.is_some(), outfit.shoes.is_some());
    }

    #[test]
    fn light_tint_keeps_luminance_and_takes_half_the_colour_cast() {
        assert_eq!(light_tint(None), [1.0; 3]);
        let plate = Backplate {
            width: 1,
            height: 1,
            rgba: vec![0; 4],
            mean_linear: [0.4, 0.2, 0.1],
        };
        let tint = light_tint(Some(&plate));
        let luminance = 0.2126 * tint[0] + 0.7152 * tint[1] + 0.0722 * tint[2];
        assert!((luminance - 1.0).abs() < 1e-12, "{tint:?}");
        assert!(tint[0] > tint[1] && tint[1] > tint[2]);
        let lum = 0.2126 * 0.4 + 0.7152 * 0.2 + 0.0722 * 0.1;
        assert!((tint[0] - (0.5 + 0.5 * 0.4 / lum)).abs() < 1e-6);
        let black = Backplate {
            mean_linear: [0.0; 3],
            ..plate
        };
        assert_eq!(light_tint(Some(&black)), [1.0; 3]);
    }
}
