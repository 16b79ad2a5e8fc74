//! Equirectangular HDR environment maps: a deterministic procedural set ([`procedural`]),
//! loading `.exr`/`.hdr` files from a folder ([`load`], reduced while decoding by [`reduce`]), and
//! the CPU-side preparation the renderer uploads: resampling to one size and a mip chain for rough
//! reflections (here), 9-coefficient spherical-harmonics irradiance ([`sh`]), and the exposure
//! each map is calibrated to from that irradiance ([`exposure`]).
//!
//! Direction convention (world frame, Y up): texel column u in [0,1) is the longitude, with the
//! map's centre column looking along -Z and u increasing towards +X; row v in [0,1] runs from the
//! zenith (+Y, top row) to the nadir. A rotation of the environment by `a` degrees about +Y turns
//! the map so that what was seen along direction d is seen along `R_y(a) d`.

mod exposure;
mod load;
mod procedural;
mod reduce;
mod sh;

use std::borrow::Cow;
use std::f32::consts::{PI, TAU};
use std::path::{Path, PathBuf};

use crate::background::BackgroundLibrary;

pub use exposure::{CALIBRATED_EXPOSURE_RANGE, EXPOSURE_KEY};
pub use load::EnvironmentError;

/// The size the renderer resamples every environment to, so all fit one texture array. Files
/// are box-averaged towards it while they are decoded.
pub const ENVIRONMENT_SIZE: (usize, usize) = (1024, 512);

/// Linear-radiance equirectangular map; texel (col, row) covers longitude and latitude cells of
/// equal angle, row 0 at the zenith.
#[derive(Clone, Debug, PartialEq)]
pub struct EnvironmentMap {
    pub width: usize,
    pub height: usize,
    /// Row-major linear RGB radiance, `width * height` texels.
    pub texels: Vec<[f32; 3]>,
}

/// One environment of the library, with the identity recorded in `dataset.json`.
#[derive(Clone, Debug, PartialEq)]
pub struct Environment {
    /// Stable id: `procedural/<name>-v1`, or `<prefix>/<file name>` for a file (`file/` for a
    /// recipe's folder).
    pub id: String,
    /// sha256 of the file's bytes, or for a procedural map of its texels as little-endian f32.
    pub sha256: String,
    /// Texels of the file that were negative, NaN or infinite and were read as 0.
    pub clamped_texels: u64,
    /// The exposure this map is shown at before a sample's own variation
    /// ([`EnvironmentMap::calibrated_exposure`]).
    pub calibrated_exposure: f64,
    pub map: EnvironmentMap,
}

/// The environments a renderer can light a frame with, indexed in a fixed order, and the
/// background photographs it may show behind the body instead (none unless added).
#[derive(Clone, Debug, PartialEq)]
pub struct EnvironmentLibrary {
    environments: Vec<Environment>,
    backgrounds: BackgroundLibrary,
}

impl EnvironmentLibrary {
    /// The built-in procedural set: skies over paving with the sun at different elevations and
    /// colours (noon, afternoon, morning, sunset, broken cloud), an overcast sky, and four rooms
    /// (daylight, warm tungsten, neutral studio, fluorescent office). Generated on the CPU,
    /// identical every run; the first three keep the ids and texels of the original set.
    pub fn procedural() -> Self {
        EnvironmentLibrary {
            environments: procedural::environments(),
            backgrounds: BackgroundLibrary::default(),
        }
    }

    /// Loads every `.exr` and `.hdr` file of `folder` (sorted by file name; hidden files and
    /// sub-folders are skipped), with ids `file/<file name>`. Any other file, or a file that does
    /// not decode to a 2:1 map, is an error naming it, so a generator fails before writing
    /// samples. Negative, NaN and infinite texels read as 0 and are counted
    /// ([`Environment::clamped_texels`]).
    pub fn from_folder(folder: &Path) -> Result<Self, EnvironmentError> {
        Ok(EnvironmentLibrary {
            environments: load::folder(folder)?,
            backgrounds: BackgroundLibrary::default(),
        })
    }

