//! Check 4, images: the label images against a CPU ray cast of the posed mesh.
//!
//! Every pixel is first checked for internal consistency, which needs no ray cast (background is
//! zero in all labels, body pixels have depth > 0, a part in 1..=24 and distortion = T_z / depth;
//! the person mask is 0 or 255 everywhere and 255 on every body pixel. The mask's pixels beyond the
//! body are what the person wears, which the body file does not describe, so no ray is cast for
//! them).
//! Then rays are cast through pixel centres: every pixel with `--full`, else the silhouette's
//! neighbourhood (within 2 px) plus pseudo-random pixels inside and around the body's box.
//! A mask disagreement is excepted within 1 px of the silhouette, i.e. when the ray through a
//! neighbouring pixel's centre sees what the image stored, and where a silhouette passes within
//! [`JITTER_PX`] of the centre (a ray that close sees what the image stored): a see-through slit
//! between two body parts, thinner than a pixel, can leave an isolated background pixel whose
//! centre the exact surface covers by 1e-4 px, which vertex snapping decides either way.
//!
//! A pixel whose centre lies within float noise of a triangle edge may legitimately see the
//! neighbouring triangle (another part, a UV seam, a sliver at a fold, an occluding limb). When a
//! comparison fails, the pixel passes if some triangle whose image comes within [`JITTER_PX`] of
//! the centre (found around the hit triangle and around the triangles seen at [`JITTER_PX`]
//! beside the centre, behind the nearest surface too where its silhouette passes that close),
//! extended to the centre ray, reproduces the stored labels, with depth and UV
//! tolerances widened by what changes on that triangle within [`SNAP_PX`]: rasterisers snap
//! vertices to 1/256 px, far below the jitter, while a wrong label at a pixel's interior survives. Likewise where two surfaces lie within
//! the depth tolerance of each other along the ray (interpenetrating skin at the neck or armpit),
//! a z-buffer may keep either, so the labels of any such surface are accepted.

use glam::DVec3;
use pdhuman_body::Uvs;

use crate::raycast::{Hit, Intrinsics, RayCaster};
use crate::report::Probe;

/// Stored depth against the ray cast. At grazing angles a rasteriser's 1/256-px vertex snapping
/// moves depth by several 1e-5 relative, so this cannot be much tighter.
pub const DEPTH_REL_TOL: f64 = 1e-4;
/// Stored distortion against T_z / (ray-cast z): it is T_z over the same depth, so it inherits the
/// depth tolerance; its definition (T_z / stored depth) is held to [`CONSISTENCY_REL_TOL`] on
/// every pixel.
pub const DISTORTION_REL_TOL: f64 = DEPTH_REL_TOL;
pub const UV_TOL: f64 = 1e-3;
/// distortion = T_z / depth, both as stored (f32), to f32 precision and a margin.
pub const CONSISTENCY_REL_TOL: f64 = 1e-6;
pub const JITTER_PX: f64 = 1.0 / 64.0;
/// A rasteriser's vertex snapping (8 sub-pixel bits), by which an edge or grazing pixel's labels
/// may legitimately differ from the exact surface.
pub const SNAP_PX: f64 = 1.0 / 256.0;
/// Coincident surfaces looked at behind the nearest hit.
pub const MAX_LAYERS: usize = 4;
/// Pseudo-random pixels per sample inside the body's box, and over the whole image.
pub const BOX_PIXELS: usize = 500;
pub const IMAGE_PIXELS: usize = 100;

/// The label images of a sample, as decoded.
#[derive(Debug, Clone)]
pub struct Labels {
    pub size: [u32; 2],
    /// `[I, round(U*65535), round(V*65535)]` per pixel.
    pub iuv: Vec<u16>,
    pub depth: Vec<f32>,
    pub distortion: Vec<f32>,
    /// The person mask's values (255 where the person is seen, 0 elsewhere, if it is right).
    pub person: Vec<u8>,
}

#[cfg(test)]
impl Labels {
    /// A `width` x `height` image of background only, for tests to paint.
    pub fn background(width: u32, height: u32) -> Self {
        let n = (width * height) as usize;
        Labels {
            size: [width, height],
            iuv: vec![0; 3 * n],
            depth: vec![0.0; n],
            distortion: vec![0.0; n],
            person: vec![0; n],
        }
    }
}

impl Labels {
    pub fn part(&self, i: usize) -> u16 {
        self.iuv[3 * i]
    }

    pub fn is_body(&self, i: usize) -> bool {
        self.part(i) > 0
    }

    /// Whether each pixel is a body pixel (part > 0).
    pub fn body_mask(&self) -> Vec<bool> {
        (0..self.depth.len()).map(|i| self.is_body(i)).collect()
    }

