//! tau-split protocols: nested subsets of a split by the largest distortion in the image.
//!
//! Protocol k of a split holds the samples with `tau >= threshold_k` (PDHuman test:
//! 1.4, 1.8, 2.2, 2.6, 3.0). `protocols.json` carries, per protocol, the member count and the mean
//! focal length, FoV, T_z and tau: the paper's statistics table.

use serde::Serialize;

/// What a protocol needs to know about one sample.
#[derive(Debug, Clone, PartialEq)]
pub struct ProtocolEntry {
    pub id: String,
    pub tau: f64,
    pub focal_px: f64,
    pub fov_deg: f64,
    pub t_z: f64,
}

/// One protocol of one split.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Protocol {
    /// 1-based, as in the paper (`p1` is the loosest threshold).
    pub k: usize,
    pub threshold: f64,
    pub count: usize,
    pub mean_focal_px: f64,
    pub mean_fov_deg: f64,
    pub mean_t_z: f64,
    pub mean_tau: f64,
    /// Member ids, sorted; written to `protocols/{split}_p{k}.txt`, not into the JSON.
    #[serde(skip)]
    pub members: Vec<String>,
}

/// Builds the protocols of a split for the given thresholds, in the order given.
pub fn build_protocols(entries: &[ProtocolEntry], thresholds: &[f64]) -> Vec<Protocol> {
    thresholds
        .iter()
        .enumerate()
        .map(|(i, &threshold)| {
            let members: Vec<&ProtocolEntry> =
                entries.iter().filter(|e| e.tau >= threshold).collect();
            let mean = |f: fn(&ProtocolEntry) -> f64| {
                if members.is_empty() {
                    0.0
                } else {
                    members.iter().map(|e| f(e)).sum::<f64>() / members.len() as f64
                }
            };
            let mut ids: Vec<String> = members.iter().map(|e| e.id.clone()).collect();
            ids.sort();
            Protocol {
                k: i + 1,
                threshold,
                count: members.len(),
                mean_focal_px: mean(|e| e.focal_px),
                mean_fov_deg: mean(|e| e.fov_deg),
                mean_t_z: mean(|e| e.t_z),
                mean_tau: mean(|e| e.tau),
                members: ids,
            }
        })
        .collect()
}

/// The text of `protocols/{split}_p{k}.txt`: one id per line, sorted, newline-terminated.
pub fn member_list(protocol: &Protocol) -> String {
    protocol
        .members
        .iter()
        .map(|id| format!("{id}\n"))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn entry(id: &str, tau: f64, f: f64) -> ProtocolEntry {
        ProtocolEntry {
            id: id.into(),
            tau,
            focal_px: f,
            fov_deg: 2.0 * f,
            t_z: 1.0,
        }
    }

    #[test]
    fn protocols_are_nested_and_hold_exactly_the_samples_at_or_above_each_threshold() {
        let entries = [
            entry("00000002", 1.4, 100.0),
            entry("00000000", 2.0, 200.0),
            entry("00000001", 1.39, 300.0),
            entry("00000003", 3.0, 400.0),
        ];
        let p = build_protocols(&entries, &[1.4, 1.8, 3.0]);
        assert_eq!(p[0].members, vec!["00000000", "00000002", "00000003"]); // 1.4 itself is included
        assert_eq!(p[1].members, vec!["00000000", "00000003"]);
        assert_eq!(p[2].members, vec!["00000003"]);
        assert_eq!(p[0].mean_focal_px, (100.0 + 200.0 + 400.0) / 3.0);
        assert_eq!(p[2].k, 3);
        assert_eq!(member_list(&p[1]), "00000000\n00000003\n");
    }

    #[test]
    fn empty_protocol_has_zero_means() {
        let p = build_protocols(&[entry("a", 1.0, 1.0)], &[5.0]);
        assert_eq!((p[0].count, p[0].mean_tau), (0, 0.0));
    }
}
