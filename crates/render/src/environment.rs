//! Equirectangular HDR environment maps: a deterministic procedural set, loading `.exr`/`.hdr`
//! files from a folder, and the CPU-side preparation the renderer uploads (resampling to one size,
//! a mip chain for rough reflections, and 9-coefficient spherical-harmonics irradiance).
//!
//! Direction convention (world frame, Y up): texel column u in [0,1) is the longitude, with the
//! map's centre column looking along -Z and u increasing towards +X; row v in [0,1] runs from the
//! zenith (+Y, top row) to the nadir. A rotation of the environment by `a` degrees about +Y turns
//! the map so that what was seen along direction d is seen along `R_y(a) d`.

use std::f32::consts::{PI, TAU};
use std::io::Cursor;
use std::path::{Path, PathBuf};

use sha2::{Digest, Sha256};

use crate::background::BackgroundLibrary;

/// The widest map read: 16384x8192 texels, a "16k" HDRI (1.6 GB as f32 RGB). Decoders allocate
/// what a header claims, so the claim is checked against this before anything is decoded.
const MAX_MAP_WIDTH: usize = 16384;

/// Radiance seen along a world direction, as the procedural maps define it.
type RadianceFn = fn([f32; 3]) -> [f32; 3];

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
    /// Stable id: `procedural/<name>-v1` or `file/<file name>`.
    pub id: String,
    /// sha256 of the file's bytes, or for a procedural map of its texels as little-endian f32.
    pub sha256: String,
    pub map: EnvironmentMap,
}

/// The environments a renderer can light a frame with, indexed in a fixed order, and the
/// background photographs it may show behind the body instead (none unless added).
#[derive(Clone, Debug, PartialEq)]
pub struct EnvironmentLibrary {
    environments: Vec<Environment>,
    backgrounds: BackgroundLibrary,
}

/// Why environment maps could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum EnvironmentError {
    #[error("environment folder {path}: cannot be read: {source}")]
    Folder {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("environment folder {path}: expected at least one .exr or .hdr file, found none")]
    EmptyFolder { path: PathBuf },
    #[error(
        "environment file {path}: unsupported type; expected a .exr or .hdr equirectangular map"
    )]
    Unsupported { path: PathBuf },
    #[error("environment file {path}: cannot be read: {source}")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("environment file {path}: not a valid {format} image: {message}")]
    Decode {
        path: PathBuf,
        format: &'static str,
        message: String,
    },
    #[error(
        "environment file {path}: expected a 2:1 equirectangular map, found {width}x{height} texels"
    )]
    NotEquirectangular {
        path: PathBuf,
        width: usize,
        height: usize,
    },
    #[error(
        "environment file {path}: header claims {width}x{height} texels; expected a map of at most {MAX_MAP_WIDTH}x{} texels",
        MAX_MAP_WIDTH / 2
    )]
    TooLarge {
        path: PathBuf,
        width: usize,
        height: usize,
    },
    #[error(
        "environment file {path}: texel ({col}, {row}) has radiance {value:?}; expected finite values >= 0"
    )]
    BadRadiance {
        path: PathBuf,
        col: usize,
        row: usize,
        value: [f32; 3],
    },
}

impl EnvironmentLibrary {
    /// The built-in procedural set: skies over paving with the sun at different elevations and
    /// colours (noon, afternoon, morning, sunset, broken cloud), an overcast sky, and four rooms
    /// (daylight, warm tungsten, neutral studio, fluorescent office). Generated on the CPU,
    /// identical every run; the first three keep the ids and texels of the original set.
    pub fn procedural() -> Self {
        const SIZE: (usize, usize) = (1024, 512);
        let makers: [(&str, RadianceFn); 10] = [
            ("clear-sky", clear_sky),
            ("overcast", overcast),
            ("interior-room", interior_room),
            ("noon-sky", noon_sky),
            ("morning-sky", morning_sky),
            ("sunset", sunset_sky),
            ("partly-cloudy", partly_cloudy_sky),
            ("interior-warm", interior_warm),
            ("interior-studio", interior_studio),
            ("interior-office", interior_office),
        ];
        let environments = makers
            .iter()
            .map(|(name, radiance)| {
                let map = EnvironmentMap::from_fn(SIZE.0, SIZE.1, radiance);
                let mut hasher = Sha256::new();
                for t in &map.texels {
                    for c in t {
                        hasher.update(c.to_le_bytes());
                    }
                }
                Environment {
                    id: format!("procedural/{name}-v1"),
                    sha256: hex::encode(hasher.finalize()),
                    map,
                }
            })
            .collect();
        EnvironmentLibrary {
            environments,
            backgrounds: BackgroundLibrary::default(),
        }
    }

