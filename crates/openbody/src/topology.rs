//! The default Anny mesh ("anny" topology): which base-mesh faces are kept, the nudity edit, the
//! vertex renumbering and the quad split, exactly as the numpy spec (and Anny 0.6.2) does them.

use crate::obj::BaseObj;

/// Roma's cos(90°) in f64: the world rotation is built from it rather than from an exact 0, and the
/// ULP-level difference decides a few near-tie quad splits in the eyes.
const COS_90: f64 = 2.220446049250313e-16;

/// `WORLD = 0.1 * [[1, 0, 0], [0, c, -1], [0, 1, c]]`: MakeHuman decimetres, Y up -> metres, Z up,
/// the body facing -Y. Entries are the products numpy forms (0.1 * each entry).
const WORLD: [[f64; 3]; 3] = [
    [0.1, 0.0, 0.0],
    [0.0, 0.1 * COS_90, -0.1],
    [0.0, 0.1, 0.1 * COS_90],
];

/// The groups whose faces form the default mesh, in Anny's order.
pub const KEPT_GROUPS: [&str; 4] = ["body", "helper-l-eye", "helper-r-eye", "helper-tongue"];

/// Faces touching these base vertices (the genital area) are deleted by Anny's nudity edit.
const NUDITY_DISCARD: [std::ops::RangeInclusive<u32>; 2] = [1778..=1793, 8450..=8465];

/// The 14 quads (7 per side) that close the holes the nudity edit leaves, from Anny's
/// `get_edited_mesh_faces`. Their UVs are those the deleted faces had at the same vertices.
const NUDITY_CAPS: [[u32; 4]; 14] = [
    [8437, 8438, 8439, 8440],
    [8436, 8437, 8440, 8441],
    [8435, 8436, 8441, 8442],
    [8434, 8435, 8442, 8443],
    [8449, 8434, 8443, 8444],
    [8448, 8449, 8444, 8445],
    [8447, 8448, 8445, 8446],
    [1762, 1771, 1770, 1763],
    [1763, 1770, 1769, 1764],
    [1764, 1769, 1768, 1765],
    [1765, 1768, 1767, 1766],
    [1762, 1777, 1772, 1771],
    [1777, 1776, 1773, 1772],
    [1776, 1775, 1774, 1773],
];

/// Maps a base-mesh point or offset into Anny's world frame.
///
/// The operation order is that of numpy's `V @ WORLD.T` on this machine's BLAS (a fused multiply-add
/// chain over x, y, z), so the result is bit-identical to the spec and the quad splits agree.
pub fn to_world(p: [f64; 3]) -> [f64; 3] {
    WORLD.map(|row| p[2].mul_add(row[2], p[1].mul_add(row[1], p[0].mul_add(row[0], 0.0))))
}

/// The default Anny mesh.
#[derive(Clone, Debug, PartialEq)]
pub struct Topology {
    /// For each mesh vertex, its index in the 19,158-vertex base mesh (sorted).
    pub base_vertex_indices: Vec<u32>,
    /// For each base vertex, its mesh index, or `None` when Anny drops it.
    pub base_to_mesh: Vec<Option<u32>>,
    /// The template in world metres (Z up), one row per mesh vertex.
    pub template: Vec<[f64; 3]>,
    pub triangles: Vec<[u32; 3]>,
    /// Per triangle corner, an index into `uvs`.
    pub uv_triangles: Vec<[u32; 3]>,
    /// All of the OBJ's `vt` (u, v), v = 0 at the bottom of the image.
    pub uvs: Vec<[f64; 2]>,
    /// Per mesh vertex, whether it is on the skin (the `body` group) rather than an eye or the tongue.
    pub skin: Vec<bool>,
}

/// What is wrong with the base mesh for the default topology.
#[derive(Debug, Clone, PartialEq)]
pub struct TopologyError {
    pub what: &'static str,
    pub expected: String,
    pub found: String,
}

