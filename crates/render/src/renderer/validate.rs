//! Checks of everything a caller hands the renderer, before any of it reaches the GPU: errors
//! name the field, what was expected and what was found.

use crate::{FrameInput, GarmentGeometry, MeshTopology, RenderError, Result, SkinAlbedo, clothing};

pub(super) fn validate_mesh(mesh: &MeshTopology) -> Result<()> {
    let invalid = |field, expected: String, found: String| {
        Err(RenderError::InvalidMesh {
            field,
            expected,
            found,
        })
    };
    if mesh.triangles.is_empty() {
        return invalid("triangles", "at least one triangle".into(), "none".into());
    }
    if let Some((t, tri)) = mesh
        .triangles
        .iter()
        .enumerate()
        .find(|(_, t)| t.iter().any(|&v| v as usize >= mesh.vertex_count))
    {
        return invalid(
            "triangles",
            format!("vertex indices < vertex_count {}", mesh.vertex_count),
            format!("triangle {t} = {tri:?}"),
        );
    }
    if mesh.corner_uvs.len() != mesh.triangles.len() {
        return invalid(
            "corner_uvs",
            format!("{} entries (one per triangle)", mesh.triangles.len()),
            mesh.corner_uvs.len().to_string(),
        );
    }
    if let Some(t) = mesh
        .corner_uvs
        .iter()
        .position(|c| c.iter().flatten().any(|x| !x.is_finite()))
    {
        return invalid(
            "corner_uvs",
            "finite U and V".into(),
            format!("triangle {t} = {:?}", mesh.corner_uvs[t]),
        );
    }
    if mesh.triangle_parts.len() != mesh.triangles.len() {
        return invalid(
            "triangle_parts",
            format!("{} entries (one per triangle)", mesh.triangles.len()),
            mesh.triangle_parts.len().to_string(),
        );
    }
    if !mesh.corner_garments.is_empty() && mesh.corner_garments.len() != mesh.triangles.len() {
        return invalid(
            "corner_garments",
            format!(
                "none or {} entries (one per triangle)",
                mesh.triangles.len()
            ),
            mesh.corner_garments.len().to_string(),
        );
    }
    if !mesh.vertex_occlusion.is_empty() && mesh.vertex_occlusion.len() != mesh.vertex_count {
        return invalid(
            "vertex_occlusion",
            format!("none or {} entries (one per vertex)", mesh.vertex_count),
            mesh.vertex_occlusion.len().to_string(),
        );
    }
    if let Some(v) = mesh
        .vertex_occlusion
        .iter()
        .position(|o| !(0.0..=1.0).contains(o))
    {
        return invalid(
            "vertex_occlusion",
            "values in [0, 1]".into(),
            format!("vertex {v} = {}", mesh.vertex_occlusion[v]),
        );
    }
    if let Some(t) = mesh.corner_garments.iter().position(|c| {
        c.iter()
            .flat_map(|g| {
                g.pattern
                    .iter()
                    .chain(&g.from_neck)
                    .chain([&g.torso_height, &g.arm, &g.leg])
            })
            .any(|x| !x.is_finite())
    }) {
        return invalid(
            "corner_garments",
            "finite coordinates".into(),
            format!("triangle {t} = {:?}", mesh.corner_garments[t]),
        );
    }
    if let Some(t) = mesh
        .triangle_parts
        .iter()
        .position(|p| !(1..=24).contains(p))
    {
        return invalid(
            "triangle_parts",
            "part indices in 1..=24".into(),
            format!("triangle {t} = {}", mesh.triangle_parts[t]),
        );
    }
    Ok(())
}

/// Checks each skin albedo mask's size, coverage length and tint.
pub(super) fn validate_masks(skin: &SkinAlbedo) -> Result<()> {
    for mask in &skin.masks {
        let invalid = |field, expected: &str, found: String| RenderError::InvalidMask {
            mask: mask.name.clone(),
            field,
            expected: expected.into(),
            found,
        };
        if mask.width == 0 || mask.height == 0 {
            return Err(invalid(
                "size",
                "non-zero width and height",
                format!("{}x{}", mask.width, mask.height),
            ));
        }
        let expected_len = mask.width as usize * mask.height as usize;
        if mask.coverage.len() != expected_len {
            return Err(invalid(
                "coverage",
                &format!("{expected_len} bytes (width * height)"),
                mask.coverage.len().to_string(),
            ));
        }
        if mask.tint.iter().any(|c| !(0.0..=1.0).contains(c)) {
            return Err(invalid(
                "tint",
                "components in [0, 1]",
                format!("{:?}", mask.tint),
            ));
        }
    }
    Ok(())
}

