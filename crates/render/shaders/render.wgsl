// PDHuman renderer. With MSAA: the label pass (part, U, V, camera z at pixel centres) and the RGB
// pass (image-based-lit body, then the environment background or a photograph behind it).
// Without: the surface pass (the labels and the body's shading inputs) and the shading pass (the
// covered pixels lit, then the background), see body_surface_fs. Compiled into pdhuman-render
// with include_str! (src/renderer/pipelines.rs).
//
// Camera frame: OpenCV (x right, y down, z forward). A camera-space point (X, Y, Z) lands at pixel
// coordinates (fx X/Z + cx, fy Y/Z + cy), pixel (i, j) centred at (i + 0.5, j + 0.5).

// Mirrored by FrameUniforms in src/renderer/gpu_types.rs (size asserted there).
struct Frame {
    intrinsics: vec4<f32>,   // fx, fy, cx, cy
    viewport: vec4<f32>,     // width, height, near plane (m), exposure
    // Rows of the camera-to-world rotation (w unused).
    cam_to_world_x: vec4<f32>,
    cam_to_world_y: vec4<f32>,
    cam_to_world_z: vec4<f32>,
    skin_tone: vec4<f32>,    // linear RGB albedo of the skin, w unused
    env: vec4<f32>,          // cos(rotation), sin(rotation), coarsest mip level, skin roughness
    env_index: vec4<u32>,    // x: environment layer
    // Garment slots 0 top, 1 bottom, 2 shoes, 3 hair (clothing.rs): region parameters, then
    // fabric (1 when worn, 1 / pattern period in metres, roughness, unused).
    garments: array<Garment, 4>,
    light: vec4<f32>,        // rgb: tint on the environment's light, w unused
    // The frame's environment's 9 irradiance SH coefficients (rgb), see
    // environment/sh.rs::irradiance_sh. In the uniforms, not a storage buffer indexed by the
    // environment: llvmpipe's bounds-checked storage loads made them a fifth of the body's
    // shading time.
    irradiance_sh: array<vec4<f32>, 9>,
}

// Mirrored by GarmentUniforms in gpu_types.rs.
struct Garment {
    region: vec4<f32>,
    fabric: vec4<f32>,
}

// Bindings: crates/render/src/renderer/bindings.rs declares them in one table per group (a unit
// test there checks these lines against it). Group 0 is bound for the renderer's life, group 1
// holds the per-frame uniforms.
@group(0) @binding(0) var env_maps: texture_2d_array<f32>;
@group(0) @binding(1) var env_sampler: sampler;
@group(0) @binding(2) var albedo_map: texture_2d<f32>;
@group(0) @binding(3) var albedo_sampler: sampler;
// One tile (one pattern period) per garment slot, sRGB, with mips.
@group(0) @binding(4) var pattern_tiles: texture_2d_array<f32>;
@group(0) @binding(5) var pattern_sampler: sampler;
// The frame-sized background photograph, drawn by backplate_fs.
@group(0) @binding(6) var backplate: texture_2d<f32>;
@group(1) @binding(0) var<uniform> frame: Frame;
// Group 2, without MSAA only: the surface pass's per-pixel results, which the shading pass reads
// (see body_surface_fs). Bound only in the shading pass, where nothing renders into them.
@group(2) @binding(0) var surface_normal: texture_2d<f32>;
@group(2) @binding(1) var surface_material: texture_2d<f32>;
@group(2) @binding(2) var surface_z: texture_2d<f32>;
@group(2) @binding(3) var surface_uv: texture_2d<f32>;

const PI: f32 = 3.14159265358979;
// Normal-incidence Fresnel reflectance of skin (refractive index about 1.4).
const SKIN_F0: f32 = 0.028;
// Of cloth fibres and hair (refractive index about 1.5).
const CLOTH_F0: f32 = 0.04;
const BARE_SKIN: u32 = 4u;