    /// The tight box `[x, y, w, h]` of body pixels (pixel edges), `None` when there are none.
    pub fn bbox(&self) -> Option<[f64; 4]> {
        let w = self.size[0] as usize;
        let (mut x0, mut y0, mut x1, mut y1) = (usize::MAX, usize::MAX, 0, 0);
        for i in (0..self.depth.len()).filter(|&i| self.is_body(i)) {
            let (x, y) = (i % w, i / w);
            x0 = x0.min(x);
            y0 = y0.min(y);
            x1 = x1.max(x + 1);
            y1 = y1.max(y + 1);
        }
        (x0 != usize::MAX).then(|| [x0 as f64, y0 as f64, (x1 - x0) as f64, (y1 - y0) as f64])
    }
}

/// Pixels within `radius` (Chebyshev) of the other label: where the square window around the
/// pixel holds both body and background. Separable max/min filters.
pub fn silhouette_band(mask: &[bool], [w, h]: [u32; 2], radius: usize) -> Vec<bool> {
    let (w, h) = (w as usize, h as usize);
    // Whether the window around each element of a line holds `target`.
    let window = |line: &[bool], target: bool| -> Vec<bool> {
        (0..line.len())
            .map(|i| {
                line[i.saturating_sub(radius)..(i + radius + 1).min(line.len())].contains(&target)
            })
            .collect()
    };
    // Rows first (does the row window hold `label`?), then columns over those flags.
    let filter2d = |label: bool| -> Vec<bool> {
        let rows: Vec<bool> = (0..h)
            .flat_map(|y| window(&mask[y * w..(y + 1) * w], label))
            .collect();
        let mut out = vec![false; w * h];
        for x in 0..w {
            let col: Vec<bool> = (0..h).map(|y| rows[y * w + x]).collect();
            for (y, v) in window(&col, true).into_iter().enumerate() {
                out[y * w + x] = v;
            }
        }
        out
    };
    let near_body = filter2d(true);
    let near_background = filter2d(false);
    near_body
        .iter()
        .zip(&near_background)
        .map(|(&a, &b)| a && b)
        .collect()
}

/// A small deterministic generator for the pixel sample (so reports are reproducible).
struct Lcg(u64);

impl Lcg {
    fn below(&mut self, n: usize) -> usize {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 33) % n as u64) as usize
    }
}

/// The pixels to ray-cast, in row-major order, each once.
pub fn pixels_to_cast(labels: &Labels, full: bool, seed: u64) -> Vec<usize> {
    let [w, h] = labels.size;
    let n = (w * h) as usize;
    if full {
        return (0..n).collect();
    }
    let mut chosen = silhouette_band(&labels.body_mask(), labels.size, 2);
    let mut rng = Lcg(seed ^ 0x9e37_79b9_7f4a_7c15);
    if let Some([x, y, bw, bh]) = labels.bbox() {
        let x0 = (x as usize).saturating_sub(2);
        let y0 = (y as usize).saturating_sub(2);
        let x1 = ((x + bw) as usize + 2).min(w as usize);
        let y1 = ((y + bh) as usize + 2).min(h as usize);
        for _ in 0..BOX_PIXELS {
            chosen[(y0 + rng.below(y1 - y0)) * w as usize + x0 + rng.below(x1 - x0)] = true;
        }
    }
    for _ in 0..IMAGE_PIXELS {
        chosen[rng.below(n)] = true;
    }
    (0..n).filter(|&i| chosen[i]).collect()
}

/// The mesh a sample's labels are compared with.
pub struct Scene<'a> {
    pub caster: &'a RayCaster,
    /// The mesh the caster was built from (camera frame), for extending a triangle's plane.
    pub vertices: &'a [[f32; 3]],
    pub faces: &'a [[u32; 3]],
    /// The triangles around each vertex (see [`vertex_triangles`]).
    pub vertex_triangles: &'a [Vec<u32>],
    pub k: Intrinsics,
    /// Part index (1..=24) per triangle.
    pub parts: &'a [u8],
    pub uvs: Option<&'a Uvs>,
    pub t_z: f64,
}

