//! The built-in procedural environments: skies over paving and box rooms, generated on the CPU
//! and identical every run. The ids end in `-v1`: a change to any texel must change the id, so
//! these functions keep the exact arithmetic (and rounding) they were published with.

use glam::Vec3;
use sha2::{Digest, Sha256};

use super::{Environment, EnvironmentMap};

/// Radiance seen along a world direction, as the procedural maps define it.
type RadianceFn = fn(Vec3) -> Vec3;

/// The procedural set: skies over paving with the sun at different elevations and colours
/// (noon, afternoon, morning, sunset, broken cloud), an overcast sky, and four rooms (daylight,
/// warm tungsten, neutral studio, fluorescent office); the first three keep the ids and texels
/// of the original set. Each is hashed over its texels as little-endian f32.
pub(super) fn environments() -> Vec<Environment> {
    const SIZE: (usize, usize) = (1024, 512);
    let makers: [(&str, RadianceFn); 10] = [
        ("clear-sky", clear_sky),
        ("overcast", overcast),
        ("interior-room", interior_room),
        ("noon-sky", noon_sky),
        ("morning-sky", morning_sky),
        ("sunset", sunset_sky),
        ("partly-cloudy", partly_cloudy_sky),
        ("interior-warm", interior_warm),
        ("interior-studio", interior_studio),
        ("interior-office", interior_office),
    ];
    makers
        .iter()
        .map(|(name, radiance)| {
            let map =
                EnvironmentMap::from_fn(SIZE.0, SIZE.1, |d| radiance(Vec3::from(d)).to_array());
            let mut hasher = Sha256::new();
            for t in &map.texels {
                for c in t {
                    hasher.update(c.to_le_bytes());
                }
            }
            Environment {
                id: format!("procedural/{name}-v1"),
                sha256: hex::encode(hasher.finalize()),
                clamped_texels: 0,
                calibrated_exposure: map.calibrated_exposure(),
                map,
            }
        })
        .collect()
}

/// Smooth deterministic value noise in [0, 1) on a 3D lattice.
fn value_noise(p: Vec3) -> f32 {
    let hash = |x: i32, y: i32, z: i32| {
        let mut h = (x as u32).wrapping_mul(0x8da6_b343)
            ^ (y as u32).wrapping_mul(0xd816_3841)
            ^ (z as u32).wrapping_mul(0xcb1a_b31f);
        h ^= h >> 13;
        h = h.wrapping_mul(0x5bd1_e995);
        h ^= h >> 15;
        (h & 0xffff) as f32 / 65536.0
    };
    let cell = p.floor();
    let t = p - cell;
    let f = t * t * (3.0 - 2.0 * t);
    let [cx, cy, cz] = cell.as_ivec3().to_array();
    let mut acc = 0.0;
    for (dx, dy, dz) in (0..8).map(|i| (i & 1, (i >> 1) & 1, (i >> 2) & 1)) {
        let w = [(dx, 0), (dy, 1), (dz, 2)]
            .iter()
            .map(|&(d, k)| if d == 1 { f[k] } else { 1.0 - f[k] })
            .product::<f32>();
        acc += w * hash(cx + dx, cy + dy, cz + dz);
    }
    acc
}

/// `a + (b - a) t`, not glam's `lerp`: that computes `a (1 - t) + b t`, which rounds differently
/// and would change the published texels.
fn mix(a: Vec3, b: Vec3, t: f32) -> Vec3 {
    a + (b - a) * t
}

/// Paving seen from 1.6 m: 1 m stone tiles with dark joints and mottling, so the ground carries
/// straight lines that visibly bend under wide-angle lenses.
fn paving(d: Vec3, light: Vec3) -> Vec3 {
    let t = 1.6 / (-d.y).max(1e-3);
    let (x, z) = (d.x * t, d.z * t);
    let joint = |c: f32| (c - c.round()).abs() < 0.03;
    let stone = if joint(x) || joint(z) {
        0.35
    } else {
        0.8 + 0.4 * value_noise(Vec3::new(x * 3.0, 0.0, z * 3.0))
    };
    // Far away the pattern would alias; fade to its mean with distance.
    let fade = (t / 40.0).min(1.0);
    let albedo = Vec3::new(0.32, 0.29, 0.25) * (stone * (1.0 - fade) + 0.78 * fade);
    albedo * light
}

