//! Ambient occlusion of the body, once per body model on its rest mesh: how much of the sky each
//! vertex's own creases and folds hide (armpits, crotch, between the fingers and toes, ears,
//! eye sockets, under the chin). It darkens the RGB image only; labels never read it.
//!
//! Each vertex is a small disc (a third of its triangles' area, their mean normal) that occludes
//! the others: a receiver at distance d sees an emitter of area A facing it at cosines c_r, c_e
//! with the disc form factor `A c_r c_e / (pi d^2 + A)` (Bunnell, GPU Gems 2, ch. 14). Emitters
//! within [`REACH_M`] are summed, and the occlusion is `exp(-sum)`, soft rather than black where
//! discs overlap. The rest pose has its arms out, so poses that press limbs together are not
//! darkened where they touch: that would need the posed mesh every frame.

use std::collections::HashMap;

use pdhuman_body::BodyModel;
use rayon::prelude::*;

/// Emitters farther away than this are ignored: occlusion is a local effect, and the grid of
/// cells this size keeps the cost near-linear in the vertex count.
const REACH_M: f64 = 0.15;

/// Occlusion of every vertex of `model`'s rest template in (0, 1], 1 where nothing is in the way.
pub fn rest_occlusion(model: &BodyModel) -> Vec<f32> {
    let positions = model.v_template();
    let discs = vertex_discs(positions, model.faces());
    let cell = |p: &[f64; 3]| p.map(|c| (c / REACH_M).floor() as i32);
    let mut grid: HashMap<[i32; 3], Vec<usize>> = HashMap::new();
    for (v, p) in positions.iter().enumerate() {
        grid.entry(cell(p)).or_default().push(v);
    }
    (0..positions.len())
        .into_par_iter()
        .map(|receiver| {
            let (p, n) = (positions[receiver], discs[receiver].normal);
            let home = cell(&p);
            let mut sum = 0.0;
            for offset in 0..27 {
                let key = [offset % 3, offset / 3 % 3, offset / 9].map(|o| o - 1);
                let key = [0, 1, 2].map(|k| home[k] + key[k]);
                for &emitter in grid.get(&key).map_or(&[][..], Vec::as_slice) {
                    let disc = &discs[emitter];
                    let v = [0, 1, 2].map(|k| positions[emitter][k] - p[k]);
                    let d2 = dot(v, v);
                    if emitter == receiver || !(1e-12..=REACH_M * REACH_M).contains(&d2) {
                        continue;
                    }
                    let d = d2.sqrt();
                    let cos_receiver = dot(n, v) / d;
                    let cos_emitter = -dot(disc.normal, v) / d;
                    if cos_receiver > 0.0 && cos_emitter > 0.0 {
                        sum += disc.area * cos_receiver * cos_emitter
                            / (std::f64::consts::PI * d2 + disc.area);
                    }
                }
            }
            (-sum).exp() as f32
        })
        .collect()
}

/// A vertex as an occluding disc.
struct Disc {
    area: f64,
    /// Unit area-weighted mean of its triangles' normals (zero for a vertex on no triangle).
    normal: [f64; 3],
}

fn vertex_discs(positions: &[[f64; 3]], faces: &[[u32; 3]]) -> Vec<Disc> {
    let mut discs: Vec<Disc> = (0..positions.len())
        .map(|_| Disc {
            area: 0.0,
            normal: [0.0; 3],
        })
        .collect();
    for face in faces {
        let [a, b, c] = face.map(|v| positions[v as usize]);
        let e1 = [0, 1, 2].map(|k| b[k] - a[k]);
        let e2 = [0, 1, 2].map(|k| c[k] - a[k]);
        // Twice the triangle's area along its normal.
        let cross = [
            e1[1] * e2[2] - e1[2] * e2[1],
            e1[2] * e2[0] - e1[0] * e2[2],
            e1[0] * e2[1] - e1[1] * e2[0],
        ];
        let area = dot(cross, cross).sqrt() / 2.0;
        for &v in face {
            let disc = &mut discs[v as usize];
            disc.area += area / 3.0;
            (0..3).for_each(|k| disc.normal[k] += cross[k]);
        }
    }
    for disc in &mut discs {
        let length = dot(disc.normal, disc.normal).sqrt();
        if length > 0.0 {
            disc.normal = disc.normal.map(|c| c / length);
        }
    }
    discs
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A model of square sheets of 11 x 11 vertices, 10 cm wide, in planes z = const, each
    /// facing +Z or -Z (by its winding), after the 24 joint markers.
    fn sheets(planes: &[(f64, bool)]) -> BodyModel {
        let mut parts = pdhuman_testkit::marker_parts(&[[0.0; 3]; NUM_JOINTS], 1, false);
        for &(z, faces_up) in planes {
            let first = parts.v_template.len() as u32;
            for row in 0..11 {
                for col in 0..11 {
                    let p = [f64::from(col) * 0.01, f64::from(row) * 0.01, z];
                    pdhuman_testkit::add_vertex(&mut parts, p, &[(0, 1.0)]);
                }
            }
            for row in 0..10 {
                for col in 0..10 {
                    let a = first + row * 11 + col;
                    let (b, c, d) = (a + 1, a + 11, a + 12);
                    if faces_up {
                        parts.faces.extend([[a, b, c], [b, d, c]]);
                    } else {
                        parts.faces.extend([[a, c, b], [b, c, d]]);
                    }
                }
            }
        }
        BodyModel::from_parts("sheets", parts).unwrap()
    }

    const NUM_JOINTS: usize = pdhuman_body::NUM_BODY_JOINTS;
    /// The centre vertex of the first sheet.
    const CENTRE: usize = NUM_JOINTS + 5 * 11 + 5;

    #[test]
    fn a_flat_sheet_and_vertices_off_the_mesh_are_unoccluded() {
        let ao = rest_occlusion(&sheets(&[(0.0, true)]));
        assert_eq!(ao.len(), NUM_JOINTS + 121);
        assert!(ao.iter().all(|&o| o == 1.0), "{ao:?}");
    }

    /// Under a facing sheet 2 cm up, the centre sees it over most of its hemisphere: the sum of
    /// the discs' form factors approaches the exact form factor of a 10 x 10 cm square from 2 cm
    /// below its centre (four corner rectangles of the closed form for a point below a corner of
    /// a parallel rectangle), 0.88. Turned away, or out of reach, the same sheet hides nothing.
    #[test]
    fn a_facing_sheet_occludes_by_its_form_factor() {
        let x = 0.05f64 / 0.02;
        let r = (1.0 + x * x).sqrt();
        let form_factor = 2.0 / std::f64::consts::PI * 2.0 * (x / r * (x / r).atan());
        assert!((form_factor - 0.884).abs() < 0.001, "{form_factor}");
        let ao = rest_occlusion(&sheets(&[(0.0, true), (0.02, false)]));
        let expected = (-form_factor).exp();
        assert!(
            (f64::from(ao[CENTRE]) - expected).abs() < 0.05,
            "{} vs {expected}",
            ao[CENTRE]
        );
        let away = rest_occlusion(&sheets(&[(0.0, true), (0.02, true)]));
        assert_eq!(away[CENTRE], 1.0);
        let far = rest_occlusion(&sheets(&[(0.0, true), (0.5, false)]));
        assert_eq!(far[CENTRE], 1.0);
    }
}