// One triangle corner: static part and UV, then the posed vertex (camera frame) and its smooth
// normal, expanded per corner on the CPU each frame (vertex buffers 0 and 1: Corner and
// PosedCorner in gpu_types.rs).
struct Corner {
    @location(0) part: u32,
    @location(1) uv: vec2<f32>,
    @location(2) position: vec3<f32>,
    @location(3) normal: vec3<f32>,
}

// Reversed-Z with an infinite far plane: depth = near / Z, so 1 at the near plane, 0 at infinity,
// and points with Z < near are clipped (z_clip > w_clip).
fn project(p: vec3<f32>) -> vec4<f32> {
    let k = frame.intrinsics;
    let size = frame.viewport.xy;
    let x = 2.0 * k.x * p.x / size.x + (2.0 * k.z / size.x - 1.0) * p.z;
    let y = -2.0 * k.y * p.y / size.y + (1.0 - 2.0 * k.w / size.y) * p.z;
    return vec4<f32>(x, y, frame.viewport.z, p.z);
}

fn to_world(d: vec3<f32>) -> vec3<f32> {
    return vec3<f32>(dot(frame.cam_to_world_x.xyz, d), dot(frame.cam_to_world_y.xyz, d), dot(frame.cam_to_world_z.xyz, d));
}

// World direction into the environment's own frame (undoing its rotation about +Y).
fn to_environment(d: vec3<f32>) -> vec3<f32> {
    let c = frame.env.x;
    let s = frame.env.y;
    return vec3<f32>(c * d.x - s * d.z, d.y, s * d.x + c * d.z);
}

fn sample_environment(world_dir: vec3<f32>, lod: f32) -> vec3<f32> {
    let d = normalize(to_environment(world_dir));
    let uv = vec2<f32>(0.5 + atan2(d.x, -d.z) / (2.0 * PI), acos(clamp(d.y, -1.0, 1.0)) / PI);
    return textureSampleLevel(env_maps, env_sampler, uv, i32(frame.env_index.x), lod).rgb;
}

fn irradiance(world_normal: vec3<f32>) -> vec3<f32> {
    let n = normalize(to_environment(world_normal));
    let p = array<f32, 9>(1.0, n.y, n.z, n.x, n.x * n.y, n.y * n.z, 3.0 * n.z * n.z - 1.0, n.x * n.z, n.x * n.x - n.y * n.y);
    var e = vec3<f32>(0.0);
    for (var i = 0u; i < 9u; i++) {
        e += frame.irradiance_sh[i].rgb * p[i];
    }
    return max(e, vec3<f32>(0.0));
}

// Exposure, then Narkowicz's fit of the ACES filmic curve; the sRGB target encodes the result.
fn tone_map(radiance: vec3<f32>) -> vec3<f32> {
    let x = radiance * frame.viewport.w;
    return clamp(x * (2.51 * x + 0.03) / (x * (2.43 * x + 0.59) + 0.14), vec3<f32>(0.0), vec3<f32>(1.0));
}

// ---- label pass -------------------------------------------------------------------------------

struct LabelVarying {
    @builtin(position) clip: vec4<f32>,
    @location(0) @interpolate(flat) part: u32,
    // Perspective-correct (the default): exact barycentric interpolation on the triangle.
    @location(1) uv: vec2<f32>,
    // Camera z is linear over a planar triangle, so perspective-correct interpolation is exact.
    @location(2) z: f32,
}

struct LabelTargets {
    @location(0) part: u32,
    @location(1) uv: vec2<f32>,
    @location(2) z: f32,
    // The person mask (MSAA only; without, the shading pass writes it).
    @location(3) mask: f32,
}

@vertex
fn label_vs(corner: Corner) -> LabelVarying {
    let p = corner.position;
    var out: LabelVarying;
    out.clip = project(p);
    out.part = corner.part;
    out.uv = corner.uv;
    out.z = p.z;
    return out;
}

@fragment
fn label_fs(v: LabelVarying) -> LabelTargets {
    return LabelTargets(v.part, v.uv, v.z, 1.0);
}

// ---- RGB pass: background ---------------------------------------------------------------------

