//! What the renderer needs from the body model and the recipe: the static mesh with its garment
//! coordinates, the skin albedo, the environment maps and the background photographs, and the
//! renderer itself, opened for the recipe's images.

use std::f64::consts::{PI, TAU};
use std::path::Path;

use pdhuman_assets::AssetError;
use pdhuman_body::{BodyModel, NUM_BODY_JOINTS};
use pdhuman_recipe::{Backgrounds, Environments, GarmentStyle, Recipe};
use pdhuman_render::{
    AlbedoMask, BackgroundError, BackgroundLibrary, EnvironmentError, EnvironmentLibrary,
    GarmentCorner, MeshTopology, RenderError, Renderer, SkinAlbedo,
};
use pdhuman_wardrobe::{RestBody, Wardrobe, WardrobeError};

/// The renderer for the recipe's images (size, antialiasing) of `model`, whose mesh is
/// `topology` ([`mesh_topology`]), in `environments`.
pub fn open_renderer(
    recipe: &Recipe,
    model: &BodyModel,
    topology: &MeshTopology,
    environments: &EnvironmentLibrary,
) -> Result<Renderer, RenderError> {
    Renderer::new(
        recipe.image.width,
        recipe.image.height,
        topology,
        &skin_albedo(model),
        environments,
        recipe.image.antialiasing,
    )
}

/// The wardrobe that dresses `model` (whose mesh is `topology`) in garments with geometry, when
/// the recipe asks for them (`appearance.garments = "geometry"`).
pub fn wardrobe(
    recipe: &Recipe,
    model: &BodyModel,
    topology: &MeshTopology,
) -> Result<Option<Wardrobe>, WardrobeError> {
    if recipe.appearance.garments != GarmentStyle::Geometry {
        return Ok(None);
    }
    let vertices: Vec<[f32; 3]> = model
        .v_template()
        .iter()
        .map(|p| p.map(|c| c as f32))
        .collect();
    let joints = model.template_joints().map(|j| j.map(|c| c as f32));
    Wardrobe::new(RestBody {
        vertices: &vertices,
        triangles: &topology.triangles,
        corners: &topology.corner_garments,
        joints: &joints,
        occlusion: &topology.vertex_occlusion,
        triangle_parts: &topology.triangle_parts,
        parents: model.parents(),
    })
    .map(Some)
}

/// The mesh as the renderer draws it: faces, per-corner UVs (zero when the model has none),
/// each triangle's SMPL part, its corners' garment coordinates and its vertices' ambient
/// occlusion.
pub fn mesh_topology(model: &BodyModel) -> MeshTopology {
    let faces = model.faces();
    let corner_uvs = match model.uvs() {
        Some(uvs) => uvs
            .ft
            .iter()
            .map(|corner| corner.map(|t| uvs.vt[t as usize].map(|c| c as f32)))
            .collect(),
        None => vec![[[0.0; 2]; 3]; faces.len()],
    };
    let triangle_parts = model.triangle_parts();
    MeshTopology {
        vertex_count: model.num_vertices(),
        triangles: faces.to_vec(),
        corner_uvs,
        corner_garments: garment_corners(model, &triangle_parts),
        triangle_parts,
        vertex_occlusion: crate::occlusion::rest_occlusion(model),
    }
}

/// Which garment rules a triangle follows, from its SMPL part (docs/CLOTHING.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GarmentZone {
    /// Pelvis, spine, collars, neck and head.
    Torso,
    /// Shoulder, elbow, wrist and hand parts of one side; `chain` holds those joints in order.
    Arm { chain: [usize; 4] },
    /// Hip, knee, ankle and foot parts of one side, `chain` likewise.
    Leg { chain: [usize; 4] },
}

/// SMPL's arm and leg joint chains (left, right), root to tip.
const ARM_CHAINS: [[usize; 4]; 2] = [[16, 18, 20, 22], [17, 19, 21, 23]];
const LEG_CHAINS: [[usize; 4]; 2] = [[1, 4, 7, 10], [2, 5, 8, 11]];
const PELVIS: usize = 0;
const NECK: usize = 12;

