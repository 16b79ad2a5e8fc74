//! The checks, and the run that applies them to a dataset: per-sample checks in parallel over
//! samples (results folded in sample order, so the report does not depend on the thread count),
//! then the checks over whole files (protocols, HumanData).

mod body;
mod camera;
mod humandata;
mod keypoints;
pub mod pixels;
mod protocols;
pub mod provenance;
pub mod zolly;

mod weak;

use std::path::Path;

use pdhuman_body::{BodyKeypoints, BodyModel, SmplParams};
use rayon::prelude::*;

pub use humandata::{H36M_HUMAN_DATA, SMPL_54_HUMAN_DATA};
pub use pixels::Labels;
pub use provenance::InputDirs;
pub use zolly::ZollyStats;

use crate::dataset::{Dataset, IMAGE_KINDS, Record, SplitRecords};
use crate::error::CheckError;
use crate::files::{check_rgb, decode_exr, decode_iuv, decode_mask, sha256_hex};
use crate::geometry::{in_image, intrinsics_of, project};
use crate::raycast::RayCaster;
use crate::report::{CheckResult, Probe, Report, Stat};

/// How thoroughly to check.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct CheckOptions {
    /// Ray-cast every pixel instead of a sample.
    pub full: bool,
    /// Run the per-sample checks on the first N samples of each split only.
    pub samples: Option<usize>,
}

/// What every sample is checked against.
struct Context<'a> {
    dataset: &'a Dataset,
    model: &'a BodyModel,
    keypoints: &'a BodyKeypoints,
    parts: Vec<u8>,
    vertex_triangles: Vec<Vec<u32>>,
    options: CheckOptions,
}

/// The per-sample probes, one per check.
struct SampleOutcome {
    schema: Probe,
    camera: Probe,
    body: Probe,
    images: Probe,
    tau: Probe,
    weak: Probe,
    zolly: Probe,
    zolly_stats: ZollyStats,
}

/// Checks a dataset against the body model file at `body_path` and the input files `inputs`
/// locates.
pub fn check_dataset(
    dataset: &Dataset,
    body_path: &Path,
    inputs: &InputDirs,
    options: CheckOptions,
) -> Result<Report, CheckError> {
    let body_bytes = std::fs::read(body_path).map_err(|source| CheckError::Io {
        path: body_path.to_path_buf(),
        source,
    })?;
    let model = BodyModel::load(body_path).map_err(|source| CheckError::Body {
        path: body_path.to_path_buf(),
        source,
    })?;
    let keypoints = BodyKeypoints::load(body_path, &model).map_err(|source| CheckError::Body {
        path: body_path.to_path_buf(),
        source,
    })?;
    let manifest = &dataset.manifest;

    let mut provenance = CheckResult::new("provenance", "files");
    provenance::check_provenance(
        &mut provenance,
        manifest,
        &provenance::BodyFile {
            path: body_path,
            bytes: &body_bytes,
            model: &model,
            keypoints: &keypoints,
        },
        inputs,
    );
    let mut schema = CheckResult::new("schema", "items");
    for split in &dataset.splits {
        check_listing(&mut schema, split, dataset);
    }

    let ctx = Context {
        dataset,
        model: &model,
        keypoints: &keypoints,
        parts: model.triangle_parts(),
        vertex_triangles: pixels::vertex_triangles(model.faces(), model.num_vertices()),
        options,
    };
    let todo: Vec<(&str, &Record)> = dataset
        .splits
        .iter()
        .flat_map(|s| {
            s.records
                .iter()
                .take(options.samples.unwrap_or(usize::MAX))
                .map(move |r| (s.info.name.as_str(), r))
        })
        .collect();
    let outcomes: Vec<SampleOutcome> = todo
        .par_iter()
        .map(|&(split, record)| check_sample(&ctx, split, record))
        .collect();

    let mut camera = CheckResult::new("camera", "samples");
    let mut body = CheckResult::new("body", "samples");
    let mut images = CheckResult::new("images", "samples");
    let mut tau = CheckResult::new("tau", "samples");
    let mut weak = CheckResult::new("weak_perspective", "samples");
    let mut zolly = CheckResult::new("zolly_parity", "samples");
    let mut totals = ZollyStats::default();
    for o in outcomes {
        schema.add(o.schema);
        camera.add(o.camera);
        body.add(o.body);
        images.add(o.images);
        tau.add(o.tau);
        weak.add(o.weak);
        zolly.add(o.zolly);
        totals.compared += o.zolly_stats.compared;
        totals.sum_abs_distortion_diff += o.zolly_stats.sum_abs_distortion_diff;
        totals.max_abs_distortion_diff = totals
            .max_abs_distortion_diff
            .max(o.zolly_stats.max_abs_distortion_diff);
        totals.mask_disagreements += o.zolly_stats.mask_disagreements;
    }
    if !manifest.has_images {
        images = CheckResult::skipped("images", "samples", "records-only dataset");
        zolly = CheckResult::skipped("zolly_parity", "samples", "records-only dataset");
    } else {
        let mean = if totals.compared == 0 {
            0.0
        } else {
            totals.sum_abs_distortion_diff / totals.compared as f64
        };
        zolly.stats = vec![
            Stat::number("mean |d_zolly - d_ours|", mean),
            Stat::number("worst |d_zolly - d_ours|", totals.max_abs_distortion_diff),
            Stat::count("interior crop pixels", totals.compared as u64),
            Stat::count("mask disagreements", totals.mask_disagreements as u64),
        ];
    }
    let mut protocol_check = CheckResult::new("protocols", "files");
    protocols::check_protocols(&mut protocol_check, &dataset.root, &dataset.splits);
    let mut humandata_check = CheckResult::new("humandata", "files");
    let provided = keypoints::provided(&keypoints);
    humandata::check_humandata(
        &mut humandata_check,
        &dataset.root,
        &dataset.splits,
        &humandata::HumanDataExpectations {
            provided,
            body: &manifest.body,
        },
    );

    let checks = vec![
        provenance,
        schema,
        camera,
        body,
        images,
        tau,
        protocol_check,
        weak,
        humandata_check,
        zolly,
    ];
    Ok(Report::new(
        dataset.root.display().to_string(),
        todo.len(),
        options.full,
        checks,
    ))
}

