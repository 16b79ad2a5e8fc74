//! Throughput at 512x512 on a mesh the size of the body (13,861 vertices, 27,224 triangles):
//! `cargo run -p pdhuman-render --release --example bench [frames] [fxaa|msaa4|none]`.

#[path = "../tests/scene/mod.rs"]
mod scene;

use std::time::Instant;

use pdhuman_render::{Antialiasing, EnvironmentLibrary, FrameInput, Renderer, SkinAlbedo};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let frames: u32 = std::env::args()
        .nth(1)
        .map(|a| a.parse())
        .transpose()?
        .unwrap_or(100);
    let antialiasing: Antialiasing = std::env::args()
        .nth(2)
        .map(|a| a.parse())
        .transpose()?
        .unwrap_or_default();
    let scene = scene::body_sized_scene();
    let library = EnvironmentLibrary::procedural();
    let started = Instant::now();
    let mut renderer = Renderer::new(
        512,
        512,
        &scene.topology,
        &SkinAlbedo::default(),
        &library,
        antialiasing,
    )?;
    println!("adapter: {:?}", renderer.adapter());
    println!("antialiasing: {antialiasing:?}");
    println!(
        "set-up (device, pipelines, {} environments): {:.2} s",
        library.len(),
        started.elapsed().as_secs_f64()
    );
    println!(
        "mesh: {} vertices, {} triangles",
        scene.topology.vertex_count,
        scene.topology.triangles.len()
    );
    // Each frame moves the mesh a little so nothing can be cached between frames.
    let posed: Vec<Vec<[f32; 3]>> = (0..4)
        .map(|k| {
            scene
                .vertices
                .iter()
                .map(|v| [v[0] + 0.01 * k as f32, v[1], v[2]])
                .collect()
        })
        .collect();
    let frame = |i: u32| FrameInput {
        vertices_cam: &posed[i as usize % posed.len()],
        normals_cam: None,
        fx: 443.0,
        fy: 443.0,
        cx: 256.0,
        cy: 256.0,
        camera_to_world: [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]],
        environment: i as usize % library.len(),
        environment_rotation_deg: 7.0 * i as f32,
        exposure: 1.0,
        skin_tone: [0.6, 0.45, 0.35],
        roughness: 0.45,
        clothing: None,
        garments: None,
        backplate: None,
        light_tint: [1.0; 3],
    };
    renderer.render(&frame(0))?; // warm-up: shader JIT on lavapipe

    let timed = |label: &str, run: &mut dyn FnMut() -> Result<(), pdhuman_render::RenderError>| {
        let t = Instant::now();
        run().map(|()| {
            println!(
                "{label}: {:.1} frames/s",
                frames as f64 / t.elapsed().as_secs_f64()
            )
        })
    };
    timed("render only (no readback)", &mut || {
        (0..frames).try_for_each(|i| renderer.draw(&frame(i)))
    })?;
    timed("render + readback, one at a time", &mut || {
        (0..frames).try_for_each(|i| renderer.render(&frame(i)).map(drop))
    })?;
    timed("render + readback, 2 frames in flight", &mut || {
        for i in 0..frames {
            renderer.submit(&frame(i), i as u64)?;
            if i >= 1 {
                renderer.collect()?;
            }
        }
        while renderer.collect()?.is_some() {}
        Ok(())
    })?;
    Ok(())
}
