//! Reading a finished dataset directory: its manifest, its records and one sample's images,
//! decoded exactly as the contract (`docs/FORMAT.md` section 1) writes them.

use std::path::{Path, PathBuf};

use pdhuman_format::Split;
use pdhuman_format::finish::read_records;
use pdhuman_format::manifest::DatasetManifest;
use pdhuman_format::record::{FileRef, SampleRecord};

use crate::ExportError;

/// A dataset directory and its `dataset.json`.
#[derive(Debug, Clone)]
pub struct Dataset {
    pub root: PathBuf,
    pub manifest: DatasetManifest,
}

impl Dataset {
    pub fn open(root: &Path) -> Result<Self, ExportError> {
        let manifest = DatasetManifest::read(root)?
            .ok_or_else(|| ExportError::NotADataset(root.to_path_buf()))?;
        Ok(Self {
            root: root.to_path_buf(),
            manifest,
        })
    }

    /// The splits this directory holds, in generation order (train before test).
    pub fn splits(&self) -> Vec<Split> {
        Split::ALL
            .into_iter()
            .filter(|s| self.manifest.splits.contains_key(s))
            .collect()
    }

    /// The records of `split`, in index order; an error listing the splits the dataset holds if
    /// it does not hold this one.
    pub fn records(&self, split: Split) -> Result<Vec<SampleRecord>, ExportError> {
        if !self.manifest.splits.contains_key(&split) {
            return Err(ExportError::UnknownSplit {
                dir: self.root.clone(),
                split,
                available: self.splits(),
            });
        }
        Ok(read_records(&self.root, split)?)
    }

    /// The record of sample `id` of `split`.
    pub fn record(&self, split: Split, id: &str) -> Result<SampleRecord, ExportError> {
        let records = self.records(split)?;
        let count = records.len();
        records
            .into_iter()
            .find(|r| r.id == id)
            .ok_or_else(|| ExportError::UnknownSample {
                dir: self.root.clone(),
                split,
                id: id.to_string(),
                count,
            })
    }

    /// The five image files of `record` (in `ImageKind::ALL`'s order), or an error if the
    /// dataset is records-only.
    pub fn files<'r>(
        &self,
        record: &'r SampleRecord,
        what: &'static str,
    ) -> Result<[&'r FileRef; 5], ExportError> {
        record
            .files
            .as_ref()
            .map(|f| f.all())
            .ok_or_else(|| ExportError::NoImages {
                dir: self.root.clone(),
                split: record.split,
                id: record.id.clone(),
                what,
            })
    }

    /// Reads and decodes the five images of `record`.
    pub fn load_images(
        &self,
        record: &SampleRecord,
        what: &'static str,
    ) -> Result<SampleImages, ExportError> {
        let [rgb, iuv, depth, distortion, mask] = self.files(record, what)?;
        let [width, height] = record.image_size;
        let size = Size { width, height };
        let rgb = decode_rgb(&self.root.join(&rgb.path), size)?;
        let (part, uv) = decode_iuv(&self.root.join(&iuv.path), size)?;
        let depth = decode_exr_channel(&self.root.join(&depth.path), size, "Z")?;
        let distortion = decode_exr_channel(&self.root.join(&distortion.path), size, "Y")?;
        let mask = decode_mask(&self.root.join(&mask.path), size)?;
        Ok(SampleImages {
            width,
            height,
            rgb,
            part,
            uv,
            depth,
            distortion,
            mask,
        })
    }

    /// The part index image and the person mask of `record`, the two images that say where the
    /// bare body and the dressed person are (without decoding the other three).
    pub fn load_person(
        &self,
        record: &SampleRecord,
        what: &'static str,
    ) -> Result<PersonImages, ExportError> {
        let [_, iuv, _, _, mask] = self.files(record, what)?;
        let [width, height] = record.image_size;
        let size = Size { width, height };
        let (part, _) = decode_iuv(&self.root.join(&iuv.path), size)?;
        let mask = decode_mask(&self.root.join(&mask.path), size)?;
        Ok(PersonImages { part, mask })
    }
}

/// [`Dataset::load_person`]'s images, row-major from the top-left pixel.
#[derive(Debug, Clone, PartialEq)]
pub struct PersonImages {
    /// Part index I: 0 background, 1..=24 the SMPL part.
    pub part: Vec<u8>,
    /// The person (body, garments, hair, shoes): 255 seen, 0 not.
    pub mask: Vec<u8>,
}

