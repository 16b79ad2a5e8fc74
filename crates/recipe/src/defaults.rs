//! The built-in values of every key: the paper's PDHuman recipe (`manifests/pdhuman.toml` spells
//! them out, and the crate README's table lists them).

use pdhuman_body::Gender;
use pdhuman_camera::CameraRanges;
use pdhuman_render::Antialiasing;

use crate::spec::{
    AppearanceSpec, Backgrounds, BodySource, BodySpec, CameraSpec, Environments, ImageSpec,
    RgbFormat, SplitSpec, Splits,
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
            backgrounds: Backgrounds::None,
            background_probability: 1.0,
        }
    }
}
