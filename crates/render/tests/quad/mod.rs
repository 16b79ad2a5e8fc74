//! The dressable test mesh shared by the appearance and memory tests: a square split into a
//! chest band and a thigh band, with the helpers that open a renderer for it and frame it, and a
//! flat photograph to put behind it.

use std::path::Path;

use pdhuman_render::{
    Antialiasing, BackgroundLibrary, Backplate, BackplateView, BakedClothing, EnvironmentLibrary,
    Fabric, FrameInput, GarmentCorner, MeshTopology, Pattern, RenderError, Renderer, SkinAlbedo,
    Top,
};

pub const SIZE: u32 = 96;

/// The colour of the flat photograph of [`library_with_green_photograph`].
pub const GREEN: [u8; 3] = [30, 200, 60];

/// The procedural environments plus one flat [`GREEN`] photograph, written into `dir`.
pub fn library_with_green_photograph(dir: &Path) -> EnvironmentLibrary {
    let path = dir.join("green.png");
    image::RgbImage::from_pixel(64, 32, image::Rgb(GREEN))
        .save(&path)
        .unwrap();
    let backgrounds = BackgroundLibrary::from_files(std::slice::from_ref(&path)).unwrap();
    EnvironmentLibrary::procedural().with_backgrounds(backgrounds)
}

/// The library's first photograph cut to `size` x `size`, centred and unzoomed.
pub fn backplate(library: &EnvironmentLibrary, size: u32) -> Backplate {
    let view = BackplateView {
        zoom: 1.0,
        centre: [0.5, 0.5],
        mirrored: false,
    };
    let photo = library.backgrounds().get(0).expect("a photograph");
    photo.backplate(size, size, &view).unwrap()
}

/// A 1 m square facing the camera 2 m away, split at mid-height into a "chest" half (torso
/// height 0.6) and a "thigh" half (leg coordinate 0.5, torso height -0.2), as two quads.
pub fn two_band_quad() -> (MeshTopology, Vec<[f32; 3]>) {
    // Camera frame: x right, y down, z forward. Rows: top y = -0.5, middle 0, bottom 0.5.
    let vertices = vec![
        [-0.5, -0.5, 2.0],
        [0.5, -0.5, 2.0],
        [-0.5, 0.0, 2.0],
        [0.5, 0.0, 2.0],
        [-0.5, 0.5, 2.0],
        [0.5, 0.5, 2.0],
    ];
    let triangles = vec![[0, 1, 2], [1, 3, 2], [2, 3, 4], [3, 5, 4]];
    let chest = |x: f32, y: f32| GarmentCorner {
        pattern: [x, -y],
        torso_height: 0.6,
        arm: -1.0,
        leg: -1.0,
        from_neck: [x, -0.3, 0.12],
    };
    let thigh = |x: f32, y: f32| GarmentCorner {
        pattern: [x, -y],
        torso_height: -0.2,
        arm: -1.0,
        leg: 0.5,
        from_neck: [x, -0.8, 0.1],
    };
    let corner_garments = triangles
        .iter()
        .enumerate()
        .map(|(t, tri): (usize, &[u32; 3])| {
            tri.map(|v| {
                let [x, y, _] = vertices[v as usize];
                if t < 2 { chest(x, y) } else { thigh(x, y) }
            })
        })
        .collect();
    let mesh = MeshTopology {
        vertex_count: vertices.len(),
        corner_uvs: triangles
            .iter()
            .map(|_| [[0.1, 0.2], [0.3, 0.4], [0.5, 0.6]])
            .collect(),
        triangle_parts: vec![7, 7, 2, 2],
        triangles,
        corner_garments,
        vertex_occlusion: Vec::new(),
    };
    (mesh, vertices)
}

pub fn open_renderer(
    mesh: &MeshTopology,
    library: &EnvironmentLibrary,
    antialiasing: Antialiasing,
) -> Option<Renderer> {
    open_renderer_of_size(mesh, library, antialiasing, SIZE)
}

/// [`open_renderer`] for `size` x `size` images (a supersampled reference's, say).
pub fn open_renderer_of_size(
    mesh: &MeshTopology,
    library: &EnvironmentLibrary,
    antialiasing: Antialiasing,
    size: u32,
) -> Option<Renderer> {
    if std::env::var_os("XDG_RUNTIME_DIR").is_none() {
        // SAFETY: set before any wgpu instance exists in this test, and every test sets the
        // same value.
        unsafe { std::env::set_var("XDG_RUNTIME_DIR", "/tmp") };
    }
    match Renderer::new(
        size,
        size,
        mesh,
        &SkinAlbedo::default(),
        library,
        antialiasing,
    ) {
        Ok(r) => Some(r),
        Err(e @ RenderError::NoVulkanAdapter { .. })
            if std::env::var("PDHUMAN_SKIP_GPU_TESTS").as_deref() == Ok("1") =>
        {
            eprintln!("skipping GPU test: {e}");
            None
        }
        Err(e) => panic!("{e}"),
    }
}

pub fn frame<'a>(vertices: &'a [[f32; 3]], clothing: Option<&'a BakedClothing>) -> FrameInput<'a> {
    FrameInput {
        vertices_cam: vertices,
        normals_cam: None,
        fx: 80.0,
        fy: 80.0,
        cx: 48.0,
        cy: 48.0,
        camera_to_world: [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]],
        // The overcast sky: soft light, no sun highlight on the square.
        environment: 1,
        environment_rotation_deg: 0.0,
        exposure: 1.0,
        skin_tone: [0.6, 0.45, 0.35],
        roughness: 0.5,
        clothing,
        garments: None,
        backplate: None,
        light_tint: [1.0; 3],
    }
}

pub fn solid(colour: [f32; 3]) -> Fabric {
    Fabric {
        base: colour,
        accent: colour,
        pattern: Pattern::Solid,
        period_m: 0.1,
        roughness: 0.9,
    }
}

pub fn top(colour: [f32; 3]) -> Top {
    Top {
        hem: 0.1,
        sleeve_end: 0.5,
        neck_radius_m: 0.09,
        neck_drop_m: 0.0,
        fabric: solid(colour),
    }
}
