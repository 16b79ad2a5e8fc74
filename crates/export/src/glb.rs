//! `pdhuman export gltf`: one sample as a binary glTF 2.0 scene (`.glb`) that Blender or a web
//! viewer opens: the posed body in the dataset's world frame and the sample's camera.
//!
//! - Body: the forward pass of the body model with the record's world-frame parameters
//!   (`global_orient_world`, `transl_world`). SMPL's world frame is Y up, like glTF's. Vertices
//!   are split where a mesh vertex has several texture coordinates (glTF keeps one UV per
//!   vertex); normals are the area-weighted normals of the unsplit mesh, so seams do not show.
//!   The material's base colour is the sample's linear skin tone, roughness the sample's.
//! - Camera: a perspective camera with `yfov = 2 atan(H / (2 fy))` and `aspectRatio = W / H`.
//!   glTF cameras look down their -Z axis with +Y up; OpenCV's look down +Z with +Y down, so the
//!   camera node's rotation is `R^T diag(1, -1, -1)` and its translation the camera centre
//!   `-R^T t`. glTF has no principal point: the camera's `extras` keep the exact `K`, `R`, `t` and
//!   image size for tools that want them.

use std::collections::BTreeMap;

use glam::{DMat3, DQuat, DVec3};
use pdhuman_body::{BodyModel, SmplParams, Uvs};
use pdhuman_format::manifest::DatasetManifest;
use pdhuman_format::record::{CameraRecord, SampleRecord};
use serde_json::json;

use crate::ExportError;

/// glTF's near plane for the camera, metres (the generator's default near plane).
pub const ZNEAR_M: f64 = 0.01;

/// A triangle mesh whose vertices each carry one UV: what glTF stores.
#[derive(Debug, Clone, PartialEq)]
pub struct SplitMesh {
    /// For each glTF vertex, the body vertex it copies.
    pub source_vertex: Vec<u32>,
    /// `[u, 1 - v]`: glTF's texture origin is the top-left corner, the body's UVs have V up.
    pub uv: Vec<[f32; 2]>,
    pub triangles: Vec<[u32; 3]>,
}

/// Splits `faces` so that each (vertex, UV) pair of a corner is one glTF vertex, numbered in
/// order of first use. Without UVs the mesh is unchanged and every UV is zero.
pub fn split_by_uv(faces: &[[u32; 3]], uvs: Option<&Uvs>, vertex_count: usize) -> SplitMesh {
    let Some(uvs) = uvs else {
        return SplitMesh {
            source_vertex: (0..vertex_count as u32).collect(),
            uv: vec![[0.0; 2]; vertex_count],
            triangles: faces.to_vec(),
        };
    };
    let mut index: BTreeMap<(u32, u32), u32> = BTreeMap::new();
    let mut mesh = SplitMesh {
        source_vertex: Vec::new(),
        uv: Vec::new(),
        triangles: Vec::with_capacity(faces.len()),
    };
    for (face, uv_face) in faces.iter().zip(&uvs.ft) {
        let corners = std::array::from_fn(|k| {
            *index.entry((face[k], uv_face[k])).or_insert_with(|| {
                let [u, v] = uvs.vt[uv_face[k] as usize];
                mesh.source_vertex.push(face[k]);
                mesh.uv.push([u as f32, (1.0 - v) as f32]);
                (mesh.source_vertex.len() - 1) as u32
            })
        });
        mesh.triangles.push(corners);
    }
    mesh
}

/// Area-weighted vertex normals, summed in triangle order (deterministic); an unused vertex
/// gets +Y.
pub fn vertex_normals(positions: &[[f64; 3]], faces: &[[u32; 3]]) -> Vec<[f64; 3]> {
    let mut sums = vec![DVec3::ZERO; positions.len()];
    for face in faces {
        let [a, b, c] = face.map(|i| DVec3::from(positions[i as usize]));
        let n = (b - a).cross(c - a);
        for &i in face {
            sums[i as usize] += n;
        }
    }
    sums.into_iter()
        .map(|n| n.try_normalize().unwrap_or(DVec3::Y).to_array())
        .collect()
}

