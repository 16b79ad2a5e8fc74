//! The sRGB transfer curve (IEC 61966-2-1) between 8-bit encoded values and linear light: the one
//! curve of the CPU code that averages, blends or encodes colours the way the sRGB render target
//! and textures do (FXAA, the quality measures, pattern tiles, backplates, the generator's colours).

use std::sync::OnceLock;

/// The linear-light value of an 8-bit sRGB-encoded one.
pub fn srgb_to_linear(v: u8) -> f64 {
    let e = f64::from(v) / 255.0;
    if e <= 0.04045 {
        e / 12.92
    } else {
        ((e + 0.055) / 1.055).powf(2.4)
    }
}

/// The luminance Y of a linear-light sRGB colour (Rec. 709 primaries, D65).
pub fn luminance(linear: [f64; 3]) -> f64 {
    0.2126 * linear[0] + 0.7152 * linear[1] + 0.0722 * linear[2]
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

/// [`linear_to_srgb`] of an f32, exactly (`linear_to_srgb_f32(x) == linear_to_srgb(f64::from(x))`
/// for every f32, NaN included), by a search of the 255 smallest f32s at which the encoding
/// steps up instead of a `powf` per value: the pattern tiles encode 65,536 values a frame, 1.2 ms
/// through `powf` and 0.2 ms through the table.
pub fn linear_to_srgb_f32(l: f32) -> u8 {
    // Every comparison with NaN is false, so NaN encodes to 0, as in linear_to_srgb.
    step_ups().partition_point(|&step| l >= step) as u8
}

/// `steps[k]` is the smallest f32 whose encoding is above k. The encoding of an f32 input does not
/// decrease with it (the curve is increasing, adjacent f32s lie about 2^-24 apart relatively,
/// far more than powf's f64 error, and rounding is monotonic), so a bisection over the ordered bit
/// patterns of the non-negative f32s finds each step exactly.
fn step_ups() -> &'static [f32; 255] {
    static STEPS: OnceLock<[f32; 255]> = OnceLock::new();
    STEPS.get_or_init(|| {
        let encode = |bits: u32| linear_to_srgb(f64::from(f32::from_bits(bits)));
        std::array::from_fn(|k| {
            // Invariant: encode(lo) <= k < encode(hi); 0.0 encodes to 0 and 1.0 to 255.
            let (mut lo, mut hi) = (0u32, 1.0f32.to_bits());
            while hi - lo > 1 {
                let mid = lo + (hi - lo) / 2;
                if usize::from(encode(mid)) > k {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            f32::from_bits(hi)
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Against linear_to_srgb on every f32 within 2^12 ulps of each step, a stride through all of
    /// [0, 1], and the values outside it.
    #[test]
    fn the_f32_encoding_is_the_f64_curves_exactly() {
        let check = |x: f32| {
            assert_eq!(
                linear_to_srgb_f32(x),
                linear_to_srgb(f64::from(x)),
                "{x:e} (bits {:#x})",
                x.to_bits()
            );
        };
        for step in step_ups() {
            let bits = step.to_bits();
            for b in bits - 4096..=bits + 4096 {
                check(f32::from_bits(b));
            }
        }
        for bits in (0..=1.0f32.to_bits()).step_by(251) {
            check(f32::from_bits(bits));
        }
        for x in [
            -0.0,
            -1e-30,
            -0.5,
            1.0,
            1.0 + f32::EPSILON,
            2.0,
            f32::MAX,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
            f32::MIN_POSITIVE,
            f32::from_bits(1),
        ] {
            check(x);
        }
    }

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
