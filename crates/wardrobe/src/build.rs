//! Building one outfit's garment mesh on the rest body (docs/CLOTHING.md, "Garment geometry").

use std::collections::HashMap;
use std::f32::consts::{PI, TAU};

use glam::Vec3;
use pdhuman_render::clothing::HAIRLINE_SLOPE;
use pdhuman_render::{Clothing, GarmentCorner};

use crate::kinds::{BottomKind, Cut, Garments, HairStyle, Named, ShoeKind, TopKind};
use crate::{
    HEAD, LEFT_HIP, NECK, RIGHT_HIP, SLOT_BOTTOM, SLOT_HAIR, SLOT_SHOES, SLOT_TOP, Wardrobe,
};

/// Body anchors a garment vertex may blend.
pub(crate) const MAX_ANCHORS: usize = 3;

/// Where a garment vertex sits: a blend of offsets from up to three body vertices, each in that
/// vertex's local frame (tangent, bitangent, normal), plus folds along the first anchor's normal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Binding {
    pub anchors: [u32; MAX_ANCHORS],
    /// Summing to 1; unused anchors weigh 0.
    pub weights: [f32; MAX_ANCHORS],
    pub offsets: [Vec3; MAX_ANCHORS],
    /// Fold height at rest; posing scales it by how compressed the skin under it is.
    pub fold_m: f32,
}

impl Binding {
    /// The body vertex that weighs most.
    pub fn dominant_anchor(&self) -> u32 {
        let k = (0..MAX_ANCHORS)
            .max_by(|&i, &j| self.weights[i].total_cmp(&self.weights[j]).then(j.cmp(&i)))
            .unwrap_or(0);
        self.anchors[k]
    }
}

/// One garment of a mesh: its type, slot and how many of the mesh's vertices it has.
#[derive(Clone, Debug, PartialEq)]
pub struct Piece {
    pub name: &'static str,
    pub slot: u8,
    pub vertices: usize,
}

/// One outfit's garments, bound to the body: what [`GarmentMesh::pose`] turns into a frame's
/// geometry.
#[derive(Clone, Debug, PartialEq)]
pub struct GarmentMesh {
    pub(crate) bindings: Vec<Binding>,
    pub(crate) triangles: Vec<[u32; 3]>,
    /// Garment slot of each vertex (whose painted fabric it wears).
    pub(crate) slots: Vec<u8>,
    /// Pattern coordinates of each vertex, metres, as the painted garments have them.
    pub(crate) pattern: Vec<[f32; 2]>,
    pub(crate) occlusion: Vec<f32>,
    pub pieces: Vec<Piece>,
}

impl GarmentMesh {
    /// The body vertex garment vertex `i` is bound to most: the skin it covers.
    pub fn skin_vertex(&self, i: usize) -> usize {
        self.bindings[i].dominant_anchor() as usize
    }

    pub fn vertex_count(&self) -> usize {
        self.bindings.len()
    }

    pub fn triangle_count(&self) -> usize {
        self.triangles.len()
    }
}

/// The painted rules (`garment_slot` in render.wgsl), per corner, for choosing shell triangles.
fn covered_by_top(c: &GarmentCorner, clothing: &Clothing) -> bool {
    clothing.top.is_some_and(|top| {
        let f = Vec3::from(c.from_neck);
        let neck_centre = Vec3::new(0.0, -top.neck_drop_m, 0.6 * top.neck_drop_m);
        let opening = f.y > 0.0 || (f - neck_centre).length() < top.neck_radius_m;
        c.torso_height >= top.hem && c.arm <= top.sleeve_end && !opening
    })
}

fn covered_by_bottom(c: &GarmentCorner, clothing: &Clothing) -> bool {
    clothing
        .bottom
        .is_some_and(|b| c.torso_height <= b.waist && c.leg <= b.hem)
}

fn covered_by_shoes(c: &GarmentCorner, clothing: &Clothing) -> bool {
    clothing.shoes.is_some_and(|s| c.leg >= s.top)
}