@vertex
fn background_vs(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    // One triangle covering the viewport.
    let xy = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u)) * 2.0 - 1.0;
    return vec4<f32>(xy, 0.0, 1.0);
}

// The background has two pipelines, chosen per frame on the CPU, rather than one shader that
// branches on a uniform flag: lavapipe (Mesa 22/23) recompiles, and never frees, a shader whose
// branch conditions depend on uniforms alone, each time its pipeline is bound (uniform inlining).
// That cost about 0.5 MiB and a JIT compile per draw. No condition in this file may depend on
// uniforms alone; crates/render/tests/memory.rs measures the memory of a long run to hold that.

// The photograph is already an image: shown pixel for pixel, no exposure or tone curve.
@fragment
fn backplate_fs(@builtin(position) pixel: vec4<f32>) -> @location(0) vec4<f32> {
    return vec4<f32>(textureLoad(backplate, vec2<i32>(pixel.xy), 0).rgb, 1.0);
}

@fragment
fn environment_fs(@builtin(position) pixel: vec4<f32>) -> @location(0) vec4<f32> {
    let k = frame.intrinsics;
    let d = vec3<f32>((pixel.x - k.z) / k.x, (pixel.y - k.w) / k.y, 1.0);
    // A pixel subtends about 1 / (f (1 + r^2)) radians at radius r = |d.xy| from the axis; pick
    // the mip whose texels (pi / height radians) match, so wide and narrow lenses do not alias.
    let r2 = dot(d.xy, d.xy);
    let pixel_angle = 1.0 / (min(k.x, k.y) * (1.0 + r2));
    let texel_angle = PI / f32(textureDimensions(env_maps).y);
    let lod = clamp(log2(pixel_angle / texel_angle), 0.0, frame.env.z);
    return vec4<f32>(tone_map(sample_environment(to_world(d), lod)), 1.0);
}

// ---- RGB pass: body ---------------------------------------------------------------------------

// Static shading attributes of a corner: garment coordinates (clothing.rs, GarmentCorner) and
// the vertex's ambient occlusion (vertex buffer 2: ShadingCornerGpu in gpu_types.rs).
struct ShadingAttributes {
    @location(4) pattern: vec2<f32>,
    @location(5) region: vec3<f32>,   // torso height, arm coordinate, leg coordinate
    @location(6) from_neck: vec3<f32>,
    @location(7) occlusion: f32,
}

struct ShadeVarying {
    @builtin(position) clip: vec4<f32>,
    @location(0) uv: vec2<f32>,
    @location(1) normal_cam: vec3<f32>,
    @location(2) position_cam: vec3<f32>,
    @location(3) pattern: vec2<f32>,
    @location(4) region: vec3<f32>,
    @location(5) from_neck: vec3<f32>,
    // For the surface pass (body_surface_fs) only.
    @location(6) @interpolate(flat) part: u32,
    @location(7) occlusion: f32,
}

@vertex
fn body_vs(corner: Corner, garment: ShadingAttributes) -> ShadeVarying {
    let p = corner.position;
    var out: ShadeVarying;
    out.clip = project(p);
    out.part = corner.part;
    out.uv = corner.uv;
    out.normal_cam = corner.normal;
    out.position_cam = p;
    out.pattern = garment.pattern;
    out.region = garment.region;
    out.from_neck = garment.from_neck;
    out.occlusion = garment.occlusion;
    return out;
}