/// A sky over paving: sun disk, a horizon-to-zenith gradient, a glow around the sun and noise
/// clouds. Elevations and colours vary between the procedural skies.
struct Sky {
    /// Unit direction towards the sun.
    sun: Vec3,
    sun_radiance: Vec3,
    horizon: Vec3,
    zenith: Vec3,
    /// Factor on the gradient.
    brightness: f32,
    /// Colour of the forward-scattering glow around the sun, and its strength.
    glow: Vec3,
    /// Noise threshold above which clouds form: lower means more cloud.
    cloud_threshold: f32,
    cloud_radiance: f32,
    /// Light falling on the paving.
    ground_light: Vec3,
}

/// Unit direction at `elevation` degrees above the horizon, `azimuth` degrees from -Z towards +X.
fn sun_direction(elevation_deg: f32, azimuth_deg: f32) -> Vec3 {
    let (e, a) = (elevation_deg.to_radians(), azimuth_deg.to_radians());
    Vec3::new(e.cos() * a.sin(), e.sin(), -e.cos() * a.cos())
}

fn sky(d: Vec3, sky: &Sky) -> Vec3 {
    if d.y < 0.0 {
        return paving(d, sky.ground_light);
    }
    let cos_sun = d.dot(sky.sun);
    // Sun disk of 1.5 degrees radius (wider than the real 0.27 so a 1024-wide map resolves it).
    if cos_sun > 1.5f32.to_radians().cos() {
        return sky.sun_radiance;
    }
    let elevation = d.y.clamp(0.0, 1.0);
    let gradient = mix(sky.horizon, sky.zenith, elevation.powf(0.6)) * sky.brightness;
    let glow = 0.3 * cos_sun.max(0.0).powi(16);
    let cloud = (value_noise(Vec3::new(d.x * 6.0, d.y * 12.0, d.z * 6.0)) - sky.cloud_threshold)
        .max(0.0)
        * 2.5
        * elevation.sqrt();
    gradient * (1.0 - cloud) + Vec3::splat(cloud * sky.cloud_radiance) + glow * sky.glow
}

/// Sun at 38 degrees, blue sky, a few clouds (`procedural/clear-sky-v1`).
fn clear_sky(d: Vec3) -> Vec3 {
    sky(
        d,
        &Sky {
            // Divided by the length, not glam's `normalize` (times 1 / length): the published
            // texels depend on that rounding.
            sun: {
                let towards = Vec3::new(-0.5, 0.62, 0.6);
                towards / towards.length()
            },
            sun_radiance: Vec3::new(1500.0, 1400.0, 1250.0),
            horizon: Vec3::new(0.85, 0.92, 1.05),
            zenith: Vec3::new(0.18, 0.38, 0.95),
            brightness: 0.4,
            glow: Vec3::ONE,
            cloud_threshold: 0.55,
            cloud_radiance: 0.6,
            ground_light: Vec3::new(1.0, 0.95, 0.85),
        },
    )
}

/// Midday: the sun 72 degrees up, hard short shadows, deep blue zenith.
fn noon_sky(d: Vec3) -> Vec3 {
    sky(
        d,
        &Sky {
            sun: sun_direction(72.0, 140.0),
            sun_radiance: Vec3::new(1700.0, 1650.0, 1550.0),
            horizon: Vec3::new(0.8, 0.9, 1.05),
            zenith: Vec3::new(0.12, 0.3, 0.9),
            brightness: 0.45,
            glow: Vec3::ONE,
            cloud_threshold: 0.62,
            cloud_radiance: 0.7,
            ground_light: Vec3::new(1.1, 1.05, 1.0),
        },
    )
}

/// Morning: a warm sun 14 degrees up, pale sky.
fn morning_sky(d: Vec3) -> Vec3 {
    sky(
        d,
        &Sky {
            sun: sun_direction(14.0, -60.0),
            sun_radiance: Vec3::new(1300.0, 1050.0, 750.0),
            horizon: Vec3::new(1.0, 0.9, 0.8),
            zenith: Vec3::new(0.25, 0.42, 0.85),
            brightness: 0.32,
            glow: Vec3::new(1.0, 0.85, 0.6),
            cloud_threshold: 0.58,
            cloud_radiance: 0.55,
            ground_light: Vec3::new(0.75, 0.65, 0.5),
        },
    )
}

