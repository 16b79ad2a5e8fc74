//! Sampling densities on a closed interval, as the recipe writes them: `[lo, hi]` is uniform (and
//! serialises exactly as that pair, so older recipes keep their identity); a table names a shape.
//! Shaped densities draw by inverse CDF from one uniform number, so a value always costs one
//! draw from the stream.

use rand::Rng;
use serde::{Deserialize, Serialize};

/// A density on a closed interval.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Density {
    /// `[min, max]`: uniform on the interval.
    Uniform([f64; 2]),
    /// A table `{ density = "...", ... }`: a shaped density, see [`Shape`].
    Shaped(Shape),
}

/// The non-uniform densities, written as a table whose `density` key names the family.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "density", rename_all = "snake_case", deny_unknown_fields)]
pub enum Shape {
    /// `p(x) ∝ ((x - min) / (max - min))^exponent` on `range = [min, max]`, `exponent > -1`:
    /// 0 is uniform, 2 puts three quarters of the draws in the upper half. Quantile
    /// `min + (max - min) u^(1 / (exponent + 1))`.
    Power { range: [f64; 2], exponent: f64 },
    /// A density through `points = [[x, weight], ...]`, linear between them and zero outside
    /// `[x_first, x_last]`: x strictly increasing, weights >= 0 and not all zero (they need not
    /// be normalised).
    PiecewiseLinear { points: Vec<[f64; 2]> },
}

/// Why a density is unusable; the sampler adds the recipe key.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct DensityFault {
    pub expected: &'static str,
    pub found: String,
}

impl Density {
    /// The interval outside which the density is zero.
    pub fn support(&self) -> [f64; 2] {
        match self {
            Density::Uniform(range) | Density::Shaped(Shape::Power { range, .. }) => *range,
            Density::Shaped(Shape::PiecewiseLinear { points }) => match points.as_slice() {
                [first, .., last] => [first[0], last[0]],
                [only] => [only[0], only[0]],
                [] => [f64::NAN, f64::NAN],
            },
        }
    }

    /// One draw. The uniform density draws exactly as `rng.random_range(min..=max)` always has,
    /// so recipes written with pairs keep their streams; shaped ones take one `f64` in [0, 1)
    /// and invert their CDF.
    pub fn sample(&self, rng: &mut impl Rng) -> f64 {
        match self {
            Density::Uniform([lo, hi]) => rng.random_range(*lo..=*hi),
            Density::Shaped(shape) => shape.quantile(rng.random::<f64>()),
        }
    }

    /// The normalised density at `x` (for plots beside a histogram).
    pub fn pdf(&self, x: f64) -> f64 {
        let [lo, hi] = self.support();
        if !(lo..=hi).contains(&x) {
            return 0.0;
        }
        match self {
            Density::Uniform(_) => 1.0 / (hi - lo),
            Density::Shaped(Shape::Power { exponent, .. }) => {
                (exponent + 1.0) * ((x - lo) / (hi - lo)).powf(*exponent) / (hi - lo)
            }
            Density::Shaped(Shape::PiecewiseLinear { points }) => {
                let total: f64 = segments(points).map(|s| s.area()).sum();
                segments(points)
                    .find(|s| x <= s.x1)
                    .map_or(0.0, |s| s.weight_at(x) / total)
            }
        }
    }

    /// Checks the support with `support_ok(min, max)` (the caller's bounds) and the shape's
    /// own parameters; `support_rule` describes the bounds for the message.
    pub(crate) fn check(
        &self,
        support_rule: &'static str,
        support_ok: impl Fn(f64, f64) -> bool,
    ) -> Result<(), DensityFault> {
        let [lo, hi] = self.support();
        let support_fine = lo.is_finite() && hi.is_finite() && lo <= hi && support_ok(lo, hi);
        match self {
            Density::Uniform(_) if !support_fine => Err(DensityFault {
                expected: support_rule,
                found: format!("[{lo}, {hi}]"),
            }),
            Density::Uniform(_) => Ok(()),
            Density::Shaped(shape) => {
                shape.check()?;
                if support_fine {
                    Ok(())
                } else {
                    Err(DensityFault {
                        expected: support_rule,
                        found: format!("a density over [{lo}, {hi}]"),
                    })
                }
            }
        }
    }
}