/// One comparison at a pixel: what, found, expected, tolerance.
type Comparison = (&'static str, f64, f64, f64);

impl Scene<'_> {
    fn cast(&self, u: f64, v: f64) -> Option<Hit> {
        self.caster
            .cast([0.0; 3], self.k.ray_direction(u, v))
            .map(|(triangle, barycentric, z)| Hit {
                triangle,
                barycentric,
                z,
            })
    }

    /// The surfaces along the ray through (u, v) beyond depth `from_z`, nearest first, at most
    /// [`MAX_LAYERS`] of them.
    fn hits_beyond(&self, u: f64, v: f64, from_z: f64) -> impl Iterator<Item = Hit> + '_ {
        self.caster
            .hits_beyond(self.k.ray_direction(u, v), from_z)
            .take(MAX_LAYERS)
    }

    /// The surfaces behind `first` along the same ray that lie within the depth tolerance of it
    /// (coincident or interpenetrating triangles, where a z-buffer may keep either one).
    fn layers_within_depth_tolerance(
        &self,
        u: f64,
        v: f64,
        first: &Hit,
    ) -> impl Iterator<Item = Hit> + '_ {
        let limit = first.z * (1.0 + DEPTH_REL_TOL);
        self.hits_beyond(u, v, first.z)
            .take_while(move |h| h.z <= limit)
    }

    /// The surfaces a rasteriser may report at an edge pixel: every triangle around the corners
    /// of the hit triangle and of the triangles seen [`JITTER_PX`] beside the centre, whose image
    /// comes within [`JITTER_PX`] of the centre, extended to the centre ray. Where the hit's own
    /// silhouette passes within [`JITTER_PX`] (a ray beside the centre misses it, or sees a
    /// farther surface), the rays beside the centre look behind their nearest surface too: the
    /// rasteriser may drop the front sheet there and report one behind it that shares no corner
    /// with the front.
    fn edge_candidates(&self, hit: &Hit, col: f64, row: f64) -> impl Iterator<Item = Hit> + '_ {
        let silhouette_near = jittered(col, row).any(|(u, v)| {
            self.cast(u, v)
                .is_none_or(|h| h.z > hit.z * (1.0 + DEPTH_REL_TOL))
        });
        let layers = if silhouette_near { MAX_LAYERS } else { 1 };
        let mut seeds = vec![hit.triangle];
        seeds.extend(
            jittered(col, row)
                .flat_map(|(u, v)| self.hits_beyond(u, v, 0.0).take(layers))
                .map(|h| h.triangle),
        );
        let mut near: Vec<usize> = seeds
            .iter()
            .filter_map(|&t| self.faces.get(t))
            .flatten()
            .filter_map(|&v| self.vertex_triangles.get(v as usize))
            .flatten()
            .map(|&t| t as usize)
            .chain(seeds.iter().copied())
            .collect();
        near.sort_unstable();
        near.dedup();
        near.into_iter()
            .filter(move |&t| {
                self.image_distance(t, col, row)
                    .is_some_and(|d| d <= JITTER_PX)
            })
            .filter_map(move |t| self.plane_hit(t, col, row))
    }

    /// Distance in pixels from (u, v) to the projection of `triangle` (`None` if a corner is
    /// behind the camera).
    fn image_distance(&self, triangle: usize, u: f64, v: f64) -> Option<f64> {
        let face = self.faces.get(triangle)?;
        let mut corners = [[0.0; 2]; 3];
        for (slot, &i) in corners.iter_mut().zip(face) {
            let p = self.vertices.get(i as usize)?.map(f64::from);
            *slot = crate::geometry::project(&self.k, p)?;
        }
        Some(point_triangle_distance([u, v], corners))
    }

    /// Where the ray through (u, v) meets the plane of `triangle`, with barycentrics that may lie
    /// slightly outside [0, 1]: the surface a rasteriser reports when its snapped edge puts the
    /// pixel centre just inside that triangle.
    fn plane_hit(&self, triangle: usize, u: f64, v: f64) -> Option<Hit> {
        let corners = self
            .faces
            .get(triangle)?
            .map(|i| self.vertices.get(i as usize).map(|p| p.map(f64::from)));
        let [Some(a), Some(b), Some(c)] = corners.map(|p| p.map(DVec3::from)) else {
            return None;
        };
        let dir = DVec3::from(self.k.ray_direction(u, v));
        // Solve a + s (b - a) + t (c - a) = z dir by Cramer's rule (dir.z = 1, so z is the depth).
        let (e1, e2) = (b - a, c - a);
        let p = dir.cross(e2);
        let det = e1.dot(p);
        if det == 0.0 || !det.is_finite() {
            return None;
        }
        // 0 - a, not -a: the same rounding (and signed zeros) as the scalar form.
        let to_origin = DVec3::ZERO - a;
        let q = to_origin.cross(e1);
        let (s, t) = (to_origin.dot(p) / det, dir.dot(q) / det);
        let z = e2.dot(q) / det;
        (z > 0.0).then_some(Hit {
            triangle,
            barycentric: [1.0 - s - t, s, t],
            z,
        })
    }

    /// The largest change of depth and of U or V on `hit`'s triangle plane within [`SNAP_PX`]
    /// of pixel coordinates (col, row).
    fn snap_slack(&self, hit: &Hit, col: f64, row: f64) -> [f64; 2] {
        let centre_uv = self.uv_unclamped(hit);
        let mut slack = [0.0f64; 2];
        for (du, dv) in [(SNAP_PX, 0.0), (0.0, SNAP_PX)] {
            if let Some(h) = self.plane_hit(hit.triangle, col + du, row + dv) {
                slack[0] = slack[0].max((h.z - hit.z).abs());
                if let (Some(a), Some(b)) = (centre_uv, self.uv_unclamped(&h)) {
                    slack[1] = slack[1].max((a[0] - b[0]).abs()).max((a[1] - b[1]).abs());
                }
            }
        }
        slack
    }

    fn uv(&self, hit: &Hit) -> Option<[f64; 2]> {
        self.uv_unclamped(hit)
            .map(|uv| uv.map(|c| c.clamp(0.0, 1.0)))
    }

    fn uv_unclamped(&self, hit: &Hit) -> Option<[f64; 2]> {
        let uvs = self.uvs?;
        let corners = uvs.ft.get(hit.triangle)?;
        let mut uv = [0.0; 2];
        for (corner, weight) in corners.iter().zip(hit.barycentric) {
            let t = uvs.vt.get(*corner as usize)?;
            uv[0] += weight * t[0];
            uv[1] += weight * t[1];
        }
        Some(uv)
    }

    /// The comparisons of a body pixel with a hit.
    ///
    /// `snap`: widen the depth and UV tolerances by how much the hit triangle's depth and UV
    /// change within [`SNAP_PX`] of the ray (pixel coordinates `col`, `row`), for candidates of
    /// an edge or grazing pixel.
    fn compare(
        &self,
        labels: &Labels,
        i: usize,
        hit: &Hit,
        snap: Option<(f64, f64)>,
    ) -> [Comparison; 5] {
        let expected_uv = self.uv(hit).unwrap_or([0.0; 2]);
        let [dz, duv] = snap.map_or([0.0; 2], |(col, row)| self.snap_slack(hit, col, row));
        let [_, g, b] = [0, 1, 2].map(|c| f64::from(labels.iuv[3 * i + c]));
        let (u, v) = if self.uvs.is_some() {
            (g / 65535.0, b / 65535.0)
        } else {
            (0.0, 0.0)
        };
        let expected_distortion = self.t_z / hit.z;
        [
            (
                "part index vs hit triangle's part",
                f64::from(labels.part(i)),
                f64::from(self.parts[hit.triangle]),
                0.0,
            ),
            (
                "depth vs ray cast",
                f64::from(labels.depth[i]),
                hit.z,
                DEPTH_REL_TOL * hit.z + dz,
            ),
            (
                "distortion vs T_z / ray-cast z",
                f64::from(labels.distortion[i]),
                expected_distortion,
                (DISTORTION_REL_TOL + dz / hit.z) * expected_distortion,
            ),
            ("U vs interpolated vt[ft]", u, expected_uv[0], UV_TOL + duv),
            ("V vs interpolated vt[ft]", v, expected_uv[1], UV_TOL + duv),
        ]
    }
}