/// Sunset: the sun on the horizon (3 degrees), orange glow, darkening blue above.
fn sunset_sky(d: Vec3) -> Vec3 {
    sky(
        d,
        &Sky {
            sun: sun_direction(3.0, 100.0),
            sun_radiance: Vec3::new(900.0, 420.0, 130.0),
            horizon: Vec3::new(1.0, 0.5, 0.25),
            zenith: Vec3::new(0.1, 0.14, 0.38),
            brightness: 0.3,
            glow: Vec3::new(1.3, 0.55, 0.2),
            cloud_threshold: 0.5,
            cloud_radiance: 0.35,
            ground_light: Vec3::new(0.35, 0.22, 0.14),
        },
    )
}

/// Broken cloud: the sun 50 degrees up between many bright clouds.
fn partly_cloudy_sky(d: Vec3) -> Vec3 {
    sky(
        d,
        &Sky {
            sun: sun_direction(50.0, -150.0),
            sun_radiance: Vec3::new(1100.0, 1050.0, 950.0),
            horizon: Vec3::new(0.85, 0.9, 1.0),
            zenith: Vec3::new(0.22, 0.4, 0.9),
            brightness: 0.45,
            glow: Vec3::ONE,
            cloud_threshold: 0.42,
            cloud_radiance: 0.9,
            ground_light: Vec3::new(0.9, 0.88, 0.82),
        },
    )
}

fn overcast(d: Vec3) -> Vec3 {
    if d.y < 0.0 {
        return paving(d, Vec3::new(0.45, 0.45, 0.46));
    }
    // CIE standard overcast sky: luminance (1 + 2 cos theta) / 3 of the zenith's.
    let gradient = (1.0 + 2.0 * d.y) / 3.0;
    let texture = 0.9 + 0.2 * value_noise(Vec3::new(d.x * 4.0, d.y * 8.0, d.z * 4.0));
    Vec3::new(0.95, 0.97, 1.0) * (0.6 * gradient * texture)
}

/// A box room seen from its middle at 1.6 m: plank floor, four tinted walls, rectangular
/// ceiling lights, an optional barred window on the -Z wall.
struct Room {
    /// Half extents in x and z; the ceiling height.
    half_x: f32,
    half_z: f32,
    ceiling: f32,
    floor: Vec3,
    /// Walls at +X, -X, +Z, -Z.
    walls: [Vec3; 4],
    ceiling_colour: Vec3,
    /// Ceiling panels as (centre x, centre z, half size x, half size z).
    panels: &'static [[f32; 4]],
    panel_radiance: Vec3,
    /// Window half width and radiance at its bottom and top; `None` for a windowless room.
    window: Option<(f32, Vec3, Vec3)>,
    ambient: f32,
}

fn room(d: Vec3, room: &Room) -> Vec3 {
    let eye = Vec3::new(0.0, 1.6, 0.0);
    let half = Vec3::new(room.half_x, 0.0, room.half_z);
    let (floor, ceiling) = (0.0f32, room.ceiling);
    let t_plane = |k: usize, target: f32| {
        if d[k].abs() < 1e-6 {
            f32::INFINITY
        } else {
            (target - eye[k]) / d[k]
        }
    };
    let candidates = [
        (t_plane(0, half.x.copysign(d.x)), 0usize),
        (t_plane(1, if d.y > 0.0 { ceiling } else { floor }), 1),
        (t_plane(2, half.z.copysign(d.z)), 2),
    ];
    let (t, axis) =
        candidates
            .iter()
            .copied()
            .filter(|(t, _)| *t > 0.0)
            .fold(
                (f32::INFINITY, 0),
                |best, c| if c.0 < best.0 { c } else { best },
            );
    let p = eye + d * t;
    let ambient = room.ambient;
    let window = room.window.filter(|&(half_width, _, _)| {
        axis == 2 && d.z < 0.0 && p.x.abs() < half_width && (0.9..2.3).contains(&p.y)
    });
    if let Some((_, bottom, top)) = window {
        let bar = p.x.abs() < 0.03 || (p.y - 1.6).abs() < 0.03;
        return if bar {
            Vec3::splat(0.15)
        } else {
            mix(bottom, top, (p.y - 0.9) / 1.4)
        };
    }
    match axis {
        1 if d.y < 0.0 => {
            // Planks 0.2 m wide along x, with per-plank tone and grain.
            let plank = (p.z / 0.2).floor();
            let tone = 0.75 + 0.5 * value_noise(Vec3::new(plank * 7.3, 0.0, 0.0));
            let grain = 0.85 + 0.3 * value_noise(Vec3::new(p.x * 2.0, plank, p.z * 40.0));
            let joint = if (p.z / 0.2).fract() < 0.04 { 0.5 } else { 1.0 };
            room.floor * (ambient * tone * grain * joint)
        }
        1 => {
            let lit = room
                .panels
                .iter()
                .any(|&[cx, cz, hx, hz]| (p.x - cx).abs() < hx && (p.z - cz).abs() < hz);
            if lit {
                room.panel_radiance
            } else {
                room.ceiling_colour * 0.35
            }
        }
        _ => {
            let wall = match (axis, p[axis] > 0.0) {
                (0, true) => room.walls[0],
                (0, false) => room.walls[1],
                (_, true) => room.walls[2],
                _ => room.walls[3],
            };
            let skirting = if p.y < 0.12 { 0.4 } else { 1.0 };
            let shade = 0.8 + 0.4 * (p.y / ceiling);
            wall * (ambient * shade * skirting)
        }
    }
}

