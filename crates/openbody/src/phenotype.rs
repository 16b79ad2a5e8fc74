//! Anny's phenotype parameters and the blend-shape coefficients they produce.
//!
//! Each phenotype variable has a piecewise-linear "hat" weight per anchor (age: newborn, baby, child,
//! young, old; gender: male, female; ...). A phenotype blend shape is tagged with one anchor of some
//! variables (its mask), and its coefficient is the product of those anchors' weights.

/// The six phenotype values of the default `anny.Anny()` model, each in [0, 1].
///
/// Race stays at Anny's default (1/3 each), cup size and firmness at 0.5, as in `anny.Anny()`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Phenotype {
    /// 0 = male, 1 = female.
    pub gender: f64,
    /// 0 = baby, 1/3 = child, 2/3 = young, 1 = old (adults of 18-64 years are 0.77-0.83).
    pub age: f64,
    pub muscle: f64,
    pub weight: f64,
    pub height: f64,
    pub proportions: f64,
}

impl Phenotype {
    /// Anny's neutral body: every value 0.5.
    pub const NEUTRAL: Self = Self {
        gender: 0.5,
        age: 0.5,
        muscle: 0.5,
        weight: 0.5,
        height: 0.5,
        proportions: 0.5,
    };

    /// The values in Anny's label order (gender, age, muscle, weight, height, proportions).
    pub fn to_array(self) -> [f64; 6] {
        [
            self.gender,
            self.age,
            self.muscle,
            self.weight,
            self.height,
            self.proportions,
        ]
    }

    pub fn from_array(values: [f64; 6]) -> Self {
        let [gender, age, muscle, weight, height, proportions] = values;
        Self {
            gender,
            age,
            muscle,
            weight,
            height,
            proportions,
        }
    }

