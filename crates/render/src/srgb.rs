//! The sRGB transfer curve (IEC 61966-2-1) between 8-bit encoded values and linear light: the one
//! curve of the CPU code that averages, blends or encodes colours the way the sRGB render target
//! and textures do (FXAA, the quality measures, pattern tiles, backplates, the generator's colours).

/// The linear-light value of an 8-bit sRGB-encoded one.
pub fn srgb_to_linear(v: u8) -> f64 {
    let e = f64::from(v) / 255.0;
    if e <= 0.04045 {
        e / 12.92
    } else {
        ((e + 0.055) / 1.055).powf(2.4)
    }
}

/// The nearest 8-bit sRGB encoding of linear-light value `l` (clamped to [0, 1]).
pub fn linear_to_srgb(l: f64) -> u8 {
    let e = if l <= 0.0031308 {
        12.92 * l
    } else {
        1.055 * l.powf(1.0 / 2.4) - 0.055
    };
    (255.0 * e.clamp(0.0, 1.0)).round() as u8
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_byte_survives_the_round_trip() {
        for v in 0..=255u8 {
            assert_eq!(linear_to_srgb(srgb_to_linear(v)), v);
        }
    }

    #[test]
    fn the_curve_meets_its_published_points() {
        assert_eq!(srgb_to_linear(0), 0.0);
        assert_eq!(srgb_to_linear(255), 1.0);
        assert_eq!(linear_to_srgb(0.0), 0);
        assert_eq!(linear_to_srgb(1.0), 255);
        // 50 % linear light encodes to 188 (0.7354 of full scale); 0.002 is on the linear toe
        // (12.92 x 0.002 x 255 = 6.6).
        assert_eq!(linear_to_srgb(0.5), 188);
        assert_eq!(linear_to_srgb(0.002), 7);
        // Out of range clamps.
        assert_eq!(linear_to_srgb(-0.1), 0);
        assert_eq!(linear_to_srgb(1.5), 255);
    }
}
