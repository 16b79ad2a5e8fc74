//! Outfits with geometry (`appearance.garments = "geometry"`): which top, bottom, hair style and
//! footwear a sample wears, how each is cut and of what fabric, drawn from the sample's stream
//! after everything the painted look draws, so `garments = "painted"` keeps its bytes.
//!
//! The painted outfit is kept and made to agree with the kinds (a jacket has long sleeves, boots
//! rise up the shin, a dress is one fabric): it still colours the skin under each garment, so a
//! gap between cloth and skin shows the same cloth, and its regions say where each garment sits.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use pdhuman_format::record::{FabricRecord, Garment, Outfit, WornGarment};
use pdhuman_recipe::WardrobeMix;
use pdhuman_render::srgb::srgb_to_linear;
use pdhuman_wardrobe::{
    BottomKind, Cut, FabricKind, GarmentMesh, Garments, HairCut, HairStyle, Named, PosedGarments,
    ShoeKind, TopKind, Wardrobe,
};

use crate::sample::Draw;

/// A draw's posed body as the renderer takes it: single-precision vertices in the camera frame
/// and their smooth normals, computed once on the drawing threads for the garments and the
/// renderer both.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraBody {
    pub vertices: Vec<[f32; 3]>,
    pub normals: Vec<[f32; 3]>,
}

impl CameraBody {
    /// The body of `draw`, whose mesh has `triangles`.
    pub fn of(draw: &Draw, triangles: &[[u32; 3]]) -> Self {
        let vertices: Vec<[f32; 3]> = draw
            .vertices_cam
            .iter()
            .map(|p| p.map(|c| c as f32))
            .collect();
        let mut normals = vec![[0.0; 3]; vertices.len()];
        pdhuman_render::vertex_normals(&vertices, triangles, &mut normals);
        CameraBody { vertices, normals }
    }

    /// The garments of `mesh` on this body, whose joints are `draw`'s.
    pub fn dress(&self, mesh: &GarmentMesh, wardrobe: &Wardrobe, draw: &Draw) -> PosedGarments {
        let joints = draw.joints_cam.map(|j| j.map(|c| c as f32));
        mesh.pose(wardrobe, &self.vertices, &self.normals, &joints)
    }
}

/// What a sample wears, as drawn.
#[derive(Debug, Clone, PartialEq)]
pub struct WardrobeLook {
    pub garments: Garments,
    pub top_fabric: Option<FabricKind>,
    pub bottom_fabric: Option<FabricKind>,
}

impl WardrobeLook {
    /// The record's `appearance.garments`: each garment's type, mean ease and fabric.
    pub fn worn(&self) -> Vec<WornGarment> {
        let mut worn = Vec::new();
        let record = |name: &str, cut: &Cut, fabric: Option<FabricKind>| WornGarment {
            kind: name.to_owned(),
            ease_m: f64::from(mean_ease(cut)),
            fabric: fabric.map_or("cotton", FabricKind::name).to_owned(),
        };
        if let Some((kind, cut)) = &self.garments.top {
            worn.push(record(kind.name(), cut, self.top_fabric));
        }
        if let Some((kind, cut)) = &self.garments.bottom {
            worn.push(record(kind.name(), cut, self.bottom_fabric));
        }
        worn
    }
}

/// How far a cut stands off the body on average: its ease, plus its flare, which grows with
/// the square of the way to the hem (a third of it on average).
pub fn mean_ease(cut: &Cut) -> f32 {
    cut.ease_m + cut.flare_m / 3.0
}