fn covered_by_hair(c: &GarmentCorner, clothing: &Clothing) -> bool {
    clothing
        .hair
        .is_some_and(|h| c.from_neck[1] > h.hairline_m + HAIRLINE_SLOPE * c.from_neck[2])
}

/// How strongly a point folds: near the elbows, shoulders, knees, hips and ankles, where cloth
/// bunches when the joint bends.
fn fold_weight(c: &GarmentCorner) -> f32 {
    let near = |x: f32, at: f32| (-((x - at) / 0.25).powi(2)).exp();
    let arm = if c.arm >= 0.0 {
        near(c.arm, 1.0).max(0.6 * near(c.arm, 0.0))
    } else {
        0.0
    };
    let leg = if c.leg >= 0.0 {
        near(c.leg, 1.0)
            .max(0.5 * near(c.leg, 0.0))
            .max(near(c.leg, 1.95))
    } else {
        0.0
    };
    arm.max(leg).max(0.25)
}

/// A fold pattern of ridges across the limb, wavering around it, in [0, 1].
fn fold_wave(pattern: [f32; 2], seed: f32) -> f32 {
    let [around, along] = pattern;
    let phase = along / 0.045 + 0.6 * (around / 0.07 + seed).sin();
    0.5 + 0.5 * (TAU * phase).sin()
}

struct Builder<'w> {
    w: &'w Wardrobe,
    mesh: GarmentMesh,
}

impl<'w> Builder<'w> {
    fn new(w: &'w Wardrobe) -> Self {
        Builder {
            w,
            mesh: GarmentMesh {
                bindings: Vec::new(),
                triangles: Vec::new(),
                slots: Vec::new(),
                pattern: Vec::new(),
                occlusion: Vec::new(),
                pieces: Vec::new(),
            },
        }
    }

    fn push(&mut self, binding: Binding, slot: u8, pattern: [f32; 2]) -> u32 {
        let occlusion = binding
            .anchors
            .iter()
            .zip(binding.weights)
            .map(|(&a, wt)| wt * self.w.occlusion[a as usize])
            .sum::<f32>()
            // Cloth standing off the skin sees more of the sky than the skin under it.
            .sqrt();
        self.mesh.bindings.push(binding);
        self.mesh.slots.push(slot);
        self.mesh.pattern.push(pattern);
        self.mesh.occlusion.push(occlusion);
        (self.mesh.bindings.len() - 1) as u32
    }

    /// A binding at rest point `p`, blended from `anchors` with `weights`.
    fn bind(&self, p: Vec3, anchors: &[(u32, f32)]) -> Binding {
        let mut b = Binding {
            anchors: [0; MAX_ANCHORS],
            weights: [0.0; MAX_ANCHORS],
            offsets: [Vec3::ZERO; MAX_ANCHORS],
            fold_m: 0.0,
        };
        let anchors = &anchors[..anchors.len().min(MAX_ANCHORS)];
        let total: f32 = anchors.iter().map(|a| a.1).sum();
        for (k, &(a, wt)) in anchors.iter().enumerate() {
            let [t, bt, n] = self.w.frame(&self.w.rest, &self.w.rest_normals, a as usize);
            let d = p - self.w.rest[a as usize];
            b.anchors[k] = a;
            // Weights that vanish (a skirt's waist at its hem, with no leg found there) mean
            // equal shares.
            b.weights[k] = if total > 0.0 {
                wt / total
            } else {
                1.0 / anchors.len() as f32
            };
            b.offsets[k] = Vec3::new(d.dot(t), d.dot(bt), d.dot(n));
        }
        b
    }

    /// Records the vertices added since `first` as one garment.
    fn finish_piece(&mut self, name: &'static str, slot: u8, first: usize) {
        let vertices = self.mesh.bindings.len() - first;
        self.mesh.pieces.push(Piece {
            name,
            slot,
            vertices,
        });
    }

