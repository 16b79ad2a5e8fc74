//! Renderer tests on a real Vulkan device (lavapipe on CPU-only machines). Without a Vulkan
//! adapter they fail with the install hint, unless `PDHUMAN_SKIP_GPU_TESTS=1`.
//!
//! Labels are checked against the independent f64 ray caster of `pdhuman-check`.

mod scene;

use std::sync::{Mutex, MutexGuard, OnceLock};

use pdhuman_check::raycast::{Intrinsics, RayCaster};
use pdhuman_render::{
    Antialiasing, EnvironmentLibrary, FrameInput, RenderError, RenderedImages, Renderer, SkinAlbedo,
};
use rand::{Rng, SeedableRng};
use scene::Scene;

/// Not a multiple of 64 pixels, so readback rows need padding.
const WIDTH: u32 = 250;
const HEIGHT: u32 = 190;

/// Camera looking along world -Z, level: camera x = world +X, camera y (down) = world -Y.
const LEVEL_CAMERA: [[f32; 3]; 3] = [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]];

struct Fixture {
    renderer: Renderer,
    scene: Scene,
}

/// One renderer for the whole test binary (device creation and environment upload are the slow
/// part); tests take turns through the mutex.
fn fixture() -> Option<MutexGuard<'static, Fixture>> {
    static FIXTURE: OnceLock<Option<Mutex<Fixture>>> = OnceLock::new();
    let fixture = FIXTURE.get_or_init(|| {
        if std::env::var_os("XDG_RUNTIME_DIR").is_none() {
            // SAFETY: runs once, inside OnceLock initialisation, before any test thread of this
            // binary touches the environment or creates a wgpu instance.
            unsafe { std::env::set_var("XDG_RUNTIME_DIR", "/tmp") };
        }
        let scene = scene::test_scene();
        let libary = EnvironmentLibrary::procedural();
        match Renderer::new(
            WIDTH,
            HEIGHT,
            &scene.topology,
            &SkinAlbedo::default(),
            &libary,
            Antialiasing::Msaa4,
        ) {
            Ok(renderer) => Some(Mutex::new(Fixture { renderer, scene })),
            Err(e @ RenderError::NoVulkanAdapter { .. })
                if std::env::var("PDHUMAN_SKIP_GPU_TESTS").as_deref() == Ok("1") =>
            {
                eprintln!("skipping GPU test: {e}");
                None
            }
            Err(e) => panic!("{e}"),
        }
    });
    fixture
        .as_ref()
        .map(|m| m.lock().unwrap_or_else(|p| p.into_inner()))
}

fn frame(vertices: &[[f32; 3]], environment: usize, rotation: f32) -> FrameInput<'_> {
    FrameInput {
        vertices_cam: vertices,
        normals_cam: None,
        fx: 180.0,
        fy: 170.0,
        cx: 120.0,
        cy: 98.0,
        camera_to_world: LEVEL_CAMERA,
        environment,
        environment_rotation_deg: rotation,
        exposure: 1.0,
        skin_tone: [0.6, 0.45, 0.35],
        roughness: 0.45,
        clothing: None,
        garments: None,
        backplate: None,
        light_tint: [1.0; 3],
    }
}

fn pixel(images: &RenderedImages, i: u32, j: u32) -> usize {
    (j * images.width + i) as usize
}

