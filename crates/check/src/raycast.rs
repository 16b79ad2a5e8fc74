//! An independent CPU ray caster in f64, used by the checker and by the renderer's tests.
//!
//! It exists to catch renderer bugs, so it shares no code with `pdhuman-render`: its own BVH, its
//! own ray set-up from the intrinsics (the contract's pixel-centre convention, section 2), and its
//! own triangle test (Möller–Trumbore in f64, with inclusive edges so a ray through a shared edge
//! hits one of the two triangles instead of slipping between them).

use glam::DVec3;

/// Triangles per BVH leaf; small leaves keep queries fast on meshes of a few 10k triangles.
const LEAF_SIZE: usize = 4;

/// The pinhole intrinsics in pixels: a point (X, Y, Z) projects to `(fx X/Z + cx, fy Y/Z + cy)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Intrinsics {
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
}

impl Intrinsics {
    /// The direction (camera frame, z = 1) of the ray through continuous pixel coordinates (u, v).
    pub fn ray_direction(&self, u: f64, v: f64) -> [f64; 3] {
        [(u - self.cx) / self.fx, (v - self.cy) / self.fy, 1.0]
    }
}

/// The nearest surface point seen along a ray.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// Index into the triangle list the caster was built from.
    pub triangle: usize,
    /// Barycentric weights of the triangle's three corners, summing to one.
    pub barycentric: [f64; 3],
    /// Camera-space z of the hit point in metres.
    pub z: f64,
}

#[derive(Clone, Copy, Debug)]
struct Aabb {
    min: [f64; 3],
    max: [f64; 3],
}

impl Aabb {
    fn empty() -> Self {
        Aabb {
            min: [f64::INFINITY; 3],
            max: [f64::NEG_INFINITY; 3],
        }
    }

    fn grow(&mut self, p: [f64; 3]) {
        for k in 0..3 {
            self.min[k] = self.min[k].min(p[k]);
            self.max[k] = self.max[k].max(p[k]);
        }
    }

    /// Slab test; returns the entry distance if the ray meets the box before `t_max`.
    fn entry(&self, origin: [f64; 3], inv_dir: [f64; 3], t_max: f64) -> Option<f64> {
        let mut t0 = 0.0f64;
        let mut t1 = t_max;
        for k in 0..3 {
            let a = (self.min[k] - origin[k]) * inv_dir[k];
            let b = (self.max[k] - origin[k]) * inv_dir[k];
            let (near, far) = if a <= b { (a, b) } else { (b, a) };
            // NaN (0 * inf on a slab boundary) must not shrink the interval.
            if near > t0 {
                t0 = near;
            }
            if far < t1 {
                t1 = far;
            }
            if t0 > t1 {
                return None;
            }
        }
        Some(t0)
    }
}

#[derive(Clone, Debug)]
enum Node {
    Leaf {
        bounds: Aabb,
        first: usize,
        count: usize,
    },
    Inner {
        bounds: Aabb,
        left: usize,
        right: usize,
    },
}

impl Node {
    fn bounds(&self) -> &Aabb {
        match self {
            Node::Leaf { bounds, .. } | Node::Inner { bounds, .. } => bounds,
        }
    }
}

/// A bounding-volume hierarchy over a triangle mesh given in the camera frame.
#[derive(Clone, Debug)]
pub struct RayCaster {
    corners: Vec<[[f64; 3]; 3]>,
    /// Triangle indices in leaf order.
    order: Vec<usize>,
    nodes: Vec<Node>,
}

/// Why a ray caster could not be built.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum RayCastError {
    #[error(
        "triangle {triangle} refers to vertex {vertex}, but the mesh has {vertex_count} vertices"
    )]
    VertexOutOfRange {
        triangle: usize,
        vertex: u32,
        vertex_count: usize,
    },
    #[error("vertex {vertex} has a non-finite coordinate {value:?}")]
    NonFiniteVertex { vertex: usize, value: [f32; 3] },
}

impl RayCaster {
    /// Builds the BVH (median split on the longest axis of the centroid bounds).
    pub fn new(vertices: &[[f32; 3]], triangles: &[[u32; 3]]) -> Result<Self, RayCastError> {
        if let Some((vertex, value)) = vertices
            .iter()
            .enumerate()
            .find(|(_, v)| v.iter().any(|c| !c.is_finite()))
        {
            return Err(RayCastError::NonFiniteVertex {
                vertex,
                value: *value,
            });
        }
        let mut corners = Vec::with_capacity(triangles.len());
        for (t, tri) in triangles.iter().enumerate() {
            let mut c = [[0.0; 3]; 3];
            for (k, &vi) in tri.iter().enumerate() {
                let v = vertices
                    .get(vi as usize)
                    .ok_or(RayCastError::VertexOutOfRange {
                        triangle: t,
                        vertex: vi,
                        vertex_count: vertices.len(),
                    })?;
                c[k] = [v[0] as f64, v[1] as f64, v[2] as f64];
            }
            corners.push(c);
        }
        let mut caster = RayCaster {
            order: (0..corners.len()).collect(),
            corners,
            nodes: Vec::new(),
        };
        if !caster.corners.is_empty() {
            caster.build(0, caster.order.len());
        }
        Ok(caster)
    }