    pub const LABELS: [&'static str; 6] =
        ["gender", "age", "muscle", "weight", "height", "proportions"];

    /// Each value must lie in [0, 1]: Anny clamps out-of-range values, which would silently change the
    /// meaning of a request, so they are refused instead.
    pub fn validate(&self) -> Result<(), crate::OpenBodyError> {
        for (name, value) in Self::LABELS.into_iter().zip(self.to_array()) {
            if !(0.0..=1.0).contains(&value) {
                return Err(crate::OpenBodyError::Phenotype {
                    name,
                    expected: "a value in [0, 1]".into(),
                    found: value.to_string(),
                });
            }
        }
        Ok(())
    }
}

/// The 26 anchors ("variations") of all phenotype variables, in Anny's order.
#[rustfmt::skip]
pub const VARIATIONS: [&str; 26] = [
    "african", "asian", "caucasian",
    "male", "female",
    "newborn", "baby", "child", "young", "old",
    "minmuscle", "averagemuscle", "maxmuscle",
    "minweight", "averageweight", "maxweight",
    "minheight", "maxheight",
    "idealproportions", "uncommonproportions",
    "mincup", "averagecup", "maxcup",
    "minfirmness", "averagefirmness", "maxfirmness",
];

/// Index ranges of each variable's anchors in [`VARIATIONS`].
pub const RACE: std::ops::Range<usize> = 0..3;
pub const GENDER: std::ops::Range<usize> = 3..5;
pub const AGE: std::ops::Range<usize> = 5..10;
pub const MUSCLE: std::ops::Range<usize> = 10..13;
pub const WEIGHT: std::ops::Range<usize> = 13..16;
pub const HEIGHT: std::ops::Range<usize> = 16..18;
pub const PROPORTIONS: std::ops::Range<usize> = 18..20;
pub const CUPSIZE: std::ops::Range<usize> = 20..23;
pub const FIRMNESS: std::ops::Range<usize> = 23..26;

/// Anny's age anchors, `linspace(-1/3, 1, 5)`: age 0 is the baby, and the newborn needs age < 0, which
/// [`Phenotype::validate`] excludes; so the newborn shapes always have coefficient 0 here.
pub fn age_anchors() -> [f64; 5] {
    let step = (1.0 - (-1.0 / 3.0)) / 4.0;
    let start = -1.0 / 3.0;
    [
        start,
        start + step,
        start + 2.0 * step,
        start + 3.0 * step,
        1.0,
    ]
}

/// Hat-function weights of `value` over increasing `anchors` (Anny's `linear_interpolation_coefficients`
/// without extrapolation): two neighbouring anchors share the weight, all others get 0.
pub fn hat_weights(value: f64, anchors: &[f64]) -> Vec<f64> {
    let n = anchors.len();
    let value = value.clamp(anchors[0], anchors[n - 1]);
    // searchsorted(side="left"): the first anchor >= value, clamped to 1..n-1.
    let idx = anchors
        .iter()
        .position(|&a| a >= value)
        .unwrap_or(n)
        .clamp(1, n - 1);
    let (lo, hi) = (anchors[idx - 1], anchors[idx]);
    let alpha = (value - lo) / (hi - lo);
    let mut weights = vec![0.0; n];
    weights[idx - 1] = 1.0 - alpha;
    weights[idx] = alpha;
    weights
}

fn linspace_01(n: usize) -> Vec<f64> {
    (0..n).map(|i| i as f64 / (n - 1) as f64).collect()
}

/// The weight of every variation for `phenotype`.
pub fn variation_weights(phenotype: &Phenotype) -> [f64; 26] {
    let mut weights = [0.0; 26];
    let mut set =
        |range: std::ops::Range<usize>, values: Vec<f64>| weights[range].copy_from_slice(&values);
    // Race at its default 0.5 each, normalised by the sum as Anny does (= 1/3 each).
    set(RACE, vec![0.5 / 1.5; 3]);
    set(GENDER, hat_weights(phenotype.gender, &linspace_01(2)));
    set(AGE, hat_weights(phenotype.age, &age_anchors()));
    set(MUSCLE, hat_weights(phenotype.muscle, &linspace_01(3)));
    set(WEIGHT, hat_weights(phenotype.weight, &linspace_01(3)));
    set(HEIGHT, hat_weights(phenotype.height, &linspace_01(2)));
    set(
        PROPORTIONS,
        hat_weights(phenotype.proportions, &linspace_01(2)),
    );
    set(CUPSIZE, hat_weights(0.5, &linspace_01(3)));
    set(FIRMNESS, hat_weights(0.5, &linspace_01(3)));
    weights
}

/// A shape's coefficient: the product of its mask's variation weights (mask sorted by index, as the
/// spec's product over all 26 entries visits them).
pub fn shape_coefficient(mask: &[usize], weights: &[f64; 26]) -> f64 {
    mask.iter().map(|&v| weights[v]).product()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hat_weights_interpolate_between_neighbours_and_clamp() {
        assert_eq!(hat_weights(0.25, &[0.0, 0.5, 1.0]), vec![0.5, 0.5, 0.0]);
        assert_eq!(hat_weights(0.5, &[0.0, 0.5, 1.0]), vec![0.0, 1.0, 0.0]);
        assert_eq!(hat_weights(1.7, &[0.0, 1.0]), vec![0.0, 1.0]);
        assert_eq!(hat_weights(-1.0, &[0.0, 1.0]), vec![1.0, 0.0]);
    }

    #[test]
    fn adult_age_mixes_young_and_old() {
        let w = variation_weights(&Phenotype {
            age: 0.8,
            ..Phenotype::NEUTRAL
        });
        // 0.8 lies between young (2/3) and old (1): weight of old = (0.8 - 2/3) / (1/3) = 0.4.
        assert!((w[AGE.start + 4] - 0.4).abs() < 1e-12 && (w[AGE.start + 3] - 0.6).abs() < 1e-12);
        assert_eq!(
            w[AGE.start], 0.0,
            "the newborn anchor is unreachable for age >= 0"
        );
        assert_eq!(w[GENDER], [0.5, 0.5]);
        assert_eq!(
            shape_coefficient(&[GENDER.start, AGE.start + 4], &w),
            0.5 * w[AGE.start + 4]
        );
    }

    #[test]
    fn validate_refuses_out_of_range_values() {
        assert!(Phenotype::NEUTRAL.validate().is_ok());
        let error = Phenotype {
            weight: 1.5,
            ..Phenotype::NEUTRAL
        }
        .validate()
        .unwrap_err();
        assert!(
            error.to_string().contains("weight") && error.to_string().contains("1.5"),
            "{error}"
        );
    }
}