impl Shape {
    /// The inverse CDF at `u` in [0, 1].
    fn quantile(&self, u: f64) -> f64 {
        match self {
            Shape::Power {
                range: [lo, hi],
                exponent,
            } => lo + (hi - lo) * u.powf(1.0 / (exponent + 1.0)),
            Shape::PiecewiseLinear { points } => {
                let total: f64 = segments(points).map(|s| s.area()).sum();
                let mut remaining = u * total;
                let mut last = None;
                for segment in segments(points).filter(|s| s.area() > 0.0) {
                    if remaining <= segment.area() {
                        return segment.quantile(remaining);
                    }
                    remaining -= segment.area();
                    last = Some(segment.x1);
                }
                // Rounding left a sliver past the last segment with mass.
                last.unwrap_or(points[0][0])
            }
        }
    }

    fn check(&self) -> Result<(), DensityFault> {
        match self {
            Shape::Power { exponent, .. } if !(exponent.is_finite() && *exponent > -1.0) => {
                Err(DensityFault {
                    expected: "a power density's exponent: a finite number > -1",
                    found: exponent.to_string(),
                })
            }
            Shape::Power {
                range: [lo, hi], ..
            } if lo >= hi => Err(DensityFault {
                expected: "a power density's range [min, max] with min < max",
                found: format!("[{lo}, {hi}]"),
            }),
            Shape::Power { .. } => Ok(()),
            Shape::PiecewiseLinear { points } => check_points(points),
        }
    }
}

fn check_points(points: &[[f64; 2]]) -> Result<(), DensityFault> {
    let fault = |expected, found| Err(DensityFault { expected, found });
    if points.len() < 2 {
        return fault(
            "a piecewise-linear density's points: at least two [x, weight] pairs",
            format!("{} points", points.len()),
        );
    }
    if let Some(bad) = points
        .iter()
        .find(|[x, w]| !(x.is_finite() && w.is_finite() && *w >= 0.0))
    {
        return fault(
            "a piecewise-linear density's points: finite x and a finite weight >= 0",
            format!("the point [{}, {}]", bad[0], bad[1]),
        );
    }
    if let Some(pair) = points.windows(2).find(|pair| pair[0][0] >= pair[1][0]) {
        return fault(
            "a piecewise-linear density's points: x strictly increasing",
            format!("x = {} followed by x = {}", pair[0][0], pair[1][0]),
        );
    }
    if segments(points).all(|s| s.area() == 0.0) {
        return fault(
            "a piecewise-linear density's points: some weight > 0",
            "all weights 0".to_owned(),
        );
    }
    Ok(())
}

/// One linear piece of a piecewise-linear density, unnormalised.
#[derive(Debug, Clone, Copy)]
struct Segment {
    x0: f64,
    x1: f64,
    w0: f64,
    w1: f64,
}

fn segments(points: &[[f64; 2]]) -> impl Iterator<Item = Segment> + '_ {
    points.windows(2).map(|pair| Segment {
        x0: pair[0][0],
        x1: pair[1][0],
        w0: pair[0][1],
        w1: pair[1][1],
    })
}

impl Segment {
    fn area(&self) -> f64 {
        (self.x1 - self.x0) * (self.w0 + self.w1) / 2.0
    }

    fn weight_at(&self, x: f64) -> f64 {
        self.w0 + (self.w1 - self.w0) * (x - self.x0) / (self.x1 - self.x0)
    }

