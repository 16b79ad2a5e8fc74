//! Garments, hair and shoes with geometry for SMPL-format bodies.
//!
//! The painted clothing (`pdhuman_render::clothing`) says where each garment sits on the body, in
//! garment coordinates that every SMPL-topology body has; this crate gives those garments a shape
//! that stands off the skin. It never reads a mesh's vertex ids: everything is found from the
//! garment coordinates, the rest template and its joints, so it dresses the open body, a user's
//! SMPL file and the tests' stick figure alike.
//!
//! 1. [`Wardrobe::new`], once per body model: the rest surface, its outward normals and where the
//!    head, hips and legs are.
//! 2. [`Wardrobe::dress`], once per sample: one [`GarmentMesh`] for the outfit. Shells (tops,
//!    trousers, shoes, the hair cap) are the covered skin offset along its normal by the drawn
//!    ease, with folds near the joints, a rolled hem and a band that closes the gap between the
//!    hem and the skin; skirts, long hair, ponytails and buns are surfaces of their own, built
//!    around the body's rest cross-sections. Every garment vertex is bound to up to three body
//!    vertices: an offset in each one's local frame (normal, and a tangent towards a neighbour),
//!    blended by weights. A skirt blends the waist with both thighs by angle, so it stretches
//!    between the legs instead of tearing.
//! 3. [`GarmentMesh::pose`], once per frame: the bindings evaluated on the posed body, then every
//!    garment vertex that the posed body would swallow (another limb pressed against it) pushed
//!    out to just above the skin, then smooth normals.
//!
//! Garments are RGB only. The labels stay the body's: the renderer draws them after the body and
//! never into the label targets.

mod build;
mod capsules;
pub mod inside;
mod kinds;
mod pose;

pub use build::GarmentMesh;
pub use kinds::{
    BottomKind, Cut, FabricKind, Garments, HairCut, HairStyle, Named, ShoeKind, TopKind,
};
pub use pose::PosedGarments;

use std::collections::HashMap;

use capsules::Capsule;
use glam::Vec3;
use pdhuman_render::GarmentCorner;

/// The shader's garment slots (`pdhuman_render::clothing`): which painted garment's fabric a
/// garment vertex wears.
pub const SLOT_TOP: u8 = 0;
pub const SLOT_BOTTOM: u8 = 1;
pub const SLOT_SHOES: u8 = 2;
pub const SLOT_HAIR: u8 = 3;

/// How far above the skin a pushed-out garment vertex ends, metres.
pub const PUSH_OUT_MARGIN_M: f32 = 0.002;

/// SMPL joints the builders use (docs/ARCHITECTURE.md lists the order).
const PELVIS: usize = 0;
const LEFT_HIP: usize = 1;
const RIGHT_HIP: usize = 2;
const LEFT_KNEE: usize = 4;
const LEFT_ANKLE: usize = 7;
const NECK: usize = 12;
const HEAD: usize = 15;

/// The rest body a wardrobe is built on: the model's zero-shape T-pose template.
#[derive(Clone, Copy, Debug)]
pub struct RestBody<'a> {
    /// Template vertices in SMPL's frame (Y up, the body faces +Z), metres.
    pub vertices: &'a [[f32; 3]],
    pub triangles: &'a [[u32; 3]],
    /// Each triangle's corners in garment coordinates, as the renderer paints them.
    pub corners: &'a [[GarmentCorner; 3]],
    /// The 24 rest joints regressed from the template.
    pub joints: &'a [[f32; 3]; 24],
    /// Ambient occlusion per vertex (1: open sky), or empty.
    pub occlusion: &'a [f32],
    /// Each triangle's SMPL part (1..=24: its joint plus one), as the IUV labels have it.
    pub triangle_parts: &'a [u8],
    /// The kinematic tree: each joint's parent.
    pub parents: &'a [Option<usize>; 24],
}

/// Why a body cannot be dressed.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum WardrobeError {
    #[error("rest body: {field}: expected {expected}, found {found}")]
    InvalidBody {
        field: &'static str,
        expected: String,
        found: String,
    },
}

/// Garment zone of a vertex, from the garment coordinates of a corner on it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Zone {
    Torso,
    Arm,
    Leg,
}