/// One sample's images, row-major from the top-left pixel.
#[derive(Debug, Clone, PartialEq)]
pub struct SampleImages {
    pub width: u32,
    pub height: u32,
    /// 8-bit sRGB, 3 bytes per pixel.
    pub rgb: Vec<u8>,
    /// Part index I: 0 background, 1..=24 the SMPL part.
    pub part: Vec<u8>,
    /// `[round(U * 65535), round(V * 65535)]`.
    pub uv: Vec<[u16; 2]>,
    /// Camera-space z in metres, 0 on background.
    pub depth: Vec<f32>,
    /// T_z / z, 0 on background.
    pub distortion: Vec<f32>,
    /// The person (body, garments, hair, shoes): 255 seen, 0 not.
    pub mask: Vec<u8>,
}

/// The image size a record promises; every decoded file is checked against it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Size {
    width: u32,
    height: u32,
}

fn read_bytes(path: &Path) -> Result<Vec<u8>, ExportError> {
    std::fs::read(path).map_err(|source| ExportError::Read {
        path: path.to_path_buf(),
        source,
    })
}

fn decode_image(path: &Path, size: Size) -> Result<image::DynamicImage, ExportError> {
    let bytes = read_bytes(path)?;
    let decoded = image::load_from_memory(&bytes).map_err(|source| ExportError::Image {
        path: path.to_path_buf(),
        source,
    })?;
    if (decoded.width(), decoded.height()) != (size.width, size.height) {
        return Err(ExportError::Content {
            path: path.to_path_buf(),
            expected: format!(
                "a {}x{} image (the record's image_size)",
                size.width, size.height
            ),
            found: format!("{}x{}", decoded.width(), decoded.height()),
        });
    }
    Ok(decoded)
}

/// The RGB image (PNG or JPEG, as the recipe chose).
fn decode_rgb(path: &Path, size: Size) -> Result<Vec<u8>, ExportError> {
    let decoded = decode_image(path, size)?;
    if decoded.color() != image::ColorType::Rgb8 {
        return Err(ExportError::Content {
            path: path.to_path_buf(),
            expected: "8-bit RGB".into(),
            found: format!("{:?}", decoded.color()),
        });
    }
    Ok(decoded.into_rgb8().into_raw())
}

/// The 16-bit IUV PNG, split into part index and quantised UV.
fn decode_iuv(path: &Path, size: Size) -> Result<(Vec<u8>, Vec<[u16; 2]>), ExportError> {
    let decoded = decode_image(path, size)?;
    if decoded.color() != image::ColorType::Rgb16 {
        return Err(ExportError::Content {
            path: path.to_path_buf(),
            expected: "a 16-bit RGB PNG".into(),
            found: format!("{:?}", decoded.color()),
        });
    }
    let samples = decoded.into_rgb16().into_raw();
    let mut part = Vec::with_capacity(samples.len() / 3);
    let mut uv = Vec::with_capacity(samples.len() / 3);
    for px in samples.chunks_exact(3) {
        let index = u8::try_from(px[0])
            .ok()
            .filter(|&i| i <= 24)
            .ok_or_else(|| ExportError::Content {
                path: path.to_path_buf(),
                expected: "part indices 0..=24 in the red channel".into(),
                found: px[0].to_string(),
            })?;
        part.push(index);
        uv.push([px[1], px[2]]);
    }
    Ok((part, uv))
}

/// The 8-bit greyscale mask PNG, whose values are 0 and 255 only.
fn decode_mask(path: &Path, size: Size) -> Result<Vec<u8>, ExportError> {
    let decoded = decode_image(path, size)?;
    if decoded.color() != image::ColorType::L8 {
        return Err(ExportError::Content {
            path: path.to_path_buf(),
            expected: "an 8-bit greyscale PNG".into(),
            found: format!("{:?}", decoded.color()),
        });
    }
    let mask = decoded.into_luma8().into_raw();
    if let Some(&value) = mask.iter().find(|&&v| v != 0 && v != 255) {
        return Err(ExportError::Content {
            path: path.to_path_buf(),
            expected: "mask values 0 and 255 only".into(),
            found: value.to_string(),
        });
    }
    Ok(mask)
}