    /// Loads every `.exr` and `.hdr` file of `folder` (sorted by file name; hidden files and
    /// sub-folders are skipped). Any other file, or a file that does not decode to a finite,
    /// non-negative 2:1 map, is an error naming it, so a generator fails before writing samples.
    pub fn from_folder(folder: &Path) -> Result<Self, EnvironmentError> {
        let folder_error = |source| EnvironmentError::Folder {
            path: folder.to_path_buf(),
            source,
        };
        let mut paths = Vec::new();
        for entry in std::fs::read_dir(folder).map_err(folder_error)? {
            let entry = entry.map_err(folder_error)?;
            let path = entry.path();
            let hidden = entry.file_name().to_string_lossy().starts_with('.');
            if !hidden && !path.is_dir() {
                paths.push(path);
            }
        }
        paths.sort();
        if paths.is_empty() {
            return Err(EnvironmentError::EmptyFolder {
                path: folder.to_path_buf(),
            });
        }
        let environments = paths
            .iter()
            .map(|p| load_file(p))
            .collect::<Result<_, _>>()?;
        Ok(EnvironmentLibrary {
            environments,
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

fn load_file(path: &Path) -> Result<Environment, EnvironmentError> {
    let extension = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase());
    let format = match extension.as_deref() {
        Some("exr") => "OpenEXR",
        Some("hdr") => "Radiance HDR",
        _ => {
            return Err(EnvironmentError::Unsupported {
                path: path.to_path_buf(),
            });
        }
    };
    let bytes = std::fs::read(path).map_err(|source| EnvironmentError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    let decode_error = |message: String| EnvironmentError::Decode {
        path: path.to_path_buf(),
        format,
        message,
    };
    let (width, height) = if format == "OpenEXR" {
        exr_size(&bytes)
    } else {
        hdr_size(&bytes)
    }
    .map_err(decode_error)?;
    if width > MAX_MAP_WIDTH || height > MAX_MAP_WIDTH / 2 {
        return Err(EnvironmentError::TooLarge {
            path: path.to_path_buf(),
            width,
            height,
        });
    }
    let map = if format == "OpenEXR" {
        decode_exr(&bytes).map_err(|e| decode_error(e.to_string()))?
    } else {
        let image = image::load_from_memory_with_format(&bytes, image::ImageFormat::Hdr)
            .map_err(|e| decode_error(e.to_string()))?
            .to_rgb32f();
        EnvironmentMap {
            width: image.width() as usize,
            height: image.height() as usize,
            texels: image.pixels().map(|p| p.0).collect(),
        }
    };
    if map.width != 2 * map.height || map.height == 0 {
        return Err(EnvironmentError::NotEquirectangular {
            path: path.to_path_buf(),
            width: map.width,
            height: map.height,
        });
    }
    if let Some(i) = map
        .texels
        .iter()
        .position(|t| t.iter().any(|c| !c.is_finite() || *c < 0.0))
    {
        return Err(EnvironmentError::BadRadiance {
            path: path.to_path_buf(),
            col: i % map.width,
            row: i / map.width,
            value: map.texels[i],
        });
    }
    let file_name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    Ok(Environment {
        id: format!("file/{file_name}"),
        sha256: hex::encode(Sha256::digest(&bytes)),
        map,
    })
}

/// The largest width and height among an EXR's layers, from its header alone.
fn exr_size(bytes: &[u8]) -> Result<(usize, usize), String> {
    let meta = exr::meta::MetaData::read_from_buffered(Cursor::new(bytes), false)
        .map_err(|e| e.to_string())?;
    Ok(meta.headers.iter().fold((0, 0), |(w, h), header| {
        (
            w.max(header.layer_size.width()),
            h.max(header.layer_size.height()),
        )
    }))
}

/// A Radiance HDR's size, from its header alone.
fn hdr_size(bytes: &[u8]) -> Result<(usize, usize), String> {
    let (width, height) =
        image::ImageReader::with_format(Cursor::new(bytes), image::ImageFormat::Hdr)
            .into_dimensions()
            .map_err(|e| e.to_string())?;
    Ok((width as usize, height as usize))
}

fn decode_exr(bytes: &[u8]) -> Result<EnvironmentMap, exr::error::Error> {
    use exr::prelude::*;
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .rgba_channels(
            |resolution, _| EnvironmentMap {
                width: resolution.width(),
                height: resolution.height(),
                texels: vec![[0.0; 3]; resolution.width() * resolution.height()],
            },
            |map: &mut EnvironmentMap, pos, (r, g, b, _a): (f32, f32, f32, f32)| {
                map.texels[pos.y() * map.width + pos.x()] = [r, g, b];
            },
        )
        .first_valid_layer()
        .all_attributes()
        .from_buffered(Cursor::new(bytes))?;
    Ok(image.layer_data.channel_data.pixels)
}

/// World direction seen through the centre of texel (col, row) of a `width` x `height` map.
pub(crate) fn texel_direction(col: usize, row: usize, width: usize, height: usize) -> [f32; 3] {
    let theta = PI * (row as f32 + 0.5) / height as f32;
    let phi = TAU * ((col as f32 + 0.5) / width as f32 - 0.5);
    [
        theta.sin() * phi.sin(),
        theta.cos(),
        -theta.sin() * phi.cos(),
    ]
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
    /// averaged, not aliased), then bilinear, wrapping in longitude and clamping in latitude.
    pub(crate) fn resampled(&self, width: usize, height: usize) -> EnvironmentMap {
        let mut source = std::borrow::Cow::Borrowed(self);
        while source.width >= 2 * width && source.height >= 2 * height {
            source = std::borrow::Cow::Owned(source.half_size());
        }
        if source.width == width && source.height == height {
            return source.into_owned();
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
        EnvironmentMap {
            width,
            height,
            texels,
        }
    }

    /// The full mip chain, level 0 = this map. Rough reflections sample coarser levels: a 2x2 box
    /// chain is a cheap stand-in for a GGX-prefiltered chain and is exact for the mean radiance.
    pub(crate) fn mip_chain(&self) -> Vec<EnvironmentMap> {
        let mut levels = vec![self.clone()];
        while let Some(last) = levels.last().filter(|m| m.width > 1 || m.height > 1) {
            let next = last.half_size();
            levels.push(next);
        }
        levels
    }

    /// Irradiance coefficients: radiance projected onto the 9 real spherical harmonics (bands
    /// 0-2), each multiplied by the band's clamped-cosine convolution factor (pi, 2pi/3, pi/4) and
    /// by its basis constant, so that `E(n) = sum_i c_i * p_i(n)` with the plain polynomials
    /// p = [1, y, z, x, xy, yz, 3z^2 - 1, xz, x^2 - y^2] (Ramamoorthi and Hanrahan 2001).
    pub(crate) fn irradiance_sh(&self) -> [[f32; 3]; 9] {
        let mut radiance_sh = [[0.0f64; 3]; 9];
        let (w, h) = (self.width, self.height);
        for row in 0..h {
            let theta0 = std::f64::consts::PI * row as f64 / h as f64;
            let theta1 = std::f64::consts::PI * (row + 1) as f64 / h as f64;
            // Exact solid angle of one texel of this latitude band.
            let solid_angle = (theta0.cos() - theta1.cos()) * std::f64::consts::TAU / w as f64;
            for col in 0..w {
                let d = texel_direction(col, row, w, h).map(f64::from);
                let basis = sh_basis(d);
                let l = self.texels[row * w + col];
                for (coefficient, y) in radiance_sh.iter_mut().zip(basis) {
                    for k in 0..3 {
                        coefficient[k] += l[k] as f64 * y * solid_angle;
                    }
                }
            }
        }
        let pi = std::f64::consts::PI;
        let band_factor = [
            pi,
            2.0 * pi / 3.0,
            2.0 * pi / 3.0,
            2.0 * pi / 3.0,
            pi / 4.0,
            pi / 4.0,
            pi / 4.0,
            pi / 4.0,
            pi / 4.0,
        ];
        let mut out = [[0.0f32; 3]; 9];
        for i in 0..9 {
            for k in 0..3 {
                out[i][k] = (radiance_sh[i][k] * band_factor[i] * SH_CONSTANTS[i]) as f32;
            }
        }
        out
    }
}

/// Normalisation constants of the real SH basis in the order of [`sh_basis`].
const SH_CONSTANTS: [f64; 9] = [
    0.282_094_791_773_878_1,
    0.488_602_511_902_919_9,
    0.488_602_511_902_919_9,
    0.488_602_511_902_919_9,
    1.092_548_430_592_079_2,
    1.092_548_430_592_079_2,
    0.315_391_565_252_52,
    1.092_548_430_592_079_2,
    0.546_274_215_296_039_6,
];

/// The 9 real SH basis functions at unit direction d, in the shader's polynomial order. The
/// polar axis is z for the band-2 zonal term, which is just a choice of basis: the irradiance
/// reconstruction is rotation invariant.
fn sh_basis(d: [f64; 3]) -> [f64; 9] {
    let [x, y, z] = d;
    let p = [
        1.0,
        y,
        z,
        x,
        x * y,
        y * z,
        3.0 * z * z - 1.0,
        x * z,
        x * x - y * y,
    ];
    let mut out = [0.0; 9];
    for i in 0..9 {
        out[i] = p[i] * SH_CONSTANTS[i];
    }
    out
}

/// Smooth deterministic value noise in [0, 1) on a 3D lattice.
fn value_noise(p: [f32; 3]) -> f32 {
    let hash = |x: i32, y: i32, z: i32| {
        let mut h = (x as u32).wrapping_mul(0x8da6_b343)
            ^ (y as u32).wrapping_mul(0xd816_3841)
            ^ (z as u32).wrapping_mul(0xcb1a_b31f);
        h ^= h >> 13;
        h = h.wrapping_mul(0x5bd1_e995);
        h ^= h >> 15;
        (h & 0xffff) as f32 / 65536.0
    };
    let cell = p.map(|c| c.floor());
    let f = [0, 1, 2].map(|k| {
        let t = p[k] - cell[k];
        t * t * (3.0 - 2.0 * t)
    });
    let [cx, cy, cz] = cell.map(|c| c as i32);
    let mut acc = 0.0;
    for (dx, dy, dz) in (0..8).map(|i| (i & 1, (i >> 1) & 1, (i >> 2) & 1)) {
        let w = [(dx, 0), (dy, 1), (dz, 2)]
            .iter()
            .map(|&(d, k)| if d == 1 { f[k] } else { 1.0 - f[k] })
            .product::<f32>();
        acc += w * hash(cx + dx, cy + dy, cz + dz);
    }
    acc
}

fn mix(a: [f32; 3], b: [f32; 3], t: f32) -> [f32; 3] {
    [0, 1, 2].map(|k| a[k] + (b[k] - a[k]) * t)
}

fn scale(a: [f32; 3], s: f32) -> [f32; 3] {
    a.map(|c| c * s)
}

/// Paving seen from 1.6 m: 1 m stone tiles with dark joints and mottling, so the ground carries
/// straight lines that visibly bend under wide-angle lenses.
fn paving(d: [f32; 3], light: [f32; 3]) -> [f32; 3] {
    let t = 1.6 / (-d[1]).max(1e-3);
    let (x, z) = (d[0] * t, d[2] * t);
    let joint = |c: f32| (c - c.round()).abs() < 0.03;
    let stone = if joint(x) || joint(z) {
        0.35
    } else {
        0.8 + 0.4 * value_noise([x * 3.0, 0.0, z * 3.0])
    };
    // Far away the pattern would alias; fade to its mean with distance.
    let fade = (t / 40.0).min(1.0);
    let albedo = scale([0.32, 0.29, 0.25], stone * (1.0 - fade) + 0.78 * fade);
    [0, 1, 2].map(|k| albedo[k] * light[k])
}

/// A sky over paving: sun disk, a horizon-to-zenith gradient, a glow around the sun and noise
/// clouds. Elevations and colours vary between the procedural skies.
struct Sky {
    /// Unit direction towards the sun.
    sun: [f32; 3],
    sun_radiance: [f32; 3],
    horizon: [f32; 3],
    zenith: [f32; 3],
    /// Factor on the gradient.
    brightness: f32,
    /// Colour of the forward-scattering glow around the sun, and its strength.
    glow: [f32; 3],
    /// Noise threshold above which clouds form: lower means more cloud.
    cloud_threshold: f32,
    cloud_radiance: f32,
    /// Light falling on the paving.
    ground_light: [f32; 3],
}

/// Unit direction at `elevation` degrees above the horizon, `azimuth` degrees from -Z towards +X.
fn sun_direction(elevation_deg: f32, azimuth_deg: f32) -> [f32; 3] {
    let (e, a) = (elevation_deg.to_radians(), azimuth_deg.to_radians());
    [e.cos() * a.sin(), e.sin(), -e.cos() * a.cos()]
}

fn sky(d: [f32; 3], sky: &Sky) -> [f32; 3] {
    if d[1] < 0.0 {
        return paving(d, sky.ground_light);
    }
    let cos_sun = dot(d, sky.sun);
    // Sun disk of 1.5 degrees radius (wider than the real 0.27 so a 1024-wide map resolves it).
    if cos_sun > 1.5f32.to_radians().cos() {
        return sky.sun_radiance;
    }
    let elevation = d[1].clamp(0.0, 1.0);
    let gradient = scale(
        mix(sky.horizon, sky.zenith, elevation.powf(0.6)),
        sky.brightness,
    );
    let glow = 0.3 * cos_sun.max(0.0).powi(16);
    let cloud = (value_noise([d[0] * 6.0, d[1] * 12.0, d[2] * 6.0]) - sky.cloud_threshold).max(0.0)
        * 2.5
        * elevation.sqrt();
    [0, 1, 2].map(|k| gradient[k] * (1.0 - cloud) + cloud * sky.cloud_radiance + glow * sky.glow[k])
}

/// Sun at 38 degrees, blue sky, a few clouds (`procedural/clear-sky-v1`).
fn clear_sky(d: [f32; 3]) -> [f32; 3] {
    sky(
        d,
        &Sky {
            sun: normalize([-0.5, 0.62, 0.6]),
            sun_radiance: [1500.0, 1400.0, 1250.0],
            horizon: [0.85, 0.92, 1.05],
            zenith: [0.18, 0.38, 0.95],
            brightness: 0.4,
            glow: [1.0; 3],
            cloud_threshold: 0.55,
            cloud_radiance: 0.6,
            ground_light: [1.0, 0.95, 0.85],
        },
    )
}

/// Midday: the sun 72 degrees up, hard short shadows, deep blue zenith.
fn noon_sky(d: [f32; 3]) -> [f32; 3] {
    sky(
        d,
        &Sky {
            sun: sun_direction(72.0, 140.0),
            sun_radiance: [1700.0, 1650.0, 1550.0],
            horizon: [0.8, 0.9, 1.05],
            zenith: [0.12, 0.3, 0.9],
            brightness: 0.45,
            glow: [1.0; 3],
            cloud_threshold: 0.62,
            cloud_radiance: 0.7,
            ground_light: [1.1, 1.05, 1.0],
        },
    )
}

/// Morning: a warm sun 14 degrees up, pale sky.
fn morning_sky(d: [f32; 3]) -> [f32; 3] {
    sky(
        d,
        &Sky {
            sun: sun_direction(14.0, -60.0),
            sun_radiance: [1300.0, 1050.0, 750.0],
            horizon: [1.0, 0.9, 0.8],
            zenith: [0.25, 0.42, 0.85],
            brightness: 0.32,
            glow: [1.0, 0.85, 0.6],
            cloud_threshold: 0.58,
            cloud_radiance: 0.55,
            ground_light: [0.75, 0.65, 0.5],
        },
    )
}

/// Sunset: the sun on the horizon (3 degrees), orange glow, darkening blue above.
fn sunset_sky(d: [f32; 3]) -> [f32; 3] {
    sky(
        d,
        &Sky {
            sun: sun_direction(3.0, 100.0),
            sun_radiance: [900.0, 420.0, 130.0],
            horizon: [1.0, 0.5, 0.25],
            zenith: [0.1, 0.14, 0.38],
            brightness: 0.3,
            glow: [1.3, 0.55, 0.2],
            cloud_threshold: 0.5,
            cloud_radiance: 0.35,
            ground_light: [0.35, 0.22, 0.14],
        },
    )
}

/// Broken cloud: the sun 50 degrees up between many bright clouds.
fn partly_cloudy_sky(d: [f32; 3]) -> [f32; 3] {
    sky(
        d,
        &Sky {
            sun: sun_direction(50.0, -150.0),
            sun_radiance: [1100.0, 1050.0, 950.0],
            horizon: [0.85, 0.9, 1.0],
            zenith: [0.22, 0.4, 0.9],
            brightness: 0.45,
            glow: [1.0; 3],
            cloud_threshold: 0.42,
            cloud_radiance: 0.9,
            ground_light: [0.9, 0.88, 0.82],
        },
    )
}

fn overcast(d: [f32; 3]) -> [f32; 3] {
    if d[1] < 0.0 {
        return paving(d, [0.45, 0.45, 0.46]);
    }
    // CIE standard overcast sky: luminance (1 + 2 cos theta) / 3 of the zenith's.
    let gradient = (1.0 + 2.0 * d[1]) / 3.0;
    let texture = 0.9 + 0.2 * value_noise([d[0] * 4.0, d[1] * 8.0, d[2] * 4.0]);
    scale([0.95, 0.97, 1.0], 0.6 * gradient * texture)
}

/// A box room seen from its middle at 1.6 m: plank floor, four tinted walls, rectangular
/// ceiling lights, an optional barred window on the -Z wall.
struct Room {
    /// Half extents in x and z; the ceiling height.
    half_x: f32,
    half_z: f32,
    ceiling: f32,
    floor: [f32; 3],
    /// Walls at +X, -X, +Z, -Z.
    walls: [[f32; 3]; 4],
    ceiling_colour: [f32; 3],
    /// Ceiling panels as (centre x, centre z, half size x, half size z).
    panels: &'static [[f32; 4]],
    panel_radiance: [f32; 3],
    /// Window half width and radiance at its bottom and top; `None` for a windowless room.
    window: Option<(f32, [f32; 3], [f32; 3])>,
    ambient: f32,
}

fn room(d: [f32; 3], room: &Room) -> [f32; 3] {
    let eye = [0.0f32, 1.6, 0.0];
    let half = [room.half_x, 0.0, room.half_z];
    let (floor, ceiling) = (0.0f32, room.ceiling);
    let t_plane = |k: usize, target: f32| {
        if d[k].abs() < 1e-6 {
            f32::INFINITY
        } else {
            (target - eye[k]) / d[k]
        }
    };
    let candidates = [
        (t_plane(0, half[0].copysign(d[0])), 0usize),
        (t_plane(1, if d[1] > 0.0 { ceiling } else { floor }), 1),
        (t_plane(2, half[2].copysign(d[2])), 2),
    ];
    let (t, axis) =
        candidates
            .iter()
            .copied()
            .filter(|(t, _)| *t > 0.0)
            .fold(
                (f32::INFINITY, 0),
                |best, c| if c.0 < best.0 { c } else { best },
            );
    let p = [0, 1, 2].map(|k| eye[k] + d[k] * t);
    let ambient = room.ambient;
    let window = room.window.filter(|&(half_width, _, _)| {
        axis == 2 && d[2] < 0.0 && p[0].abs() < half_width && (0.9..2.3).contains(&p[1])
    });
    if let Some((_, bottom, top)) = window {
        let bar = p[0].abs() < 0.03 || (p[1] - 1.6).abs() < 0.03;
        return if bar {
            [0.15, 0.15, 0.15]
        } else {
            mix(bottom, top, (p[1] - 0.9) / 1.4)
        };
    }
    match axis {
        1 if d[1] < 0.0 => {
            // Planks 0.2 m wide along x, with per-plank tone and grain.
            let plank = (p[2] / 0.2).floor();
            let tone = 0.75 + 0.5 * value_noise([plank * 7.3, 0.0, 0.0]);
            let grain = 0.85 + 0.3 * value_noise([p[0] * 2.0, plank, p[2] * 40.0]);
            let joint = if (p[2] / 0.2).fract() < 0.04 {
                0.5
            } else {
                1.0
            };
            scale(room.floor, ambient * tone * grain * joint)
        }
        1 => {
            let lit = room
                .panels
                .iter()
                .any(|&[cx, cz, hx, hz]| (p[0] - cx).abs() < hx && (p[2] - cz).abs() < hz);
            if lit {
                room.panel_radiance
            } else {
                scale(room.ceiling_colour, 0.35)
            }
        }
        _ => {
            let wall = match (axis, p[axis] > 0.0) {
                (0, true) => room.walls[0],
                (0, false) => room.walls[1],
                (_, true) => room.walls[2],
                _ => room.walls[3],
            };
            let skirting = if p[1] < 0.12 { 0.4 } else { 1.0 };
            let shade = 0.8 + 0.4 * (p[1] / ceiling);
            scale(wall, ambient * shade * skirting)
        }
    }
}

/// A 6 m x 3 m x 5 m room with two cool ceiling panels and a daylight window
/// (`procedural/interior-room-v1`).
fn interior_room(d: [f32; 3]) -> [f32; 3] {
    room(
        d,
        &Room {
            half_x: 3.0,
            half_z: 2.5,
            ceiling: 3.0,
            floor: [0.42, 0.27, 0.15],
            walls: [
                [0.75, 0.68, 0.55],
                [0.55, 0.62, 0.7],
                [0.7, 0.5, 0.45],
                [0.78, 0.76, 0.7],
            ],
            ceiling_colour: [0.8, 0.8, 0.78],
            panels: &[[-1.4, 0.0, 0.6, 0.35], [1.4, 0.0, 0.6, 0.35]],
            panel_radiance: [12.0, 11.5, 10.0],
            window: Some((1.2, [2.5, 2.7, 3.2], [1.2, 1.7, 3.0])),
            ambient: 0.3,
        },
    )
}

/// A small living room at night: warm tungsten light, cream and terracotta walls, dark floor,
/// a dusk-blue window.
fn interior_warm(d: [f32; 3]) -> [f32; 3] {
    room(
        d,
        &Room {
            half_x: 2.2,
            half_z: 2.0,
            ceiling: 2.6,
            floor: [0.25, 0.14, 0.08],
            walls: [
                [0.85, 0.75, 0.58],
                [0.7, 0.38, 0.28],
                [0.82, 0.72, 0.6],
                [0.6, 0.55, 0.45],
            ],
            ceiling_colour: [0.85, 0.8, 0.7],
            panels: &[[0.0, 0.6, 0.3, 0.3]],
            panel_radiance: [22.0, 14.0, 6.5],
            window: Some((0.8, [0.25, 0.3, 0.5], [0.08, 0.12, 0.3])),
            ambient: 0.22,
        },
    )
}

/// A photo studio: neutral grey room, two large soft boxes, no window. Light with no colour
/// cast, which suits backplate photographs.
fn interior_studio(d: [f32; 3]) -> [f32; 3] {
    room(
        d,
        &Room {
            half_x: 4.0,
            half_z: 4.0,
            ceiling: 3.5,
            floor: [0.35, 0.35, 0.35],
            walls: [
                [0.5, 0.5, 0.5],
                [0.5, 0.5, 0.5],
                [0.55, 0.55, 0.55],
                [0.45, 0.45, 0.45],
            ],
            ceiling_colour: [0.4, 0.4, 0.4],
            panels: &[[-1.6, 1.2, 0.9, 0.9], [1.8, -0.6, 0.6, 1.2]],
            panel_radiance: [9.0, 9.0, 9.0],
            window: None,
            ambient: 0.3,
        },
    )
}

/// An open-plan office: a grid of cool fluorescent panels, pale walls, a wide window.
fn interior_office(d: [f32; 3]) -> [f32; 3] {
    room(
        d,
        &Room {
            half_x: 5.0,
            half_z: 4.0,
            ceiling: 2.8,
            floor: [0.3, 0.3, 0.32],
            walls: [
                [0.8, 0.8, 0.78],
                [0.78, 0.8, 0.8],
                [0.7, 0.72, 0.75],
                [0.8, 0.8, 0.8],
            ],
            ceiling_colour: [0.85, 0.85, 0.85],
            panels: &[
                [-2.5, -2.0, 0.3, 0.6],
                [0.0, -2.0, 0.3, 0.6],
                [2.5, -2.0, 0.3, 0.6],
                [-2.5, 1.0, 0.3, 0.6],
                [0.0, 1.0, 0.3, 0.6],
                [2.5, 1.0, 0.3, 0.6],
            ],
            panel_radiance: [9.0, 10.0, 11.0],
            window: Some((4.0, [3.0, 3.1, 3.3], [1.6, 2.0, 3.2])),
            ambient: 0.35,
        },
    )
}

fn dot(a: [f32; 3], b: [f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn normalize(a: [f32; 3]) -> [f32; 3] {
    let n = dot(a, a).sqrt();
    a.map(|c| c / n)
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

    /// Evaluates the shader's reconstruction E(n) = sum c_i p_i(n) on the CPU.
    fn irradiance(coefficients: &[[f32; 3]; 9], n: [f64; 3]) -> [f64; 3] {
        let basis = sh_basis(n);
        let mut e = [0.0; 3];
        for i in 0..9 {
            for k in 0..3 {
                e[k] += coefficients[i][k] as f64 * basis[i] / SH_CONSTANTS[i];
            }
        }
        e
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
    fn constant_sky_gives_pi_times_radiance_everywhere() {
        let sh = constant_map([1.0, 2.0, 0.5], 256).irradiance_sh();
        for n in [
            [0.0, 1.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.6, -0.8, 0.0],
            [0.0, 0.0, -1.0],
        ] {
            let e = irradiance(&sh, n);
            for (k, l) in [1.0, 2.0, 0.5].iter().enumerate() {
                assert!(
                    (e[k] - std::f64::consts::PI * l).abs() < 1e-3 * l,
                    "{e:?} at {n:?}"
                );
            }
        }
    }

    /// L(w) = 1 + w_y is band-limited to band 1, so its irradiance is exactly
    /// pi + (2 pi / 3) n_y and 9 coefficients reproduce it.
    #[test]
    fn linear_sky_gives_the_closed_form_irradiance() {
        let map = EnvironmentMap::from_fn(512, 256, |d| [1.0 + d[1]; 3]);
        let sh = map.irradiance_sh();
        for n in [
            [0.0, 1.0, 0.0],
            [0.0, -1.0, 0.0],
            [0.8, 0.6, 0.0],
            [0.0, 0.0, 1.0],
        ] {
            let expected = std::f64::consts::PI + 2.0 * std::f64::consts::PI / 3.0 * n[1];
            let e = irradiance(&sh, n)[0];
            assert!(
                (e - expected).abs() < 2e-3,
                "E({n:?}) = {e}, expected {expected}"
            );
        }
    }

    #[test]
    fn mip_chain_preserves_the_mean_and_ends_at_one_texel() {
        let map = EnvironmentLibrary::procedural().get(0).unwrap().map.clone();
        let chain = map.mip_chain();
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
        assert_eq!(coarse, fine.half_size());
    }

    #[test]
    fn procedural_set_is_deterministic_and_distinct() {
        let a = EnvironmentLibrary::procedural();
        let b = EnvironmentLibrary::procedural();
        assert_eq!(a, b);
        let ids: Vec<_> = a.iter().map(|e| e.id.as_str()).collect();
        assert_eq!(
            ids,
            [
                "procedural/clear-sky-v1",
                "procedural/overcast-v1",
                "procedural/interior-room-v1",
                "procedural/noon-sky-v1",
                "procedural/morning-sky-v1",
                "procedural/sunset-v1",
                "procedural/partly-cloudy-v1",
                "procedural/interior-warm-v1",
                "procedural/interior-studio-v1",
                "procedural/interior-office-v1",
            ]
        );
        let hashes: std::collections::BTreeSet<_> = a.iter().map(|e| e.sha256.clone()).collect();
        assert_eq!(hashes.len(), ids.len());
        for env in a.iter() {
            assert!(
                env.map
                    .texels
                    .iter()
                    .all(|t| t.iter().all(|c| c.is_finite() && *c >= 0.0)),
                "{}",
                env.id
            );
        }
        // The sun makes the clear sky far brighter above than below; the room's lights are HDR.
        let max = |e: &Environment| e.map.texels.iter().map(|t| t[0]).fold(0.0, f32::max);
        assert!(max(a.get(0).unwrap()) > 1000.0);
        assert!(max(a.get(2).unwrap()) > 5.0);
    }

    /// The sun disk is the brightest texel; its row gives the elevation each sky was made with,
    /// and the lower the sun the redder its light.
    #[test]
    fn skies_put_the_sun_at_their_elevation_and_colour_low_suns() {
        let library = EnvironmentLibrary::procedural();
        let sun = |id: &str| {
            let env = library.iter().find(|e| e.id == id).unwrap();
            let (i, t) = env
                .map
                .texels
                .iter()
                .enumerate()
                .max_by(|a, b| a.1[1].total_cmp(&b.1[1]))
                .unwrap();
            let d = texel_direction(
                i % env.map.width,
                i / env.map.width,
                env.map.width,
                env.map.height,
            );
            (d[1].asin().to_degrees(), t[2] / t[0])
        };
        let mut previous_blue = f32::INFINITY;
        for (id, elevation) in [
            ("procedural/noon-sky-v1", 72.0),
            ("procedural/partly-cloudy-v1", 50.0),
            ("procedural/clear-sky-v1", 38.4),
            ("procedural/morning-sky-v1", 14.0),
            ("procedural/sunset-v1", 3.0),
        ] {
            let (found, blue_over_red) = sun(id);
            assert!(
                (found - elevation).abs() < 1.5,
                "{id}: sun at {found} degrees"
            );
            assert!(
                blue_over_red <= previous_blue,
                "{id}: blue/red {blue_over_red}"
            );
            previous_blue = blue_over_red;
        }
        assert!(previous_blue < 0.2, "the sunset sun is orange");
    }

    fn write_exr(path: &Path, width: usize, height: usize, value: f32) {
        exr::prelude::write_rgb_file(path, width, height, |_, _| (value, value * 0.5, 0.0))
            .unwrap();
    }

    #[test]
    fn folder_loads_exr_and_hdr_sorted_with_hashes() {
        let dir = tempfile::tempdir().unwrap();
        write_exr(&dir.path().join("b_sky.exr"), 64, 32, 2.0);
        let hdr = image::Rgb32FImage::from_pixel(32, 16, image::Rgb([0.5, 1.5, 3.0]));
        image::DynamicImage::ImageRgb32F(hdr)
            .save(dir.path().join("a_room.hdr"))
            .unwrap();
        std::fs::write(dir.path().join(".DS_Store"), b"junk").unwrap();
        let library = EnvironmentLibrary::from_folder(dir.path()).unwrap();
        let ids: Vec<_> = library.iter().map(|e| e.id.as_str()).collect();
        assert_eq!(ids, ["file/a_room.hdr", "file/b_sky.exr"]);
        let room = library.get(0).unwrap();
        assert_eq!((room.map.width, room.map.height), (32, 16));
        assert_eq!(room.map.texels[5], [0.5, 1.5, 3.0]);
        let sky = library.get(1).unwrap();
        assert_eq!(sky.map.texels[100], [2.0, 1.0, 0.0]);
        let bytes = std::fs::read(dir.path().join("b_sky.exr")).unwrap();
        assert_eq!(sky.sha256, hex::encode(Sha256::digest(&bytes)));
    }

    #[test]
    fn folder_errors_name_the_folder_or_file() {
        let dir = tempfile::tempdir().unwrap();
        let missing = dir.path().join("nope");
        let err = EnvironmentLibrary::from_folder(&missing).unwrap_err();
        assert!(matches!(err, EnvironmentError::Folder { .. }));
        assert!(err.to_string().contains("nope"), "{err}");

        let err = EnvironmentLibrary::from_folder(dir.path()).unwrap_err();
        assert!(matches!(err, EnvironmentError::EmptyFolder { .. }), "{err}");

        std::fs::write(dir.path().join("broken.exr"), b"not an exr").unwrap();
        let err = EnvironmentLibrary::from_folder(dir.path()).unwrap_err();
        assert!(
            matches!(
                err,
                EnvironmentError::Decode {
                    format: "OpenEXR",
                    ..
                }
            ),
            "{err}"
        );
        assert!(err.to_string().contains("broken.exr"), "{err}");
        std::fs::remove_file(dir.path().join("broken.exr")).unwrap();

        std::fs::write(dir.path().join("notes.txt"), b"hello").unwrap();
        let err = EnvironmentLibrary::from_folder(dir.path()).unwrap_err();
        assert!(matches!(err, EnvironmentError::Unsupported { .. }), "{err}");
        assert!(err.to_string().contains("notes.txt"), "{err}");
        std::fs::remove_file(dir.path().join("notes.txt")).unwrap();

        write_exr(&dir.path().join("square.exr"), 32, 32, 1.0);
        let err = EnvironmentLibrary::from_folder(dir.path()).unwrap_err();
        assert!(
            matches!(
                err,
                EnvironmentError::NotEquirectangular {
                    width: 32,
                    height: 32,
                    ..
                }
            ),
            "{err}"
        );
        std::fs::remove_file(dir.path().join("square.exr")).unwrap();

        // Found by fuzzing (fuzz/ target `environment`): a header claiming 65536x32768 texels
        // made the decoder allocate them (an abort, not an error). Now the claim is refused from
        // the header, for both formats.
        let claims: [(&str, &[u8], (usize, usize)); 2] = [
            (
                "huge.exr",
                include_bytes!("../../../tests/corpus/environment/huge_claim.exr"),
                (65536, 32768),
            ),
            (
                "huge.hdr",
                b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 1000000 +X 2000000\n\x80\x40\x20\x80",
                (2_000_000, 1_000_000),
            ),
        ];
        for (name, bytes, claimed) in claims {
            std::fs::write(dir.path().join(name), bytes).unwrap();
            let err = EnvironmentLibrary::from_folder(dir.path()).unwrap_err();
            assert!(
                matches!(err, EnvironmentError::TooLarge { width, height, .. } if (width, height) == claimed),
                "{name}: {err}"
            );
            assert!(
                err.to_string().contains(name) && err.to_string().contains("16384x8192"),
                "{err}"
            );
            std::fs::remove_file(dir.path().join(name)).unwrap();
        }

        write_exr(&dir.path().join("negative.exr"), 32, 16, -1.0);
        let err = EnvironmentLibrary::from_folder(dir.path()).unwrap_err();
        assert!(
            matches!(err, EnvironmentError::BadRadiance { col: 0, row: 0, .. }),
            "{err}"
        );
    }
}
