//! Whether points lie inside a posed body: the measure behind "no garment inside the body".
//!
//! The generalised winding number (Jacobson et al., "Robust Inside-Outside Segmentation using
//! Generalized Winding Numbers", 2013): the solid angle the mesh subtends at the point over 4π,
//! 1 inside a closed mesh and 0 outside, and still about right where the mesh has small holes
//! (eyes, mouth). The push-out while posing uses a cheaper nearest-vertex test; this one checks it.

use glam::Vec3;

use crate::Wardrobe;

/// The winding number of the triangle mesh around `p`.
pub fn winding_number(p: Vec3, positions: &[Vec3], triangles: &[[u32; 3]]) -> f32 {
    let mut total = 0.0f64;
    for t in triangles {
        let [a, b, c] = t.map(|i| (positions[i as usize] - p).as_dvec3());
        let (la, lb, lc) = (a.length(), b.length(), c.length());
        // Van Oosterom and Strackee's formula for the solid angle of a triangle.
        let numerator = a.dot(b.cross(c));
        let denominator = la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb;
        total += 2.0 * numerator.atan2(denominator);
    }
    (total / (4.0 * std::f64::consts::PI)) as f32
}

/// The distance from `p` to the nearest point of the triangle mesh.
pub fn distance_to_mesh(p: Vec3, positions: &[Vec3], triangles: &[[u32; 3]]) -> f32 {
    triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| positions[i as usize]);
            closest_on_triangle(p, a, b, c).distance(p)
        })
        .fold(f32::INFINITY, f32::min)
}

