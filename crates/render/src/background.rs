//! Background photographs (PNG/JPEG) shown behind the body instead of an environment map.
//!
//! A photograph has no depth and no known lens, so it is not re-projected: it is the backplate of
//! the frame, cover-cropped to the image's aspect ratio (zoomed, shifted and mirrored per sample)
//! and resampled to the image size. The body is still lit by an environment map; the caller tints
//! that light with the backplate's mean colour ([`Backplate::mean_linear`]).
//!
//! Files are hashed and their headers checked when the library is made; the pixels are decoded
//! only when a frame needs them (so a library of hundreds of photographs costs no memory), and
//! a file whose bytes changed since is an error rather than a silently different dataset.

use std::io::Cursor;
use std::path::{Path, PathBuf};

use image::imageops::FilterType;
use sha2::{Digest, Sha256};

use crate::srgb::srgb_to_linear;

/// One background photograph.
#[derive(Clone, Debug, PartialEq)]
pub struct Background {
    /// Stable id: `file/<file name>`.
    pub id: String,
    /// sha256 of the file's bytes.
    pub sha256: String,
    pub path: PathBuf,
    pub width: u32,
    pub height: u32,
}

/// The photographs a generator may put behind the body, in a fixed order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BackgroundLibrary {
    backgrounds: Vec<Background>,
}

/// Which part of the photograph a frame shows.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BackplateView {
    /// >= 1: 1 is the largest crop of the frame's aspect ratio, 2 shows half its width.
    pub zoom: f32,
    /// Where the crop sits in the room left around it, `[x, y]` in [0, 1] (0.5 = centred).
    pub centre: [f32; 2],
    /// Mirror left to right.
    pub mirrored: bool,
}

/// A photograph cropped and resampled to a frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Backplate {
    pub width: u32,
    pub height: u32,
    /// sRGB RGBA8, row 0 at the top, `width * height * 4` bytes.
    pub rgba: Vec<u8>,
    /// Mean linear RGB of the plate.
    pub mean_linear: [f32; 3],
}

/// Why background photographs could not be used.
#[derive(Debug, thiserror::Error)]
pub enum BackgroundError {
    #[error("background folder {path}: cannot be read: {source}")]
    Folder {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("background folder {path}: expected at least one .png, .jpg or .jpeg file, found none")]
    EmptyFolder { path: PathBuf },
    #[error("background file {path}: unsupported type; expected a .png, .jpg or .jpeg photograph")]
    Unsupported { path: PathBuf },
    #[error("background file {path}: cannot be read: {source}")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("background file {path}: not a valid image: {message}")]
    Decode { path: PathBuf, message: String },
    #[error(
        "background file {path}: changed since the dataset started (sha256 {expected}, now {found}); restart the run"
    )]
    Changed {
        path: PathBuf,
        expected: String,
        found: String,
    },
    #[error("backplate of {path}: {field}: expected {expected}, found {found}")]
    InvalidView {
        path: PathBuf,
        field: &'static str,
        expected: &'static str,
        found: String,
    },
}

impl BackgroundLibrary {
    /// Every `.png`, `.jpg` and `.jpeg` file of `folder`, sorted by file name (hidden files and
    /// sub-folders skipped); any other file is an error naming it.
    pub fn from_folder(folder: &Path) -> Result<Self, BackgroundError> {
        let folder_error = |source| BackgroundError::Folder {
            path: folder.to_path_buf(),
            source,
        };
        let mut paths = Vec::new();
        for entry in std::fs::read_dir(folder).map_err(folder_error)? {
            let entry = entry.map_err(folder_error)?;
            let path = entry.path();
            if !entry.file_name().to_string_lossy().starts_with('.') && !path.is_dir() {
                paths.push(path);
            }
        }
        paths.sort();
        if paths.is_empty() {
            return Err(BackgroundError::EmptyFolder {
                path: folder.to_path_buf(),
            });
        }
        Self::from_files(&paths)
    }

    /// The given photographs, in the given order.
    pub fn from_files(paths: &[PathBuf]) -> Result<Self, BackgroundError> {
        let backgrounds = paths
            .iter()
            .map(|p| Background::open(p))
            .collect::<Result<_, _>>()?;
        Ok(BackgroundLibrary { backgrounds })
    }

    pub fn len(&self) -> usize {
        self.backgrounds.len()
    }

    pub fn is_empty(&self) -> bool {
        self.backgrounds.is_empty()
    }

    pub fn get(&self, index: usize) -> Option<&Background> {
        self.backgrounds.get(index)
    }

    pub fn iter(&self) -> impl Iterator<Item = &Background> {
        self.backgrounds.iter()
    }
}

