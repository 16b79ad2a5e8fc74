//! The 104-bone "anny" rig: MakeHuman's default skeleton (`rig.default.json`) reduced to the bones that
//! `cached/anny.pth` keeps, with the skinning weights of removed bones moved to their nearest kept
//! ancestor (`weights.default.json`).

use std::collections::BTreeMap;

use serde_json::Value;

/// What is wrong with the rig or weight JSON; the caller adds the wheel and member.
#[derive(Debug, Clone, PartialEq)]
pub struct RigError {
    pub what: String,
    pub expected: String,
    pub found: String,
}

fn rig_error(
    what: impl Into<String>,
    expected: impl Into<String>,
    found: impl Into<String>,
) -> RigError {
    RigError {
        what: what.into(),
        expected: expected.into(),
        found: found.into(),
    }
}

/// The full MakeHuman skeleton in Anny's bone order.
#[derive(Clone, Debug, PartialEq)]
pub struct FullSkeleton {
    pub labels: Vec<String>,
    pub parents: Vec<Option<usize>>,
}

/// Parses `rig.default.json` and orders its bones by a depth-first walk from the root that visits
/// children in key order. serde_json's map is sorted by key; the file's keys are sorted too, which
/// is what Anny iterates, and the result is checked against `cached/anny.pth`'s labels by the caller.
pub fn parse_skeleton(json: &[u8]) -> Result<FullSkeleton, RigError> {
    let bones: BTreeMap<String, Value> = serde_json::from_slice(json)
        .map_err(|e| rig_error("rig JSON", "an object of bones", e.to_string()))?;
    let parent_of = |name: &str| {
        bones[name]
            .get("parent")
            .and_then(Value::as_str)
            .unwrap_or("")
    };
    let roots: Vec<&String> = bones
        .keys()
        .filter(|name| parent_of(name).is_empty())
        .collect();
    let [root] = roots.as_slice() else {
        return Err(rig_error(
            "root bone",
            "exactly one bone with an empty parent",
            format!("{roots:?}"),
        ));
    };
    let mut labels = Vec::with_capacity(bones.len());
    let mut parents = Vec::with_capacity(bones.len());
    // Depth-first, children in key order: push them reversed so the first child is visited first.
    let mut stack = vec![((*root).clone(), None)];
    while let Some((name, parent)) = stack.pop() {
        let index = labels.len();
        for child in bones.keys().rev().filter(|child| parent_of(child) == name) {
            stack.push((child.clone(), Some(index)));
        }
        labels.push(name);
        parents.push(parent);
    }
    if labels.len() != bones.len() {
        let orphans: Vec<&String> = bones.keys().filter(|name| !labels.contains(name)).collect();
        return Err(rig_error(
            "bone parents",
            "every bone reachable from the root",
            format!("unreachable {orphans:?}"),
        ));
    }
    Ok(FullSkeleton { labels, parents })
}

/// The reduced rig.
#[derive(Clone, Debug, PartialEq)]
pub struct Rig {
    pub labels: Vec<String>,
    /// Parent per bone (`None` for the root); parents precede children.
    pub parents: Vec<Option<usize>>,
    /// Per mesh vertex, its (bone, weight) pairs, bones ascending, weights summing to 1.
    pub weights: Vec<Vec<(u8, f64)>>,
}