fn all_pass(comparisons: &[Comparison]) -> bool {
    comparisons
        .iter()
        .all(|&(_, value, expected, tol)| (value - expected).abs() <= tol)
}

/// Checks every pixel's consistency and the cast pixels against the mesh.
pub fn check_images(p: &mut Probe, labels: &Labels, scene: &Scene, pixels: &[usize]) {
    let w = labels.size[0] as usize;
    let at = |i: usize| Some([(i % w) as u32, (i / w) as u32]);
    for i in 0..labels.depth.len() {
        let (depth, distortion, person) = (labels.depth[i], labels.distortion[i], labels.person[i]);
        p.require(
            "mask value 0 or 255",
            at(i),
            matches!(person, 0 | 255),
            || (person.to_string(), "0 or 255 (never antialiased)".into()),
        );
        if labels.is_body(i) {
            p.require("mask on a body pixel", at(i), person == 255, || {
                (
                    person.to_string(),
                    "255: every IUV body pixel is a person pixel".into(),
                )
            });
            let part = labels.part(i);
            p.require("part index in 1..=24", at(i), part <= 24, || {
                (part.to_string(), "1..=24".into())
            });
            p.require("depth on a body pixel", at(i), depth > 0.0, || {
                (depth.to_string(), "> 0".into())
            });
            if depth > 0.0 {
                p.rel(
                    "distortion vs T_z / stored depth",
                    at(i),
                    f64::from(distortion),
                    scene.t_z / f64::from(depth),
                    CONSISTENCY_REL_TOL,
                );
            }
        } else {
            let [_, g, b] = [0, 1, 2].map(|c| labels.iuv[3 * i + c]);
            p.require("background IUV", at(i), g == 0 && b == 0, || {
                (format!("[0, {g}, {b}]"), "[0, 0, 0]".into())
            });
            p.require("background depth", at(i), depth == 0.0, || {
                (depth.to_string(), "0".into())
            });
            p.require("background distortion", at(i), distortion == 0.0, || {
                (distortion.to_string(), "0".into())
            });
        }
    }

    let [width, height] = labels.size.map(i64::from);
    for &i in pixels {
        let (col, row) = ((i % w) as f64 + 0.5, (i / w) as f64 + 0.5);
        let hit = scene.cast(col, row);
        let stored_body = labels.is_body(i);
        match hit {
            Some(ref hit) if stored_body => {
                let comparisons = scene.compare(labels, i, hit, None);
                let passes = |h: &Hit| all_pass(&scene.compare(labels, i, h, Some((col, row))));
                let explained = !all_pass(&comparisons)
                    && (passes(hit)
                        || scene
                            .layers_within_depth_tolerance(col, row, hit)
                            .any(|h| passes(&h))
                        || scene.edge_candidates(hit, col, row).any(|h| passes(&h)));
                if !explained {
                    for (what, value, expected, tol) in comparisons {
                        p.close(what, at(i), value, expected, tol);
                    }
                }
            }
            None if !stored_body => {}
            // Within 1 px of the true silhouette: a neighbouring pixel's ray sees what we stored.
            // Or a silhouette passes within JITTER_PX of the centre, where the rasteriser's vertex
            // snapping decides either way: a ray that close to the centre sees what we stored.
            // That is how a see-through slit between two body parts, thinner than a pixel,
            // leaves a background pixel whose neighbours are all body.
            _ if neighbours(i, w as i64, width, height)
                .chain(jittered(col, row))
                .any(|(u, v)| scene.cast(u, v).is_some() == stored_body) => {}
            _ => {
                let ray = if hit.is_some() { "body" } else { "background" };
                let stored = if stored_body { "body" } else { "background" };
                p.require("mask vs ray cast", at(i), false, || {
                    (stored.to_string(), ray.to_string())
                });
            }
        }
    }
}