#[test]
fn labels_match_the_cpu_ray_cast() {
    let Some(mut f) = fixture() else { return };
    let Fixture { renderer, scene } = &mut *f;
    let input = frame(&scene.vertices, 0, 0.0);
    let images = renderer.render(&input).unwrap();
    let caster = RayCaster::new(&scene.vertices, &scene.topology.triangles).unwrap();
    let k = Intrinsics {
        fx: input.fx as f64,
        fy: input.fy as f64,
        cx: input.cx as f64,
        cy: input.cy as f64,
    };
    let object_at = |i: i64, j: i64| -> Option<usize> {
        if i < 0 || j < 0 || i >= WIDTH as i64 || j >= HEIGHT as i64 {
            return None;
        }
        caster
            .cast_pixel(&k, i as u32, j as u32)
            .map(|h| scene.object_of(h.triangle))
    };
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let (mut checked, mut hits, mut close_hits) = (0, 0, 0);
    for _ in 0..900 {
        let (i, j) = (rng.random_range(0..WIDTH), rng.random_range(0..HEIGHT));
        let centre = object_at(i as i64, j as i64);
        // Within one pixel of a silhouette, rasterisation and ray casting may legitimately see
        // different surfaces; everywhere else they must agree.
        let near_silhouette =
            (-1..=1).any(|dj| (-1..=1).any(|di| object_at(i as i64 + di, j as i64 + dj) != centre));
        if near_silhouette {
            continue;
        }
        checked += 1;
        let p = pixel(&images, i, j);
        let hit = caster.cast_pixel(&k, i, j);
        match hit {
            None => {
                assert_eq!(
                    images.part[p], 0,
                    "pixel ({i}, {j}): ray misses, renderer has part {}",
                    images.part[p]
                );
                assert_eq!(images.depth[p], 0.0, "pixel ({i}, {j}) background depth");
                assert_eq!(images.uv[p], [0.0, 0.0], "pixel ({i}, {j}) background uv");
            }
            Some(hit) => {
                hits += 1;
                close_hits += (hit.z < 0.5) as usize;
                let part = scene.topology.triangle_parts[hit.triangle];
                assert_eq!(
                    images.part[p], part,
                    "pixel ({i}, {j}): ray hits triangle {}",
                    hit.triangle
                );
                let z = images.depth[p] as f64;
                assert!(
                    (z - hit.z).abs() <= 1e-4 * hit.z,
                    "pixel ({i}, {j}): depth {z}, ray cast {}",
                    hit.z
                );
                let uvs = scene.topology.corner_uvs[hit.triangle];
                for c in 0..2 {
                    let expected: f64 = (0..3).map(|v| hit.barycentric[v] * uvs[v][c] as f64).sum();
                    let got = images.uv[p][c] as f64;
                    assert!(
                        (got - expected).abs() <= 1e-3,
                        "pixel ({i}, {j}) uv[{c}]: {got} vs {expected}"
                    );
                }
            }
        }
    }
    assert!(
        checked >= 500,
        "only {checked} pixels away from silhouettes"
    );
    assert!(
        hits >= 150 && checked - hits >= 100,
        "{hits} hits of {checked}: the scene should mix body and background"
    );
    assert!(close_hits >= 20, "only {close_hits} hits closer than 0.5 m");
}

#[test]
fn outputs_have_exact_sizes_and_are_deterministic() {
    let Some(mut f) = fixture() else { return };
    let Fixture { renderer, scene } = &mut *f;
    assert_eq!(renderer.size(), (WIDTH, HEIGHT));
    let input = frame(&scene.vertices, 1, 30.0);
    let a = renderer.render(&input).unwrap();
    let b = renderer.render(&input).unwrap();
    let n = (WIDTH * HEIGHT) as usize;
    assert_eq!((a.width, a.height), (WIDTH, HEIGHT));
    assert_eq!(
        (a.rgb.len(), a.part.len(), a.uv.len(), a.depth.len()),
        (3 * n, n, n, n)
    );
    assert!(a == b, "the same frame rendered twice differs");
}

#[test]
fn pipelined_frames_equal_one_off_frames_in_order() {
    let Some(mut f) = fixture() else { return };
    let Fixture { renderer, scene } = &mut *f;
    let moved: Vec<[f32; 3]> = scene
        .vertices
        .iter()
        .map(|v| [v[0] + 0.05, v[1], v[2] + 0.1])
        .collect();
    let inputs = [
        frame(&scene.vertices, 0, 0.0),
        frame(&moved, 1, 45.0),
        frame(&scene.vertices, 2, 200.0),
        frame(&moved, 0, 90.0),
    ];
    let one_off: Vec<RenderedImages> = inputs.iter().map(|i| renderer.render(i).unwrap()).collect();
    assert!(one_off[0] != one_off[1]);
    for (tag, input) in inputs.iter().enumerate().take(3) {
        renderer.submit(input, 100 + tag as u64).unwrap();
    }
    // Submitting the third frame finished the first (two are in flight); nothing else is back.
    let (first_tag, first) = renderer.take_finished().expect("the first frame is back");
    assert_eq!(first_tag, 100);
    assert!(
        first == one_off[0],
        "pipelined frame 0 differs from its one-off render"
    );
    assert!(renderer.take_finished().is_none());
    // A one-off render while frames are queued neither loses nor reorders them.
    assert!(renderer.render(&inputs[3]).unwrap() == one_off[3]);
    for (tag, expected) in one_off.iter().enumerate().take(3).skip(1) {
        let (got_tag, images) = renderer.collect().unwrap().expect("a queued frame");
        assert_eq!(got_tag, 100 + tag as u64);
        assert!(
            images == *expected,
            "pipelined frame {tag} differs from its one-off render"
        );
    }
    assert!(renderer.collect().unwrap().is_none());
}

fn mean_and_variance(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let v: Vec<f64> = values.collect();
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    (
        mean,
        v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / v.len() as f64,
    )
}