/// Reduces `skeleton` to the bones in `kept` (which must be a subsequence of its order), re-parents
/// them to their nearest kept ancestor and moves removed bones' weights there.
pub fn reduce_rig(
    skeleton: &FullSkeleton,
    kept: &[String],
    weights_json: &[u8],
    base_vertex_indices: &[u32],
    base_vertex_count: usize,
) -> Result<Rig, RigError> {
    let retained: Vec<usize> = skeleton
        .labels
        .iter()
        .enumerate()
        .filter(|(_, l)| kept.contains(l))
        .map(|(i, _)| i)
        .collect();
    let retained_labels: Vec<&String> = retained.iter().map(|&i| &skeleton.labels[i]).collect();
    if retained_labels.len() != kept.len() || retained_labels.iter().zip(kept).any(|(a, b)| *a != b)
    {
        return Err(rig_error(
            "bone order",
            format!(
                "the {} kept bones in the rig's depth-first order",
                kept.len()
            ),
            format!(
                "{} matching bones in order {retained_labels:?}",
                retained_labels.len()
            ),
        ));
    }
    if kept.len() > usize::from(u8::MAX) {
        return Err(rig_error(
            "bone count",
            "at most 255 bones",
            kept.len().to_string(),
        ));
    }
    let mut new_index = vec![None; skeleton.labels.len()];
    for (new, &old) in retained.iter().enumerate() {
        new_index[old] = Some(new);
    }
    // The nearest kept bone at or above `bone`.
    let kept_at_or_above = |mut bone: Option<usize>| {
        while let Some(b) = bone {
            if let Some(new) = new_index[b] {
                return Some(new);
            }
            bone = skeleton.parents[b];
        }
        None
    };
    let parents: Vec<Option<usize>> = retained
        .iter()
        .map(|&old| kept_at_or_above(skeleton.parents[old]))
        .collect();

    let document: Value = serde_json::from_slice(weights_json)
        .map_err(|e| rig_error("weights JSON", "a JSON object", e.to_string()))?;
    let bone_weights = document
        .get("weights")
        .and_then(Value::as_object)
        .ok_or_else(|| {
            rig_error(
                "weights",
                "an object `weights: {bone: [[vertex, weight], ...]}`",
                "no such object",
            )
        })?;
    let mut dense = vec![0.0f64; base_vertex_count * kept.len()];
    for (old, label) in skeleton.labels.iter().enumerate() {
        let Some(entries) = bone_weights.get(label) else {
            continue;
        };
        let target = kept_at_or_above(Some(old)).ok_or_else(|| {
            rig_error(
                format!("weights of bone {label}"),
                "a kept ancestor",
                "none",
            )
        })?;
        let entries = entries
            .as_array()
            .ok_or_else(|| rig_error(format!("weights.{label}"), "a list", "other"))?;
        for entry in entries {
            let pair = entry.as_array().map(Vec::as_slice);
            let (Some(vertex), Some(weight)) = (
                pair.and_then(|p| p.first()).and_then(Value::as_u64),
                pair.and_then(|p| p.get(1)).and_then(Value::as_f64),
            ) else {
                return Err(rig_error(
                    format!("weights.{label}"),
                    "[vertex, weight] pairs",
                    entry.to_string(),
                ));
            };
            let vertex = usize::try_from(vertex)
                .ok()
                .filter(|&v| v < base_vertex_count)
                .ok_or_else(|| {
                    rig_error(
                        format!("weights.{label}"),
                        format!("vertex < {base_vertex_count}"),
                        vertex.to_string(),
                    )
                })?;
            dense[vertex * kept.len() + target] += weight;
        }
    }
    let mut weights = Vec::with_capacity(base_vertex_indices.len());
    for &base in base_vertex_indices {
        let row = &dense[base as usize * kept.len()..][..kept.len()];
        let total: f64 = row.iter().sum();
        if total.is_nan() || total <= 0.0 {
            return Err(rig_error(
                "skinning weights",
                format!("a positive total at base vertex {base}"),
                total.to_string(),
            ));
        }
        weights.push(
            row.iter()
                .enumerate()
                .filter(|(_, w)| **w != 0.0)
                .map(|(bone, w)| (bone as u8, w / total))
                .collect(),
        );
    }
    Ok(Rig {
        labels: kept.to_vec(),
        parents,
        weights,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const RIG: &str = r#"{
        "a": {"parent": "root"}, "b": {"parent": "a"}, "c": {"parent": "root"},
        "root": {"parent": ""}, "z": {"parent": "b"}
    }"#;

    #[test]
    fn orders_bones_depth_first_in_key_order() {
        let skeleton = parse_skeleton(RIG.as_bytes()).unwrap();
        assert_eq!(skeleton.labels, ["root", "a", "b", "z", "c"]);
        assert_eq!(skeleton.parents, [None, Some(0), Some(1), Some(2), Some(0)]);
    }

    #[test]
    fn removed_bones_pass_weights_and_children_to_kept_ancestors() {
        let skeleton = parse_skeleton(RIG.as_bytes()).unwrap();
        let kept: Vec<String> = ["root", "a", "z"].map(String::from).to_vec();
        let weights = r#"{"weights": {"a": [[0, 1.0]], "b": [[0, 3.0], [1, 2.0]], "z": [[1, 2.0]], "c": [[2, 5.0]]}}"#;
        let rig = reduce_rig(&skeleton, &kept, weights.as_bytes(), &[0, 1, 2], 3).unwrap();
        assert_eq!(
            rig.parents,
            [None, Some(0), Some(1)],
            "z is re-parented to a"
        );
        assert_eq!(
            rig.weights[0],
            vec![(1, 1.0)],
            "b's weight moved to a, then normalised"
        );
        assert_eq!(rig.weights[1], vec![(1, 0.5), (2, 0.5)]);
        assert_eq!(rig.weights[2], vec![(0, 1.0)], "c's weight moved to root");
    }

    #[test]
    fn rejects_kept_bones_out_of_order_and_unweighted_vertices() {
        let skeleton = parse_skeleton(RIG.as_bytes()).unwrap();
        let wrong: Vec<String> = ["root", "z", "a"].map(String::from).to_vec();
        assert!(reduce_rig(&skeleton, &wrong, br#"{"weights": {}}"#, &[], 0).is_err());
        let kept: Vec<String> = vec!["root".into()];
        let error = reduce_rig(&skeleton, &kept, br#"{"weights": {}}"#, &[0], 1).unwrap_err();
        assert!(error.expected.contains("base vertex 0"), "{error:?}");
    }
}