/// Nominal radii (metres) that turn the angle around the torso, a leg or an arm into a distance
/// on the cloth, so pattern periods are about the same size everywhere.
const TORSO_RADIUS_M: f64 = 0.15;
const LEG_RADIUS_M: f64 = 0.065;
const ARM_RADIUS_M: f64 = 0.045;

/// The zone of a triangle with SMPL part index `part` (1 + joint).
pub fn garment_zone(part: u8) -> GarmentZone {
    let joint = usize::from(part.saturating_sub(1));
    if let Some(&chain) = ARM_CHAINS.iter().find(|c| c.contains(&joint)) {
        GarmentZone::Arm { chain }
    } else if let Some(&chain) = LEG_CHAINS.iter().find(|c| c.contains(&joint)) {
        GarmentZone::Leg { chain }
    } else {
        GarmentZone::Torso
    }
}

/// Garment coordinates of every triangle corner, computed once per body model from its rest
/// (T-pose, zero-shape) template, its joints and each triangle's part, so they work for the
/// open body and for any SMPL-topology file. See docs/CLOTHING.md for the definitions.
pub fn garment_corners(model: &BodyModel, triangle_parts: &[u8]) -> Vec<[GarmentCorner; 3]> {
    let template = model.v_template();
    let joints = model.template_joints();
    let sole_y = template.iter().map(|p| p[1]).fold(f64::INFINITY, f64::min);
    let frame = BodyFrame { joints, sole_y };
    model
        .faces()
        .iter()
        .zip(triangle_parts)
        .map(|(face, &part)| {
            let zone = garment_zone(part);
            let corners = face.map(|v| template[v as usize]);
            let angles = unwrap_angles(corners.map(|p| frame.angle(zone, p)));
            std::array::from_fn(|c| frame.corner(zone, corners[c], angles[c]))
        })
        .collect()
}

/// The rest-pose landmarks the garment coordinates are measured from.
struct BodyFrame {
    joints: [[f64; 3]; NUM_BODY_JOINTS],
    /// Height of the lowest template vertex, the soles.
    sole_y: f64,
}

impl BodyFrame {
    fn corner(&self, zone: GarmentZone, p: [f64; 3], angle: f64) -> GarmentCorner {
        let [pelvis, neck] = [self.joints[PELVIS], self.joints[NECK]];
        let (arm, leg, around, along) = match zone {
            GarmentZone::Torso => (-1.0, -1.0, angle * TORSO_RADIUS_M, p[1]),
            GarmentZone::Leg { chain } => (
                -1.0,
                self.leg_coordinate(chain, p[1]),
                angle * LEG_RADIUS_M,
                p[1],
            ),
            GarmentZone::Arm { chain } => {
                let (coordinate, distance) = self.arm_coordinate(chain, p);
                (coordinate, -1.0, angle * ARM_RADIUS_M, -distance)
            }
        };
        GarmentCorner {
            pattern: [around as f32, along as f32],
            torso_height: ((p[1] - pelvis[1]) / (neck[1] - pelvis[1])) as f32,
            arm: arm as f32,
            leg: leg as f32,
            from_neck: [0, 1, 2].map(|k| (p[k] - neck[k]) as f32),
        }
    }

    /// Height-based: 0 at the hip joint, 1 at the knee, 2 at the ankle, 3 at the soles, linear
    /// in between (negative above the hip joint). Horizontal hems, as trousers hang.
    fn leg_coordinate(&self, chain: [usize; 4], y: f64) -> f64 {
        let [hip, knee, ankle] = [chain[0], chain[1], chain[2]].map(|j| self.joints[j][1]);
        let levels = [hip, knee, ankle, self.sole_y];
        let segment = if y >= knee {
            0
        } else if y >= ankle {
            1
        } else {
            2
        };
        let (top, bottom) = (levels[segment], levels[segment + 1]);
        segment as f64 + (top - y) / (top - bottom).max(1e-9)
    }

