//! The MakeHuman base mesh (`mpfb2/3dobjs/base.obj`): positions, UVs and quad faces per group.
//!
//! Only what that file uses is accepted: `v`, `vt`, `g`, `f v/vt` with four corners, `s` and comments.
//! Floats are parsed with Rust's correctly rounded parser, which agrees bit for bit with Python's
//! `float()`, so the positions equal the numpy spec's before the world transform.

use std::collections::BTreeMap;

/// The faces of one OBJ group: corner vertex indices and corner UV indices (0-based).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct QuadGroup {
    pub faces: Vec<[u32; 4]>,
    pub uv_faces: Vec<[u32; 4]>,
}

/// The parsed base mesh, in the file's own units and axes (decimetres, Y up).
#[derive(Clone, Debug, PartialEq)]
pub struct BaseObj {
    pub positions: Vec<[f64; 3]>,
    pub uvs: Vec<[f64; 2]>,
    pub groups: BTreeMap<String, QuadGroup>,
}

/// What went wrong on which (1-based) line; the caller adds the file and member.
#[derive(Debug, Clone, PartialEq)]
pub struct ObjError {
    pub line: usize,
    pub expected: &'static str,
    pub found: String,
}

/// Faces that come before any `g` line belong here, as in the numpy spec.
const UNNAMED_GROUP: &str = "noname";

pub fn parse_obj(text: &str) -> Result<BaseObj, ObjError> {
    let mut obj = BaseObj {
        positions: Vec::new(),
        uvs: Vec::new(),
        groups: BTreeMap::new(),
    };
    let mut current = UNNAMED_GROUP.to_string();
    for (index, line) in text.lines().enumerate() {
        let fail = |expected, found: &str| ObjError {
            line: index + 1,
            expected,
            found: found.to_string(),
        };
        let mut fields = line.split_ascii_whitespace();
        let Some(keyword) = fields.next() else {
            continue;
        };
        match keyword {
            "v" => obj
                .positions
                .push(parse_floats::<3>(&mut fields).ok_or_else(|| fail("v x y z", line))?),
            "vt" => obj
                .uvs
                .push(parse_floats::<2>(&mut fields).ok_or_else(|| fail("vt u v", line))?),
            "g" => {
                current = fields
                    .next()
                    .ok_or_else(|| fail("g <name>", line))?
                    .to_string();
                obj.groups.entry(current.clone()).or_default();
            }
            "f" => {
                let mut face = [0u32; 4];
                let mut uv_face = [0u32; 4];
                let mut corners = 0;
                for corner in fields {
                    let (v, vt) = corner
                        .split_once('/')
                        .ok_or_else(|| fail("corner v/vt", corner))?;
                    let (Some(v), Some(vt)) = (parse_index(v), parse_index(vt)) else {
                        return Err(fail("1-based corner indices v/vt", corner));
                    };
                    if corners == 4 {
                        return Err(fail("a quad (4 corners)", line));
                    }
                    face[corners] = v;
                    uv_face[corners] = vt;
                    corners += 1;
                }
                if corners != 4 {
                    return Err(fail("a quad (4 corners)", line));
                }
                let group = obj.groups.entry(current.clone()).or_default();
                group.faces.push(face);
                group.uv_faces.push(uv_face);
            }
            _ if keyword.starts_with('#') => {}
            "s" | "o" | "usemtl" | "mtllib" => {}
            _ => return Err(fail("v, vt, g, f, s or a comment", line)),
        }
    }
    check_indices(&obj)?;
    Ok(obj)
}

fn parse_floats<const N: usize>(
    fields: &mut std::str::SplitAsciiWhitespace<'_>,
) -> Option<[f64; N]> {
    let mut out = [0.0; N];
    for value in &mut out {
        *value = fields.next()?.parse().ok()?;
    }
    Some(out)
}

/// A 1-based OBJ index as a 0-based one.
fn parse_index(text: &str) -> Option<u32> {
    text.parse::<u32>().ok()?.checked_sub(1)
}

fn check_indices(obj: &BaseObj) -> Result<(), ObjError> {
    for (name, group) in &obj.groups {
        let bad_v = group
            .faces
            .iter()
            .flatten()
            .find(|&&v| v as usize >= obj.positions.len());
        let bad_vt = group
            .uv_faces
            .iter()
            .flatten()
            .find(|&&t| t as usize >= obj.uvs.len());
        if let Some(v) = bad_v {
            let found = format!(
                "vertex {} in group {name}, but only {} v lines",
                v + 1,
                obj.positions.len()
            );
            return Err(ObjError {
                line: 0,
                expected: "face indices within the v lines",
                found,
            });
        }
        if let Some(t) = bad_vt {
            let found = format!(
                "uv {} in group {name}, but only {} vt lines",
                t + 1,
                obj.uvs.len()
            );
            return Err(ObjError {
                line: 0,
                expected: "face indices within the vt lines",
                found,
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_groups_quads_and_python_style_floats() {
        let text = "# header\nv 1 2 3\nv -.5 0.25 1e-1\nv 0 0 0\nv 1 1 1\nvt 0.5 .25\ng body\ns off\nf 1/1 2/1 3/1 4/1\n";
        let obj = parse_obj(text).unwrap();
        assert_eq!(obj.positions[1], [-0.5, 0.25, 0.1]);
        assert_eq!(obj.uvs, vec![[0.5, 0.25]]);
        assert_eq!(obj.groups["body"].faces, vec![[0, 1, 2, 3]]);
        assert_eq!(obj.groups["body"].uv_faces, vec![[0, 0, 0, 0]]);
    }

    #[test]
    fn faces_before_any_group_go_to_noname() {
        let obj = parse_obj("v 0 0 0\nvt 0 0\nf 1/1 1/1 1/1 1/1\n").unwrap();
        assert_eq!(obj.groups[UNNAMED_GROUP].faces.len(), 1);
    }

    #[test]
    fn rejects_triangles_bad_indices_and_unknown_lines() {
        let tri = parse_obj("v 0 0 0\nvt 0 0\nf 1/1 1/1 1/1\n").unwrap_err();
        assert_eq!((tri.line, tri.expected), (3, "a quad (4 corners)"));
        let out_of_range = parse_obj("v 0 0 0\nvt 0 0\nf 1/1 1/1 1/1 2/1\n").unwrap_err();
        assert!(out_of_range.found.contains("vertex 2"), "{out_of_range:?}");
        let zero = parse_obj("v 0 0 0\nvt 0 0\nf 0/1 1/1 1/1 1/1\n").unwrap_err();
        assert_eq!(zero.expected, "1-based corner indices v/vt");
        assert_eq!(parse_obj("vn 0 0 1\n").unwrap_err().line, 1);
    }
}
