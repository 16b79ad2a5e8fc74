//! The sRGB transfer curve (IEC 61966-2-1) between 8-bit encoded values and linear light, for
//! the CPU code that averages or blends colours the way the sRGB render target does.

/// The linear-light value of an 8-bit sRGB-encoded one.
pub(crate) fn srgb_to_linear(v: u8) -> f64 {
    let e = f64::from(v) / 255.0;
    if e <= 0.04045 {
        e / 12.92
    } else {
        ((e + 0.055) / 1.055).powf(2.4)
    }
}

/// The nearest 8-bit sRGB encoding of linear-light value `l` (clamped to [0, 1]).
pub(crate) fn linear_to_srgb(l: f64) -> u8 {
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
        // 50 % linear light encodes to 188 (0.7354 of full scale).
        assert_eq!(linear_to_srgb(0.5), 188);
    }
}