/// Checks the frame's clothing, backplate and light tint against what the renderer holds.
/// `backplate` is the image size when the renderer can show backplates.
pub(super) fn validate_materials(
    frame: &FrameInput,
    dressable: bool,
    backplate: Option<(u32, u32)>,
) -> Result<()> {
    let invalid = |field, expected: String, found: String| {
        Err(RenderError::InvalidFrame {
            field,
            expected,
            found,
        })
    };
    if let Some(clothing) = frame.clothing {
        if !dressable {
            return invalid(
                "clothing",
                "none: the mesh has no garment coordinates".into(),
                "an outfit".into(),
            );
        }
        for (slot, (_, fabric)) in ["top", "bottom", "shoes", "hair"]
            .iter()
            .zip(clothing.clothing().slots())
            .filter_map(|(n, s)| Some((n, s?)))
        {
            if let Err((field, expected, found)) = clothing::validate_fabric(fabric) {
                return invalid(
                    "clothing",
                    format!("{slot} fabric {field}: {expected}"),
                    found,
                );
            }
        }
    }
    if let Some(garments) = &frame.garments {
        validate_garments(garments, frame.clothing.map(|c| c.clothing()))?;
    }
    if let Some(plate) = frame.backplate {
        let Some((width, height)) = backplate else {
            return invalid(
                "backplate",
                "none: the environment library has no backgrounds".into(),
                format!("a {}x{} plate", plate.width, plate.height),
            );
        };
        let bytes = plate.width as usize * plate.height as usize * 4;
        if (plate.width, plate.height) != (width, height) || plate.rgba.len() != bytes {
            return invalid(
                "backplate",
                format!("{width}x{height} RGBA8 (the image size)"),
                format!(
                    "{}x{} with {} bytes",
                    plate.width,
                    plate.height,
                    plate.rgba.len()
                ),
            );
        }
    }
    if frame
        .light_tint
        .iter()
        .any(|c| !(c.is_finite() && *c >= 0.0))
    {
        return invalid(
            "light_tint",
            "finite linear RGB factors >= 0".into(),
            format!("{:?}", frame.light_tint),
        );
    }
    Ok(())
}

pub(super) fn validate_frame(
    frame: &FrameInput,
    vertex_count: usize,
    environment_count: usize,
) -> Result<()> {
    let invalid = |field, expected: &str, found: String| {
        Err(RenderError::InvalidFrame {
            field,
            expected: expected.into(),
            found,
        })
    };
    let given = [Some(frame.vertices_cam), frame.normals_cam];
    for (field, values) in ["vertices_cam", "normals_cam"].into_iter().zip(given) {
        let Some(values) = values else { continue };
        if values.len() != vertex_count {
            return invalid(
                field,
                &format!("{vertex_count} vertices (the topology's vertex_count)"),
                values.len().to_string(),
            );
        }
        if let Some(i) = values.iter().position(|v| v.iter().any(|c| !c.is_finite())) {
            return invalid(
                field,
                "finite coordinates",
                format!("vertex {i} = {:?}", values[i]),
            );
        }
    }
    for (field, value) in [("fx", frame.fx), ("fy", frame.fy)] {
        if !(value.is_finite() && value > 0.0) {
            return invalid(field, "a finite focal length > 0 pixels", value.to_string());
        }
    }
    for (field, value) in [
        ("cx", frame.cx),
        ("cy", frame.cy),
        ("environment_rotation_deg", frame.environment_rotation_deg),
    ] {
        if !value.is_finite() {
            return invalid(field, "a finite number", value.to_string());
        }
    }
    let r = frame.camera_to_world;
    let orthonormal = (0..3).all(|i| {
        (0..3).all(|j| {
            let d: f32 = (0..3).map(|k| r[k][i] * r[k][j]).sum();
            (d - if i == j { 1.0 } else { 0.0 }).abs() < 1e-3
        })
    });
    if !orthonormal {
        return invalid(
            "camera_to_world",
            "a rotation matrix (orthonormal)",
            format!("{r:?}"),
        );
    }
    if frame.environment >= environment_count {
        return invalid(
            "environment",
            &format!("an index < {environment_count} (the library's size)"),
            frame.environment.to_string(),
        );
    }
    if !(frame.exposure.is_finite() && frame.exposure > 0.0) {
        return invalid(
            "exposure",
            "a finite factor > 0",
            frame.exposure.to_string(),
        );
    }
    if frame.skin_tone.iter().any(|c| !(0.0..=1.0).contains(c)) {
        return invalid(
            "skin_tone",
            "linear RGB components in [0, 1]",
            format!("{:?}", frame.skin_tone),
        );
    }
    if !(0.0..=1.0).contains(&frame.roughness) {
        return invalid(
            "roughness",
            "a value in [0, 1]",
            frame.roughness.to_string(),
        );
    }
    Ok(())
}

