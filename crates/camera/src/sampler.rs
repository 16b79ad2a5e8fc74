use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::density::{Density, Shape};
use crate::{Camera, CameraError, Intrinsics, Orbit, RangeError};

/// How many (FoV, fill) draws one sample may use before the sampler gives up. At the PDHuman
/// ranges about a quarter of the draws are rejected, so this bound is only reached by range sets
/// that (almost) cannot produce a radius inside `distance_m`.
pub const MAX_DRAWS: u32 = 10_000;

/// Which of fill and distance the sampler draws (beside the FoV); the other follows from the
/// dolly-zoom relation `r = R / (phi tan(fov/2))` and must lie inside its key's `[min, max]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Framing {
    /// Draw the fill: the body keeps its size in the frame whatever the FoV (a dolly zoom), so a
    /// wide lens always means a close camera.
    Fill,
    /// Draw the distance: FoV and distance are independent, and only the fill filter (and the
    /// visibility filter after it) couples them.
    Distance,
}

impl Framing {
    /// Recipes written before `framing` existed drew the fill; their serialised form (and so
    /// their dataset identity) leaves the key out.
    fn is_fill(&self) -> bool {
        *self == Framing::Fill
    }
}

/// The recipe's `[camera]` sampling ranges (the recipe crate embeds this struct; the keys are the
/// recipe keys). Two-element arrays are closed intervals `[min, max]`, sampled uniformly; the
/// sampled keys may instead name a [`Density`] over their interval.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CameraRanges {
    /// Horizontal field of view, degrees, inside (0, 180).
    pub fov_deg: Density,
    /// Camera-to-body-centre radius, metres: drawn with `framing = "distance"`, otherwise a
    /// `[min, max]` filter. Draws outside the filter are rejected, never clamped.
    pub distance_m: Density,
    /// Image fill phi: the body's bounding radius over the frame's half-width at the body's
    /// distance (see [`CameraSampler::sample`]): drawn with `framing = "fill"`, otherwise a
    /// `[min, max]` filter.
    pub fill: Density,
    /// Which of `fill` and `distance_m` is drawn.
    #[serde(default = "fill_framing", skip_serializing_if = "Framing::is_fill")]
    pub framing: Framing,
    /// Azimuth, degrees: 0 = in front of the body (+Z), positive toward +X.
    pub azimuth_deg: Density,
    /// Elevation, degrees, inside (-90, 90): positive = camera above the body centre.
    pub elevation_deg: Density,
    /// Roll about the optical axis is uniform in `[-roll_deg, roll_deg]`.
    pub roll_deg: f64,
    /// Half-size of the look-at offset cube, in metres for a body whose bounding sphere exactly
    /// fills the frame (fill = 1); scaled by 1/fill, see [`CameraSampler::sample`].
    pub look_at_offset_m: f64,
}

/// The FoV density fitted to the paper's statistics table (docs/CAMERA_DISTRIBUTION.md), as
/// `[degrees, weight]` points over the paper's [10, 140].
const FITTED_FOV_DEG: [[f64; 2]; 14] = [
    [10.0, 0.466],
    [20.0, 0.391],
    [30.0, 0.327],
    [40.0, 0.265],
    [50.0, 0.196],
    [60.0, 0.142],
    [70.0, 0.137],
    [80.0, 0.207],
    [90.0, 0.368],
    [100.0, 0.637],
    [110.0, 0.892],
    [120.0, 1.0],
    [130.0, 0.649],
    [140.0, 0.432],
];

/// The elevation density of the same fit, `[degrees, weight]` points: nearly all of it within 20
/// degrees of the horizon, where the body reaches least far toward the camera.
const FITTED_ELEVATION_DEG: [[f64; 2]; 12] = [
    [-40.0, 0.004],
    [-30.0, 0.025],
    [-20.0, 0.164],
    [-10.0, 0.734],
    [0.0, 1.0],
    [10.0, 0.601],
    [20.0, 0.18],
    [30.0, 0.042],
    [40.0, 0.009],
    [50.0, 0.002],
    [60.0, 0.0],
    [70.0, 0.0],
];

