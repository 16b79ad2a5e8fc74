//! Did-you-mean suggestions for unknown recipe keys.

/// The allowed key closest to a misspelt one: a small edit distance, or a prefix relation
/// (`fov` -> `fov_deg`), whichever is closest by edit distance.
pub(crate) fn suggest(unknown: &str, allowed: &[&'static str]) -> Option<&'static str> {
    let max_distance = (unknown.chars().count() / 3).max(2);
    allowed
        .iter()
        .map(|&candidate| (strsim::levenshtein(unknown, candidate), candidate))
        .filter(|&(distance, candidate)| {
            distance <= max_distance
                || candidate.starts_with(unknown)
                || unknown.starts_with(candidate)
        })
        .min_by_key(|&(distance, _)| distance)
        .map(|(_, candidate)| candidate)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn suggestions_cover_typos_and_missing_units() {
        let keys = ["fov_deg", "distance_m", "fill", "roll_deg"];
        assert_eq!(suggest("fov", &keys), Some("fov_deg"));
        assert_eq!(suggest("distance", &keys), Some("distance_m"));
        assert_eq!(suggest("fil", &keys), Some("fill"));
        assert_eq!(suggest("rol_deg", &keys), Some("roll_deg"));
        assert_eq!(suggest("background", &keys), None);
    }
}