    /// A shell: the body triangles `covers` selects, offset by `offset(corner)` along the skin's
    /// normal, with folds, a hem band of the cut's thickness at every open edge, and thicker
    /// bands (cuffs, collars) where `cuff(corner)` says so.
    fn shell(
        &mut self,
        slot: u8,
        covers: impl Fn(&GarmentCorner) -> bool,
        offset: impl Fn(&GarmentCorner, usize) -> f32,
        cut: Cut,
        cuff: impl Fn(&GarmentCorner) -> f32,
    ) {
        let w = self.w;
        let selected: Vec<bool> = w.corners.iter().map(|c| c.iter().all(&covers)).collect();
        // Shell vertex of each distinct corner. Offsets and folds come from the vertex's own
        // coordinates, not the corner's, so both sides of a pattern seam meet.
        let mut shell = vec![u32::MAX; w.corner_count];
        for t in (0..w.triangles.len()).filter(|&t| selected[t]) {
            let ids = std::array::from_fn(|k| {
                let id = w.corner_ids[t][k] as usize;
                if shell[id] == u32::MAX {
                    let v = w.triangles[t][k];
                    let c = &w.vertex_corner[v as usize];
                    let d = offset(c, v as usize);
                    let p = w.rest[v as usize] + w.rest_normals[v as usize] * d;
                    let mut b = self.bind(p, &[(v, 1.0)]);
                    b.fold_m = cut.fold_m * fold_weight(c) * fold_wave(c.pattern, f32::from(slot));
                    shell[id] = self.push(b, slot, w.corners[t][k].pattern);
                }
                shell[id]
            });
            self.mesh.triangles.push(ids);
        }
        // A band of the cloth's thickness along every open edge (the hem, cuffs, the collar), in
        // triangle order, so the mesh does not depend on hashing.
        let mut band: HashMap<u32, (u32, u32)> = HashMap::new();
        for t in (0..w.triangles.len()).filter(|&t| selected[t]) {
            for k in 0..3 {
                let across = w.across[t][k];
                if across != crate::NO_TRIANGLE && selected[across as usize] {
                    continue;
                }
                let thick = cut.thickness_m * cuff(&w.corners[t][k]);
                let [ra, rb] = [k, (k + 1) % 3].map(|c| {
                    let i = shell[w.corner_ids[t][c] as usize];
                    *band.entry(i).or_insert_with(|| {
                        let base = self.mesh.bindings[i as usize];
                        let (pattern, slot) =
                            (self.mesh.pattern[i as usize], self.mesh.slots[i as usize]);
                        let mut outer = base;
                        outer.offsets[0].z += thick;
                        let mut inner = base;
                        inner.offsets[0].z = (inner.offsets[0].z - thick).max(0.001);
                        (
                            self.push(outer, slot, pattern),
                            self.push(inner, slot, pattern),
                        )
                    })
                });
                self.mesh.triangles.push([ra.0, rb.0, rb.1]);
                self.mesh.triangles.push([ra.0, rb.1, ra.1]);
            }
        }
    }

    /// The support of the body's cross-section at height `y` (within `band` metres) in direction
    /// `dir` about `centre`: the farthest of `vertices` (sorted by rest height), and which vertex
    /// that is.
    fn support(
        &self,
        vertices: &[u32],
        y: f32,
        band: f32,
        centre: Vec3,
        dir: Vec3,
    ) -> Option<(f32, u32)> {
        self.w
            .band(vertices, y, band)
            .iter()
            .map(|&v| {
                let p = self.w.rest[v as usize] - centre;
                (Vec3::new(p.x, 0.0, p.z).dot(dir), v)
            })
            .max_by(|a, b| a.0.total_cmp(&b.0))
    }

    /// The torso zone's vertices above and below 2 cm over the neck joint (the head, and the
    /// rest of the trunk), sorted by rest height.
    fn head_and_trunk(&self) -> (&'w [u32], &'w [u32]) {
        let w = self.w;
        let split = w.joints[NECK].y + 0.02;
        let at = w.torso.partition_point(|&v| w.rest[v as usize].y <= split);
        (&w.torso[at..], &w.torso[..at])
    }