    /// Builds the subtree over `order[first..first + count]` and returns its node index.
    fn build(&mut self, first: usize, count: usize) -> usize {
        let mut bounds = Aabb::empty();
        let mut centroid_bounds = Aabb::empty();
        for &t in &self.order[first..first + count] {
            let c = &self.corners[t];
            for p in c {
                bounds.grow(*p);
            }
            centroid_bounds.grow(centroid(c));
        }
        let node = self.nodes.len();
        if count <= LEAF_SIZE {
            self.nodes.push(Node::Leaf {
                bounds,
                first,
                count,
            });
            return node;
        }
        let extent: Vec<f64> = (0..3)
            .map(|k| centroid_bounds.max[k] - centroid_bounds.min[k])
            .collect();
        let axis = (0..3).fold(0, |best, k| if extent[k] > extent[best] { k } else { best });
        let corners = &self.corners;
        self.order[first..first + count].sort_by(|&a, &b| {
            centroid(&corners[a])[axis]
                .total_cmp(&centroid(&corners[b])[axis])
                .then(a.cmp(&b))
        });
        // Placeholder replaced once both children exist (their indices are not known yet).
        self.nodes.push(Node::Leaf {
            bounds,
            first,
            count,
        });
        let half = count / 2;
        let left = self.build(first, half);
        let right = self.build(first + half, count - half);
        self.nodes[node] = Node::Inner {
            bounds,
            left,
            right,
        };
        node
    }

    /// The nearest hit along the ray `origin + t * dir`, t > 0, or `None`.
    pub fn cast(&self, origin: [f64; 3], dir: [f64; 3]) -> Option<(usize, [f64; 3], f64)> {
        if self.nodes.is_empty() {
            return None;
        }
        let inv_dir = [1.0 / dir[0], 1.0 / dir[1], 1.0 / dir[2]];
        let mut best: Option<(usize, [f64; 3], f64)> = None;
        let mut stack = vec![0usize];
        while let Some(n) = stack.pop() {
            let t_max = best.map_or(f64::INFINITY, |b| b.2);
            if self.nodes[n]
                .bounds()
                .entry(origin, inv_dir, t_max)
                .is_none()
            {
                continue;
            }
            match &self.nodes[n] {
                Node::Leaf { first, count, .. } => {
                    for &t in &self.order[*first..*first + *count] {
                        if let Some((bary, dist)) = intersect(&self.corners[t], origin, dir) {
                            // Ties go to the lower triangle index so the answer does not
                            // depend on the BVH layout.
                            let better = match best {
                                None => true,
                                Some((bt, _, bd)) => dist < bd || (dist == bd && t < bt),
                            };
                            if better {
                                best = Some((t, bary, dist));
                            }
                        }
                    }
                }
                Node::Inner { left, right, .. } => {
                    stack.push(*right);
                    stack.push(*left);
                }
            }
        }
        best
    }

    /// The surface seen through the centre of pixel (col `i`, row `j`) from the camera at the
    /// origin, in the contract's convention: the centre is at (i + 0.5, j + 0.5).
    pub fn cast_pixel(&self, k: &Intrinsics, i: u32, j: u32) -> Option<Hit> {
        let dir = k.ray_direction(i as f64 + 0.5, j as f64 + 0.5);
        // With dir.z = 1 the ray parameter is the camera-space z of the hit point.
        self.cast([0.0; 3], dir)
            .map(|(triangle, barycentric, z)| Hit {
                triangle,
                barycentric,
                z,
            })
    }

    /// The surfaces along the camera ray `dir` (with dir.z = 1) beyond depth `from_z`, nearest
    /// first: what a z-buffer could show there if the nearer ones were missing.
    pub fn hits_beyond(&self, dir: [f64; 3], from_z: f64) -> impl Iterator<Item = Hit> + '_ {
        let mut z = from_z;
        std::iter::from_fn(move || {
            // From the origin dir * start the ray parameter is the extra depth.
            let start = z * (1.0 + 1e-12);
            let (triangle, barycentric, t) = self.cast(dir.map(|c| c * start), dir)?;
            z = start + t;
            Some(Hit {
                triangle,
                barycentric,
                z,
            })
        })
    }

    /// Number of triangles the caster was built from.
    pub fn triangle_count(&self) -> usize {
        self.corners.len()
    }
}

