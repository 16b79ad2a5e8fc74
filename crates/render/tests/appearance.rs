//! Clothing and backplates on a real Vulkan device (lavapipe on CPU-only machines): a garment
//! changes the RGB image where it covers the body and nothing else, never the labels; a
//! background photograph shows behind the body; FXAA smooths the silhouette towards a 16x
//! supersampled reference and leaves the labels and flat regions alone. Without a Vulkan adapter
//! these fail with the install hint, unless `PDHUMAN_SKIP_GPU_TESTS=1`.

mod quad;

use pdhuman_render::quality::{BAND_RADIUS_PX, REFERENCE_FACTOR, edge_error, supersampled};
use pdhuman_render::{
    Antialiasing, BakedClothing, Bottom, Clothing, EnvironmentLibrary, Fabric, FrameInput, Pattern,
    RenderError, RenderedImages, Top,
};
use quad::{
    GREEN, SIZE, backplate, frame, library_with_green_photograph, open_renderer,
    open_renderer_of_size, solid, top, two_band_quad,
};

/// Mean RGB over the pixels (i, j) of a box.
fn mean_rgb(
    images: &RenderedImages,
    cols: std::ops::Range<u32>,
    rows: std::ops::Range<u32>,
) -> [f64; 3] {
    let mut sum = [0.0; 3];
    let mut n = 0.0;
    for j in rows {
        for i in cols.clone() {
            let p = ((j * images.width + i) * 3) as usize;
            for k in 0..3 {
                sum[k] += f64::from(images.rgb[p + k]);
            }
            n += 1.0;
        }
    }
    sum.map(|s| s / n)
}

// The square spans pixels 28..68; the chest band rows 28..48, the thigh band rows 48..68.
const CHEST: (std::ops::Range<u32>, std::ops::Range<u32>) = (34..62, 32..44);
const THIGH: (std::ops::Range<u32>, std::ops::Range<u32>) = (34..62, 52..64);

#[test]
fn garments_colour_their_region_only_and_never_the_labels() {
    let (mesh, vertices) = two_band_quad();
    let Some(mut renderer) = open_renderer(
        &mesh,
        &EnvironmentLibrary::procedural(),
        Antialiasing::Msaa4,
    ) else {
        return;
    };
    let bare = renderer.render(&frame(&vertices, None)).unwrap();
    let red = BakedClothing::new(Clothing {
        top: Some(top([0.7, 0.05, 0.05])),
        ..Default::default()
    });
    let blue = BakedClothing::new(Clothing {
        top: Some(top([0.05, 0.1, 0.7])),
        ..Default::default()
    });
    let red_top = renderer.render(&frame(&vertices, Some(&red))).unwrap();
    let blue_top = renderer.render(&frame(&vertices, Some(&blue))).unwrap();

    let chest = |images: &RenderedImages| mean_rgb(images, CHEST.0.clone(), CHEST.1.clone());
    let thigh = |images: &RenderedImages| mean_rgb(images, THIGH.0.clone(), THIGH.1.clone());
    let (r, b) = (chest(&red_top), chest(&blue_top));
    assert!(r[0] > r[2] + 60.0, "a red top is red on the chest: {r:?}");
    assert!(b[2] > b[0] + 60.0, "a blue top is blue on the chest: {b:?}");
    // The thigh is below the hem: bare skin, the same in all three frames.
    assert_eq!(thigh(&red_top), thigh(&bare));
    assert_eq!(thigh(&blue_top), thigh(&bare));
    // Labels are the body surface whatever it wears.
    for dressed in [&red_top, &blue_top] {
        assert_eq!(dressed.part, bare.part);
        assert_eq!(dressed.uv, bare.uv);
        assert_eq!(dressed.depth, bare.depth);
    }
    assert!(bare.part.iter().filter(|&&p| p == 7).count() > 300);

    // Trousers (hem below the thigh band) cover the thigh, and the top still covers the chest.
    let dressed = BakedClothing::new(Clothing {
        bottom: Some(Bottom {
            waist: 0.2,
            hem: 1.9,
            fabric: solid([0.02, 0.5, 0.05]),
        }),
        ..*red.clothing()
    });
    let images = renderer.render(&frame(&vertices, Some(&dressed))).unwrap();
    let t = thigh(&images);
    assert!(
        t[1] > t[0] + 40.0 && t[1] > t[2] + 40.0,
        "green trousers on the thigh: {t:?}"
    );
    assert_eq!(chest(&images), r);
    // Shorts ending above the band leave it bare.
    let shorts = BakedClothing::new(Clothing {
        bottom: Some(Bottom {
            hem: 0.3,
            ..dressed.clothing().bottom.unwrap()
        }),
        ..*dressed.clothing()
    });
    let images = renderer.render(&frame(&vertices, Some(&shorts))).unwrap();
    assert_eq!(thigh(&images), thigh(&bare));
}