    /// A surface of rings: `rings[i][j]` rest points with their bindings, joined ring to ring;
    /// `closed` joins each ring's last point to its first.
    fn rings(&mut self, rings: &[Vec<(Binding, [f32; 2])>], slot: u8, closed: bool) {
        let ids: Vec<Vec<u32>> = rings
            .iter()
            .map(|ring| {
                ring.iter()
                    .map(|&(b, pattern)| self.push(b, slot, pattern))
                    .collect()
            })
            .collect();
        for pair in ids.windows(2) {
            let m = pair[0].len();
            let spans = if closed { m } else { m - 1 };
            for j in 0..spans {
                let k = (j + 1) % m;
                let (a, b, c, d) = (pair[0][j], pair[0][k], pair[1][k], pair[1][j]);
                self.mesh.triangles.push([a, b, c]);
                self.mesh.triangles.push([a, c, d]);
            }
        }
    }

    /// A skirt from the waist to leg coordinate `hem`: rings around the hips' midpoint that
    /// follow the convex cross-section of the pelvis and both legs, eased and flared, each point
    /// blended from the waist (at the top) to the nearer thigh and the other (down the skirt) by
    /// its angle, so that legs apart stretch it and never tear it.
    fn skirt(&mut self, slot: u8, waist: f32, hem: f32, cut: Cut) {
        let w = self.w;
        let centre = (w.joints[LEFT_HIP] + w.joints[RIGHT_HIP]) * 0.5;
        let y_top = w.torso_level(waist);
        let y_hem = w.leg_height(hem);
        let (torso, left, right, all) = (&w.torso, &w.left_leg, &w.right_leg, &w.trunk_and_legs);
        const ANGLES: usize = 48;
        const RINGS: usize = 12;
        let mut rings = Vec::with_capacity(RINGS + 1);
        let mut last_radius = [0.1f32; ANGLES];
        let waist_anchor: Vec<Option<u32>> = (0..ANGLES)
            .map(|j| {
                let dir = direction(j as f32 / ANGLES as f32 * TAU);
                self.support(torso, y_top, 0.03, centre, dir).map(|s| s.1)
            })
            .collect();
        for i in 0..=RINGS {
            let s = i as f32 / RINGS as f32;
            let y = y_top + (y_hem - y_top) * s;
            let mut ring = Vec::with_capacity(ANGLES);
            for j in 0..ANGLES {
                let theta = j as f32 / ANGLES as f32 * TAU;
                let dir = direction(theta);
                let radius = self
                    .support(all, y, 0.025, centre, dir)
                    .map_or(last_radius[j], |s| s.0.max(0.02));
                // The hem hangs from the widest cross-section above it, not into the knees.
                let radius = radius.max(last_radius[j] * (1.0 - 0.15 * s));
                last_radius[j] = radius;
                let reach = radius + cut.ease_m + cut.flare_m * s * s;
                let p = Vec3::new(centre.x, y, centre.z) + dir * reach;
                let side = smoothstep(-0.6, 0.6, dir.x);
                let legs = 1.0 - (1.0 - s).powi(2);
                let mut anchors: Vec<(u32, f32)> = Vec::new();
                if let Some(a) = waist_anchor[j] {
                    anchors.push((a, 1.0 - legs));
                }
                let band = 0.03;
                for (vertices, weight) in [(&left, side), (&right, 1.0 - side)] {
                    if let Some((_, a)) =
                        self.support(vertices, y.max(w.leg_height(0.15)), band, centre, dir)
                    {
                        anchors.push((a, legs * weight + 1e-4));
                    }
                }
                if anchors.is_empty() {
                    // A coarse mesh (the boxes of a test body) may have no vertex near this
                    // height: the nearest vertex of the trunk and legs holds the point.
                    let nearest = all.iter().min_by(|&&u, &&v| {
                        let d = |v: u32| w.rest[v as usize].distance_squared(p);
                        d(u).total_cmp(&d(v)).then(u.cmp(&v))
                    });
                    anchors.extend(nearest.map(|&v| (v, 1.0)));
                }
                let b = self.bind(p, &anchors);
                ring.push((b, [theta * 0.15, y]));
            }
            if ring.len() == ANGLES {
                rings.push(ring);
            }
        }
        // The hem: a last ring the cloth's thickness inside the first one, so the edge has depth.
        if let Some(hem_ring) = rings.last() {
            let inner: Vec<(Binding, [f32; 2])> = hem_ring
                .iter()
                .map(|&(b, pattern)| {
                    let mut b = b;
                    for o in &mut b.offsets {
                        o.z -= cut.thickness_m;
                    }
                    (b, pattern)
                })
                .collect();
            rings.push(inner);
        }
        self.rings(&rings, slot, true);
    }