/// Draws the wardrobe of one sample from `mix`, and makes the painted `outfit` and `hair`
/// agree with it. `hair_drawn` is the painted hair as drawn, worn unless the style is bald.
/// Always takes the same count of random numbers.
pub fn draw_wardrobe(
    rng: &mut ChaCha8Rng,
    mix: &WardrobeMix,
    outfit: &mut Option<Outfit>,
    hair: &mut Option<Garment>,
    hair_drawn: &Garment,
) -> WardrobeLook {
    let top_kind = mix.tops.pick(rng.random());
    let bottom_kind = mix.bottoms.pick(rng.random());
    let style = mix.hair.pick(rng.random());
    let shoe_kind = mix.shoes.pick(rng.random());
    let u: [f64; 12] = std::array::from_fn(|_| rng.random());
    let lerp = |i: usize, range: [f64; 2]| (range[0] + (range[1] - range[0]) * u[i]) as f32;

    let top_fabric = match top_kind {
        TopKind::Jacket => {
            [FabricKind::Denim, FabricKind::Leather, FabricKind::Cotton][(u[0] * 3.0) as usize % 3]
        }
        TopKind::LongSleeve if u[0] < 0.5 => FabricKind::Knit,
        _ => FabricKind::Cotton,
    };
    let bottom_fabric = match bottom_kind {
        BottomKind::Jeans => FabricKind::Denim,
        BottomKind::Skirt if u[1] < 0.2 => FabricKind::Leather,
        BottomKind::Skirt if u[1] < 0.5 => FabricKind::Knit,
        BottomKind::Shorts if u[1] < 0.4 => FabricKind::Denim,
        BottomKind::Dress => top_fabric,
        _ => FabricKind::Cotton,
    };
    // (ease, flare, fold, thickness) ranges in metres.
    let top_cut = match top_kind {
        TopKind::TShirt => ([0.005, 0.02], [0.0, 0.01], [0.002, 0.006], [0.002, 0.003]),
        TopKind::LongSleeve => ([0.003, 0.015], [0.0, 0.01], [0.003, 0.007], [0.002, 0.003]),
        TopKind::LooseShirt => ([0.01, 0.025], [0.01, 0.03], [0.004, 0.01], [0.002, 0.003]),
        TopKind::Jacket => ([0.02, 0.04], [0.005, 0.02], [0.004, 0.008], [0.006, 0.01]),
    };
    let bottom_cut = match bottom_kind {
        BottomKind::Trousers => ([0.006, 0.018], [0.0, 0.012], [0.003, 0.008], [0.002, 0.004]),
        BottomKind::Jeans => ([0.004, 0.012], [0.0, 0.008], [0.003, 0.006], [0.003, 0.004]),
        BottomKind::Shorts => ([0.01, 0.025], [0.01, 0.03], [0.002, 0.005], [0.002, 0.004]),
        BottomKind::Skirt | BottomKind::Dress => {
            ([0.008, 0.02], [0.02, 0.08], [0.0, 0.0], [0.002, 0.004])
        }
    };
    let cut = |ranges: ([f64; 2], [f64; 2], [f64; 2], [f64; 2]), first: usize| Cut {
        ease_m: lerp(first, ranges.0),
        flare_m: lerp(first + 1, ranges.1),
        fold_m: lerp(first + 2, ranges.2),
        thickness_m: lerp(first + 3, ranges.3),
    };
    let (top_cut, bottom_cut) = (cut(top_cut, 2), cut(bottom_cut, 6));
    let dressed = outfit.is_some();
    if let Some(outfit) = outfit.as_mut() {
        fit_top(&mut outfit.top, top_kind, top_fabric, u[10], u[11]);
        fit_bottom(&mut outfit.bottom, bottom_kind, bottom_fabric, u[10], u[11]);
        if bottom_kind == BottomKind::Dress {
            outfit.bottom.fabric = outfit.top.fabric.clone();
        }
        fit_shoes(outfit, shoe_kind, hair_drawn, u[10]);
    }
    *hair = (style != HairStyle::Bald).then(|| hair_drawn.clone());
    let (volume, length) = match style {
        HairStyle::Short => ([0.008, 0.015], [0.0, 0.0]),
        HairStyle::Bob => ([0.015, 0.03], [-0.02, 0.04]),
        HairStyle::Long => ([0.012, 0.025], [0.15, 0.35]),
        HairStyle::Ponytail => ([0.006, 0.012], [0.15, 0.3]),
        HairStyle::Bun | HairStyle::Bald => ([0.006, 0.012], [0.0, 0.0]),
    };
    let shod = dressed && shoe_kind != ShoeKind::Barefoot;
    WardrobeLook {
        garments: Garments {
            top: dressed.then_some((top_kind, top_cut)),
            bottom: dressed.then_some((bottom_kind, bottom_cut)),
            hair: HairCut {
                style,
                volume_m: lerp(10, volume),
                length_m: lerp(11, length),
            },
            shoes: if shod { shoe_kind } else { ShoeKind::Barefoot },
            sole_m: lerp(0, [0.012, 0.028]),
        },
        top_fabric: dressed.then_some(top_fabric),
        bottom_fabric: dressed.then_some(bottom_fabric),
    }
}

