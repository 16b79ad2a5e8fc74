//! The body on the GPU: its triangle corners merged for indexed drawing, and each frame's posed
//! corners (positions and smooth normals in the camera frame) gathered on the CPU.

use bytemuck::Zeroable;
use wgpu::util::DeviceExt;

use super::gpu_types::{Corner, GarmentVertexGpu, PosedCorner, ShadingCornerGpu};
use crate::{GarmentGeometry, MeshTopology};

/// The mesh's buffers and the scratch space each frame's corners are gathered in.
pub(super) struct MeshBuffers {
    triangles: Vec<[u32; 3]>,
    pub vertex_count: usize,
    /// Whether the mesh has garment coordinates, i.e. frames may be dressed.
    pub dressable: bool,
    /// Static part and UV of each distinct corner.
    pub corners: wgpu::Buffer,
    /// The mesh vertex of each distinct corner, to gather its posed position and normal.
    corner_vertices: Vec<u32>,
    /// Three distinct corners per triangle, in the mesh's triangle order.
    pub indices: wgpu::Buffer,
    pub index_count: u32,
    /// Rewritten every frame from `corner_scratch`.
    pub posed_corners: wgpu::Buffer,
    pub garment_corners: wgpu::Buffer,
    /// Per-vertex normals and the expanded corners, reused every frame.
    normal_scratch: Vec<[f32; 3]>,
    corner_scratch: Vec<PosedCorner>,
}

impl MeshBuffers {
    pub fn new(device: &wgpu::Device, mesh: &MeshTopology) -> Self {
        let DistinctCorners {
            vertices: corner_vertices,
            corners,
            garments,
            indices,
        } = DistinctCorners::of(mesh);
        let corner_buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("triangle corners"),
            contents: bytemuck::cast_slice(&corners),
            usage: wgpu::BufferUsages::VERTEX,
        });
        let index_buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("triangle indices"),
            contents: bytemuck::cast_slice(&indices),
            usage: wgpu::BufferUsages::INDEX,
        });
        let garment_buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("garment corners"),
            contents: bytemuck::cast_slice(&garments),
            usage: wgpu::BufferUsages::VERTEX,
        });
        let posed_corners = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("posed corners"),
            size: (corners.len() * size_of::<PosedCorner>()) as u64,
            usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        MeshBuffers {
            triangles: mesh.triangles.clone(),
            vertex_count: mesh.vertex_count,
            dressable: !mesh.corner_garments.is_empty(),
            corners: corner_buffer,
            corner_scratch: vec![PosedCorner::zeroed(); corner_vertices.len()],
            corner_vertices,
            indices: index_buffer,
            index_count: indices.len() as u32,
            posed_corners,
            garment_corners: garment_buffer,
            normal_scratch: vec![[0.0; 3]; mesh.vertex_count],
        }
    }

    /// Computes the posed corners of `vertices_cam` (already validated) into the scratch, with
    /// `normals_cam` as their normals, or their normals computed here.
    pub fn pose(&mut self, vertices_cam: &[[f32; 3]], normals_cam: Option<&[[f32; 3]]>) {
        let normals = match normals_cam {
            Some(normals) => normals,
            None => {
                vertex_normals(vertices_cam, &self.triangles, &mut self.normal_scratch);
                &self.normal_scratch
            }
        };
        for (slot, &v) in self.corner_scratch.iter_mut().zip(&self.corner_vertices) {
            *slot = PosedCorner {
                position: vertices_cam[v as usize],
                normal: normals[v as usize],
            };
        }
    }

    /// Queues the upload of the posed corners ahead of the next submission.
    pub fn write(&self, queue: &wgpu::Queue) {
        queue.write_buffer(
            &self.posed_corners,
            0,
            bytemuck::cast_slice(&self.corner_scratch),
        );
    }
}

/// A frame's garment meshes on the GPU: rewritten every frame, grown when a frame needs more.
pub(super) struct GarmentBuffers {
    pub vertices: wgpu::Buffer,
    pub indices: wgpu::Buffer,
    pub index_count: u32,
    vertex_scratch: Vec<GarmentVertexGpu>,
    index_scratch: Vec<u32>,
}

impl GarmentBuffers {
    pub fn new(device: &wgpu::Device) -> Self {
        GarmentBuffers {
            vertices: garment_buffer(device, "garment vertices", 0, wgpu::BufferUsages::VERTEX),
            indices: garment_buffer(device, "garment indices", 0, wgpu::BufferUsages::INDEX),
            index_count: 0,
            vertex_scratch: Vec::new(),
            index_scratch: Vec::new(),
        }
    }