#[test]
fn body_is_shaded_by_the_environment_and_the_background_is_the_environment() {
    let Some(mut f) = fixture() else { return };
    let Fixture { renderer, scene } = &mut *f;
    let sky = renderer.render(&frame(&scene.vertices, 0, 0.0)).unwrap();
    let room = renderer.render(&frame(&scene.vertices, 2, 0.0)).unwrap();
    let turned = renderer.render(&frame(&scene.vertices, 0, 90.0)).unwrap();
    let n = (WIDTH * HEIGHT) as usize;
    // Pixels whose 4x MSAA footprint is entirely body or entirely background.
    let sky_part = &sky.part;
    let interior = |want_body: bool| {
        (0..n).filter(move |&p| {
            let (i, j) = ((p % WIDTH as usize) as i64, (p / WIDTH as usize) as i64);
            (-1..=1).all(|d: i64| {
                [(i + d, j), (i, j + d)].iter().all(|&(x, y)| {
                    x >= 0
                        && y >= 0
                        && x < WIDTH as i64
                        && y < HEIGHT as i64
                        && (sky_part[(y * WIDTH as i64 + x) as usize] > 0) == want_body
                })
            })
        })
    };
    let luminance = |img: &RenderedImages, p: usize| {
        (0..3).map(|c| img.rgb[3 * p + c] as f64).sum::<f64>() / 3.0
    };
    let body: Vec<usize> = interior(true).collect();
    let background: Vec<usize> = interior(false).collect();
    assert!(body.len() > 2000 && background.len() > 2000);

    let (sky_mean, sky_var) = mean_and_variance(body.iter().map(|&p| luminance(&sky, p)));
    assert!(sky_var > 100.0, "body shading is flat: variance {sky_var}");
    assert!(
        sky_mean > 20.0 && sky_mean < 240.0,
        "body mean luminance {sky_mean}"
    );
    let (room_mean, _) = mean_and_variance(body.iter().map(|&p| luminance(&room, p)));
    assert!(
        (sky_mean - room_mean).abs() > 5.0,
        "body barely depends on the environment: {sky_mean} vs {room_mean}"
    );
    let body_not_grey = body
        .iter()
        .filter(|&&p| sky.rgb[3 * p] as u16 > sky.rgb[3 * p + 2] as u16 + 5)
        .count();
    assert!(
        body_not_grey > body.len() / 2,
        "the skin tone does not show"
    );

    let differing = |a: &RenderedImages, b: &RenderedImages| {
        background
            .iter()
            .filter(|&&p| (0..3).any(|c| a.rgb[3 * p + c].abs_diff(b.rgb[3 * p + c]) > 8))
            .count()
    };
    assert!(
        differing(&sky, &room) > background.len() / 2,
        "background does not follow the environment index"
    );
    assert!(
        differing(&sky, &turned) > background.len() / 10,
        "background does not follow the rotation"
    );
    // Labels do not depend on lighting.
    assert!(sky.part == room.part && sky.depth == room.depth && sky.uv == room.uv);

    // Level camera under the clear sky: the top row sees blue sky, the bottom row paving.
    let row_mean = |j: u32, c: usize| {
        (0..WIDTH)
            .map(|i| sky.rgb[3 * pixel(&sky, i, j) + c] as f64)
            .sum::<f64>()
            / WIDTH as f64
    };
    assert!(
        row_mean(0, 2) > row_mean(0, 0) + 20.0,
        "top row is not sky blue"
    );
    assert!(
        row_mean(HEIGHT - 1, 0) >= row_mean(HEIGHT - 1, 2),
        "bottom row is not the ground"
    );
}

#[test]
fn bad_frames_are_errors_not_panics() {
    let Some(mut f) = fixture() else { return };
    let Fixture { renderer, scene } = &mut *f;
    let short = &scene.vertices[..10];
    let err = renderer.render(&frame(short, 0, 0.0)).unwrap_err();
    assert!(err.to_string().contains("vertices_cam"), "{err}");
    let count = EnvironmentLibrary::procedural().len();
    let err = renderer
        .render(&frame(&scene.vertices, count, 0.0))
        .unwrap_err();
    assert!(
        err.to_string().contains("environment") && err.to_string().contains(&format!("< {count}")),
        "{err}"
    );
    let mut bad = frame(&scene.vertices, 0, 0.0);
    bad.camera_to_world[0][0] = 2.0;
    assert!(matches!(
        renderer.render(&bad),
        Err(RenderError::InvalidFrame {
            field: "camera_to_world",
            ..
        })
    ));
    // The renderer still works afterwards.
    assert!(renderer.render(&frame(&scene.vertices, 0, 0.0)).is_ok());
}