/// A single-channel float32 EXR whose channel is `channel`.
fn decode_exr_channel(path: &Path, size: Size, channel: &str) -> Result<Vec<f32>, ExportError> {
    let read = pdhuman_format::files::decode_exr_channel(&read_bytes(path)?).map_err(|source| {
        ExportError::Exr {
            path: path.to_path_buf(),
            source,
        }
    })?;
    let content = |expected: String, found: String| ExportError::Content {
        path: path.to_path_buf(),
        expected,
        found,
    };
    if (read.width, read.height) != (size.width as usize, size.height as usize) {
        return Err(content(
            format!("a {}x{} image", size.width, size.height),
            format!("{}x{}", read.width, read.height),
        ));
    }
    if read.name != channel {
        return Err(content(
            format!("channel {channel:?}"),
            format!("{:?}", read.name),
        ));
    }
    Ok(read.values)
}

#[cfg(test)]
mod tests {
    use super::*;
    use pdhuman_format::files::{encode_exr_channel, encode_iuv_png, encode_mask_png};

    #[test]
    fn iuv_and_exr_decode_to_what_the_generator_encoded() {
        let dir = tempfile::tempdir().unwrap();
        let size = Size {
            width: 3,
            height: 2,
        };
        let part = [0u8, 1, 24, 7, 0, 3];
        let uv = [
            [0.0, 0.0],
            [0.5, 1.0],
            [0.25, 0.75],
            [1.0, 0.0],
            [0.9, 0.9],
            [0.1, 0.2],
        ];
        let iuv_path = dir.path().join("iuv.png");
        std::fs::write(&iuv_path, encode_iuv_png(&part, &uv, 3, 2).unwrap()).unwrap();
        let (read_part, read_uv) = decode_iuv(&iuv_path, size).unwrap();
        assert_eq!(read_part, part);
        // Background keeps zero UV; 0.5 * 65535 rounds to 32768.
        assert_eq!(
            read_uv,
            vec![
                [0, 0],
                [32768, 65535],
                [16384, 49151],
                [65535, 0],
                [0, 0],
                [6554, 13107]
            ]
        );

        let depth = [0.0f32, 1.25, 2.5, 0.3, 0.0, 9.75];
        let exr_path = dir.path().join("depth.exr");
        std::fs::write(&exr_path, encode_exr_channel(&depth, 3, 2, "Z").unwrap()).unwrap();
        assert_eq!(decode_exr_channel(&exr_path, size, "Z").unwrap(), depth);
        let err = decode_exr_channel(&exr_path, size, "Y")
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("depth.exr: expected channel \"Y\", found \"Z\""),
            "{err}"
        );
        let err = decode_exr_channel(
            &exr_path,
            Size {
                width: 2,
                height: 3,
            },
            "Z",
        )
        .unwrap_err()
        .to_string();
        assert!(err.contains("2x3") && err.contains("3x2"), "{err}");
    }

    #[test]
    fn the_mask_decodes_to_what_the_generator_encoded_and_only_a_binary_grey_png_does() {
        let dir = tempfile::tempdir().unwrap();
        let size = Size {
            width: 3,
            height: 2,
        };
        let mask = [0u8, 255, 255, 0, 0, 255];
        let path = dir.path().join("mask.png");
        std::fs::write(&path, encode_mask_png(&mask, 3, 2).unwrap()).unwrap();
        assert_eq!(decode_mask(&path, size).unwrap(), mask);

        let grey = |values: &[u8], w, h| {
            let mut out = std::io::Cursor::new(Vec::new());
            image::GrayImage::from_raw(w, h, values.to_vec())
                .unwrap()
                .write_to(&mut out, image::ImageFormat::Png)
                .unwrap();
            out.into_inner()
        };
        std::fs::write(&path, grey(&[0, 255, 128, 0, 0, 255], 3, 2)).unwrap();
        let err = decode_mask(&path, size).unwrap_err().to_string();
        assert!(err.contains("values 0 and 255 only, found 128"), "{err}");
        std::fs::write(
            &path,
            encode_iuv_png(&[0; 6], &[[0.0; 2]; 6], 3, 2).unwrap(),
        )
        .unwrap();
        let err = decode_mask(&path, size).unwrap_err().to_string();
        assert!(err.contains("8-bit greyscale PNG, found Rgb16"), "{err}");
    }
}