pub fn build_topology(obj: &BaseObj) -> Result<Topology, TopologyError> {
    let mut faces = Vec::new();
    let mut uv_faces = Vec::new();
    let mut skin_face_count = 0;
    for name in KEPT_GROUPS {
        let group = obj.groups.get(name).ok_or_else(|| TopologyError {
            what: "OBJ group",
            expected: format!("a group named {name}"),
            found: format!("groups {:?}", obj.groups.keys().collect::<Vec<_>>()),
        })?;
        faces.extend_from_slice(&group.faces);
        uv_faces.extend_from_slice(&group.uv_faces);
        if name == "body" {
            skin_face_count = faces.len();
        }
    }
    let on_skin: std::collections::BTreeSet<u32> =
        faces[..skin_face_count].iter().flatten().copied().collect();

    // Nudity edit: drop the faces touching the discarded vertices, remember their corner UVs for the caps.
    let discarded = |v: &u32| NUDITY_DISCARD.iter().any(|range| range.contains(v));
    let mut corner_uv = std::collections::BTreeMap::new();
    let mut kept_faces = Vec::with_capacity(faces.len());
    let mut kept_uv_faces = Vec::with_capacity(faces.len());
    for (face, uv_face) in faces.iter().zip(&uv_faces) {
        if face.iter().any(discarded) {
            for (&v, &t) in face.iter().zip(uv_face) {
                corner_uv.insert(v, t);
            }
        } else {
            kept_faces.push(*face);
            kept_uv_faces.push(*uv_face);
        }
    }
    for cap in NUDITY_CAPS {
        let mut uv_cap = [0u32; 4];
        for (uv, v) in uv_cap.iter_mut().zip(cap) {
            *uv = *corner_uv.get(&v).ok_or_else(|| TopologyError {
                what: "nudity cap UV",
                expected: format!("base vertex {v} to be a corner of a deleted face"),
                found: "no deleted face uses it".into(),
            })?;
        }
        kept_faces.push(cap);
        kept_uv_faces.push(uv_cap);
    }

    // Drop unreferenced vertices, keeping the survivors in base order.
    let mut base_to_mesh = vec![None; obj.positions.len()];
    let mut used: Vec<u32> = kept_faces.iter().flatten().copied().collect();
    used.sort_unstable();
    used.dedup();
    for (mesh_index, &base_index) in used.iter().enumerate() {
        base_to_mesh[base_index as usize] = Some(mesh_index as u32);
    }
    let template: Vec<[f64; 3]> = used
        .iter()
        .map(|&b| to_world(obj.positions[b as usize]))
        .collect();
    let skin = used.iter().map(|b| on_skin.contains(b)).collect();
    let remap = |face: &[u32; 4]| face.map(|v| base_to_mesh[v as usize].unwrap_or(u32::MAX));

    let mut triangles = Vec::with_capacity(2 * kept_faces.len());
    let mut uv_triangles = Vec::with_capacity(2 * kept_faces.len());
    for (face, t) in kept_faces.iter().zip(&kept_uv_faces) {
        let [a, b, c, d] = remap(face);
        let diagonal = |i: u32, j: u32| distance(template[i as usize], template[j as usize]);
        if diagonal(a, c) < diagonal(b, d) {
            triangles.extend([[a, b, c], [c, d, a]]);
            uv_triangles.extend([[t[0], t[1], t[2]], [t[2], t[3], t[0]]]);
        } else {
            triangles.extend([[a, b, d], [d, b, c]]);
            uv_triangles.extend([[t[0], t[1], t[3]], [t[3], t[1], t[2]]]);
        }
    }
    Ok(Topology {
        base_vertex_indices: used,
        base_to_mesh,
        template,
        triangles,
        uv_triangles,
        uvs: obj.uvs.clone(),
        skin,
    })
}

/// Euclidean distance with numpy's `norm` arithmetic for a 3-vector (`sqrt(dot)`, the dot an FMA chain),
/// so ties break exactly as in the spec.
fn distance(p: [f64; 3], q: [f64; 3]) -> f64 {
    let d = [p[0] - q[0], p[1] - q[1], p[2] - q[2]];
    d[2].mul_add(d[2], d[1].mul_add(d[1], d[0] * d[0])).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn world_map_is_decimetres_y_up_to_metres_z_up_facing_minus_y() {
        let [x, y, z] = to_world([1.0, 2.0, 3.0]);
        assert_eq!(x, 0.1);
        assert!(
            (y + 0.3).abs() < 1e-15 && (z - 0.2).abs() < 1e-15,
            "{y} {z}"
        );
        // The c term is kept: a point on the y axis gets a tiny y component.
        assert_eq!(to_world([0.0, 10.0, 0.0])[1], 10.0 * 0.1 * COS_90);
    }

    #[test]
    fn splits_a_quad_along_its_shorter_diagonal() {
        let mut groups = std::collections::BTreeMap::new();
        // A long thin quad in the x-z plane of the OBJ: the a-c diagonal is the shorter one.
        let quad = crate::obj::QuadGroup {
            faces: vec![[0, 1, 2, 3]],
            uv_faces: vec![[0, 1, 2, 3]],
        };
        for name in KEPT_GROUPS {
            groups.insert(name.to_string(), crate::obj::QuadGroup::default());
        }
        groups.insert("body".into(), quad);
        let mut positions = vec![[0.0; 3]; 19158];
        positions[..4].copy_from_slice(&[
            [0.0, 0.0, 0.0],
            [4.0, 0.0, 0.0],
            [5.0, 1.0, 0.0],
            [1.0, 1.0, 0.0],
        ]);
        // The caps reference base vertices that need corner UVs from deleted faces: give them one face each.
        let caps: Vec<[u32; 4]> = NUDITY_CAPS.to_vec();
        let deleted: Vec<[u32; 4]> = caps
            .iter()
            .flat_map(|c| [[c[0], c[1], 1778, 1779], [c[2], c[3], 1778, 1779]])
            .collect();
        let mut body = groups.remove("body").unwrap();
        body.faces.extend(deleted.iter().copied());
        body.uv_faces.extend(deleted.iter().map(|_| [0, 1, 2, 3]));
        groups.insert("body".into(), body);
        let obj = BaseObj {
            positions,
            uvs: vec![[0.0, 0.0]; 4],
            groups,
        };
        let topology = build_topology(&obj).unwrap();
        // |a-c| = sqrt(26) > |b-d| = sqrt(10): split along b-d.
        assert_eq!(&topology.triangles[..2], &[[0, 1, 3], [3, 1, 2]]);
        assert_eq!(topology.triangles.len(), 2 * (1 + NUDITY_CAPS.len()));
        assert!(
            !topology.base_vertex_indices.contains(&1778),
            "discarded vertex survived"
        );
    }
}