/// A 6 m x 3 m x 5 m room with two cool ceiling panels and a daylight window
/// (`procedural/interior-room-v1`).
fn interior_room(d: Vec3) -> Vec3 {
    room(
        d,
        &Room {
            half_x: 3.0,
            half_z: 2.5,
            ceiling: 3.0,
            floor: Vec3::new(0.42, 0.27, 0.15),
            walls: [
                Vec3::new(0.75, 0.68, 0.55),
                Vec3::new(0.55, 0.62, 0.7),
                Vec3::new(0.7, 0.5, 0.45),
                Vec3::new(0.78, 0.76, 0.7),
            ],
            ceiling_colour: Vec3::new(0.8, 0.8, 0.78),
            panels: &[[-1.4, 0.0, 0.6, 0.35], [1.4, 0.0, 0.6, 0.35]],
            panel_radiance: Vec3::new(12.0, 11.5, 10.0),
            window: Some((1.2, Vec3::new(2.5, 2.7, 3.2), Vec3::new(1.2, 1.7, 3.0))),
            ambient: 0.3,
        },
    )
}

/// A small living room at night: warm tungsten light, cream and terracotta walls, dark floor,
/// a dusk-blue window.
fn interior_warm(d: Vec3) -> Vec3 {
    room(
        d,
        &Room {
            half_x: 2.2,
            half_z: 2.0,
            ceiling: 2.6,
            floor: Vec3::new(0.25, 0.14, 0.08),
            walls: [
                Vec3::new(0.85, 0.75, 0.58),
                Vec3::new(0.7, 0.38, 0.28),
                Vec3::new(0.82, 0.72, 0.6),
                Vec3::new(0.6, 0.55, 0.45),
            ],
            ceiling_colour: Vec3::new(0.85, 0.8, 0.7),
            panels: &[[0.0, 0.6, 0.3, 0.3]],
            panel_radiance: Vec3::new(22.0, 14.0, 6.5),
            window: Some((0.8, Vec3::new(0.25, 0.3, 0.5), Vec3::new(0.08, 0.12, 0.3))),
            ambient: 0.22,
        },
    )
}

/// A photo studio: neutral grey room, two large soft boxes, no window. Light with no colour
/// cast, which suits backplate photographs.
fn interior_studio(d: Vec3) -> Vec3 {
    room(
        d,
        &Room {
            half_x: 4.0,
            half_z: 4.0,
            ceiling: 3.5,
            floor: Vec3::new(0.35, 0.35, 0.35),
            walls: [
                Vec3::new(0.5, 0.5, 0.5),
                Vec3::new(0.5, 0.5, 0.5),
                Vec3::new(0.55, 0.55, 0.55),
                Vec3::new(0.45, 0.45, 0.45),
            ],
            ceiling_colour: Vec3::new(0.4, 0.4, 0.4),
            panels: &[[-1.6, 1.2, 0.9, 0.9], [1.8, -0.6, 0.6, 1.2]],
            panel_radiance: Vec3::new(9.0, 9.0, 9.0),
            window: None,
            ambient: 0.3,
        },
    )
}

