// PDHuman's post-process antialiasing of the RGB image: a fullscreen pass of the FXAA 3.11 class
// (Lottes, "FXAA", NVIDIA white paper 2009, and the FXAA 3.11 quality algorithm, 2011), written
// for this renderer. Compiled into pdhuman-render with include_str! (src/renderer/fxaa.rs). The
// labels never pass through it.
//
// The source is a copy of the geometry pass's sRGB image, read through an sRGB view, and the
// pass writes the image itself, inside the body's bounding box only (a scissor, see
// renderer/fxaa.rs): a pixel left alone is discarded, so it keeps its drawn bytes exactly. Texels
// come back in
// linear light, so the final bilinear fetch blends a pixel with its neighbour the way partial
// coverage does (and the 16x reference averages). Edges are found on perceptual luma instead,
// sqrt of linear luma (gamma 2, within a few 1/255 of the sRGB curve), so dark and bright
// silhouettes get the same thresholds.
//
// Only pixels at a geometry edge are filtered: where a pixel's part label differs from a 4-neighbour's
// (the silhouette, a limb in front of the body, a seam between parts). Everything else is
// already filtered where it is drawn (environment and patterns by mip maps, the photograph is an
// image), and FXAA would only blur its detail.
//
// No condition here depends on uniforms (there are none): every branch is on texel values, which
// lavapipe cannot inline (see the note above backplate_fs in render.wgsl).

// Bindings: crates/render/src/renderer/fxaa.rs declares them in one table (a unit test in
// bindings.rs checks these lines against it).
@group(0) @binding(0) var source: texture_2d<f32>;
@group(0) @binding(1) var source_sampler: sampler;
// The frame's part labels, only read: they say where geometry edges are.
@group(0) @binding(2) var part: texture_2d<u32>;

// A pixel is left alone when the contrast of its cross of neighbours is under the larger of
// these: an absolute floor (dark noise) and a fraction of the brightest luma.
const EDGE_THRESHOLD_MIN: f32 = 0.0312;
const EDGE_THRESHOLD: f32 = 0.125;
// Weight of the sub-pixel blend for features thinner than a pixel (FXAA's default 0.75).
const SUBPIXEL_QUALITY: f32 = 0.75;
// Fetches each way along an edge while searching for its two ends; the steps (step_lengths in
// fxaa_fs) are 1 px near the pixel and longer further away, so the ends of long, nearly
// horizontal silhouettes are found in few fetches.
const SEARCH_STEPS: u32 = 8u;

@vertex
fn fullscreen_vs(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    // One triangle covering the viewport.
    let xy = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u)) * 2.0 - 1.0;
    return vec4<f32>(xy, 0.0, 1.0);
}

fn luma(linear_rgb: vec3<f32>) -> f32 {
    return sqrt(dot(linear_rgb, vec3<f32>(0.2126, 0.7152, 0.0722)));
}

// The texel at `pixel + offset`, clamped to the image.
fn texel(pixel: vec2<i32>, offset: vec2<i32>) -> vec3<f32> {
    let last = vec2<i32>(textureDimensions(source)) - 1;
    return textureLoad(source, clamp(pixel + offset, vec2<i32>(0), last), 0).rgb;
}

// Luma of the bilinear blend at `uv` (normalised coordinates).
fn luma_at(uv: vec2<f32>) -> f32 {
    return luma(textureSampleLevel(source, source_sampler, uv, 0.0).rgb);
}

// Whether a 4-neighbour of `pixel` has another part label: both pixels of every step of a
// staircase edge qualify, for five loads instead of nine.
fn at_geometry_edge(pixel: vec2<i32>) -> bool {
    let last = vec2<i32>(textureDimensions(part)) - 1;
    let own = textureLoad(part, pixel, 0).r;
    let n = textureLoad(part, vec2<i32>(pixel.x, max(pixel.y - 1, 0)), 0).r;
    let s = textureLoad(part, vec2<i32>(pixel.x, min(pixel.y + 1, last.y)), 0).r;
    let w = textureLoad(part, vec2<i32>(max(pixel.x - 1, 0), pixel.y), 0).r;
    let e = textureLoad(part, vec2<i32>(min(pixel.x + 1, last.x), pixel.y), 0).r;
    return (n != own) | (s != own) | (w != own) | (e != own);
}