/// The camera-distance density of the same fit, `[metres, weight]` points.
const FITTED_DISTANCE_M: [[f64; 2]; 15] = [
    [0.5, 1.0],
    [0.6, 0.331],
    [0.7, 0.139],
    [0.8, 0.076],
    [0.9, 0.068],
    [1.0, 0.101],
    [1.1, 0.212],
    [1.25, 0.419],
    [1.5, 0.553],
    [1.75, 0.368],
    [2.0, 0.109],
    [2.5, 0.022],
    [3.0, 0.004],
    [3.5, 0.001],
    [4.0, 0.0],
];

impl Default for CameraRanges {
    /// PDHuman's camera: FoV, distance and elevation drawn independently from the densities
    /// fitted to the paper's statistics table (`scripts/fit_camera_distribution.py`), the FoV over
    /// the paper's [10, 140] degrees and the distance inside its [0.5, 10] m radius, the fill
    /// filtered to [0.35, 1.5], and all azimuths.
    fn default() -> Self {
        Self {
            fov_deg: Density::Shaped(Shape::PiecewiseLinear {
                points: FITTED_FOV_DEG.to_vec(),
            }),
            distance_m: Density::Shaped(Shape::PiecewiseLinear {
                points: FITTED_DISTANCE_M.to_vec(),
            }),
            fill: Density::Uniform([0.35, 1.5]),
            framing: Framing::Distance,
            azimuth_deg: Density::Uniform([-180.0, 180.0]),
            elevation_deg: Density::Shaped(Shape::PiecewiseLinear {
                points: FITTED_ELEVATION_DEG.to_vec(),
            }),
            roll_deg: 10.0,
            look_at_offset_m: 0.1,
        }
    }
}

impl CameraRanges {
    /// Checks every range; the error names the recipe key.
    pub fn validate(&self) -> Result<(), RangeError> {
        check_density(
            "fov_deg",
            &self.fov_deg,
            "[min, max] degrees with 0 < min <= max < 180",
            |lo, hi| lo > 0.0 && hi < 180.0,
        )?;
        check_density(
            "distance_m",
            &self.distance_m,
            "[min, max] metres with 0 < min <= max",
            |lo, _| lo > 0.0,
        )?;
        check_density(
            "fill",
            &self.fill,
            "[min, max] with 0 < min <= max",
            |lo, _| lo > 0.0,
        )?;
        check_density(
            "azimuth_deg",
            &self.azimuth_deg,
            "[min, max] degrees with min <= max and max - min <= 360",
            |lo, hi| hi - lo <= 360.0,
        )?;
        check_density(
            "elevation_deg",
            &self.elevation_deg,
            "[min, max] degrees with -90 < min <= max < 90 (the look-at needs a horizon)",
            |lo, hi| lo > -90.0 && hi < 90.0,
        )?;
        let (filter_key, filter) = match self.framing {
            Framing::Fill => ("distance_m", &self.distance_m),
            Framing::Distance => ("fill", &self.fill),
        };
        if let Density::Shaped(_) = filter {
            return Err(RangeError {
                field: filter_key,
                expected: "a [min, max] range: this key filters, the other of fill and \
                    distance_m is drawn (see `framing`)",
                found: "a density table".to_owned(),
            });
        }
        check_scalar(
            "roll_deg",
            self.roll_deg,
            "a maximum roll in [0, 180) degrees",
            |v| (0.0..180.0).contains(&v),
        )?;
        check_scalar(
            "look_at_offset_m",
            self.look_at_offset_m,
            "a finite half-size >= 0 metres",
            |v| v >= 0.0,
        )
    }

