//! The writing stage: labels, encoded images and the record of each accepted sample, staged
//! under temporary names on the rayon workers, then committed (fsync and rename) and their
//! directories synced before the journal records them.

use std::collections::BTreeSet;
use std::path::Path;
use std::time::Instant;

use pdhuman_camera::{CropBox, WeakPerspective};
use pdhuman_format::files::{self, StagedFile};
use pdhuman_format::layout::{self, ImageKind};
use pdhuman_format::record::{FileRef, SampleFiles, SampleRecord, sample_id};
use pdhuman_recipe::RgbFormat;
use pdhuman_render::RenderedImages;
use rayon::prelude::*;

use crate::labels;

use super::GenerateError;
use super::pipeline::SplitRun;
use super::record::{SampleLabels, sample_record};
use super::test::Accepted;
use super::timing::Stage;

/// Encodes and stages a batch's files on the rayon workers, then commits them (fsync and rename)
/// on this thread, whose waits leave the workers' cores to the other stages. Returns the
/// records once every file is in place; on an error, the files not yet committed are removed.
pub(super) fn write_batch(
    run: &SplitRun,
    batch: Vec<Accepted>,
) -> Result<Vec<SampleRecord>, GenerateError> {
    let finished: Vec<(SampleRecord, Vec<StagedFile>)> = batch
        .into_par_iter()
        .map(|accepted| finish_sample(run, accepted))
        .collect::<Result<_, _>>()?;
    let committing = Instant::now();
    let mut records = Vec::with_capacity(finished.len());
    let mut directories = BTreeSet::new();
    for (record, staged) in finished {
        for file in staged {
            directories.extend(file.path().parent().map(Path::to_path_buf));
            file.commit()?;
        }
        records.push(record);
    }
    // The caller journals these records as done: their renames must be durable first.
    for dir in &directories {
        files::sync_directory(dir)?;
    }
    run.clock.add(Stage::Commit, committing);
    Ok(records)
}

/// Labels, staged files and the record of one accepted sample.
fn finish_sample(
    run: &SplitRun,
    accepted: Accepted,
) -> Result<(SampleRecord, Vec<StagedFile>), GenerateError> {
    let Accepted {
        pending,
        mut images,
        distortion,
        tau,
        bbox,
    } = accepted;
    let draw = &pending.draw;
    let intrinsics = &draw.camera.intrinsics;
    let camera_err = |source| GenerateError::Camera {
        split: run.split,
        index: pending.index,
        source,
    };
    let crop = CropBox::around_bbox(bbox, 1.0).map_err(camera_err)?;
    let weak = WeakPerspective::new(intrinsics, draw.t_z(), crop).map_err(camera_err)?;
    let joints2d: Vec<[f64; 2]> = draw
        .joints_cam
        .iter()
        .map(|&j| {
            intrinsics
                .project(j)
                .expect("drawing rejects joints behind the near plane")
        })
        .collect();
    let joints_visible = match &images {
        Some(images) => labels::joints_visible(&draw.joints_cam, intrinsics, &images.depth),
        None => draw
            .joints_cam
            .iter()
            .map(|&j| labels::in_frame(intrinsics, j).is_some())
            .collect(),
    };
    let (files, staged) = match &mut images {
        Some(images) => {
            let id = sample_id(pending.index);
            let (files, staged) = write_images(run, &id, images, &distortion)?;
            (Some(files), staged)
        }
        None => (None, Vec::new()),
    };
    let labels = SampleLabels {
        tau,
        bbox,
        weak,
        joints2d,
        joints_visible,
        rendered: images.is_some(),
    };
    Ok((sample_record(run, &pending, labels, files), staged))
}

/// Finishes the RGB image (the run's image filter, FXAA or nothing), encodes the five images,
/// stages them (see [`files::stage`]) and returns their references and the staged files, which
/// the caller commits.
fn write_images(
    run: &SplitRun,
    id: &str,
    images: &mut RenderedImages,
    distortion: &[f32],
) -> Result<(SampleFiles, Vec<StagedFile>), GenerateError> {
    let image = &run.inputs.recipe.image;
    let (w, h) = (images.width, images.height);
    let encoding = Instant::now();
    run.image_filter.apply(images);
    let (rgb_bytes, rgb_ext) = match image.rgb_format {
        RgbFormat::Png => (files::encode_rgb_png(&images.rgb, w, h)?, "png"),
        RgbFormat::Jpeg => (
            files::encode_rgb_jpeg(&images.rgb, w, h, image.jpeg_quality)?,
            "jpg",
        ),
    };
    let encoded = [
        (ImageKind::Rgb, rgb_ext, rgb_bytes),
        (
            ImageKind::Iuv,
            "png",
            files::encode_iuv_png(&images.part, &images.uv, w, h)?,
        ),
        (
            ImageKind::Depth,
            "exr",
            files::encode_exr_channel(&images.depth, w, h, "Z")?,
        ),
        (
            ImageKind::Distortion,
            "exr",
            files::encode_exr_channel(distortion, w, h, "Y")?,
        ),
        (
            ImageKind::Mask,
            "png",
            files::encode_mask_png(&images.mask, w, h)?,
        ),
    ];
    run.clock.add(Stage::Encode, encoding);
    let writing = Instant::now();
    let mut refs = Vec::with_capacity(encoded.len());
    let mut staged = Vec::with_capacity(encoded.len());
    for (kind, ext, bytes) in encoded {
        let path = layout::image_path(run.split, kind, id, ext);
        staged.push(files::stage(&run.out_dir.join(&path), &bytes)?);
        refs.push(FileRef {
            path,
            sha256: files::sha256_hex(&bytes),
        });
    }
    run.clock.add(Stage::Write, writing);
    let [rgb, iuv, depth, distortion, mask] =
        <[FileRef; 5]>::try_from(refs).expect("five images were written");
    Ok((
        SampleFiles {
            rgb,
            iuv,
            depth,
            distortion,
            mask,
        },
        staged,
    ))
}
