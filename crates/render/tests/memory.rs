//! Resident memory stays flat over many frames of every kind (environment background, backplate,
//! dressed body), in both pass layouts (MSAA's forward shading, and the deferred shading of
//! `fxaa` and `none`). Guards against shaders that lavapipe recompiles, and never frees, on every draw:
//! a branch on uniforms alone (see the note in crates/render/shaders/render.wgsl) cost about 1 MiB per frame.
//! Alone in its own test binary so no other test allocates while it measures.

mod quad;

use pdhuman_render::{Antialiasing, BakedClothing, Bottom, Clothing, FrameInput};
use quad::{
    SIZE, backplate, frame, library_with_green_photograph, open_renderer, solid, top, two_band_quad,
};

/// Resident set size of this process in MiB, from /proc.
fn resident_mib() -> f64 {
    let status = std::fs::read_to_string("/proc/self/status").expect("/proc/self/status");
    let kib: f64 = status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .expect("a VmRSS line in kB");
    kib / 1024.0
}

#[test]
fn memory_stays_flat_over_hundreds_of_frames() {
    for antialiasing in [Antialiasing::Msaa4, Antialiasing::Fxaa] {
        memory_stays_flat_with(antialiasing);
    }
}

fn memory_stays_flat_with(antialiasing: Antialiasing) {
    let dir = tempfile::tempdir().unwrap();
    let library = library_with_green_photograph(dir.path());
    let (mesh, vertices) = two_band_quad();
    let Some(mut renderer) = open_renderer(&mesh, &library, antialiasing) else {
        return;
    };
    let plate = backplate(&library, SIZE);
    let clothing = BakedClothing::new(Clothing {
        top: Some(top([0.7, 0.2, 0.2])),
        bottom: Some(Bottom {
            waist: 0.0,
            hem: 0.9,
            fabric: solid([0.1, 0.1, 0.5]),
        }),
        ..Default::default()
    });
    // Frame i varies everything a dataset varies per sample: environment, rotation, exposure,
    // clothing and the background kind.
    let mut render = |i: usize| {
        let input = FrameInput {
            environment: i % library.len(),
            environment_rotation_deg: 13.0 * i as f32,
            exposure: 0.8 + 0.01 * (i % 40) as f32,
            garments: None,
            backplate: (i % 3 == 1).then_some(&plate),
            ..frame(&vertices, (i % 3 == 2).then_some(&clothing))
        };
        renderer.render(&input).unwrap();
    };
    const WARM_UP: usize = 60;
    const MEASURED: usize = 300;
    (0..WARM_UP).for_each(&mut render);
    let before = resident_mib();
    (WARM_UP..WARM_UP + MEASURED).for_each(&mut render);
    let grown = resident_mib() - before;
    // The leak this guards against grew ~300 MiB over these frames; allocator noise is a few MiB.
    assert!(
        grown < 40.0,
        "{antialiasing:?}: resident memory grew {grown:.1} MiB over {MEASURED} frames (from \
         {before:.1} MiB)"
    );
}
