//! `pdhuman preview`, `stats --plots` and `export {webdataset,coco,gltf}` on a generated ci-tiny
//! dataset, read back with independent readers: the image crate, Python's tarfile, pycocotools
//! (or a field check where it is not installed) and the gltf crate.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use pdhuman_body::{BodyModel, SMPL_PARENTS, SmplParams};
use pdhuman_export::preview::{Column, SheetLayout};
use serde_json::Value;

use crate::util::*;

/// The ci-tiny dataset, generated once for every test of this module (never modified).
fn tiny() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("export-ci-tiny");
        if dir.exists() {
            std::fs::remove_dir_all(&dir).unwrap();
        }
        generate_tiny(&dir, &[]);
        dir
    })
}

fn rgb_file(root: &Path, record: &Value) -> image::RgbImage {
    let path = root.join(record["files"]["rgb"]["path"].as_str().unwrap());
    image::open(path).unwrap().into_rgb8()
}

/// Distance from point p to the segment a-b.
fn segment_distance(p: (f64, f64), a: (f64, f64), b: (f64, f64)) -> f64 {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let len2 = dx * dx + dy * dy;
    let t = if len2 == 0.0 {
        0.0
    } else {
        (((p.0 - a.0) * dx + (p.1 - a.1) * dy) / len2).clamp(0.0, 1.0)
    };
    ((p.0 - a.0 - t * dx).powi(2) + (p.1 - a.1 - t * dy).powi(2)).sqrt()
}