/// Unparsable lines, and ids, indices and counts consistent with `dataset.json`.
fn check_listing(result: &mut CheckResult, split: &SplitRecords, dataset: &Dataset) {
    let name = &split.info.name;
    for bad in &split.bad_lines {
        let item = match &bad.id {
            Some(id) => format!("{name}/{id}"),
            None => format!("{} line {}", split.path.display(), bad.line),
        };
        let mut p = Probe::new(item);
        p.require(
            &format!("samples/{name}.jsonl line {}", bad.line),
            None,
            false,
            || (bad.error.clone(), "a sample record".into()),
        );
        result.add(p);
    }
    let mut p = Probe::new(format!("samples/{name}.jsonl"));
    let [start, end] = split.info.range;
    let mut previous: Option<u64> = None;
    for r in &split.records {
        let what = |field: &str| format!("{name}/{} {field}", r.id);
        p.equal(&what("split"), None, r.split.as_str(), name.as_str());
        p.equal(&what("id"), None, r.id.clone(), format!("{:08}", r.index));
        p.require(
            &what("index in range"),
            None,
            (start..end).contains(&r.index),
            || (r.index.to_string(), format!("in [{start}, {end})")),
        );
        if let Some(prev) = previous {
            p.require(&what("index order"), None, r.index > prev, || {
                (r.index.to_string(), format!("> {prev} (sorted, unique)"))
            });
        }
        previous = Some(r.index);
    }
    let count = split.records.len() + split.bad_lines.len();
    p.equal(
        "record count vs dataset.json splits.done",
        None,
        count as u64,
        split.info.done,
    );
    if dataset.manifest.complete {
        p.equal(
            "record count of a complete dataset vs its range",
            None,
            count as u64,
            end - start,
        );
    }
    result.add(p);
}

fn params(record: &Record, world: bool) -> SmplParams {
    let b = &record.body;
    SmplParams {
        betas: b.betas.clone(),
        global_orient: if world {
            b.global_orient_world
        } else {
            b.global_orient
        },
        body_pose: b.body_pose,
        transl: if world { b.transl_world } else { b.transl },
    }
}

