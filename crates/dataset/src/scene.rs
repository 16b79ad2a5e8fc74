//! What the renderer needs from the body model and the recipe: the static mesh, the skin albedo
//! and the environment maps.

use pdhuman_body::BodyModel;
use pdhuman_recipe::{Environments, Recipe};
use pdhuman_render::{AlbedoMask, EnvironmentError, EnvironmentLibrary, MeshTopology, SkinAlbedo};

/// The mesh as the renderer draws it: faces, per-corner UVs (zero when the model has none) and
/// each triangle's SMPL part.
pub fn mesh_topology(model: &BodyModel) -> MeshTopology {
    let faces = model.faces();
    let corner_uvs = match model.uvs() {
        Some(uvs) => uvs.ft.iter().map(|corner| corner.map(|t| uvs.vt[t as usize].map(|c| c as f32))).collect(),
        None => vec![[[0.0; 2]; 3]; faces.len()],
    };
    MeshTopology {
        vertex_count: model.num_vertices(),
        triangles: faces.to_vec(),
        corner_uvs,
        triangle_parts: model.triangle_parts(),
    }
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

/// The recipe's environment maps, loaded (and checked) before any sample is drawn.
pub fn environments(recipe: &Recipe) -> Result<EnvironmentLibrary, EnvironmentError> {
    match &recipe.appearance.environments {
        Environments::Procedural => Ok(EnvironmentLibrary::procedural()),
        Environments::Folder(folder) => EnvironmentLibrary::from_folder(&folder.resolved),
    }
}