/// An open-plan office: a grid of cool fluorescent panels, pale walls, a wide window.
fn interior_office(d: Vec3) -> Vec3 {
    room(
        d,
        &Room {
            half_x: 5.0,
            half_z: 4.0,
            ceiling: 2.8,
            floor: Vec3::new(0.3, 0.3, 0.32),
            walls: [
                Vec3::new(0.8, 0.8, 0.78),
                Vec3::new(0.78, 0.8, 0.8),
                Vec3::new(0.7, 0.72, 0.75),
                Vec3::new(0.8, 0.8, 0.8),
            ],
            ceiling_colour: Vec3::new(0.85, 0.85, 0.85),
            panels: &[
                [-2.5, -2.0, 0.3, 0.6],
                [0.0, -2.0, 0.3, 0.6],
                [2.5, -2.0, 0.3, 0.6],
                [-2.5, 1.0, 0.3, 0.6],
                [0.0, 1.0, 0.3, 0.6],
                [2.5, 1.0, 0.3, 0.6],
            ],
            panel_radiance: Vec3::new(9.0, 10.0, 11.0),
            window: Some((4.0, Vec3::new(3.0, 3.1, 3.3), Vec3::new(1.6, 2.0, 3.2))),
            ambient: 0.35,
        },
    )
}

#[cfg(test)]
mod tests {
    use super::super::texel_direction;
    use crate::{Environment, EnvironmentLibrary};

    #[test]
    fn procedural_set_is_deterministic_and_distinct() {
        let a = EnvironmentLibrary::procedural();
        let b = EnvironmentLibrary::procedural();
        assert_eq!(a, b);
        let ids: Vec<_> = a.iter().map(|e| e.id.as_str()).collect();
        assert_eq!(
            ids,
            [
                "procedural/clear-sky-v1",
                "procedural/overcast-v1",
                "procedural/interior-room-v1",
                "procedural/noon-sky-v1",
                "procedural/morning-sky-v1",
                "procedural/sunset-v1",
                "procedural/partly-cloudy-v1",
                "procedural/interior-warm-v1",
                "procedural/interior-studio-v1",
                "procedural/interior-office-v1",
            ]
        );
        let hashes: std::collections::BTreeSet<_> = a.iter().map(|e| e.sha256.clone()).collect();
        assert_eq!(hashes.len(), ids.len());
        for env in a.iter() {
            assert!(
                env.map
                    .texels
                    .iter()
                    .all(|t| t.iter().all(|c| c.is_finite() && *c >= 0.0)),
                "{}",
                env.id
            );
        }
        // The sun makes the clear sky far brighter above than below; the room's lights are HDR.
        let max = |e: &Environment| e.map.texels.iter().map(|t| t[0]).fold(0.0, f32::max);
        assert!(max(a.get(0).unwrap()) > 1000.0);
        assert!(max(a.get(2).unwrap()) > 5.0);
    }

    /// The sun disk is the brightest texel; its row gives the elevation each sky was made with,
    /// and the lower the sun the redder its light.
    #[test]
    fn skies_put_the_sun_at_their_elevation_and_colour_low_suns() {
        let library = EnvironmentLibrary::procedural();
        let sun = |id: &str| {
            let env = library.iter().find(|e| e.id == id).unwrap();
            let (i, t) = env
                .map
                .texels
                .iter()
                .enumerate()
                .max_by(|a, b| a.1[1].total_cmp(&b.1[1]))
                .unwrap();
            let d = texel_direction(
                i % env.map.width,
                i / env.map.width,
                env.map.width,
                env.map.height,
            );
            (d[1].asin().to_degrees(), t[2] / t[0])
        };
        let mut previous_blue = f32::INFINITY;
        for (id, elevation) in [
            ("procedural/noon-sky-v1", 72.0),
            ("procedural/partly-cloudy-v1", 50.0),
            ("procedural/clear-sky-v1", 38.4),
            ("procedural/morning-sky-v1", 14.0),
            ("procedural/sunset-v1", 3.0),
        ] {
            let (found, blue_over_red) = sun(id);
            assert!(
                (found - elevation).abs() < 1.5,
                "{id}: sun at {found} degrees"
            );
            assert!(
                blue_over_red <= previous_blue,
                "{id}: blue/red {blue_over_red}"
            );
            previous_blue = blue_over_red;
        }
        assert!(previous_blue < 0.2, "the sunset sun is orange");
    }
}