fn check_sample(ctx: &Context, split: &str, record: &Record) -> SampleOutcome {
    let item = format!("{split}/{}", record.id);
    let manifest = &ctx.dataset.manifest;
    let mut o = SampleOutcome {
        schema: Probe::new(item.clone()),
        camera: Probe::new(item.clone()),
        body: Probe::new(item.clone()),
        images: Probe::new(item.clone()),
        tau: Probe::new(item.clone()),
        weak: Probe::new(item.clone()),
        zolly: Probe::new(item),
        zolly_stats: ZollyStats::default(),
    };
    o.schema.equal(
        "body.model_sha256 vs dataset.json body.sha256",
        None,
        record.body.model_sha256.as_str(),
        manifest.body.sha256.as_str(),
    );
    o.schema.equal(
        "image_size vs recipe",
        None,
        record.image_size,
        manifest.image_size,
    );
    let labels = read_files(&mut o.schema, ctx, split, record);

    let posed = ctx
        .model
        .forward(&params(record, false))
        .and_then(|cam| Ok((cam, ctx.model.forward(&params(record, true))?)));
    let (cam, world) = match posed {
        Ok(p) => p,
        Err(e) => {
            let message = e.to_string();
            for p in [&mut o.body, &mut o.images, &mut o.tau, &mut o.zolly] {
                p.require(
                    "forward pass of the recorded parameters",
                    None,
                    false,
                    || (message.clone(), "a posed body".into()),
                );
            }
            camera::check_camera(&mut o.camera, record, manifest, None);
            weak::check_weak(&mut o.weak, record, None);
            return o;
        }
    };
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for v in &world.vertices {
        for k in 0..3 {
            lo[k] = lo[k].min(v[k]);
            hi[k] = hi[k].max(v[k]);
        }
    }
    let centre = [0, 1, 2].map(|k| (lo[k] + hi[k]) / 2.0);
    camera::check_camera(&mut o.camera, record, manifest, Some(centre));
    body::check_body(
        &mut o.body,
        record,
        manifest,
        &cam.vertices,
        &cam.joints,
        &world.vertices,
    );
    keypoints::check_keypoints(
        &mut o.body,
        record,
        &keypoints::expected_keypoints(ctx.keypoints, &cam.vertices, &cam.joints),
    );
    check_tau(
        &mut o.tau,
        record,
        ctx,
        labels.as_ref(),
        &cam.vertices,
        split,
    );

    let tight_box = match &labels {
        Some(l) => {
            let b = l.bbox();
            o.weak
                .require("body pixels in the image", None, b.is_some(), || {
                    ("none".into(), "a visible body".into())
                });
            b
        }
        None if !manifest.has_images => projected_box(record, &cam.vertices, manifest.near_m),
        None => None,
    };
    weak::check_weak(&mut o.weak, record, tight_box);

    let Some(labels) = labels else { return o };
    let vertices: Vec<[f32; 3]> = cam.vertices.iter().map(|v| v.map(|c| c as f32)).collect();
    let caster = match RayCaster::new(&vertices, ctx.model.faces()) {
        Ok(c) => c,
        Err(e) => {
            o.images
                .require("ray caster over the posed mesh", None, false, || {
                    (e.to_string(), "a finite mesh".into())
                });
            return o;
        }
    };
    let k = intrinsics_of(&record.camera.k);
    let scene = pixels::Scene {
        caster: &caster,
        vertices: &vertices,
        faces: ctx.model.faces(),
        vertex_triangles: &ctx.vertex_triangles,
        k,
        parts: &ctx.parts,
        uvs: ctx.model.uvs(),
        t_z: record.t_z,
    };
    let cast = pixels::pixels_to_cast(&labels, ctx.options.full, record.index);
    pixels::check_images(&mut o.images, &labels, &scene, &cast);
    o.zolly_stats = zolly::check_zolly(
        &mut o.zolly,
        &labels,
        &caster,
        &k,
        record.bbox_xywh,
        record.t_z,
        record.transl_z,
    );
    o
}

/// The box of the vertex projections inside the image, for records without images.
fn projected_box(record: &Record, vertices: &[[f64; 3]], near_m: f64) -> Option<[f64; 4]> {
    let k = intrinsics_of(&record.camera.k);
    let (mut u0, mut v0, mut u1, mut v1) = (
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    );
    for uv in vertices
        .iter()
        .filter(|v| v[2] >= near_m)
        .filter_map(|v| project(&k, *v))
        .filter(|uv| in_image(*uv, record.image_size))
    {
        u0 = u0.min(uv[0]);
        v0 = v0.min(uv[1]);
        u1 = u1.max(uv[0]);
        v1 = v1.max(uv[1]);
    }
    u0.is_finite().then_some([u0, v0, u1 - u0, v1 - v0])
}

