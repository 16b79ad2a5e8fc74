//! The exposure each environment map is shown at, derived from its own light, so that a body
//! reads about as bright under a night street as under a sunlit interior (docs/SCENES.md,
//! Exposure).
//!
//! The statistic is the diffuse light a body's side receives: the irradiance the map's SH (the
//! shader's own diffuse term) gives a vertical surface, taken over every horizontal facing, and
//! its median, not its mean. A sun or a window lights one side of the body; the mean over facings
//! counts it everywhere (the low sun of `sunrise.exr` makes its mean 2.2 times its median), while
//! the median follows the side a camera at a random azimuth most often sees. The horizontal plane is what the environment's random
//! rotation about the vertical leaves unchanged, so the figure holds for every rotation.

use std::f64::consts::{PI, TAU};

use super::EnvironmentMap;
use super::sh::irradiance;
use crate::srgb::luminance;

/// What the calibrated exposure makes of the map's median horizontal irradiance E: the radiance
/// E / pi that a white diffuse surface reflects, times the exposure, is this. It is the
/// photographer's rule of exposing for middle grey: an 18 % grey surface facing that way leaves
/// the shader's ACES curve at 0.18, display middle grey (sRGB 118 of 255).
pub const EXPOSURE_KEY: f64 = 0.723;

/// The calibrated exposure's bounds: a map whose horizon gives no light at all (an all-black
/// map) takes the upper one rather than an infinite exposure.
pub const CALIBRATED_EXPOSURE_RANGE: [f64; 2] = [1.0 / 64.0, 64.0];

/// Horizontal facings the median is taken over.
const FACINGS: usize = 360;

impl EnvironmentMap {
    /// The exposure that brings this map's median horizontal irradiance to [`EXPOSURE_KEY`]
    /// (module doc), within [`CALIBRATED_EXPOSURE_RANGE`]. Samples vary their exposure around it.
    pub fn calibrated_exposure(&self) -> f64 {
        let mut radiance = facing_radiance(&self.irradiance_sh());
        radiance.sort_by(f64::total_cmp);
        let median = 0.5 * (radiance[FACINGS / 2 - 1] + radiance[FACINGS / 2]);
        let [low, high] = CALIBRATED_EXPOSURE_RANGE;
        if median > 0.0 {
            (EXPOSURE_KEY / median).clamp(low, high)
        } else {
            high
        }
    }
}

/// Per horizontal facing, one a degree, the luminance of the radiance E / pi a white diffuse
/// surface facing that way reflects under the irradiance `sh` (clamped at 0 per channel, as the
/// shader clamps its reconstruction).
fn facing_radiance(sh: &[[f32; 3]; 9]) -> Vec<f64> {
    (0..FACINGS)
        .map(|i| {
            let azimuth = TAU * i as f64 / FACINGS as f64;
            let e = irradiance(sh, [azimuth.sin(), 0.0, -azimuth.cos()]).map(|c| c.max(0.0));
            luminance(e) / PI
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_key_puts_an_18_percent_grey_at_display_middle_grey() {
        // Narkowicz's ACES fit as render.wgsl's tone_map applies it.
        let aces = |x: f64| x * (2.51 * x + 0.03) / (x * (2.43 * x + 0.59) + 0.14);
        let grey = aces(0.18 * EXPOSURE_KEY);
        assert!((grey - 0.18).abs() < 5e-4, "{grey}");
    }

    #[test]
    fn a_uniform_sky_is_exposed_to_the_key_and_scales_inversely_with_its_radiance() {
        // Uniform radiance L gives E = pi L on every surface: exposure = KEY / L.
        for l in [0.05_f32, 1.0, 7.5] {
            let map = EnvironmentMap::from_fn(256, 128, |_| [l; 3]);
            let exposure = map.calibrated_exposure();
            let expected = EXPOSURE_KEY / f64::from(l);
            assert!(
                (exposure - expected).abs() < 1e-3 * expected,
                "radiance {l}: exposure {exposure}, expected {expected}"
            );
        }
    }

    #[test]
    fn exposure_follows_luminance_not_the_channels_alone() {
        // Pure green weighs 0.7152 of white's luminance, pure blue 0.0722.
        let green = EnvironmentMap::from_fn(256, 128, |_| [0.0, 1.0, 0.0]).calibrated_exposure();
        let blue = EnvironmentMap::from_fn(256, 128, |_| [0.0, 0.0, 1.0]).calibrated_exposure();
        assert!(
            (green - EXPOSURE_KEY / 0.7152).abs() < 1e-3 * green,
            "{green}"
        );
        assert!((blue - EXPOSURE_KEY / 0.0722).abs() < 1e-3 * blue, "{blue}");
    }

    #[test]
    fn a_sun_on_one_side_counts_for_its_side_only() {
        // A dim sky and a small sun on the horizon along +X, carrying most of the light: the mean
        // horizontal irradiance is several times what most facings receive, so an exposure
        // from the mean would leave most of the body dark; the median's is well above it.
        let sun_along_x = |d: [f32; 3]| if d[0] > 0.995 { [400.0; 3] } else { [0.2; 3] };
        let map = EnvironmentMap::from_fn(512, 256, sun_along_x);
        let radiance = facing_radiance(&map.irradiance_sh());
        let mean_radiance = radiance.iter().sum::<f64>() / FACINGS as f64;
        let from_mean = EXPOSURE_KEY / mean_radiance;
        let calibrated = map.calibrated_exposure();
        assert!(
            calibrated > 2.0 * from_mean,
            "median's exposure {calibrated} against the mean's {from_mean}"
        );
    }

    #[test]
    fn a_black_map_takes_the_largest_exposure() {
        let black = EnvironmentMap::from_fn(64, 32, |_| [0.0; 3]);
        assert_eq!(black.calibrated_exposure(), CALIBRATED_EXPOSURE_RANGE[1]);
        let bright = EnvironmentMap::from_fn(64, 32, |_| [1e6; 3]);
        assert_eq!(bright.calibrated_exposure(), CALIBRATED_EXPOSURE_RANGE[0]);
    }
}