    /// Hair that falls from the head: rings around the head joint from just above the side
    /// hairline down to `length_m` below the neck joint, open at the face, each ring as wide as
    /// the head (and for long hair the shoulders and back) above it plus the hair's volume.
    fn curtain(&mut self, hairline_m: f32, volume_m: f32, length_m: f32) {
        let w = self.w;
        let neck = w.joints[NECK];
        let centre = w.joints[HEAD];
        let (head, torso) = self.head_and_trunk();
        let y_top = neck.y + hairline_m + 0.02;
        let y_end = neck.y - length_m;
        const ANGLES: usize = 28;
        const RINGS: usize = 10;
        // Open over the face: from 65 degrees either side of straight ahead (+Z) round the back.
        let open = 65f32.to_radians();
        let mut widest = [0.0f32; ANGLES];
        let mut rings = Vec::new();
        for i in 0..=RINGS {
            let s = i as f32 / RINGS as f32;
            let y = y_top + (y_end - y_top) * s;
            let mut ring = Vec::with_capacity(ANGLES);
            for j in 0..ANGLES {
                let theta = open + (TAU - 2.0 * open) * j as f32 / (ANGLES - 1) as f32;
                let dir = direction(theta);
                let on_head = self.support(head, y.max(neck.y + 0.03), 0.04, centre, dir);
                let mut radius = on_head.map_or(0.08, |s| s.0);
                let below_neck = y < neck.y;
                let on_torso = if below_neck {
                    self.support(torso, y, 0.03, centre, dir)
                } else {
                    None
                };
                if let Some((r, _)) = on_torso {
                    radius = radius.max(r);
                }
                widest[j] = widest[j].max(radius);
                let p = Vec3::new(centre.x, y, centre.z) + dir * (widest[j] + volume_m);
                let mut anchors = Vec::new();
                if let Some((_, a)) = on_head {
                    anchors.push((a, 1.0));
                }
                if let Some((_, a)) = on_torso {
                    anchors.push((a, 0.8 * ((neck.y - y) / length_m.max(0.01)).clamp(0.0, 1.0)));
                }
                if anchors.is_empty() {
                    continue;
                }
                ring.push((self.bind(p, &anchors), [theta * 0.1, y]));
            }
            if ring.len() == ANGLES {
                rings.push(ring);
            }
        }
        self.rings(&rings, SLOT_HAIR, false);
    }

    /// The back of the head at height `y_above_neck`: the farthest head vertex backwards (-Z)
    /// there, with the head's centre.
    fn back_of_head(&self, y_above_neck: f32) -> Option<(Vec3, u32)> {
        let w = self.w;
        let neck = w.joints[NECK];
        let (head, _) = self.head_and_trunk();
        let centre = w.joints[HEAD];
        self.support(head, neck.y + y_above_neck, 0.03, centre, Vec3::NEG_Z)
            .map(|(_, v)| (w.rest[v as usize], v))
    }