/// The centres of the up to 8 pixels around pixel `i`.
fn neighbours(i: usize, w: i64, width: i64, height: i64) -> impl Iterator<Item = (f64, f64)> {
    let (x, y) = (i as i64 % w, i as i64 / w);
    (-1..=1)
        .flat_map(move |dy| (-1..=1).map(move |dx| (x + dx, y + dy)))
        .filter(move |&(nx, ny)| {
            (nx, ny) != (x, y) && (0..width).contains(&nx) && (0..height).contains(&ny)
        })
        .map(|(nx, ny)| (nx as f64 + 0.5, ny as f64 + 0.5))
}

/// For each vertex, the triangles that use it.
pub fn vertex_triangles(faces: &[[u32; 3]], vertex_count: usize) -> Vec<Vec<u32>> {
    let mut out = vec![Vec::new(); vertex_count];
    for (t, face) in faces.iter().enumerate() {
        for &v in face {
            if let Some(list) = out.get_mut(v as usize) {
                list.push(t as u32);
            }
        }
    }
    out
}

/// Distance from `p` to a 2D triangle (0 inside).
fn point_triangle_distance(p: [f64; 2], c: [[f64; 2]; 3]) -> f64 {
    let cross = |a: [f64; 2], b: [f64; 2], q: [f64; 2]| {
        (b[0] - a[0]) * (q[1] - a[1]) - (b[1] - a[1]) * (q[0] - a[0])
    };
    let signs = [
        cross(c[0], c[1], p),
        cross(c[1], c[2], p),
        cross(c[2], c[0], p),
    ];
    if signs.iter().all(|&s| s >= 0.0) || signs.iter().all(|&s| s <= 0.0) {
        return 0.0;
    }
    let segment = |a: [f64; 2], b: [f64; 2]| {
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let len2 = dx * dx + dy * dy;
        let t = if len2 > 0.0 {
            (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        ((a[0] + t * dx - p[0]).powi(2) + (a[1] + t * dy - p[1]).powi(2)).sqrt()
    };
    segment(c[0], c[1])
        .min(segment(c[1], c[2]))
        .min(segment(c[2], c[0]))
}

fn jittered(col: f64, row: f64) -> impl Iterator<Item = (f64, f64)> {
    [
        (-1.0, -1.0),
        (0.0, -1.0),
        (1.0, -1.0),
        (-1.0, 0.0),
        (1.0, 0.0),
        (-1.0, 1.0),
        (0.0, 1.0),
        (1.0, 1.0),
    ]
    .into_iter()
    .map(move |(dx, dy)| (col + dx * JITTER_PX, row + dy * JITTER_PX))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A square of two triangles at depth 2 covering the middle of a 16x16 image, with UVs
    /// proportional to the image position (a tenth of the atlas across the square, so the UV
    /// gradient is about that of a real body image).
    const VERTS: [[f32; 3]; 4] = [
        [-0.5, -0.5, 2.0],
        [0.5, -0.5, 2.0],
        [0.5, 0.5, 2.0],
        [-0.5, 0.5, 2.0],
    ];
    const FACES: [[u32; 3]; 2] = [[0, 1, 2], [0, 2, 3]];

    fn square_scene() -> (RayCaster, Uvs, Intrinsics) {
        let (verts, faces) = (VERTS, FACES);
        let uvs = Uvs {
            vt: vec![[0.0, 0.0], [0.1, 0.0], [0.1, 0.1], [0.0, 0.1]],
            ft: faces.to_vec(),
        };
        (
            RayCaster::new(&verts, &faces).unwrap(),
            uvs,
            Intrinsics {
                fx: 16.0,
                fy: 16.0,
                cx: 8.0,
                cy: 8.0,
            },
        )
    }

    /// The labels a correct renderer writes for [`square_scene`]: pixels 4..12 in both axes.
    fn square_labels(k: &Intrinsics) -> Labels {
        let n = 16 * 16;
        let (mut iuv, mut depth, mut distortion, mut person) = (
            vec![0u16; 3 * n],
            vec![0f32; n],
            vec![0f32; n],
            vec![0u8; n],
        );
        for y in 4..12 {
            for x in 4..12 {
                let i = y * 16 + x;
                // The ray through the centre hits z = 2 at X = (x + 0.5 - cx) * 2 / fx.
                let (px, py) = (
                    (x as f64 + 0.5 - k.cx) * 2.0 / k.fx,
                    (y as f64 + 0.5 - k.cy) * 2.0 / k.fy,
                );
                let part = if px - py > 0.0 { 3 } else { 7 }; // triangle 0 lies below the diagonal
                iuv[3 * i] = part;
                iuv[3 * i + 1] = ((px + 0.5) * 0.1 * 65535.0).round() as u16;
                iuv[3 * i + 2] = ((py + 0.5) * 0.1 * 65535.0).round() as u16;
                depth[i] = 2.0;
                distortion[i] = (1.5f64 / 2.0) as f32;
                person[i] = 255;
            }
        }
        Labels {
            size: [16, 16],
            iuv,
            depth,
            distortion,
            person,
        }
    }

    fn run(labels: &Labels) -> Probe {
        let (caster, uvs, k) = square_scene();
        let parts = [3u8, 7];
        let ring = vertex_triangles(&FACES, 4);
        let scene = Scene {
            caster: &caster,
            vertices: &VERTS,
            faces: &FACES,
            vertex_triangles: &ring,
            k,
            parts: &parts,
            uvs: Some(&uvs),
            t_z: 1.5,
        };
        let mut p = Probe::new("s");
        check_images(&mut p, labels, &scene, &(0..256).collect::<Vec<_>>());
        p
    }

    #[test]
    fn correct_labels_pass_and_each_wrong_label_fails() {
        let (_, _, k) = square_scene();
        let good = square_labels(&k);
        assert_eq!(good.bbox(), Some([4.0, 4.0, 8.0, 8.0]));
        assert!(!run(&good).failed());

        let i = 9 * 16 + 5; // inside, away from the diagonal and the edges
        let mut wrong_part = good.clone();
        wrong_part.iuv[3 * i] = 4;
        assert!(run(&wrong_part).failed());
        let mut wrong_u = good.clone();
        wrong_u.iuv[3 * i + 1] += 200; // 3e-3
        assert!(run(&wrong_u).failed());
        let mut wrong_depth = good.clone();
        wrong_depth.depth[i] = 2.001;
        assert!(
            run(&wrong_depth).failed(),
            "depth 5e-4 off and distortion inconsistent"
        );
        let mut scaled = good.clone();
        for d in &mut scaled.distortion {
            *d *= 1.01;
        }
        assert!(run(&scaled).failed());
        // A body pixel two pixels outside the silhouette is a mask failure ...
        let mut grown = good.clone();
        let outside = 6 * 16 + 14;
        grown.iuv[3 * outside] = 3;
        grown.depth[outside] = 2.0;
        grown.distortion[outside] = 0.75;
        grown.person[outside] = 255;
        assert!(run(&grown).failed());
    }

    #[test]
    fn the_mask_covers_every_body_pixel_with_255_and_holds_nothing_but_0_and_255() {
        let (_, _, k) = square_scene();
        let good = square_labels(&k);
        let inside = 9 * 16 + 5;
        let outside = 2 * 16 + 2;
        // What the person wears widens the mask beyond the body: not a failure.
        let mut worn = good.clone();
        worn.person[outside] = 255;
        worn.person[4 * 16 + 3] = 255;
        assert!(!run(&worn).failed());
        // A body pixel outside the mask is one, with its pixel and values named.
        let mut uncovered = good.clone();
        uncovered.person[inside] = 0;
        let p = run(&uncovered);
        assert!(p.failed());
        let worst = p.worst().unwrap();
        assert_eq!(
            (worst.what.as_str(), worst.pixel, worst.value.as_str()),
            ("mask on a body pixel", Some([5, 9]), "0")
        );
        // So is an antialiased value, on the body or off it.
        for i in [inside, outside] {
            let mut grey = good.clone();
            grey.person[i] = 128;
            let p = run(&grey);
            assert!(p.failed(), "pixel {i}");
            assert_eq!(p.worst().unwrap().value, "128");
        }
    }

    #[test]
    fn disagreement_on_the_silhouette_is_excepted() {
        let (_, _, k) = square_scene();
        let mut labels = square_labels(&k);
        // Drop one edge pixel from the mask: within 1 px of the silhouette, so not a failure.
        let edge = 4 * 16 + 7;
        labels.iuv[3 * edge..3 * edge + 3].copy_from_slice(&[0, 0, 0]);
        labels.depth[edge] = 0.0;
        labels.distortion[edge] = 0.0;
        assert!(!run(&labels).failed());
    }

    /// The 16x16 labels of `scene`'s exact surface at every pixel centre.
    fn exact_labels(scene: &Scene) -> Labels {
        let n = 16 * 16;
        let mut labels = Labels::background(16, 16);
        for i in 0..n {
            if let Some(hit) = scene.cast((i % 16) as f64 + 0.5, (i / 16) as f64 + 0.5) {
                set_label(&mut labels, i, scene.parts[hit.triangle], hit.z, scene.t_z);
            }
        }
        labels
    }

    /// Stores part `part` at depth `z` in pixel `i` (part 0 and z 0: background), and the mask
    /// that goes with it.
    fn set_label(labels: &mut Labels, i: usize, part: u8, z: f64, t_z: f64) {
        labels.iuv[3 * i] = u16::from(part);
        labels.person[i] = if part > 0 { 255 } else { 0 };
        labels.depth[i] = z as f32;
        labels.distortion[i] = if z > 0.0 { (t_z / z) as f32 } else { 0.0 };
    }

    /// Whether the images check fails `labels` of `scene`, every pixel cast.
    fn fails(scene: &Scene, labels: &Labels) -> bool {
        let mut p = Probe::new("s");
        check_images(
            &mut p,
            labels,
            scene,
            &(0..labels.depth.len()).collect::<Vec<_>>(),
        );
        p.failed()
    }

    #[test]
    fn a_slit_edge_through_a_pixel_centre_is_excepted_a_hole_is_not() {
        // Two rectangles at depth 2 with a vertical slit between image columns 8.501 and 8.6:
        // column 8's centre (8.5) is body by 1/1000 px, its neighbours' centres are body, and a
        // ray 1/64 px to its right is in the slit.
        let x = |u: f32| (u - 8.0) / 8.0;
        let verts: [[f32; 3]; 8] = [
            [x(4.0), -0.5, 2.0],
            [x(8.501), -0.5, 2.0],
            [x(8.501), 0.5, 2.0],
            [x(4.0), 0.5, 2.0],
            [x(8.6), -0.5, 2.0],
            [x(12.0), -0.5, 2.0],
            [x(12.0), 0.5, 2.0],
            [x(8.6), 0.5, 2.0],
        ];
        let faces = [[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 6, 7]];
        let caster = RayCaster::new(&verts, &faces).unwrap();
        let ring = vertex_triangles(&faces, verts.len());
        let scene = Scene {
            caster: &caster,
            vertices: &verts,
            faces: &faces,
            vertex_triangles: &ring,
            k: square_scene().2,
            parts: &[3, 3, 5, 5],
            uvs: None,
            t_z: 1.5,
        };
        let labels = exact_labels(&scene);
        assert!(!fails(&scene, &labels));
        let background_at = |i: usize| {
            let mut punched = labels.clone();
            set_label(&mut punched, i, 0, 0.0, scene.t_z);
            punched
        };
        assert!(
            !fails(&scene, &background_at(7 * 16 + 8)),
            "on the slit's edge"
        );
        assert!(
            fails(&scene, &background_at(7 * 16 + 6)),
            "a hole 2 px inside the body"
        );
    }

    #[test]
    fn a_surface_behind_a_grazing_edge_is_a_candidate() {
        // A square at depth 2 whose right edge (image column 8.501) covers column 8's centre by
        // 1/1000 px, and behind it at depth 3 a triangle with no corner in common whose tip
        // stops 1/2000 px short of that centre: a rasteriser's snapping may report either.
        let x = |u: f64, z: f64| ((u - 8.0) * z / 16.0) as f32;
        let y = |v: f64, z: f64| ((v - 8.0) * z / 16.0) as f32;
        let verts: [[f32; 3]; 7] = [
            [x(4.0, 2.0), y(4.0, 2.0), 2.0],
            [x(8.501, 2.0), y(4.0, 2.0), 2.0],
            [x(8.501, 2.0), y(12.0, 2.0), 2.0],
            [x(4.0, 2.0), y(12.0, 2.0), 2.0],
            [x(6.0, 3.0), y(5.0, 3.0), 3.0],
            [x(8.4995, 3.0), y(7.5, 3.0), 3.0],
            [x(6.0, 3.0), y(10.0, 3.0), 3.0],
        ];
        let faces = [[0, 1, 2], [0, 2, 3], [4, 5, 6]];
        let caster = RayCaster::new(&verts, &faces).unwrap();
        let ring = vertex_triangles(&faces, verts.len());
        let scene = Scene {
            caster: &caster,
            vertices: &verts,
            faces: &faces,
            vertex_triangles: &ring,
            k: square_scene().2,
            parts: &[3, 3, 5],
            uvs: None,
            t_z: 1.5,
        };
        let labels = exact_labels(&scene);
        assert!(!fails(&scene, &labels));
        let behind_at = |i: usize| {
            let mut shown = labels.clone();
            set_label(&mut shown, i, 5, 3.0, scene.t_z);
            shown
        };
        assert!(
            !fails(&scene, &behind_at(7 * 16 + 8)),
            "the surface behind the grazing edge"
        );
        assert!(
            fails(&scene, &behind_at(7 * 16 + 6)),
            "the surface behind, 2 px inside the front square"
        );
    }

    #[test]
    fn distance_to_a_triangle_closed_forms() {
        let tri = [[0.0, 0.0], [4.0, 0.0], [0.0, 3.0]];
        assert_eq!(point_triangle_distance([1.0, 1.0], tri), 0.0);
        assert!((point_triangle_distance([2.0, -1.0], tri) - 1.0).abs() < 1e-12);
        // Beyond the hypotenuse 3x + 4y = 12: distance (3*4 + 4*3 - 12) / 5.
        assert!((point_triangle_distance([4.0, 3.0], tri) - 12.0 / 5.0).abs() < 1e-12);
        assert_eq!(
            vertex_triangles(&[[0, 1, 2], [1, 2, 3]], 4),
            vec![vec![0], vec![0, 1], vec![0, 1], vec![1]]
        );
    }

    #[test]
    fn band_marks_pixels_within_the_radius() {
        // A 1x7 image with body at columns 3..7.
        let mask = [false, false, false, true, true, true, true];
        assert_eq!(
            silhouette_band(&mask, [7, 1], 1),
            vec![false, false, true, true, false, false, false]
        );
        assert_eq!(
            silhouette_band(&mask, [7, 1], 2),
            vec![false, true, true, true, true, false, false]
        );
    }

    #[test]
    fn sampled_pixels_cover_the_band_and_stay_unique() {
        let (_, _, k) = square_scene();
        let labels = square_labels(&k);
        let pixels = pixels_to_cast(&labels, false, 7);
        let band = silhouette_band(&labels.body_mask(), labels.size, 2);
        assert!(
            band.iter()
                .enumerate()
                .filter(|(_, b)| **b)
                .all(|(i, _)| pixels.contains(&i))
        );
        assert!(pixels.windows(2).all(|w| w[0] < w[1]));
        assert_eq!(pixels_to_cast(&labels, true, 7).len(), 256);
    }
}
