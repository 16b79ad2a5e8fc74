//! Procedural test meshes in the camera frame, with per-corner UVs and parts, shared by the GPU
//! tests and the benchmark example (which includes this file with `#[path]`).

#![allow(dead_code)] // each includer uses a different subset

use std::f32::consts::{PI, TAU};
use std::ops::Range;

use pdhuman_render::MeshTopology;

/// A mesh plus its posed vertices and which triangles belong to which object.
pub struct Scene {
    pub topology: MeshTopology,
    pub vertices: Vec<[f32; 3]>,
    /// Triangle index range of each object, in the order they were added.
    pub objects: Vec<Range<usize>>,
}

impl Scene {
    pub fn new() -> Self {
        Scene {
            topology: MeshTopology {
                vertex_count: 0,
                triangles: Vec::new(),
                corner_uvs: Vec::new(),
                triangle_parts: Vec::new(),
                corner_garments: Vec::new(),
                vertex_occlusion: Vec::new(),
            },
            vertices: Vec::new(),
            objects: Vec::new(),
        }
    }

    /// The object a triangle belongs to.
    pub fn object_of(&self, triangle: usize) -> usize {
        self.objects
            .iter()
            .position(|r| r.contains(&triangle))
            .expect("triangle in some object")
    }

    fn push_vertex(&mut self, p: [f32; 3]) -> u32 {
        self.vertices.push(p);
        self.topology.vertex_count = self.vertices.len();
        (self.vertices.len() - 1) as u32
    }

    fn push_triangle(&mut self, tri: [u32; 3], uvs: [[f32; 2]; 3], part: u8) {
        self.topology.triangles.push(tri);
        self.topology.corner_uvs.push(uvs);
        self.topology.triangle_parts.push(part);
    }

    fn begin(&mut self) -> usize {
        self.topology.triangles.len()
    }

    fn end(&mut self, first: usize) {
        self.objects.push(first..self.topology.triangles.len());
    }

    /// A UV sphere: U = longitude / 2pi, V = 1 - colatitude / pi (a seam column of duplicated
    /// vertices so U reaches 1). Part = `first_part` + latitude band (`bands` bands).
    pub fn add_sphere(
        &mut self,
        center: [f32; 3],
        radius: f32,
        rings: u32,
        segments: u32,
        first_part: u8,
        bands: u32,
    ) {
        let start = self.begin();
        let base = self.vertices.len() as u32;
        for a in 0..=rings {
            let theta = PI * a as f32 / rings as f32;
            for b in 0..=segments {
                let phi = TAU * b as f32 / segments as f32;
                self.push_vertex([
                    center[0] + radius * theta.sin() * phi.cos(),
                    center[1] - radius * theta.cos(),
                    center[2] + radius * theta.sin() * phi.sin(),
                ]);
            }
        }
        let uv = |a: u32, b: u32| [b as f32 / segments as f32, 1.0 - a as f32 / rings as f32];
        let index = |a: u32, b: u32| base + a * (segments + 1) + b;
        for a in 0..rings {
            let part = first_part + (a * bands / rings) as u8;
            for b in 0..segments {
                self.push_triangle(
                    [index(a, b), index(a + 1, b), index(a + 1, b + 1)],
                    [uv(a, b), uv(a + 1, b), uv(a + 1, b + 1)],
                    part,
                );
                self.push_triangle(
                    [index(a, b), index(a + 1, b + 1), index(a, b + 1)],
                    [uv(a, b), uv(a + 1, b + 1), uv(a, b + 1)],
                    part,
                );
            }
        }
        self.end(start);
    }

