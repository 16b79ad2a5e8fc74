//! Closed triangle meshes with known insides, for inside tests and ray casts.

/// An axis-aligned box centred at `centre` with sides `size`, its 12 triangles wound outward
/// (counter-clockwise seen from outside). Vertex `i` is the corner with x, y, z at the high side
/// where bits 0, 1, 2 of `i` are set.
pub fn box_mesh(centre: [f32; 3], size: [f32; 3]) -> (Vec<[f32; 3]>, Vec<[u32; 3]>) {
    let vertices = (0..8u32)
        .map(|i| std::array::from_fn(|k| centre[k] + (((i >> k) & 1) as f32 - 0.5) * size[k]))
        .collect();
    let quads = [
        [0, 2, 3, 1],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 4, 6, 2],
        [1, 3, 7, 5],
    ];
    let triangles = quads
        .iter()
        .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
        .collect();
    (vertices, triangles)
}
