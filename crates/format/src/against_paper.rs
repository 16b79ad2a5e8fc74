//! `pdhuman stats DIR --against paper`: each cell of the paper's statistics table beside ours,
//! with its deviation and whether it is inside the tolerance, so a regeneration can be gated on
//! the statistics (exit code 1 when a cell is outside).
//!
//! Cells: mean f (scaled to a 512 px image), mean FoV and mean T_z of train and of p1..p5
//! (relative deviation, percent), and the shares of the test split in p2..p5 (absolute
//! deviation, percentage points; the paper's shares follow from its sample counts).

use std::fmt::Write as _;

use serde::Serialize;

use crate::stats::{Column, PAPER_TABLE};

/// How far a cell may be from the paper's.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Tolerance {
    /// For the means: relative, percent of the paper's value.
    pub mean_pct: f64,
    /// For the shares of the test split: percentage points.
    pub share_points: f64,
}

impl Default for Tolerance {
    /// The targets of the camera-distribution fit (docs/CAMERA_DISTRIBUTION.md).
    fn default() -> Self {
        Self {
            mean_pct: 5.0,
            share_points: 2.0,
        }
    }
}

/// One cell: ours, the paper's, the deviation in the cell's unit and the verdict.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Cell {
    /// `train`, `p1` ... `p5`.
    pub column: String,
    /// `mean_f_px_512`, `mean_fov_deg`, `mean_t_z_m` or `test_share_pct`.
    pub quantity: &'static str,
    pub ours: f64,
    pub paper: f64,
    /// Percent of the paper's value for means, percentage points for shares; signed.
    pub deviation: f64,
    pub within: bool,
}

/// Every cell the dataset has a column for.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Comparison {
    pub tolerance: Tolerance,
    pub cells: Vec<Cell>,
    /// Paper columns the dataset lacks (a recipe without a test split, say); they fail the
    /// comparison, since nothing was compared.
    pub missing: Vec<&'static str>,
}

impl Comparison {
    pub fn within(&self) -> bool {
        self.missing.is_empty() && self.cells.iter().all(|c| c.within)
    }

    pub fn to_text(&self) -> String {
        let mut out = format!(
            "against the paper: means within {}%, test shares within {} points\n",
            self.tolerance.mean_pct, self.tolerance.share_points
        );
        let _ = writeln!(
            out,
            "{:<8}{:<18}{:>10}{:>10}{:>12}  verdict",
            "column", "quantity", "ours", "paper", "deviation"
        );
        for c in &self.cells {
            let unit = if c.quantity == SHARE { "pt" } else { "%" };
            let _ = writeln!(
                out,
                "{:<8}{:<18}{:>10.3}{:>10.3}{:>+10.2}{unit:<2}  {}",
                c.column,
                c.quantity,
                c.ours,
                c.paper,
                c.deviation,
                if c.within { "ok" } else { "OUTSIDE" }
            );
        }
        for label in &self.missing {
            let _ = writeln!(out, "{label:<8}missing from the dataset: OUTSIDE");
        }
        let outside = self.cells.iter().filter(|c| !c.within).count() + self.missing.len();
        let _ = writeln!(
            out,
            "{}",
            if outside == 0 {
                "every cell within tolerance".to_owned()
            } else {
                format!("{outside} cell(s) outside tolerance")
            }
        );
        out
    }
}

const SHARE: &str = "test_share_pct";