    /// The `.exr`/`.hdr` maps `paths`, in that order, with ids `<id_prefix>/<file name>`: a
    /// named asset set's maps. Checked and clamped as [`Self::from_folder`] does.
    pub fn from_files_as(paths: &[PathBuf], id_prefix: &str) -> Result<Self, EnvironmentError> {
        Ok(EnvironmentLibrary {
            environments: load::files(paths, id_prefix)?,
            backgrounds: BackgroundLibrary::default(),
        })
    }

    /// This library with `backgrounds` as the photographs frames may show behind the body.
    pub fn with_backgrounds(self, backgrounds: BackgroundLibrary) -> Self {
        EnvironmentLibrary {
            backgrounds,
            ..self
        }
    }

    pub fn backgrounds(&self) -> &BackgroundLibrary {
        &self.backgrounds
    }

    pub fn len(&self) -> usize {
        self.environments.len()
    }

    pub fn is_empty(&self) -> bool {
        self.environments.is_empty()
    }

    pub fn get(&self, index: usize) -> Option<&Environment> {
        self.environments.get(index)
    }

    pub fn iter(&self) -> impl Iterator<Item = &Environment> {
        self.environments.iter()
    }
}

/// World direction seen through the centre of texel (col, row) of a `width` x `height` map.
pub(crate) fn texel_direction(col: usize, row: usize, width: usize, height: usize) -> [f32; 3] {
    direction(row_angle(row, height), column_angle(col, width))
}

/// Sine and cosine of the polar angle (0 at the zenith) through the centre of `row`. With
/// [`column_angle`] and [`direction`] it lets a loop over a whole map take its trigonometry per
/// row and per column instead of per texel, with the same result bit for bit.
pub(crate) fn row_angle(row: usize, height: usize) -> (f32, f32) {
    let theta = PI * (row as f32 + 0.5) / height as f32;
    theta.sin_cos()
}

/// Sine and cosine of the longitude through the centre of `col` (0 along -Z).
pub(crate) fn column_angle(col: usize, width: usize) -> (f32, f32) {
    let phi = TAU * ((col as f32 + 0.5) / width as f32 - 0.5);
    phi.sin_cos()
}

/// The unit direction of a row's and a column's angles.
pub(crate) fn direction(
    (sin_theta, cos_theta): (f32, f32),
    (sin_phi, cos_phi): (f32, f32),
) -> [f32; 3] {
    [sin_theta * sin_phi, cos_theta, -sin_theta * cos_phi]
}

impl EnvironmentMap {
    fn from_fn(width: usize, height: usize, radiance: impl Fn([f32; 3]) -> [f32; 3]) -> Self {
        let mut texels = Vec::with_capacity(width * height);
        for row in 0..height {
            for col in 0..width {
                texels.push(radiance(texel_direction(col, row, width, height)));
            }
        }
        EnvironmentMap {
            width,
            height,
            texels,
        }
    }

    /// Halves both dimensions by averaging 2x2 blocks (odd sizes round down, minimum 1).
    fn half_size(&self) -> EnvironmentMap {
        let (w, h) = ((self.width / 2).max(1), (self.height / 2).max(1));
        let mut texels = Vec::with_capacity(w * h);
        for row in 0..h {
            for col in 0..w {
                let mut sum = [0.0f32; 3];
                let mut n = 0.0;
                for r in (2 * row)..(2 * row + 2).min(self.height) {
                    for c in (2 * col)..(2 * col + 2).min(self.width) {
                        let t = self.texels[r * self.width + c];
                        (0..3).for_each(|k| sum[k] += t[k]);
                        n += 1.0;
                    }
                }
                texels.push(sum.map(|s| s / n));
            }
        }
        EnvironmentMap {
            width: w,
            height: h,
            texels,
        }
    }