#[test]
fn stripes_alternate_on_the_body() {
    let (mesh, vertices) = two_band_quad();
    let Some(mut renderer) = open_renderer(
        &mesh,
        &EnvironmentLibrary::procedural(),
        Antialiasing::Msaa4,
    ) else {
        return;
    };
    // 0.2 m period on a 1 m square 2 m away (40 px): 8 px per period, half of it accent.
    let fabric = Fabric {
        base: [0.05, 0.05, 0.05],
        accent: [0.9, 0.9, 0.9],
        pattern: Pattern::Stripes {
            across: true,
            accent_fraction: 0.5,
        },
        period_m: 0.2,
        roughness: 0.9,
    };
    let clothing = BakedClothing::new(Clothing {
        top: Some(Top {
            fabric,
            ..top([0.0; 3])
        }),
        ..Default::default()
    });
    let images = renderer.render(&frame(&vertices, Some(&clothing))).unwrap();
    // Down one column of the chest band the brightness swings between the two colours.
    let column: Vec<f64> = (30..46)
        .map(|j| mean_rgb(&images, 48..49, j..j + 1)[1])
        .collect();
    let (lo, hi) = column
        .iter()
        .fold((f64::MAX, f64::MIN), |(lo, hi), &v| (lo.min(v), hi.max(v)));
    assert!(hi - lo > 100.0, "no stripes down the chest: {column:?}");
}

#[test]
fn a_background_photograph_shows_behind_the_body() {
    let dir = tempfile::tempdir().unwrap();
    let library = library_with_green_photograph(dir.path());
    let (mesh, vertices) = two_band_quad();
    let Some(mut renderer) = open_renderer(&mesh, &library, Antialiasing::Msaa4) else {
        return;
    };
    let plate = backplate(&library, SIZE);
    let without = renderer.render(&frame(&vertices, None)).unwrap();
    let input = FrameInput {
        garments: None,
        backplate: Some(&plate),
        ..frame(&vertices, None)
    };
    let images = renderer.render(&input).unwrap();
    // Every background pixel is the photograph, exactly; the body is unchanged and not green.
    for (p, &part) in images.part.iter().enumerate() {
        if part == 0 {
            assert_eq!(&images.rgb[3 * p..3 * p + 3], &GREEN, "pixel {p}");
        }
    }
    assert_eq!(
        mean_rgb(&images, CHEST.0.clone(), CHEST.1.clone()),
        mean_rgb(&without, CHEST.0.clone(), CHEST.1.clone())
    );
    assert_eq!(images.part, without.part);
    // A plate of the wrong size is an error naming the field.
    let small = backplate(&library, 8);
    let err = renderer
        .render(&FrameInput {
            garments: None,
            backplate: Some(&small),
            ..frame(&vertices, None)
        })
        .unwrap_err();
    assert!(
        err.to_string().contains("backplate") && err.to_string().contains("96x96"),
        "{err}"
    );
}