// The garment slot covering a surface point, or BARE_SKIN. Rules in docs/CLOTHING.md: shoes
// cover the legs below their top; hair the head above the hairline; the top covers the torso
// above its hem and the arms up to the sleeve end, minus the neck opening; the bottom covers
// below the waist down to its hem. The conditions use `&`, not `&&`: a short-circuit `&&` would
// branch on the uniform "worn" flag alone (see the background shaders).
fn garment_slot(region: vec3<f32>, from_neck: vec3<f32>) -> u32 {
    let torso_height = region.x;
    let arm = region.y;
    let leg = region.z;
    let shoes = frame.garments[2];
    if ((shoes.fabric.x > 0.5) & (leg >= shoes.region.x)) {
        return 2u;
    }
    let hair = frame.garments[3];
    if ((hair.fabric.x > 0.5) & (from_neck.y > hair.region.x + hair.region.y * from_neck.z)) {
        return 3u;
    }
    let top = frame.garments[0];
    let drop = top.region.w;
    let neck_centre = vec3<f32>(0.0, -drop, 0.6 * drop);
    let in_neck_opening = (from_neck.y > 0.0) | (length(from_neck - neck_centre) < top.region.z);
    if ((top.fabric.x > 0.5) & (torso_height >= top.region.x) & (arm <= top.region.y) & !in_neck_opening) {
        return 0u;
    }
    let bottom = frame.garments[1];
    if ((bottom.fabric.x > 0.5) & (torso_height <= bottom.region.x) & (leg <= bottom.region.y)) {
        return 1u;
    }
    return BARE_SKIN;
}

// What the textures say of a surface point: its albedo (linear RGB) and garment slot.
struct Material {
    albedo: vec3<f32>,
    slot: u32,
}

// OBJ convention: v = 0 at the bottom of the texture image, whose row 0 is the top.
fn albedo_coordinates(uv: vec2<f32>) -> vec2<f32> {
    return vec2<f32>(uv.x, 1.0 - uv.y);
}

// Coordinates in the garment's pattern tile (one period per unit; the sampler repeats it).
fn pattern_coordinates(v: ShadeVarying, layer: u32) -> vec2<f32> {
    return v.pattern * frame.garments[layer].fabric.y;
}

// With MSAA, as the body is drawn. The pattern's level is the deferred path's (pattern_level).
fn body_material(v: ShadeVarying) -> Material {
    let skin = textureSample(albedo_map, albedo_sampler, albedo_coordinates(v.uv)).rgb * frame.skin_tone.rgb;
    // Sampled before branching: derivatives need uniform control flow.
    let slot = garment_slot(v.region, v.from_neck);
    let layer = min(slot, 3u);
    let cloth = textureSampleLevel(pattern_tiles, pattern_sampler, pattern_coordinates(v, layer), layer, pattern_level(v, layer)).rgb;
    return Material(select(skin, cloth, slot < BARE_SKIN), slot);
}

// With MSAA the body is shaded as it is drawn, per pixel it covers.
@fragment
fn body_fs(v: ShadeVarying) -> @location(0) vec4<f32> {
    return shade_surface(v.position_cam, v.normal_cam, body_material(v), v.occlusion);
}

// Without MSAA shading is deferred. The body's triangles are a few pixels each, and lavapipe
// runs a fragment shader on whole 2x2 quads (in blocks of 4x4 pixels), so a lit shader drawn
// with them ran several times per covered pixel. The surface pass stores the labels and what
// shading needs; the shading pass then runs once per covered pixel, over the whole frame at once.
// The textures are sampled there too (sampled here, they were about 14 % of lavapipe's raster
// time on the default recipe's frames, docs/PERFORMANCE.md): the surface pass keeps only where
// to sample the garment's tile and at which mip level, from this triangle's derivatives; the
// skin is sampled at the UV label (its map has one level, so no level is needed).
struct SurfaceTargets {
    @location(0) part: u32,
    @location(1) uv: vec2<f32>,
    @location(2) z: f32,
    @location(3) normal: vec4<f32>,   // camera-frame normal (as interpolated), ambient occlusion
    // The pattern coordinates within their period, the pattern tile's mip level, garment slot.
    @location(4) material: vec4<f32>,
}

// The pattern tile's mip level for the slot's garment: the level `textureSample` takes (log2 of
// the larger screen derivative, in texels), but from the derivatives of the garment coordinates,
// which are smooth across a hem, scaled by this pixel's own period; a 2x2 quad that straddles a
// hem mixes two periods, and the derivatives of the scaled coordinates were meaningless there.
fn pattern_level(v: ShadeVarying, layer: u32) -> f32 {
    let per_unit = frame.garments[layer].fabric.y * f32(textureDimensions(pattern_tiles).x);
    return log2(max(length(dpdx(v.pattern)), length(dpdy(v.pattern))) * per_unit);
}