    /// The smallest and largest value of the filtered quantity (the radius when the fill is
    /// drawn, the fill when the distance is) that the drawn ranges can produce for a body of
    /// bounding radius `radius_m`, before the filter.
    pub fn reachable_filtered(&self, radius_m: f64) -> [f64; 2] {
        let [fov_min, fov_max] = self.fov_deg.support();
        let [drawn_min, drawn_max] = self.drawn_and_filtered().0.support();
        // The relation falls as the drawn value and the FoV grow.
        [
            radius_for(radius_m, drawn_max, fov_max),
            radius_for(radius_m, drawn_min, fov_min),
        ]
    }

    /// The drawn density and the filter's `[min, max]`.
    fn drawn_and_filtered(&self) -> (&Density, [f64; 2]) {
        match self.framing {
            Framing::Fill => (&self.fill, self.distance_m.support()),
            Framing::Distance => (&self.distance_m, self.fill.support()),
        }
    }
}

/// The radius at which a bounding sphere of `radius_m` fills `fill` of the frame.
///
/// Geometry: the camera looks at the body centre from distance r. In the plane through the centre
/// perpendicular to the optical axis, the frame's half-width is `r tan(fov/2)` and the body's
/// extent is its bounding radius R, so the fill is `phi = R / (r tan(fov/2))`, i.e.
/// `r = R / (phi tan(fov/2))`. Holding phi while the FoV varies is the dolly zoom: a wider lens
/// brings the camera closer and the perspective distortion grows. (This measures the extent at
/// the centre's depth and ignores that a near sphere looks slightly larger, exactly as the dolly
/// zoom's own definition does.)
///
/// The same relation solved for the fill at a given distance has the same form, `phi = R / (r
/// tan(fov/2))`, so this one function maps either drawn value to the other.
fn radius_for(radius_m: f64, fill: f64, fov_deg: f64) -> f64 {
    radius_m / (fill * (fov_deg.to_radians() / 2.0).tan())
}

fn fill_framing() -> Framing {
    Framing::Fill
}

fn check_density(
    field: &'static str,
    density: &Density,
    expected: &'static str,
    support_ok: impl Fn(f64, f64) -> bool,
) -> Result<(), RangeError> {
    density
        .check(expected, support_ok)
        .map_err(|fault| RangeError {
            field,
            expected: fault.expected,
            found: fault.found,
        })
}

fn check_scalar(
    field: &'static str,
    value: f64,
    expected: &'static str,
    ok: impl Fn(f64) -> bool,
) -> Result<(), RangeError> {
    if value.is_finite() && ok(value) {
        Ok(())
    } else {
        Err(RangeError {
            field,
            expected,
            found: value.to_string(),
        })
    }
}

/// The posed body as the sampler sees it: the centre of its bounding sphere (world frame) and
/// that sphere's radius.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyExtent {
    pub centre_world: [f64; 3],
    pub radius_m: f64,
}

/// One accepted camera, its fill phi and how many (FoV, fill or distance) draws were rejected
/// before it because the value that follows fell outside its filter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SampledCamera {
    pub camera: Camera,
    pub fill: f64,
    pub radius_rejections: u32,
}

/// The dolly-zoom camera sampler of the Zolly paper (Sup. Mat. A.1, contract section 4).
#[derive(Debug, Clone, PartialEq)]
pub struct CameraSampler {
    ranges: CameraRanges,
}

impl CameraSampler {
    pub fn new(ranges: &CameraRanges) -> Result<Self, CameraError> {
        ranges.validate()?;
        Ok(Self {
            ranges: ranges.clone(),
        })
    }

    pub fn ranges(&self) -> &CameraRanges {
        &self.ranges
    }