/// Check 5a: tau is the distortion image's maximum (f32, exactly), inside the split's filter;
/// tau_vertices and min_depth_m agree with the posed vertices.
fn check_tau(
    p: &mut Probe,
    record: &Record,
    ctx: &Context,
    labels: Option<&Labels>,
    vertices: &[[f64; 3]],
    split: &str,
) {
    let manifest = &ctx.dataset.manifest;
    match (labels, record.tau) {
        (Some(l), Some(tau)) => {
            let max = l.distortion.iter().copied().fold(0.0f32, f32::max);
            p.equal(
                "tau vs distortion image maximum (f32)",
                None,
                tau,
                f64::from(max),
            );
        }
        (Some(_), None) => p.require("tau", None, false, || {
            ("null".into(), "the distortion image's maximum".into())
        }),
        (None, Some(tau)) if !manifest.has_images => p.require("tau", None, false, || {
            (tau.to_string(), "null in a records-only dataset".into())
        }),
        (None, _) => {}
    }
    let tau_vertices = vertices
        .iter()
        .filter(|v| v[2] > 0.0)
        .map(|v| record.t_z / v[2])
        .fold(0.0, f64::max);
    p.rel(
        "tau_vertices vs max T_z / z over vertices",
        None,
        record.tau_vertices,
        tau_vertices,
        1e-7,
    );
    let min_depth = vertices.iter().map(|v| v[2]).fold(f64::INFINITY, f64::min);
    p.close(
        "min_depth_m vs smallest vertex z",
        None,
        record.min_depth_m,
        min_depth,
        1e-7,
    );
    if let Some(info) = ctx.dataset.splits.iter().find(|s| s.info.name == split) {
        let [lo, hi] = info.info.tau_range;
        let tau = record.protocol_tau();
        p.require(
            "tau inside the split's filter",
            None,
            (lo..hi).contains(&tau),
            || (tau.to_string(), format!("in [{lo}, {hi})")),
        );
    }
}

/// Check 1 for one sample's files: layout path, existence, sha256, format, size, channels.
fn read_files(p: &mut Probe, ctx: &Context, split: &str, record: &Record) -> Option<Labels> {
    let manifest = &ctx.dataset.manifest;
    let files = match (&record.files, manifest.has_images) {
        (None, false) => return None,
        (None, true) => {
            p.require("files", None, false, || {
                ("null".into(), "five images (dataset mode images)".into())
            });
            return None;
        }
        (Some(_), false) => {
            p.require("files", None, false, || {
                ("five images".into(), "null (records-only dataset)".into())
            });
            return None;
        }
        (Some(files), true) => files,
    };
    let size = record.image_size;
    let mut iuv = None;
    let mut depth = None;
    let mut distortion = None;
    let mut person = None;
    for (kind, file) in IMAGE_KINDS.iter().zip(files) {
        let extension = match *kind {
            "rgb" => manifest.rgb_extension,
            "iuv" | "mask" => "png",
            _ => "exr",
        };
        let expected = format!("images/{split}/{kind}/{}.{extension}", record.id);
        p.equal(
            &format!("files.{kind}.path"),
            None,
            file.path.as_str(),
            expected.as_str(),
        );
        // Always read the layout's path, never a recorded one: the checker stays inside the dataset.
        let bytes = match std::fs::read(ctx.dataset.root.join(&expected)) {
            Ok(b) => b,
            Err(e) => {
                p.require(&format!("files.{kind}"), None, false, || {
                    (format!("{expected}: {e}"), "an existing file".into())
                });
                continue;
            }
        };
        p.equal(
            &format!("files.{kind}.sha256"),
            None,
            sha256_hex(&bytes),
            file.sha256.clone(),
        );
        let decoded = match *kind {
            "rgb" => check_rgb(&bytes, extension, size),
            "iuv" => decode_iuv(&bytes, size).map(|v| iuv = Some(v)),
            "depth" => decode_exr(&bytes, "Z", size).map(|v| depth = Some(v)),
            "distortion" => decode_exr(&bytes, "Y", size).map(|v| distortion = Some(v)),
            _ => decode_mask(&bytes, size).map(|v| person = Some(v)),
        };
        if let Err(e) = decoded {
            p.require(&format!("files.{kind} format"), None, false, || {
                (e, "the contract's format".into())
            });
        }
    }
    Some(Labels {
        size,
        iuv: iuv?,
        depth: depth?,
        distortion: distortion?,
        person: person?,
    })
}