/// Whether tile pixel (i, j) may carry a mark: within reach of a joint disc, a bone or the box
/// (all at the tile's scale, with a pixel of slack for rasterisation).
fn near_a_mark(record: &Value, scale: (f64, f64), (i, j): (u32, u32)) -> bool {
    let p = (f64::from(i) + 0.5, f64::from(j) + 0.5);
    let joint = |k: usize| {
        let xy = &record["joints2d"][k];
        (
            xy[0].as_f64().unwrap() * scale.0,
            xy[1].as_f64().unwrap() * scale.1,
        )
    };
    let near_joint = (0..24).any(|k| segment_distance(p, joint(k), joint(k)) <= 4.0);
    let near_bone = SMPL_PARENTS
        .iter()
        .enumerate()
        .any(|(k, parent)| parent.is_some_and(|q| segment_distance(p, joint(k), joint(q)) <= 2.0));
    let b: Vec<f64> = record["bbox_xywh"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let (x0, y0, x1, y1) = (
        b[0] * scale.0,
        b[1] * scale.1,
        (b[0] + b[2]) * scale.0,
        (b[1] + b[3]) * scale.1,
    );
    let near_box = [
        ((x0, y0), (x1, y0)),
        ((x1, y0), (x1, y1)),
        ((x1, y1), (x0, y1)),
        ((x0, y1), (x0, y0)),
    ]
    .iter()
    .any(|&(a, c)| segment_distance(p, a, c) <= 2.0);
    near_joint || near_bone || near_box
}

#[test]
fn preview_rgb_tiles_are_the_rgb_files_away_from_the_marks() {
    let root = tiny();
    let records = records(root, "test");
    let tmp = temp_dir();
    // The default tile (the image's own 128 px) and a tile that resamples by a non-integer factor.
    for tile in [None, Some(96u32)] {
        let out = tmp.path().join(format!("preview-{tile:?}.png"));
        let mut args = vec![
            "preview".to_string(),
            path_str(root),
            "--out".into(),
            path_str(&out),
            "--split".into(),
            "test".into(),
            "--count".into(),
            "3".into(),
        ];
        if let Some(t) = tile {
            args.extend(["--tile".into(), t.to_string()]);
        }
        run_ok(&args.iter().map(String::as_str).collect::<Vec<_>>());
        let sheet = image::open(&out).unwrap();
        assert_eq!(sheet.color(), image::ColorType::Rgb8);
        let sheet = sheet.into_rgb8();
        let (w, h) = (
            records[0]["image_size"][0].as_u64().unwrap() as u32,
            records[0]["image_size"][1].as_u64().unwrap() as u32,
        );
        let layout = SheetLayout::new([w, h], tile.unwrap_or(w), 3);
        assert_eq!(sheet.dimensions(), layout.size(), "tile {tile:?}");
        let (tw, th) = layout.tile;
        // Nearest neighbour: the source pixel under tile pixel (i, j)'s centre.
        let source_pixel = |i: u32, j: u32| {
            (
                (((f64::from(i) + 0.5) * f64::from(w) / f64::from(tw)) as u32).min(w - 1),
                (((f64::from(j) + 0.5) * f64::from(h) / f64::from(th)) as u32).min(h - 1),
            )
        };
        for (row, record) in records.iter().take(3).enumerate() {
            let source = rgb_file(root, record);
            let (x0, y0) = layout.tile_origin(row as u32, Column::Rgb);
            let scale = (f64::from(tw) / f64::from(w), f64::from(th) / f64::from(h));
            let (mut equal, mut marked) = (0, 0);
            for j in 0..th {
                for i in 0..tw {
                    let (sx, sy) = source_pixel(i, j);
                    if sheet.get_pixel(x0 + i, y0 + j) == source.get_pixel(sx, sy) {
                        equal += 1;
                    } else {
                        marked += 1;
                        assert!(
                            near_a_mark(record, scale, (i, j)),
                            "tile {tile:?} row {row}: pixel ({i}, {j}) differs from the RGB file away from every joint, bone and box edge"
                        );
                    }
                }
            }
            assert!(
                marked > 20,
                "row {row}: the joints and the box are drawn ({marked} pixels)"
            );
            // The mask tile: white on the body, blue on a mask pixel without a body part, black
            // outside the mask, from the mask and IUV files under each tile pixel's centre.
            let file = |kind: &str| root.join(record["files"][kind]["path"].as_str().unwrap());
            let mask = image::open(file("mask")).unwrap().into_luma8();
            let iuv = image::open(file("iuv")).unwrap().into_rgb16();
            let (x0, y0) = layout.tile_origin(row as u32, Column::Mask);
            let mut shown = [0usize; 3];
            for j in 0..th {
                for i in 0..tw {
                    let (sx, sy) = source_pixel(i, j);
                    let (person, body) = (mask.get_pixel(sx, sy).0[0], iuv.get_pixel(sx, sy).0[0]);
                    let (colour, k) = match (person, body) {
                        (0, _) => ([0, 0, 0], 0),
                        (_, 0) => (pdhuman_export::preview::MASK_WORN, 1),
                        _ => ([255, 255, 255], 2),
                    };
                    shown[k] += 1;
                    assert_eq!(
                        sheet.get_pixel(x0 + i, y0 + j).0,
                        colour,
                        "tile {tile:?} row {row}: mask tile pixel ({i}, {j})"
                    );
                }
            }
            assert!(
                shown[0] > 0 && shown[2] > 0,
                "row {row}: the mask tile shows the person and the background"
            );
            assert!(
                equal > (tw * th) as usize * 3 / 4,
                "row {row}: {equal} of {} pixels are the file's",
                tw * th
            );
        }
    }
}

#[test]
fn stats_plots_are_pngs_of_the_plot_size() {
    let tmp = temp_dir();
    let plots = tmp.path().join("plots");
    let out = run_ok(&["stats", &path_str(tiny()), "--plots", &path_str(&plots)]);
    assert!(
        String::from_utf8_lossy(&out.stdout).contains("mean T_z"),
        "the table is still printed"
    );
    for name in [
        "tau.png",
        "fov_tz.png",
        "focal.png",
        "fov.png",
        "t_z.png",
        "azimuth.png",
        "elevation.png",
    ] {
        let bytes = std::fs::read(plots.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{name}");
        let image = image::load_from_memory(&bytes).unwrap();
        assert_eq!(
            (image.width(), image.height()),
            pdhuman_export::plots::PLOT_SIZE,
            "{name}"
        );
    }
}

#[test]
fn webdataset_shards_hold_every_sample_once_with_the_files_bytes() {
    let root = tiny();
    let tmp = temp_dir();
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    for out in [&a, &b] {
        run_ok(&[
            "export",
            "webdataset",
            &path_str(root),
            "--out",
            &path_str(out),
            "--shard-size",
            "3",
        ]);
    }
    assert_same_tree(&a, &b);
    let report = python(&format!(
        r#"
import glob, json, os, tarfile, hashlib
root, out = {root:?}, {out:?}
seen = {{}}
for shard in sorted(glob.glob(os.path.join(out, "*.tar"))):
    split = os.path.basename(shard).split("-")[0]
    with tarfile.open(shard) as tar:
        for m in tar.getmembers():
            assert m.isfile() and m.mtime == 0 and m.uid == 0 and m.gid == 0 and m.mode == 0o644, (shard, m.name)
            key, kind = m.name.split(".", 1)
            data = tar.extractfile(m).read()
            assert (split, key, kind) not in seen, ("twice", shard, m.name)
            seen[(split, key, kind)] = data
for split in ("train", "test"):
    for line in open(os.path.join(root, "samples", split + ".jsonl")):
        rec = json.loads(line)
        assert json.loads(seen.pop((split, rec["id"], "json"))) == rec
        for kind in ("rgb", "iuv", "depth", "distortion", "mask"):
            f = rec["files"][kind]
            data = seen.pop((split, rec["id"], kind + "." + f["path"].rsplit(".", 1)[1]))
            assert data == open(os.path.join(root, f["path"]), "rb").read(), (split, rec["id"], kind)
            assert hashlib.sha256(data).hexdigest() == f["sha256"]
assert not seen, ("members without a record", sorted(seen))
print(len(glob.glob(os.path.join(out, "*.tar"))))
"#,
        root = path_str(root),
        out = path_str(&a),
    ));
    assert_eq!(
        report.trim(),
        "4",
        "4 train and 4 test samples in shards of 3: 2 + 2 shards"
    );
}

#[test]
fn coco_file_is_what_pycocotools_reads() {
    let root = tiny();
    let tmp = temp_dir();
    let out = tmp.path().join("coco.json");
    run_ok(&["export", "coco", &path_str(root), "--out", &path_str(&out)]);
    let coco: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    // The masks, decoded here from the RLE, are the person masks' pixels (which hold the IUV
    // images' body pixels).
    for (image, annotation) in coco["images"]
        .as_array()
        .unwrap()
        .iter()
        .zip(coco["annotations"].as_array().unwrap())
    {
        let split = image["split"].as_str().unwrap();
        let sample = image["sample_id"].as_str().unwrap();
        let person = image::open(root.join(format!("images/{split}/mask/{sample}.png")))
            .unwrap()
            .into_luma8();
        let iuv = image::open(root.join(format!("images/{split}/iuv/{sample}.png")))
            .unwrap()
            .into_rgb16();
        let (w, h) = iuv.dimensions();
        let mut mask = vec![false; (w * h) as usize];
        let (mut at, mut value) = (0usize, false);
        for run in annotation["segmentation"]["counts"].as_array().unwrap() {
            for k in at..at + run.as_u64().unwrap() as usize {
                let (x, y) = (k / h as usize, k % h as usize);
                mask[y * w as usize + x] = value;
            }
            at += run.as_u64().unwrap() as usize;
            value = !value;
        }
        assert_eq!(at, (w * h) as usize);
        let expected: Vec<bool> = person.pixels().map(|p| p.0[0] == 255).collect();
        assert_eq!(mask, expected, "image {}", image["id"]);
        assert!(
            iuv.pixels().zip(&expected).all(|(p, &m)| p.0[0] == 0 || m),
            "image {}: a body pixel outside the segmentation",
            image["id"]
        );
        assert_eq!(
            annotation["area"].as_f64().unwrap(),
            expected.iter().filter(|b| **b).count() as f64
        );
    }
    python(&format!(
        r#"
import json
path = {out:?}
d = json.load(open(path))
cat = d["categories"][0]
assert cat["id"] == 1 and cat["name"] == "person" and len(cat["keypoints"]) == 17 and len(cat["skeleton"]) == 19
assert cat["keypoints"][:5] == ["nose", "left_eye", "right_eye", "left_ear", "right_ear"]
ids = {{im["id"] for im in d["images"]}}
assert len(ids) == len(d["images"]) == 8
for im in d["images"]:
    assert set(im) >= {{"id", "file_name", "width", "height"}}
for a in d["annotations"]:
    assert a["image_id"] in ids and a["category_id"] == 1 and a["iscrowd"] == 0
    assert len(a["bbox"]) == 4 and a["area"] > 0
    k = a["keypoints"]
    assert len(k) == 51 and all(v in (0, 1, 2) for v in k[2::3])
    assert k[:15] == [0] * 15, "no SMPL joint for the face keypoints"
    assert a["num_keypoints"] == sum(v > 0 for v in k[2::3])
    for x, y, v in zip(k[0::3], k[1::3], k[2::3]):
        assert v > 0 or (x == 0 and y == 0)
try:
    from pycocotools.coco import COCO
    from pycocotools.cocoeval import COCOeval
except ImportError:
    print("pycocotools is not installed: checked the fields it reads by hand")
else:
    import contextlib, io
    with contextlib.redirect_stdout(io.StringIO()):
        gt = COCO(path)
        for a in d["annotations"]:
            assert gt.annToMask(gt.anns[a["id"]]).sum() == a["area"]
        dt = gt.loadRes([dict(a, score=1.0) for a in d["annotations"]])
        ev = COCOeval(gt, dt, "keypoints")
        ev.evaluate(); ev.accumulate(); ev.summarize()
    assert abs(ev.stats[0] - 1.0) < 1e-9, ev.stats
"#,
        out = path_str(&out),
    ));
}

/// Column-major rotation matrix of a unit quaternion [x, y, z, w], as rows.
fn quaternion_matrix([x, y, z, w]: [f64; 4]) -> [[f64; 3]; 3] {
    [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - z * w),
            2.0 * (x * z + y * w),
        ],
        [
            2.0 * (x * y + z * w),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - x * w),
        ],
        [
            2.0 * (x * z - y * w),
            2.0 * (y * z + x * w),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ]
}