/// The closest point to `p` on triangle `abc` (Ericson, Real-Time Collision Detection, 5.1.5).
fn closest_on_triangle(p: Vec3, a: Vec3, b: Vec3, c: Vec3) -> Vec3 {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return a + ab * (d1 / (d1 - d3));
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return a + ac * (d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && d4 - d3 >= 0.0 && d5 - d6 >= 0.0 {
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let denom = 1.0 / (va + vb + vc);
    a + ab * (vb * denom) + ac * (vc * denom)
}

/// How deep points sit inside a body.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Penetration {
    pub tested: usize,
    /// Points with a winding number above one half.
    pub inside: usize,
    /// The largest distance from an inside point to the body's surface, metres.
    pub max_depth_m: f32,
}

impl Penetration {
    /// Both results together, as of one test of all their points.
    pub fn add(&mut self, other: Penetration) {
        self.tested += other.tested;
        self.inside += other.inside;
        self.max_depth_m = self.max_depth_m.max(other.max_depth_m);
    }
}

/// How deep `points` sit inside the body `positions`/`triangles`.
pub fn penetration(positions: &[Vec3], triangles: &[[u32; 3]], points: &[Vec3]) -> Penetration {
    let mut result = Penetration {
        tested: points.len(),
        ..Penetration::default()
    };
    for &p in points {
        if winding_number(p, positions, triangles) > 0.5 {
            result.inside += 1;
            result.max_depth_m = result
                .max_depth_m
                .max(distance_to_mesh(p, positions, triangles));
        }
    }
    result
}

/// How far out along its normal a skin point is tested by [`vertex_buried`].
const SKIN_PROBE_M: f32 = 0.002;

/// Whether mesh vertex `v`, whose outward unit normal is `outward`, lies inside the mesh itself:
/// the point 2 mm out along the normal has a winding number above 1/2. On a body, that is skin a
/// pose buries in another part (a raised thigh's skin sunk into the belly): the body intersects
/// itself there, and cloth bound to that skin lies inside the body with it.
pub fn vertex_buried(positions: &[Vec3], triangles: &[[u32; 3]], v: usize, outward: Vec3) -> bool {
    winding_number(positions[v] + outward * SKIN_PROBE_M, positions, triangles) > 0.5
}

impl Wardrobe {
    /// [`vertex_buried`] for the posed body `body`, whose smooth normals (following its winding,
    /// `pdhuman_render::vertex_normals`) are `normals`.
    pub fn skin_buried(&self, body: &[Vec3], normals: &[[f32; 3]], v: usize) -> bool {
        let sign = if self.inward_winding { -1.0 } else { 1.0 };
        vertex_buried(body, &self.triangles, v, Vec3::from(normals[v]) * sign)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A box as the inside tests take it.
    fn box_of(centre: [f32; 3], size: [f32; 3]) -> (Vec<Vec3>, Vec<[u32; 3]>) {
        let (v, t) = pdhuman_testkit::box_mesh(centre, size);
        (v.into_iter().map(Vec3::from).collect(), t)
    }

    /// A unit cube centred at the origin, outward winding.
    fn cube() -> (Vec<Vec3>, Vec<[u32; 3]>) {
        box_of([0.0; 3], [1.0; 3])
    }

    #[test]
    fn winding_number_is_one_inside_and_zero_outside_a_cube() {
        let (v, t) = cube();
        assert!((winding_number(Vec3::ZERO, &v, &t).abs() - 1.0).abs() < 1e-5);
        assert!((winding_number(Vec3::new(0.4, -0.3, 0.2), &v, &t).abs() - 1.0).abs() < 1e-5);
        assert!(winding_number(Vec3::new(0.6, 0.0, 0.0), &v, &t).abs() < 1e-5);
        assert!(winding_number(Vec3::new(3.0, 2.0, -1.0), &v, &t).abs() < 1e-5);
    }

    #[test]
    fn a_vertex_is_buried_where_another_part_of_the_mesh_encloses_it() {
        // A unit cube and a box of 1 x 1.5 x 1.5 moved 0.6 along x: the cube's four corners at
        // x = 0.5 lie inside the box, its others and all of the box's outside the cube.
        let (mut v, mut t) = cube();
        let centre = Vec3::new(0.6, 0.0, 0.0);
        let (second, faces) = box_of(centre.to_array(), [1.0, 1.5, 1.5]);
        v.extend(second);
        t.extend(faces.iter().map(|f| f.map(|i| i + 8)));
        let buried: Vec<usize> = (0..v.len())
            .filter(|&i| {
                let from = if i < 8 { Vec3::ZERO } else { centre };
                vertex_buried(&v, &t, i, (v[i] - from).normalize())
            })
            .collect();
        assert_eq!(buried, [1, 3, 5, 7]);
    }

    #[test]
    fn depth_is_the_distance_to_the_nearest_face() {
        let (v, t) = cube();
        // 0.1 from the x = 0.5 face, 0.3 from the others at least.
        let p = penetration(
            &v,
            &t,
            &[Vec3::new(0.4, 0.1, -0.2), Vec3::new(0.7, 0.0, 0.0)],
        );
        assert_eq!((p.tested, p.inside), (2, 1));
        assert!((p.max_depth_m - 0.1).abs() < 1e-6, "{p:?}");
        // Results add up as one test of all the points would.
        let mut sum = penetration(&v, &t, &[Vec3::new(0.4, 0.1, -0.2)]);
        sum.add(penetration(
            &v,
            &t,
            &[Vec3::new(0.7, 0.0, 0.0), Vec3::new(0.0, 0.45, 0.0)],
        ));
        let all = [
            Vec3::new(0.4, 0.1, -0.2),
            Vec3::new(0.7, 0.0, 0.0),
            Vec3::new(0.0, 0.45, 0.0),
        ];
        assert_eq!(sum, penetration(&v, &t, &all));
        // Outside, the distance is to the face, an edge or a corner.
        assert!((distance_to_mesh(Vec3::new(0.5, 0.5, 1.5), &v, &t) - 1.0).abs() < 1e-6);
        assert!((distance_to_mesh(Vec3::new(1.5, 1.5, 0.0), &v, &t) - 2f32.sqrt()).abs() < 1e-6);
    }
}