/// The camera node's pose: (rotation quaternion [x, y, z, w], translation) in the world frame.
pub fn camera_pose(camera: &CameraRecord) -> ([f64; 4], [f64; 3]) {
    // `from_cols_array_2d` takes each row of R as a column: that is R^T.
    let r_transpose = DMat3::from_cols_array_2d(&camera.r);
    let node = r_transpose * DMat3::from_diagonal(DVec3::new(1.0, -1.0, -1.0));
    let centre = -(r_transpose * DVec3::from(camera.t));
    (
        DQuat::from_mat3(&node).normalize().to_array(),
        centre.to_array(),
    )
}

/// `yfov` (radians) and `aspectRatio` of the glTF camera for intrinsics `k` and image [W, H].
pub fn perspective(k: &[[f64; 3]; 3], image_size: [u32; 2]) -> (f64, f64) {
    let [width, height] = image_size.map(f64::from);
    (2.0 * (height / (2.0 * k[1][1])).atan(), width / height)
}

/// Errors unless `model` is the file `dataset.json` names (by sha256).
pub fn check_body(manifest: &DatasetManifest, model: &BodyModel) -> Result<(), ExportError> {
    let found = model.sha256().unwrap_or("unknown (not loaded from a file)");
    if found != manifest.body.sha256 {
        return Err(ExportError::BodyMismatch {
            file: model.origin().to_string(),
            expected: manifest.body.sha256.clone(),
            found: found.to_string(),
        });
    }
    Ok(())
}

/// The record's world-frame SMPL parameters.
pub fn world_params(record: &SampleRecord) -> Result<SmplParams, ExportError> {
    let body_pose =
        record
            .body
            .body_pose
            .as_slice()
            .try_into()
            .map_err(|_| ExportError::Content {
                path: format!("samples/{}.jsonl", record.split).into(),
                expected: format!("23 body_pose rows in sample {}", record.id),
                found: record.body.body_pose.len().to_string(),
            })?;
    Ok(SmplParams {
        betas: record.body.betas.clone(),
        global_orient: record.body.global_orient_world,
        body_pose,
        transl: record.body.transl_world,
    })
}

/// The `.glb` bytes of `record` posed with `model`.
pub fn sample_glb(model: &BodyModel, record: &SampleRecord) -> Result<Vec<u8>, ExportError> {
    let posed = model
        .forward(&world_params(record)?)
        .map_err(|source| ExportError::Body {
            split: record.split,
            id: record.id.clone(),
            source,
        })?;
    let mesh = split_by_uv(model.faces(), model.uvs(), model.num_vertices());
    let normals = vertex_normals(&posed.vertices, model.faces());
    Ok(build_glb(&posed.vertices, &normals, &mesh, record))
}