#[test]
fn clothing_on_an_undressable_mesh_is_an_error() {
    let (mut mesh, vertices) = two_band_quad();
    mesh.corner_garments.clear();
    let Some(mut renderer) = open_renderer(
        &mesh,
        &EnvironmentLibrary::procedural(),
        Antialiasing::Msaa4,
    ) else {
        return;
    };
    let clothing = BakedClothing::new(Clothing {
        top: Some(top([0.5; 3])),
        ..Default::default()
    });
    let err = renderer
        .render(&frame(&vertices, Some(&clothing)))
        .unwrap_err();
    assert!(
        matches!(
            err,
            RenderError::InvalidFrame {
                field: "clothing",
                ..
            }
        ),
        "{err}"
    );
    let mut bad = top([0.5; 3]);
    bad.fabric.period_m = -1.0;
    let (mesh, vertices) = two_band_quad();
    let Some(mut renderer) = open_renderer(
        &mesh,
        &EnvironmentLibrary::procedural(),
        Antialiasing::Msaa4,
    ) else {
        return;
    };
    let clothing = BakedClothing::new(Clothing {
        top: Some(bad),
        ..Default::default()
    });
    let err = renderer
        .render(&frame(&vertices, Some(&clothing)))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("top fabric period_m") && err.contains("-1"),
        "{err}"
    );
}

/// The square turned and leaned so its edges cross the pixel grid at an angle.
fn tilted(vertices: &[[f32; 3]]) -> Vec<[f32; 3]> {
    vertices
        .iter()
        .map(|&[x, y, z]| [0.9 * x - 0.3 * y, 0.3 * x + 0.9 * y, z + 0.2 * x])
        .collect()
}

#[test]
fn without_antialiasing_the_rgb_silhouette_is_the_label_silhouette() {
    let dir = tempfile::tempdir().unwrap();
    let library = library_with_green_photograph(dir.path());
    let (mesh, vertices) = two_band_quad();
    // Tilted so the square's edges cross pixels at an angle: MSAA blends them.
    let tilted = tilted(&vertices);
    let plate = backplate(&library, SIZE);
    let render = |antialiasing| {
        let mut renderer = open_renderer(&mesh, &library, antialiasing)?;
        let input = FrameInput {
            garments: None,
            backplate: Some(&plate),
            ..frame(&tilted, None)
        };
        Some(renderer.render(&input).unwrap())
    };
    let (Some(single), Some(msaa)) = (render(Antialiasing::None), render(Antialiasing::Msaa4))
    else {
        return;
    };
    // The labels do not depend on the RGB image's antialiasing.
    assert_eq!(single.part, msaa.part);
    assert_eq!(single.uv, msaa.uv);
    assert_eq!(single.depth, msaa.depth);
    let is_plate = |images: &RenderedImages, p: usize| images.rgb[3 * p..3 * p + 3] == GREEN;
    let body = single.part.iter().filter(|&&part| part != 0).count();
    assert!(body > 500, "the square covers {body} pixels");
    // One sample at the pixel centre: exactly the photograph where the labels see background,
    // never the photograph where they see the body.
    for (p, &part) in single.part.iter().enumerate() {
        assert_eq!(is_plate(&single, p), part == 0, "pixel {p}, part {part}");
    }
    // With 4x MSAA some background pixels along the edges blend in the body.
    let blended = (0..msaa.part.len())
        .filter(|&p| msaa.part[p] == 0 && !is_plate(&msaa, p))
        .count();
    assert!(blended > 20, "{blended} blended edge pixels");
}

/// Without MSAA the body is shaded deferred (a surface pass, then one shading draw over the
/// frame); with MSAA it is shaded as it is drawn. Inside a part, where all four samples of a
/// pixel see the same surface, MSAA's image is the forward shading at the pixel centre, so the
/// two must agree there up to the surface targets' half-float rounding and the mip level of a
/// pattern's tile. (Where two parts meet, here also the top's hem, MSAA blends the two.)
#[test]
fn deferred_shading_matches_forward_shading_inside_the_silhouette() {
    // A solid top, and a checked one: deferred shading samples the pattern tile in the shading
    // pass at the mip level and coordinates the surface pass stored (half floats), forward
    // shading as it draws the triangle, at the level from the same rule (`pattern_level`).
    let checks = Fabric {
        base: [0.8, 0.75, 0.7],
        accent: [0.05, 0.08, 0.2],
        pattern: Pattern::Checks,
        ..solid([0.0; 3])
    };
    for fabric in [solid([0.7, 0.05, 0.05]), checks] {
        let clothing = BakedClothing::new(Clothing {
            top: Some(Top {
                fabric,
                ..top([0.0; 3])
            }),
            ..Default::default()
        });
        let Some(worst) = deferred_against_forward(&clothing) else {
            return;
        };
        assert!(
            worst <= 2,
            "{:?}: deferred and forward shading differ by {worst} levels inside",
            fabric.pattern
        );
    }
}