// The part, UV and z interpolate exactly as in label_fs (position_cam.z is the corner's z, like
// LabelVarying.z).
@fragment
fn body_surface_fs(v: ShadeVarying) -> SurfaceTargets {
    let slot = garment_slot(v.region, v.from_neck);
    let layer = min(slot, 3u);
    let material = vec4<f32>(fract(pattern_coordinates(v, layer)), pattern_level(v, layer), f32(slot));
    return SurfaceTargets(v.part, v.uv, v.position_cam.z, vec4<f32>(v.normal_cam, v.occlusion), material);
}

// The albedo of the surface pass's pixel: the garment's tile at the stored coordinates and level,
// or the skin at the pixel's UV.
fn deferred_material(texel: vec2<i32>, material: vec4<f32>) -> Material {
    let slot = u32(material.w);
    if (slot < BARE_SKIN) {
        let cloth = textureSampleLevel(pattern_tiles, pattern_sampler, material.xy, slot, material.z).rgb;
        return Material(cloth, slot);
    }
    let uv = textureLoad(surface_uv, texel, 0).xy;
    let skin = textureSampleLevel(albedo_map, albedo_sampler, albedo_coordinates(uv), 0.0).rgb * frame.skin_tone.rgb;
    return Material(skin, slot);
}

struct ShadedTargets {
    @location(0) rgb: vec4<f32>,
    @location(1) mask: f32,
}

// Drawn over the whole frame at depth 0 with the depth test Less: it runs only where the surface
// pass left the body's or a garment's depth, which is the person mask. The camera-frame point is
// the pixel's ray at the body's stored z; only its direction matters, so on a garment pixel
// beyond the body (z 0) the ray at z 1 serves.
@fragment
fn body_shading_fs(@builtin(position) pixel: vec4<f32>) -> ShadedTargets {
    let texel = vec2<i32>(pixel.xy);
    let stored_z = textureLoad(surface_z, texel, 0).r;
    let z = select(1.0, stored_z, stored_z > 0.0);
    let normal = textureLoad(surface_normal, texel, 0);
    let material = deferred_material(texel, textureLoad(surface_material, texel, 0));
    let k = frame.intrinsics;
    let position = vec3<f32>((pixel.x - k.z) / k.x * z, (pixel.y - k.w) / k.y * z, z);
    return ShadedTargets(shade_surface(position, normal.xyz, material, normal.w), 1.0);
}

// ---- garments ----------------------------------------------------------------------------------

// One posed garment vertex (GarmentVertexGpu in gpu_types.rs): the garment slot whose fabric it
// wears, camera-frame position and normal, pattern coordinates and ambient occlusion.
struct GarmentVertex {
    @location(0) slot: u32,
    @location(2) position: vec3<f32>,
    @location(3) normal: vec3<f32>,
    @location(4) pattern: vec2<f32>,
    @location(7) occlusion: f32,
}

// The body's varyings, with the garment slot where the body has its part.
@vertex
fn garment_vs(g: GarmentVertex) -> ShadeVarying {
    var out: ShadeVarying;
    out.clip = project(g.position);
    out.part = g.slot;
    out.uv = vec2<f32>(0.0);
    out.normal_cam = g.normal;
    out.position_cam = g.position;
    out.pattern = g.pattern;
    out.region = vec3<f32>(0.0);
    out.from_neck = vec3<f32>(0.0);
    out.occlusion = g.occlusion;
    return out;
}

fn garment_cloth(v: ShadeVarying) -> vec3<f32> {
    let layer = min(v.part, 3u);
    return textureSampleLevel(pattern_tiles, pattern_sampler, pattern_coordinates(v, layer), layer, pattern_level(v, layer)).rgb;
}