impl Background {
    fn open(path: &Path) -> Result<Self, BackgroundError> {
        let extension = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase());
        if !matches!(extension.as_deref(), Some("png" | "jpg" | "jpeg")) {
            return Err(BackgroundError::Unsupported {
                path: path.to_path_buf(),
            });
        }
        let bytes = read(path)?;
        let (width, height) = image::ImageReader::new(Cursor::new(&bytes))
            .with_guessed_format()
            .map_err(|e| decode_error(path, e.to_string()))?
            .into_dimensions()
            .map_err(|e| decode_error(path, e.to_string()))?;
        let file_name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        Ok(Background {
            id: format!("file/{file_name}"),
            sha256: hex::encode(Sha256::digest(&bytes)),
            path: path.to_path_buf(),
            width,
            height,
        })
    }

    /// Decodes the photograph and cuts the frame's backplate from it: the crop of the frame's
    /// aspect ratio, `1 / zoom` of the largest such crop, placed by `view.centre`, resampled
    /// with a triangle filter as wide as the scale (so downscaling averages, not aliases).
    pub fn backplate(
        &self,
        width: u32,
        height: u32,
        view: &BackplateView,
    ) -> Result<Backplate, BackgroundError> {
        let invalid = |field, expected, found: String| BackgroundError::InvalidView {
            path: self.path.clone(),
            field,
            expected,
            found,
        };
        if width == 0 || height == 0 {
            return Err(invalid(
                "size",
                "a non-zero width and height",
                format!("{width}x{height}"),
            ));
        }
        if !(view.zoom.is_finite() && view.zoom >= 1.0) {
            return Err(invalid("zoom", "a finite zoom >= 1", view.zoom.to_string()));
        }
        if !view.centre.iter().all(|c| (0.0..=1.0).contains(c)) {
            return Err(invalid(
                "centre",
                "coordinates in [0, 1]",
                format!("{:?}", view.centre),
            ));
        }
        let bytes = read(&self.path)?;
        let found = hex::encode(Sha256::digest(&bytes));
        if found != self.sha256 {
            return Err(BackgroundError::Changed {
                path: self.path.clone(),
                expected: self.sha256.clone(),
                found,
            });
        }
        let photo = image::load_from_memory(&bytes)
            .map_err(|e| decode_error(&self.path, e.to_string()))?
            .to_rgb8();
        let (crop_x, crop_y, crop_w, crop_h) =
            crop_rect(photo.width(), photo.height(), width, height, view);
        let cropped = image::imageops::crop_imm(&photo, crop_x, crop_y, crop_w, crop_h).to_image();
        let mut plate = image::imageops::resize(&cropped, width, height, FilterType::Triangle);
        if view.mirrored {
            image::imageops::flip_horizontal_in_place(&mut plate);
        }
        let mut sum = [0.0f64; 3];
        for p in plate.pixels() {
            for k in 0..3 {
                sum[k] += srgb_to_linear(p.0[k]);
            }
        }
        let count = f64::from(width) * f64::from(height);
        Ok(Backplate {
            width,
            height,
            rgba: plate
                .pixels()
                .flat_map(|p| [p.0[0], p.0[1], p.0[2], 255])
                .collect(),
            mean_linear: sum.map(|s| (s / count) as f32),
        })
    }
}

/// The crop `(x, y, w, h)` in photo pixels: the largest rectangle of the frame's aspect ratio,
/// shrunk by the zoom, placed at `centre` of the room left around it. At least 1x1.
fn crop_rect(
    photo_w: u32,
    photo_h: u32,
    width: u32,
    height: u32,
    view: &BackplateView,
) -> (u32, u32, u32, u32) {
    let aspect = f64::from(width) / f64::from(height);
    let (pw, ph) = (f64::from(photo_w), f64::from(photo_h));
    let cover_w = pw.min(ph * aspect);
    let crop_w = (cover_w / f64::from(view.zoom)).round().clamp(1.0, pw);
    let crop_h = (cover_w / aspect / f64::from(view.zoom))
        .round()
        .clamp(1.0, ph);
    let x = (f64::from(view.centre[0]) * (pw - crop_w)).round();
    let y = (f64::from(view.centre[1]) * (ph - crop_h)).round();
    (x as u32, y as u32, crop_w as u32, crop_h as u32)
}

fn read(path: &Path) -> Result<Vec<u8>, BackgroundError> {
    std::fs::read(path).map_err(|source| BackgroundError::Read {
        path: path.to_path_buf(),
        source,
    })
}

