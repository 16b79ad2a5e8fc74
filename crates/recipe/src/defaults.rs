//! The built-in values of every key: the paper's PDHuman recipe (`manifests/pdhuman.toml` spells
//! them out, and the crate README's table lists them).

use pdhuman_body::Gender;
use pdhuman_camera::CameraRanges;
use pdhuman_render::Antialiasing;

use crate::spec::{
    AppearanceSpec, Backgrounds, BodySource, BodySpec, CameraSpec, Environments, GarmentStyle,
    ImageSpec, RgbFormat, SplitSpec, Splits, WardrobeMix, Weights,
};

impl Default for ImageSpec {
    fn default() -> Self {
        Self {
            width: 512,
            height: 512,
            rgb_format: RgbFormat::Png,
            jpeg_quality: 95,
            antialiasing: Antialiasing::Fxaa,
        }
    }
}

impl Default for CameraSpec {
    fn default() -> Self {
        Self {
            ranges: CameraRanges::default(),
            near_m: 0.01,
            min_visible_fraction: 0.6,
        }
    }
}

impl Default for BodySpec {
    fn default() -> Self {
        Self {
            model: BodySource::Open,
            betas_std: 1.0,
            betas_clip: 2.5,
            gender: Gender::Neutral,
        }
    }
}

impl Default for Splits {
    fn default() -> Self {
        Self {
            train: SplitSpec {
                count: 126_198,
                tau_min: 1.0,
                tau_max: 5.0,
                protocols: Vec::new(),
            },
            test: SplitSpec {
                count: 27_448,
                tau_min: 1.4,
                tau_max: 5.0,
                protocols: vec![1.4, 1.8, 2.2, 2.6, 3.0],
            },
        }
    }
}

impl Default for AppearanceSpec {
    fn default() -> Self {
        Self {
            environments: Environments::Default,
            clothing: true,
            garments: GarmentStyle::Geometry,
            wardrobe: WardrobeMix::default(),
            backgrounds: Backgrounds::None,
            background_probability: 1.0,
        }
    }
}

/// The default mix: everyday outfits, about two people in three in something that stands off the
/// body by more than a centimetre (loose tops, jackets, trousers, skirts), nine in ten with hair
/// and about seven in eight in shoes, as people photographed in the street are.
impl Default for WardrobeMix {
    fn default() -> Self {
        use pdhuman_wardrobe::{BottomKind as B, HairStyle as H, ShoeKind as S, TopKind as T};
        WardrobeMix {
            tops: Weights(vec![
                (T::TShirt, 0.35),
                (T::LongSleeve, 0.2),
                (T::LooseShirt, 0.25),
                (T::Jacket, 0.2),
            ]),
            bottoms: Weights(vec![
                (B::Trousers, 0.3),
                (B::Jeans, 0.25),
                (B::Shorts, 0.15),
                (B::Skirt, 0.15),
                (B::Dress, 0.15),
            ]),
            // In each kind's declaration order, as a written table is read back.
            hair: Weights(vec![
                (H::Bald, 0.1),
                (H::Short, 0.3),
                (H::Bob, 0.15),
                (H::Long, 0.2),
                (H::Ponytail, 0.15),
                (H::Bun, 0.1),
            ]),
            shoes: Weights(vec![
                (S::Barefoot, 0.13),
                (S::Sneakers, 0.6),
                (S::Boots, 0.27),
            ]),
        }
    }
}
