//! Posing a garment mesh with its body, and pushing it out of the body where a pose presses
//! skin into it.

use glam::Vec3;

use crate::build::{Binding, GarmentMesh, MAX_ANCHORS};
use crate::{PUSH_OUT_MARGIN_M, Wardrobe};

/// A frame's garments: positions and smooth normals in the posed body's frame.
#[derive(Clone, Debug, PartialEq)]
pub struct PosedGarments {
    pub positions: Vec<[f32; 3]>,
    pub normals: Vec<[f32; 3]>,
    /// Vertices the push-out moved.
    pub pushed: usize,
}

impl Wardrobe {
    /// Where `b` puts its vertex on a body with these positions and unit normals.
    pub(crate) fn evaluate(&self, positions: &[Vec3], normals: &[Vec3], b: &Binding) -> Vec3 {
        let mut p = Vec3::ZERO;
        for k in 0..MAX_ANCHORS {
            if b.weights[k] == 0.0 {
                continue;
            }
            let a = b.anchors[k] as usize;
            let [t, bt, n] = self.frame(positions, normals, a);
            let o = b.offsets[k];
            p += (positions[a] + t * o.x + bt * o.y + n * o.z) * b.weights[k];
        }
        p
    }

    /// Outward unit normals from the body's smooth normals (`pdhuman_render::vertex_normals`,
    /// which follow the winding).
    fn outward(&self, normals: &[[f32; 3]]) -> Vec<Vec3> {
        let sign = if self.inward_winding { -1.0 } else { 1.0 };
        normals.iter().map(|&n| Vec3::from(n) * sign).collect()
    }

    /// The skin area around each vertex (a third of its triangles'), for how compressed it is.
    pub(crate) fn vertex_areas(&self, positions: &[Vec3]) -> Vec<f32> {
        let mut areas = vec![0.0; positions.len()];
        for t in &self.triangles {
            let [a, b, c] = t.map(|i| positions[i as usize]);
            let third = (b - a).cross(c - a).length() / 6.0;
            for &i in t {
                areas[i as usize] += third;
            }
        }
        areas
    }
}

impl GarmentMesh {
    /// The garments on the body posed at `body`, whose smooth normals are `body_normals`
    /// (`pdhuman_render::vertex_normals`, the renderer's own), with its 24 joints at `joints`
    /// (the same frame as the result: world or camera).
    pub fn pose(
        &self,
        wardrobe: &Wardrobe,
        body: &[[f32; 3]],
        body_normals: &[[f32; 3]],
        joints: &[[f32; 3]; 24],
    ) -> PosedGarments {
        let positions: Vec<Vec3> = body.iter().map(|&p| Vec3::from(p)).collect();
        let joints = joints.map(Vec3::from);
        let normals = wardrobe.outward(body_normals);
        let areas = wardrobe.vertex_areas(&positions);
        let grid = VertexGrid::new(&positions, GRID_CELL_M);
        let mut pushed = 0;
        let garment: Vec<[f32; 3]> = self
            .bindings
            .iter()
            .map(|b| {
                let a = b.anchors[0] as usize;
                // Cloth bunches where the skin under it is squeezed (the inside of a bent knee).
                let squeezed =
                    (1.0 - areas[a] / wardrobe.rest_areas[a].max(1e-12)).clamp(0.0, 0.5) * 2.0;
                let mut p = wardrobe.evaluate(&positions, &normals, b)
                    + normals[a] * b.fold_m * (0.4 + 1.2 * squeezed);
                // Out of other limbs first (however deep), then off the nearest skin.
                let own = usize::from(wardrobe.vertex_joint[b.dominant_anchor() as usize]);
                let mut moved = false;
                for capsule in &wardrobe.capsules {
                    let Some(span) = wardrobe.capsule_span(own, capsule) else {
                        continue;
                    };
                    if let Some(out) = capsule.push_out(p, &joints, PUSH_OUT_MARGIN_M, span) {
                        p = out;
                        moved = true;
                    }
                }
                // Under the nearest skin, or under the nearest skin of another part (a thigh
                // folded onto the belly buries the cloth there in its own flesh).
                let other_part = |v: usize| usize::from(wardrobe.vertex_joint[v]) != own;
                for v in grid
                    .nearest(&positions, p, PUSH_OUT_REACH_M, other_part)
                    .into_iter()
                    .flatten()
                {
                    let height = (p - positions[v]).dot(normals[v]);
                    if height < PUSH_OUT_MARGIN_M {
                        p += normals[v] * (PUSH_OUT_MARGIN_M - height);
                        moved = true;
                    }
                }
                pushed += usize::from(moved);
                p.to_array()
            })
            .collect();
        let mut garment_normals = vec![[0.0; 3]; garment.len()];
        pdhuman_render::vertex_normals(&garment, &self.triangles, &mut garment_normals);
        PosedGarments {
            positions: garment,
            normals: garment_normals,
            pushed,
        }
    }

    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    /// The painted garment slot (`SLOT_*`) each vertex wears.
    pub fn slots(&self) -> &[u8] {
        &self.slots
    }

    pub fn pattern(&self) -> &[[f32; 2]] {
        &self.pattern
    }

    pub fn occlusion(&self) -> &[f32] {
        &self.occlusion
    }
}

/// How far from a garment vertex the push-out looks for skin that swallowed it. Skin further away
/// says little about inside and outside (its normal may face another way); the capsules reach
/// deeper.
const PUSH_OUT_REACH_M: f32 = 0.02;

