//! Texels straight from a decoder into the map the renderer keeps: unusable radiance (negative,
//! NaN, infinite: lossy EXR compressions such as DWAB leave slightly negative texels) is clamped to
//! 0 and counted, and large maps are box-averaged while they are decoded, so an 8k map never
//! exists at full size in memory.

use super::{ENVIRONMENT_SIZE, EnvironmentMap};

/// Accumulates a `source_width` x `source_height` map into `factor` x `factor` box sums, where
/// `factor` is the power of two the renderer's own halving would reach (while the map is at least
/// twice [`ENVIRONMENT_SIZE`] in both dimensions). Sums are f64 and texels arrive in the
/// decoder's fixed order, so the result is the same every run.
pub(super) struct Reducer {
    source_width: usize,
    source_height: usize,
    factor: usize,
    width: usize,
    height: usize,
    sums: Sums,
    clamped_texels: u64,
}

/// A map no larger than twice the renderer's (factor 1, PolyHaven's 1024x512 maps among them)
/// has one texel per box: it is kept as f32 texels, the map itself, instead of f64 sums converted
/// at the end, the same values with a third of the memory touched (page faults were a third of
/// the maps' loading time).
enum Sums {
    Texels(Vec<[f32; 3]>),
    Boxes(Vec<[f64; 3]>),
}

impl Reducer {
    pub fn new(source_width: usize, source_height: usize) -> Self {
        let (target_width, target_height) = ENVIRONMENT_SIZE;
        let mut factor = 1;
        while source_width / factor >= 2 * target_width
            && source_height / factor >= 2 * target_height
        {
            factor *= 2;
        }
        let (width, height) = (source_width / factor, source_height / factor);
        Reducer {
            source_width,
            source_height,
            factor,
            width,
            height,
            sums: if factor == 1 {
                Sums::Texels(vec![[0.0; 3]; width * height])
            } else {
                Sums::Boxes(vec![[0.0; 3]; width * height])
            },
            clamped_texels: 0,
        }
    }

    /// Adds source texel (col, row). Texels past the last whole box (odd sizes) are dropped, as
    /// 2x2 halving drops them.
    pub fn add(&mut self, col: usize, row: usize, radiance: [f32; 3]) {
        let usable = radiance.iter().all(|c| c.is_finite() && *c >= 0.0);
        if !usable {
            self.clamped_texels += 1;
        }
        let (col, row) = (col / self.factor, row / self.factor);
        if col < self.width && row < self.height {
            let radiance = if usable { radiance } else { [0.0; 3] };
            let at = row * self.width + col;
            match &mut self.sums {
                Sums::Texels(texels) => {
                    (0..3).for_each(|k| texels[at][k] += radiance[k]);
                }
                Sums::Boxes(sums) => {
                    (0..3).for_each(|k| sums[at][k] += f64::from(radiance[k]));
                }
            }
        }
    }

    /// The source map's size, as the decoder reported it.
    pub fn source_size(&self) -> (usize, usize) {
        (self.source_width, self.source_height)
    }

    /// The box-averaged map and how many source texels were clamped to 0.
    pub fn finish(self) -> (EnvironmentMap, u64) {
        let area = (self.factor * self.factor) as f64;
        let texels = match self.sums {
            Sums::Texels(texels) => texels,
            Sums::Boxes(sums) => sums
                .iter()
                .map(|sum| sum.map(|s| (s / area) as f32))
                .collect(),
        };
        let map = EnvironmentMap {
            width: self.width,
            height: self.height,
            texels,
        };
        (map, self.clamped_texels)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_texels_become_zero_and_are_counted() {
        let mut reducer = Reducer::new(4, 2);
        let texels = [
            [1.0, 2.0, 3.0],
            [-0.0016, 0.5, 0.5],
            [f32::NAN, 1.0, 1.0],
            [f32::INFINITY, 0.0, 0.0],
            [0.0, 0.0, 0.0],
            [-0.0, 0.0, 0.0],
            [f32::NEG_INFINITY, 1.0, 1.0],
            [4.0, 4.0, 4.0],
        ];
        for (i, t) in texels.iter().enumerate() {
            reducer.add(i % 4, i / 4, *t);
        }
        let (map, clamped) = reducer.finish();
        assert_eq!(clamped, 4);
        assert_eq!(map.texels[0], [1.0, 2.0, 3.0]);
        assert_eq!(map.texels[1], [0.0; 3]);
        assert_eq!(map.texels[2], [0.0; 3]);
        assert_eq!(map.texels[3], [0.0; 3]);
        assert_eq!(map.texels[7], [4.0; 3]);
    }

    /// Reducing while decoding gives what the renderer's 2x2 halving gives from the full map.
    #[test]
    fn reduction_matches_repeated_halving() {
        let full = EnvironmentMap::from_fn(4096 + 3, 2048 + 1, |d| {
            [d[1].max(0.0), d[0].abs(), 1.0 + d[2]]
        });
        let mut reducer = Reducer::new(full.width, full.height);
        for (i, t) in full.texels.iter().enumerate() {
            reducer.add(i % full.width, i / full.width, *t);
        }
        let (reduced, clamped) = reducer.finish();
        assert_eq!(clamped, 0);
        assert_eq!((reduced.width, reduced.height), (1024, 512));
        let halved = full.half_size().half_size();
        assert_eq!((halved.width, halved.height), (1024, 512));
        let worst = reduced
            .texels
            .iter()
            .zip(&halved.texels)
            .flat_map(|(a, b)| (0..3).map(move |k| (a[k] - b[k]).abs()))
            .fold(0.0f32, f32::max);
        assert!(worst < 1e-6, "largest difference {worst}");
    }

    #[test]
    fn small_maps_are_kept_texel_for_texel() {
        let mut reducer = Reducer::new(2046, 1023);
        reducer.add(2045, 1022, [0.25, 0.5, 2.0]);
        let (map, _) = reducer.finish();
        assert_eq!((map.width, map.height), (2046, 1023));
        assert_eq!(map.texels[2045 + 1022 * 2046], [0.25, 0.5, 2.0]);
    }
}