/// A frame's garment meshes: one entry per vertex in every attribute, triangles on those
/// vertices, finite positions, and only slots the frame's clothing fills (the slot's fabric
/// and tile come from it).
fn validate_garments(g: &GarmentGeometry, clothing: Option<&clothing::Clothing>) -> Result<()> {
    let invalid = |field, expected: String, found: String| {
        Err(RenderError::InvalidFrame {
            field,
            expected,
            found,
        })
    };
    let n = g.positions.len();
    for (field, len) in [
        ("garments.normals", g.normals.len()),
        ("garments.pattern", g.pattern.len()),
        ("garments.slots", g.slots.len()),
        ("garments.occlusion", g.occlusion.len()),
    ] {
        if len != n {
            return invalid(
                field,
                format!("{n} entries (one per garment vertex)"),
                len.to_string(),
            );
        }
    }
    if let Some((t, tri)) = g
        .triangles
        .iter()
        .enumerate()
        .find(|(_, t)| t.iter().any(|&v| v as usize >= n))
    {
        return invalid(
            "garments.triangles",
            format!("vertex indices < {n}"),
            format!("triangle {t} = {tri:?}"),
        );
    }
    for (field, values) in [
        ("garments.positions", g.positions),
        ("garments.normals", g.normals),
    ] {
        if let Some(i) = values.iter().position(|p| p.iter().any(|c| !c.is_finite())) {
            return invalid(
                field,
                "finite values".into(),
                format!("entry {i} = {:?}", values[i]),
            );
        }
    }
    let worn = clothing.map_or([false; clothing::GARMENT_SLOTS], |c| {
        c.slots().map(|s| s.is_some())
    });
    if let Some(&slot) = g
        .slots
        .iter()
        .find(|&&s| !worn.get(usize::from(s)).copied().unwrap_or(false))
    {
        return invalid(
            "garments.slots",
            "slots whose garment the frame's clothing fills".into(),
            format!("slot {slot}"),
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn garment_validation_names_the_field_and_the_entry() {
        let positions = [[0.0, 0.0, 1.0]; 3];
        let normals = [[0.0, 0.0, -1.0]; 3];
        let mut broken = normals;
        broken[1][2] = f32::NAN;
        let triangles = [[0, 1, 2]];
        let hair = clothing::Hair {
            hairline_m: 0.1,
            fabric: clothing::Fabric {
                base: [0.1; 3],
                accent: [0.1; 3],
                pattern: clothing::Pattern::Solid,
                period_m: 0.1,
                roughness: 0.5,
            },
        };
        let worn = clothing::Clothing {
            hair: Some(hair),
            ..Default::default()
        };
        let check = |g: &GarmentGeometry| match validate_garments(g, Some(&worn)) {
            Err(RenderError::InvalidFrame { field, found, .. }) => format!("{field}: {found}"),
            other => format!("{other:?}"),
        };
        let good = GarmentGeometry {
            positions: &positions,
            normals: &normals,
            pattern: &[[0.0; 2]; 3],
            slots: &[3; 3],
            occlusion: &[1.0; 3],
            triangles: &triangles,
        };
        assert_eq!(check(&good), "Ok(())");
        assert_eq!(
            check(&GarmentGeometry {
                occlusion: &[1.0; 2],
                ..good
            }),
            "garments.occlusion: 2"
        );
        assert_eq!(
            check(&GarmentGeometry {
                triangles: &[[0, 1, 3]],
                ..good
            }),
            "garments.triangles: triangle 0 = [0, 1, 3]"
        );
        // Slot 0 (the top) is not worn.
        assert_eq!(
            check(&GarmentGeometry {
                slots: &[3, 0, 3],
                ..good
            }),
            "garments.slots: slot 0"
        );
        let bad = GarmentGeometry {
            normals: &broken,
            ..good
        };
        assert_eq!(check(&bad), "garments.normals: entry 1 = [0.0, 0.0, NaN]");
    }

    #[test]
    fn mesh_validation_names_the_field() {
        let mesh = MeshTopology {
            vertex_count: 3,
            triangles: vec![[0, 1, 2]],
            corner_uvs: vec![[[0.0; 2]; 3]],
            triangle_parts: vec![25],
            corner_garments: Vec::new(),
            vertex_occlusion: Vec::new(),
        };
        let err = validate_mesh(&mesh).unwrap_err().to_string();
        assert!(
            err.contains("triangle_parts") && err.contains("25"),
            "{err}"
        );
        let mesh = MeshTopology {
            triangles: vec![[0, 1, 3]],
            triangle_parts: vec![1],
            ..mesh
        };
        let err = validate_mesh(&mesh).unwrap_err().to_string();
        assert!(
            err.contains("vertex_count 3") && err.contains("[0, 1, 3]"),
            "{err}"
        );
        let occluded = |vertex_occlusion: Vec<f32>| {
            let mesh = MeshTopology {
                triangles: vec![[0, 1, 2]],
                triangle_parts: vec![1],
                vertex_occlusion,
                ..mesh.clone()
            };
            validate_mesh(&mesh).unwrap_err().to_string()
        };
        let err = occluded(vec![1.0; 2]);
        assert!(
            err.contains("vertex_occlusion") && err.contains("3 entries"),
            "{err}"
        );
        let err = occluded(vec![1.0, f32::NAN, 0.5]);
        assert!(
            err.contains("vertex_occlusion") && err.contains("vertex 1"),
            "{err}"
        );
    }
}