/// Assembles the GLB container: JSON chunk, then one binary buffer with positions, normals,
/// UVs and indices (each view 4-byte aligned, as glTF requires).
fn build_glb(
    positions: &[[f64; 3]],
    normals: &[[f64; 3]],
    mesh: &SplitMesh,
    record: &SampleRecord,
) -> Vec<u8> {
    let vertex_positions: Vec<[f32; 3]> = mesh
        .source_vertex
        .iter()
        .map(|&v| positions[v as usize].map(|c| c as f32))
        .collect();
    let vertex_normals: Vec<[f32; 3]> = mesh
        .source_vertex
        .iter()
        .map(|&v| normals[v as usize].map(|c| c as f32))
        .collect();
    let (mut min, mut max) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
    for p in &vertex_positions {
        for k in 0..3 {
            (min[k], max[k]) = (min[k].min(p[k]), max[k].max(p[k]));
        }
    }
    let mut bin = Vec::new();
    let mut views = Vec::new();
    let mut push_view = |bytes: Vec<u8>, target: u32| {
        let offset = bin.len();
        bin.extend_from_slice(&bytes);
        views.push(
            json!({"buffer": 0, "byteOffset": offset, "byteLength": bytes.len(), "target": target}),
        );
    };
    const ARRAY_BUFFER: u32 = 34962;
    const ELEMENT_ARRAY_BUFFER: u32 = 34963;
    push_view(
        vertex_positions
            .iter()
            .flatten()
            .flat_map(|c| c.to_le_bytes())
            .collect(),
        ARRAY_BUFFER,
    );
    push_view(
        vertex_normals
            .iter()
            .flatten()
            .flat_map(|c| c.to_le_bytes())
            .collect(),
        ARRAY_BUFFER,
    );
    push_view(
        mesh.uv
            .iter()
            .flatten()
            .flat_map(|c| c.to_le_bytes())
            .collect(),
        ARRAY_BUFFER,
    );
    push_view(
        mesh.triangles
            .iter()
            .flatten()
            .flat_map(|c| c.to_le_bytes())
            .collect(),
        ELEMENT_ARRAY_BUFFER,
    );
    let vertex_count = mesh.source_vertex.len();
    const FLOAT: u32 = 5126;
    const UNSIGNED_INT: u32 = 5125;
    let (yfov, aspect) = perspective(&record.camera.k, record.image_size);
    let (rotation, translation) = camera_pose(&record.camera);
    let [r, g, b] = record.appearance.skin_tone;
    let document = json!({
        "asset": {"version": "2.0", "generator": format!("pdhuman {}", env!("CARGO_PKG_VERSION"))},
        "scene": 0,
        "scenes": [{"name": format!("pdhuman {}/{}", record.split, record.id), "nodes": [0, 1]}],
        "nodes": [
            {"name": "body", "mesh": 0},
            {"name": "camera", "camera": 0, "rotation": rotation, "translation": translation},
        ],
        "meshes": [{"name": "body", "primitives": [{
            "attributes": {"POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2},
            "indices": 3,
            "material": 0,
            "mode": 4,
        }]}],
        "materials": [{"name": "skin", "pbrMetallicRoughness": {
            "baseColorFactor": [r, g, b, 1.0],
            "metallicFactor": 0.0,
            "roughnessFactor": record.appearance.roughness,
        }}],
        "cameras": [{
            "name": "camera",
            "type": "perspective",
            "perspective": {"yfov": yfov, "aspectRatio": aspect, "znear": ZNEAR_M},
            "extras": {"K": record.camera.k, "R": record.camera.r, "t": record.camera.t, "image_size": record.image_size, "convention": "OpenCV: X_cam = R X_world + t"},
        }],
        "accessors": [
            {"bufferView": 0, "componentType": FLOAT, "count": vertex_count, "type": "VEC3", "min": min, "max": max},
            {"bufferView": 1, "componentType": FLOAT, "count": vertex_count, "type": "VEC3"},
            {"bufferView": 2, "componentType": FLOAT, "count": vertex_count, "type": "VEC2"},
            {"bufferView": 3, "componentType": UNSIGNED_INT, "count": mesh.triangles.len() * 3, "type": "SCALAR"},
        ],
        "bufferViews": views,
        "buffers": [{"byteLength": bin.len()}],
    });
    glb_container(document.to_string().into_bytes(), bin)
}

/// GLB: 12-byte header, a JSON chunk padded with spaces and a BIN chunk padded with zeros.
fn glb_container(mut json: Vec<u8>, mut bin: Vec<u8>) -> Vec<u8> {
    json.resize(json.len().next_multiple_of(4), b' ');
    bin.resize(bin.len().next_multiple_of(4), 0);
    let total = 12 + 8 + json.len() + 8 + bin.len();
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    for (chunk, kind) in [(json, b"JSON"), (bin, b"BIN\0")] {
        out.extend_from_slice(&(chunk.len() as u32).to_le_bytes());
        out.extend_from_slice(kind);
        out.extend_from_slice(&chunk);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn corners_with_two_uvs_become_two_vertices() {
        // Two triangles sharing the edge (1, 2); vertex 2 has a different UV in each (a seam).
        let faces = [[0, 1, 2], [2, 1, 3]];
        let uvs = Uvs {
            vt: vec![[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0], [0.5, 0.5]],
            ft: vec![[0, 1, 2], [4, 1, 3]],
        };
        let mesh = split_by_uv(&faces, Some(&uvs), 4);
        assert_eq!(mesh.source_vertex, vec![0, 1, 2, 2, 3]);
        assert_eq!(mesh.triangles, vec![[0, 1, 2], [3, 1, 4]]);
        assert_eq!(mesh.uv[2], [0.0, 0.0], "V flipped: v = 1 is glTF's top row");
        assert_eq!(mesh.uv[3], [0.5, 0.5]);
        let plain = split_by_uv(&faces, None, 4);
        assert_eq!(
            (plain.source_vertex.len(), plain.triangles),
            (4, faces.to_vec())
        );
    }

    #[test]
    fn camera_looking_down_world_minus_z_from_the_front_is_gltf_identity() {
        // An OpenCV camera at (0, 0, 3) looking at the origin with world Y up: x_cam = X,
        // y_cam = -Y, z_cam = -Z, i.e. R = diag(1, -1, -1), t = -R C = (0, 0, 3).
        let camera = CameraRecord {
            k: [[100.0, 0.0, 64.0], [0.0, 100.0, 48.0], [0.0, 0.0, 1.0]],
            fov_deg: 0.0,
            focal_px: 100.0,
            r: [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]],
            t: [0.0, 0.0, 3.0],
            position_world: [0.0, 0.0, 3.0],
            distance_m: 3.0,
            azimuth_deg: 0.0,
            elevation_deg: 0.0,
            roll_deg: 0.0,
            look_at_offset: [0.0; 3],
        };
        let (rotation, translation) = camera_pose(&camera);
        // glTF's default camera looks down -Z with +Y up: no rotation at all.
        assert!(
            rotation
                .iter()
                .zip([0.0, 0.0, 0.0, 1.0])
                .all(|(a, b)| (a.abs() - b).abs() < 1e-12),
            "{rotation:?}"
        );
        assert!(
            translation
                .iter()
                .zip([0.0, 0.0, 3.0])
                .all(|(a, b)| (a - b).abs() < 1e-12),
            "{translation:?}"
        );
        let (yfov, aspect) = perspective(&camera.k, [128, 96]);
        assert!((yfov - 2.0 * (0.48f64).atan()).abs() < 1e-15);
        assert_eq!(aspect, 128.0 / 96.0);
    }

    #[test]
    fn container_is_aligned_and_sized() {
        let glb = glb_container(b"{\"a\":1}".to_vec(), vec![1, 2, 3, 4, 5]);
        assert_eq!(&glb[0..4], b"glTF");
        assert_eq!(
            u32::from_le_bytes(glb[8..12].try_into().unwrap()) as usize,
            glb.len()
        );
        assert_eq!(
            u32::from_le_bytes(glb[12..16].try_into().unwrap()),
            8,
            "7 bytes of JSON padded to 8"
        );
        assert_eq!(&glb[20..28], b"{\"a\":1} ");
        assert_eq!(
            u32::from_le_bytes(glb[28..32].try_into().unwrap()),
            8,
            "5 bytes of BIN padded to 8"
        );
        assert_eq!(glb.len() % 4, 0);
    }

    #[test]
    fn normals_point_out_of_a_counter_clockwise_triangle() {
        let n = vertex_normals(
            &[
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                [5.0, 5.0, 5.0],
            ],
            &[[0, 1, 2]],
        );
        assert_eq!(n[0], [0.0, 0.0, 1.0]);
        assert_eq!(n[3], [0.0, 1.0, 0.0], "unused vertex");
    }
}