@fragment
fn fxaa_fs(@builtin(position) position: vec4<f32>) -> @location(0) vec4<f32> {
    let pixel = vec2<i32>(position.xy);
    if (!at_geometry_edge(pixel)) {
        discard;
    }
    let centre = texel(pixel, vec2<i32>(0, 0));
    let m = luma(centre);
    let n = luma(texel(pixel, vec2<i32>(0, -1)));
    let s = luma(texel(pixel, vec2<i32>(0, 1)));
    let w = luma(texel(pixel, vec2<i32>(-1, 0)));
    let e = luma(texel(pixel, vec2<i32>(1, 0)));
    let brightest = max(max(max(n, s), max(w, e)), m);
    let range = brightest - min(min(min(n, s), min(w, e)), m);
    // Low contrast across the edge: nothing visible to smooth.
    if (range < max(EDGE_THRESHOLD_MIN, brightest * EDGE_THRESHOLD)) {
        discard;
    }
    let nw = luma(texel(pixel, vec2<i32>(-1, -1)));
    let ne = luma(texel(pixel, vec2<i32>(1, -1)));
    let sw = luma(texel(pixel, vec2<i32>(-1, 1)));
    let se = luma(texel(pixel, vec2<i32>(1, 1)));

    // Sub-pixel aliasing: how far the centre stands out from its 3x3 low-pass.
    let low_pass = (2.0 * (n + s + w + e) + (nw + ne + sw + se)) / 12.0;
    let contrast = clamp(abs(low_pass - m) / range, 0.0, 1.0);
    let smooth_contrast = smoothstep(0.0, 1.0, contrast);
    let subpixel_blend = smooth_contrast * smooth_contrast * SUBPIXEL_QUALITY;

    // Orientation: second differences down the columns (large across a horizontal edge) against
    // along the rows (large across a vertical one).
    let down_columns = abs(nw - 2.0 * w + sw) + 2.0 * abs(n - 2.0 * m + s) + abs(ne - 2.0 * e + se);
    let along_rows = abs(nw - 2.0 * n + ne) + 2.0 * abs(w - 2.0 * m + e) + abs(sw - 2.0 * s + se);
    let horizontal = down_columns >= along_rows;
    // The neighbour across the edge: the steeper side of the two.
    let before = select(w, n, horizontal);
    let after = select(e, s, horizontal);
    let toward_after = abs(after - m) >= abs(before - m);
    let neighbour = select(before, after, toward_after);
    let gradient = max(abs(before - m), abs(after - m));

    let texel_size = 1.0 / vec2<f32>(textureDimensions(source));
    let uv = (vec2<f32>(pixel) + 0.5) * texel_size;
    // One pixel across the edge (toward the neighbour) and one pixel along it.
    let across = select(vec2<f32>(texel_size.x, 0.0), vec2<f32>(0.0, texel_size.y), horizontal) * select(-1.0, 1.0, toward_after);
    let along = select(vec2<f32>(0.0, texel_size.y), vec2<f32>(texel_size.x, 0.0), horizontal);

    // Walk along the seam between the pixel and its neighbour, both ways, until the luma of the
    // seam (a bilinear fetch halfway across) departs from the local average: the edge's ends.
    let seam = uv + 0.5 * across;
    let seam_luma = 0.5 * (m + neighbour);
    let end_threshold = 0.25 * gradient;
    var negative = seam;
    var positive = seam;
    var negative_delta = 0.0;
    var positive_delta = 0.0;
    var negative_done = false;
    var positive_done = false;
    var step_lengths = array<f32, SEARCH_STEPS>(1.0, 1.0, 1.0, 1.5, 2.0, 2.0, 4.0, 8.0);
    for (var i = 0u; i < SEARCH_STEPS; i++) {
        let step = step_lengths[i] * along;
        if (!negative_done) {
            negative -= step;
            negative_delta = luma_at(negative) - seam_luma;
            negative_done = abs(negative_delta) >= end_threshold;
        }
        if (!positive_done) {
            positive += step;
            positive_delta = luma_at(positive) - seam_luma;
            positive_done = abs(positive_delta) >= end_threshold;
        }
        if (negative_done & positive_done) {
            break;
        }
    }
    let negative_distance = dot(uv - negative, along) / dot(along, along);
    let positive_distance = dot(positive - uv, along) / dot(along, along);
    let nearer_is_negative = negative_distance < positive_distance;
    let nearer_distance = min(negative_distance, positive_distance);
    let nearer_delta = select(positive_delta, negative_delta, nearer_is_negative);
    // The pixel lies under the edge's slope only if the nearer end turns the other way from the
    // centre; it is then blended by how close it is to that end (0.5 at the end, 0 mid-span).
    let centre_below = m < seam_luma;
    let under_slope = (nearer_delta < 0.0) != centre_below;
    let span = negative_distance + positive_distance;
    let edge_blend = select(0.0, 0.5 - nearer_distance / span, under_slope);

    let blend = max(edge_blend, subpixel_blend);
    return vec4<f32>(textureSampleLevel(source, source_sampler, uv + blend * across, 0.0).rgb, 1.0);
}