fn params(record: &Value, orient: &str, transl: &str) -> SmplParams {
    let v3 = |v: &Value| [0, 1, 2].map(|k| v[k].as_f64().unwrap());
    let body = &record["body"];
    let pose: Vec<[f64; 3]> = body["body_pose"]
        .as_array()
        .unwrap()
        .iter()
        .map(v3)
        .collect();
    SmplParams {
        betas: body["betas"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect(),
        global_orient: v3(&body[orient]),
        body_pose: pose.try_into().unwrap(),
        transl: v3(&body[transl]),
    }
}

#[test]
fn gltf_scene_holds_the_posed_body_and_the_exact_camera() {
    let root = tiny();
    let record = &records(root, "test")[2];
    let tmp = temp_dir();
    let out = tmp.path().join("sample.glb");
    run_ok(&[
        "export",
        "gltf",
        &path_str(root),
        "00000002",
        "--split",
        "test",
        "--out",
        &path_str(&out),
    ]);
    let body_path = String::from_utf8(run_ok(&["body", "build-open"]).stdout)
        .unwrap()
        .trim()
        .to_string();
    let model = BodyModel::load(&body_path).unwrap();
    let world = model
        .forward(&params(record, "global_orient_world", "transl_world"))
        .unwrap();
    let camera_frame = model
        .forward(&params(record, "global_orient", "transl"))
        .unwrap();

    // The sample as check and preview print it names its split, and gives the same scene.
    let named = tmp.path().join("named.glb");
    run_ok(&[
        "export",
        "gltf",
        &path_str(root),
        "test/00000002",
        "--out",
        &path_str(&named),
    ]);
    assert_eq!(std::fs::read(&named).unwrap(), std::fs::read(&out).unwrap());

    let (document, buffers, _) = gltf::import(&out).unwrap();
    let mesh = document.meshes().next().unwrap();
    let primitive = mesh.primitives().next().unwrap();
    let reader = primitive.reader(|b| Some(&buffers[b.index()]));
    let positions: Vec<[f32; 3]> = reader.read_positions().unwrap().collect();
    let uvs: Vec<[f32; 2]> = reader.read_tex_coords(0).unwrap().into_f32().collect();
    let indices: Vec<u32> = reader.read_indices().unwrap().into_u32().collect();
    let model_uvs = model.uvs().unwrap();
    let pairs: BTreeSet<(u32, u32)> = model
        .faces()
        .iter()
        .zip(&model_uvs.ft)
        .flat_map(|(f, t)| (0..3).map(move |k| (f[k], t[k])))
        .collect();
    assert_eq!(
        positions.len(),
        pairs.len(),
        "one glTF vertex per (vertex, UV) pair"
    );
    assert_eq!(indices.len(), model.faces().len() * 3);
    for (k, (face, uv_face)) in model.faces().iter().zip(&model_uvs.ft).enumerate() {
        for c in 0..3 {
            let v = indices[3 * k + c] as usize;
            let expected = world.vertices[face[c] as usize];
            assert!(
                (0..3).all(|a| (f64::from(positions[v][a]) - expected[a]).abs() < 1e-6),
                "triangle {k} corner {c}"
            );
            let [u, tv] = model_uvs.vt[uv_face[c] as usize];
            assert_eq!(uvs[v], [u as f32, (1.0 - tv) as f32], "glTF's V runs down");
        }
    }

    let camera_node = document.nodes().find(|n| n.camera().is_some()).unwrap();
    let camera = camera_node.camera().unwrap();
    let gltf::camera::Projection::Perspective(p) = camera.projection() else {
        panic!("a perspective camera")
    };
    let k = &record["camera"]["K"];
    let (w, h) = (
        record["image_size"][0].as_f64().unwrap(),
        record["image_size"][1].as_f64().unwrap(),
    );
    assert!(
        (f64::from(p.yfov()) - 2.0 * (h / (2.0 * k[1][1].as_f64().unwrap())).atan()).abs() < 1e-6
    );
    assert!((f64::from(p.aspect_ratio().unwrap()) - w / h).abs() < 1e-6);
    // World → glTF camera (inverse of the node's pose) → OpenCV (y and z flipped) must land on
    // the forward pass with the record's camera-frame parameters.
    let (translation, rotation, _) = camera_node.transform().decomposed();
    let m = quaternion_matrix(rotation.map(f64::from));
    let centre = translation.map(f64::from);
    let position_world = &record["camera"]["position_world"];
    assert!(
        (0..3).all(|a| (centre[a] - position_world[a].as_f64().unwrap()).abs() < 1e-5),
        "{centre:?}"
    );
    for (v, expected) in world
        .vertices
        .iter()
        .zip(&camera_frame.vertices)
        .step_by(97)
    {
        let d = [v[0] - centre[0], v[1] - centre[1], v[2] - centre[2]];
        let gl: [f64; 3] = std::array::from_fn(|r| (0..3).map(|c| m[c][r] * d[c]).sum());
        let cv = [gl[0], -gl[1], -gl[2]];
        assert!(
            (0..3).all(|a| (cv[a] - expected[a]).abs() < 1e-5),
            "{cv:?} vs {expected:?}"
        );
    }
}