/// The largest difference between deferred (no antialiasing) and forward (MSAA) shading over the
/// pixels whose 3x3 neighbourhood is one part, once their labels are shown to be the same;
/// `None` without a device.
fn deferred_against_forward(clothing: &BakedClothing) -> Option<u8> {
    let (mesh, vertices) = two_band_quad();
    let tilted = tilted(&vertices);
    let library = EnvironmentLibrary::procedural();
    let render = |antialiasing| {
        let mut renderer = open_renderer(&mesh, &library, antialiasing)?;
        Some(renderer.render(&frame(&tilted, Some(clothing))).unwrap())
    };
    let (deferred, forward) = (render(Antialiasing::None)?, render(Antialiasing::Msaa4)?);
    let (w, h) = (deferred.width as usize, deferred.height as usize);
    let part = |i: usize, j: usize| deferred.part[j * w + i];
    let (mut compared, mut worst) = (0, 0);
    for j in 1..h - 1 {
        for i in 1..w - 1 {
            let inside = part(i, j) != 0
                && (j - 1..=j + 1).all(|y| (i - 1..=i + 1).all(|x| part(x, y) == part(i, j)));
            if !inside {
                continue;
            }
            let p = 3 * (j * w + i);
            for k in 0..3 {
                let d = deferred.rgb[p + k].abs_diff(forward.rgb[p + k]);
                worst = worst.max(d);
            }
            compared += 1;
        }
    }
    assert!(compared > 500, "{compared} interior pixels");
    // And the labels are the same surface either way.
    assert_eq!(deferred.part, forward.part);
    assert_eq!(bits(&deferred.depth), bits(&forward.depth));
    Some(worst)
}

// ---- FXAA against no antialiasing and the 16x supersampled reference ------------------------

/// The tilted square in front of the overcast sky, `size` x `size`
/// pixels with `antialiasing`: at `SIZE` the frame under test, larger its supersampled view.
fn render_tilted_square(antialiasing: Antialiasing, size: u32) -> Option<RenderedImages> {
    let library = EnvironmentLibrary::procedural();
    let (mesh, vertices) = two_band_quad();
    // Edges at an angle to the pixel grid, so an unfiltered silhouette is a staircase.
    let tilted = tilted(&vertices);
    let mut renderer = open_renderer_of_size(&mesh, &library, antialiasing, size)?;
    let input = frame(&tilted, None);
    let input = if size == SIZE {
        input
    } else {
        supersampled(&input).unwrap()
    };
    Some(renderer.render(&input).unwrap())
}

/// The frame at `SIZE` without antialiasing and with FXAA, and the 16x reference.
fn frames() -> Option<[RenderedImages; 3]> {
    Some([
        render_tilted_square(Antialiasing::None, SIZE)?,
        render_tilted_square(Antialiasing::Fxaa, SIZE)?,
        render_tilted_square(Antialiasing::None, REFERENCE_FACTOR * SIZE)?,
    ])
}

#[test]
fn fxaa_leaves_the_labels_byte_identical() {
    let Some([none, fxaa, _]) = frames() else {
        return;
    };
    assert_eq!(fxaa.part, none.part);
    assert_eq!(bits(&fxaa.uv.concat()), bits(&none.uv.concat()));
    assert_eq!(bits(&fxaa.depth), bits(&none.depth));
    assert!(fxaa.part.iter().filter(|&&p| p != 0).count() > 500);
}