fn centroid(c: &[[f64; 3]; 3]) -> [f64; 3] {
    [0, 1, 2].map(|k| (c[0][k] + c[1][k] + c[2][k]) / 3.0)
}

/// Möller–Trumbore, two-sided, edges inclusive. Returns barycentrics and the ray parameter.
fn intersect(c: &[[f64; 3]; 3], origin: [f64; 3], dir: [f64; 3]) -> Option<([f64; 3], f64)> {
    let [c0, c1, c2] = c.map(DVec3::from);
    let (origin, dir) = (DVec3::from(origin), DVec3::from(dir));
    let e1 = c1 - c0;
    let e2 = c2 - c0;
    let p = dir.cross(e2);
    let det = e1.dot(p);
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    let inv_det = 1.0 / det;
    let s = origin - c0;
    let b1 = s.dot(p) * inv_det;
    if !(0.0..=1.0).contains(&b1) {
        return None;
    }
    let q = s.cross(e1);
    let b2 = dir.dot(q) * inv_det;
    if b2 < 0.0 || b1 + b2 > 1.0 {
        return None;
    }
    let t = e2.dot(q) * inv_det;
    (t > 0.0).then_some(([1.0 - b1 - b2, b1, b2], t))
}

#[cfg(test)]
mod tests {
    use super::*;

    const K: Intrinsics = Intrinsics {
        fx: 100.0,
        fy: 100.0,
        cx: 32.0,
        cy: 32.0,
    };