    /// Draws one camera for `body` on a `width` x `height` image.
    ///
    /// The FoV and (per `framing`) the fill or the distance follow their densities; the other
    /// follows from `r = R / (phi tan(fov/2))`. A value outside its filter rejects the whole
    /// pair, which is drawn again, so the accepted distributions are the drawn ones conditioned
    /// on the filter, with nothing piled up at the bounds. Then azimuth and elevation follow
    /// their densities, roll is uniform, and the look-at offset is uniform in a cube of half-size
    /// `look_at_offset_m / phi`: a lateral offset o shifts the body by `o phi / R` of the frame's
    /// half-width, so this scaling makes the shift the same fraction of the frame
    /// (`look_at_offset_m / R` at most per axis) whatever the dolly-zoom setting.
    ///
    /// The number of random draws depends only on the number of rejections, so a seeded `rng`
    /// gives the same camera on every run.
    pub fn sample(
        &self,
        rng: &mut impl Rng,
        body: &BodyExtent,
        width: u32,
        height: u32,
    ) -> Result<SampledCamera, CameraError> {
        check_body(body)?;
        let ranges = &self.ranges;
        let [reachable_min, reachable_max] = ranges.reachable_filtered(body.radius_m);
        let (drawn, [filter_min, filter_max]) = ranges.drawn_and_filtered();
        let incompatible = |draws| CameraError::IncompatibleRanges {
            draws,
            radius_m: body.radius_m,
            framing: ranges.framing,
            fov_deg: ranges.fov_deg.support(),
            fill: ranges.fill.support(),
            distance_m: ranges.distance_m.support(),
            reachable_min,
            reachable_max,
        };
        if reachable_max < filter_min || reachable_min > filter_max {
            return Err(incompatible(0));
        }

        let mut radius_rejections = 0;
        let (fov_deg, fill, distance_m) = loop {
            if radius_rejections == MAX_DRAWS {
                return Err(incompatible(MAX_DRAWS));
            }
            let fov_deg = ranges.fov_deg.sample(rng);
            let value = drawn.sample(rng);
            let follows = radius_for(body.radius_m, value, fov_deg);
            if (filter_min..=filter_max).contains(&follows) {
                break match ranges.framing {
                    Framing::Fill => (fov_deg, value, follows),
                    Framing::Distance => (fov_deg, follows, value),
                };
            }
            radius_rejections += 1;
        };

        let azimuth_deg = ranges.azimuth_deg.sample(rng);
        let elevation_deg = ranges.elevation_deg.sample(rng);
        let roll_deg = rng.random_range(-ranges.roll_deg..=ranges.roll_deg);
        let half_size = ranges.look_at_offset_m / fill;
        let mut offset_axis = || rng.random_range(-half_size..=half_size);
        let look_at_offset = [offset_axis(), offset_axis(), offset_axis()];

        let intrinsics = Intrinsics::from_fov(fov_deg, width, height)?;
        let orbit = Orbit {
            distance_m,
            azimuth_deg,
            elevation_deg,
            roll_deg,
            look_at_offset,
        };
        Ok(SampledCamera {
            camera: Camera::look_at(intrinsics, body.centre_world, &orbit)?,
            fill,
            radius_rejections,
        })
    }
}