impl Zone {
    fn of(corner: &GarmentCorner) -> Zone {
        if corner.arm >= 0.0 {
            Zone::Arm
        } else if corner.leg >= 0.0 {
            Zone::Leg
        } else {
            Zone::Torso
        }
    }
}

/// A body prepared for dressing.
#[derive(Clone, Debug)]
pub struct Wardrobe {
    rest: Vec<Vec3>,
    /// Outward unit normals of the rest template.
    rest_normals: Vec<Vec3>,
    /// A neighbour of each vertex, which fixes the tangent of its local frame.
    neighbour: Vec<u32>,
    triangles: Vec<[u32; 3]>,
    corners: Vec<[GarmentCorner; 3]>,
    /// Garment coordinates of one corner on each vertex (the first triangle's).
    vertex_corner: Vec<GarmentCorner>,
    occlusion: Vec<f32>,
    joints: [Vec3; 24],
    /// Height of the lowest template vertex (the soles).
    sole_y: f32,
    /// Whether the template's triangles wind clockwise seen from outside, so their normals
    /// point in.
    inward_winding: bool,
    /// The rest skin area around each vertex, against which posing measures compression.
    rest_areas: Vec<f32>,
    /// The joint whose part each vertex belongs to (its first triangle's).
    vertex_joint: Vec<u8>,
    /// The limbs as capsules between posed joints, which push out garment vertices that a pose
    /// buries deep in another limb, beyond the reach of the nearest-vertex test.
    capsules: Vec<Capsule>,
    parents: [Option<usize>; 24],
    /// Each triangle corner's distinct (vertex, pattern coordinates) id: garment shells split
    /// where the pattern does, as sewn clothing has a seam there.
    corner_ids: Vec<[u32; 3]>,
    corner_count: usize,
    /// The triangle across each triangle's edge k (corners k and k + 1), or [`NO_TRIANGLE`].
    across: Vec<[u32; 3]>,
    /// Vertices of the torso zone (pelvis to head), of each leg, and of the torso and both legs
    /// together, each sorted by rest height for cross-section queries.
    pub(crate) torso: Vec<u32>,
    pub(crate) left_leg: Vec<u32>,
    pub(crate) right_leg: Vec<u32>,
    pub(crate) trunk_and_legs: Vec<u32>,
}

/// No triangle across an edge (an open edge of the body mesh).
const NO_TRIANGLE: u32 = u32::MAX;
/// The share of a parent's or child's capsule, from the joint it shares with the cloth's part,
/// that does not push the cloth out ([`Wardrobe::capsule_span`]).
const SHARED_JOINT_SPAN: f32 = 0.3;