fn decode_error(path: &Path, message: String) -> BackgroundError {
    BackgroundError::Decode {
        path: path.to_path_buf(),
        message,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const CENTRED: BackplateView = BackplateView {
        zoom: 1.0,
        centre: [0.5, 0.5],
        mirrored: false,
    };

    /// A 200x100 photo: left half red, right half blue, and a green top-left 10x10 corner.
    fn write_photo(path: &Path) {
        let photo = image::RgbImage::from_fn(200, 100, |x, y| {
            if x < 10 && y < 10 {
                image::Rgb([0, 255, 0])
            } else if x < 100 {
                image::Rgb([255, 0, 0])
            } else {
                image::Rgb([0, 0, 255])
            }
        });
        photo.save(path).unwrap();
    }

    #[test]
    fn crops_cover_the_frame_and_follow_zoom_and_centre() {
        // A square frame from a 200x100 photo: a 100x100 crop, centred at x = 50.
        assert_eq!(crop_rect(200, 100, 64, 64, &CENTRED), (50, 0, 100, 100));
        let left = BackplateView {
            centre: [0.0, 0.5],
            ..CENTRED
        };
        assert_eq!(crop_rect(200, 100, 64, 64, &left), (0, 0, 100, 100));
        // A wide frame from a tall photo: full width, height = width / aspect.
        assert_eq!(crop_rect(100, 300, 200, 100, &CENTRED), (0, 125, 100, 50));
        let zoomed = BackplateView {
            zoom: 2.0,
            centre: [1.0, 1.0],
            ..CENTRED
        };
        assert_eq!(crop_rect(200, 100, 64, 64, &zoomed), (150, 50, 50, 50));
    }

    #[test]
    fn backplates_show_the_crop_mirrored_on_request_with_its_mean() {
        let dir = tempfile::tempdir().unwrap();
        write_photo(&dir.path().join("b.png"));
        let library = BackgroundLibrary::from_folder(dir.path()).unwrap();
        let photo = library.get(0).unwrap();
        assert_eq!(
            (photo.id.as_str(), photo.width, photo.height),
            ("file/b.png", 200, 100)
        );
        let left = BackplateView {
            centre: [0.0, 0.0],
            ..CENTRED
        };
        let plate = photo.backplate(20, 20, &left).unwrap();
        assert_eq!(plate.rgba.len(), 20 * 20 * 4);
        // The crop is the red left half with the green corner (a tenth of its side).
        assert_eq!(&plate.rgba[0..4], &[0, 255, 0, 255]);
        let centre = (10 * 20 + 10) * 4;
        assert_eq!(&plate.rgba[centre..centre + 4], &[255, 0, 0, 255]);
        assert!(
            plate.mean_linear[0] > 0.95 && plate.mean_linear[2] == 0.0,
            "{:?}",
            plate.mean_linear
        );
        let mirrored = photo
            .backplate(
                20,
                20,
                &BackplateView {
                    mirrored: true,
                    ..left
                },
            )
            .unwrap();
        assert_eq!(&mirrored.rgba[19 * 4..20 * 4], &[0, 255, 0, 255]);
        // Centred: half red, half blue.
        let plate = photo.backplate(20, 20, &CENTRED).unwrap();
        assert_eq!(&plate.rgba[0..3], &[255, 0, 0]);
        assert_eq!(&plate.rgba[19 * 4..19 * 4 + 3], &[0, 0, 255]);
        assert!(
            (plate.mean_linear[0] - 0.5).abs() < 0.03 && (plate.mean_linear[2] - 0.5).abs() < 0.03
        );
    }

    #[test]
    fn errors_name_the_file_and_changed_files_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let err = BackgroundLibrary::from_folder(dir.path()).unwrap_err();
        assert!(matches!(err, BackgroundError::EmptyFolder { .. }), "{err}");
        std::fs::write(dir.path().join("notes.txt"), b"hello").unwrap();
        let err = BackgroundLibrary::from_folder(dir.path()).unwrap_err();
        assert!(
            matches!(err, BackgroundError::Unsupported { .. })
                && err.to_string().contains("notes.txt"),
            "{err}"
        );
        std::fs::remove_file(dir.path().join("notes.txt")).unwrap();
        std::fs::write(dir.path().join("broken.jpg"), b"not a jpeg").unwrap();
        let err = BackgroundLibrary::from_folder(dir.path()).unwrap_err();
        assert!(
            matches!(err, BackgroundError::Decode { .. }) && err.to_string().contains("broken.jpg"),
            "{err}"
        );
        std::fs::remove_file(dir.path().join("broken.jpg")).unwrap();

        let path = dir.path().join("photo.png");
        write_photo(&path);
        let library = BackgroundLibrary::from_files(std::slice::from_ref(&path)).unwrap();
        let err = library
            .get(0)
            .unwrap()
            .backplate(
                8,
                8,
                &BackplateView {
                    zoom: 0.5,
                    ..CENTRED
                },
            )
            .unwrap_err();
        assert!(
            err.to_string().contains("zoom") && err.to_string().contains("0.5"),
            "{err}"
        );
        image::RgbImage::from_pixel(20, 10, image::Rgb([1, 2, 3]))
            .save(&path)
            .unwrap();
        let err = library
            .get(0)
            .unwrap()
            .backplate(8, 8, &CENTRED)
            .unwrap_err();
        assert!(
            matches!(err, BackgroundError::Changed { .. }) && err.to_string().contains("photo.png"),
            "{err}"
        );
    }
}