/// Side of the push-out grid's cells: the push-out's reach, so a query looks into at most 3x3x3
/// cells, 2.4 times less volume than 2x2x2 cells twice as large.
const GRID_CELL_M: f32 = PUSH_OUT_REACH_M;

/// The posed body's vertices binned in a uniform grid, for nearest-vertex queries.
struct VertexGrid {
    origin: Vec3,
    cell: f32,
    dims: [usize; 3],
    /// Cell `c`'s vertices are `vertices[starts[c]..starts[c + 1]]`.
    starts: Vec<u32>,
    vertices: Vec<u32>,
}

impl VertexGrid {
    fn new(positions: &[Vec3], cell: f32) -> Self {
        let (min, max) = positions.iter().fold(
            (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
            |(lo, hi), &p| (lo.min(p), hi.max(p)),
        );
        let min = if positions.is_empty() {
            Vec3::ZERO
        } else {
            min
        };
        let extent = (max - min).max(Vec3::ZERO);
        let dims = [extent.x, extent.y, extent.z].map(|e| (e / cell) as usize + 1);
        let mut grid = VertexGrid {
            origin: min,
            cell,
            dims,
            starts: vec![0; dims[0] * dims[1] * dims[2] + 1],
            vertices: vec![0; positions.len()],
        };
        let cells: Vec<usize> = positions.iter().map(|&p| grid.cell_of(p)).collect();
        for &c in &cells {
            grid.starts[c + 1] += 1;
        }
        for c in 1..grid.starts.len() {
            grid.starts[c] += grid.starts[c - 1];
        }
        let mut fill = grid.starts.clone();
        for (v, &c) in cells.iter().enumerate() {
            grid.vertices[fill[c] as usize] = v as u32;
            fill[c] += 1;
        }
        grid
    }

    fn coordinates(&self, p: Vec3) -> [i64; 3] {
        let q = (p - self.origin) / self.cell;
        [q.x, q.y, q.z].map(|c| c.floor() as i64)
    }

    fn cell_of(&self, p: Vec3) -> usize {
        let c = self.coordinates(p);
        let clamp = |k: usize| c[k].clamp(0, self.dims[k] as i64 - 1) as usize;
        (clamp(2) * self.dims[1] + clamp(1)) * self.dims[0] + clamp(0)
    }

    /// The nearest vertex within `reach` of `p`, and the nearest among those `other` accepts,
    /// if any (the lowest index among equals).
    fn nearest(
        &self,
        positions: &[Vec3],
        p: Vec3,
        reach: f32,
        other: impl Fn(usize) -> bool,
    ) -> [Option<usize>; 2] {
        let [lo, hi] = [p - reach, p + reach].map(|q| self.coordinates(q));
        let range = |k: usize| lo[k].max(0)..=hi[k].min(self.dims[k] as i64 - 1);
        let mut best: [Option<(f32, usize)>; 2] = [None; 2];
        let offer = |slot: &mut Option<(f32, usize)>, d: f32, v: usize| {
            if slot.is_none_or(|(bd, bv)| (d, v) < (bd, bv)) {
                *slot = Some((d, v));
            }
        };
        for z in range(2) {
            for y in range(1) {
                let row = (z as usize * self.dims[1] + y as usize) * self.dims[0];
                for x in range(0) {
                    let cell = row + x as usize;
                    let cell_vertices = self.starts[cell] as usize..self.starts[cell + 1] as usize;
                    for &v in &self.vertices[cell_vertices] {
                        let v = v as usize;
                        let d = positions[v].distance_squared(p);
                        if d > reach * reach {
                            continue;
                        }
                        offer(&mut best[0], d, v);
                        if other(v) {
                            offer(&mut best[1], d, v);
                        }
                    }
                }
            }
        }
        best.map(|b| b.map(|(_, v)| v))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_grid_finds_the_same_nearest_vertex_as_a_full_search() {
        let positions: Vec<Vec3> = (0..500)
            .map(|i| {
                let t = i as f32;
                Vec3::new(
                    (t * 0.37).sin(),
                    (t * 0.11).cos() * 0.8,
                    (t * 0.23).sin() * 0.5,
                )
            })
            .collect();
        let grid = VertexGrid::new(&positions, 0.05);
        for i in 0..200 {
            let t = i as f32 * 0.7;
            let p = Vec3::new(t.sin() * 0.9, (t * 1.3).cos() * 0.7, (t * 0.4).sin() * 0.6);
            let brute = positions
                .iter()
                .enumerate()
                .map(|(v, q)| (q.distance_squared(p), v))
                .filter(|&(d, _)| d <= 0.1 * 0.1)
                .min_by(|a, b| a.partial_cmp(b).unwrap())
                .map(|(_, v)| v);
            let [nearest, even] = grid.nearest(&positions, p, 0.1, |v| v % 2 == 0);
            assert_eq!(nearest, brute, "query {i}");
            let brute_even = positions
                .iter()
                .enumerate()
                .filter(|&(v, q)| v % 2 == 0 && q.distance_squared(p) <= 0.1 * 0.1)
                .map(|(v, q)| (q.distance_squared(p), v))
                .min_by(|a, b| a.partial_cmp(b).unwrap())
                .map(|(_, v)| v);
            assert_eq!(even, brute_even, "query {i}");
        }
    }
}