    /// A ponytail: a tapering tube from the back of the head, falling down and back.
    fn ponytail(&mut self, volume_m: f32, length_m: f32) {
        let Some((root, anchor)) = self.back_of_head(0.09) else {
            return;
        };
        const RINGS: usize = 10;
        const SIDES: usize = 10;
        let mut rings = Vec::new();
        for i in 0..=RINGS {
            let s = i as f32 / RINGS as f32;
            let centre = root
                + Vec3::new(0.0, 0.0, -(volume_m + 0.02))
                + Vec3::new(0.0, -length_m * s, -0.07 * (s * PI * 0.5).sin());
            let radius = 0.022 * (1.0 - 0.75 * s) + 0.004;
            let ring = (0..SIDES)
                .map(|j| {
                    let a = j as f32 / SIDES as f32 * TAU;
                    let p = centre + Vec3::new(a.cos() * radius, 0.0, a.sin() * radius);
                    (self.bind(p, &[(anchor, 1.0)]), [a * 0.02, p.y])
                })
                .collect();
            rings.push(ring);
        }
        self.rings(&rings, SLOT_HAIR, true);
    }

    /// A bun: a ball of hair high on the back of the head.
    fn bun(&mut self, volume_m: f32) {
        let Some((root, anchor)) = self.back_of_head(0.14) else {
            return;
        };
        let radius = 0.042;
        let centre = root + Vec3::new(0.0, 0.01, -(radius * 0.6 + volume_m));
        const STACKS: usize = 8;
        const SLICES: usize = 12;
        let rings: Vec<Vec<(Binding, [f32; 2])>> = (1..STACKS)
            .map(|i| {
                let phi = PI * i as f32 / STACKS as f32;
                (0..SLICES)
                    .map(|j| {
                        let a = TAU * j as f32 / SLICES as f32;
                        let d = Vec3::new(phi.sin() * a.cos(), phi.cos(), phi.sin() * a.sin());
                        let p = centre + d * radius;
                        (self.bind(p, &[(anchor, 1.0)]), [a * radius, phi * radius])
                    })
                    .collect()
            })
            .collect();
        self.rings(&rings, SLOT_HAIR, true);
    }
}

/// A horizontal unit direction at `theta` from straight ahead (+Z) towards the body's left (+X).
fn direction(theta: f32) -> Vec3 {
    Vec3::new(theta.sin(), 0.0, theta.cos())
}