    /// This map at `width` x `height`: box-halved while at least twice as large (so fine detail is
    /// averaged, not aliased), then bilinear, wrapping in longitude and clamping in latitude. A
    /// map already that size is borrowed, not copied.
    pub(crate) fn resampled(&self, width: usize, height: usize) -> Cow<'_, EnvironmentMap> {
        let mut source = Cow::Borrowed(self);
        while source.width >= 2 * width && source.height >= 2 * height {
            source = Cow::Owned(source.half_size());
        }
        if source.width == width && source.height == height {
            return source;
        }
        let (sw, sh) = (source.width, source.height);
        let mut texels = Vec::with_capacity(width * height);
        for row in 0..height {
            let y =
                ((row as f32 + 0.5) * sh as f32 / height as f32 - 0.5).clamp(0.0, (sh - 1) as f32);
            let (y0, fy) = (y.floor() as usize, y.fract());
            let y1 = (y0 + 1).min(sh - 1);
            for col in 0..width {
                let x = (col as f32 + 0.5) * sw as f32 / width as f32 - 0.5;
                let x0 = x.floor();
                let fx = x - x0;
                let x0 = (x0 as isize).rem_euclid(sw as isize) as usize;
                let x1 = (x0 + 1) % sw;
                let at = |c: usize, r: usize| source.texels[r * sw + c];
                let (a, b, c, d) = (at(x0, y0), at(x1, y0), at(x0, y1), at(x1, y1));
                texels.push([0, 1, 2].map(|k| {
                    (a[k] * (1.0 - fx) + b[k] * fx) * (1.0 - fy)
                        + (c[k] * (1.0 - fx) + d[k] * fx) * fy
                }));
            }
        }
        Cow::Owned(EnvironmentMap {
            width,
            height,
            texels,
        })
    }

    /// The mip levels below this map (level 0), level 1 first, halving down to 1x1. Rough
    /// reflections sample them: a 2x2 box chain is a cheap stand-in for a GGX-prefiltered chain
    /// and is exact for the mean radiance.
    pub(crate) fn coarser_levels(&self) -> Vec<EnvironmentMap> {
        let mut levels: Vec<EnvironmentMap> = Vec::new();
        loop {
            let last = levels.last().unwrap_or(self);
            if last.width == 1 && last.height == 1 {
                return levels;
            }
            let next = last.half_size();
            levels.push(next);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn constant_map(value: [f32; 3], width: usize) -> EnvironmentMap {
        EnvironmentMap {
            width,
            height: width / 2,
            texels: vec![value; width * width / 2],
        }
    }

    #[test]
    fn texel_directions_follow_the_documented_convention() {
        let (w, h) = (1024, 512);
        let centre = texel_direction(w / 2, h / 2, w, h);
        assert!(
            centre[2] < -0.999,
            "centre column looks along -Z: {centre:?}"
        );
        let quarter = texel_direction(3 * w / 4, h / 2, w, h);
        assert!(quarter[0] > 0.999, "u = 0.75 looks along +X: {quarter:?}");
        assert!(
            texel_direction(0, 0, w, h)[1] > 0.999,
            "top row is the zenith"
        );
    }

    #[test]
    fn mip_chain_preserves_the_mean_and_ends_at_one_texel() {
        let map = EnvironmentLibrary::procedural().get(0).unwrap().map.clone();
        let mut chain = vec![map.clone()];
        chain.extend(map.coarser_levels());
        assert_eq!(chain.len(), 11);
        assert_eq!((chain[10].width, chain[10].height), (1, 1));
        let mean = |m: &EnvironmentMap| {
            m.texels.iter().map(|t| t[1] as f64).sum::<f64>() / m.texels.len() as f64
        };
        // Level 9 is 2x1: each texel averages 512x512 texels, exactly the full mean in total.
        assert!((mean(&chain[9]) - mean(&map)).abs() < 1e-3 * mean(&map));
        assert!((chain[10].texels[0][1] as f64 - mean(&map)).abs() < 1e-3 * mean(&map));
    }

    #[test]
    fn resampling_keeps_constants_and_halves_exactly() {
        let map = constant_map([0.25, 0.5, 1.0], 300);
        let out = map.resampled(1024, 512);
        assert!(out.texels.iter().all(|t| t == &[0.25, 0.5, 1.0]));
        let fine = EnvironmentMap::from_fn(2048, 1024, |d| [d[1].max(0.0); 3]);
        let coarse = fine.resampled(1024, 512);
        assert_eq!(*coarse, fine.half_size());
        assert!(matches!(coarse.resampled(1024, 512), Cow::Borrowed(_)));
    }
}