    #[test]
    fn ray_hits_a_known_triangle_at_the_known_depth() {
        // Plane z = 2 + 0.5 x (tilted), a big triangle covering the optical axis.
        let plane_z = |x: f32| 2.0 + 0.5 * x;
        let verts = [
            [-1.0, -1.0, plane_z(-1.0)],
            [1.0, -1.0, plane_z(1.0)],
            [0.0, 1.0, plane_z(0.0)],
        ];
        let caster = RayCaster::new(&verts, &[[0, 1, 2]]).unwrap();
        // Pixel (40, 35): ray direction ((40.5-32)/100, (35.5-32)/100, 1) = (0.085, 0.035, 1).
        // Ray point (0.085 z, 0.035 z, z) on z = 2 + 0.5 x  =>  z = 2 / (1 - 0.0425).
        let hit = caster
            .cast_pixel(&K, 40, 35)
            .expect("ray hits the triangle");
        let z = 2.0 / (1.0 - 0.5 * 0.085);
        assert!((hit.z - z).abs() < 1e-12, "{} vs {z}", hit.z);
        let p = [0.085 * z, 0.035 * z, z];
        let b = hit.barycentric;
        let recon: Vec<f64> = (0..3)
            .map(|k| {
                b[0] * verts[0][k] as f64 + b[1] * verts[1][k] as f64 + b[2] * verts[2][k] as f64
            })
            .collect();
        for k in 0..3 {
            assert!((recon[k] - p[k]).abs() < 1e-12);
        }
        assert!((b.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        // A ray far outside the triangle misses.
        assert_eq!(caster.cast([0.0; 3], [5.0, 5.0, 1.0]), None);
    }

    #[test]
    fn nearest_of_two_overlapping_triangles_wins_and_back_ones_are_ignored() {
        let tri = |z: f32| [[-1.0, -1.0, z], [1.0, -1.0, z], [0.0, 1.0, z]];
        let mut verts = Vec::new();
        for z in [5.0, 3.0, -1.0] {
            verts.extend(tri(z));
        }
        let caster = RayCaster::new(&verts, &[[0, 1, 2], [3, 4, 5], [6, 7, 8]]).unwrap();
        let hit = caster.cast_pixel(&K, 32, 32).unwrap();
        assert_eq!(hit.triangle, 1);
        assert!((hit.z - 3.0).abs() < 1e-12);
    }

    /// A UV sphere of radius r at distance d: its silhouette is the circle of angular radius
    /// asin(r/d) around the centre's direction, and on the axis the hit is at z = d - r.
    #[test]
    fn sphere_silhouette_and_depth_match_the_closed_form() {
        let (r, d) = (0.5f64, 2.0f64);
        let (rings, segments) = (96usize, 192usize);
        let mut verts = Vec::new();
        for a in 0..=rings {
            let theta = std::f64::consts::PI * a as f64 / rings as f64;
            for b in 0..segments {
                let phi = std::f64::consts::TAU * b as f64 / segments as f64;
                verts.push([
                    (r * theta.sin() * phi.cos()) as f32,
                    (r * theta.cos()) as f32,
                    (d + r * theta.sin() * phi.sin()) as f32,
                ]);
            }
        }
        let mut tris = Vec::new();
        for a in 0..rings {
            for b in 0..segments {
                let i = |a: usize, b: usize| (a * segments + b % segments) as u32;
                tris.push([i(a, b), i(a + 1, b), i(a + 1, b + 1)]);
                tris.push([i(a, b), i(a + 1, b + 1), i(a, b + 1)]);
            }
        }
        let caster = RayCaster::new(&verts, &tris).unwrap();
        let center_hit = caster.cast([0.0; 3], [0.0, 0.0, 1.0]).unwrap();
        assert!((center_hit.2 - (d - r)).abs() < 1e-3);
        // The tessellated sphere is inscribed: its faces lie at least r cos^2(pi / rings) from
        // the centre (quads spanning pi/rings in both angles), so its silhouette is smaller by at
        // most about (r - r cos^2) / (d cos alpha) ~ 2 r (1 - cos) / (d cos alpha) radians;
        // 4 r (1 - cos) / d leaves a margin of almost two.
        let alpha = (r / d).asin();
        let slack = 4.0 * r * (1.0 - (std::f64::consts::PI / rings as f64).cos()) / d;
        let mut checked = 0;
        for step in 0..360 {
            let dir_angle = (step as f64).to_radians();
            for (angle, expect_hit) in [(alpha - slack, true), (alpha + 1e-3, false)] {
                let dir = [
                    angle.tan() * dir_angle.cos(),
                    angle.tan() * dir_angle.sin(),
                    1.0,
                ];
                assert_eq!(
                    caster.cast([0.0; 3], dir).is_some(),
                    expect_hit,
                    "angle {angle} at {step} deg"
                );
                checked += 1;
            }
        }
        assert_eq!(checked, 720);
    }

    #[test]
    fn bad_meshes_are_reported() {
        assert_eq!(
            RayCaster::new(&[[0.0; 3]], &[[0, 0, 3]]).unwrap_err(),
            RayCastError::VertexOutOfRange {
                triangle: 0,
                vertex: 3,
                vertex_count: 1
            }
        );
        assert!(matches!(
            RayCaster::new(&[[f32::NAN, 0.0, 1.0]], &[]),
            Err(RayCastError::NonFiniteVertex { vertex: 0, .. })
        ));
        assert_eq!(
            RayCaster::new(&[], &[])
                .unwrap()
                .cast([0.0; 3], [0.0, 0.0, 1.0]),
            None
        );
    }

    #[test]
    fn bvh_agrees_with_brute_force() {
        // A pseudo-random triangle soup (fixed LCG so the test is deterministic).
        let mut state = 12345u64;
        let mut rnd = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 33) as f64 / (1u64 << 31) as f64) as f32
        };
        let mut verts = Vec::new();
        let mut tris = Vec::new();
        for t in 0..500u32 {
            let c = [rnd() * 2.0 - 1.0, rnd() * 2.0 - 1.0, 1.0 + rnd() * 4.0];
            for _ in 0..3 {
                verts.push([
                    c[0] + 0.3 * (rnd() - 0.5),
                    c[1] + 0.3 * (rnd() - 0.5),
                    c[2] + 0.3 * (rnd() - 0.5),
                ]);
            }
            tris.push([3 * t, 3 * t + 1, 3 * t + 2]);
        }
        let caster = RayCaster::new(&verts, &tris).unwrap();
        let k = Intrinsics {
            fx: 30.0,
            fy: 30.0,
            cx: 32.0,
            cy: 32.0,
        };
        let mut hits = 0;
        for j in 0..64 {
            for i in 0..64 {
                let dir = k.ray_direction(i as f64 + 0.5, j as f64 + 0.5);
                let brute = (0..caster.corners.len())
                    .filter_map(|t| {
                        intersect(&caster.corners[t], [0.0; 3], dir).map(|(b, d)| (t, b, d))
                    })
                    .min_by(|a, b| a.2.total_cmp(&b.2).then(a.0.cmp(&b.0)));
                assert_eq!(caster.cast([0.0; 3], dir), brute);
                hits += brute.is_some() as usize;
            }
        }
        assert!(
            hits > 300,
            "only {hits} hits: the soup should cover much of the image"
        );
    }
}