    /// An axis-aligned box of 8 shared vertices; each face maps the whole [0,1]^2 UV square, which
    /// only per-corner UVs allow. Part `part` + face index (6 faces).
    pub fn add_box(&mut self, center: [f32; 3], half: [f32; 3], part: u8) {
        let start = self.begin();
        let base = self.vertices.len() as u32;
        for i in 0..8u32 {
            let sign = |bit: u32| if i & bit != 0 { 1.0 } else { -1.0 };
            self.push_vertex([
                center[0] + sign(1) * half[0],
                center[1] + sign(2) * half[1],
                center[2] + sign(4) * half[2],
            ]);
        }
        let faces = [
            [0, 4, 6, 2],
            [1, 3, 7, 5],
            [0, 1, 5, 4],
            [2, 6, 7, 3],
            [0, 2, 3, 1],
            [4, 5, 7, 6],
        ];
        let square = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        for (f, q) in faces.iter().enumerate() {
            let v = q.map(|k| base + k);
            self.push_triangle(
                [v[0], v[1], v[2]],
                [square[0], square[1], square[2]],
                part + f as u8,
            );
            self.push_triangle(
                [v[0], v[2], v[3]],
                [square[0], square[2], square[3]],
                part + f as u8,
            );
        }
        self.end(start);
    }

    /// A vertical (camera y) capped cylinder: side part `part`, caps `part + 1`.
    pub fn add_cylinder(
        &mut self,
        center: [f32; 3],
        radius: f32,
        half_height: f32,
        segments: u32,
        part: u8,
    ) {
        let start = self.begin();
        let base = self.vertices.len() as u32;
        for b in 0..=segments {
            let phi = TAU * b as f32 / segments as f32;
            for y in [-half_height, half_height] {
                self.push_vertex([
                    center[0] + radius * phi.cos(),
                    center[1] + y,
                    center[2] + radius * phi.sin(),
                ]);
            }
        }
        let caps = [
            self.push_vertex([center[0], center[1] - half_height, center[2]]),
            self.push_vertex([center[0], center[1] + half_height, center[2]]),
        ];
        let index = |b: u32, top: u32| base + 2 * b + top;
        let u = |b: u32| b as f32 / segments as f32;
        for b in 0..segments {
            self.push_triangle(
                [index(b, 0), index(b + 1, 0), index(b + 1, 1)],
                [[u(b), 0.0], [u(b + 1), 0.0], [u(b + 1), 1.0]],
                part,
            );
            self.push_triangle(
                [index(b, 0), index(b + 1, 1), index(b, 1)],
                [[u(b), 0.0], [u(b + 1), 1.0], [u(b), 1.0]],
                part,
            );
            for (top, cap) in caps.iter().enumerate() {
                let top = top as u32;
                let rim = |k: u32| {
                    let phi = TAU * k as f32 / segments as f32;
                    [0.5 + 0.5 * phi.cos(), 0.5 + 0.5 * phi.sin()]
                };
                self.push_triangle(
                    [*cap, index(b, top), index(b + 1, top)],
                    [[0.5, 0.5], rim(b), rim(b + 1)],
                    part + 1,
                );
            }
        }
        self.end(start);
    }
}

/// Objects from 0.09 m to 2.9 m: a sphere, a nearby box, a very close small box (a limb at the
/// lens) and a distant cylinder, with 20 parts in all.
pub fn test_scene() -> Scene {
    let mut scene = Scene::new();
    scene.add_sphere([0.0, 0.05, 1.5], 0.45, 40, 80, 1, 8);
    scene.add_box([0.38, 0.22, 0.8], [0.1, 0.08, 0.12], 9);
    scene.add_box([-0.04, 0.0, 0.12], [0.02, 0.02, 0.03], 15);
    scene.add_cylinder([-0.5, -0.1, 2.5], 0.2, 0.4, 48, 21);
    scene
}

/// A sphere of 13,861 vertices and 27,224 triangles, about the size of the body mesh, filling
/// much of a 60-degree view like a person would.
pub fn body_sized_scene() -> Scene {
    let mut scene = Scene::new();
    scene.add_sphere([0.0, 0.0, 2.0], 0.8, 82, 166, 1, 24);
    scene
}
