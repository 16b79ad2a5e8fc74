//! Anny's 624 phenotype blend shapes: their labels and masks in Anny's stacking order, and the
//! MakeHuman `.target.gz` files they come from (text lines `index dx dy dz`, decimetre offsets in
//! OBJ axes, over the full 19,158-vertex base mesh).

use std::io::Read;

use crate::phenotype::{
    AGE, CUPSIZE, FIRMNESS, GENDER, HEIGHT, MUSCLE, PROPORTIONS, RACE, VARIATIONS, WEIGHT,
};
use crate::topology::to_world;

/// One phenotype blend shape: its Anny label, its mask and the data member holding its offsets.
#[derive(Clone, Debug, PartialEq)]
pub struct ShapeSpec {
    /// e.g. `height:female-young-averagemuscle-minweight-maxheight`; rows of `cached/anny.pth` are matched by it.
    pub label: String,
    /// Indices into [`VARIATIONS`], sorted.
    pub mask: Vec<usize>,
    /// The age anchor of the shape (an index into the AGE range of [`VARIATIONS`]).
    pub age: usize,
    /// Path below `anny/data/`.
    pub member: String,
}

/// The phenotype shapes in Anny's order. `breast_exists` says whether a breast target file is in the
/// wheel (Anny stacks only those that exist: 216 of the 405 combinations).
pub fn phenotype_shapes(breast_exists: impl Fn(&str) -> bool) -> Vec<ShapeSpec> {
    let names = |range: std::ops::Range<usize>| range.collect::<Vec<_>>();
    // The newborn reuses the baby's files (with a scaling that never applies here, see phenotype.rs).
    let file_age = |a: usize| {
        if VARIATIONS[a] == "newborn" {
            "baby"
        } else {
            VARIATIONS[a]
        }
    };
    let macro_dir = "mpfb2/targets/macrodetails";
    let mut shapes = Vec::with_capacity(624);
    let mut push = |family: &str, parts: Vec<usize>, age: usize, member: String| {
        let label = format!(
            "{family}:{}",
            parts
                .iter()
                .map(|&v| VARIATIONS[v])
                .collect::<Vec<_>>()
                .join("-")
        );
        let mut mask = parts;
        mask.sort_unstable();
        shapes.push(ShapeSpec {
            label,
            mask,
            age,
            member,
        });
    };
    for g in names(GENDER) {
        for a in names(AGE) {
            for m in names(MUSCLE) {
                for w in names(WEIGHT) {
                    let [gn, mn, wn] = [g, m, w].map(|v| VARIATIONS[v]);
                    let member = format!(
                        "{macro_dir}/universal-{gn}-{}-{mn}-{wn}.target.gz",
                        file_age(a)
                    );
                    push("universal", vec![g, a, m, w], a, member);
                }
            }
        }
    }
    for r in names(RACE) {
        for g in names(GENDER) {
            for a in names(AGE) {
                let member = format!(
                    "{macro_dir}/{}-{}-{}.target.gz",
                    VARIATIONS[r],
                    VARIATIONS[g],
                    file_age(a)
                );
                push("race", vec![r, g, a], a, member);
            }
        }
    }
    for g in names(GENDER) {
        for a in names(AGE) {
            for m in names(MUSCLE) {
                for w in names(WEIGHT) {
                    for h in names(HEIGHT) {
                        let [gn, mn, wn, hn] = [g, m, w, h].map(|v| VARIATIONS[v]);
                        let member = format!(
                            "{macro_dir}/height/{gn}-{}-{mn}-{wn}-{hn}.target.gz",
                            file_age(a)
                        );
                        push("height", vec![g, a, m, w, h], a, member);
                    }
                }
            }
        }
    }
    for g in names(GENDER) {
        for a in names(AGE)
            .into_iter()
            .filter(|&a| !matches!(VARIATIONS[a], "newborn" | "baby"))
        {
            for m in names(MUSCLE) {
                for w in names(WEIGHT) {
                    for p in names(PROPORTIONS) {
                        let [gn, an, mn, wn, pn] = [g, a, m, w, p].map(|v| VARIATIONS[v]);
                        let member =
                            format!("{macro_dir}/proportions/{gn}-{an}-{mn}-{wn}-{pn}.target.gz");
                        push("proportions", vec![g, a, m, w, p], a, member);
                    }
                }
            }
        }
    }
    let female = GENDER.start + 1;
    for a in names(AGE) {
        for m in names(MUSCLE) {
            for w in names(WEIGHT) {
                for c in names(CUPSIZE) {
                    for f in names(FIRMNESS) {
                        let [an, mn, wn, cn, fnm] = [a, m, w, c, f].map(|v| VARIATIONS[v]);
                        let member = format!(
                            "mpfb2/targets/breast/female-{an}-{mn}-{wn}-{cn}-{fnm}.target.gz"
                        );
                        if breast_exists(&member) {
                            push("breast", vec![female, a, m, w, c, f], a, member);
                        }
                    }
                }
            }
        }
    }
    shapes
}