fn check_body(body: &BodyExtent) -> Result<(), CameraError> {
    if !(body.radius_m.is_finite() && body.radius_m > 0.0) {
        return Err(CameraError::InvalidBody {
            field: "radius_m",
            expected: "a positive finite bounding radius in metres",
            found: body.radius_m.to_string(),
        });
    }
    if body.centre_world.iter().any(|c| !c.is_finite()) {
        return Err(CameraError::InvalidBody {
            field: "centre_world",
            expected: "three finite coordinates",
            found: format!("{:?}", body.centre_world),
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    const BODY: BodyExtent = BodyExtent {
        centre_world: [0.0, 0.2, 0.0],
        radius_m: 0.9,
    };
    const SAMPLES: usize = 10_000;

    /// Uniform FoV and fill with the radius filtered: the dolly-zoom sampler whose accepted law
    /// the tests below derive in closed form.
    fn uniform_dolly_zoom() -> CameraRanges {
        CameraRanges {
            fov_deg: Density::Uniform([10.0, 140.0]),
            distance_m: Density::Uniform([0.5, 10.0]),
            fill: Density::Uniform([0.3, 1.2]),
            framing: Framing::Fill,
            elevation_deg: Density::Uniform([-20.0, 40.0]),
            ..CameraRanges::default()
        }
    }

    /// Kolmogorov's asymptotic critical value at alpha = 0.001 is 1.949 / sqrt(n). With n =
    /// 10,000 that is 0.0195, while the trapezoid integration below is accurate to ~1e-5, so a
    /// failure means the sampler's distribution is wrong, not the reference.
    fn ks_critical(n: usize) -> f64 {
        1.95 / (n as f64).sqrt()
    }

    fn draw(ranges: &CameraRanges, seed: u64, n: usize) -> Vec<SampledCamera> {
        let sampler = CameraSampler::new(ranges).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..n)
            .map(|_| sampler.sample(&mut rng, &BODY, 512, 512).unwrap())
            .collect()
    }

    /// The measure of fill values phi in the fill range whose radius at `fov_deg` lies in
    /// [r_lo, r_hi]: r in [r_lo, r_hi] <=> phi in [R / (r_hi t), R / (r_lo t)], t = tan(fov/2).
    fn accepted_fill_measure(ranges: &CameraRanges, tan_half: f64, r_lo: f64, r_hi: f64) -> f64 {
        let [fill_min, fill_max] = ranges.fill.support();
        let lo = fill_min.max(BODY.radius_m / (r_hi * tan_half));
        let hi = fill_max.min(BODY.radius_m / (r_lo * tan_half));
        (hi - lo).max(0.0)
    }

    /// FoV grid for integrating over the (uniform) FoV density.
    fn fov_grid(ranges: &CameraRanges, points: usize) -> Vec<(f64, f64)> {
        let [lo, hi] = ranges.fov_deg.support();
        (0..points)
            .map(|i| {
                let fov = lo + (hi - lo) * i as f64 / (points - 1) as f64;
                (fov, (fov.to_radians() / 2.0).tan())
            })
            .collect()
    }

    fn trapezoid(grid: &[(f64, f64)], f: impl Fn(f64) -> f64) -> f64 {
        grid.windows(2)
            .map(|w| (w[1].0 - w[0].0) * (f(w[0].1) + f(w[1].1)) / 2.0)
            .sum()
    }

    /// One-sample KS statistic of `values` against the CDF `cdf`.
    fn ks_statistic(mut values: Vec<f64>, cdf: impl Fn(f64) -> f64) -> f64 {
        values.sort_by(f64::total_cmp);
        let n = values.len() as f64;
        values
            .iter()
            .enumerate()
            .map(|(i, &x)| {
                let f = cdf(x);
                (f - i as f64 / n).max((i + 1) as f64 / n - f)
            })
            .fold(0.0, f64::max)
    }

    #[test]
    fn fov_and_radius_follow_the_conditioned_uniform_law() {
        let ranges = uniform_dolly_zoom();
        let samples = draw(&ranges, 2023, SAMPLES);
        let [d_lo, d_hi] = ranges.distance_m.support();
        let grid = fov_grid(&ranges, 4001);
        let total = trapezoid(&grid, |t| accepted_fill_measure(&ranges, t, d_lo, d_hi));

        // Accepted FoV CDF: the accepted fill measure integrated from fov_min to x.
        let mut cumulative = vec![0.0];
        for w in grid.windows(2) {
            let area = (w[1].0 - w[0].0)
                * (accepted_fill_measure(&ranges, w[0].1, d_lo, d_hi)
                    + accepted_fill_measure(&ranges, w[1].1, d_lo, d_hi))
                / 2.0;
            cumulative.push(cumulative.last().unwrap() + area / total);
        }
        let fov_cdf = |x: f64| {
            let step = grid[1].0 - grid[0].0;
            let pos = ((x - grid[0].0) / step).clamp(0.0, (grid.len() - 1) as f64);
            let i = (pos.floor() as usize).min(grid.len() - 2);
            let frac = pos - i as f64;
            cumulative[i] * (1.0 - frac) + cumulative[i + 1] * frac
        };
        let fovs = samples
            .iter()
            .map(|s| s.camera.intrinsics.fov_deg())
            .collect();
        let d_fov = ks_statistic(fovs, fov_cdf);
        assert!(d_fov < ks_critical(SAMPLES), "FoV KS statistic {d_fov}");

        // Accepted radius CDF: P(r <= rho | accepted), integrating the fill measure with r_hi = rho.
        let coarse = fov_grid(&ranges, 1001);
        let radius_cdf =
            |rho: f64| trapezoid(&coarse, |t| accepted_fill_measure(&ranges, t, d_lo, rho)) / total;
        let radii: Vec<f64> = samples.iter().map(|s| s.camera.distance_m).collect();
        assert!(radii.iter().all(|r| (d_lo..=d_hi).contains(r)));
        let d_radius = ks_statistic(radii, radius_cdf);
        assert!(
            d_radius < ks_critical(SAMPLES),
            "radius KS statistic {d_radius}"
        );

        // The test has power: the unconditioned uniform FoV law is rejected by the same test.
        let fovs = samples
            .iter()
            .map(|s| s.camera.intrinsics.fov_deg())
            .collect();
        let d_uniform = ks_statistic(fovs, |x| (x - 10.0) / 130.0);
        assert!(
            d_uniform > ks_critical(SAMPLES),
            "uniform KS statistic {d_uniform}"
        );
    }

    /// Mean, variance and fourth central moment of `density`, by Simpson's rule.
    fn moments(density: &Density) -> (f64, f64, f64) {
        let [lo, hi] = density.support();
        let n = 20_000;
        let h = (hi - lo) / n as f64;
        let integral = |f: &dyn Fn(f64) -> f64| {
            (0..=n)
                .map(|i| {
                    let x = lo + i as f64 * h;
                    let w = if i == 0 || i == n {
                        1.0
                    } else if i % 2 == 1 {
                        4.0
                    } else {
                        2.0
                    };
                    w * f(x) * density.pdf(x)
                })
                .sum::<f64>()
                * h
                / 3.0
        };
        let mean = integral(&|x| x);
        (
            mean,
            integral(&|x| (x - mean).powi(2)),
            integral(&|x| (x - mean).powi(4)),
        )
    }

    /// The sample mean and variance of `values` against the density's: each within 4.5 standard
    /// errors of the estimate at this sample size (a false alarm about once in 150,000 runs).
    fn assert_moments(values: &[f64], density: &Density, what: &str) {
        let n = values.len() as f64;
        let (mean, variance, fourth) = moments(density);
        let sample_mean = values.iter().sum::<f64>() / n;
        let sample_variance = values
            .iter()
            .map(|v| (v - sample_mean).powi(2))
            .sum::<f64>()
            / (n - 1.0);
        let mean_error = 4.5 * (variance / n).sqrt();
        let variance_error = 4.5 * ((fourth - variance * variance) / n).sqrt();
        assert!(
            (sample_mean - mean).abs() < mean_error,
            "{what}: mean {sample_mean} against {mean} +- {mean_error}"
        );
        assert!(
            (sample_variance - variance).abs() < variance_error,
            "{what}: variance {sample_variance} against {variance} +- {variance_error}"
        );
    }

    #[test]
    fn the_default_densities_are_what_the_draws_follow() {
        // The filter opened so that nothing is rejected: the draws are the densities' own.
        let ranges = CameraRanges {
            fill: Density::Uniform([1e-3, 1e3]),
            ..CameraRanges::default()
        };
        let samples = draw(&ranges, 11, SAMPLES);
        assert!(samples.iter().all(|s| s.radius_rejections == 0));
        let fovs: Vec<f64> = samples
            .iter()
            .map(|s| s.camera.intrinsics.fov_deg())
            .collect();
        assert_moments(&fovs, &ranges.fov_deg, "fov_deg");
        let distances: Vec<f64> = samples.iter().map(|s| s.camera.distance_m).collect();
        assert_moments(&distances, &ranges.distance_m, "distance_m");
        let elevations: Vec<f64> = samples.iter().map(|s| s.camera.elevation_deg).collect();
        assert_moments(&elevations, &ranges.elevation_deg, "elevation_deg");
        // The test has power: the uniform FoV over the same support is rejected.
        let uniform = Density::Uniform(ranges.fov_deg.support());
        let (uniform_mean, _, _) = moments(&uniform);
        let mean = fovs.iter().sum::<f64>() / fovs.len() as f64;
        assert!(
            (mean - uniform_mean).abs() > 5.0,
            "{mean} vs {uniform_mean}"
        );
    }

    #[test]
    fn distance_framing_draws_the_distance_and_derives_the_fill() {
        let ranges = CameraRanges {
            framing: Framing::Distance,
            distance_m: Density::Shaped(Shape::Power {
                range: [0.5, 4.0],
                exponent: 1.5,
            }),
            fill: Density::Uniform([0.2, 1.5]),
            ..CameraRanges::default()
        };
        let samples = draw(&ranges, 3, 4000);
        for s in &samples {
            let half_tan = (s.camera.intrinsics.fov_deg().to_radians() / 2.0).tan();
            let fill = BODY.radius_m / (s.camera.distance_m * half_tan);
            assert!((s.fill - fill).abs() < 1e-12 * fill);
            assert!((0.2..=1.5).contains(&s.fill), "{}", s.fill);
        }
        assert!(samples.iter().any(|s| s.radius_rejections > 0));
    }

    #[test]
    fn a_filter_key_must_be_a_plain_range() {
        let ranges = CameraRanges {
            framing: Framing::Fill,
            distance_m: Density::Shaped(Shape::Power {
                range: [0.5, 4.0],
                exponent: 1.0,
            }),
            ..CameraRanges::default()
        };
        let err = CameraSampler::new(&ranges).unwrap_err().to_string();
        assert!(
            err.contains("`distance_m`") && err.contains("this key filters"),
            "{err}"
        );
    }

    #[test]
    fn radius_is_the_dolly_zoom_distance_and_angles_stay_in_range() {
        let ranges = uniform_dolly_zoom();
        for s in draw(&ranges, 5, 2000) {
            let cam = &s.camera;
            let half_tan = (cam.intrinsics.fov_deg().to_radians() / 2.0).tan();
            let expected = BODY.radius_m / (s.fill * half_tan);
            assert!((cam.distance_m - expected).abs() < 1e-9 * expected);
            let centre = glam::DVec3::from_array(BODY.centre_world);
            let from_centre = glam::DVec3::from_array(cam.position_world) - centre;
            assert!((from_centre.length() - cam.distance_m).abs() < 1e-9);
            assert!((-180.0..=180.0).contains(&cam.azimuth_deg));
            assert!((-20.0..=40.0).contains(&cam.elevation_deg));
            assert!(cam.roll_deg.abs() <= 10.0);
            let bound = ranges.look_at_offset_m / s.fill;
            assert!(cam.look_at_offset.iter().all(|c| c.abs() <= bound));
        }
    }

    #[test]
    fn seeded_sampling_is_deterministic() {
        let ranges = uniform_dolly_zoom();
        assert_eq!(draw(&ranges, 99, 50), draw(&ranges, 99, 50));
        assert_ne!(draw(&ranges, 99, 50), draw(&ranges, 100, 50));
    }

    #[test]
    fn rejections_are_counted_only_when_the_ranges_force_them() {
        let ranges = uniform_dolly_zoom();
        let forced: u32 = draw(&ranges, 1, 500)
            .iter()
            .map(|s| s.radius_rejections)
            .sum();
        assert!(forced > 0);
        let wide = CameraRanges {
            distance_m: Density::Uniform([0.01, 1000.0]),
            ..uniform_dolly_zoom()
        };
        let none: u32 = draw(&wide, 1, 500)
            .iter()
            .map(|s| s.radius_rejections)
            .sum();
        assert_eq!(none, 0);
    }

    #[test]
    fn disjoint_ranges_fail_at_once_with_the_ranges_named() {
        let ranges = CameraRanges {
            fov_deg: Density::Uniform([10.0, 20.0]),
            fill: Density::Uniform([0.5, 0.6]),
            distance_m: Density::Uniform([0.5, 0.6]),
            ..uniform_dolly_zoom()
        };
        let sampler = CameraSampler::new(&ranges).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let err = sampler.sample(&mut rng, &BODY, 512, 512).unwrap_err();
        let message = err.to_string();
        assert!(matches!(
            err,
            CameraError::IncompatibleRanges { draws: 0, .. }
        ));
        for needle in [
            "distance_m [0.5, 0.6]",
            "fill [0.5, 0.6]",
            "fov_deg [10, 20]",
        ] {
            assert!(message.contains(needle), "{message}");
        }
    }

    #[test]
    fn ranges_touching_in_one_point_give_up_after_max_draws() {
        // Every reachable radius is >= `touch`, and only fill = max with FoV = max (both drawn
        // exactly, probability ~2^-104) gives `touch` itself, so every draw is rejected and the
        // sampler must stop rather than loop forever.
        let base = uniform_dolly_zoom();
        let [touch, _] = base.reachable_filtered(BODY.radius_m);
        let ranges = CameraRanges {
            distance_m: Density::Uniform([touch * 0.999_999_999, touch]),
            ..base
        };
        let sampler = CameraSampler::new(&ranges).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let err = sampler.sample(&mut rng, &BODY, 512, 512).unwrap_err();
        assert!(
            matches!(
                err,
                CameraError::IncompatibleRanges {
                    draws: MAX_DRAWS,
                    ..
                }
            ),
            "{err}"
        );
    }

    #[test]
    fn invalid_ranges_and_bodies_are_named() {
        let cases = [
            (
                CameraRanges {
                    fov_deg: Density::Uniform([10.0, 180.0]),
                    ..CameraRanges::default()
                },
                "`fov_deg`",
            ),
            (
                CameraRanges {
                    distance_m: Density::Uniform([2.0, 1.0]),
                    ..CameraRanges::default()
                },
                "`distance_m`",
            ),
            (
                CameraRanges {
                    fill: Density::Uniform([f64::NAN, 1.0]),
                    ..CameraRanges::default()
                },
                "`fill`",
            ),
            (
                CameraRanges {
                    elevation_deg: Density::Uniform([-90.0, 0.0]),
                    ..CameraRanges::default()
                },
                "`elevation_deg`",
            ),
            (
                CameraRanges {
                    roll_deg: -1.0,
                    ..CameraRanges::default()
                },
                "`roll_deg`",
            ),
        ];
        for (ranges, field) in cases {
            let err = CameraSampler::new(&ranges).unwrap_err();
            assert!(err.to_string().contains(field), "{err}");
        }
        let sampler = CameraSampler::new(&CameraRanges::default()).unwrap();
        let body = BodyExtent {
            radius_m: 0.0,
            ..BODY
        };
        let err = sampler
            .sample(&mut ChaCha8Rng::seed_from_u64(0), &body, 64, 64)
            .unwrap_err();
        assert!(err.to_string().contains("`radius_m`"), "{err}");
    }
}