    /// Projection onto the shoulder-elbow-wrist-hand polyline: (segment index + fraction, so 0
    /// shoulder, 1 elbow, 2 wrist, 3 hand joint; distance along the arm from the shoulder in
    /// metres). Points medial of the shoulder get negative values, fingers values above 3.
    fn arm_coordinate(&self, chain: [usize; 4], p: [f64; 3]) -> (f64, f64) {
        let mut best = (f64::INFINITY, 0.0, 0.0);
        let mut start_distance = 0.0;
        for segment in 0..3 {
            let (a, b) = (self.joints[chain[segment]], self.joints[chain[segment + 1]]);
            let axis = sub(b, a);
            let length_sq = dot(axis, axis).max(1e-12);
            let raw = dot(sub(p, a), axis) / length_sq;
            let lo = if segment == 0 { f64::NEG_INFINITY } else { 0.0 };
            let hi = if segment == 2 { f64::INFINITY } else { 1.0 };
            let t = raw.clamp(lo, hi);
            let offset = sub(p, [0, 1, 2].map(|k| a[k] + t * axis[k]));
            let distance = dot(offset, offset);
            if distance < best.0 {
                best = (
                    distance,
                    segment as f64 + t,
                    start_distance + t * length_sq.sqrt(),
                );
            }
            start_distance += length_sq.sqrt();
        }
        (best.1, best.2)
    }

    /// Angle (radians, 0 at the front or top, +-pi at the seam) of `p` around its zone's axis:
    /// the vertical through the pelvis and neck for the torso, the hip-ankle line for a leg
    /// (seam at the back), the shoulder-wrist line for an arm (seam underneath).
    fn angle(&self, zone: GarmentZone, p: [f64; 3]) -> f64 {
        match zone {
            GarmentZone::Torso => {
                let centre = [0, 2].map(|k| (self.joints[PELVIS][k] + self.joints[NECK][k]) / 2.0);
                (p[0] - centre[0]).atan2(p[2] - centre[1])
            }
            GarmentZone::Leg { chain } => {
                let (hip, ankle) = (self.joints[chain[0]], self.joints[chain[2]]);
                let t = ((hip[1] - p[1]) / (hip[1] - ankle[1])).clamp(0.0, 1.0);
                let axis = [0, 2].map(|k| hip[k] + t * (ankle[k] - hip[k]));
                (p[0] - axis[0]).atan2(p[2] - axis[1])
            }
            GarmentZone::Arm { chain } => {
                let (shoulder, wrist) = (self.joints[chain[0]], self.joints[chain[2]]);
                let direction = normalise(sub(wrist, shoulder));
                let r = sub(p, shoulder);
                let radial = sub(r, direction.map(|d| d * dot(r, direction)));
                let up = normalise(sub([0.0, 1.0, 0.0], direction.map(|d| d * direction[1])));
                let side = cross(direction, up);
                dot(radial, side).atan2(dot(radial, up))
            }
        }
    }
}

