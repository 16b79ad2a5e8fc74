//! `pdhuman stats`: the paper's statistics table for a dataset (contract section 5), beside the
//! paper's own numbers.

pub mod poses;

use std::fmt::Write as _;
use std::path::Path;

use crate::finish::{FinishError, read_records};
use crate::humandata::record_tau;
use crate::manifest::{DatasetManifest, ManifestError};
use crate::protocols::{ProtocolEntry, build_protocols};
use crate::split::Split;

/// One column of the table: a split, or a protocol of the test split.
#[derive(Debug, Clone, PartialEq)]
pub struct Column {
    pub label: String,
    pub samples: usize,
    pub tau_threshold: f64,
    pub mean_focal_px: f64,
    pub mean_fov_deg: f64,
    pub mean_t_z: f64,
}

/// The paper's table (Zolly Sup. Mat., statistics of PDHuman), train, p5 ... p1:
/// (label, samples, tau >=, mean f at 512 px, mean FoV, mean T_z) from the paper.
pub const PAPER_TABLE: [(&str, usize, f64, f64, f64, f64); 6] = [
    ("train", 126_198, 1.0, 245.0, 98.6, 1.3),
    ("p5", 2_821, 3.0, 174.0, 113.7, 0.8),
    ("p4", 4_166, 2.6, 176.0, 112.0, 0.8),
    ("p3", 6_601, 2.2, 180.0, 112.0, 0.8),
    ("p2", 12_225, 1.8, 191.0, 110.0, 0.9),
    ("p1", 27_448, 1.4, 230.0, 102.0, 1.1),
];

#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum StatsError {
    #[error("{0} holds no pdhuman dataset (no dataset.json)")]
    NotADataset(String),
    #[error(transparent)]
    Manifest(#[from] ManifestError),
    #[error(transparent)]
    Records(#[from] FinishError),
}

/// The dataset's columns in the paper's order: train, then the test protocols from the
/// strictest to the loosest.
pub fn dataset_columns(root: &Path) -> Result<Vec<Column>, StatsError> {
    let manifest = DatasetManifest::read(root)?
        .ok_or_else(|| StatsError::NotADataset(root.display().to_string()))?;
    let mut columns = Vec::new();
    for &split in manifest.splits.keys() {
        let records = read_records(root, split)?;
        let entries: Vec<ProtocolEntry> = records
            .iter()
            .map(|r| ProtocolEntry {
                id: r.id.clone(),
                tau: record_tau(r),
                focal_px: r.camera.focal_px,
                fov_deg: r.camera.fov_deg,
                t_z: r.t_z,
            })
            .collect();
        let thresholds: Vec<f64> = manifest.recipe["splits"][split.name()]["protocols"]
            .as_array()
            .map(|v| v.iter().filter_map(serde_json::Value::as_f64).collect())
            .unwrap_or_default();
        if thresholds.is_empty() {
            let min = manifest.recipe["splits"][split.name()]["tau_min"]
                .as_f64()
                .unwrap_or(0.0);
            let p = &build_protocols(&entries, &[min])[0];
            columns.push(Column {
                label: split.to_string(),
                samples: p.count,
                tau_threshold: min,
                mean_focal_px: p.mean_focal_px,
                mean_fov_deg: p.mean_fov_deg,
                mean_t_z: p.mean_t_z,
            });
        } else {
            for p in build_protocols(&entries, &thresholds).iter().rev() {
                columns.push(Column {
                    label: format!(
                        "{}p{}",
                        if split == Split::Test {
                            ""
                        } else {
                            split.name()
                        },
                        p.k
                    ),
                    samples: p.count,
                    tau_threshold: p.threshold,
                    mean_focal_px: p.mean_focal_px,
                    mean_fov_deg: p.mean_fov_deg,
                    mean_t_z: p.mean_t_z,
                });
            }
        }
    }
    Ok(columns)
}

/// The table as text: each row has the dataset's value and, in brackets, the paper's for the
/// column of the same label.
pub fn render_table(columns: &[Column], image_width: u32) -> String {
    let paper = |label: &str| PAPER_TABLE.iter().find(|p| p.0 == label);
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{:<24}{}",
        "protocol",
        columns
            .iter()
            .map(|c| format!("{:>20}", c.label))
            .collect::<String>()
    );
    type Field = fn(&Column) -> f64;
    type PaperField = fn(&(&str, usize, f64, f64, f64, f64)) -> f64;
    let rows: [(&str, Field, Option<PaperField>, usize); 5] = [
        ("samples", |c| c.samples as f64, Some(|p| p.1 as f64), 0),
        ("tau >=", |c| c.tau_threshold, Some(|p| p.2), 1),
        ("mean f (px)", |c| c.mean_focal_px, None, 0),
        ("mean FoV (deg)", |c| c.mean_fov_deg, Some(|p| p.4), 1),
        ("mean T_z (m)", |c| c.mean_t_z, Some(|p| p.5), 2),
    ];
    for (name, ours, theirs, decimals) in rows {
        let mut line = format!("{name:<24}");
        for c in columns {
            let mut value = ours(c);
            let mut reference = paper(&c.label).and_then(|p| theirs.map(|f| f(p)));
            if name == "mean f (px)" {
                // The paper's focal lengths are for 512 px images; scale ours to compare.
                value *= 512.0 / f64::from(image_width.max(1));
                reference = paper(&c.label).map(|p| p.3);
            }
            let cell = match reference {
                Some(r) => format!("{value:.decimals$} ({r:.decimals$})"),
                None => format!("{value:.decimals$}"),
            };
            let _ = write!(line, "{cell:>20}");
        }
        out.push_str(&line);
        out.push('\n');
    }
    out.push_str("(paper values in brackets; mean f scaled to a 512 px image)\n");
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_shows_ours_beside_the_paper() {
        let columns = [Column {
            label: "p1".into(),
            samples: 3,
            tau_threshold: 1.4,
            mean_focal_px: 50.0,
            mean_fov_deg: 100.0,
            mean_t_z: 1.234,
        }];
        let table = render_table(&columns, 128);
        assert!(table.contains("3 (27448)"), "{table}");
        assert!(
            table.contains("200 (230)"),
            "focal scaled from 128 to 512 px: {table}"
        );
        assert!(table.contains("1.23 (1.10)"), "{table}");
    }
}