    /// Gathers the frame's garments (already validated) into the scratch buffers (none empties
    /// them), first growing a buffer that is too small (to the next power of two, so a run
    /// reallocates a handful of times, not every frame).
    pub fn prepare(&mut self, device: &wgpu::Device, garments: Option<&GarmentGeometry>) {
        self.vertex_scratch.clear();
        self.index_scratch.clear();
        if let Some(g) = garments {
            self.vertex_scratch
                .extend((0..g.positions.len()).map(|i| GarmentVertexGpu {
                    slot: u32::from(g.slots[i]),
                    position: g.positions[i],
                    normal: g.normals[i],
                    pattern: g.pattern[i],
                    occlusion: g.occlusion[i],
                }));
            self.index_scratch.extend(g.triangles.iter().flatten());
        }
        self.index_count = self.index_scratch.len() as u32;
        let vertex_bytes = size_of_val(self.vertex_scratch.as_slice()) as u64;
        if vertex_bytes > self.vertices.size() {
            let size = vertex_bytes.next_power_of_two();
            self.vertices =
                garment_buffer(device, "garment vertices", size, wgpu::BufferUsages::VERTEX);
        }
        let index_bytes = size_of_val(self.index_scratch.as_slice()) as u64;
        if index_bytes > self.indices.size() {
            let size = index_bytes.next_power_of_two();
            self.indices =
                garment_buffer(device, "garment indices", size, wgpu::BufferUsages::INDEX);
        }
    }

    /// Queues the upload of the prepared garments ahead of the next submission.
    pub fn write(&self, queue: &wgpu::Queue) {
        if self.index_count > 0 {
            queue.write_buffer(
                &self.vertices,
                0,
                bytemuck::cast_slice(&self.vertex_scratch),
            );
            queue.write_buffer(&self.indices, 0, bytemuck::cast_slice(&self.index_scratch));
        }
    }
}

fn garment_buffer(
    device: &wgpu::Device,
    label: &str,
    size: u64,
    usage: wgpu::BufferUsages,
) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        // Never empty: a zero-sized buffer cannot be bound.
        size: size.max(wgpu::COPY_BUFFER_ALIGNMENT * 16),
        usage: usage | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}

/// The mesh's triangle corners with duplicates merged, for indexed drawing: a corner is its
/// vertex, its triangle's part, its UV and its garment coordinates, so corners on UV seams and
/// part boundaries stay apart. Every corner of a triangle carries the triangle's part, so the
/// flat-interpolated part is right whichever corner is the provoking one. Merging shades each
/// distinct corner once instead of three times per triangle: llvmpipe runs vertex work on one
/// thread, where it was the bound on the frame.
struct DistinctCorners {
    /// Mesh vertex of each distinct corner.
    vertices: Vec<u32>,
    corners: Vec<Corner>,
    garments: Vec<ShadingCornerGpu>,
    indices: Vec<u32>,
}

impl DistinctCorners {
    fn of(mesh: &MeshTopology) -> Self {
        let mut merged = Self {
            vertices: Vec::new(),
            corners: Vec::new(),
            garments: Vec::new(),
            indices: Vec::with_capacity(mesh.triangles.len() * 3),
        };
        // Keyed by the corner's bytes: identical attributes, bit for bit, are one corner.
        let mut seen: std::collections::HashMap<(u32, [u32; 3], [u32; 9]), u32> =
            std::collections::HashMap::new();
        for (t, (triangle, uvs)) in mesh.triangles.iter().zip(&mesh.corner_uvs).enumerate() {
            for k in 0..3 {
                let corner = Corner {
                    part: u32::from(mesh.triangle_parts[t]),
                    uv: uvs[k],
                };
                let vertex = triangle[k];
                // Garment coordinates are never read for colour on undressable meshes (they
                // reject clothing), but the body pipeline always binds the buffer.
                let occlusion = mesh
                    .vertex_occlusion
                    .get(vertex as usize)
                    .copied()
                    .unwrap_or(1.0);
                let garment = mesh.corner_garments.get(t).map_or(
                    ShadingCornerGpu {
                        occlusion,
                        ..ShadingCornerGpu::zeroed()
                    },
                    |g| ShadingCornerGpu {
                        pattern: g[k].pattern,
                        region: [g[k].torso_height, g[k].arm, g[k].leg],
                        from_neck: g[k].from_neck,
                        occlusion,
                    },
                );
                let next = merged.vertices.len() as u32;
                let key = (vertex, bytemuck::cast(corner), bytemuck::cast(garment));
                let index = *seen.entry(key).or_insert_with(|| {
                    merged.vertices.push(vertex);
                    merged.corners.push(corner);
                    merged.garments.push(garment);
                    next
                });
                merged.indices.push(index);
            }
        }
        merged
    }
}