fn set(garment: &mut Garment, key: &str, value: f64) {
    garment.region.insert(key.to_owned(), value);
}

/// Sleeves as the kind has them: a T-shirt's to the upper arm, the others' to the wrist.
fn fit_top(top: &mut Garment, kind: TopKind, fabric: FabricKind, u: f64, v: f64) {
    let (sleeve_end, kind_name) = match kind {
        TopKind::TShirt => (0.3 + 0.35 * u, "short_sleeve_top"),
        _ => (1.85 + 0.15 * u, "long_sleeve_top"),
    };
    top.kind = kind_name.to_owned();
    set(top, "sleeve_end", sleeve_end);
    if kind == TopKind::Jacket {
        // Jackets close higher at the neck and end lower.
        set(top, "neck_drop_m", 0.04 * v);
        set(top, "hem", 0.0);
    }
    dye(&mut top.fabric, fabric, v);
}

/// Hems as the kind has them (leg coordinate: 1 knee, 2 ankle).
fn fit_bottom(bottom: &mut Garment, kind: BottomKind, fabric: FabricKind, u: f64, v: f64) {
    let (hem, kind_name) = match kind {
        BottomKind::Trousers | BottomKind::Jeans => (1.85 + 0.12 * u, "trousers"),
        BottomKind::Shorts => (0.4 + 0.35 * u, "shorts"),
        BottomKind::Skirt => (0.45 + 0.85 * u, "skirt"),
        BottomKind::Dress => (0.6 + 0.6 * u, "skirt"),
    };
    bottom.kind = kind_name.to_owned();
    set(bottom, "hem", hem);
    dye(&mut bottom.fabric, fabric, v);
}

/// Shoes low or high as the kind has them, or none. Barefoot people keep no painted shoes.
fn fit_shoes(outfit: &mut Outfit, kind: ShoeKind, hair: &Garment, u: f64) {
    let top = match kind {
        ShoeKind::Barefoot => {
            outfit.shoes = None;
            return;
        }
        ShoeKind::Sneakers => 1.9 + 0.35 * u,
        ShoeKind::Boots => 1.35 + 0.3 * u,
    };
    let shoes = outfit.shoes.get_or_insert_with(|| Garment {
        kind: "shoes".into(),
        region: Default::default(),
        // A shoe of the hair's dark palette colour when the painted draw went barefoot.
        fabric: FabricRecord {
            pattern: "solid".into(),
            pattern_parameter: 0.0,
            period_m: 0.2,
            roughness: 0.5,
            ..hair.fabric.clone()
        },
    });
    set(shoes, "top", top);
    if kind == ShoeKind::Boots {
        shoes.fabric.roughness = 0.4 + 0.15 * u;
    }
}