impl Wardrobe {
    pub fn new(body: RestBody) -> Result<Self, WardrobeError> {
        let n = body.vertices.len();
        let invalid = |field, expected: String, found: String| WardrobeError::InvalidBody {
            field,
            expected,
            found,
        };
        if body.corners.len() != body.triangles.len() {
            return Err(invalid(
                "corners",
                format!("{} (one per triangle)", body.triangles.len()),
                body.corners.len().to_string(),
            ));
        }
        if body.triangle_parts.len() != body.triangles.len()
            || body.triangle_parts.iter().any(|&p| !(1..=24).contains(&p))
        {
            return Err(invalid(
                "triangle_parts",
                format!(
                    "{} parts in 1..=24 (one per triangle)",
                    body.triangles.len()
                ),
                format!("{} entries", body.triangle_parts.len()),
            ));
        }
        if !body.occlusion.is_empty() && body.occlusion.len() != n {
            return Err(invalid(
                "occlusion",
                format!("{n} (one per vertex) or none"),
                body.occlusion.len().to_string(),
            ));
        }
        if let Some(bad) = body.triangles.iter().flatten().find(|&&v| v as usize >= n) {
            return Err(invalid(
                "triangles",
                format!("vertex indices below {n}"),
                bad.to_string(),
            ));
        }
        let mut normals = vec![[0.0; 3]; n];
        pdhuman_render::vertex_normals(body.vertices, body.triangles, &mut normals);
        let rest: Vec<Vec3> = body.vertices.iter().map(|&p| Vec3::from(p)).collect();
        let centre = rest.iter().copied().sum::<Vec3>() / n.max(1) as f32;
        // Normals follow the winding; most of a closed body's normals point away from its
        // centre when they point out.
        let outward: f32 = rest
            .iter()
            .zip(&normals)
            .map(|(&p, &m)| (p - centre).dot(Vec3::from(m)).signum())
            .sum();
        let inward_winding = outward < 0.0;
        let sign = if inward_winding { -1.0 } else { 1.0 };
        let rest_normals = normals.iter().map(|&m| Vec3::from(m) * sign).collect();
        let mut neighbour: Vec<u32> = (0..n as u32).collect();
        let mut vertex_corner = vec![GarmentCorner::default(); n];
        let mut vertex_joint = vec![0u8; n];
        let mut seen = vec![false; n];
        for ((triangle, corners), part) in body
            .triangles
            .iter()
            .zip(body.corners)
            .zip(body.triangle_parts)
        {
            for k in 0..3 {
                let v = triangle[k] as usize;
                // The farthest neighbour fixes the tangent best (and a neighbour at the same
                // spot, as a duplicated vertex is, not at all).
                for other in [triangle[(k + 1) % 3], triangle[(k + 2) % 3]] {
                    let far = |u: u32| {
                        Vec3::from(body.vertices[u as usize]).distance(Vec3::from(body.vertices[v]))
                    };
                    if far(other) > far(neighbour[v]) {
                        neighbour[v] = other;
                    }
                }
                if !seen[v] {
                    seen[v] = true;
                    vertex_corner[v] = corners[k];
                    vertex_joint[v] = part - 1;
                }
            }
        }
        let sole_y = rest.iter().map(|p| p.y).fold(f32::INFINITY, f32::min);
        let mut wardrobe = Wardrobe {
            rest,
            rest_normals,
            neighbour,
            triangles: body.triangles.to_vec(),
            corners: body.corners.to_vec(),
            vertex_corner,
            occlusion: if body.occlusion.is_empty() {
                vec![1.0; n]
            } else {
                body.occlusion.to_vec()
            },
            joints: body.joints.map(Vec3::from),
            sole_y,
            inward_winding,
            rest_areas: Vec::new(),
            capsules: Vec::new(),
            vertex_joint,
            parents: *body.parents,
            corner_ids: Vec::new(),
            corner_count: 0,
            across: Vec::new(),
            torso: Vec::new(),
            left_leg: Vec::new(),
            right_leg: Vec::new(),
            trunk_and_legs: Vec::new(),
        };
        wardrobe.rest_areas = wardrobe.vertex_areas(&wardrobe.rest);
        wardrobe.capsules = Capsule::fit(
            &wardrobe.rest,
            &wardrobe.vertex_joint,
            body.joints,
            body.parents,
        );
        wardrobe.index_corners();
        wardrobe.sort_zones();
        Ok(wardrobe)
    }

    /// The distinct corners and the triangles across each edge.
    fn index_corners(&mut self) {
        let mut ids: HashMap<(u32, [u32; 2]), u32> = HashMap::new();
        let mut edges: HashMap<(u32, u32), Vec<(usize, usize)>> = HashMap::new();
        self.corner_ids = Vec::with_capacity(self.triangles.len());
        for (t, (triangle, corners)) in self.triangles.iter().zip(&self.corners).enumerate() {
            let mut corner_ids = [0; 3];
            for k in 0..3 {
                let key = (triangle[k], corners[k].pattern.map(f32::to_bits));
                let next = ids.len() as u32;
                corner_ids[k] = *ids.entry(key).or_insert(next);
                let (a, b) = (triangle[k], triangle[(k + 1) % 3]);
                edges.entry((a.min(b), a.max(b))).or_default().push((t, k));
            }
            self.corner_ids.push(corner_ids);
        }
        self.corner_count = ids.len();
        self.across = vec![[NO_TRIANGLE; 3]; self.triangles.len()];
        for sides in edges.values() {
            if let [(t, k), (u, l)] = sides[..] {
                self.across[t][k] = u as u32;
                self.across[u][l] = t as u32;
            }
        }
    }