/// Area-weighted smooth normals in the camera frame. Summed in triangle order, so the result
/// does not depend on threads or hashing. An unused or degenerate vertex faces the camera.
/// Public because garments are shaded and bound with the same normals the body is shaded with.
pub fn vertex_normals(positions: &[[f32; 3]], triangles: &[[u32; 3]], normals: &mut [[f32; 3]]) {
    normals.fill([0.0; 3]);
    for tri in triangles {
        let [a, b, c] = tri.map(|i| positions[i as usize]);
        let e1 = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let e2 = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
        let n = [
            e1[1] * e2[2] - e1[2] * e2[1],
            e1[2] * e2[0] - e1[0] * e2[2],
            e1[0] * e2[1] - e1[1] * e2[0],
        ];
        for &i in tri {
            for k in 0..3 {
                normals[i as usize][k] += n[k];
            }
        }
    }
    for n in normals.iter_mut() {
        let length = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        *n = if length > 0.0 {
            n.map(|c| c / length)
        } else {
            [0.0, 0.0, -1.0]
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normals_of_a_tetrahedron_corner_are_the_normalised_area_weighted_sum() {
        // Two triangles sharing vertex 0: one in the z = 1 plane (normal +z, area 0.5), one in
        // the x = 0 plane (normal along +x, area 1).
        let positions = [
            [0.0, 0.0, 1.0],
            [1.0, 0.0, 1.0],
            [0.0, 1.0, 1.0],
            [0.0, 0.0, 3.0],
            [0.0, 1.0, 1.0],
        ];
        let triangles = [[0, 1, 2], [0, 4, 3]];
        // Stale contents must be overwritten, not accumulated into.
        let mut normals = vec![[9.0; 3]; 5];
        vertex_normals(&positions, &triangles, &mut normals);
        let s = 5.0f32.sqrt();
        let n0 = normals[0];
        assert!(
            (n0[0] - 2.0 / s).abs() < 1e-6 && (n0[2] - 1.0 / s).abs() < 1e-6 && n0[1].abs() < 1e-6,
            "{n0:?}"
        );
        assert_eq!(normals[1], [0.0, 0.0, 1.0]);
    }

    #[test]
    fn distinct_corners_merge_only_identical_corners() {
        // Two triangles of a quad share the edge 1-2. Triangle 0 is part 3; triangle 1 is part 3
        // too but has another UV at vertex 2 (a seam); a third triangle on vertex 1 is part 5.
        let mesh = MeshTopology {
            vertex_count: 5,
            triangles: vec![[0, 1, 2], [2, 1, 3], [1, 4, 3]],
            corner_uvs: vec![
                [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]],
                [[0.5, 1.0], [1.0, 0.0], [1.0, 1.0]],
                [[1.0, 0.0], [0.2, 0.2], [1.0, 1.0]],
            ],
            triangle_parts: vec![3, 3, 5],
            corner_garments: Vec::new(),
            vertex_occlusion: Vec::new(),
        };
        let merged = DistinctCorners::of(&mesh);
        // Shared: vertex 1 (part 3, same UV) between triangles 0 and 1. Not shared: vertex 2
        // (UV seam), vertex 1 and 3 in triangle 2 (another part).
        assert_eq!(merged.indices, [0, 1, 2, 3, 1, 4, 5, 6, 7]);
        assert_eq!(merged.vertices, [0, 1, 2, 2, 3, 1, 4, 3]);
        for (t, triangle) in mesh.triangles.iter().enumerate() {
            for k in 0..3 {
                let c = merged.indices[3 * t + k] as usize;
                assert_eq!(merged.vertices[c], triangle[k]);
                assert_eq!(merged.corners[c].part, u32::from(mesh.triangle_parts[t]));
                assert_eq!(merged.corners[c].uv, mesh.corner_uvs[t][k]);
            }
        }
    }
}