/// Denim is blue and mottled, leather dark and smooth, knit a fine melange; cotton keeps the
/// drawn colour and pattern.
fn dye(fabric: &mut FabricRecord, kind: FabricKind, u: f64) {
    const DENIM: [[u8; 3]; 4] = [[59, 85, 120], [36, 46, 68], [122, 147, 176], [40, 40, 44]];
    const LEATHER: [[u8; 3]; 4] = [[22, 20, 20], [70, 42, 26], [125, 82, 50], [80, 24, 28]];
    let pick = |palette: &[[u8; 3]; 4]| palette[(u * 4.0) as usize % 4].map(srgb_to_linear);
    match kind {
        FabricKind::Cotton => {}
        FabricKind::Denim => {
            fabric.colour = pick(&DENIM);
            fabric.accent = fabric.colour.map(|c| c * 0.65);
            fabric.pattern = "noise".into();
            fabric.period_m = 0.05 + 0.05 * u;
            fabric.roughness = 0.85 + 0.1 * u;
        }
        FabricKind::Leather => {
            fabric.colour = pick(&LEATHER);
            fabric.accent = fabric.colour;
            fabric.pattern = "solid".into();
            fabric.pattern_parameter = 0.0;
            fabric.roughness = 0.35 + 0.15 * u;
        }
        FabricKind::Knit => {
            fabric.accent = fabric.colour.map(|c| c * 0.75);
            fabric.pattern = "noise".into();
            fabric.period_m = 0.02 + 0.03 * u;
            fabric.roughness = 0.9 + 0.08 * u;
        }
    }
    if fabric.pattern == "noise" && fabric.pattern_parameter == 0.0 {
        fabric.pattern_parameter = (u * 65_536.0).floor();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::appearance::{AppearanceSettings, draw_appearance};
    use crate::scene::{mesh_topology, wardrobe};
    use glam::{DMat3, DVec3, Vec3};
    use pdhuman_body::{BodyModel, NUM_BODY_JOINTS, SmplParams};
    use pdhuman_recipe::Recipe;
    use rand::SeedableRng;

    /// The SMPL-format test body (SMPL's vertex count, boxes for limbs) and its wardrobe.
    fn body() -> (BodyModel, Wardrobe) {
        let model =
            BodyModel::from_parts("smpl-format", pdhuman_testkit::smpl_format_body(10)).unwrap();
        let recipe = Recipe::from_str("name = \"w\"", "w.toml").unwrap();
        let topology = mesh_topology(&model);
        let wardrobe = wardrobe(&recipe, &model, &topology).unwrap().unwrap();
        (model, wardrobe)
    }

    /// The appearance of draw `seed` under the default wardrobe mix.
    fn look(seed: u64) -> crate::appearance::Appearance {
        let recipe = Recipe::from_str("name = \"w\"", "w.toml").unwrap();
        let settings = AppearanceSettings {
            environment_count: 1,
            background_count: 0,
            background_probability: 0.0,
            clothing: true,
            wardrobe: Some(&recipe.appearance.wardrobe),
        };
        draw_appearance(&mut ChaCha8Rng::seed_from_u64(seed), &settings)
    }

    /// The garments of `mesh` on the body posed by `params`.
    fn dressed(
        wardrobe: &Wardrobe,
        mesh: &GarmentMesh,
        model: &BodyModel,
        params: &SmplParams,
    ) -> PosedGarments {
        let body = model.forward(params).unwrap();
        let vertices: Vec<[f32; 3]> = body.vertices.iter().map(|p| p.map(|c| c as f32)).collect();
        let mut normals = vec![[0.0; 3]; vertices.len()];
        pdhuman_render::vertex_normals(&vertices, model.faces(), &mut normals);
        let joints = body.joints.map(|j| j.map(|c| c as f32));
        mesh.pose(wardrobe, &vertices, &normals, &joints)
    }

    fn rest() -> SmplParams {
        SmplParams {
            betas: vec![0.0; 10],
            global_orient: [0.0; 3],
            body_pose: [[0.0; 3]; NUM_BODY_JOINTS - 1],
            transl: [0.0; 3],
        }
    }

    #[test]
    fn every_kind_dresses_the_smpl_format_body() {
        let (_, wardrobe) = body();
        let mut seen = std::collections::BTreeSet::new();
        for seed in 0..200 {
            let a = look(seed);
            let (Some(painted), Some(w)) = (a.clothing(), &a.wardrobe) else {
                continue;
            };
            let mesh = wardrobe.dress(&painted, &w.garments);
            for piece in &mesh.pieces {
                seen.insert(piece.name);
                assert!(piece.vertices > 0, "seed {seed}: {piece:?}");
            }
            let top = w.garments.top.map(|t| t.0.name());
            assert_eq!(
                mesh.pieces.iter().any(|p| Some(p.name) == top),
                top.is_some(),
                "seed {seed}"
            );
        }
        for kind in TopKind::ALL
            .iter()
            .map(|k| k.name())
            .chain(BottomKind::ALL.iter().map(|k| k.name()))
            .chain([
                "sneakers", "boots", "short", "bob", "long", "ponytail", "bun",
            ])
        {
            assert!(seen.contains(kind), "{kind} never built; built: {seen:?}");
        }
    }

    /// Bound to the skin in local frames, garments move rigidly with a rigidly moved body: the
    /// posed mesh is the rest mesh under the same rotation and translation.
    #[test]
    fn garments_follow_a_rigid_motion_of_the_body_exactly() {
        let (model, wardrobe) = body();
        let a = look(7);
        let mesh = wardrobe.dress(&a.clothing().unwrap(), &a.wardrobe.unwrap().garments);
        let params = rest();
        let at_rest = dressed(&wardrobe, &mesh, &model, &params);
        let turned = SmplParams {
            global_orient: [0.3, -1.1, 0.4],
            transl: [0.5, -0.2, 2.0],
            ..params.clone()
        };
        let moved = dressed(&wardrobe, &mesh, &model, &turned);
        let r = DMat3::from_axis_angle(
            DVec3::new(0.3, -1.1, 0.4).normalize(),
            DVec3::new(0.3, -1.1, 0.4).length(),
        );
        let root = DVec3::from(model.forward(&params).unwrap().joints[0]);
        let mut worst = 0.0f64;
        for (p, q) in at_rest.positions.iter().zip(&moved.positions) {
            let expected =
                r * (Vec3::from(*p).as_dvec3() - root) + root + DVec3::new(0.5, -0.2, 2.0);
            worst = worst.max((expected - Vec3::from(*q).as_dvec3()).length());
        }
        assert!(
            worst < 2e-5,
            "largest departure from the rigid motion: {worst} m"
        );
    }

    /// Legs spread wide stretch a skirt between them but do not tear it: no edge of the skirt
    /// grows beyond a few times its rest length, where a skirt copied from the nearest leg
    /// would open a gap as wide as the legs are apart.
    #[test]
    fn a_skirt_stretches_between_spread_legs_without_tearing() {
        let (model, wardrobe) = body();
        let seed = (0..500)
            .find(|&s| {
                look(s)
                    .wardrobe
                    .is_some_and(|w| w.garments.bottom.is_some_and(|b| b.0 == BottomKind::Skirt))
            })
            .unwrap();
        let a = look(seed);
        let mesh = wardrobe.dress(&a.clothing().unwrap(), &a.wardrobe.unwrap().garments);
        let params = rest();
        let mut spread = params.clone();
        // Hips abducted 45 degrees each way about the body's forward axis.
        spread.body_pose[0] = [0.0, 0.0, 0.8];
        spread.body_pose[1] = [0.0, 0.0, -0.8];
        let after = dressed(&wardrobe, &mesh, &model, &spread);
        // The longest skirt edge against the gap between the knees, which a skirt torn between the
        // legs would show as one edge.
        let mut longest = 0.0f32;
        for t in mesh.triangles() {
            for k in 0..3 {
                let (a, b) = (t[k] as usize, t[(k + 1) % 3] as usize);
                if mesh.slots()[a] == pdhuman_wardrobe::SLOT_BOTTOM {
                    longest = longest.max(
                        Vec3::from(after.positions[a]).distance(Vec3::from(after.positions[b])),
                    );
                }
            }
        }
        let joints = model.forward(&spread).unwrap().joints;
        let knees = DVec3::from(joints[4]).distance(DVec3::from(joints[5])) as f32;
        assert!(
            longest < 0.25 * knees,
            "longest skirt edge {longest} m with the knees {knees} m apart"
        );
    }
}
