//! How a sample looks: environment, its rotation and exposure, skin tone and roughness.
//!
//! Drawn from the sample's own stream after its camera, so appearance is as reproducible as the
//! geometry.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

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

/// Exposure range (linear factor), drawn log-uniformly.
pub const EXPOSURE_RANGE: [f64; 2] = [0.6, 1.6];
/// Skin roughness range.
pub const ROUGHNESS_RANGE: [f64; 2] = [0.35, 0.7];

/// One sample's appearance.
#[derive(Debug, Clone, PartialEq)]
pub struct Appearance {
    pub environment: usize,
    pub environment_rotation_deg: f64,
    pub exposure: f64,
    pub skin_tone: [f64; 3],
    pub roughness: f64,
}

/// Draws an appearance given the number of environments available.
pub fn draw_appearance(rng: &mut ChaCha8Rng, environment_count: usize) -> Appearance {
    let environment = rng.random_range(0..environment_count.max(1));
    let environment_rotation_deg = rng.random_range(0.0..360.0);
    let exposure = (rng.random_range(EXPOSURE_RANGE[0].ln()..EXPOSURE_RANGE[1].ln())).exp();
    let position = rng.random_range(0.0..(SKIN_TONES.len() - 1) as f64);
    let (i, t) = (position.floor() as usize, position.fract());
    let skin_tone = std::array::from_fn(|c| SKIN_TONES[i][c] * (1.0 - t) + SKIN_TONES[i + 1][c] * t);
    let roughness = rng.random_range(ROUGHNESS_RANGE[0]..ROUGHNESS_RANGE[1]);
    Appearance { environment, environment_rotation_deg, exposure, skin_tone, roughness }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn draws_stay_in_range_and_span_light_to_dark() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let draws: Vec<Appearance> = (0..2000).map(|_| draw_appearance(&mut rng, 3)).collect();
        assert!(draws.iter().all(|a| a.environment < 3));
        assert!((0..3).all(|e| draws.iter().any(|a| a.environment == e)));
        assert!(draws.iter().all(|a| (EXPOSURE_RANGE[0]..EXPOSURE_RANGE[1]).contains(&a.exposure)));
        let luminance = |a: &Appearance| a.skin_tone.iter().sum::<f64>();
        let lightest = draws.iter().map(luminance).fold(0.0, f64::max);
        let darkest = draws.iter().map(luminance).fold(f64::INFINITY, f64::min);
        // Within 10% of the palette's ends.
        assert!(lightest > 0.9 * SKIN_TONES[0].iter().sum::<f64>());
        assert!(darkest < 1.2 * SKIN_TONES[5].iter().sum::<f64>());
    }
}