fn smoothstep(a: f32, b: f32, x: f32) -> f32 {
    let t = ((x - a) / (b - a)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

impl Wardrobe {
    /// The garment mesh of an outfit: `clothing` says where each painted garment sits (the
    /// geometry covers the same skin), `garments` how each is cut. Pieces that `clothing` does
    /// not paint are not built.
    pub fn dress(&self, clothing: &Clothing, garments: &Garments) -> GarmentMesh {
        let mut b = Builder::new(self);
        // Bottom first: where a top overlaps it, the top stands off it.
        let mut bottom_offset: HashMap<usize, f32> = HashMap::new();
        if let (Some((kind, cut)), Some(paint)) = (garments.bottom, clothing.bottom) {
            let first = b.mesh.bindings.len();
            if kind.is_skirt() {
                b.skirt(SLOT_BOTTOM, paint.waist, paint.hem, cut);
                for (v, c) in self.vertex_corner.iter().enumerate() {
                    if covered_by_bottom(c, clothing) && c.torso_height >= 0.0 {
                        bottom_offset.insert(v, cut.ease_m);
                    }
                }
            } else {
                let hem = paint.hem;
                let offset = |c: &GarmentCorner, _v: usize| {
                    let towards_hem = if c.leg >= 0.0 {
                        (c.leg / hem.max(0.1)).clamp(0.0, 1.0)
                    } else {
                        0.0
                    };
                    cut.ease_m + cut.flare_m * towards_hem * towards_hem
                };
                b.shell(
                    SLOT_BOTTOM,
                    |c| {
                        covered_by_bottom(c, clothing) && !covered_by_shoes_under(c, clothing, kind)
                    },
                    offset,
                    cut,
                    |_| 1.0,
                );
                for (v, c) in self.vertex_corner.iter().enumerate() {
                    if covered_by_bottom(c, clothing) {
                        bottom_offset.insert(v, offset(c, v) + cut.fold_m + cut.thickness_m);
                    }
                }
            }
            b.finish_piece(kind.name(), SLOT_BOTTOM, first);
        }
        if let (Some((kind, cut)), Some(paint)) = (garments.top, clothing.top) {
            let first = b.mesh.bindings.len();
            let hem = paint.hem;
            b.shell(
                SLOT_TOP,
                |c| covered_by_top(c, clothing),
                |c, v| {
                    // Loose tops flare towards the hem (torso) and the cuffs (sleeves).
                    let towards_hem = if c.arm >= 0.0 {
                        (c.arm / paint.sleeve_end.max(0.1)).clamp(0.0, 1.0) * 0.5
                    } else {
                        (1.0 - (c.torso_height - hem) / (1.0 - hem).max(0.1)).clamp(0.0, 1.0)
                    };
                    let d = cut.ease_m + cut.flare_m * towards_hem * towards_hem;
                    bottom_offset
                        .get(&v)
                        .map_or(d, |&under| d.max(under + 0.004))
                },
                cut,
                |c| {
                    let collar = c.from_neck[1] > -0.08 && c.arm < 0.0;
                    let cuff = c.arm >= 0.0;
                    match (collar, cuff, kind) {
                        (true, _, TopKind::Jacket) => 3.0,
                        (true, _, _) => 1.5,
                        (_, true, _) => 1.3,
                        _ => 1.0,
                    }
                },
            );
            b.finish_piece(kind.name(), SLOT_TOP, first);
        }
        if garments.shoes != ShoeKind::Barefoot && clothing.shoes.is_some() {
            let first = b.mesh.bindings.len();
            let sole = garments.sole_m;
            let ease = if garments.shoes == ShoeKind::Boots {
                0.008
            } else {
                0.005
            };
            let normals = &self.rest_normals;
            b.shell(
                SLOT_SHOES,
                |c| covered_by_shoes(c, clothing),
                |_, v| ease + sole * (-normals[v].y).clamp(0.0, 1.0),
                Cut {
                    ease_m: ease,
                    flare_m: 0.0,
                    fold_m: 0.0,
                    thickness_m: 0.004,
                },
                |_| 1.0,
            );
            b.finish_piece(garments.shoes.name(), SLOT_SHOES, first);
        }
        let hair = garments.hair;
        if let (false, Some(paint)) = (hair.style == HairStyle::Bald, clothing.hair) {
            let first = b.mesh.bindings.len();
            b.shell(
                SLOT_HAIR,
                |c| covered_by_hair(c, clothing),
                |_, _| hair.volume_m,
                Cut {
                    ease_m: hair.volume_m,
                    flare_m: 0.0,
                    fold_m: 0.0,
                    thickness_m: 0.004,
                },
                |_| 1.0,
            );
            match hair.style {
                HairStyle::Bob | HairStyle::Long => {
                    b.curtain(paint.hairline_m, hair.volume_m, hair.length_m)
                }
                HairStyle::Ponytail => b.ponytail(hair.volume_m, hair.length_m),
                HairStyle::Bun => b.bun(hair.volume_m),
                HairStyle::Short | HairStyle::Bald => {}
            }
            b.finish_piece(hair.style.name(), SLOT_HAIR, first);
        }
        b.mesh
    }
}

/// Trousers end where shoes begin, except that their hem stands over the shoe's top.
fn covered_by_shoes_under(c: &GarmentCorner, clothing: &Clothing, kind: BottomKind) -> bool {
    kind != BottomKind::Shorts && clothing.shoes.is_some_and(|s| c.leg >= s.top + 0.15)
}