/// Compares `columns` (from [`crate::stats::dataset_columns`], images `image_width` wide) with
/// the paper's table.
pub fn compare(columns: &[Column], image_width: u32, tolerance: Tolerance) -> Comparison {
    let find = |label: &str| columns.iter().find(|c| c.label == label);
    let paper_p1 = paper_row("p1").1 as f64;
    let p1 = find("p1");
    let mut cells = Vec::new();
    let mut missing = Vec::new();
    // The paper's order of the statistics table: train, then p1 to p5.
    for label in ["train", "p1", "p2", "p3", "p4", "p5"] {
        let (_, samples, _, f, fov, t_z) = paper_row(label);
        let Some(column) = find(label) else {
            missing.push(label);
            continue;
        };
        let focal_512 = column.mean_focal_px * 512.0 / f64::from(image_width.max(1));
        for (quantity, ours, paper) in [
            ("mean_f_px_512", focal_512, f),
            ("mean_fov_deg", column.mean_fov_deg, fov),
            ("mean_t_z_m", column.mean_t_z, t_z),
        ] {
            let deviation = 100.0 * (ours / paper - 1.0);
            cells.push(Cell {
                column: label.to_owned(),
                quantity,
                ours,
                paper,
                deviation,
                within: deviation.abs() <= tolerance.mean_pct,
            });
        }
        if let (true, Some(p1)) = (label != "train" && label != "p1", p1) {
            let ours = 100.0 * column.samples as f64 / p1.samples.max(1) as f64;
            let paper = 100.0 * samples as f64 / paper_p1;
            let deviation = ours - paper;
            cells.push(Cell {
                column: label.to_owned(),
                quantity: SHARE,
                ours,
                paper,
                deviation,
                within: deviation.abs() <= tolerance.share_points,
            });
        }
    }
    Comparison {
        tolerance,
        cells,
        missing,
    }
}

fn paper_row(label: &str) -> (&'static str, usize, f64, f64, f64, f64) {
    *PAPER_TABLE
        .iter()
        .find(|row| row.0 == label)
        .expect("the paper's table has train and p1..p5")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The paper's own table as columns, at `image_width`, every mean scaled by `scale`.
    fn paper_columns(image_width: u32, scale: f64) -> Vec<Column> {
        PAPER_TABLE
            .iter()
            .map(|&(label, samples, tau, f, fov, t_z)| Column {
                label: label.to_owned(),
                samples,
                tau_threshold: tau,
                mean_focal_px: f * f64::from(image_width) / 512.0 * scale,
                mean_fov_deg: fov * scale,
                mean_t_z: t_z * scale,
            })
            .collect()
    }

    #[test]
    fn the_papers_own_table_passes_with_zero_deviation() {
        let comparison = compare(&paper_columns(128, 1.0), 128, Tolerance::default());
        assert!(comparison.within(), "{}", comparison.to_text());
        // 6 columns x 3 means + 4 shares.
        assert_eq!(comparison.cells.len(), 22);
        assert!(comparison.cells.iter().all(|c| c.deviation.abs() < 1e-9));
        let p2_share = comparison
            .cells
            .iter()
            .find(|c| c.column == "p2" && c.quantity == SHARE)
            .unwrap();
        assert!((p2_share.paper - 100.0 * 12_225.0 / 27_448.0).abs() < 1e-12);
    }

    #[test]
    fn a_mean_six_percent_off_fails_and_says_which_cells() {
        let comparison = compare(&paper_columns(512, 1.06), 512, Tolerance::default());
        assert!(!comparison.within());
        let text = comparison.to_text();
        assert!(text.contains("train   mean_fov_deg"), "{text}");
        assert!(text.contains("+6.00%   OUTSIDE"), "{text}");
        assert!(text.contains("18 cell(s) outside tolerance"), "{text}");
        // A wider tolerance lets the same table through.
        let loose = Tolerance {
            mean_pct: 6.5,
            ..Tolerance::default()
        };
        assert!(compare(&paper_columns(512, 1.06), 512, loose).within());
    }

    #[test]
    fn a_share_three_points_off_fails() {
        let mut columns = paper_columns(512, 1.0);
        let p5 = columns.iter_mut().find(|c| c.label == "p5").unwrap();
        p5.samples += 824; // 3 points of 27,448
        let comparison = compare(&columns, 512, Tolerance::default());
        let outside: Vec<_> = comparison.cells.iter().filter(|c| !c.within).collect();
        assert_eq!(outside.len(), 1, "{}", comparison.to_text());
        assert_eq!(
            (outside[0].column.as_str(), outside[0].quantity),
            ("p5", SHARE)
        );
    }

    #[test]
    fn a_dataset_without_a_test_split_fails_as_missing() {
        let train_only: Vec<Column> = paper_columns(512, 1.0)
            .into_iter()
            .filter(|c| c.label == "train")
            .collect();
        let comparison = compare(&train_only, 512, Tolerance::default());
        assert_eq!(comparison.missing, ["p1", "p2", "p3", "p4", "p5"]);
        assert!(!comparison.within());
    }
}