    fn sort_zones(&mut self) {
        let centre_x = (self.joints[LEFT_HIP].x + self.joints[RIGHT_HIP].x) * 0.5;
        let sorted = |keep: &dyn Fn(Zone, Vec3) -> bool| {
            // Only vertices with skin around them: a vertex of degenerate triangles has no normal
            // to carry a garment's offset.
            let mut v: Vec<u32> = (0..self.rest.len() as u32)
                .filter(|&v| self.rest_areas[v as usize] > 1e-10)
                .filter(|&v| keep(self.zone(v as usize), self.rest[v as usize]))
                .collect();
            v.sort_by(|&a, &b| {
                self.rest[a as usize]
                    .y
                    .total_cmp(&self.rest[b as usize].y)
                    .then(a.cmp(&b))
            });
            v
        };
        let sets = [
            sorted(&|z, _| z == Zone::Torso),
            sorted(&|z, p| z == Zone::Leg && p.x > centre_x),
            sorted(&|z, p| z == Zone::Leg && p.x <= centre_x),
            sorted(&|z, _| z != Zone::Arm),
        ];
        [
            self.torso,
            self.left_leg,
            self.right_leg,
            self.trunk_and_legs,
        ] = sets;
    }

    /// The vertices of `sorted` (by rest height) within `band` of height `y`.
    pub(crate) fn band<'s>(&self, sorted: &'s [u32], y: f32, band: f32) -> &'s [u32] {
        let height = |v: &u32| self.rest[*v as usize].y;
        let start = sorted.partition_point(|v| height(v) < y - band);
        let end = sorted.partition_point(|v| height(v) <= y + band);
        &sorted[start..end.max(start)]
    }

    /// Which part of `capsule` garment vertices over joint `own`'s part are pushed out of
    /// (`Capsule::push_out`'s span), or `None` when they may lie anywhere in it: their own limb,
    /// two parts of the trunk, or a parent's limb that does not end at their joint. Cloth over a
    /// joint covers both its limbs, so a parent's or child's capsule counts only away from the
    /// joint they share: a thigh raised into a jacket's hem, or a calf pressed into the back of
    /// the thigh, pushes the cloth out; the cloth across the hip or the knee stays where it is.
    fn capsule_span(&self, own: usize, capsule: &Capsule) -> Option<[f32; 2]> {
        const TRUNK: [usize; 7] = [0, 3, 6, 9, 12, 13, 14];
        let b = capsule.joint;
        if own == b || (TRUNK.contains(&own) && TRUNK.contains(&b)) {
            None
        } else if self.parents[b] == Some(own) {
            Some([SHARED_JOINT_SPAN, 1.0])
        } else if self.parents[own] == Some(b) {
            (capsule.child == own).then_some([0.0, 1.0 - SHARED_JOINT_SPAN])
        } else {
            Some([0.0, 1.0])
        }
    }

    fn zone(&self, v: usize) -> Zone {
        Zone::of(&self.vertex_corner[v])
    }

    /// The local frame of body vertex `v` on `positions` with normals `normals`: tangent towards
    /// its neighbour, bitangent, normal.
    fn frame(&self, positions: &[Vec3], normals: &[Vec3], v: usize) -> [Vec3; 3] {
        let n = normals[v];
        let towards = positions[self.neighbour[v] as usize] - positions[v];
        let t = (towards - n * towards.dot(n)).normalize_or(n.any_orthonormal_vector());
        [t, n.cross(t), n]
    }

    /// The rest height at leg coordinate `leg` (0 hip, 1 knee, 2 ankle, 3 sole), as the garment
    /// coordinates measure it.
    fn leg_height(&self, leg: f32) -> f32 {
        let heights = [
            self.joints[LEFT_HIP].y,
            self.joints[LEFT_KNEE].y,
            self.joints[LEFT_ANKLE].y,
            self.sole_y,
        ];
        let i = (leg.floor().max(0.0) as usize).min(2);
        let t = leg - i as f32;
        heights[i] + (heights[i + 1] - heights[i]) * t
    }

    /// The rest height at torso height `h` (0 pelvis joint, 1 neck joint).
    fn torso_level(&self, h: f32) -> f32 {
        let [pelvis, neck] = [self.joints[PELVIS].y, self.joints[NECK].y];
        pelvis + (neck - pelvis) * h
    }
}