/// A caller that takes the filter over gets the frame unfiltered, and applying the filter gives
/// exactly the frame the renderer would have returned (the generator runs it on its encode
/// workers).
#[test]
fn a_handed_over_filter_gives_the_renderers_own_image() {
    let library = EnvironmentLibrary::procedural();
    let (mesh, vertices) = two_band_quad();
    let tilted = tilted(&vertices);
    let Some(mut renderer) = open_renderer(&mesh, &library, Antialiasing::Fxaa) else {
        return;
    };
    let filtered = renderer.render(&frame(&tilted, None)).unwrap();
    let filter = renderer.hand_over_filtering();
    let mut images = renderer.render(&frame(&tilted, None)).unwrap();
    assert_ne!(images.rgb, filtered.rgb, "the image comes back unfiltered");
    filter.apply(&mut images);
    assert_eq!(images.rgb, filtered.rgb);
    assert_eq!(images.part, filtered.part);
    assert_eq!(bits(&images.depth), bits(&filtered.depth));
    // Taken over once: the renderer has nothing left to hand over.
    assert_eq!(
        renderer.hand_over_filtering(),
        pdhuman_render::ImageFilter::NONE
    );
}

/// The bit patterns of floats, so equal means byte-identical (NaN and -0.0 included).
fn bits(values: &[f32]) -> Vec<u32> {
    values.iter().map(|v| v.to_bits()).collect()
}

#[test]
fn fxaa_copies_pixels_far_from_the_silhouette() {
    let Some([none, fxaa, _]) = frames() else {
        return;
    };
    let width = SIZE as usize;
    // More than 3 pixels from both sides of the silhouette: the filter's 3x3 neighbourhood and
    // its first search fetch see one smooth surface, under the edge threshold. The copy goes
    // through the sRGB decode of the texel fetch and the encode of the store; Vulkan lets an
    // implementation round that trip to the neighbouring byte, hence 1 LSB.
    let far = |p: usize| {
        let (x, y) = ((p % width) as i64, (p / width) as i64);
        let inside = none.part[p] != 0;
        (-3..=3).all(|dy| {
            (-3..=3).all(|dx| {
                let (nx, ny) = (x + dx, y + dy);
                let q = (ny.clamp(0, width as i64 - 1) * width as i64
                    + nx.clamp(0, width as i64 - 1)) as usize;
                (none.part[q] != 0) == inside
            })
        })
    };
    let mut checked = 0;
    for p in (0..none.part.len()).filter(|&p| far(p)) {
        for c in 3 * p..3 * p + 3 {
            assert!(
                none.rgb[c].abs_diff(fxaa.rgb[c]) <= 1,
                "pixel {p}: none {:?}, fxaa {:?}",
                &none.rgb[3 * p..3 * p + 3],
                &fxaa.rgb[3 * p..3 * p + 3]
            );
        }
        checked += 1;
    }
    assert!(
        checked > SIZE as usize * SIZE as usize / 2,
        "{checked} flat pixels"
    );
}

#[test]
fn fxaa_brings_the_silhouette_closer_to_the_supersampled_reference() {
    let Some([none, fxaa, reference]) = frames() else {
        return;
    };
    let none_error = edge_error(&none, &reference).unwrap();
    let fxaa_error = edge_error(&fxaa, &reference).unwrap();
    // The band is the square's outline, about 4 edges x 60 px x (2 BAND_RADIUS_PX) pixels.
    let band_pixels = fxaa_error.band.values / 3;
    assert!(
        band_pixels > 100 * BAND_RADIUS_PX as u64,
        "{band_pixels} band pixels"
    );
    let (none_db, fxaa_db) = (none_error.band.psnr_db(), fxaa_error.band.psnr_db());
    eprintln!(
        "band PSNR: none {none_db:.2} dB, fxaa {fxaa_db:.2} dB; image: none {:.2}, fxaa {:.2}",
        none_error.image.psnr_db(),
        fxaa_error.image.psnr_db()
    );
    assert!(
        fxaa_db > none_db + MIN_BAND_GAIN_DB,
        "band PSNR: none {none_db:.2} dB, fxaa {fxaa_db:.2} dB"
    );
    assert!(fxaa_error.image.psnr_db() > none_error.image.psnr_db());
}

/// The least improvement of the band PSNR that counts as antialiasing.
const MIN_BAND_GAIN_DB: f64 = 2.0;