// With MSAA, shaded as drawn.
@fragment
fn garment_fs(v: ShadeVarying) -> @location(0) vec4<f32> {
    return shade_surface(v.position_cam, v.normal_cam, Material(garment_cloth(v), min(v.part, 3u)), v.occlusion);
}

// Without MSAA, into the surface targets the shading pass reads (not the labels: the pipeline
// leaves locations 0 to 2 unwritten).
struct GarmentSurfaceTargets {
    @location(3) normal: vec4<f32>,
    @location(4) material: vec4<f32>,
}

@fragment
fn garment_surface_fs(v: ShadeVarying) -> GarmentSurfaceTargets {
    let layer = min(v.part, 3u);
    let material = vec4<f32>(fract(pattern_coordinates(v, layer)), pattern_level(v, layer), f32(layer));
    return GarmentSurfaceTargets(vec4<f32>(v.normal_cam, v.occlusion), material);
}

// With MSAA, the garments' share of the label pass's person mask.
struct MaskTarget {
    @location(3) mask: f32,
}

@fragment
fn garment_mask_fs(v: ShadeVarying) -> MaskTarget {
    return MaskTarget(1.0);
}

// Image-based lighting of a body point seen from the camera (camera frame in, both unnormalised).
fn shade_surface(position_cam: vec3<f32>, normal_cam: vec3<f32>, material: Material, occlusion: f32) -> vec4<f32> {
    let to_eye = to_world(normalize(-position_cam));
    var n = to_world(normalize(normal_cam));
    // Two-sided: winding is not trusted, so the normal faces the viewer.
    if (dot(n, to_eye) < 0.0) {
        n = -n;
    }
    let dressed = material.slot < BARE_SKIN;
    let layer = min(material.slot, 3u);
    let roughness = select(frame.env.w, frame.garments[layer].fabric.z, dressed);
    let f0 = select(SKIN_F0, CLOTH_F0, dressed);
    let n_dot_v = clamp(dot(n, to_eye), 0.0, 1.0);
    let light = frame.light.rgb;
    var diffuse = material.albedo * irradiance(n) * light / PI;
    // Fibres scatter light forward at grazing angles: a soft rim on cloth (Ashikhmin-style sheen).
    diffuse *= select(1.0, 1.0 + 0.35 * pow(1.0 - n_dot_v, 3.0), dressed);
    let specular = sample_environment(reflect(-to_eye, n), reflection_lod(roughness)) * light;
    let f = environment_brdf(f0, roughness, n_dot_v);
    // The body's own folds and creases hide part of the environment from both terms.
    diffuse *= occlusion;
    let occluded_specular = specular * occlusion;
    return vec4<f32>(tone_map(diffuse * (1.0 - f) + occluded_specular * f), 1.0);
}

// The mip whose texels match the GGX lobe of `roughness` (alpha = roughness^2; the lobe is about
// 2 alpha radians wide): a box-filtered level as wide as the lobe, so a rough surface shows a
// broad soft highlight of the sun, not a small bright spot.
fn reflection_lod(roughness: f32) -> f32 {
    let alpha = roughness * roughness;
    let texels_per_radian = f32(textureDimensions(env_maps).y) / PI;
    return clamp(log2(max(2.0 * alpha * texels_per_radian, 1.0)), 0.0, frame.env.z);
}

// Fraction of the environment a rough dielectric reflects towards the eye: the split-sum GGX
// term integrated over the lobe, in Karis' analytic fit (Physically Based Shading on Mobile,
// 2014). Unlike plain Schlick it keeps rough surfaces from turning to mirrors at grazing angles.
fn environment_brdf(f0: f32, roughness: f32, n_dot_v: f32) -> f32 {
    let r = roughness * vec4<f32>(-1.0, -0.0275, -0.572, 0.022) + vec4<f32>(1.0, 0.0425, 1.04, -0.04);
    let a004 = min(r.x * r.x, exp2(-9.28 * n_dot_v)) * r.x + r.y;
    let ab = vec2<f32>(-1.04, 1.04) * a004 + r.zw;
    return f0 * ab.x + ab.y;
}