/// A blend shape restricted to the mesh vertices: (mesh vertex, world-frame offset in metres).
pub type SparseShape = Vec<(u32, [f64; 3])>;

/// Why a target file could not be read; the caller adds the wheel and member.
#[derive(Debug, Clone, PartialEq)]
pub struct TargetError {
    pub line: usize,
    pub expected: &'static str,
    pub found: String,
}

/// Decodes one gzip target file and keeps the offsets of vertices that are in the mesh.
pub fn parse_target(
    gz_bytes: &[u8],
    base_to_mesh: &[Option<u32>],
) -> Result<SparseShape, TargetError> {
    let mut text = String::new();
    flate2::read::GzDecoder::new(gz_bytes)
        .read_to_string(&mut text)
        .map_err(|error| TargetError {
            line: 0,
            expected: "a gzip stream of UTF-8 text",
            found: error.to_string(),
        })?;
    let mut shape = Vec::new();
    for (index, line) in text.lines().enumerate() {
        let mut fields = line.split_ascii_whitespace();
        let Some(first) = fields.next() else { continue };
        let fail = || TargetError {
            line: index + 1,
            expected: "`index dx dy dz`",
            found: line.to_string(),
        };
        let vertex: usize = first.parse().map_err(|_| fail())?;
        let mut offset = [0.0; 3];
        for value in &mut offset {
            *value = fields
                .next()
                .and_then(|f| f.parse().ok())
                .ok_or_else(fail)?;
        }
        if fields.next().is_some() {
            return Err(fail());
        }
        let slot = base_to_mesh.get(vertex).ok_or_else(|| TargetError {
            line: index + 1,
            expected: "a vertex index below the base mesh's vertex count",
            found: format!("{vertex} (the base mesh has {})", base_to_mesh.len()),
        })?;
        if let Some(mesh_vertex) = slot {
            shape.push((*mesh_vertex, to_world(offset)));
        }
    }
    Ok(shape)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lists_624_shapes_in_anny_order_when_216_breast_files_exist() {
        // anny 0.6.2 ships breast files for child, young and old, without the average-cup-average-firmness one.
        let exists = |m: &str| {
            ["child", "young", "old"]
                .iter()
                .any(|a| m.contains(&format!("female-{a}-")))
                && !m.contains("averagecup-averagefirmness")
        };
        let shapes = phenotype_shapes(exists);
        assert_eq!(shapes.len(), 90 + 30 + 180 + 108 + 216);
        assert_eq!(
            shapes[0].label,
            "universal:male-newborn-minmuscle-minweight"
        );
        assert!(
            shapes[0]
                .member
                .ends_with("universal-male-baby-minmuscle-minweight.target.gz")
        );
        assert_eq!(shapes[90].label, "race:african-male-newborn");
        assert_eq!(
            shapes[120].label,
            "height:male-newborn-minmuscle-minweight-minheight"
        );
        assert_eq!(
            shapes[300].label,
            "proportions:male-child-minmuscle-minweight-idealproportions"
        );
        assert_eq!(
            shapes[408].label,
            "breast:female-child-minmuscle-minweight-mincup-minfirmness"
        );
        assert_eq!(shapes[0].mask, vec![3, 5, 10, 13]);
    }

    fn gzip(text: &str) -> Vec<u8> {
        use std::io::Write;
        let mut encoder = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
        encoder.write_all(text.as_bytes()).unwrap();
        encoder.finish().unwrap()
    }

    #[test]
    fn parses_targets_keeps_mesh_vertices_and_maps_to_world() {
        let base_to_mesh = vec![Some(0), None, Some(1)];
        let shape = parse_target(&gzip("0 .5 1 -2\n1 1 1 1\n\n2 0 0 10\n"), &base_to_mesh).unwrap();
        assert_eq!(shape.len(), 2);
        let (v, [x, y, z]) = shape[0];
        assert_eq!(v, 0);
        assert!((x - 0.05).abs() < 1e-15 && (y - 0.2).abs() < 1e-15 && (z - 0.1).abs() < 1e-15);
        assert_eq!(shape[1].0, 1);
    }

    #[test]
    fn reports_the_bad_line() {
        let error = parse_target(&gzip("0 1 2 3\n1 x 2 3\n"), &[Some(0), Some(1)]).unwrap_err();
        assert_eq!(error.line, 2);
        let error = parse_target(&gzip("7 1 2 3\n"), &[Some(0)]).unwrap_err();
        assert!(error.found.contains("7"), "{error:?}");
        assert!(parse_target(b"not gzip", &[]).is_err());
    }
}