    /// The x where this segment's mass from `x0` reaches `mass` (0 <= mass <= area). The mass to
    /// s = x - x0 is `w0 s + (w1 - w0) s^2 / (2 h)`; this root of it avoids cancellation for
    /// either slope sign.
    fn quantile(&self, mass: f64) -> f64 {
        let h = self.x1 - self.x0;
        let discriminant = (self.w0 * self.w0 + 2.0 * (self.w1 - self.w0) * mass / h).max(0.0);
        let denominator = self.w0 + discriminant.sqrt();
        let s = if denominator > 0.0 {
            2.0 * mass / denominator
        } else {
            0.0
        };
        (self.x0 + s).clamp(self.x0, self.x1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn piecewise(points: &[[f64; 2]]) -> Density {
        Density::Shaped(Shape::PiecewiseLinear {
            points: points.to_vec(),
        })
    }

    /// Simpson's rule with `n` (even) intervals.
    fn integrate(f: impl Fn(f64) -> f64, lo: f64, hi: f64, n: usize) -> f64 {
        let h = (hi - lo) / n as f64;
        let inner: f64 = (1..n)
            .map(|i| f(lo + i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 })
            .sum();
        (f(lo) + f(hi) + inner) * h / 3.0
    }

    #[test]
    fn a_uniform_pair_draws_exactly_as_random_range_and_serialises_as_the_pair() {
        let density = Density::Uniform([10.0, 140.0]);
        let mut a = ChaCha8Rng::seed_from_u64(7);
        let mut b = ChaCha8Rng::seed_from_u64(7);
        for _ in 0..100 {
            assert_eq!(density.sample(&mut a), b.random_range(10.0..=140.0));
        }
        assert_eq!(serde_json::to_string(&density).unwrap(), "[10.0,140.0]");
        let back: Density = serde_json::from_str("[10.0,140.0]").unwrap();
        assert_eq!(back, density);
    }

    #[test]
    fn shaped_densities_round_trip_through_their_table() {
        let power = Density::Shaped(Shape::Power {
            range: [10.0, 140.0],
            exponent: 2.5,
        });
        let json = serde_json::to_string(&power).unwrap();
        assert_eq!(
            json,
            r#"{"density":"power","range":[10.0,140.0],"exponent":2.5}"#
        );
        assert_eq!(serde_json::from_str::<Density>(&json).unwrap(), power);
        let linear = piecewise(&[[0.0, 1.0], [2.0, 0.0]]);
        let json = serde_json::to_string(&linear).unwrap();
        assert_eq!(serde_json::from_str::<Density>(&json).unwrap(), linear);
    }

    #[test]
    fn quantiles_invert_the_integrated_pdf() {
        let densities = [
            Density::Shaped(Shape::Power {
                range: [10.0, 140.0],
                exponent: 2.0,
            }),
            Density::Shaped(Shape::Power {
                range: [0.3, 1.2],
                exponent: 0.5,
            }),
            piecewise(&[[10.0, 0.0], [60.0, 1.0], [100.0, 3.0], [140.0, 0.5]]),
            piecewise(&[[-20.0, 2.0], [0.0, 0.0], [10.0, 0.0], [40.0, 1.0]]),
        ];
        for density in densities {
            let Density::Shaped(shape) = &density else {
                unreachable!()
            };
            let [lo, hi] = density.support();
            let mass = integrate(|x| density.pdf(x), lo, hi, 20_000);
            assert!((mass - 1.0).abs() < 1e-3, "{density:?}: total {mass}");
            for u in [0.0, 0.1, 0.25, 0.5, 0.75, 0.9, 1.0] {
                let x = shape.quantile(u);
                assert!((lo..=hi).contains(&x), "{density:?}: x {x}");
                let cdf = integrate(|t| density.pdf(t), lo, x, 20_000);
                assert!((cdf - u).abs() < 2e-3, "{density:?}: F({x}) = {cdf}, u {u}");
            }
        }
    }

    #[test]
    fn bad_shapes_say_what_was_expected() {
        let cases = [
            (
                Density::Shaped(Shape::Power {
                    range: [10.0, 140.0],
                    exponent: -1.0,
                }),
                "exponent",
            ),
            (piecewise(&[[1.0, 1.0]]), "at least two"),
            (piecewise(&[[1.0, 1.0], [1.0, 2.0]]), "strictly increasing"),
            (piecewise(&[[1.0, -1.0], [2.0, 2.0]]), "weight >= 0"),
            (piecewise(&[[1.0, 0.0], [2.0, 0.0]]), "some weight > 0"),
        ];
        for (density, needle) in cases {
            let fault = density.check("", |_, _| true).unwrap_err();
            assert!(fault.expected.contains(needle), "{fault:?}");
        }
        let outside = piecewise(&[[0.0, 1.0], [200.0, 1.0]]);
        let fault = outside.check("below 180", |_, hi| hi < 180.0).unwrap_err();
        assert_eq!(fault.found, "a density over [0, 200]");
    }
}