/// A triangle's corner angles made consistent across the +-pi seam: when they span more than
/// half a turn, the negative ones go round once more, so the pattern does not squeeze a whole
/// turn into one triangle.
fn unwrap_angles(angles: [f64; 3]) -> [f64; 3] {
    let max = angles.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let min = angles.iter().copied().fold(f64::INFINITY, f64::min);
    if max - min > PI {
        angles.map(|a| if a < 0.0 { a + TAU } else { a })
    } else {
        angles
    }
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn normalise(a: [f64; 3]) -> [f64; 3] {
    let length = dot(a, a).sqrt().max(1e-12);
    a.map(|c| c / length)
}

/// How each of the open body's MakeHuman skin masks (`tex_<name>` in the model file) tints the
/// skin tone: lips redder and darker, nails a little pinker, eyelids and ears a little darker.
pub const MASK_TINTS: [(&str, [f32; 3]); 7] = [
    ("lips", [0.78, 0.45, 0.45]),
    ("fingernails", [1.0, 0.95, 0.95]),
    ("toenails", [1.0, 0.95, 0.95]),
    ("eyelids", [0.88, 0.8, 0.8]),
    ("ears", [0.95, 0.88, 0.86]),
    ("aureolae", [0.8, 0.6, 0.58]),
    ("face", [1.0, 0.97, 0.96]),
];

/// The skin albedo from the model's mask textures (none for a user's SMPL file: a plain tone).
pub fn skin_albedo(model: &BodyModel) -> SkinAlbedo {
    let masks = MASK_TINTS
        .iter()
        .filter_map(|&(name, tint)| {
            let mask = model.extra(&format!("tex_{name}"))?;
            Some(AlbedoMask {
                name: name.to_string(),
                width: mask.width as u32,
                height: mask.height as u32,
                coverage: mask.data.clone(),
                tint,
            })
        })
        .collect();
    SkinAlbedo { masks }
}

/// Why the recipe's environments or backgrounds could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    #[error(transparent)]
    Environment(#[from] EnvironmentError),
    #[error(transparent)]
    Background(#[from] BackgroundError),
    #[error(transparent)]
    Asset(#[from] AssetError),
}

/// The recipe's environments and photographs, and a note for the user when
/// `environments = "default"` fell back to the procedural set.
pub struct SceneEnvironments {
    pub library: EnvironmentLibrary,
    pub fallback_note: Option<String>,
}

/// The recipe's environment maps and background photographs, loaded (and checked) before any
/// sample is drawn. `"default"` means PolyHaven's CC0 set from `cache_dir` when it is installed
/// (an altered copy is an error), else the procedural set.
pub fn environments(recipe: &Recipe, cache_dir: &Path) -> Result<SceneEnvironments, SceneError> {
    let mut fallback_note = None;
    let library = match &recipe.appearance.environments {
        Environments::Default => {
            let set = pdhuman_assets::polyhaven_blender_data();
            match pdhuman_assets::installed(&set, cache_dir)? {
                Some(folder) => {
                    let maps: Vec<_> = set
                        .files
                        .iter()
                        .filter(|f| f.name.ends_with(".exr"))
                        .map(|f| folder.join(&f.name))
                        .collect();
                    EnvironmentLibrary::from_files_as(&maps, &set.name)?
                }
                None => {
                    fallback_note = Some(format!(
                        "note: appearance.environments = \"default\" uses the procedural \
                         environments: PolyHaven's CC0 maps are not installed in {}; run \
                         `pdhuman assets fetch` for photographic lighting",
                        set.install_dir(cache_dir).display()
                    ));
                    EnvironmentLibrary::procedural()
                }
            }
        }
        Environments::Procedural => EnvironmentLibrary::procedural(),
        Environments::Folder(folder) => EnvironmentLibrary::from_folder(&folder.resolved)?,
    };
    let backgrounds = match &recipe.appearance.backgrounds {
        Backgrounds::None => BackgroundLibrary::default(),
        Backgrounds::Folder(folder) => BackgroundLibrary::from_folder(&folder.resolved)?,
        Backgrounds::Files(files) => BackgroundLibrary::from_files(
            &files.iter().map(|f| f.resolved.clone()).collect::<Vec<_>>(),
        )?,
    };
    Ok(SceneEnvironments {
        library: library.with_backgrounds(backgrounds),
        fallback_note,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rest joints of the open body (metres, rounded): pelvis at the origin, T-pose.
    const JOINTS: [[f64; 3]; NUM_BODY_JOINTS] = [
        [0.0, 0.0, 0.0],
        [0.114, -0.011, -0.008],
        [-0.114, -0.011, -0.008],
        [0.0, 0.082, -0.038],
        [0.145, -0.388, 0.018],
        [-0.145, -0.388, 0.018],
        [0.0, 0.233, -0.028],
        [0.19, -0.819, -0.015],
        [-0.19, -0.819, -0.015],
        [0.0, 0.357, -0.048],
        [0.206, -0.869, 0.129],
        [-0.206, -0.869, 0.129],
        [0.0, 0.541, -0.019],
        [0.023, 0.466, -0.001],
        [-0.023, 0.466, -0.001],
        [0.0, 0.638, 0.015],
        [0.175, 0.444, -0.004],
        [-0.175, 0.444, -0.004],
        [0.433, 0.444, -0.004],
        [-0.433, 0.444, -0.004],
        [0.663, 0.444, -0.004],
        [-0.663, 0.444, -0.004],
        [0.769, 0.444, -0.004],
        [-0.769, 0.444, -0.004],
    ];
    const SOLE_Y: f64 = -0.9;

    /// A model whose first 24 vertices sit on the joints (and regress them), followed by one
    /// triangle per probe, each skinned wholly to the probe's joint so its part is that joint.
    fn probe_model(probes: &[(usize, [[f64; 3]; 3])]) -> BodyModel {
        let mut parts = pdhuman_testkit::marker_parts(&JOINTS, 1, false);
        // A sole vertex, so the lowest template point is at SOLE_Y.
        pdhuman_testkit::add_vertex(&mut parts, [0.19, SOLE_Y, 0.05], &[(7, 1.0)]);
        for &(joint, corners) in probes {
            let first = parts.v_template.len() as u32;
            for c in corners {
                pdhuman_testkit::add_vertex(&mut parts, c, &[(joint, 1.0)]);
            }
            parts.faces.push([first, first + 1, first + 2]);
        }
        BodyModel::from_parts("probe body", parts).unwrap()
    }

    /// A small triangle around `p` (1 mm), so all three corners measure about the same.
    fn around(p: [f64; 3]) -> [[f64; 3]; 3] {
        [p, [p[0] + 0.001, p[1], p[2]], [p[0], p[1] + 0.001, p[2]]]
    }

    fn corners(probes: &[(usize, [[f64; 3]; 3])]) -> Vec<[GarmentCorner; 3]> {
        let model = probe_model(probes);
        mesh_topology(&model).corner_garments
    }

    fn close(a: f32, b: f64) -> bool {
        (f64::from(a) - b).abs() < 1e-4
    }

    #[test]
    fn zones_follow_the_smpl_part_chains() {
        assert_eq!(
            garment_zone(1 + 18),
            GarmentZone::Arm {
                chain: [16, 18, 20, 22]
            }
        );
        assert_eq!(
            garment_zone(1 + 23),
            GarmentZone::Arm {
                chain: [17, 19, 21, 23]
            }
        );
        assert_eq!(
            garment_zone(1 + 4),
            GarmentZone::Leg {
                chain: [1, 4, 7, 10]
            }
        );
        assert_eq!(
            garment_zone(1 + 11),
            GarmentZone::Leg {
                chain: [2, 5, 8, 11]
            }
        );
        for joint in [0, 3, 6, 9, 12, 13, 14, 15] {
            assert_eq!(
                garment_zone(1 + joint as u8),
                GarmentZone::Torso,
                "joint {joint}"
            );
        }
    }

    #[test]
    fn arm_coordinates_measure_along_the_bones() {
        let mid_upper = [0.304, 0.47, 0.0]; // halfway shoulder-elbow, 2.6 cm above the bone
        let elbow = [0.433, 0.444, 0.03];
        let three_quarter_forearm = [0.6055, 0.42, 0.0];
        let fingers = [0.85, 0.444, 0.0];
        let medial = [0.15, 0.46, 0.0]; // deltoid, inside the shoulder joint
        let c = corners(&[
            (16, around(mid_upper)),
            (18, around(elbow)),
            (18, around(three_quarter_forearm)),
            (22, around(fingers)),
            (16, around(medial)),
        ]);
        let arm = |t: usize| c[t][0].arm;
        assert!(close(arm(0), 0.5), "{}", arm(0));
        assert!(close(arm(1), 1.0), "{}", arm(1));
        assert!(close(arm(2), 1.75), "{}", arm(2));
        assert!(close(arm(3), 3.0 + 0.081 / 0.106), "{}", arm(3));
        assert!(arm(4) < 0.0 && arm(4) > -0.2, "{}", arm(4));
        // Along-arm pattern distance, metres from the shoulder, negated.
        assert!(close(c[1][0].pattern[1], -0.258), "{}", c[1][0].pattern[1]);
        for t in 0..5 {
            assert_eq!(c[t][0].leg, -1.0);
        }
    }

    #[test]
    fn leg_coordinates_follow_height_and_torso_height_runs_pelvis_to_neck() {
        let thigh = [0.13, -0.1995, 0.05]; // half-way hip-knee by height
        let knee = [0.15, -0.388, 0.06];
        let ankle = [0.19, -0.819, -0.06];
        let sole = [0.2, -0.8595, 0.1]; // half-way ankle-sole
        let c = corners(&[
            (1, around(thigh)),
            (4, around(knee)),
            (7, around(ankle)),
            (10, around(sole)),
        ]);
        for (t, expected) in [0.5, 1.0, 2.0, 2.5].iter().enumerate() {
            assert!(close(c[t][0].leg, *expected), "probe {t}: {}", c[t][0].leg);
            assert_eq!(c[t][0].arm, -1.0);
        }
        let chest = [0.05, 0.4058, 0.1]; // 3/4 of pelvis-neck
        let neck_front = [0.0, 0.5, 0.05];
        let c = corners(&[(6, around(chest)), (12, around(neck_front))]);
        assert!(
            close(c[0][0].torso_height, 0.75),
            "{}",
            c[0][0].torso_height
        );
        assert_eq!((c[0][0].arm, c[0][0].leg), (-1.0, -1.0));
        let q = c[1][0].from_neck;
        assert!(
            close(q[0], 0.0) && close(q[1], -0.041) && close(q[2], 0.069),
            "{q:?}"
        );
    }

    #[test]
    fn pattern_angles_start_at_the_front_and_unwrap_across_the_back_seam() {
        let centre_z = -0.0095; // between the pelvis and neck joints
        let front = [0.0, 0.3, 0.12];
        let side = [0.15, 0.3, centre_z];
        // One triangle straddling the back seam (x changes sign behind the body).
        let seam = [[0.01, 0.3, -0.12], [-0.01, 0.3, -0.12], [0.0, 0.31, -0.12]];
        let c = corners(&[(6, around(front)), (6, around(side)), (6, seam)]);
        assert!(close(c[0][0].pattern[0], 0.0));
        assert!(
            close(
                c[1][0].pattern[0],
                std::f64::consts::FRAC_PI_2 * TORSO_RADIUS_M
            ),
            "{}",
            c[1][0].pattern[0]
        );
        let around_seam: Vec<f32> = c[2].iter().map(|g| g.pattern[0]).collect();
        let spread = around_seam.iter().fold(f32::MIN, |a, &b| a.max(b))
            - around_seam.iter().fold(f32::MAX, |a, &b| a.min(b));
        // 2 cm of chord at 11 cm from the axis: 0.18 rad, 2.7 cm at the nominal radius (not a
        // whole turn, 0.94 m, as it would be without unwrapping).
        assert!(
            (spread - 0.0271).abs() < 0.001,
            "seam triangle spans {spread} m of cloth: {around_seam:?}"
        );
        assert!(
            around_seam.iter().all(|&u| u > 0.4),
            "unwrapped past +pi: {around_seam:?}"
        );
        // Along is the rest height on the torso.
        assert!(close(c[0][0].pattern[1], 0.3));
    }
}
